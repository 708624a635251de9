"""Presets (`--preset NAME`) and the recipe sweep: valid configs, explicit flags win, tiny runs."""

import dataclasses
import json

import pytest

from experiments import cli, cvae_study, presets, recipe_sweep, studies
from experiments import train as train_module
from experiments.config import TrainConfig


@pytest.mark.parametrize("name", presets.NAMES)
def test_each_preset_builds_a_valid_config_and_trains_fetch_reach(tmp_path, name):
    recipe = presets.get(name)
    args = ["--preset", name, "--run-root", str(tmp_path), "--epochs", "1"]
    args += ["--cycles-per-epoch", "1", "--eval-episodes", "2", "--no-video"]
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


def test_the_studies_take_presets_and_their_defaults_are_one():
    # The cvae study's defaults are the preset it names.
    default = cvae_study.CVAEStudyConfig()
    assert presets.apply(default, default.preset) == default
    config = cli.run(
        lambda c: c, cvae_study.CVAEStudyConfig, ["--preset", "published", "--batch-size", "8"]
    )
    assert (config.batch_size, config.num_envs) == (8, presets.get("published").num_envs)
    run = cvae_study.variant_config(config, "vanilla", 0)
    assert (run.agent.batch_size, run.agent.n_batches) == (8, 40)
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
    base = presets.get("published")
    recipe, threads = recipe_sweep.parse_point("b512-s20-e16-h128-v10-t1", base)
    assert (recipe.batch_size, recipe.n_batches, recipe.num_envs) == (512, 20, 16)
    assert (recipe.hidden_sizes, recipe.eval_episodes, threads) == ((128, 128, 128), 10, 1)
    assert recipe_sweep.parse_point("published", base) == (base, 0)
    for bad in ("q12", "b", "b0", "b512-x"):
        with pytest.raises(ValueError, match="point"):
            recipe_sweep.parse_point(bad, base)


def test_sweep_runs_points_interleaved_and_draws_its_frontier(tmp_path, monkeypatch):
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
    order = []

    def train_fn(config):
        order.append((config.experiment, config.seed))
        from experiments.loop import train

        return train(config, progress=False)

    study = recipe_sweep.RecipeSweepConfig(
        task="fetch_reach",
        points=("tiny", "b64-e4"),
        base="tiny",
        seeds=(0, 1),
        target=1.0,
        max_env_steps=400,
        eval_every_steps=200,
        run_root=tmp_path,
    )
    markdown = recipe_sweep.main(study, train_fn=train_fn)
    assert order == [
        ("recipe/tiny", 0),
        ("recipe/b64-e4", 0),
        ("recipe/tiny", 1),
        ("recipe/b64-e4", 1),
    ]
    config = recipe_sweep.point_config(study, "b64-e4", 0)
    assert (config.num_envs, config.agent.batch_size, config.cycles_per_epoch) == (4, 64, 1)
    out = tmp_path / "fetch_reach" / "recipe"
    assert "| b64-e4 |" in markdown and (out / "recipe_frontier.png").stat().st_size > 1000
    assert len((out / "recipe_sweep.csv").read_text().splitlines()) == 3
    # Runs stopped at their budget are finished: a second call trains nothing.
    order.clear()
    recipe_sweep.main(study, train_fn=train_fn)
    assert order == []
    # The report rebuilds the frontier from the metrics alone.
    from experiments import report

    (out / "recipe_frontier.png").unlink()
    table = report.main(report.ReportConfig(path=out, thresholds=(1.0,)))
    assert "| b64-e4 |" in table and (out / "recipe_frontier.png").exists()
