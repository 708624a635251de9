"""One writer per run folder, and nothing kept is replaced or mixed silently: the lock on a run
folder, no deletion without --overwrite, kept results that refuse another run, reports that
refuse mixed runs, a pickle conversion that runs no code, and checkpoints of another version."""

import dataclasses
import json
import os
import pathlib
import pickle
import shutil
import socket
import subprocess
import sys
import threading
import time

import pytest

from agents.checkpoint import CheckpointError
from experiments import convert_checkpoint, evaluate, io, keep, report
from experiments.loop import train
from tests.helpers import tiny_config, train_flags

REPOSITORY = pathlib.Path(__file__).resolve().parents[2]
clear_error = pytest.mark.verdict("clear error")
nothing_lost = pytest.mark.verdict("nothing lost")


def _snapshot(folder: pathlib.Path) -> dict:
    return {
        p.relative_to(folder): p.read_bytes()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name != io.LOCK
    }


# --- 1. one writer --------------------------------------------------------------------------


@nothing_lost
def test_a_second_writer_of_a_training_run_is_refused_and_the_first_finishes_whole(tmp_path):
    config = tiny_config(tmp_path, epochs=6, cycles_per_epoch=3, num_threads=1)
    first = subprocess.Popen(
        [sys.executable, "-m", "experiments.train", *train_flags(config)],
        cwd=REPOSITORY,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        metrics = config.run_dir / "metrics.jsonl"
        deadline = time.monotonic() + 240
        while not (metrics.exists() and metrics.read_text().count("\n") >= 1):
            assert first.poll() is None, first.stderr.read()
            assert time.monotonic() < deadline, "the first run logged no epoch"
            time.sleep(0.2)
        for second in (dataclasses.replace(config, resume=True), config):
            with pytest.raises(io.RunLockedError) as refused:
                train(second, progress=False)
            message = str(refused.value)
            assert f"pid {first.pid} on host {socket.gethostname()}" in message
            assert str(config.run_dir) in message and "\n" not in message
        assert first.wait(timeout=300) == 0, first.stderr.read()
    finally:
        if first.poll() is None:
            first.kill()
    assert [r["epoch"] for r in io.read_metrics(config.run_dir)] == list(range(6))
    # The lock went with the process: the folder can be resumed now.
    summary = train(dataclasses.replace(config, epochs=7, resume=True), progress=False)
    assert [r["epoch"] for r in io.read_metrics(summary["run_dir"])] == list(range(7))


@clear_error
def test_the_lock_waits_for_its_holder_when_asked_to(tmp_path):
    holder = io.RunLock(tmp_path / "run")
    with pytest.raises(io.RunLockedError, match=f"pid {os.getpid()}"):
        io.RunLock(tmp_path / "run")
    threading.Timer(0.5, holder.release).start()
    start = time.monotonic()
    with io.RunLock(tmp_path / "run", wait=30, poll=0.05):
        assert time.monotonic() - start >= 0.4
    with pytest.raises(io.RunDirectoryExistsError, match="is a file"):
        io.RunLock(tmp_path / "run" / io.LOCK)


@nothing_lost
def test_a_run_refused_before_it_starts_leaves_no_folder_behind(tmp_path):
    config = tiny_config(tmp_path, resume=True)
    with pytest.raises(CheckpointError, match="does not exist"):
        train(config, progress=False)
    assert not config.run_dir.exists()


# --- 2. no deletion without --overwrite -----------------------------------------------------


@nothing_lost
def test_a_folder_with_a_policy_and_a_user_file_is_kept_without_overwrite(tmp_path):
    config = tiny_config(tmp_path, epochs=1)
    train(config, progress=False)
    (config.run_dir / "notes.txt").write_text("my notes")
    (config.run_dir / "metrics.jsonl").unlink()
    (config.run_dir / "checkpoints" / io.LATEST).unlink()
    before = _snapshot(config.run_dir)
    assert {"checkpoints/best.npz", "notes.txt"} <= {str(p) for p in before}
    for attempt in (config, dataclasses.replace(config, resume=True)):
        with pytest.raises((io.RunDirectoryExistsError, CheckpointError)) as refused:
            train(attempt, progress=False)
        if attempt.resume:
            continue
        assert "checkpoints/best.npz" in str(refused.value) and "notes.txt" in str(refused.value)
        assert "--overwrite" in str(refused.value)
    assert _snapshot(config.run_dir) == before
    train(dataclasses.replace(config, overwrite=True), progress=False)
    assert not (config.run_dir / "notes.txt").exists()
    assert len(io.read_metrics(config.run_dir)) == 1


# --- 3. keep refuses another run ------------------------------------------------------------


def _fake_run(folder: pathlib.Path, *, epochs: int, logged: int, hidden=(16, 16)) -> pathlib.Path:
    folder.mkdir(parents=True, exist_ok=True)
    config = {"task": "fetch_reach", "seed": 0, "epochs": epochs, "agent": {"hidden_sizes": hidden}}
    (folder / "config.json").write_text(json.dumps(config))
    records = [
        {"epoch": i, "env_steps": 100 * (i + 1), "wall_clock": 1.0 + i, "eval/success_rate": 0.1}
        for i in range(logged)
    ]
    (folder / "metrics.jsonl").write_text("".join(json.dumps(r) + "\n" for r in records))
    return folder


@nothing_lost
def test_keep_refuses_a_run_of_other_settings_and_force_keeps_both(tmp_path, capsys):
    runs, results = tmp_path / "runs", tmp_path / "results"
    run = runs / "fetch_reach" / "study" / "seed_0"
    kept = results / "fetch_reach" / "study" / "seed_0"
    _fake_run(kept, epochs=10, logged=10)
    before = _snapshot(kept)
    options = dict(paths=(run,), run_root=runs, results=results)
    _fake_run(run, epochs=2, logged=2, hidden=(8, 8))
    with pytest.raises(keep.KeepRefused, match=r"agent.hidden_sizes \[16, 16\] / \[8, 8\]"):
        keep.main(keep.KeepConfig(**options))
    assert _snapshot(kept) == before
    # A shorter budget of the same networks is another run too.
    _fake_run(run, epochs=2, logged=2)
    with pytest.raises(keep.KeepRefused, match="epochs 10 / 2"):
        keep.main(keep.KeepConfig(**options))
    assert _snapshot(kept) == before
    # --force keeps the new run and moves the old copy beside it, whole.
    keep.main(keep.KeepConfig(**options, force=True))
    assert len(io.read_metrics(kept)) == 2
    assert _snapshot(kept.with_name("replaced-1-seed_0")) == before
    assert "moved the kept copy" in capsys.readouterr().out


@nothing_lost
def test_a_partial_run_never_replaces_a_finished_kept_one(tmp_path):
    runs, results = tmp_path / "runs", tmp_path / "results"
    run = _fake_run(runs / "fetch_reach" / "study" / "seed_0", epochs=10, logged=3)
    kept = _fake_run(results / "fetch_reach" / "study" / "seed_0", epochs=10, logged=10)
    before = _snapshot(kept)
    options = dict(paths=(run,), run_root=runs, results=results)
    assert keep.main(keep.KeepConfig(**options)) == []  # unfinished: skipped
    with pytest.raises(keep.KeepRefused, match="never replaces a finished one"):
        keep.main(keep.KeepConfig(**options, partial=True))
    assert _snapshot(kept) == before


# --- 4. reports refuse mixed runs -----------------------------------------------------------


@clear_error
def test_a_report_of_runs_of_different_tasks_is_refused(tmp_path):
    study = tmp_path / "study"
    _fake_run(study / "arm" / "seed_0", epochs=2, logged=2)
    other = _fake_run(study / "arm" / "seed_1", epochs=2, logged=2)
    saved = json.loads((other / "config.json").read_text())
    (other / "config.json").write_text(json.dumps({**saved, "task": "fetch_push", "seed": 1}))
    with pytest.raises(ValueError, match="seed_1 is not another seed of seed_0.*task") as refused:
        report.main(report.ReportConfig(path=study))
    assert "\n" not in str(refused.value)
    assert not (study / "report.md").exists()
    # Seeds that differ in the seed alone make one row.
    (other / "config.json").write_text(json.dumps({**saved, "seed": 1}))
    assert "| 2 |" in report.main(report.ReportConfig(path=study))


# --- 5. the pickle conversion runs no code --------------------------------------------------


class _Payload:
    """Unpickling this runs `touch MARKER`."""

    marker = ""

    def __reduce__(self):
        return (os.system, (f"touch {self.marker}",))


@clear_error
def test_converting_a_crafted_pickle_does_not_run_its_payload(tmp_path):
    marker = tmp_path / "ran"
    _Payload.marker = str(marker)
    run = tmp_path / "run"
    (run / "checkpoints").mkdir(parents=True)
    latest = run / "checkpoints" / "latest.pkl"
    latest.write_bytes(pickle.dumps({"format": "cvae-her-checkpoint/1", "x": _Payload()}))
    with pytest.raises(ValueError, match=r"latest.pkl is refused: it asks for .*system") as error:
        convert_checkpoint.main(convert_checkpoint.ConvertConfig(paths=(run,)))
    assert "\n" not in str(error.value)
    with pytest.raises(ValueError, match="is refused"):
        convert_checkpoint.main(convert_checkpoint.ConvertConfig(paths=(latest,)))
    assert not marker.exists() and not latest.with_suffix(".npz").exists()
    # A folder's other pickles are not read at all.
    latest.unlink()
    (run / "checkpoints" / "other.pkl").write_bytes(pickle.dumps(_Payload()))
    with pytest.raises(FileNotFoundError, match="no latest.pkl, best.pkl, cvae.pkl"):
        convert_checkpoint.main(convert_checkpoint.ConvertConfig(paths=(run,)))
    assert not marker.exists()


@clear_error
def test_the_conversion_command_in_the_messages_parses(tmp_path):
    run = tmp_path / "fetch_reach" / "default" / "seed_0"
    (run / "checkpoints").mkdir(parents=True)
    (run / "checkpoints" / "latest.pkl").write_bytes(pickle.dumps({"format": "other"}))
    (run / "metrics.jsonl").write_text('{"epoch": 0}\n')
    config = tiny_config(tmp_path, resume=True)
    with pytest.raises(CheckpointError) as refused:
        train(config, progress=False)
    command = str(refused.value).split("convert it first: ")[1].split()
    assert command[:3] == ["python", "-m", "experiments.convert_checkpoint"]
    result = subprocess.run(
        [sys.executable, *command[1:]], cwd=REPOSITORY, capture_output=True, text=True, timeout=120
    )
    # It parses and reaches the file: refused as not a checkpoint of this project.
    assert result.returncode == 2 and "not a format-1 checkpoint" in result.stderr, result.stderr


# --- 6. checkpoints of another version ------------------------------------------------------


@pytest.fixture(scope="module")
def saved_run(tmp_path_factory):
    config = tiny_config(tmp_path_factory.mktemp("saved"), epochs=1)
    train(config, progress=False)
    return config


@clear_error
@pytest.mark.parametrize(
    "change, match",
    [
        (lambda c: {**c, "agent": {**c["agent"], "warp_factor": 9}}, "agent.warp_factor"),
        (
            lambda c: {**c, "agent": {**c["agent"], "cvae": {**c["agent"]["cvae"], "beta2": 1}}},
            "agent.cvae.beta2",
        ),
        (lambda c: "fetch_reach", "names no task in its settings"),
        (lambda c: {**c, "agent": [1, 2]}, "agent is a list"),
        (lambda c: {**c, "agent": {**c["agent"], "hidden_sizes": "wide"}}, "malformed"),
    ],
    ids=["unknown_key", "unknown_cvae_key", "string_config", "list_agent", "bad_value"],
)
def test_a_checkpoint_of_another_version_is_one_line(saved_run, tmp_path, change, match):
    run_dir = tmp_path / "run"
    shutil.copytree(saved_run.run_dir, run_dir)
    best = run_dir / "checkpoints" / io.BEST
    payload = io.load_checkpoint(best, required=())
    payload["config"] = change(payload["config"])
    del payload["kind"]
    io.save_checkpoint(best, payload)
    with pytest.raises((CheckpointError, ValueError), match=match) as refused:
        evaluate.main(evaluate.EvaluateConfig(path=run_dir, episodes=1))
    assert "\n" not in str(refused.value)
    if match == "agent.warp_factor":
        result = subprocess.run(
            [sys.executable, "-m", "experiments.evaluate", str(run_dir), "--episodes", "1"],
            cwd=REPOSITORY,
            capture_output=True,
            text=True,
            timeout=300,
        )
        lines = result.stderr.strip().splitlines()
        assert result.returncode == 2 and len(lines) == 1 and "agent.warp_factor" in lines[0]
