"""Starting a run from other runs: `load_policy_into` (`--init-from`: a saved policy's networks,
targets and normaliser) and `load_cvae_into` (`--agent.cvae.init-from`: one saved CVAE, or
several fused), each through the feature map of the two tasks' named observation parts when
the source ran another task (`source_feature_map`, `agents.carry`)."""

import dataclasses
import json
import pathlib

import jax
import jax.numpy as jnp
import numpy as np

from agents import carry
from agents.her import normalization
from experiments import io
from experiments.agent import Agent
from experiments.checkpoints import saved_learner
from experiments.config import env_kwargs


def load_policy_into(state, path: pathlib.Path, learner, task: str | None = None) -> object:
    """Copies the networks, targets and normaliser of a saved run (`learner.policy_fields`)
    into `state`; the saved run must have been trained by the same learner. A run of another
    task with other parts (`GoalSpec.observation_fields`) is carried through their feature map
    (`agents.carry`); `task` names this run's task in messages."""
    payload = io.load_checkpoint(io.resolve_checkpoint(path))
    saved = payload["state"]
    if not isinstance(saved, io.SavedTree):
        raise io.CheckpointError(f"checkpoint {path} holds no training state")
    source = saved_learner(payload.get("config"))
    if source != learner.name:
        raise ValueError(
            f"--init-from {path}: trained by --learner {source}, this run is {learner.name}"
        )
    sizes = saved_sizes(saved)
    fmap = source_feature_map(
        payload.get("config"), sizes, learner.goal_spec, task, f"--init-from {path}"
    )
    # Only the policy's parts: the source may have had a CVAE, or none, whatever this run has.
    restored = {}
    for field in learner.policy_fields:
        part = saved.subtree(f".{field}")
        if fmap is not None and field in ("observation_stats", "goal_stats"):
            part = carry.carry_stats(part, getattr(fmap, field.split("_")[0]))
        elif fmap is not None:
            part = carry.carry_params(part, fmap.condition_rows(), sum(fmap.source_dims))
        restored[field] = io.restore_like(getattr(state, field), part, f"{field} of {path}")
    return state._replace(**restored)


def saved_sizes(saved) -> tuple[int | None, int | None]:
    """(observation, goal) sizes of a saved training state, from its normaliser statistics."""
    tree = saved.as_dict()
    sizes = []
    for name in ("observation_stats", "goal_stats"):
        total = tree.get(f".{name}.total")
        sizes.append(None if total is None else int(np.shape(total)[-1]))
    return tuple(sizes)


def source_feature_map(saved_config, sizes, goal_spec, task: str | None, what: str):
    """How a saved network's inputs map onto this run's task: None when they are the same
    (same task, or same sizes and parts), else the `FeatureMap` of the two tasks.

    Raises:
        ValueError: naming both tasks and their sizes, when no feature transform maps one
            onto the other.
    """
    from tasks.adapter import feature_map

    here = (goal_spec.observation_dim, goal_spec.goal_dim)
    config = saved_config if isinstance(saved_config, dict) else {}
    source_task = config.get("task")
    if None in sizes or (tuple(sizes) == here and source_task in (None, task)):
        return None
    if source_task is None:
        raise ValueError(
            f"{what}: trained on a task of observation {sizes[0]}, goal {sizes[1]} that it does "
            f"not name; this run's task has observation {here[0]}, goal {here[1]}"
        )
    import tasks

    source_spec = tasks.load(source_task, **env_kwargs(config)).task.goal_spec
    try:
        fmap = feature_map(source_spec, goal_spec, source_task, task or "this run's task")
    except ValueError as error:
        raise ValueError(f"{what}: {error}") from None
    if fmap.identity:
        return None
    print(f"{what}: carried through the feature map {fmap.describe()}", flush=True)
    return fmap


def load_cvae_into(state, agent: Agent, paths, task: str | None = None):
    """Replaces the run's CVAE with the ones saved by other runs (`cvae.npz` or its run dir):
    one, or several fused (`agent.cvae.fusion`, agents/cvae/fusion.py).

    A CVAE keeps the normaliser statistics of the run that trained it: its conditions are built
    with them (the new run's own statistics start afresh and describe other data); a fused one
    takes its members' pooled statistics. A CVAE of another task with other parts is carried
    through their feature map (`agents.carry`).
    """

    from agents.cvae import fusion
    from agents.cvae.learning import load_cvae, make_cvae

    if agent.learner.cvae is None:
        raise ValueError("agent.cvae.init_from needs --agent.cvae.enabled")
    paths = [paths] if isinstance(paths, str | pathlib.Path) else list(paths)
    run_cvae = agent.learner.cvae
    spec = agent.learner.goal_spec
    member_cvae = run_cvae
    if len(paths) > 1:
        single = dataclasses.replace(run_cvae.config, init_from=())
        member_cvae = make_cvae(single, run_cvae.condition_dim, run_cvae.action_dim)
    members = []
    for path in map(pathlib.Path, paths):
        if path.is_dir():
            path = path / "checkpoints" / io.CVAE
        what = f"agent.cvae.init_from {path}"
        maps = []

        def feature_map_of(normalizer, path=path, what=what, maps=maps):
            sizes = tuple(int(np.shape(normalizer.as_dict()[f"[{i}].total"])[-1]) for i in (0, 1))
            config_path = path.parent.parent / "config.json"
            saved_config = json.loads(config_path.read_text()) if config_path.exists() else None
            maps.append(source_feature_map(saved_config, sizes, spec, task, what))
            if maps[-1] is not None and run_cvae.config.condition_on:
                raise ValueError(
                    f"{what}: a CVAE conditioned on named parts (agent.cvae.condition_on) is "
                    "carried within its task only, not through a feature map to another"
                )
            return maps[-1]

        cvae_state, normalizer = load_cvae(path, member_cvae, feature_map_of)
        if normalizer is None:
            raise ValueError(f"CVAE {path} was saved without its normaliser statistics")
        stats = io.restore_like(state.cvae_stats, normalizer, f"normaliser statistics of {path}")
        members.append((path, cvae_state, stats, maps[0] if maps else None))
    if len(members) == 1:
        return state._replace(cvae_state=members[0][1], cvae_stats=members[0][2])
    eps = agent.config.norm_eps
    pooled = fusion.pooled_statistics([stats for _, _, stats, _ in members])
    affine = fusion.member_affine([stats for _, _, stats, _ in members], pooled, eps)
    stacked = jax.tree.map(lambda *x: jnp.stack(x), *[m[1].params for m in members])
    pooled = jax.tree.map(lambda t, v: jnp.asarray(v, t.dtype), state.cvae_stats, pooled)
    if run_cvae.config.fusion == "ensemble":
        params = {"members": stacked, "scale": affine[0], "shift": affine[1]}
        return state._replace(cvae_state=run_cvae.with_params(params), cvae_stats=pooled)
    conditions = np.stack(
        [member_conditions(path, fmap, pooled, agent.config) for path, _, _, fmap in members]
    )
    cvae_state, metrics = fusion.distill(
        run_cvae.config,
        run_cvae.action_dim,
        stacked,
        conditions,
        affine,
        jax.random.PRNGKey(0),
        run_cvae.config.distill_steps,
        run_cvae.config.batch_size or 256,
    )
    summary = ", ".join(f"{key} {value:.3f}" for key, value in metrics.items())
    print(f"distilled {len(members)} CVAEs: {summary}", flush=True)
    return state._replace(cvae_state=cvae_state, cvae_stats=pooled)


def member_conditions(cvae_path: pathlib.Path, fmap, pooled, config, rows: int = 4096):
    """[rows, O + G] states of a CVAE's own run (from its replay in `latest.npz`) in this run's
    layout (parts of this task the member's lacks at the pooled mean), normalised with the
    pooled statistics: what the distilled CVAE learns the member's actions on."""
    latest = cvae_path.parent / io.LATEST
    payload = io.load_checkpoint(latest, required=("replay_episodes",))
    episodes = payload["replay_episodes"].as_dict()
    observation = np.asarray(episodes[".observation"])[:, :-1]
    goal = np.asarray(episodes[".desired_goal"])
    observation = observation.reshape(-1, observation.shape[-1])
    goal = goal.reshape(-1, goal.shape[-1])
    pick = np.random.default_rng(0).integers(0, len(observation), rows)
    parts = []
    for values, stats, index in (
        (observation[pick], pooled[0], None if fmap is None else fmap.observation),
        (goal[pick], pooled[1], None if fmap is None else fmap.goal),
    ):
        if index is not None:
            mean = np.asarray(normalization.mean_std(stats, config.norm_eps)[0])
            values = np.where(index >= 0, values[:, np.maximum(index, 0)], mean)
        parts.append(normalization.normalize(stats, values, config.norm_eps, config.norm_clip))
    return np.concatenate(parts, axis=-1)
