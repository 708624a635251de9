"""BatchedGoalEnv: many copies of one task stepped together on `mujoco.batch`.

One mechanism: the model, the episode initialisation and the goal sampling are the composer
task's own; each control step calls the task's `apply_action` and `observe` array functions on
`[num_envs, ...]` fields bound from a `mujoco.batch.Batch`, so all copies step in C threads with
no per-copy Python. Stepping is bit-identical to the composer path (tests/test_batched.py).
"""

import mujoco
import mujoco.batch
import numpy as np

import tasks as tasks_lib
from tasks.adapter import GoalObservation, to_goal_observation
from tasks.common import kernels

# The full integration state: what a copy needs to continue bit-identically.
STATE_SPEC = mujoco.mjtState.mjSTATE_INTEGRATION
# Fields the task kernels read or write; derived ones must be bound before the first call.
KERNEL_FIELDS = (
    "qpos",
    "qvel",
    "ctrl",
    "mocap_pos",
    "mocap_quat",
    "xpos",
    "xquat",
    "xmat",
    "site_xpos",
    "site_xmat",
    "sensordata",
)
# Warnings that mean a simulation diverged (MuJoCo then resets that copy's data).
_DIVERGENCE_WARNINGS = [
    int(mujoco.mjtWarning.mjWARN_BADQACC),
    int(mujoco.mjtWarning.mjWARN_BADQVEL),
    int(mujoco.mjtWarning.mjWARN_BADQPOS),
]


class PhysicsDivergenceError(RuntimeError):
    """Some copies' physics diverged; `env_ids` names them. The other copies are intact."""

    def __init__(self, env_ids, message):
        super().__init__(f"physics diverged in environments {list(env_ids)}: {message}")
        self.env_ids = np.asarray(env_ids)


class BatchFields:
    """MjData-like attribute access to a batch's live `[num_envs, ...]` arrays."""

    def __init__(self, batch, names):
        for name in names:
            setattr(self, name, batch.bind(name))


class BatchedGoalEnv:
    """`num_envs` copies of task `name` in lockstep, fixed-length episodes.

    Args:
        name: a task name from `tasks.ALL`.
        num_envs: number of copies.
        seed: seeds the composer task's `random_state` (initial states and goals).
        num_threads: threads of the batch (0: all CPUs).
        **task_kwargs: task settings, as for `tasks.load`.

    Raises:
        ValueError: bad `num_envs` or `num_threads`, unknown task name, bad task settings.
    """

    def __init__(
        self,
        name: str,
        num_envs: int,
        seed: int | None = None,
        num_threads: int = 0,
        **task_kwargs,
    ):
        if int(num_envs) != num_envs or num_envs < 1:
            raise ValueError(f"num_envs must be a positive integer, got {num_envs}")
        if int(num_threads) != num_threads or num_threads < 0:
            raise ValueError(f"num_threads must be a non-negative integer, got {num_threads}")
        self._env = tasks_lib.load(name, seed=seed, **task_kwargs)
        self._task = self._env.task
        self._physics = self._env.physics
        self._model = self._physics.model.ptr
        self._num_envs = int(num_envs)
        self._batch = mujoco.batch.Batch(self._model, self._num_envs, int(num_threads))
        if self._batch.nstate != mujoco.mj_stateSize(self._model, STATE_SPEC):
            raise RuntimeError("mujoco.batch state rows are not mjSTATE_INTEGRATION rows")
        self.data = BatchFields(self._batch, KERNEL_FIELDS)
        self._substeps = self._task.physics_steps_per_control_step
        self._spec = self._task.goal_spec
        self._step_count: int | None = None
        self._warnings = self._batch.warning[:, _DIVERGENCE_WARNINGS, 1].copy()

    # --- properties ----------------------------------------------------------------------

    @property
    def goal_spec(self):
        return self._spec

    @property
    def num_envs(self) -> int:
        return self._num_envs

    @property
    def num_threads(self) -> int:
        return self._batch.nthread

    @property
    def task(self):
        return self._task

    @property
    def random_state(self) -> np.random.RandomState:
        """The composer task's random state (start states and goals); save it to resume."""
        return self._env.random_state

    @property
    def batch(self) -> mujoco.batch.Batch:
        return self._batch

    @property
    def model(self) -> mujoco.MjModel:
        return self._model

    @property
    def step_count(self) -> int | None:
        """Steps taken in the current episode (None before the first reset)."""
        return self._step_count

    # --- episodes ------------------------------------------------------------------------

    def sample_initial_states(self, count: int) -> np.ndarray:
        """Runs the composer task's episode initialisation `count` times.

        Returns:
            [count, nstate] float64 integration states (mjSTATE_INTEGRATION rows).
        """
        physics = self._physics
        random_state = self._env.random_state
        states = np.empty((count, self._batch.nstate))
        entities = list(self._task.root_entity.iter_entities())
        for index in range(count):
            with physics.reset_context():
                self._task.initialize_episode(physics, random_state)
                for entity in entities:
                    entity.initialize_episode(physics, random_state)
            mujoco.mj_getState(self._model, physics.data.ptr, states[index], STATE_SPEC)
        return states

    def reset(self, initial_states: np.ndarray | None = None) -> GoalObservation:
        """Starts a new episode in every copy.

        Args:
            initial_states: optional [num_envs, nstate] states to start from (for example the
                states of composer environments); by default drawn by the task.

        Returns:
            GoalObservation of [num_envs, ...] float32 arrays.
        """
        if initial_states is None:
            initial_states = self.sample_initial_states(self._num_envs)
        initial_states = np.asarray(initial_states, dtype=np.float64)
        if initial_states.shape != self._batch.state.shape:
            raise ValueError(
                f"initial_states has shape {initial_states.shape}, "
                f"expected {self._batch.state.shape}"
            )
        self._batch.state[...] = initial_states
        self._call(self._batch.forward, stage=self._task.observation_stage)
        self._step_count = 0
        return self.observe()

    def get_states(self) -> np.ndarray:
        """[num_envs, nstate] copies of the current integration states."""
        return self._batch.state.copy()

    def observe(self) -> GoalObservation:
        return to_goal_observation(*self._task.observe(self.data))

    def step(self, action) -> tuple[GoalObservation, np.ndarray, np.ndarray]:
        """Steps every copy by one control step.

        Args:
            action: [num_envs, action_dim]; clipped to [-1, 1].

        Returns:
            `(observation, reward [num_envs] float32, is_success [num_envs] float32)`.

        Raises:
            ValueError: wrong shape or NaN/inf entries (nothing is stepped).
            RuntimeError: the episode is over (or never started): call `reset()`.
            PhysicsDivergenceError: some copies diverged; they are named.
        """
        action = kernels.validate_action(action, self._spec.action_dim, (self._num_envs,))
        if self._step_count is None or self._step_count >= self._spec.episode_length:
            raise RuntimeError(
                f"episode of {self._spec.episode_length} steps is over; call reset() first"
            )
        self._task.apply_action(self.data, action)
        self._call(self._batch.step, nstep=self._substeps, stage=self._task.observation_stage)
        self._step_count += 1
        observation = self.observe()
        reward = np.asarray(
            self._spec.reward_fn(observation.achieved_goal, observation.desired_goal), np.float32
        )
        success = np.asarray(
            self._spec.success_fn(observation.achieved_goal, observation.desired_goal), np.float32
        )
        return observation, reward, success

    def _call(self, method, **kwargs):
        try:
            method(**kwargs)
        except mujoco.batch.SimulationError as error:
            self._step_count = None
            raise PhysicsDivergenceError(error.ids, str(error)) from error
        warnings = self._batch.warning[:, _DIVERGENCE_WARNINGS, 1]
        rose = warnings > self._warnings
        self._warnings = warnings.copy()
        if rose.any():
            self._step_count = None
            bad = np.flatnonzero(rose.any(axis=1))
            raise PhysicsDivergenceError(bad, "unstable simulation (bad qacc, qvel or qpos)")

    def render(self, env_index: int = 0, height: int = 480, width: int = 640, camera="front"):
        """An RGB frame of one copy, through the composer physics (its state is overwritten)."""
        physics = self._physics
        mujoco.mj_setState(self._model, physics.data.ptr, self._batch.state[env_index], STATE_SPEC)
        physics.forward()
        return physics.render(height=height, width=width, camera_id=camera)
