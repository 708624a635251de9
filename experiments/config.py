"""The training run's configuration: one frozen dataclass, turned into the CLI by tyro."""

import dataclasses
import math
import pathlib
from collections.abc import Mapping
from typing import Literal

from agents.ddpg_her.config import DDPGConfig
from agents.learner import LEARNERS
from experiments import presets

# Published schedule: epochs of 50 cycles, 10 for FetchReach (baselines DEFAULT_ENV_PARAMS).
DEFAULT_CYCLES = {"fetch_reach": 10}
# Settings a resumed run may change (budgets, outputs, where the run lives, and the starting
# points that only a new run uses); every other setting must equal the checkpoint's.
RESUME_MAY_CHANGE = (
    "epochs",
    "max_env_steps",
    "max_minutes",
    "stop_at_success",
    "video",
    "video_episodes",
    "num_threads",
    "overwrite",
    "resume",
    "preset",
    "run_root",
    "experiment",
    "init_from",
    "agent.cvae.init_from",
)


@dataclasses.dataclass(frozen=True, kw_only=True)
class TrainConfig:
    """A training run: `python -m experiments.train --task fetch_push --seed 0`."""

    task: str = "fetch_reach"
    """Registered task name (see tasks.ALL)."""
    preset: presets.PresetName = None
    learner: Literal["ddpg", "sac"] = "ddpg"
    """The learner: DDPG + HER (as published) or SAC + HER (agents/sac_her/README.md)."""
    seed: int = 0
    """Seed of the networks, exploration, and the training and evaluation environments."""
    experiment: str = "default"
    """Experiment name: the run lives in <run-root>/<task>/<experiment>/seed_<seed>/."""
    run_root: pathlib.Path = pathlib.Path("runs")
    """Root folder of all runs."""
    epochs: int = 50
    """Number of epochs (each: cycles of collection and training, then evaluation)."""
    cycles_per_epoch: int | None = None
    """Training cycles per epoch; None means the published 50 (10 for fetch_reach)."""
    num_envs: int = 2
    """Episodes collected in parallel per cycle (published: 2 per worker; 19 workers = 38)."""
    num_threads: int = 0
    """Threads of the batched environments (0: all CPUs)."""
    eval_episodes: int = 10
    """Evaluation episodes per epoch (deterministic policy, final-step success)."""
    reward_type: Literal["sparse", "dense"] = "sparse"
    """Reward of the task."""
    touch_sensors: Literal["none", "boolean", "continuous"] = "none"
    """Hand tasks: append the 18 touch readings to the observation."""
    goal_offset: tuple[float, float, float] | None = None
    """Fetch tasks, a goal setting: centre of the goal region relative to the gripper's start
    (m). None keeps the task's own (0; slide: 0.4 m along x)."""
    goal_range: float | None = None
    """Fetch tasks, a goal setting: half-width of the goal region (m). None keeps the task's
    own (0.15; slide: 0.3)."""
    goal_setting: str | None = None
    """A named goal setting of fetch_reach, fetch_push or fetch_pick_and_place (the four
    quadrants far_left, far_right, near_left, near_right, and raised or centre; `python -m
    experiments.goal_transfer --list` lists them); excludes --goal-offset / --goal-range."""
    max_env_steps: int | None = None
    """Stop after the epoch in which this many training environment steps are reached."""
    max_minutes: float | None = None
    """Stop after the epoch in which this much training wall-clock time has passed."""
    stop_at_success: float | None = None
    """Stop after the first epoch whose evaluation success reaches this value."""
    overwrite: bool = False
    """Delete an existing run directory and start afresh."""
    resume: bool = False
    """Continue an existing run from its latest checkpoint. Every setting must equal the
    checkpoint's except epochs, max-env-steps, max-minutes, stop-at-success, video,
    video-episodes, num-threads, run-root, experiment, init-from and agent.cvae.init-from."""
    init_from: pathlib.Path | None = None
    """Start from a saved policy: a run directory or a checkpoint file."""
    video: bool = True
    """Render an MP4 of the final policy at the end."""
    video_episodes: int = 2
    """Episodes in the final video."""
    agent: DDPGConfig = dataclasses.field(default_factory=DDPGConfig)
    """The learner's hyper-parameters (DDPG + HER's published ones; SAC's under agent.sac)."""

    @property
    def cycles(self) -> int:
        if self.cycles_per_epoch is not None:
            return self.cycles_per_epoch
        return DEFAULT_CYCLES.get(self.task, 50)

    @property
    def env_kwargs(self) -> dict:
        """Task options of the training and evaluation environments."""
        return env_kwargs(vars(self))

    @property
    def run_dir(self) -> pathlib.Path:
        return self.run_root / self.task / self.experiment / f"seed_{self.seed}"

    def validate(self) -> "TrainConfig":
        """Returns self, or raises ValueError naming the first bad setting."""
        import tasks

        if self.task not in tasks.ALL:
            tasks.make_task(self.task)  # raises ValueError naming close matches
        for name in ("epochs", "num_envs", "eval_episodes", "video_episodes"):
            value = getattr(self, name)
            if int(value) != value or value < 1:
                raise ValueError(f"{name} must be a positive integer, got {value}")
        if self.cycles < 1:
            raise ValueError(f"cycles_per_epoch must be positive, got {self.cycles}")
        if self.num_threads < 0:
            raise ValueError(f"num_threads must be non-negative, got {self.num_threads}")
        if self.overwrite and self.resume:
            raise ValueError("choose one of --overwrite and --resume")
        if self.touch_sensors != "none" and self.task not in tasks.names_by_tag("hand"):
            raise ValueError(f"touch_sensors needs a hand task, got {self.task!r}")
        goal_setting = self.goal_offset is not None or self.goal_range is not None
        if goal_setting and self.task not in tasks.names_by_tag("fetch"):
            raise ValueError(f"goal_offset / goal_range need a Fetch task, got {self.task!r}")
        if self.goal_setting is not None:
            from tasks import goal_settings

            if goal_setting:
                raise ValueError("choose --goal-setting or --goal-offset / --goal-range, not both")
            goal_settings.get(self.task, self.goal_setting)  # raises, listing the known ones
        if self.goal_range is not None and not self.goal_range > 0:
            raise ValueError(f"goal_range must be positive, got {self.goal_range}")
        if self.max_minutes is not None and not self.max_minutes > 0:
            raise ValueError(f"max_minutes must be positive, got {self.max_minutes}")
        if self.max_env_steps is not None and self.max_env_steps < 1:
            raise ValueError(f"max_env_steps must be positive, got {self.max_env_steps}")
        for name, value in _floats(to_dict(self)):
            if not math.isfinite(value):
                raise ValueError(f"{name} must be finite, got {value}")
        if self.preset is not None:
            presets.get(self.preset)  # raises, listing the known ones
        if self.learner not in LEARNERS:
            raise ValueError(f"unknown learner {self.learner!r}; known: {', '.join(LEARNERS)}")
        self.agent.validate_for(self.learner)
        return self


def _floats(entry: dict, prefix: str = ""):
    """(name, value) of every float setting of a `to_dict` tree, tuples' items included."""
    for key, value in entry.items():
        name = f"{prefix}{key}"
        if isinstance(value, dict):
            yield from _floats(value, f"{name}.")
        elif isinstance(value, list):
            yield from ((name, item) for item in value if isinstance(item, float))
        elif isinstance(value, float):
            yield name, value


# A run's task settings and their TrainConfig defaults (also the values of runs saved before
# a setting existed).
TASK_SETTINGS = {
    field.name: field.default
    for field in dataclasses.fields(TrainConfig)
    if field.name in ("reward_type", "touch_sensors", "goal_offset", "goal_range", "goal_setting")
}


def env_kwargs(settings: Mapping) -> dict:
    """`tasks.load` keyword arguments of a run's task settings.

    Args:
        settings: a TrainConfig's fields or a saved run's config dict; keys it lacks take the
            values in `TASK_SETTINGS`.
    """
    task = settings.get("task")
    settings = {**TASK_SETTINGS, **{k: settings[k] for k in TASK_SETTINGS if k in settings}}
    kwargs = {"reward_type": settings["reward_type"]}
    if settings["touch_sensors"] != "none":
        kwargs["touch_sensors"] = settings["touch_sensors"]
    if settings["goal_offset"] is not None:
        kwargs["target_offset"] = tuple(float(x) for x in settings["goal_offset"])
    if settings["goal_range"] is not None:
        kwargs["target_range"] = float(settings["goal_range"])
    if settings["goal_setting"] is not None:
        from tasks import goal_settings

        kwargs.update(goal_settings.task_kwargs(task, settings["goal_setting"]))
    return kwargs


def to_dict(config) -> dict:
    """A JSON-ready dict of a (nested) config dataclass."""
    out = {}
    for field in dataclasses.fields(config):
        value = getattr(config, field.name)
        if dataclasses.is_dataclass(value):
            value = to_dict(value)
        elif isinstance(value, pathlib.Path):
            value = str(value)
        elif isinstance(value, tuple):
            value = list(value)
        out[field.name] = value
    return out
