"""Presets (`--preset NAME`) and the recipe sweep: valid configs, explicit flags win, tiny runs."""

import dataclasses
import json

import pytest

from experiments import cli, grid, presets, studies, study, study_report
from experiments import train as train_module
from experiments.config import TrainConfig


@pytest.mark.parametrize("name", presets.NAMES)
def test_each_preset_builds_a_valid_config_and_trains_fetch_reach(tmp_path, name):
    recipe = presets.get(name)
    args = ["--preset", name, "--run-root", str(tmp_path), "--epochs", "1"]
    args += ["--cycles-per-epoch", "1", "--eval-episodes", "2", "--video", "None"]
    summary = cli.run(train_module.main, TrainConfig, args)
    saved = json.loads((tmp_path / "fetch_reach/default/seed_0/config.json").read_text())
    # The preset's values, except where a flag said otherwise.
    assert saved["preset"] == name
    assert saved["num_envs"] == recipe.num_envs
    assert saved["agent"]["batch_size"] == recipe.batch_size
    assert saved["agent"]["n_batches"] == recipe.n_batches
    assert tuple(saved["agent"]["hidden_sizes"]) == recipe.hidden_sizes
    assert (saved["cycles_per_epoch"], saved["eval_episodes"]) == (1, 2)
    assert summary["env_steps"] == recipe.num_envs * 50
    presets.apply(TrainConfig(), name).validate()


def test_explicit_flags_override_a_preset_wherever_they_stand():
    for args in (
        ["--preset", "published", "--num-envs", "4", "--agent.batch-size", "64"],
        ["--num-envs", "4", "--agent.batch-size", "64", "--preset=published"],
    ):
        config = cli.run(lambda c: c, TrainConfig, args)
        assert (config.num_envs, config.agent.batch_size) == (4, 64)
        assert config.eval_episodes == presets.get("published").eval_episodes
        assert config.agent.n_batches == presets.get("published").n_batches
    # Without --preset, the settings are the dataclass's own.
    assert cli.run(lambda c: c, TrainConfig, []) == TrainConfig()


def test_the_object_tasks_multi_goal_studies_run_the_fast_recipe():
    # The multi-goal studies of the object tasks run the fast recipe's learner.
    fast = presets.get("fast")
    for name in ("goal_transfer_fetch_push", "goal_transfer_fetch_pick_and_place"):
        run = studies.get(name).cells[0].config
        schedule = {"num_envs": run.num_envs, **dataclasses.asdict(run.agent)}
        assert {
            k: schedule[k] for k in ("num_envs", "batch_size", "n_batches", "hidden_sizes")
        } == {k: getattr(fast, k) for k in ("num_envs", "batch_size", "n_batches", "hidden_sizes")}


def test_unknown_preset_is_one_clear_line(capsys):
    with pytest.raises(SystemExit) as exit_info:
        cli.run(lambda c: c, TrainConfig, ["--preset", "turbo"])
    assert exit_info.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "unknown preset 'turbo'" in err[0] and "published" in err[0]
    with pytest.raises(ValueError, match="unknown preset"):
        dataclasses.replace(TrainConfig(), preset="turbo").validate()


def test_help_says_what_each_preset_sets(capsys):
    with pytest.raises(SystemExit):
        cli.run(lambda c: c, TrainConfig, ["--help"])
    text = " ".join(capsys.readouterr().out.replace("│", " ").split())
    for name, recipe in presets.PRESETS.items():
        assert f"{name}: {recipe.num_envs} episodes and {recipe.n_batches} SGD steps" in text


def test_sweep_points_parse_and_bad_tokens_raise():
    from experiments.studies._recipe import parse_point

    base = presets.get("published")
    recipe, threads = parse_point("b512-s20-e16-h128-v10-t1", base)
    assert (recipe.batch_size, recipe.n_batches, recipe.num_envs) == (512, 20, 16)
    assert (recipe.hidden_sizes, recipe.eval_episodes, threads) == ((128, 128, 128), 10, 1)
    assert parse_point("published", base) == (base, 0)
    for bad in ("q12", "b", "b0", "b512-x"):
        with pytest.raises(ValueError, match="point"):
            parse_point(bad, base)


def test_a_recipe_sweep_runs_its_points_interleaved_and_reports_time_and_frontier(
    tmp_path, monkeypatch
):
    from experiments.studies._recipe import recipe_study
    from tests.helpers import TINY_AGENT

    # Tiny networks under every point (only the tokens of the names change them).
    monkeypatch.setitem(
        presets.PRESETS,
        "tiny",
        presets.Recipe(
            num_envs=2,
            batch_size=32,
            n_batches=2,
            hidden_sizes=TINY_AGENT.hidden_sizes,
            eval_episodes=2,
            cycles_per_epoch=None,
        ),
    )
    sweep = recipe_study(
        name="sweep",
        task="fetch_reach",
        points=("tiny", "b64-e4"),
        base="tiny",
        seeds=(0, 1),
        target=1.0,
        max_minutes=5.0,
        max_env_steps=400,
        eval_every_steps=200,
    )
    config = sweep.cell("b64-e4").config
    assert (config.num_envs, config.agent.batch_size, config.cycles_per_epoch) == (4, 64, 1)
    assert (config.stop_at_success, config.max_env_steps) == (1.0, 400)
    order = []
    train_run = grid.train_run

    def recorded(config, *args):
        order.append((config.run_dir.parent.name, config.seed))
        return train_run(config, *args)

    monkeypatch.setattr(grid, "train_run", recorded)
    where = study.Where(tmp_path / "runs", tmp_path / "results")
    study.run(sweep, sweep.seeds, where, grid.RayOptions())
    assert order == [("tiny", 0), ("b64-e4", 0), ("tiny", 1), ("b64-e4", 1)]  # interleaved
    # Runs stopped at their budget are finished and kept: a second call trains nothing.
    order.clear()
    study.run(sweep, sweep.seeds, where, grid.RayOptions())
    assert order == []
    text = study_report.write(sweep, where, tmp_path / "docs")
    time_rows = text.split("## Time", 1)[1].split("## Frontier", 1)[0]
    assert "| tiny | fetch_reach | 2 |" in time_rows and "| b64-e4 | fetch_reach | 2 |" in time_rows
    assert (tmp_path / "docs/sweep/frontier.png").stat().st_size > 1000
    assert "b64-e4 vs tiny" in text
