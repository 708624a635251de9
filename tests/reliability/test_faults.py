"""Kills at any point of a run: SIGINT and SIGKILL at random moments, and SIGKILL in the middle
of a checkpoint write and of a metrics write; each run then resumes (`--resume`) to exactly the
uninterrupted run's metrics, with every epoch once."""

import dataclasses
import os
import pathlib
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from agents.checkpoint import FAULT_VARIABLE
from experiments import io
from experiments.config import TrainConfig
from experiments.loop import train
from tests.helpers import tiny_config, train_flags

pytestmark = pytest.mark.verdict("resumed exactly")
REPOSITORY = pathlib.Path(__file__).resolve().parents[2]
EPOCHS = 8
# Metrics that must equal the uninterrupted run's (timings differ by nature).
COMPARED = ("epoch", "env_steps", "sgd_steps", "eval/success_rate", "train/success_rate")
COMPARED_PREFIXES = ("loss/", "q/")


def _config(run_root: pathlib.Path, **overrides) -> TrainConfig:
    return tiny_config(
        run_root, **{"epochs": EPOCHS, "cycles_per_epoch": 3, "num_threads": 1, **overrides}
    )


def _environment(**extra) -> dict:
    # The child inherits the session's XLA compilation cache (tests/conftest.py), so it compiles
    # nothing anew.
    return {**os.environ, **extra}


def _start(config: TrainConfig, **environment) -> subprocess.Popen:
    return subprocess.Popen(
        [sys.executable, "-m", "experiments.train", *train_flags(config)],
        cwd=REPOSITORY,
        env=_environment(**environment),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
        # A suite started in the background (`make test &` from a script) ignores SIGINT, and the
        # child would inherit that: give it the default handler, as a terminal's Ctrl-C finds.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )


def _compared(records: list[dict]) -> list[dict]:
    return [
        {k: v for k, v in r.items() if k in COMPARED or k.startswith(COMPARED_PREFIXES)}
        for r in records
    ]


@pytest.fixture(scope="module")
def uninterrupted(tmp_path_factory) -> list[dict]:
    config = _config(tmp_path_factory.mktemp("uninterrupted"))
    train(config, progress=False)
    return _compared(io.read_metrics(config.run_dir))


def _wait_for_epochs(config: TrainConfig, process: subprocess.Popen, epochs: int) -> None:
    metrics = config.run_dir / "metrics.jsonl"
    deadline = time.monotonic() + 240
    while time.monotonic() < deadline and process.poll() is None:
        if metrics.exists() and metrics.read_text().count("\n") >= epochs:
            return
        time.sleep(0.05)
    raise AssertionError(f"the run did not reach epoch {epochs}: {process.poll()}")


def _resume_and_compare(config: TrainConfig, uninterrupted: list[dict]) -> None:
    train(dataclasses.replace(config, resume=True), progress=False)
    resumed = _compared(io.read_metrics(config.run_dir))
    assert [r["epoch"] for r in resumed] == list(range(EPOCHS))  # every epoch once
    assert resumed == uninterrupted


@pytest.mark.parametrize(
    "signal_number", [signal.SIGINT, signal.SIGKILL], ids=["SIGINT", "SIGKILL"]
)
def test_a_kill_at_a_random_moment_resumes_to_the_uninterrupted_run(
    tmp_path, uninterrupted, signal_number
):
    config = _config(tmp_path)
    rng = np.random.default_rng(int(signal_number))
    process = _start(config)
    _wait_for_epochs(config, process, 1)
    start = time.monotonic()
    _wait_for_epochs(config, process, 2)
    # Somewhere inside the epoch after the second, in units of one measured epoch.
    time.sleep(rng.uniform(0.0, 1.0) * (time.monotonic() - start))
    process.send_signal(signal_number)
    process.wait(timeout=60)
    assert process.returncode in (130, -signal.SIGKILL), "the run ended before the kill"
    if signal_number == signal.SIGINT:
        stderr = process.stderr.read()
        assert "Traceback" not in stderr and "--resume" in stderr, stderr
    _resume_and_compare(config, uninterrupted)


@pytest.mark.parametrize("write", [1, 8], ids=lambda n: f"write{n}")
def test_a_kill_in_the_middle_of_a_checkpoint_write(tmp_path, uninterrupted, write):
    config = _config(tmp_path)
    process = _start(config, **{FAULT_VARIABLE: f"checkpoint:{write}"})
    process.wait(timeout=240)
    assert process.returncode == -signal.SIGKILL
    # The torn write is a temporary file; the checkpoints in place are whole and load.
    for name in (io.LATEST, io.BEST):
        path = config.run_dir / "checkpoints" / name
        if path.exists():
            io.load_checkpoint(path)
    _resume_and_compare(config, uninterrupted)


@pytest.mark.parametrize("write", [4], ids=lambda n: f"line{n}")
def test_a_kill_in_the_middle_of_a_metrics_write(tmp_path, uninterrupted, write):
    config = _config(tmp_path)
    process = _start(config, **{FAULT_VARIABLE: f"metrics:{write}"})
    process.wait(timeout=240)
    assert process.returncode == -signal.SIGKILL
    text = (config.run_dir / "metrics.jsonl").read_text()
    assert not text.endswith("\n")  # the last line is torn
    with pytest.warns(UserWarning, match="torn last line"):
        assert len(io.read_metrics(config.run_dir)) == write - 1
    _resume_and_compare(config, uninterrupted)
