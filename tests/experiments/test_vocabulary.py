"""One vocabulary across the entry points: one flag name per setting (no alias of a run
setting), the same type and default wherever a name appears (or a reason, and the default in
`--help`), run paths positional, `--video PATH` wherever a video is written, `--task` listing
its choices, usage lines that read `python -m experiments.X`."""

import dataclasses
import importlib
import pathlib
import types
import typing

import pytest
import tyro

import tasks
from experiments import cli
from experiments.config import TrainConfig

ROOT = pathlib.Path(__file__).resolve().parents[2]
# Every entry point and its settings (a test below checks that none is missing).
ENTRY_POINTS = {
    "experiments.train": "experiments.config:TrainConfig",
    "experiments.evaluate": "EvaluateConfig",
    "experiments.render": "RenderConfig",
    "experiments.plot": "PlotConfig",
    "experiments.summarize": "SummarizeConfig",
    "experiments.report": "ReportConfig",
    "experiments.diagnose": "DiagnoseConfig",
    "experiments.keep": "KeepConfig",
    "experiments.goal_settings": "GoalSettingsConfig",
    "experiments.throughput": "ThroughputConfig",
    "experiments.learner_throughput": "LearnerThroughputConfig",
    "experiments.convert_checkpoint": "ConvertConfig",
    "experiments.study": "StudyConfig",
    "experiments.ray_bench": "RayBenchConfig",
    "experiments.baselines.sb3_her": "SB3Config",
    "experiments.prior_likelihood": "PriorLikelihoodConfig",
    "experiments.reproduction": "ReproductionConfig",
}
# A name whose default differs between entry points, and why (`--help` shows each default).
DEFAULTS_DIFFER = {
    "seed": "evaluate seeds its episodes apart from the training seeds (12345)",
    "checkpoint": "diagnose reads the replay, which only latest.npz holds",
    "out": "each writes its own kind of file",
    "policy": "render acts without a trained run (scripted, zero, random); evaluate with one",
    "task": "goal_settings names the task positionally",
    "video": "train renders its final policy by default, evaluate only when asked, render always",
    "episodes": "evaluation episodes: evaluate's 100 measure a saved policy, sb3's 10 its run's",
}


def _config_class(module: str, spec: str):
    where, _, name = spec.rpartition(":")
    return getattr(importlib.import_module(where or module), name)


def _settings(cls, prefix=""):
    """(flag path, type, default) of every setting, nested dataclasses flattened."""
    hints = typing.get_type_hints(cls, include_extras=True)
    for field in dataclasses.fields(cls):
        if field.default is not dataclasses.MISSING:
            default = field.default
        elif field.default_factory is not dataclasses.MISSING:
            default = field.default_factory()
        else:
            default = dataclasses.MISSING
        if dataclasses.is_dataclass(default):
            yield from _settings(type(default), prefix + field.name + ".")
        else:
            yield prefix + field.name, hints[field.name], default


def _bare(kind):
    """The type without tyro's markers (Positional, ...)."""
    if typing.get_origin(kind) is typing.Annotated:
        return typing.get_args(kind)[0]
    return kind


def _setting_type(kind):
    """The type a setting takes, None (off) left out: `Path | None` is a `Path` setting."""
    kind = _bare(kind)
    options = [k for k in typing.get_args(kind) if k is not type(None)]
    if typing.get_origin(kind) in (typing.Union, types.UnionType) and len(options) == 1:
        return options[0]
    if typing.get_origin(kind) is typing.Literal:
        return typing.Literal  # a choice: its choices are the entry point's (DEFAULTS_DIFFER)
    return kind


def _positional(kind) -> bool:
    return typing.get_origin(kind) is typing.Annotated and any(
        marker is tyro.conf.Positional or "Positional" in repr(marker)
        for marker in typing.get_args(kind)[1:]
    )


SETTINGS = {
    module: list(_settings(_config_class(module, spec))) for module, spec in ENTRY_POINTS.items()
}


def test_every_entry_point_is_listed_and_its_usage_reads_python_m():
    found = set()
    for path in (ROOT / "experiments").rglob("*.py"):
        text = path.read_text()
        if '__name__ == "__main__"' in text:
            module = ".".join(path.relative_to(ROOT).with_suffix("").parts)
            found.add(module)
            assert f"python -m {module}" in text or module == "experiments.demo", module
    assert found - {"experiments.demo"} == set(ENTRY_POINTS)


def test_no_entry_point_renames_a_run_setting():
    nested = [name for name, _, _ in SETTINGS["experiments.train"] if "." in name]
    leaves = {name.rsplit(".", 1)[1]: name for name in nested}
    cvae = {name.rsplit(".", 1)[1] for name in nested if name.startswith("agent.cvae.")}
    for module, settings in SETTINGS.items():
        if module == "experiments.train":
            continue
        for name, _, _ in settings:
            if "." in name:
                continue  # a nested run setting keeps its path (--agent.batch-size)
            assert name not in leaves, f"{module} --{name} is {leaves[name]} by another name"
            assert name.removeprefix("cvae_") not in cvae or not name.startswith("cvae_"), (
                f"{module} --{name} is agent.cvae.{name.removeprefix('cvae_')} by another name"
            )


def test_a_name_has_one_type_and_one_default_wherever_it_appears():
    uses: dict[str, list] = {}
    for module, settings in SETTINGS.items():
        for name, kind, default in settings:
            uses.setdefault(name, []).append((module, _setting_type(kind), default))
    for name, places in uses.items():
        kinds = {kind for _, kind, _ in places}
        # A benchmark sweeps a setting over several values: a tuple of the setting's type.
        singles = {k for k in kinds if typing.get_origin(k) is not tuple} or kinds
        swept = {typing.get_args(k)[0] for k in kinds - singles}
        assert len(singles) == 1 and swept <= singles, f"--{name} has the types {places}"
        defaults = {repr(default) for _, kind, default in places if kind in singles}
        if len(defaults) > 1:
            assert name in DEFAULTS_DIFFER, f"--{name} has the defaults {places}"


def test_run_paths_are_positional_and_videos_are_paths():
    for module, settings in SETTINGS.items():
        for name, kind, _ in settings:
            if name in ("path", "paths"):
                assert _positional(kind), f"{module} --{name} should be positional"
            if name.rsplit(".", 1)[-1] == "video":
                bare = _bare(kind)
                options = set(typing.get_args(bare)) or {bare}
                assert pathlib.Path in options, f"{module} --{name} is {bare}, not a path"


@pytest.mark.parametrize("module", ["experiments.train", "experiments.render"])
def test_task_lists_its_choices_in_help(module, capsys):
    config = _config_class(module, ENTRY_POINTS[module])
    with pytest.raises(SystemExit):
        cli.run(lambda c: c, config, ["--help"])
    text = " ".join(capsys.readouterr().out.replace("│", " ").split())
    for name in tasks.ALL:
        assert name in text, (module, name)
    assert TrainConfig().task == config().task == "fetch_reach"
