"""Which transitions the CVAE learns from, and with what weight (one mechanism with HER).

A transition (s_t, a_t, g) is part of a successful run for g when the episode's achieved goal
meets g at some later step t' in [t + 1, T] (by the task's own `success_fn`). That covers
episodes that reached their own goal and every `future` hindsight goal alike (for those
t' = the relabelling step by construction). The dense-reward variant weights every transition
by normalised exp(temperature x discounted return-to-go) under the task's `reward_fn`.
"""

import jax
import jax.numpy as jnp

from agents.types import Episodes


def reached_later(episodes: Episodes, episode, step, goal, success_fn):
    """Whether and when the transition's goal is reached later in its episode.

    Args:
        episodes: stored episodes [N, ...].
        episode, step: [B] indices of the transitions.
        goal: [B, G] their (relabelled) goals.
        success_fn: the task's `(achieved [..., G], desired [..., G]) -> [...]`.

    Returns:
        `(reached [B] bool, steps_to_goal [B] int32)`, the steps from t to the first t' > t
        where the goal is met (0 where never).
    """
    achieved = episodes.achieved_goal[episode]  # [B, T + 1, G]
    success = success_fn(achieved, goal[:, None, :]) > 0  # [B, T + 1]
    later = jnp.arange(achieved.shape[1])[None, :] > step[:, None]
    hits = success & later
    reached = hits.any(axis=-1)
    first = jnp.argmax(hits, axis=-1)
    return reached, jnp.where(reached, first - step, 0).astype(jnp.int32)


def return_to_go(episodes: Episodes, episode, step, goal, reward_fn, discount: float):
    """Discounted return from step t on, for the transition's goal, [B]."""
    achieved = episodes.achieved_goal[episode][:, 1:]  # rewards r_t' = r(ag_{t'+1}, g)
    rewards = reward_fn(achieved, goal[:, None, :])  # [B, T]
    steps = jnp.arange(rewards.shape[1])[None, :]
    exponent = jnp.maximum(steps - step[:, None], 0)
    mask = steps >= step[:, None]
    return jnp.sum(jnp.where(mask, rewards * discount**exponent, 0.0), axis=-1)


def transition_weights(config, episodes, episode, step, goal, success_fn, reward_fn, discount):
    """CVAE weights [B] (mean 1 over the kept transitions), by `config.data`."""
    if config.data == "reached":
        reached, steps_to_goal = reached_later(episodes, episode, step, goal, success_fn)
        weights = reached.astype(jnp.float32)
        if config.time_decay > 0:
            weights = weights * jnp.exp(-config.time_decay * (steps_to_goal - 1))
        return weights
    if config.data == "all_weighted":
        returns = return_to_go(episodes, episode, step, goal, reward_fn, discount)
        logits = config.weight_temperature * returns
        return jax.nn.softmax(logits) * returns.shape[0]
    raise ValueError(f"unknown CVAE data setting {config.data!r}")
