"""Goal-conditioned manipulation tasks as dm_control composer tasks.

`load(name, seed)` builds a registered task as a `composer.Environment`; `ALL` lists the names.
"""

import os

# Off-screen rendering through Mesa's EGL unless the user chose a backend; dm_control reads
# this when it is first imported.
os.environ.setdefault("MUJOCO_GL", "egl")
if os.environ["MUJOCO_GL"] == "egl":
    os.environ.setdefault("PYOPENGL_PLATFORM", "egl")

from typing import TYPE_CHECKING  # noqa: E402

import numpy as np  # noqa: E402

if TYPE_CHECKING:
    from dm_control import composer

# The task modules (and with them dm_control and mujoco) load on first use of the registry, so
# that `tasks.common.goals` (GoalSpec, the reward functions) and `tasks.goal_settings` import
# without them: a learner needs no physics.
_REGISTRY_NAMES = ("ALL", "TAGS", "names_by_tag", "fetch", "hand")


def _registry():
    import importlib

    fetch = importlib.import_module("tasks.fetch")  # registers the tasks
    hand = importlib.import_module("tasks.hand")
    registry = importlib.import_module("tasks.common.registry")

    globals().update(
        ALL=registry.names(),
        TAGS=registry.tags(),
        names_by_tag=registry.names_by_tag,
        fetch=fetch,
        hand=hand,
    )
    return registry


def __getattr__(name: str):
    if name in _REGISTRY_NAMES:
        _registry()
        return globals()[name]
    raise AttributeError(f"module 'tasks' has no attribute {name!r}")


def episode_length(name: str) -> int:
    """Control steps per episode of task `name` without building it: 50 for the Fetch tasks
    and hand_reach, 100 for the hand's manipulation tasks (each task's
    `GoalSpec.episode_length`; a test checks every task against it)."""
    return 50 if name.startswith("fetch_") or name == "hand_reach" else 100


def make_task(name: str, **kwargs):
    """Builds the registered task `name` (a `GoalTask`) with keyword overrides.

    Raises:
        ValueError: unknown name (the message lists close matches) or a bad setting.
    """
    registry = _registry()
    registry.check_settings(name, kwargs)  # a TypeError while building is the task's own bug
    return registry.constructor(name)(**kwargs)


def load(name: str, seed: int | None = None, **kwargs) -> "composer.Environment":
    """Builds task `name` as a composer environment with dict observations.

    Args:
        name: a name from `ALL`.
        seed: seeds composer's `random_state` (object starts and goals).
        **kwargs: task settings, e.g. `reward_type="dense"` or `prop=MyProp()`.

    Raises:
        ValueError: unknown name (the message lists close matches), a bad seed or setting.
    """
    if not (
        seed is None
        or isinstance(seed, np.random.RandomState)
        or (isinstance(seed, (int, np.integer)) and not isinstance(seed, bool) and seed >= 0)
    ):
        raise ValueError(f"seed must be None or a non-negative integer, got {seed!r}")
    from dm_control import composer

    task = make_task(name, **kwargs)
    return composer.Environment(
        task,
        time_limit=task.time_limit,
        random_state=seed,
        strip_singleton_obs_buffer_dim=True,
        raise_exception_on_physics_error=True,
        # The model never changes between episodes: compile (and settle the arm) once.
        recompile_mjcf_every_episode=False,
        # Plain mj_step per substep (GoalTask.after_step brings the derived fields up to date).
        legacy_step=False,
    )
