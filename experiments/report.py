"""A table and a figure of any folder of runs: `python -m experiments.report runs/fetch_reach`.

The studies of `experiments/studies/` have their own reports (`python -m experiments.study NAME
--report-only`); this one is for your own runs: a folder of experiments
(`<folder>/<experiment>/seed_<n>/metrics.jsonl`, what `experiments.train` writes under
`runs/<task>/`) gets one table row and one curve per experiment (`report.md`, `report.csv`,
`report.png`). Only `metrics.jsonl` and `config.json` are read.
"""

import csv
import dataclasses
import pathlib

import tyro

from experiments import cli, plot, summarize


@dataclasses.dataclass(frozen=True, kw_only=True)
class ReportConfig:
    """Which study to rebuild."""

    path: tyro.conf.Positional[pathlib.Path]
    """A folder of experiments (`<experiment>/seed_<n>/`)."""
    thresholds: tuple[float, ...] = (0.5, 0.9)
    """Success levels to time."""
    max_steps: int | None = None
    """Cut every run at this many env steps."""


def main(config: ReportConfig) -> str:
    path = config.path
    if not path.is_dir():
        raise FileNotFoundError(f"{path} is not a folder")
    experiments = sorted(p for p in path.iterdir() if any(p.glob("seed_*/metrics.jsonl")))
    if not experiments:
        raise FileNotFoundError(f"no <experiment>/seed_*/metrics.jsonl under {path}")
    rows = [summarize.summarize(p, config.thresholds, config.max_steps) for p in experiments]
    table = summarize.markdown(rows, config.thresholds)
    (path / "report.md").write_text(table + "\n")
    with open(path / "report.csv", "w", newline="") as file:
        writer = csv.writer(file)
        keys = [k for k in rows[0] if k != "path"]
        writer.writerow(["experiment", *keys])
        for row in rows:
            writer.writerow([pathlib.Path(row["path"]).name, *[row[k] for k in keys]])
    plot.plot_runs(experiments, path / "report.png", title=path.name)
    print(table)
    return table


if __name__ == "__main__":
    cli.run(main, ReportConfig)
