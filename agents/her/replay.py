"""Replay of whole episodes in device arrays (a ring buffer), as pure functions."""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from agents.types import Episodes


class ReplayState(NamedTuple):
    """Episode storage.

    Attributes:
        episodes: `Episodes` with a leading capacity axis [N, ...].
        size: [] int32 number of stored episodes (<= N).
        insert_index: [] int32 next slot to write.
    """

    episodes: Episodes
    size: jax.Array
    insert_index: jax.Array

    @property
    def capacity(self) -> int:
        return self.episodes.action.shape[0]


def init_replay(
    capacity: int, episode_length: int, observation_dim: int, goal_dim: int, action_dim: int
) -> ReplayState:
    """An empty replay of `capacity` episodes of `episode_length` steps."""
    if capacity < 1:
        raise ValueError(f"replay capacity must be at least one episode, got {capacity}")
    length = episode_length
    episodes = Episodes(
        observation=jnp.zeros((capacity, length + 1, observation_dim), jnp.float32),
        achieved_goal=jnp.zeros((capacity, length + 1, goal_dim), jnp.float32),
        desired_goal=jnp.zeros((capacity, length, goal_dim), jnp.float32),
        action=jnp.zeros((capacity, length, action_dim), jnp.float32),
    )
    return ReplayState(episodes, jnp.zeros((), jnp.int32), jnp.zeros((), jnp.int32))


def add(replay: ReplayState, new: Episodes) -> ReplayState:
    """Writes a batch of B episodes, overwriting the oldest when full (B <= capacity)."""
    count = new.action.shape[0]
    slots = (replay.insert_index + jnp.arange(count)) % replay.capacity
    episodes = jax.tree.map(lambda store, x: store.at[slots].set(x), replay.episodes, new)
    return ReplayState(
        episodes,
        jnp.minimum(replay.size + count, replay.capacity).astype(jnp.int32),
        ((replay.insert_index + count) % replay.capacity).astype(jnp.int32),
    )
