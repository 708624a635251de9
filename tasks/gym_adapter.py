"""GymGoalEnv: the project's tasks under Gymnasium-Robotics' goal conventions.

Dict observations (`observation`, `achieved_goal`, `desired_goal`), `info["is_success"]`, a
batched `compute_reward(achieved_goal, desired_goal, info)` and truncation at the time limit,
so Gymnasium code (Stable-Baselines3's HER among it) runs unchanged. Needs the `gym` extra.

Importing this module registers every task as a Gymnasium id, `cvae_her/<CamelName>-v0`
(`cvae_her/FetchPush-v0`, `cvae_her/HandEggRotate-v0`, ...; `IDS` maps task names to them),
with its episode length as `max_episode_steps`; `gymnasium.make(id, reward_type="dense")` and
other task settings are passed to the task.
"""

import numpy as np

try:
    import gymnasium as gym
    from gymnasium import spaces
except ImportError as error:  # pragma: no cover - exercised only without the extra
    raise ImportError("tasks.gym_adapter needs gymnasium: pip install 'cvae-her[gym]'") from error

import tasks
from tasks.adapter import GoalEnv


class GymGoalEnv(gym.Env):
    """A registered task as a `gymnasium.Env` with goal-conditioned dict observations.

    Args:
        name: a task name from `tasks.ALL`.
        render_mode: None or "rgb_array" (front camera, 480 x 640).
        **task_kwargs: task settings, as for `tasks.load`.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 25}

    def __init__(self, name: str, render_mode: str | None = None, **task_kwargs):
        if render_mode not in (None, "rgb_array"):
            raise ValueError(f"render_mode must be None or 'rgb_array', got {render_mode!r}")
        self._name = name
        self._task_kwargs = task_kwargs
        self._env = GoalEnv(tasks.load(name, seed=None, **task_kwargs))
        self.render_mode = render_mode
        spec = self._env.goal_spec
        self._spec = spec
        bound = np.inf
        self.observation_space = spaces.Dict(
            {
                "observation": spaces.Box(-bound, bound, (spec.observation_dim,), np.float64),
                "achieved_goal": spaces.Box(-bound, bound, (spec.goal_dim,), np.float64),
                "desired_goal": spaces.Box(-bound, bound, (spec.goal_dim,), np.float64),
            }
        )
        self.action_space = spaces.Box(-1.0, 1.0, (spec.action_dim,), np.float32)
        self._steps = 0
        self._needs_reset = True

    @staticmethod
    def _dict(goal_observation):
        return {
            "observation": goal_observation.observation.astype(np.float64),
            "achieved_goal": goal_observation.achieved_goal.astype(np.float64),
            "desired_goal": goal_observation.desired_goal.astype(np.float64),
        }

    def reset(self, *, seed: int | None = None, options=None):
        super().reset(seed=seed)
        if seed is not None:
            self._env = GoalEnv(tasks.load(self._name, seed=seed, **self._task_kwargs))
        timestep = self._env.reset()
        self._steps = 0
        self._needs_reset = False
        return self._dict(timestep.observation), {"is_success": self._env.is_success}

    def step(self, action):
        """One control step.

        Raises:
            gymnasium.error.ResetNeeded: before the first `reset` or after truncation.
            ValueError: a bad action (shape, NaN, complex).
        """
        if self._needs_reset:
            raise gym.error.ResetNeeded(
                "call reset() before step(): "
                + ("the episode was truncated" if self._steps else "no episode has begun")
            )
        timestep = self._env.step(action)
        self._steps += 1
        truncated = bool(timestep.last())
        self._needs_reset = truncated
        info = {"is_success": self._env.is_success}
        return self._dict(timestep.observation), float(timestep.reward), False, truncated, info

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """Rewards `[...]` for goals `[..., goal_dim]`; `info` is accepted and ignored.

        Raises:
            ValueError: goals whose last axis is not `goal_dim`, or shapes that do not broadcast.
        """
        achieved_goal, desired_goal = self._check_goals(achieved_goal, desired_goal)
        return np.asarray(self._spec.reward_fn(achieved_goal, desired_goal), np.float64)

    def _check_goals(self, achieved_goal, desired_goal):
        achieved_goal = np.asarray(achieved_goal, np.float64)
        desired_goal = np.asarray(desired_goal, np.float64)
        dim = self._spec.goal_dim
        for name, goal in (("achieved_goal", achieved_goal), ("desired_goal", desired_goal)):
            if goal.ndim == 0 or goal.shape[-1] != dim:
                raise ValueError(f"{name} has shape {goal.shape}; goals are [..., {dim}]")
        try:
            np.broadcast_shapes(achieved_goal.shape, desired_goal.shape)
        except ValueError:
            raise ValueError(
                f"achieved_goal {achieved_goal.shape} and desired_goal {desired_goal.shape} "
                "do not broadcast"
            ) from None
        return achieved_goal, desired_goal

    def compute_terminated(self, achieved_goal, desired_goal, info=None):
        achieved_goal, _ = self._check_goals(achieved_goal, desired_goal)
        return np.zeros(achieved_goal.shape[:-1], dtype=bool)

    def compute_truncated(self, achieved_goal, desired_goal, info=None):
        achieved_goal, _ = self._check_goals(achieved_goal, desired_goal)
        return np.zeros(achieved_goal.shape[:-1], dtype=bool)

    def render(self):
        if self.render_mode == "rgb_array":
            return self._env.render()
        return None

    def close(self):
        self._env.close()


def gym_id(name: str) -> str:
    """The Gymnasium id of a task: `fetch_pick_and_place` -> `cvae_her/FetchPickAndPlace-v0`."""
    return "cvae_her/" + "".join(part.capitalize() for part in name.split("_")) + "-v0"


IDS = {name: gym_id(name) for name in tasks.ALL}
for _name, _id in IDS.items():
    if _id not in gym.registry:
        gym.register(
            id=_id,
            entry_point="tasks.gym_adapter:GymGoalEnv",
            max_episode_steps=tasks.episode_length(_name),
            kwargs={"name": _name},
        )
