"""Study grids, on Ray and not: chains as dependencies, a worker killed mid-run, a driver killed
and started again, an unreachable cluster (that Ray gives the sequential results is
tests/experiments/test_study.py's)."""

import dataclasses
import functools
import json
import os
import pathlib
import signal
import subprocess
import sys
import threading
import time

import pytest

from experiments import grid, io, study
from experiments.studies import Cell, Study
from tests.helpers import tiny_config

pytest.importorskip("ray")

ROOT = pathlib.Path(__file__).resolve().parents[2]


@pytest.fixture(scope="module", autouse=True)
def ray_instance():
    """One local Ray instance for the in-process tests (it takes seconds to start)."""
    import ray

    grid.connect(grid.RayOptions(ray=True))
    yield
    ray.shutdown()


def _one_cell(epochs: int, seeds=(0,)) -> Study:
    """A study of one tiny cell."""
    config = dataclasses.replace(tiny_config(pathlib.Path("unused")), epochs=epochs)
    cell = Cell(name="vanilla", config=config, condition="vanilla", stratum="fetch_reach")
    return Study(name="grid", question="one tiny cell", cells=(cell,), seeds=seeds)


def _record(log: str, name: str, dependencies):
    with open(log, "a") as out:
        out.write(json.dumps({"name": name, "start": time.time(), "after": dependencies}) + "\n")
    time.sleep(0.5)
    with open(log, "a") as out:
        out.write(json.dumps({"name": name, "end": time.time()}) + "\n")
    return name


def test_chains_are_dependencies_on_ray(tmp_path):
    log = str(tmp_path / "log.jsonl")
    jobs = [
        grid.Job("a0", functools.partial(_record, log, "a0")),
        grid.Job("b0", functools.partial(_record, log, "b0")),
        grid.Job("a1", functools.partial(_record, log, "a1"), ("a0",)),
        grid.Job("a2", functools.partial(_record, log, "a2"), ("a0", "a1")),
    ]
    results = grid.run_jobs(jobs, grid.RayOptions(ray=True))
    assert results == {"a0": "a0", "b0": "b0", "a1": "a1", "a2": "a2"}
    lines = [json.loads(line) for line in open(log)]
    start = {r["name"]: r["start"] for r in lines if "start" in r}
    end = {r["name"]: r["end"] for r in lines if "end" in r}
    after = {r["name"]: r["after"] for r in lines if "start" in r}
    assert after["a2"] == ["a0", "a1"]  # the results of its dependencies, in order
    assert start["a1"] >= end["a0"] and start["a2"] >= end["a1"]
    with pytest.raises(ValueError, match="not listed before"):
        grid.run_jobs([jobs[2]])


def test_the_ready_job_with_the_longest_chain_after_it_goes_first(tmp_path):
    def job(key, *after):
        return grid.Job(key, functools.partial(_record, os.devnull, key), after)

    # Three one-run jobs listed before a chain c0 -> c1 -> c2 (c1 also needs x).
    jobs = [job("x"), job("y"), job("z"), job("c0"), job("c1", "c0", "x"), job("c2", "c1")]
    assert grid.chain_lengths(jobs) == {"x": 3, "y": 1, "z": 1, "c0": 3, "c1": 2, "c2": 1}
    ready = [j.key for j in grid.by_priority(jobs) if not j.after]
    assert ready == ["x", "c0", "y", "z"]
    # A short job (an evaluation) goes before every other, whatever waits on the others.
    short = grid.Job("e", functools.partial(_record, os.devnull, "e"), (), short=True)
    assert [j.key for j in grid.by_priority([*jobs, short])][:3] == ["e", "x", "c0"]
    # On Ray the same grid runs every job once, each after its dependencies.
    log = str(tmp_path / "log.jsonl")
    jobs = [grid.Job(j.key, functools.partial(_record, log, j.key), j.after) for j in jobs]
    assert grid.run_jobs(jobs, grid.RayOptions(ray=True)) == {j.key: j.key for j in jobs}
    lines = [json.loads(line) for line in open(log)]
    start = {r["name"]: r["start"] for r in lines if "start" in r}
    end = {r["name"]: r["end"] for r in lines if "end" in r}
    assert len(start) == 6
    assert start["c1"] >= max(end["c0"], end["x"]) and start["c2"] >= end["c1"]


def _niceness(dependencies):
    return os.nice(0)


def test_a_local_instances_workers_run_at_the_drivers_priority():
    # Ray's default (nice 15) starved them beside any other work: 146 s for a tiny first task.
    job = grid.Job("nice", _niceness)
    assert grid.run_jobs([job], grid.RayOptions(ray=True)) == {"nice": os.nice(0)}


def _fail(dependencies):
    raise OSError("disk full")


def test_a_failed_run_fails_the_runs_that_need_it_and_nothing_else(tmp_path):
    log = str(tmp_path / "log.jsonl")
    jobs = [
        grid.Job("bad", _fail),
        grid.Job("after_bad", functools.partial(_record, log, "after_bad"), ("bad",)),
        grid.Job("other", functools.partial(_record, log, "other")),
    ]
    with pytest.raises(RuntimeError, match="2 runs failed: .*bad: .*after_bad: a run it needs"):
        grid.run_jobs(jobs, grid.RayOptions(ray=True))
    started = [json.loads(line)["name"] for line in open(log) if "start" in line]
    assert started == ["other"]


def _holder(run: pathlib.Path) -> int:
    """The process id the run's lock file names (`io.RunLock`: "pid N on host H")."""
    return int((run / io.LOCK).read_text().split()[1])


def test_a_worker_killed_mid_run_resumes_on_another_with_every_epoch_once(tmp_path):
    grid_study = _one_cell(epochs=6)
    where = study.Where(tmp_path / "runs", tmp_path / "results")
    run = where.run_dir(grid_study, grid_study.cells[0], 0)
    errors = []

    def drive():
        try:
            study.run(grid_study, (0,), where, grid.RayOptions(ray=True, cpus_per_run=1))
        except Exception as error:  # reported below
            errors.append(error)

    driver = threading.Thread(target=drive)
    driver.start()
    deadline = time.time() + 240
    while time.time() < deadline:
        if (run / "metrics.jsonl").exists() and len(io.read_metrics(run)) >= 2:
            break
        time.sleep(0.2)
    first = _holder(run)
    os.kill(first, signal.SIGKILL)
    driver.join(timeout=600)
    assert not driver.is_alive(), "the retried run did not finish in 10 minutes"
    assert not errors, errors
    assert _holder(run) != first  # retried in another worker process
    assert [r["epoch"] for r in io.read_metrics(run)] == list(range(6))
    kept = where.kept_dir(grid_study, grid_study.cells[0], 0)
    assert [r["epoch"] for r in io.read_metrics(kept)] == list(range(6))


def test_an_unreachable_cluster_is_one_clear_error():
    job = grid.Job("x", functools.partial(_record, os.devnull, "x"))
    with pytest.raises(ValueError, match="cannot reach a Ray cluster at 127.0.0.1:9"):
        grid.run_jobs([job], grid.RayOptions(ray_address="127.0.0.1:9"))
    with pytest.raises(ValueError, match="HOST:PORT"):
        grid.run_jobs([job], grid.RayOptions(ray_address="nowhere"))


STUDY_FILE = """
import dataclasses, pathlib
from experiments.studies import Cell, Study
from tests.helpers import tiny_config

config = dataclasses.replace(tiny_config(pathlib.Path("unused")), epochs=2)
STUDY = Study(
    name="driver",
    question="one tiny cell, two seeds",
    seeds=(0, 1),
    cells=(Cell(name="vanilla", config=config, condition="vanilla", stratum="fetch_reach"),),
)
"""


def test_a_killed_driver_started_again_continues_the_grid(tmp_path):
    # A researcher's own study file, run by the entry point; sequential: the skipping of
    # finished runs is the same job (`grid.train_run`) on Ray.
    (tmp_path / "driver.py").write_text(STUDY_FILE)
    args = [sys.executable, "-m", "experiments.study", str(tmp_path / "driver.py")]
    args += ["--run-root", str(tmp_path / "runs"), "--results", str(tmp_path / "results")]
    args += ["--docs", str(tmp_path / "docs")]
    first = tmp_path / "results/driver/fetch_reach/vanilla/seed_0"
    driver = subprocess.Popen(args, cwd=ROOT, stdout=subprocess.PIPE, stderr=subprocess.STDOUT)
    try:
        deadline = time.time() + 240
        while time.time() < deadline and not (first / "metrics.jsonl").exists():
            time.sleep(0.2)
        assert (first / "metrics.jsonl").exists(), driver.stdout.read()[-2000:]
        driver.send_signal(signal.SIGKILL)
        driver.wait()
        before = (first / "metrics.jsonl").stat().st_mtime_ns
        again = subprocess.run(args, cwd=ROOT, capture_output=True, text=True, timeout=300)
        assert again.returncode == 0, again.stdout[-2000:] + again.stderr[-2000:]
    finally:  # the driver runs sequentially: no Ray process of it to stop (and `ray stop`
        # would stop every Ray instance of the machine, a researcher's running grid too)
        driver.kill()
    assert (first / "metrics.jsonl").stat().st_mtime_ns == before  # not trained again
    second = tmp_path / "results/driver/fetch_reach/vanilla/seed_1"
    assert [r["epoch"] for r in io.read_metrics(second)] == [0, 1]
    assert "vanilla" in (tmp_path / "docs/driver.md").read_text()
