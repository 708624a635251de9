"""The multi-goal transfer study end to end on a tiny budget, and its bookkeeping."""

import dataclasses
import json
import pathlib
import shutil

import numpy as np
import pytest

from experiments import goal_transfer, io
from experiments.loop import train
from tests.helpers import TINY_AGENT


def _tiny(config):
    agent = dataclasses.replace(
        TINY_AGENT, replay_strategy=config.agent.replay_strategy, cvae=config.agent.cvae
    )
    cvae = dataclasses.replace(agent.cvae, hidden_sizes=(8,), kl_samples=2)
    tiny = dataclasses.replace(
        config, agent=dataclasses.replace(agent, cvae=cvae), cycles_per_epoch=1, eval_episodes=2
    )
    return train(tiny, progress=False)


def test_the_study_runs_its_chains_and_writes_its_report(tmp_path):
    study = goal_transfer.GoalTransferConfig(
        task="fetch_reach",
        seeds=(0, 1),
        settings=("far_left", "raised"),
        epochs=1,
        eval_episodes=2,
        run_root=tmp_path,
        video=False,
    )
    table = goal_transfer.main(study, train_fn=_tiny)
    out = tmp_path / "fetch_reach" / "goal_transfer"
    for name in ("goal_transfer.md", "goal_transfer.csv", "steps_to_success.png", "cvae.png"):
        assert (out / name).stat().st_size > 100, name
    assert "scratch / 0_far_left" in table and "no_her / 1_raised" in table
    assert (out / "goal_transfer.csv").read_text().count("\n") == 1 + 5 * 2
    for seed in (0, 1):
        # (b) starts setting 1 from the best earlier policy: setting 0's run (the scratch run).
        run_1 = out / "best_earlier" / "1_raised" / f"seed_{seed}"
        scratch_0 = out / "scratch" / "0_far_left" / f"seed_{seed}"
        assert json.loads((run_1 / "config.json").read_text())["init_from"] == str(scratch_0)
        assert not (out / "best_earlier" / "0_far_left").exists()
        # (c): one CVAE carried from run to run, trained on, never frozen.
        first, second = out / "cvae" / "0_far_left" / f"seed_{seed}", out / "cvae" / "1_raised"
        second = second / f"seed_{seed}"
        agent = json.loads((second / "config.json").read_text())["agent"]
        assert agent["cvae"]["init_from"] == [str(first)] and not agent["cvae"]["frozen"]
        a = _cvae_state(first)
        b = _cvae_state(second)
        assert int(b[".steps"]) > int(a[".steps"]) > 0
        assert not np.allclose(a[next(k for k in a if "w" in k)], b[next(k for k in b if "w" in k)])
        # The last run of every chain is also evaluated on the standard distribution.
        for condition in goal_transfer.CONDITIONS:
            last = out / condition / "1_raised" / f"seed_{seed}" / goal_transfer.STANDARD_EVAL
            assert 0.0 <= json.loads(last.read_text())["success_rate"] <= 1.0
        no_her = json.loads(
            (out / "no_her" / "1_raised" / f"seed_{seed}" / "config.json").read_text()
        )
        assert no_her["agent"]["replay_strategy"] == "none" and no_her["goal_setting"] == "raised"
    # Rerunning trains nothing and gives the same table; report_only too.
    assert goal_transfer.main(study, train_fn=None).split("\n\n")[0] == table.split("\n\n")[0]
    report = goal_transfer.main(dataclasses.replace(study, report_only=True))
    assert report.split("\n\n")[0] == table.split("\n\n")[0]
    # experiments.report rebuilds it from metrics and configs alone (the kept results).
    from experiments import report

    for run in out.rglob("checkpoints"):
        shutil.rmtree(run)
    rebuilt = report.main(report.ReportConfig(path=out))
    assert rebuilt.split("\n\n")[0] == table.split("\n\n")[0]


def test_report_of_a_folder_of_experiments(tmp_path):
    from experiments import report

    kept = pathlib.Path(__file__).resolve().parents[2] / "experiments/results/hand_reach"
    shutil.copytree(kept, tmp_path / "hand_reach")
    table = report.main(report.ReportConfig(path=tmp_path / "hand_reach", thresholds=(0.1,)))
    assert table.count("cvae_") == 4 and "| 5 |" in table  # vanilla: 5 seeds
    assert (tmp_path / "hand_reach" / "report.png").stat().st_size > 1000
    assert (tmp_path / "hand_reach" / "report.csv").read_text().count("\n") == 5


def _cvae_state(run):
    from agents.checkpoint import load

    return load(run / "checkpoints" / io.CVAE, kind="cvae")["state"].as_dict()


def test_best_run_picks_the_highest_evaluation_success(tmp_path):
    runs = []
    for name, values in (("a", [0.1, 0.6, 0.2]), ("b", [0.5]), ("c", [0.6, 0.3])):
        run = tmp_path / name
        run.mkdir()
        lines = [json.dumps({"epoch": i, "eval/success_rate": v}) for i, v in enumerate(values)]
        (run / "metrics.jsonl").write_text("\n".join(lines) + "\n")
        runs.append(run)
    assert goal_transfer.best_run(runs[:2]) == runs[0]
    assert goal_transfer.best_run(runs) == runs[2]  # a tie goes to the later run


def test_unknown_goal_settings_raise_listing_the_known_ones(tmp_path):
    study = goal_transfer.GoalTransferConfig(settings=("far_lefty",), run_root=tmp_path)
    with pytest.raises(ValueError, match="did you mean 'far_left'.*known: far_left"):
        goal_transfer.main(study)
    text = goal_transfer.main(goal_transfer.GoalTransferConfig(task="fetch_push", list=True))
    assert text.count("\n") == 5 and "centre" in text


def test_keep_copies_metrics_and_configs_but_not_checkpoints(tmp_path):
    from experiments import keep

    run = tmp_path / "runs" / "fetch_reach" / "goal_transfer" / "scratch" / "0_far_left" / "seed_0"
    (run / "checkpoints").mkdir(parents=True)
    for name in ("metrics.jsonl", "config.json", "standard_eval.json", "checkpoints/best.npz"):
        (run / name).write_text("{}\n")
    (run / "final_policy.mp4").write_bytes(b"\0")
    results = tmp_path / "results"
    copied = keep.main(
        keep.KeepConfig(
            paths=(tmp_path / "runs" / "fetch_reach",), run_root=tmp_path / "runs", results=results
        )
    )
    kept = results / "fetch_reach" / "goal_transfer" / "scratch" / "0_far_left" / "seed_0"
    assert sorted(p.name for p in copied) == ["config.json", "metrics.jsonl", "standard_eval.json"]
    assert sorted(p.name for p in kept.iterdir()) == sorted(p.name for p in copied)
    with pytest.raises(ValueError, match="not below --run-root"):
        keep.main(keep.KeepConfig(paths=(run,), run_root=tmp_path / "elsewhere", results=results))


def test_keep_skips_a_run_that_has_not_finished(tmp_path, capsys):
    from experiments import keep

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
    from experiments import keep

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


def test_restore_kept_puts_back_only_runs_whose_checkpoints_nothing_left_needs(tmp_path):
    study = goal_transfer.GoalTransferConfig(
        task="fetch_reach",
        seeds=(0,),
        settings=("far_left", "far_right"),
        run_root=tmp_path / "runs",
        results=tmp_path / "results",
    )
    top = pathlib.Path("fetch_reach") / "goal_transfer"

    def write(root, cell, epochs=1, records=1, evaluated=False):
        run = root / top / cell / "seed_0"
        run.mkdir(parents=True)
        (run / "config.json").write_text(json.dumps({"epochs": epochs, "stop_at_success": None}))
        lines = [json.dumps({"epoch": i, "eval/success_rate": 0.5}) for i in range(records)]
        (run / "metrics.jsonl").write_text("".join(line + "\n" for line in lines))
        if evaluated:
            (run / goal_transfer.STANDARD_EVAL).write_text('{"success_rate": 1.0}\n')
        return run

    kept = study.results
    write(kept, "scratch/0_far_left")  # best_earlier/1 starts from it, and is kept
    write(kept, "scratch/1_far_right", evaluated=True)
    write(kept, "best_earlier/1_far_right", evaluated=True)
    write(kept, "cvae/0_far_left")  # both/1 starts from it, and is not kept
    write(kept, "cvae/1_far_right")  # the chain's last run, its standard evaluation not kept
    write(kept, "no_her/0_far_left")
    write(kept, "no_her/1_far_right", epochs=2, evaluated=True)  # unfinished
    existing = write(study.run_root, "no_her/0_far_left", records=0)  # never overwritten
    restored = goal_transfer.restore_kept(study)
    assert sorted(str(run.relative_to(study.run_root / top)) for run in restored) == [
        "best_earlier/1_far_right/seed_0",
        "scratch/0_far_left/seed_0",
        "scratch/1_far_right/seed_0",
    ]
    assert (restored[0] / "config.json").exists()
    assert (study.run_root / top / "scratch/1_far_right/seed_0" / "standard_eval.json").exists()
    assert (existing / "metrics.jsonl").read_text() == ""
    assert goal_transfer.restore_kept(study) == []  # restored once


def test_each_chain_ends_in_a_short_standard_evaluation_of_its_last_run(tmp_path):
    study = goal_transfer.GoalTransferConfig(
        task="fetch_reach", seeds=(0, 1), settings=("far_left", "far_right"), run_root=tmp_path
    )
    jobs = goal_transfer.jobs(study)
    evaluations = [job for job in jobs if job.key.endswith(goal_transfer.STANDARD_EVAL)]
    assert len(evaluations) == 2 * len(goal_transfer.CONDITIONS)
    assert all(job.short for job in evaluations)
    assert not any(job.short for job in jobs if job not in evaluations)
    assert all(job.after == (job.key.rsplit("/", 1)[0],) for job in evaluations)


def test_a_sac_study_lives_beside_the_ddpg_one(tmp_path):
    study = goal_transfer.GoalTransferConfig(task="fetch_reach", learner="sac", run_root=tmp_path)
    config = goal_transfer.run_config(
        study, "both", 1, 0, init_from=tmp_path / "a", cvae_from=tmp_path / "b"
    )
    assert config.learner == "sac" and config.validate()
    setting = study.setting_names[1]
    assert config.experiment == f"goal_transfer_sac/both/1_{setting}"
    assert study.study_dir == tmp_path / "fetch_reach" / "goal_transfer_sac"
    assert config.agent.cvae.init_from == (str(tmp_path / "b"),)
    # The guidance the single-setting studies measured best: KL with pi~'s std as the floor.
    assert config.agent.cvae.kl_min_std == 0.2 and not config.agent.cvae.q_filter
    assert config.agent.cvae.kl_weight == 0.05
    reach_grid = dataclasses.replace(study, q_filter=True, kl_min_std=1e-3)  # as it ran
    as_run = goal_transfer.run_config(reach_grid, "cvae", 1, 0, cvae_from=tmp_path / "b")
    assert as_run.agent.cvae.q_filter and as_run.agent.cvae.kl_min_std == 1e-3
    scratch = goal_transfer.run_config(study, "scratch", 1, 0)
    assert not scratch.agent.cvae.enabled and scratch.agent.cvae.kl_weight == 0.0


def _fake_run(folder: pathlib.Path, curve, epochs: int, minutes_per_epoch: float = 1.0):
    """A run directory whose evaluations follow `curve` (one per epoch of 1,000 steps)."""
    folder.mkdir(parents=True)
    (folder / "config.json").write_text(json.dumps({"epochs": epochs}))
    records = [
        {
            "epoch": i,
            "env_steps": 1000 * (i + 1),
            "wall_clock": 60 * minutes_per_epoch * (i + 1),
            "eval/success_rate": rate,
        }
        for i, rate in enumerate(curve)
    ]
    (folder / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))


def test_each_condition_is_compared_with_scratch_seed_by_seed(tmp_path):
    study = goal_transfer.GoalTransferConfig(
        task="fetch_push", seeds=(0, 1, 2, 3), settings=("far_left",), run_root=tmp_path
    )
    assert study.thresholds[0] == 0.5
    root = tmp_path / "fetch_push"
    cvae = root / goal_transfer.run_experiment("cvae", 0, "far_left")
    scratch = root / goal_transfer.run_experiment("scratch", 0, "far_left")
    _fake_run(scratch / "seed_0", [0.1, 0.2, 0.3, 0.6], 4)  # 0.5 at 4k steps, 4 minutes
    _fake_run(cvae / "seed_0", [0.6, 0.7, 0.8, 0.9], 4, minutes_per_epoch=2)  # 1k, 2 minutes
    _fake_run(scratch / "seed_1", [0.1, 0.6, 0.6, 0.6], 4)  # 2k
    _fake_run(cvae / "seed_1", [0.1, 0.1, 0.1, 0.1], 4)  # missed it, finished
    _fake_run(scratch / "seed_2", [0.1, 0.1, 0.1, 0.1], 4)
    _fake_run(cvae / "seed_2", [0.1, 0.2], 4)  # still running, missed it so far: left out
    _fake_run(scratch / "seed_3", [0.1, 0.1, 0.1, 0.1], 4)
    _fake_run(cvae / "seed_3", [0.1, 0.1, 0.5], 4)  # still running, but reached it
    rows = goal_transfer.against_scratch(study)
    assert [(r["condition"], r["index"]) for r in rows] == [("cvae", 0)]  # (d)'s setting 0 = (c)
    (row,) = rows
    assert row["steps_0.5"] == [0.25] and row["minutes_0.5"] == [0.5]
    assert row["only_scratch_0.5"] == 1 and row["only_this_0.5"] == 1
    assert row["neither_0.5"] == 0
    table = goal_transfer._paired_markdown(rows, study.thresholds)
    assert "| cvae / 0_far_left | 0.25 [0.25, 0.25] (1); 1 reached only here; 1 reached" in table
