"""Rebuilds a study's tables and figures from kept results alone:
`python -m experiments.report experiments/results/hand_reach`.

The studies of `experiments/studies/` have their own reports (`python -m experiments.study NAME
--report-only`); a `.../<task>/recipe` folder gets the recipe frontier
(`experiments.recipe_sweep`, its target the last threshold); any other folder of experiments
(`<task>/<experiment>/seed_<n>/metrics.jsonl`, the CVAE studies) gets one table row and one
curve per experiment (`report.md`, `report.csv`, `report.png`). Only `metrics.jsonl` and
`config.json` are read, so a clone regenerates them.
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
    """A study folder: `<root>/<task>/recipe`, or a task folder of experiments."""
    thresholds: tuple[float, ...] = (0.5, 0.9)
    """Success levels to time (folders of experiments; goal transfer uses its own)."""
    max_steps: int | None = None
    """Cut every run at this many env steps (folders of experiments)."""


def main(config: ReportConfig) -> str:
    path = config.path
    if not path.is_dir():
        raise FileNotFoundError(f"{path} is not a folder")
    if path.name == "recipe":
        from experiments import recipe_sweep

        kept = [p.name for p in path.iterdir() if any(p.glob("seed_*/metrics.jsonl"))]
        points = tuple(sorted(kept))
        study = recipe_sweep.RecipeSweepConfig(
            task=path.parent.name,
            points=points,
            target=config.thresholds[-1],
            run_root=path.parent.parent,
            report_only=True,
        )
        return recipe_sweep.main(study)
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
