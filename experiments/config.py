"""The training run's configuration: one frozen dataclass, turned into the CLI by tyro."""

import dataclasses
import math
import pathlib
from collections.abc import Mapping
from typing import Literal

from agents.config import AgentConfig
from agents.cvae.config import CVAEConfig
from agents.registry import LEARNERS
from agents.sac_her.config import SACConfig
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
    "lock_wait",
    "preset",
    "run_root",
    "experiment",
    "init_from",
    "agent.cvae.init_from",
)


VIDEO = pathlib.Path("final_policy.mp4")  # the final policy's video, in the run directory


@dataclasses.dataclass(frozen=True, kw_only=True)
class TrainConfig:
    """A training run: `python -m experiments.train --task fetch_push --seed 0`."""

    task: str = "fetch_reach"
    """The task: fetch_reach, fetch_push, fetch_slide, fetch_pick_and_place, hand_reach,
    hand_block, hand_block_rotate_z, hand_block_rotate_parallel, hand_block_rotate_xyz, hand_egg,
    hand_egg_rotate, hand_pen, hand_pen_rotate (tasks.ALL)."""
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
    experiments.goal_settings TASK` lists them); excludes --goal-offset / --goal-range."""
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
    lock_wait: float = 0.0
    """Seconds to wait for another process writing the same run directory to end (0: refuse
    at once). A run folder has one writer: a second is refused with the holder's pid and host."""
    init_from: pathlib.Path | None = None
    """Start from a saved policy: a run directory or a checkpoint file."""
    video: pathlib.Path | None = VIDEO
    """Where the final policy's MP4 is rendered at the end (and its middle frame as a PNG
    beside it); a relative path is inside the run directory; None: no video."""
    video_episodes: int = 2
    """Episodes in the final video."""
    agent: AgentConfig = dataclasses.field(default_factory=AgentConfig)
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
        if self.video is not None and not isinstance(self.video, (str, pathlib.PurePath)):
            raise ValueError(f"video must be a path or None, got {self.video!r}")
        if self.num_threads < 0:
            raise ValueError(f"num_threads must be non-negative, got {self.num_threads}")
        if not self.lock_wait >= 0:
            raise ValueError(f"lock_wait must be non-negative, got {self.lock_wait}")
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


def saved_agent_config(saved_config, what: str) -> AgentConfig:
    """The agent settings (`AgentConfig`) of a saved run's config, checked.

    Settings this version does not know, or a config that is not a mapping of settings, are
    refused rather than ignored: a setting of another version may change what the saved
    networks mean. Runs saved before a setting existed get its default.

    Args:
        saved_config: the "config" entry of a checkpoint or a config.json.
        what: the file it came from, for messages.

    Raises:
        ValueError: one line naming the unknown or malformed settings.
    """
    if not isinstance(saved_config, dict):
        kind = type(saved_config).__name__
        raise ValueError(f"{what}: its saved settings are a {kind}, not a mapping")
    saved = saved_config.get("agent", {})
    nested = {"cvae": CVAEConfig, "sac": SACConfig}

    def unknown(entry, config_type, prefix: str) -> list[str]:
        names = {f.name for f in dataclasses.fields(config_type)}
        found = [f"{prefix}{key}" for key in entry if key not in names]
        for key, sub_type in nested.items():
            if config_type is AgentConfig and isinstance(entry.get(key), dict):
                found += unknown(entry[key], sub_type, f"{prefix}{key}.")
        return found

    if not isinstance(saved, dict):
        raise ValueError(f"{what}: its setting agent is a {type(saved).__name__}")
    for key in nested:
        if not isinstance(saved.get(key, {}), dict):
            kind = type(saved[key]).__name__
            raise ValueError(f"{what}: its setting agent.{key} is a {kind}, not a mapping")
    names = unknown(saved, AgentConfig, "agent.")
    if names:
        raise ValueError(
            f"{what}: its settings {', '.join(names)} are not known to this version of the code"
        )

    def tuples(entry: dict) -> dict:
        return {k: tuple(v) if isinstance(v, list) else v for k, v in entry.items()}

    kwargs = tuples(saved)
    try:
        if "cvae" in kwargs:
            cvae = tuples(kwargs["cvae"])
            # Runs saved before several CVAEs could be fused hold one path or null.
            if not isinstance(cvae.get("init_from", ()), tuple):
                cvae["init_from"] = () if cvae["init_from"] is None else (cvae["init_from"],)
            kwargs["cvae"] = CVAEConfig(**cvae)
        if "sac" in kwargs:
            kwargs["sac"] = SACConfig(**tuples(kwargs["sac"]))
        return AgentConfig(**kwargs).validate()
    except (TypeError, ValueError) as error:
        raise ValueError(f"{what}: its agent settings are malformed: {error}") from None


def comparable(saved: dict, what: str) -> dict:
    """A saved run's config.json as `to_dict` of this version writes it: settings added since
    it was saved take their defaults, the agent's settings are checked (`saved_agent_config`),
    the published default schedule is the same as naming it.

    Raises:
        ValueError: unknown or malformed agent settings, naming them.
    """
    defaults = to_dict(TrainConfig(task=str(saved.get("task", "fetch_reach"))))
    out = {**defaults, **saved, "agent": to_dict(saved_agent_config(saved, what))}
    out["cycles_per_epoch"] = out["cycles_per_epoch"] or DEFAULT_CYCLES.get(out["task"], 50)
    return out


def setting_differences(a: dict, b: dict, ignore=(), prefix: str = "") -> list[tuple]:
    """(dotted name, value in a, value in b) of every setting that differs between two config
    dicts, in name order, leaving out the names (or dotted names) in `ignore`."""
    out = []
    for key in sorted(set(a) | set(b)):
        name = f"{prefix}{key}"
        if name in ignore:
            continue
        x, y = a.get(key), b.get(key)
        if isinstance(x, dict) and isinstance(y, dict):
            out += setting_differences(x, y, ignore, f"{name}.")
        elif x != y:
            out.append((name, x, y))
    return out


# Settings that say where and how a run was written, not what it learnt: two runs that differ
# only in these are the same run (kept results, report rows). The starting points are
# compared through the curves they give, since one hand-off may live in runs/ or in the kept
# results.
NOT_RESULTS = (
    "run_root",
    "experiment",
    "overwrite",
    "resume",
    "lock_wait",
    "num_threads",
    "video",
    "video_episodes",
    "preset",
    "init_from",
    "agent.cvae.init_from",
)


def run_difference(a: dict, b: dict, ignore=()) -> str | None:
    """The first setting (other than `NOT_RESULTS` and `ignore`) in which two saved run
    configs differ, as "agent.hidden_sizes [256, 256] / [8, 8]"; None when they are the same
    run. The settings of a CVAE that is off in both are not compared. Configs that are not
    this project's (another tool's runs) are compared as they are.
    """
    try:
        a, b = comparable(a, "a"), comparable(b, "b")
    except (ValueError, TypeError, AttributeError):
        pass
    differences = setting_differences(a, b, (*NOT_RESULTS, *ignore))

    def cvae_off(config) -> bool:
        agent = config.get("agent") if isinstance(config, dict) else None
        cvae = agent.get("cvae") if isinstance(agent, dict) else None
        return isinstance(cvae, dict) and cvae.get("enabled") is False

    if cvae_off(a) and cvae_off(b):  # a CVAE that is off: its settings change nothing
        differences = [d for d in differences if not d[0].startswith("agent.cvae.")]
    if not differences:
        return None
    # What the run is (its task, goal setting, learner) before what follows from it.
    first = ("task", "learner", *TASK_SETTINGS)
    name, x, y = min(differences, key=lambda d: (d[0] not in first, d[0]))
    return f"{name} {x!r} / {y!r}"


def from_dict(saved: dict, what: str = "config.json") -> TrainConfig:
    """The TrainConfig of a saved run's config dict (a config.json): the inverse of `to_dict`.
    Settings added since it was saved take their defaults.

    Raises:
        ValueError: unknown or malformed settings, naming them.
    """
    if not isinstance(saved, dict):
        raise ValueError(f"{what}: its settings are a {type(saved).__name__}, not a mapping")
    fields = {field.name: field for field in dataclasses.fields(TrainConfig)}
    unknown = [key for key in saved if key not in fields]
    if unknown:
        raise ValueError(f"{what}: its settings {', '.join(unknown)} are not known to this version")
    kwargs = {}
    for key, value in saved.items():
        if key == "agent":
            value = saved_agent_config(saved, what)
        elif key == "video" and isinstance(value, bool):  # saved before it was a path
            value = VIDEO if value else None
        elif key in ("run_root", "init_from", "video") and value is not None:
            value = pathlib.Path(value)
        elif isinstance(value, list):
            value = tuple(value)
        kwargs[key] = value
    try:
        return TrainConfig(**kwargs)
    except TypeError as error:
        raise ValueError(f"{what}: {error}") from None
