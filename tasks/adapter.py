"""GoalEnv: a dm_env view of a task with goal-conditioned observations and its GoalSpec, and
the task feature transforms between tasks (`tasks.common.features`, re-exported here)."""

from typing import NamedTuple

import dm_env
import numpy as np
from dm_env import specs

from tasks.base import GoalTask
from tasks.common import kernels
from tasks.common.features import (  # noqa: F401  (the feature transforms of every task)
    FeatureMap,
    feature_map,
    from_shared,
    shared_space,
    to_shared,
)
from tasks.common.goals import GoalSpec


class GoalObservation(NamedTuple):
    """Observation of a goal-conditioned task (float32; leading batch axes allowed).

    Attributes:
        observation: [..., observation_dim] the task's state features (order: the task's doc).
        achieved_goal: [..., goal_dim] what the agent's state achieves now.
        desired_goal: [..., goal_dim] the episode's goal.
    """

    observation: np.ndarray
    achieved_goal: np.ndarray
    desired_goal: np.ndarray


def to_goal_observation(observation, achieved_goal, desired_goal) -> GoalObservation:
    """Packs float64 simulation arrays into a float32 GoalObservation."""
    return GoalObservation(
        np.asarray(observation, np.float32),
        np.asarray(achieved_goal, np.float32),
        np.asarray(desired_goal, np.float32),
    )


class GoalEnv(dm_env.Environment):
    """Wraps a composer environment of a `GoalTask`.

    Observations are `GoalObservation`s, actions live in [-1, 1] (clipped), and episodes end at
    the time limit only, with `LAST` and discount 1. `is_success` holds the success of the
    latest observation.

    Args:
        env: a `composer.Environment` built by `tasks.load`.

    Raises:
        ValueError: the environment's task is not a `GoalTask`.
    """

    def __init__(self, env):
        if not isinstance(getattr(env, "task", None), GoalTask):
            raise ValueError(f"GoalEnv needs a composer environment of a GoalTask, got {env!r}")
        self._env = env
        self._task: GoalTask = env.task
        self._spec = self._task.goal_spec
        self.is_success = 0.0
        self._needs_reset = True
        self._started = False
        self._steps = 0

    @property
    def goal_spec(self) -> GoalSpec:
        return self._spec

    @property
    def task(self) -> GoalTask:
        return self._task

    @property
    def physics(self):
        return self._env.physics

    @property
    def environment(self):
        """The wrapped composer environment."""
        return self._env

    def _convert(self, timestep: dm_env.TimeStep) -> dm_env.TimeStep:
        obs = timestep.observation
        self.is_success = float(obs["is_success"])
        goal_observation = to_goal_observation(
            obs["observation"], obs["achieved_goal"], obs["desired_goal"]
        )
        reward = None if timestep.reward is None else np.float32(timestep.reward)
        discount = None if timestep.discount is None else np.float32(timestep.discount)
        return timestep._replace(observation=goal_observation, reward=reward, discount=discount)

    def reset(self) -> dm_env.TimeStep:
        self._needs_reset = False
        self._started = True
        self._steps = 0
        return self._convert(self._env.reset())

    def step(self, action) -> dm_env.TimeStep:
        """Steps one control step.

        After the last step of an episode, a step starts the next one (dm_env's contract).

        Raises:
            RuntimeError: before the first `reset` (the action would be dropped), as
                `BatchedGoalEnv.step` does.
            ValueError: wrong action shape or NaN/inf entries (nothing is stepped).
        """
        if not self._started:
            raise RuntimeError("GoalEnv.step before the first reset(): call reset() first")
        action = kernels.validate_action(action, self._spec.action_dim)
        if self._needs_reset:
            return self.reset()
        timestep = self._convert(self._env.step(action))
        self._steps += 1
        if timestep.last():
            if self._steps != self._spec.episode_length:
                raise RuntimeError(
                    f"episode ended after {self._steps} steps, expected {self._spec.episode_length}"
                )
            self._needs_reset = True
        return timestep

    def observation_spec(self) -> GoalObservation:
        spec = self._spec
        return GoalObservation(
            specs.Array((spec.observation_dim,), np.float32, "observation"),
            specs.Array((spec.goal_dim,), np.float32, "achieved_goal"),
            specs.Array((spec.goal_dim,), np.float32, "desired_goal"),
        )

    def action_spec(self) -> specs.BoundedArray:
        dim = self._spec.action_dim
        return specs.BoundedArray((dim,), np.float32, -1.0, 1.0, "action")

    def reward_spec(self):
        return specs.Array((), np.float32, "reward")

    def discount_spec(self):
        return specs.BoundedArray((), np.float32, 0.0, 1.0, "discount")

    def render(self, height: int = 480, width: int = 640, camera_id="front") -> np.ndarray:
        """An RGB frame `[height, width, 3]` uint8 from one of the scene's cameras."""
        return self._env.physics.render(height=height, width=width, camera_id=camera_id)

    def close(self):
        self._env.close()
