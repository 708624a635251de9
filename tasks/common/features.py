"""Task feature transforms: the shared feature space of tasks' observations and goals.

Every task names the parts of its observation and goal (`GoalSpec.observation_fields`,
`goal_fields`, declared next to its observation kernel); a name means the same quantity on
every task that has it (the hand's joint positions `hand_qpos`, the object's pose
`object_pose`, the arm's grip state `gripper_state`, ...). The union of two tasks' parts is
their shared feature space:

- `to_shared` / `from_shared`: the fixed maps between a task's vectors and the shared space
  (the parts a task lacks are zeros there);
- `feature_map(source, target)`: for each input of the target, where it is among the source's
  inputs, or -1 where the source has no such part. A network trained on the source is carried
  to the target through it (`agents.carry`): inputs of shared parts keep their trained weights
  (a fixed map), inputs of the target's own parts enter through new first-layer weights that
  start at zero and are trained on the target (a learned linear map into the carried network).

Importable without dm_control and MuJoCo.
"""

import dataclasses

import numpy as np

from tasks.common.goals import GoalSpec

Fields = tuple[tuple[str, int], ...]


def _offsets(fields: Fields) -> dict[str, tuple[int, int]]:
    out, start = {}, 0
    for name, size in fields:
        out[name] = (start, size)
        start += size
    return out


def shared_space(*field_lists: Fields) -> Fields:
    """The union of several tasks' parts, in order of first appearance.

    Raises:
        ValueError: a name with two sizes (the parts would not mean the same).
    """
    out: dict[str, int] = {}
    for fields in field_lists:
        for name, size in fields:
            if out.setdefault(name, size) != size:
                raise ValueError(f"feature {name!r} has sizes {out[name]} and {size}")
    return tuple(out.items())


def to_shared(values, fields: Fields, space: Fields) -> np.ndarray:
    """`values` [..., sum of `fields`' sizes] in `space` [..., sum of its sizes]: each part
    at its place, zeros for the parts `fields` lacks.

    Raises:
        ValueError: a last axis of another size, or a part not in `space`.
    """
    values = np.asarray(values)
    _check(values, fields)
    where = _offsets(space)
    out = np.zeros(values.shape[:-1] + (sum(size for _, size in space),), values.dtype)
    for name, (start, size) in _offsets(fields).items():
        if name not in where:
            raise ValueError(f"feature {name!r} is not in the shared space")
        out[..., where[name][0] : where[name][0] + size] = values[..., start : start + size]
    return out


def from_shared(values, space: Fields, fields: Fields) -> np.ndarray:
    """The parts `fields` of shared-space `values` [..., space size], in `fields`' order."""
    values = np.asarray(values)
    _check(values, space)
    where = _offsets(space)
    missing = [name for name, _ in fields if name not in where]
    if missing:
        raise ValueError(f"features {missing} are not in the shared space")
    parts = [values[..., where[n][0] : where[n][0] + s] for n, s in fields]
    return np.concatenate(parts, axis=-1)


def _check(values: np.ndarray, fields: Fields) -> None:
    size = sum(size for _, size in fields)
    if values.ndim < 1 or values.shape[-1] != size:
        raise ValueError(f"expected a last axis of {size} features, got shape {values.shape}")


@dataclasses.dataclass(frozen=True)
class FeatureMap:
    """Where each input of a target task is among a source task's.

    Attributes:
        source, target: the tasks' names.
        observation: [target observation dim] source observation index, or -1.
        goal: [target goal dim] source goal index, or -1.
        source_dims, target_dims: (observation dim, goal dim) of each.
        shared: the parts both have; learned: the target's parts the source lacks; dropped:
            the source's parts the target lacks.
    """

    source: str
    target: str
    observation: np.ndarray
    goal: np.ndarray
    source_dims: tuple[int, int]
    target_dims: tuple[int, int]
    shared: tuple[str, ...]
    learned: tuple[str, ...]
    dropped: tuple[str, ...]

    @property
    def identity(self) -> bool:
        """Same parts in the same order: networks carry over unchanged."""
        return self.source_dims == self.target_dims and not self.learned and not self.dropped

    def condition_rows(self) -> np.ndarray:
        """[target O + G] the source row of each row of the condition [observation, goal]
        (the networks' first inputs), or -1."""
        goal = np.where(self.goal >= 0, self.goal + self.source_dims[0], -1)
        return np.concatenate([self.observation, goal])

    def describe(self) -> str:
        return (
            f"{self.source} -> {self.target}: shared {', '.join(self.shared) or 'none'}; "
            f"learned on the target {', '.join(self.learned) or 'none'}; "
            f"dropped {', '.join(self.dropped) or 'none'}"
        )


def _index(source: Fields, target: Fields) -> tuple[np.ndarray, list[str], list[str]]:
    where = _offsets(source)
    index, shared, learned = [], [], []
    for name, size in target:
        if name in where and where[name][1] == size:
            index.extend(range(where[name][0], where[name][0] + size))
            shared.append(name)
        else:
            index.extend([-1] * size)
            learned.append(name)
    return np.asarray(index, np.int64), shared, learned


def feature_map(source: GoalSpec, target: GoalSpec, source_name: str, target_name: str):
    """The FeatureMap from `source`'s inputs to `target`'s.

    Raises:
        ValueError: naming both tasks and their sizes, when their sizes differ and no part of
            the observation is shared (or a task declares no parts): no transform maps one
            onto the other.
    """
    sizes = (
        f"{source_name} (observation {source.observation_dim}, goal {source.goal_dim}) and "
        f"{target_name} (observation {target.observation_dim}, goal {target.goal_dim})"
    )
    same = (source.observation_dim, source.goal_dim) == (target.observation_dim, target.goal_dim)
    if not (source.observation_fields and target.observation_fields):
        if same:
            obs = np.arange(target.observation_dim)
            goal = np.arange(target.goal_dim)
            dims = (target.observation_dim, target.goal_dim)
            return FeatureMap(source_name, target_name, obs, goal, dims, dims, (), (), ())
        raise ValueError(f"{sizes}: a task declares no feature parts, no transform maps them")
    obs, shared, learned = _index(source.observation_fields, target.observation_fields)
    goal, goal_shared, goal_learned = _index(source.goal_fields, target.goal_fields)
    if not shared:
        raise ValueError(f"{sizes} share no observation feature: no transform maps them")
    target_names = {name for name, _ in target.observation_fields + target.goal_fields}
    dropped = tuple(
        name
        for name, _ in source.observation_fields + source.goal_fields
        if name not in target_names
    )
    return FeatureMap(
        source_name,
        target_name,
        obs,
        goal,
        (source.observation_dim, source.goal_dim),
        (target.observation_dim, target.goal_dim),
        tuple(shared + goal_shared),
        tuple(learned + goal_learned),
        dropped,
    )
