"""Array containers shared by the agents."""

from typing import NamedTuple

import jax


class Episodes(NamedTuple):
    """A batch of whole episodes, the unit the replay stores.

    Attributes:
        observation: [B, T + 1, observation_dim] float32, the last one after the final step.
        achieved_goal: [B, T + 1, goal_dim] float32.
        desired_goal: [B, T, goal_dim] float32 (constant within an episode).
        action: [B, T, action_dim] float32, in [-1, 1].
    """

    observation: jax.Array
    achieved_goal: jax.Array
    desired_goal: jax.Array
    action: jax.Array


class Transitions(NamedTuple):
    """A batch of (relabelled) transitions for the learner.

    Attributes:
        observation: [B, observation_dim] float32.
        goal: [B, goal_dim] float32, the desired goal after relabelling.
        action: [B, action_dim] float32.
        reward: [B] float32, recomputed by the task's reward function for `goal`.
        next_observation: [B, observation_dim] float32.
        achieved_goal: [B, goal_dim] float32, achieved goal after the step (t + 1).
        relabelled: [B] bool, whether the goal was replaced.
        episode: [B] int32 index of the episode in its store.
        step: [B] int32 step t of the transition.
    """

    observation: jax.Array
    goal: jax.Array
    action: jax.Array
    reward: jax.Array
    next_observation: jax.Array
    achieved_goal: jax.Array
    relabelled: jax.Array
    episode: jax.Array
    step: jax.Array
