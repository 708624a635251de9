"""GoalTask: the goal-conditioned contract every task of the project follows.

A GoalTask owns its MJCF model, its episode initialisation and its goal sampling (the goal is
written into the simulation state, on a mocap marker), and routes the per-step logic through
two pure array functions, `apply_action(data, action)` and `observe(data)`, that the batched
environment calls too.
"""

import abc

import mujoco
import numpy as np
from dm_control import composer
from dm_control.composer.observation import observable
from dm_env import specs

from tasks.common import kernels
from tasks.common.goals import GoalSpec

OBSERVATION_KEYS = ("observation", "achieved_goal", "desired_goal")


class GoalTask(composer.Task, abc.ABC):
    """A composer task with a fixed episode length and goal-conditioned observations.

    Subclasses build their entities in `__init__` (then call `_init_goal_task`), resolve the
    model's indices in `after_compile`, and implement `apply_action`, `observe` and
    `initialize_episode`.
    """

    def _init_goal_task(
        self, *, episode_length: int, control_timestep: float, physics_timestep: float
    ):
        if int(episode_length) != episode_length or episode_length < 1:
            raise ValueError(f"episode_length must be a positive integer, got {episode_length}")
        self._episode_length = int(episode_length)
        self.set_timesteps(control_timestep=control_timestep, physics_timestep=physics_timestep)
        self._cache = None
        self._forward_before_observing = False
        self._task_observables = {}
        for key in OBSERVATION_KEYS + ("is_success",):
            obs = observable.Generic(self._make_reader(key))
            obs.enabled = True
            self._task_observables[key] = obs

    # --- the contract --------------------------------------------------------------------

    @property
    @abc.abstractmethod
    def goal_spec(self) -> GoalSpec:
        """What agents know about this task (valid after construction)."""

    @abc.abstractmethod
    def apply_action(self, data, action: np.ndarray) -> None:
        """Writes a validated action `[..., action_dim]` into `data`'s controls and mocaps."""

    @abc.abstractmethod
    def observe(self, data):
        """Returns `(observation, achieved_goal, desired_goal)` arrays `[..., dim]` from `data`."""

    # --- shared behaviour ----------------------------------------------------------------

    @property
    def episode_length(self) -> int:
        return self._episode_length

    @property
    def video_camera(self) -> str:
        """The scene camera that videos of this task use by default."""
        return "front"

    @property
    def observation_stage(self) -> int:
        """The mjtStage computed after each step for the observation: mjSTAGE_VEL, or
        mjSTAGE_ACC when it reads acceleration-stage sensors (touch). Both step paths use it."""
        return mujoco.mjtStage.mjSTAGE_VEL

    @property
    def time_limit(self) -> float:
        """A limit half a step past the last step, so float error never adds or drops one."""
        return (self._episode_length - 0.5) * self.control_timestep

    @property
    def task_observables(self):
        return self._task_observables

    def action_spec(self, physics):
        dim = self.goal_spec.action_dim
        return specs.BoundedArray((dim,), np.float64, -np.ones(dim), np.ones(dim), name="action")

    def _observed(self, physics):
        if self._forward_before_observing:
            # dm_control's reset ends with a forward pass without actuation; contact forces
            # (touch) must include the servos, as mujoco.batch's forward has them.
            self._forward_before_observing = False
            mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
        if self._cache is None:
            observation, achieved, desired = self.observe(physics.data)
            success = self.goal_spec.success_fn(achieved, desired)
            self._cache = {
                "observation": observation,
                "achieved_goal": achieved,
                "desired_goal": desired,
                "is_success": np.asarray(success, np.float64),
            }
        return self._cache

    def _make_reader(self, key):
        return lambda physics: self._observed(physics)[key].copy()

    def initialize_episode(self, physics, random_state):
        self._cache = None
        self._forward_before_observing = self.observation_stage == mujoco.mjtStage.mjSTAGE_ACC

    def before_step(self, physics, action, random_state):
        action = kernels.validate_action(action, self.goal_spec.action_dim)
        self._cache = None
        self.apply_action(physics.data, action)

    def after_step(self, physics, random_state):
        # The environment steps with plain mj_step (legacy_step=False), which leaves derived
        # fields one substep behind; bring positions, velocities and sensors up to the new
        # state, as mujoco.batch does with stage=mjSTAGE_VEL, so both paths observe alike.
        # Touch sensors need the contact forces of the new state: mj_forward (mjSTAGE_ACC).
        if self.observation_stage == mujoco.mjtStage.mjSTAGE_ACC:
            mujoco.mj_forward(physics.model.ptr, physics.data.ptr)
        else:
            mujoco.mj_step1(physics.model.ptr, physics.data.ptr)
        self._cache = None

    def get_reward(self, physics):
        observed = self._observed(physics)
        return float(self.goal_spec.reward_fn(observed["achieved_goal"], observed["desired_goal"]))

    def get_discount(self, physics):
        # Episodes end at the time limit only: never cut the bootstrap.
        return 1.0
