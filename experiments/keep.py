"""Copies the small files of runs into the kept results, so a clone regenerates every table and
figure: `python -m experiments.keep runs/fetch_reach/goal_transfer`.

For every run directory below the given paths (a folder holding `metrics.jsonl`), its
`metrics.jsonl`, `config.json` and evaluation JSONs are copied to the same path below
`--results` (default `experiments/results/`), relative to `--run-root` (default `runs/`).
Checkpoints and videos stay behind.
"""

import dataclasses
import pathlib
import shutil

import tyro

from experiments import cli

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
