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
    """

    observation_dim: int
    goal_dim: int
    action_dim: int
    episode_length: int
    reward_fn: Callable
    success_fn: Callable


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
