"""GymGoalEnv: the project's tasks under Gymnasium-Robotics' goal conventions.

Dict observations (`observation`, `achieved_goal`, `desired_goal`), `info["is_success"]`, a
batched `compute_reward(achieved_goal, desired_goal, info)` and truncation at the time limit,
so Gymnasium code (Stable-Baselines3's HER among it) runs unchanged. Needs the `gym` extra.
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
        return self._dict(timestep.observation), {"is_success": self._env.is_success}

    def step(self, action):
        timestep = self._env.step(action)
        self._steps += 1
        truncated = bool(timestep.last())
        info = {"is_success": self._env.is_success}
        return self._dict(timestep.observation), float(timestep.reward), False, truncated, info

    def compute_reward(self, achieved_goal, desired_goal, info=None):
        """Rewards `[...]` for goals `[..., goal_dim]`; `info` is accepted and ignored."""
        return np.asarray(self._spec.reward_fn(achieved_goal, desired_goal), np.float64)

    def compute_terminated(self, achieved_goal, desired_goal, info=None):
        return np.zeros(np.shape(achieved_goal)[:-1], dtype=bool)

    def compute_truncated(self, achieved_goal, desired_goal, info=None):
        return np.zeros(np.shape(achieved_goal)[:-1], dtype=bool)

    def render(self):
        if self.render_mode == "rgb_array":
            return self._env.render()
        return None

    def close(self):
        self._env.close()
