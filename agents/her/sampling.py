"""Hindsight Experience Replay sampling (Andrychowicz et al. 2017), as a pure function.

Strategies: `future` replaces the goal, with probability `future_p`, by the achieved goal at a
uniform step in [t + 1, T] of the same episode; `final` by the episode's last achieved goal;
`episode` by the achieved goal at a uniform step in [0, T]; `none` keeps every goal. Rewards
are recomputed with the task's own `reward_fn` (one mechanism with the environment).
"""

from collections.abc import Callable

import jax
import jax.numpy as jnp

from agents.her.replay import ReplayState
from agents.types import Episodes, Transitions


def sample_indices(key, size, batch_size: int, episode_length: int, strategy: str, future_p: float):
    """Draws episode, step and goal-source indices.

    Returns:
        `(episode [B], t [B], goal_t [B], relabelled [B] bool)`; `goal_t` indexes the
        achieved goals ([0, T]) whose value replaces the goal where `relabelled`.
    """
    key_episode, key_t, key_goal, key_relabel = jax.random.split(key, 4)
    length = episode_length
    episode = jax.random.randint(key_episode, (batch_size,), 0, jnp.maximum(size, 1))
    t = jax.random.randint(key_t, (batch_size,), 0, length)
    uniform = jax.random.uniform(key_goal, (batch_size,))
    if strategy == "future":
        # t + 1 + floor(U * (T - t)): uniform over t + 1 .. T (baselines her_sampler.py).
        goal_t = t + 1 + jnp.floor(uniform * (length - t)).astype(jnp.int32)
    elif strategy == "final":
        goal_t = jnp.full((batch_size,), length, jnp.int32)
    elif strategy == "episode":
        goal_t = jnp.floor(uniform * (length + 1)).astype(jnp.int32)
    elif strategy == "none":
        goal_t = t + 1
    else:
        raise ValueError(f"unknown replay strategy {strategy!r}")
    goal_t = jnp.minimum(goal_t, length)
    probability = 0.0 if strategy == "none" else future_p
    relabelled = jax.random.uniform(key_relabel, (batch_size,)) < probability
    return episode, t, goal_t, relabelled


def gather(episodes: Episodes, episode, t, goal_t, relabelled, reward_fn: Callable):
    """Builds `Transitions` from indices into stored episodes."""
    achieved_next = episodes.achieved_goal[episode, t + 1]
    goal = jnp.where(
        relabelled[:, None],
        episodes.achieved_goal[episode, goal_t],
        episodes.desired_goal[episode, t],
    )
    return Transitions(
        observation=episodes.observation[episode, t],
        goal=goal,
        action=episodes.action[episode, t],
        reward=jnp.asarray(reward_fn(achieved_next, goal), jnp.float32),
        next_observation=episodes.observation[episode, t + 1],
        achieved_goal=achieved_next,
        relabelled=relabelled,
        episode=episode,
        step=t,
    )


def sample_transitions(
    key, replay: ReplayState, batch_size: int, strategy: str, future_p: float, reward_fn: Callable
) -> Transitions:
    """Samples `batch_size` relabelled transitions uniformly from the stored episodes."""
    length = replay.episodes.action.shape[1]
    indices = sample_indices(key, replay.size, batch_size, length, strategy, future_p)
    return gather(replay.episodes, *indices, reward_fn)


def sample_from_episodes(
    key, episodes: Episodes, batch_size: int, strategy: str, future_p: float, reward_fn: Callable
) -> Transitions:
    """As `sample_transitions`, from a batch of episodes not (yet) in a replay."""
    count, length = episodes.action.shape[:2]
    indices = sample_indices(key, count, batch_size, length, strategy, future_p)
    return gather(episodes, *indices, reward_fn)
