"""The networks' inputs of every learner: observation and goal clipped, normalised with the
run's statistics and concatenated (baselines' preprocessing); the CVAE's condition alike, with a
carried-over CVAE's own statistics where it has them, and only the named parts it is told to
condition on (`agent.cvae.condition_on`)."""

import jax.numpy as jnp

from agents.her import normalization


def normalise(config, observation_stats, goal_stats, observation, goal):
    """Clipped, normalised `[observation, goal]`: `[B, O + G]` (baselines' preprocessing)."""
    clip, eps = config.clip_obs, config.norm_eps
    observation = normalization.normalize(
        observation_stats, jnp.clip(observation, -clip, clip), eps, config.norm_clip
    )
    goal = normalization.normalize(goal_stats, jnp.clip(goal, -clip, clip), eps, config.norm_clip)
    return jnp.concatenate([observation, goal], axis=-1)


def preprocess(parts, params, observation, goal):
    """The networks' input from the run's own normaliser statistics (`params`: a
    `PolicyParams`, or a learner's state)."""
    return normalise(parts.config, params.observation_stats, params.goal_stats, observation, goal)


GOAL_RELATIVE = "goal_minus_achieved"


def condition_parts(goal_spec) -> dict[str, tuple[int, int]]:
    """Every part a CVAE may condition on: name -> (offset in the normalised
    `[observation, goal]`, size); `GOAL_RELATIVE` (offset -1) where the task names its achieved
    goal."""
    parts, offset = {}, 0
    for name, size in (*goal_spec.observation_fields, *goal_spec.goal_fields):
        parts[name] = (offset, size)
        offset += size
    if goal_spec.achieved_field is not None:
        parts[GOAL_RELATIVE] = (-1, goal_spec.goal_dim)
    return parts


def condition_size(goal_spec, names: tuple[str, ...]) -> int:
    """The CVAE's condition size when it sees `names` (all: the observation and goal).

    Raises:
        ValueError: a name the task has not, naming those it has.
    """
    if not names:
        return goal_spec.observation_dim + goal_spec.goal_dim
    known = condition_parts(goal_spec)
    for name in names:
        if name not in known:
            raise ValueError(
                f"agent.cvae.condition_on: the task has no part {name!r}; its parts: "
                f"{', '.join(known) or 'none declared'}"
            )
    return sum(known[name][1] for name in names)


def cvae_condition(parts, params, observation, goal):
    """The CVAE's condition: with a carried-over CVAE's own statistics where it has them, and
    only the parts of `agent.cvae.condition_on` where it names them."""
    config = parts.config
    stats = (params.observation_stats, params.goal_stats)
    if params.cvae_stats is not None:
        stats = params.cvae_stats
    full = normalise(config, *stats, observation, goal)
    names = config.cvae.condition_on
    if not names:
        return full
    known = condition_parts(parts.goal_spec)
    pieces = []
    for name in names:
        offset, size = known[name]
        if name == GOAL_RELATIVE:  # both in the goal's normalised scale: the means cancel
            start = known[parts.goal_spec.achieved_field][0]
            achieved = observation[..., start : start + size]
            clip, eps = config.clip_obs, config.norm_eps
            achieved = normalization.normalize(
                stats[1], jnp.clip(achieved, -clip, clip), eps, config.norm_clip
            )
            pieces.append(full[..., -size:] - achieved)
        else:
            pieces.append(full[..., offset : offset + size])
    return jnp.concatenate(pieces, axis=-1)
