"""Keeping runs (`experiments.keep`), the generic report of a folder of experiments, and the
goal settings' listing."""

import json
import pathlib
import shutil

import pytest

from experiments import keep


def test_keep_copies_metrics_configs_and_every_evaluation_but_not_checkpoints(tmp_path):
    run = tmp_path / "runs" / "fetch_reach" / "goal_transfer" / "scratch" / "0_far_left" / "seed_0"
    (run / "checkpoints").mkdir(parents=True)
    records = ("standard_eval.json", "cvae_next.json")  # any evaluation record of the run
    for name in ("metrics.jsonl", "config.json", *records, "checkpoints/best.npz"):
        (run / name).write_text("{}\n")
    (run / "final_policy.mp4").write_bytes(b"\0")
    results = tmp_path / "results"
    copied = keep.main(
        keep.KeepConfig(
            paths=(tmp_path / "runs" / "fetch_reach",), run_root=tmp_path / "runs", results=results
        )
    )
    kept = results / "fetch_reach" / "goal_transfer" / "scratch" / "0_far_left" / "seed_0"
    assert sorted(p.name for p in copied) == sorted(["config.json", "metrics.jsonl", *records])
    assert sorted(p.name for p in kept.iterdir()) == sorted(p.name for p in copied)
    with pytest.raises(ValueError, match="not below --run-root"):
        keep.main(keep.KeepConfig(paths=(run,), run_root=tmp_path / "elsewhere", results=results))


def test_keep_skips_a_run_that_has_not_finished(tmp_path, capsys):
    def make(name, epochs, values, stop=None):
        run = tmp_path / "runs" / "study" / name / "seed_0"
        run.mkdir(parents=True)
        config = {"epochs": epochs, "max_env_steps": None, "max_minutes": None}
        (run / "config.json").write_text(json.dumps({**config, "stop_at_success": stop}))
        lines = [
            json.dumps(
                {
                    "epoch": i,
                    "env_steps": 100 * (i + 1),
                    "wall_clock": float(i),
                    "eval/success_rate": v,
                }
            )
            for i, v in enumerate(values)
        ]
        (run / "metrics.jsonl").write_text("".join(line + "\n" for line in lines))
        return run

    make("whole", 3, [0.1, 0.2, 0.3])
    make("training", 3, [0.1, 0.2])
    make("stopped", 3, [0.1, 0.95], stop=0.9)
    make("killed_at_start", 3, [])
    results = tmp_path / "results"
    options = dict(paths=(tmp_path / "runs" / "study",), run_root=tmp_path / "runs")
    copied = keep.main(keep.KeepConfig(**options, results=results))
    assert sorted(p.parent.parent.name for p in copied if p.name == "metrics.jsonl") == [
        "stopped",
        "whole",
    ]
    printed = capsys.readouterr().out
    assert "training/seed_0: not finished (2 of 3 epochs" in printed
    assert "killed_at_start/seed_0: not finished (0 of 3 epochs" in printed
    copied = keep.main(keep.KeepConfig(**options, results=tmp_path / "all", partial=True))
    assert len([p for p in copied if p.name == "metrics.jsonl"]) == 4


def test_keep_leaves_a_kept_run_trained_again_alone_unless_its_curve_differs(tmp_path, capsys):
    run = tmp_path / "runs" / "study" / "scratch" / "seed_0"
    run.mkdir(parents=True)
    (run / "config.json").write_text(json.dumps({"epochs": 2, "resume": False}))

    def write(values, seconds):
        records = [
            {"epoch": i, "wall_clock": seconds * (i + 1), "time/learner": seconds, "eval/x": v}
            for i, v in enumerate(values)
        ]
        (run / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))

    options = dict(paths=(run,), run_root=tmp_path / "runs", results=tmp_path / "results")
    kept = tmp_path / "results" / "study" / "scratch" / "seed_0"

    def host(cpu):
        (run / "host.json").write_text(json.dumps([{"from_epoch": 0, "cpu": cpu, "cpus": 2}]))

    write([0.1, 0.3], seconds=60.0)
    host("cpu A")
    keep.main(keep.KeepConfig(**options))
    first = (kept / "metrics.jsonl").read_text()
    # Trained again after its run directory was lost: the same curve, other minutes, another
    # host; the kept copy and the host that goes with its minutes stay.
    write([0.1, 0.3], seconds=75.0)
    host("cpu B")
    (run / "config.json").write_text(json.dumps({"epochs": 2, "resume": True}))
    assert keep.main(keep.KeepConfig(**options)) == []
    assert (kept / "metrics.jsonl").read_text() == first
    assert json.loads((kept / "config.json").read_text())["resume"] is False
    assert json.loads((kept / "host.json").read_text())[0]["cpu"] == "cpu A"
    assert "unchanged" in capsys.readouterr().out
    # A curve that differs replaces the kept one and says where, and on which hosts.
    write([0.1, 0.25], seconds=75.0)
    assert len(keep.main(keep.KeepConfig(**options))) == 3
    printed = capsys.readouterr().out
    assert "epoch 1: eval/x 0.3 kept, 0.25 now; another host: cpu cpu A kept, cpu B now" in printed
    assert json.loads((kept / "metrics.jsonl").read_text().splitlines()[1])["eval/x"] == 0.25
    assert json.loads((kept / "host.json").read_text())[0]["cpu"] == "cpu B"
    # A run that does not say where it trained leaves no host of another run beside its curve.
    (run / "host.json").unlink()
    write([0.2, 0.25], seconds=75.0)
    keep.main(keep.KeepConfig(**options))
    assert "this run does not say which host it trained on" in capsys.readouterr().out
    assert not (kept / "host.json").exists()


def test_report_of_a_folder_of_experiments(tmp_path):
    from experiments import report

    kept = (
        pathlib.Path(__file__).resolve().parents[2]
        / "experiments/results/cvae_hand_reach/hand_reach"
    )
    shutil.copytree(kept, tmp_path / "hand_reach")
    table = report.main(report.ReportConfig(path=tmp_path / "hand_reach", thresholds=(0.1,)))
    assert table.count("cvae_") == 4 and "| 5 |" in table  # vanilla: 5 seeds
    assert (tmp_path / "hand_reach" / "report.png").stat().st_size > 1000
    assert (tmp_path / "hand_reach" / "report.csv").read_text().count("\n") == 5


def test_goal_settings_are_listed_and_a_task_without_them_is_an_error():
    from experiments import goal_settings

    text = goal_settings.main(goal_settings.GoalSettingsConfig(task="fetch_push"))
    assert text.count("\n") == 5 and "centre" in text
    with pytest.raises(
        ValueError, match="fetch_slide' has no goal settings; these have: .*fetch_push"
    ):
        goal_settings.main(goal_settings.GoalSettingsConfig(task="fetch_slide"))


def test_an_unknown_goal_setting_is_named_with_the_known_ones():
    from experiments.config import TrainConfig

    config = TrainConfig(task="fetch_push", goal_setting="far_lefty")
    with pytest.raises(ValueError, match="did you mean 'far_left'.*far_left"):
        config.validate()


def test_help_of_task_lists_every_registered_task():
    import re

    import tasks
    from experiments import render
    from experiments.config import TrainConfig

    for config_type in (TrainConfig, render.RenderConfig):
        source = __import__("inspect").getsource(config_type)
        listed = re.search(r'task: str = "\w+"\n\s+"""The task: (.*?) \(tasks\.ALL\)', source, re.S)
        names = [name.strip() for name in " ".join(listed.group(1).split()).split(",")]
        assert names == list(tasks.ALL), config_type.__name__
