"""Copies the small files of runs into the kept results, so a clone regenerates every table and
figure: `python -m experiments.keep runs/fetch_reach/goal_transfer`.

For every run directory below the given paths (a folder holding `metrics.jsonl`), its
`metrics.jsonl`, `config.json` and evaluation JSONs are copied to the same path below
`--results` (default `experiments/results/`), relative to `--run-root` (default `runs/`).
Checkpoints and videos stay behind. A run that has not finished (its metrics stop before its
configured last epoch and no budget or success stop was reached, `io.run_finished`) is a run
still training or one that was killed: it is skipped and named, so the kept results never hold a
curve cut short as if it were whole; `--partial` keeps it all the same.
"""

import dataclasses
import json
import pathlib
import shutil
import types

import tyro

from experiments import cli, io

KEPT = ("metrics.jsonl", "config.json", "standard_eval.json", "cvae_policy_eval.json")


@dataclasses.dataclass(frozen=True, kw_only=True)
class KeepConfig:
    """What to keep."""

    paths: tyro.conf.Positional[tuple[pathlib.Path, ...]]
    """Run directories or folders of them, below --run-root."""
    run_root: pathlib.Path = pathlib.Path("runs")
    """Root the runs live under; their paths below it are kept."""
    results: pathlib.Path = pathlib.Path("experiments/results")
    """Where kept results live."""
    partial: bool = False
    """Keep unfinished runs too (still training, or killed before their last epoch)."""


def unfinished(run: pathlib.Path) -> str | None:
    """Why `run` is not finished ("epoch 3 of 12"), or None when it is (or has no config.json
    to tell: a run of another tool is kept as it is)."""
    try:
        saved = json.loads((run / "config.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    if not isinstance(saved, dict) or not isinstance(saved.get("epochs"), int):
        return None
    stops = {name: saved.get(name) for name in ("max_env_steps", "max_minutes", "stop_at_success")}
    if io.run_finished(types.SimpleNamespace(run_dir=run, epochs=saved["epochs"], **stops)):
        return None
    records = io.read_metrics(run)
    done = records[-1]["epoch"] + 1 if records else 0
    return f"{done} of {saved['epochs']} epochs"


def main(config: KeepConfig) -> list[pathlib.Path]:
    root = config.run_root.resolve()
    copied = []
    for path in config.paths:
        if not path.exists():
            raise FileNotFoundError(f"{path} does not exist")
        runs = sorted({metrics.parent for metrics in path.rglob("metrics.jsonl")})
        if (path / "metrics.jsonl").exists():
            runs = [path]
        for run in runs:
            why = None if config.partial else unfinished(run)
            if why is not None:
                print(f"skipped {run}: not finished ({why}; --partial keeps it)")
                continue
            try:
                relative = run.resolve().relative_to(root)
            except ValueError:
                raise ValueError(f"{run} is not below --run-root {config.run_root}") from None
            target = config.results / relative
            target.mkdir(parents=True, exist_ok=True)
            for name in KEPT:
                if (run / name).exists():
                    shutil.copy2(run / name, target / name)
                    copied.append(target / name)
    print(f"kept {len(copied)} files under {config.results}")
    return copied


if __name__ == "__main__":
    cli.run(main, KeepConfig)
