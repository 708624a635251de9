"""Goal distances, rewards and success tests: pure functions on NumPy and jax.numpy.

Every path that needs a reward (the environment, the HER sampler, the CVAE data filter) calls
these functions, so relabelled rewards are the environment's rewards by construction. They
broadcast over leading batch axes: `achieved_goal` and `desired_goal` are `[..., goal_dim]`.
"""

import dataclasses
import functools
from collections.abc import Callable

import numpy as np

REWARD_TYPES = ("sparse", "dense")


def _xp(*arrays):
    """Returns jax.numpy if any argument is a JAX array (or tracer), else NumPy."""
    for array in arrays:
        if type(array).__module__.startswith("jax"):
            import jax.numpy as jnp

            return jnp
    return np


def goal_distance(achieved_goal, desired_goal):
    """Euclidean distance over the last axis.

    Args:
        achieved_goal: [..., goal_dim].
        desired_goal: [..., goal_dim].

    Returns:
        [...] distances.
    """
    xp = _xp(achieved_goal, desired_goal)
    difference = xp.asarray(achieved_goal) - xp.asarray(desired_goal)
    return xp.sqrt(xp.sum(difference * difference, axis=-1))


def position_success(achieved_goal, desired_goal, *, threshold: float):
    """1.0 where the goal distance is below `threshold`, else 0.0, as float32 `[...]`."""
    xp = _xp(achieved_goal, desired_goal)
    return (goal_distance(achieved_goal, desired_goal) < threshold).astype(xp.float32)


def position_reward(achieved_goal, desired_goal, *, threshold: float, reward_type: str):
    """Sparse reward -(d >= threshold) in {-1, 0}, or dense reward -d, as float32 `[...]`."""
    xp = _xp(achieved_goal, desired_goal)
    if reward_type == "sparse":
        return position_success(achieved_goal, desired_goal, threshold=threshold) - 1.0
    if reward_type == "dense":
        return -goal_distance(achieved_goal, desired_goal).astype(xp.float32)
    raise ValueError(f"unknown reward_type {reward_type!r}; expected one of {REWARD_TYPES}")


@dataclasses.dataclass(frozen=True)
class GoalSpec:
    """What an agent knows about a goal-conditioned task.

    Attributes:
        observation_dim: length of the observation vector.
        goal_dim: length of the achieved and desired goal vectors.
        action_dim: length of the action vector (actions live in [-1, 1]).
        episode_length: number of steps in every episode.
        reward_fn: `(achieved_goal [..., G], desired_goal [..., G]) -> reward [...]` float32.
        success_fn: `(achieved_goal [..., G], desired_goal [..., G]) -> [...]` in {0., 1.}.
        observation_fields: the observation's named parts in order, `((name, size), ...)`;
            parts of the same name mean the same on every task (the shared feature space of
            `tasks.adapter.feature_map`); empty when not declared.
        goal_fields: the goal's named parts, likewise.
        achieved_field: the observation part that is the achieved goal (the grip on reach,
            the object's position on the object tasks), when there is one: what the
            goal-relative part `desired - achieved` is computed from.

    Raises:
        ValueError: declared fields whose sizes do not add up to the dims, or an achieved
            field that is not an observation part of the goal's size.
    """

    observation_dim: int
    goal_dim: int
    action_dim: int
    episode_length: int
    reward_fn: Callable
    success_fn: Callable
    observation_fields: tuple[tuple[str, int], ...] = ()
    goal_fields: tuple[tuple[str, int], ...] = ()
    achieved_field: str | None = None

    def __post_init__(self):
        for fields, dim, what in (
            (self.observation_fields, self.observation_dim, "observation"),
            (self.goal_fields, self.goal_dim, "goal"),
        ):
            names = [name for name, _ in fields]
            if fields and (sum(size for _, size in fields) != dim or len(set(names)) < len(names)):
                raise ValueError(f"{what} fields {fields} do not make up its {dim} distinct dims")
        if (
            self.achieved_field is not None
            and dict(self.observation_fields).get(self.achieved_field) != self.goal_dim
        ):
            raise ValueError(
                f"achieved_field {self.achieved_field!r} is not an observation part of the "
                f"goal's {self.goal_dim} dims"
            )


def position_goal_fns(threshold: float, reward_type: str):
    """Returns `(reward_fn, success_fn)` for a position goal with the given threshold.

    Raises:
        ValueError: unknown reward type or a non-positive threshold.
    """
    if reward_type not in REWARD_TYPES:
        raise ValueError(f"unknown reward_type {reward_type!r}; expected one of {REWARD_TYPES}")
    if not threshold > 0:
        raise ValueError(f"distance threshold must be positive, got {threshold}")
    reward_fn = functools.partial(position_reward, threshold=threshold, reward_type=reward_type)
    success_fn = functools.partial(position_success, threshold=threshold)
    return reward_fn, success_fn


def quaternion_multiply(q1, q2):
    """Hamilton product of quaternions (w, x, y, z), `[..., 4]`."""
    xp = _xp(q1, q2)
    w1, x1, y1, z1 = (q1[..., i] for i in range(4))
    w2, x2, y2, z2 = (q2[..., i] for i in range(4))
    return xp.stack(
        [
            w1 * w2 - x1 * x2 - y1 * y2 - z1 * z2,
            w1 * x2 + x1 * w2 + y1 * z2 - z1 * y2,
            w1 * y2 - x1 * z2 + y1 * w2 + z1 * x2,
            w1 * z2 + x1 * y2 - y1 * x2 + z1 * w2,
        ],
        axis=-1,
    )


def rotation_distance(achieved_quat, desired_quat):
    """Angle (rad) of the rotation between two orientations, in [0, pi], `[...]`.

    2 * arccos(|w|) of q_a * conj(q_d): q and -q are the same orientation (the reference's
    formula without the absolute value counts them pi apart). Quaternions are normalised first.
    """
    xp = _xp(achieved_quat, desired_quat)
    a = xp.asarray(achieved_quat)
    d = xp.asarray(desired_quat)
    a = a / xp.linalg.norm(a, axis=-1, keepdims=True)
    d = d / xp.linalg.norm(d, axis=-1, keepdims=True)
    conjugate = d * xp.asarray([1.0, -1.0, -1.0, -1.0], dtype=d.dtype)
    w = quaternion_multiply(a, conjugate)[..., 0]
    return 2.0 * xp.arccos(xp.clip(xp.abs(w), 0.0, 1.0))


def axis_distance(achieved_quat, desired_quat):
    """Angle (rad) between the local z axes of two orientations, `[...]`.

    For objects symmetric about their z axis (the pen): rotation about the axis is ignored.
    """
    xp = _xp(achieved_quat, desired_quat)

    def z_axis(q):
        q = q / xp.linalg.norm(q, axis=-1, keepdims=True)
        w, x, y, z = (q[..., i] for i in range(4))
        return xp.stack([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)], -1)

    cosine = xp.sum(z_axis(xp.asarray(achieved_quat)) * z_axis(xp.asarray(desired_quat)), -1)
    return xp.arccos(xp.clip(cosine, -1.0, 1.0))


def pose_distances(achieved_goal, desired_goal, *, rotation: str = "full"):
    """Position and rotation distances of 7-D pose goals (position 3 + quaternion w, x, y, z).

    Args:
        rotation: "full" (any rotation counts), "axis" (rotation about the object's own z axis
            is ignored, for the pen) or "ignore".

    Returns:
        `(position_distance [...], rotation_distance [...])`.
    """
    xp = _xp(achieved_goal, desired_goal)
    achieved_goal, desired_goal = xp.asarray(achieved_goal), xp.asarray(desired_goal)
    position = goal_distance(achieved_goal[..., :3], desired_goal[..., :3])
    if rotation == "ignore":
        return position, xp.zeros_like(position)
    distance_fn = axis_distance if rotation == "axis" else rotation_distance
    return position, distance_fn(achieved_goal[..., 3:], desired_goal[..., 3:])


def pose_success(
    achieved_goal,
    desired_goal,
    *,
    position_threshold: float,
    rotation_threshold: float,
    ignore_position: bool,
    rotation: str,
):
    """1.0 where both distances are under their thresholds (an ignored part counts as 0)."""
    xp = _xp(achieved_goal, desired_goal)
    position, angle = pose_distances(achieved_goal, desired_goal, rotation=rotation)
    position_ok = (
        xp.ones_like(position, dtype=bool) if ignore_position else position < position_threshold
    )
    return (position_ok & (angle < rotation_threshold)).astype(xp.float32)


def pose_reward(
    achieved_goal,
    desired_goal,
    *,
    position_threshold: float,
    rotation_threshold: float,
    ignore_position: bool,
    rotation: str,
    reward_type: str,
):
    """Sparse success - 1, or dense -(10 d_pos + d_rot) (robot-facts B8)."""
    xp = _xp(achieved_goal, desired_goal)
    if reward_type == "sparse":
        return (
            pose_success(
                achieved_goal,
                desired_goal,
                position_threshold=position_threshold,
                rotation_threshold=rotation_threshold,
                ignore_position=ignore_position,
                rotation=rotation,
            )
            - 1.0
        )
    if reward_type == "dense":
        position, angle = pose_distances(achieved_goal, desired_goal, rotation=rotation)
        if ignore_position:
            position = xp.zeros_like(position)
        return -(10.0 * position + angle).astype(xp.float32)
    raise ValueError(f"unknown reward_type {reward_type!r}; expected one of {REWARD_TYPES}")


def pose_goal_fns(position_threshold, rotation_threshold, ignore_position, rotation, reward_type):
    """Returns `(reward_fn, success_fn)` for 7-D pose goals."""
    if reward_type not in REWARD_TYPES:
        raise ValueError(f"unknown reward_type {reward_type!r}; expected one of {REWARD_TYPES}")
    common = dict(
        position_threshold=position_threshold,
        rotation_threshold=rotation_threshold,
        ignore_position=ignore_position,
        rotation=rotation,
    )
    reward_fn = functools.partial(pose_reward, reward_type=reward_type, **common)
    return reward_fn, functools.partial(pose_success, **common)
