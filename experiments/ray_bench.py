"""Times the study `ray_bench` made twice, one run after another and on Ray:

    python -m experiments.ray_bench [--cpus-per-run 1]

Trains its cell `sequential` without Ray (each run with all the machine's threads), then its
cell `ray` on a local Ray instance (`--cpus-per-run` CPUs a run), each through the study
engine (`experiments.study`, which keeps every run as it finishes), and writes the two
wall-clock times to `<results>/ray_bench/wall_clock.json`; then rebuilds the study's report.
A benchmark measures a grid that trains: when the study's runs are kept already, it says so
and trains nothing (remove the kept folder to measure again).
"""

import dataclasses
import json
import pathlib
import shlex
import sys
import time

from experiments import cli, grid, io, studies, study, study_report


@dataclasses.dataclass(frozen=True, kw_only=True)
class RayBenchConfig:
    """Where the benchmark's runs go and how large each Ray task is."""

    cpus_per_run: int = 1
    """CPUs of each run on Ray."""
    run_root: pathlib.Path = study.RUNS
    """Where the runs train."""
    results: pathlib.Path = study.RESULTS
    """Where they are kept, with the times."""
    docs: pathlib.Path = pathlib.Path("docs/results")
    """Where the report is written."""


def main(config: RayBenchConfig) -> dict:
    bench = studies.get("ray_bench")
    where = study.Where(config.run_root, config.results)
    out = where.results / bench.name / study_report.WALL_CLOCK
    steps = study.plan(bench, bench.seeds, where)
    kept = [step.key for step in steps if step.action != "train"]
    if kept:
        raise ValueError(
            f"{len(kept)} runs of study {bench.name} are kept already ({kept[0]}, ...; times in "
            f"{out}): the benchmark times a grid that trains; remove "
            f"{where.results / bench.name} to measure again"
        )
    grids = []
    for cell, options, how in (
        ("sequential", grid.RayOptions(), "one after another, all threads each"),
        (
            "ray",
            grid.RayOptions(ray=True, cpus_per_run=config.cpus_per_run),
            f"Ray, {config.cpus_per_run} CPU(s) a run",
        ),
    ):
        start = time.perf_counter()
        study.run(bench, bench.seeds, where, options, only=(cell,))
        seconds = time.perf_counter() - start
        grids.append({"cell": cell, "runs": len(bench.seeds), "how": how, "seconds": seconds})
    timing = {
        "grids": grids,
        "speedup": grids[0]["seconds"] / grids[1]["seconds"],
        "command": "python -m experiments.ray_bench " + shlex.join(sys.argv[1:]),
    }
    io.write_text_atomic(out, json.dumps(timing, indent=2) + "\n")
    print(json.dumps(timing, indent=2))
    study_report.write(bench, where, config.docs)
    return timing


if __name__ == "__main__":
    cli.run(main, RayBenchConfig)
