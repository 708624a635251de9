"""Bad inputs as a new user would give them, against the API and the CLI: each gets one clear
error and loses nothing (issue "a run loses nothing and runs no code from a file")."""

import dataclasses
import json
import os
import pathlib
import pickle
import shutil
import subprocess
import sys
import zipfile

import numpy as np
import pytest

from agents.checkpoint import CheckpointError
from experiments import convert_checkpoint, evaluate, io, plot, summarize
from experiments.config import TrainConfig
from experiments.loop import train
from tests.helpers import TINY_AGENT, tiny_config

REPOSITORY = pathlib.Path(__file__).resolve().parents[2]
clear_error = pytest.mark.verdict("clear error")
nothing_lost = pytest.mark.verdict("nothing lost")
resumed_exactly = pytest.mark.verdict("resumed exactly")


def _config(run_root, **overrides) -> TrainConfig:
    return tiny_config(run_root, **{"epochs": 1, **overrides})


@pytest.fixture(scope="module")
def pristine_run(tmp_path_factory) -> TrainConfig:
    config = _config(tmp_path_factory.mktemp("pristine"))
    train(config, progress=False)
    return config


@pytest.fixture
def run(tmp_path, pristine_run) -> TrainConfig:
    """A finished one-epoch run of this test's own (a copy of one trained once per module)."""
    config = dataclasses.replace(pristine_run, run_root=tmp_path / "runs")
    shutil.copytree(pristine_run.run_dir, config.run_dir)
    return config


def _snapshot(folder: pathlib.Path) -> dict:
    return {p.relative_to(folder): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()}


class _Payload:
    """Unpickling this runs `touch MARKER`: the kind of file a hostile checkpoint is."""

    marker = ""

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


# --- 1. checkpoints hold no code -------------------------------------------------------------


@clear_error
def test_a_pickle_that_would_run_code_is_refused_without_running_it(run, tmp_path):
    marker = tmp_path / "ran"
    _Payload.marker = str(marker)
    latest = run.run_dir / "checkpoints" / io.LATEST
    latest.write_bytes(pickle.dumps({"format": "cvae-her-checkpoint/1", "x": _Payload()}))
    for call in (
        lambda: io.load_checkpoint(latest),
        lambda: train(dataclasses.replace(run, epochs=2, resume=True), progress=False),
        lambda: evaluate.main(evaluate.EvaluateConfig(path=latest, episodes=1)),
        lambda: train(_config(tmp_path / "b", init_from=latest), progress=False),
    ):
        with pytest.raises(CheckpointError, match="convert_checkpoint"):
            call()
    assert not marker.exists()


@clear_error
def test_an_npz_with_an_object_array_is_refused_without_running_it(run, tmp_path):
    marker = tmp_path / "ran"
    _Payload.marker = str(marker)
    latest = run.run_dir / "checkpoints" / io.LATEST
    with zipfile.ZipFile(latest, "a") as archive:  # replace array a0 by a pickled object array
        with archive.open("a0.npy", "w") as member:
            np.lib.format.write_array(member, np.array([_Payload()], object), allow_pickle=True)
    with pytest.raises(CheckpointError, match="corrupt"):
        io.load_checkpoint(latest)
    assert not marker.exists()


@clear_error
@pytest.mark.parametrize(
    "damage, match",
    [
        (lambda data: data[: len(data) // 2], "corrupt"),
        (lambda data: b"", "not a cvae-her-checkpoint"),
        (lambda data: data[:100] + bytes(len(data) - 100), "corrupt"),
    ],
    ids=["truncated", "empty", "zeroed"],
)
def test_a_damaged_checkpoint_is_named(run, damage, match):
    latest = run.run_dir / "checkpoints" / io.LATEST
    latest.write_bytes(damage(latest.read_bytes()))
    with pytest.raises(CheckpointError, match=match):
        train(dataclasses.replace(run, epochs=2, resume=True), progress=False)


@clear_error
def test_a_checkpoint_with_missing_keys_names_them(run):
    latest = run.run_dir / "checkpoints" / io.LATEST
    payload = io.load_checkpoint(latest, required=())
    del payload["replay_episodes"], payload["act_key"], payload["kind"]
    io.save_checkpoint(latest, payload)
    with pytest.raises(CheckpointError, match="lacks replay_episodes, act_key"):
        train(dataclasses.replace(run, epochs=2, resume=True), progress=False)


@clear_error
def test_a_cvae_checkpoint_is_not_a_run_checkpoint(tmp_path):
    from agents.cvae.config import CVAEConfig

    agent = dataclasses.replace(TINY_AGENT, cvae=CVAEConfig(enabled=True, hidden_sizes=(8,)))
    config = _config(tmp_path, agent=agent)
    train(config, progress=False)
    cvae = config.run_dir / "checkpoints" / io.CVAE
    with pytest.raises(CheckpointError, match="holds a 'cvae' checkpoint"):
        evaluate.main(evaluate.EvaluateConfig(path=cvae, episodes=1))
    follow = _config(tmp_path / "f", agent=agent, init_from=cvae)
    with pytest.raises(CheckpointError, match="holds a 'cvae' checkpoint"):
        train(follow, progress=False)


@resumed_exactly
def test_a_trusted_pickle_converts_and_resumes(tmp_path):
    from agents.ddpg_her.learning import make_learner

    full = _config(tmp_path / "full", epochs=2)
    train(full, progress=False)
    part = _config(tmp_path / "part", epochs=1)
    train(part, progress=False)
    # Write part's latest checkpoint as format 1 did: one pickle of the live objects.
    latest = part.run_dir / "checkpoints" / io.LATEST
    payload = io.load_checkpoint(latest, required=io.RESUME_KEYS)
    import tasks

    spec = tasks.load("fetch_reach").task.goal_spec
    template = make_learner(TINY_AGENT, spec).init(__import__("jax").random.PRNGKey(0))
    state = io.restore_like(template, payload["state"], "state", as_numpy=True)
    old = {
        "format": "cvae-her-checkpoint/1",
        "config": payload["config"],
        "epoch": np.asarray(payload["epoch"]),
        "env_steps": payload["env_steps"],
        "elapsed": payload["elapsed"],
        "best_success": payload["best_success"],
        "eval_success": payload["eval_success"],
        "state": state,
        "replay": {
            "episodes": dict(payload["replay_episodes"].as_dict()),
            "size": payload["replay_size"],
            "insert_index": payload["replay_insert_index"],
        },
        "act_key": payload["act_key"],
        "train_env_random_state": payload["train_env_random_state"],
        "eval_env_random_state": payload["eval_env_random_state"],
    }
    from agents.types import Episodes

    episodes = old["replay"]["episodes"]
    old["replay"]["episodes"] = Episodes(**{k.lstrip("."): v for k, v in episodes.items()})
    latest.unlink()
    (latest.with_suffix(".pkl")).write_bytes(pickle.dumps(old))
    (part.run_dir / "checkpoints" / io.BEST).unlink()
    with pytest.raises(CheckpointError, match="convert_checkpoint"):
        train(dataclasses.replace(part, epochs=2, resume=True), progress=False)
    written = convert_checkpoint.main(convert_checkpoint.ConvertConfig(paths=(part.run_dir,)))
    assert written == [latest]
    train(dataclasses.replace(part, epochs=2, resume=True), progress=False)
    keys = ("epoch", "env_steps", "sgd_steps", "eval/success_rate", "loss/critic", "loss/actor")
    a, b = io.read_metrics(full.run_dir), io.read_metrics(part.run_dir)
    assert [[r[k] for k in keys] for r in a] == [[r[k] for k in keys] for r in b]


# --- 2. the run directory is touched only once the run can start ----------------------------


@nothing_lost
@pytest.mark.parametrize(
    "overrides, match",
    [
        (dict(goal_offset=(0.0, 0.0, float("inf"))), "goal_offset must be finite"),
        (dict(goal_range=float("nan")), "goal_range"),
        (dict(agent=dataclasses.replace(TINY_AGENT, hidden_sizes=(32,))), "structure"),
        (dict(init_from=pathlib.Path("no/such/run")), "does not exist"),
        (dict(agent=dataclasses.replace(TINY_AGENT, batch_size=4096)), "larger than the replay"),
    ],
    ids=["inf_offset", "nan_range", "other_network", "missing_init_from", "batch_too_big"],
)
def test_overwrite_with_a_run_that_cannot_start_deletes_nothing(run, overrides, match):
    before = _snapshot(run.run_dir)
    if "agent" in overrides and "hidden_sizes" in str(overrides["agent"]):
        overrides = {**overrides, "init_from": run.run_dir}
    with pytest.raises((ValueError, CheckpointError), match=match):
        train(dataclasses.replace(run, overwrite=True, **overrides), progress=False)
    assert _snapshot(run.run_dir) == before


@nothing_lost
def test_overwrite_from_its_own_run_loads_it_before_deleting_it(run):
    train(dataclasses.replace(run, overwrite=True, init_from=run.run_dir), progress=False)
    assert [r["epoch"] for r in io.read_metrics(run.run_dir)] == [0]


@nothing_lost
def test_a_run_that_failed_before_its_first_epoch_does_not_block_the_next(tmp_path):
    config = _config(tmp_path)
    config.run_dir.mkdir(parents=True)
    (config.run_dir / "config.json").write_text("{}")
    (config.run_dir / "checkpoints").mkdir()
    train(config, progress=False)
    assert len(io.read_metrics(config.run_dir)) == 1


@nothing_lost
def test_kept_results_without_checkpoints_are_not_replaced_silently(run):
    shutil.rmtree(run.run_dir / "checkpoints")
    before = _snapshot(run.run_dir)
    with pytest.raises(io.RunDirectoryExistsError):
        train(run, progress=False)
    with pytest.raises(CheckpointError, match="no checkpoint"):
        train(dataclasses.replace(run, resume=True, epochs=2), progress=False)
    assert _snapshot(run.run_dir) == before


# --- 3. resume compares every setting that changes results ----------------------------------


@clear_error
@pytest.mark.parametrize(
    "overrides, match",
    [
        (dict(cycles_per_epoch=None), "cycles_per_epoch is 2 in the checkpoint, 10 now"),
        (dict(eval_episodes=3), "eval_episodes"),
        (dict(goal_range=0.1), "goal_range"),
        (dict(reward_type="dense"), "reward_type"),
        (dict(agent=dataclasses.replace(TINY_AGENT, n_batches=3)), "agent.n_batches"),
    ],
    ids=["cycles", "eval_episodes", "goal_range", "reward_type", "n_batches"],
)
def test_resume_with_other_results_settings_is_refused(run, overrides, match):
    before = _snapshot(run.run_dir)
    with pytest.raises(CheckpointError, match=match):
        train(dataclasses.replace(run, epochs=2, resume=True, **overrides), progress=False)
    assert _snapshot(run.run_dir) == before


@resumed_exactly
def test_resume_may_change_the_budget_and_the_outputs(run):
    changed = dataclasses.replace(
        run, epochs=2, resume=True, max_minutes=10.0, num_threads=1, stop_at_success=1.0
    )
    train(changed, progress=False)
    assert [r["epoch"] for r in io.read_metrics(run.run_dir)] == [0, 1]
    assert json.loads((run.run_dir / "config.json").read_text())["epochs"] == 2


# --- 4. props are checked when a task is built ----------------------------------------------


@clear_error
@pytest.mark.parametrize("task", ["fetch_push", "hand_block_rotate_z"])
@pytest.mark.parametrize(
    "build, match",
    [
        ("joint", "has its own joint"),
        ("massless", "has no mass"),
        ("no_geom", "no geom that collides"),
        ("visual_only", "no geom that collides"),
    ],
)
def test_a_bad_prop_is_named(task, build, match):
    from dm_control import composer, mjcf

    import tasks

    class Custom(composer.Entity):
        def _build(self):
            self._root = mjcf.RootElement(model=f"custom_{build}")
            body = self._root.worldbody.add("body", name="b")
            if build == "joint":
                body.add("joint", name="hinge", type="hinge")
                body.add("geom", type="box", size=[0.02] * 3, mass=1.0)
            elif build == "massless":
                body.add("geom", type="box", size=[0.02] * 3, mass=0.0)
            elif build == "no_geom":
                body.add("inertial", pos=[0, 0, 0], mass=1.0, diaginertia=[1e-4] * 3)
            else:
                body.add("geom", type="sphere", size=[0.02], contype=0, conaffinity=0)

        @property
        def mjcf_model(self):
            return self._root

    with pytest.raises(ValueError, match=match):
        tasks.load(task, prop=Custom())


# --- 5. metrics files -----------------------------------------------------------------------


@nothing_lost
def test_a_torn_last_metrics_line_is_dropped_and_a_damaged_one_is_named(run):
    metrics = run.run_dir / "metrics.jsonl"
    whole = metrics.read_text()
    metrics.write_text(whole + '{"epoch": 1, "env_st')
    with pytest.warns(UserWarning, match="torn last line"):
        assert len(io.read_metrics(run.run_dir)) == 1
    table = summarize.main(summarize.SummarizeConfig(paths=(run.run_dir,), thresholds=(0.0,)))
    assert "| 1 |" in table
    metrics.write_text('{"epoch": 0, "env_st\n' + whole)
    with pytest.raises(ValueError, match=r"metrics.jsonl, line 1"):
        io.read_metrics(run.run_dir)


@nothing_lost
def test_a_resume_rewrites_the_metrics_through_a_temporary_file(run, monkeypatch):
    metrics = run.run_dir / "metrics.jsonl"
    before = metrics.read_text()
    calls = []
    real_replace = os.replace

    def replace(source, target):
        calls.append(pathlib.Path(target).name)
        return real_replace(source, target)

    monkeypatch.setattr(os, "replace", replace)
    train(dataclasses.replace(run, epochs=2, resume=True), progress=False)
    assert "metrics.jsonl" in calls
    assert metrics.read_text().startswith(before)


# --- 6. crashes that were, and unclear errors -----------------------------------------------


@clear_error
def test_gym_env_step_before_reset_and_after_truncation():
    import gymnasium as gym

    from tasks.gym_adapter import GymGoalEnv

    env = GymGoalEnv("fetch_reach")
    with pytest.raises(gym.error.ResetNeeded, match="reset"):
        env.step(np.zeros(4))
    env.reset(seed=0)
    truncated = False
    while not truncated:
        *_, truncated, _ = env.step(np.zeros(4))
    with pytest.raises(gym.error.ResetNeeded, match="truncated"):
        env.step(np.zeros(4))
    with pytest.raises(ValueError, match=r"goals are \[..., 3\]"):
        env.compute_reward(np.zeros((5, 2)), np.zeros((5, 2)), {})
    with pytest.raises(ValueError, match="do not broadcast"):
        env.compute_reward(np.zeros((5, 3)), np.zeros((4, 3)), {})


@clear_error
def test_plot_and_summarize_name_their_bad_input(run, tmp_path):
    with pytest.raises(ValueError, match="1 labels for 2 paths"):
        plot.plot_runs([run.run_dir, run.run_dir], tmp_path / "p.png", labels=["one"])
    (run.run_dir / "metrics.jsonl").write_text("")
    with pytest.raises(ValueError, match="holds no evaluation"):
        summarize.summarize(run.run_dir)


@clear_error
def test_render_names_an_unknown_camera(tmp_path):
    from experiments import render

    config = render.RenderConfig(task="fetch_reach", camera="nope", video=tmp_path / "v.mp4")
    with pytest.raises(ValueError, match="no camera 'nope' in fetch_reach; its cameras"):
        render.render_episodes(config)


@clear_error
@pytest.mark.parametrize("seed", ["abc", 1.5, -1, True])
def test_a_bad_seed_is_named(seed):
    import tasks

    with pytest.raises(ValueError, match="seed must be"):
        tasks.load("fetch_reach", seed=seed)


@clear_error
@pytest.mark.parametrize(
    "action", [np.zeros(4) + 1j, ["a", "b", "c", "d"]], ids=["complex", "text"]
)
def test_complex_and_non_numeric_actions_are_refused(goal_envs, action):
    from tasks.batched import BatchedGoalEnv

    env = goal_envs["fetch_reach"]
    env.reset()
    with pytest.raises(ValueError, match="complex|numbers"):
        env.step(action)
    batched = BatchedGoalEnv("fetch_reach", 2, seed=0)
    batched.reset()
    with pytest.raises(ValueError, match="complex|numbers"):
        batched.step(np.stack([np.asarray(action)] * 2))


# --- the CLI: one line per error ------------------------------------------------------------


def _cli(*args: str) -> subprocess.CompletedProcess:
    return subprocess.run(
        [sys.executable, *args], cwd=REPOSITORY, capture_output=True, text=True, timeout=300
    )


@clear_error
def test_cli_errors_are_one_line_and_debug_keeps_the_traceback(tmp_path):
    result = _cli("-m", "experiments.train", "--task", "fetch_rech", f"--run-root={tmp_path}")
    lines = result.stderr.strip().splitlines()
    assert result.returncode == 2, result.stderr
    assert len(lines) == 1 and lines[0].startswith("error:") and "fetch_reach" in lines[0]
    result = _cli("-m", "experiments.evaluate", str(tmp_path / "missing"), "--debug")
    assert result.returncode != 0 and "Traceback" in result.stderr
    result = _cli("-m", "experiments.summarize", str(tmp_path / "missing"))
    assert result.returncode == 2 and "Traceback" not in result.stderr
    assert result.stderr.startswith("error:")
