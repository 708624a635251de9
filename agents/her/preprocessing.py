"""The networks' inputs of every learner: observation and goal clipped, normalised with the
run's statistics and concatenated (baselines' preprocessing); the CVAE's condition alike, with a
carried-over CVAE's own statistics where it has them."""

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


def cvae_condition(parts, params, observation, goal):
    """The CVAE's condition: with a carried-over CVAE's own statistics where it has them."""
    if params.cvae_stats is None:
        return preprocess(parts, params, observation, goal)
    return normalise(parts.config, *params.cvae_stats, observation, goal)
