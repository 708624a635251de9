"""The training entry point end to end on a tiny budget: outputs, resume, bad input."""

import dataclasses
import json

import jax
import numpy as np
import pytest

from agents.config import AgentConfig
from experiments import evaluate, io, plot, summarize
from experiments.config import VIDEO, TrainConfig
from experiments.loop import train
from tests.helpers import TINY_AGENT, tiny_config


def _config(tmp_path, **overrides):
    return tiny_config(tmp_path, **overrides)


def test_tiny_run_writes_its_outputs(tmp_path):
    config = _config(tmp_path, video=VIDEO, video_episodes=1)
    summary = train(config, progress=False)
    run = config.run_dir
    assert json.loads((run / "config.json").read_text())["task"] == "fetch_reach"
    records = io.read_metrics(run)
    assert [r["epoch"] for r in records] == [0, 1, 2]
    for key in (
        "eval/success_rate",
        "train/success_rate",
        "loss/critic",
        "loss/actor",
        "q/mean",
        "env_steps",
        "wall_clock",
    ):
        assert key in records[-1]
    assert records[-1]["env_steps"] == 3 * 2 * 2 * 50
    # Where each epoch's time went: every part measured, together no more than the epoch.
    from experiments.loop import TIME_KEYS

    for record in records[1:]:
        parts = [record[f"time/{key}"] for key in TIME_KEYS]
        assert min(parts) >= 0 and record["time/physics"] > 0 and record["time/learner"] > 0
    epoch_2 = records[2]["wall_clock"] - records[1]["wall_clock"]
    measured = sum(records[2][f"time/{key}"] for key in TIME_KEYS if key != "checkpoint")
    # The parts account for the epoch's wall-clock within 5 % (its checkpoint is the next's).
    assert 0.95 * epoch_2 <= measured <= epoch_2
    assert (run / "checkpoints" / "latest.npz").exists()
    assert (run / "checkpoints" / "best.npz").exists()
    assert (run / "success_rate.png").stat().st_size > 1000
    assert (run / "final_policy.mp4").stat().st_size > 1000
    # The time after the last epoch: the video's share of it measured apart.
    assert 0 < summary["video_seconds"] <= summary["finish_seconds"]
    assert summary["trace_counts"]["train_cycle"] == 1
    # evaluate and plot read the run.
    result = evaluate.main(evaluate.EvaluateConfig(path=run, episodes=3))
    # The command evaluates the run's best policy on its seed's episodes: the library's rate of
    # that checkpoint and seed, and the same again.
    from experiments.evaluation import evaluate_policy

    seed = evaluate.EvaluateConfig(path=run).seed
    direct, _ = evaluate_policy("fetch_reach", run / "checkpoints" / "best.npz", 3, seed)
    assert result["episodes"] == 3 and result["success_rate"] == direct
    again = evaluate.main(evaluate.EvaluateConfig(path=run, episodes=3))
    assert again["success_rate"] == result["success_rate"]
    with pytest.raises(ValueError, match="has no CVAE"):
        evaluate.main(evaluate.EvaluateConfig(path=run, episodes=3, policy="cvae"))
    from experiments import diagnose

    report = diagnose.main(diagnose.DiagnoseConfig(path=run, samples=32))
    assert "policy_kl" not in report and len(report["saturated_fraction"]) == 4
    out = plot.plot_runs([run.parent], tmp_path / "p.png")
    assert out.stat().st_size > 1000
    table = summarize.main(summarize.SummarizeConfig(paths=(run.parent,), thresholds=(0.0,)))
    assert "| 1 |" in table  # one seed
    minutes = summarize.summarize(run.parent, thresholds=(0.0,))["minutes_to_0.0"][0]
    in_seconds = summarize.main(
        summarize.SummarizeConfig(paths=(run.parent,), thresholds=(0.0,), seconds=True)
    )
    assert "seconds to 0.0" in in_seconds and f"| {60 * minutes:.1f} |" in in_seconds
    # A budget cuts the run: only the first of its 3 evaluations (200 env steps each) counts.
    full, cut = summarize.summarize(run.parent), summarize.summarize(run.parent, max_steps=250)
    assert (full["steps"], cut["steps"]) == ([600], [200])
    with pytest.raises(ValueError, match="no evaluation within"):
        summarize.summarize(run.parent, max_steps=100)
    # The pace: seconds per 100k steps of the median epoch (3 epochs of 200 steps here), which
    # one slow epoch does not move.
    epochs = np.diff([0.0] + [r["wall_clock"] for r in records])
    assert full["pace"] == [pytest.approx(np.median(epochs) / 200 * 1e5)]
    assert "s per 100k steps (median epoch)" in table
    slow = [{"wall_clock": t, "env_steps": 100 * (i + 1)} for i, t in enumerate([10, 20, 90, 100])]
    assert summarize.pace(slow) == pytest.approx(1e4)  # epochs of 10, 10, 70 and 10 s


@pytest.mark.parametrize("learner", ["ddpg", "sac"])
def test_each_learner_learns_fetch_reach_through_the_cli(tmp_path, learner, capsys):
    from experiments import cli
    from experiments import train as train_module

    # The default schedule on networks of 128 x 2: both learners reach 0.8 in 3 epochs of 1000
    # steps (seed 0), in two thirds of the minutes the default 256 x 3 takes.
    args = ["--task", "fetch_reach", "--learner", learner, "--run-root", str(tmp_path)]
    args += ["--agent.hidden-sizes", "128", "128"]
    args += [
        "--epochs",
        "6",
        "--stop-at-success",
        "0.8",
        "--video",
        "None",
        "--eval-episodes",
        "10",
    ]
    summary = cli.run(train_module.main, TrainConfig, args)
    assert summary["best_eval_success"] >= 0.8, summary
    saved = json.loads((tmp_path / "fetch_reach/default/seed_0/config.json").read_text())
    assert saved["learner"] == learner
    # The saved policy is the learner's: evaluate rebuilds it from the run's own settings.
    result = evaluate.main(
        evaluate.EvaluateConfig(path=tmp_path / "fetch_reach/default/seed_0", episodes=10)
    )
    assert result["success_rate"] >= 0.5


@pytest.mark.parametrize("learner", ["ddpg", "sac"])
def test_resume_reproduces_the_uninterrupted_run(tmp_path, learner):
    full = _config(tmp_path / "full", learner=learner)
    train(full, progress=False)
    part = _config(tmp_path / "part", epochs=1, learner=learner)
    train(part, progress=False)
    assert json.loads((part.run_dir / "config.json").read_text())["epochs"] == 1
    train(dataclasses.replace(part, epochs=3, resume=True), progress=False)
    # config.json records the budget the resumed run was extended to.
    assert json.loads((part.run_dir / "config.json").read_text())["epochs"] == 3
    a, b = io.read_metrics(full.run_dir), io.read_metrics(part.run_dir)
    assert len(a) == len(b) == 3
    # host.json: where the run trained; resumed on the same host, one entry from epoch 0.
    hosts = json.loads((part.run_dir / io.HOST).read_text())
    assert [h["from_epoch"] for h in hosts] == [0]
    assert hosts[0]["cpus"] >= 1 and hosts[0]["packages"]["jax"] == jax.__version__
    for x, y in zip(a, b):
        for key in (
            "eval/success_rate",
            "train/success_rate",
            "loss/critic",
            "loss/actor",
            "q/mean",
            "env_steps",
            "sgd_steps",
        ):
            assert x[key] == y[key], key
    state_a = io.load_checkpoint(full.run_dir / "checkpoints" / "latest.npz")["state"]
    state_b = io.load_checkpoint(part.run_dir / "checkpoints" / "latest.npz")["state"]
    assert state_a.paths == state_b.paths
    for leaf_a, leaf_b in zip(state_a.leaves, state_b.leaves):
        np.testing.assert_array_equal(leaf_a, leaf_b)


def test_existing_run_dir_is_not_overwritten(tmp_path):
    config = _config(tmp_path, epochs=1)
    train(config, progress=False)
    before = (config.run_dir / "metrics.jsonl").read_text()
    with pytest.raises(io.RunDirectoryExistsError, match="--overwrite"):
        train(config, progress=False)
    assert (config.run_dir / "metrics.jsonl").read_text() == before
    train(dataclasses.replace(config, overwrite=True), progress=False)
    assert len(io.read_metrics(config.run_dir)) == 1


def test_corrupt_and_mismatched_checkpoints(tmp_path):
    config = _config(tmp_path, epochs=1)
    train(config, progress=False)
    latest = config.run_dir / "checkpoints" / "latest.npz"
    data = latest.read_bytes()
    latest.write_bytes(data[: len(data) // 2])
    with pytest.raises(io.CheckpointError, match="corrupt"):
        train(dataclasses.replace(config, epochs=2, resume=True), progress=False)
    latest.write_bytes(data)
    # Resuming with other settings names them; a setting added since (absent from the
    # checkpoint) counts as its default.
    changed = dataclasses.replace(TINY_AGENT, polyak=0.5)
    with pytest.raises(io.CheckpointError, match=r"agent.polyak is 0.95 in the checkpoint, 0.5"):
        train(dataclasses.replace(config, epochs=2, resume=True, agent=changed), progress=False)
    payload = io.load_checkpoint(latest)
    del payload["config"]["agent"]["cvae"]["batch_size"], payload["config"]["goal_range"]
    io.save_checkpoint(latest, payload)
    train(dataclasses.replace(config, epochs=2, resume=True), progress=False)
    assert len(io.read_metrics(config.run_dir)) == 2
    # A policy from another network size does not fit.
    bigger = dataclasses.replace(TINY_AGENT, hidden_sizes=(32, 32))
    other = _config(tmp_path / "other", epochs=1, agent=bigger, init_from=config.run_dir)
    with pytest.raises(io.CheckpointError, match="shape"):
        train(other, progress=False)


def test_init_from_starts_from_the_saved_policy(tmp_path):
    source = _config(tmp_path / "source", epochs=1)
    train(source, progress=False)
    target = _config(tmp_path / "target", epochs=1, init_from=source.run_dir, seed=3)
    train(target, progress=False)
    saved = io.load_checkpoint(source.run_dir / "checkpoints" / "best.npz")["state"].as_dict()
    assert float(saved[".observation_stats.count"]) > 0
    # The new run starts from exactly the saved policy, critic and normaliser (its own seed's
    # fresh parameters replaced), and keeps its own key and counters.
    import jax

    from agents.checkpoint import as_tree
    from experiments.agent import Agent
    from experiments.transfer import load_policy_into

    agent = Agent(TINY_AGENT, __import__("tasks").load("fetch_reach").task.goal_spec)
    fresh = agent.learner.init(jax.random.PRNGKey(3))
    start = as_tree(load_policy_into(fresh, source.run_dir, agent.learner)).as_dict()
    fresh = as_tree(fresh).as_dict()
    copied = 0
    for path, value in start.items():
        field = path[1:].split("[")[0].split(".")[0]
        if field in agent.learner.policy_fields:
            np.testing.assert_array_equal(value, saved[path], err_msg=path)
            copied += not np.array_equal(value, fresh[path])
        else:
            np.testing.assert_array_equal(value, fresh[path], err_msg=path)
    assert copied > 10  # weights, biases and statistics that differ from the fresh ones
    # A policy of a task of other sizes with no feature in common does not fit: one line
    # naming both tasks and sizes.
    reach = _config(tmp_path / "hand", epochs=1, task="hand_reach", init_from=source.run_dir)
    with pytest.raises(ValueError, match=r"fetch_reach \(observation 10, goal 3\).*63.*share no"):
        train(reach, progress=False)
    # A policy of the other learner does not fit: one line naming both.
    sac = _config(tmp_path / "sac", epochs=1, init_from=source.run_dir, learner="sac")
    with pytest.raises(ValueError, match="trained by --learner ddpg, this run is sac"):
        train(sac, progress=False)


@pytest.mark.parametrize(
    "overrides, match",
    [
        (dict(agent=AgentConfig(actor_learning_rate=-1.0)), "actor_learning_rate"),
        (dict(task="fetch_rech"), "fetch_reach"),
        (dict(agent=AgentConfig(batch_size=4096, buffer_size=1000)), "larger than the replay"),
        (dict(epochs=0), "epochs"),
        (dict(overwrite=True, resume=True), "overwrite"),
        (dict(touch_sensors="boolean"), "needs a hand task"),
        (dict(max_minutes=0.0), "max_minutes"),
        (dict(task="hand_reach", goal_range=0.1), "need a Fetch task"),
        (dict(goal_range=0.0), "goal_range"),
        (dict(learner="sac", agent=AgentConfig(noise_eps=0.3)), "noise_eps is a DDPG setting"),
        (dict(learner="td3"), "unknown learner"),
    ],
)
def test_bad_configs_raise_clear_errors(tmp_path, overrides, match):
    with pytest.raises(ValueError, match=match):
        train(_config(tmp_path, **overrides), progress=False)


def test_a_goal_setting_moves_and_shrinks_the_goal_region():
    import tasks
    from tasks.adapter import GoalEnv

    config = TrainConfig(task="fetch_push", goal_offset=(0.05, -0.1, 0.0), goal_range=0.03)
    env = GoalEnv(tasks.load("fetch_push", seed=0, **config.env_kwargs))
    grip = env.task.initial_gripper_xpos
    goals = np.stack([env.reset().observation.desired_goal for _ in range(100)])
    offsets = goals[:, :2] - grip[:2]
    assert np.all(np.abs(offsets - [0.05, -0.1]) <= 0.03 + 1e-5)
    assert np.ptp(offsets, axis=0).min() > 0.04  # the region is sampled, not one point


@pytest.mark.parametrize(
    "task, touch", [("hand_reach", "boolean"), ("hand_block_rotate_z", "none")]
)
def test_hand_tasks_train_with_no_agent_changes(tmp_path, task, touch):
    # A tiny wall-clock budget stops the run after its first epoch (of 3).
    config = _config(
        tmp_path,
        task=task,
        touch_sensors=touch,
        cycles_per_epoch=1,
        num_envs=2,
        max_minutes=1e-4,
        video=None,  # the run's own video is tested on Fetch (test_tiny_run_writes_its_outputs)
    )
    summary = train(config, progress=False)
    records = io.read_metrics(config.run_dir)
    episode_length = 50 if task == "hand_reach" else 100
    assert records[-1]["env_steps"] == 2 * episode_length
    assert np.isfinite(records[-1]["loss/critic"])
    assert summary["trace_counts"]["train_cycle"] == 1
    # The saved policy evaluates on the same observation (touch included); one video, of
    # evaluate's, checks the hand's camera.
    video = tmp_path / "eval.mp4" if task == "hand_reach" else None
    result = evaluate.main(
        evaluate.EvaluateConfig(path=config.run_dir, episodes=2, video=video, video_episodes=1)
    )
    # Evaluation is deterministic for a seed: the same episodes again give the same rate.
    again = evaluate.main(evaluate.EvaluateConfig(path=config.run_dir, episodes=2))
    assert result["episodes"] == 2 and result["success_rate"] == again["success_rate"]
    if video is not None:
        assert video.stat().st_size > 1000 and result["video"] == str(video)


def _fake_run(path, successes, stop_at_success=0.97):
    path.mkdir(parents=True)
    (path / "config.json").write_text(json.dumps({"stop_at_success": stop_at_success}))
    with open(path / "metrics.jsonl", "w") as file:
        for epoch, success in enumerate(successes):
            record = {"epoch": epoch, "env_steps": 100 * (epoch + 1)}
            record.update({"wall_clock": 60.0 * (epoch + 1), "eval/success_rate": success})
            file.write(json.dumps(record) + "\n")


def test_mean_curve_holds_a_seed_that_stopped_at_its_target(tmp_path):
    _fake_run(tmp_path / "arm" / "seed_0", [0.2, 0.98])  # stopped: reached 0.97
    _fake_run(tmp_path / "arm" / "seed_1", [0.0, 0.2, 0.4, 0.6])
    x, values = plot._mean_curve(plot.curves(tmp_path / "arm", "eval/success_rate"), 0)
    np.testing.assert_array_equal(x, [100, 200, 300, 400])
    np.testing.assert_allclose(values.mean(0), [0.1, 0.59, 0.69, 0.79])
    # A seed cut short below its target (stopped for time) ends the mean where it ends.
    _fake_run(tmp_path / "arm" / "seed_2", [0.1, 0.1, 0.1])
    x, values = plot._mean_curve(plot.curves(tmp_path / "arm", "eval/success_rate"), 0)
    assert len(x) == 3 and values.shape == (3, 3)
    out = plot.plot_runs([tmp_path / "arm"], tmp_path / "kl.png", metric="eval/success_rate")
    assert out.stat().st_size > 1000
    low = plot.plot_runs([tmp_path / "arm"], tmp_path / "low.png", ymax=0.25)
    assert low.stat().st_size > 1000 and low.read_bytes() != out.read_bytes()
    with pytest.raises(ValueError, match="ymax must be a positive number"):
        plot.plot_runs([tmp_path / "arm"], tmp_path / "bad.png", ymax=0.0)
    # A seed that does not log a metric (older than it) is left out of that metric's curve.
    with open(tmp_path / "arm" / "seed_1" / "metrics.jsonl", "a") as file:
        record = {"epoch": 4, "env_steps": 500, "wall_clock": 300.0, "eval/success_rate": 0.7}
        file.write(json.dumps({**record, "actor/saturated_fraction": 0.25}) + "\n")
    (saturation,) = plot.curves(tmp_path / "arm", "actor/saturated_fraction")
    np.testing.assert_array_equal(saturation[2], [0.25])
    with pytest.raises(ValueError, match="logs 'loss/actor'"):
        plot.curves(tmp_path / "arm", "loss/actor")


def test_host_json_lists_each_host_a_run_trained_on(tmp_path, monkeypatch):
    here = io.host()
    assert io.record_host(tmp_path, 0) == [{"from_epoch": 0, **here}]
    assert len(io.record_host(tmp_path, 3)) == 1  # resumed on the same host
    monkeypatch.setattr(io, "host", lambda: {**here, "cpu": "another"})
    hosts = io.record_host(tmp_path, 5)
    assert [(h["from_epoch"], h["cpu"]) for h in hosts] == [(0, here["cpu"]), (5, "another")]
    assert io.hosts_differ(hosts[:1], hosts[1:]) == f"cpu {here['cpu']} kept, another now"
    assert io.hosts_differ(hosts[:1], hosts) == "1 hosts kept, 2 now"
    assert io.hosts_differ(hosts, hosts) is None
    (tmp_path / io.HOST).write_text("[{torn")
    assert [h["from_epoch"] for h in io.record_host(tmp_path, 7)] == [7]
    assert [h["from_epoch"] for h in io.record_host(tmp_path, 0)] == [0]  # a new run
