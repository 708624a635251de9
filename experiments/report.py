"""Rebuilds a study's tables and figures from kept results alone:
`python -m experiments.report experiments/results/hand_reach`.

The studies of `experiments/studies/` have their own reports (`python -m experiments.study NAME
--report-only`); a `.../<target>/task_transfer/from_<source>` folder gets the cross-task study's
(`experiments.task_transfer.report`); a `.../<task>/recipe` folder the recipe frontier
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
    """A study folder: `<root>/<target>/task_transfer/from_<source>`, `<root>/<task>/recipe`,
    or a task folder of experiments."""
    thresholds: tuple[float, ...] = (0.5, 0.9)
    """Success levels to time (folders of experiments; goal transfer uses its own)."""
    max_steps: int | None = None
    """Cut every run at this many env steps (folders of experiments)."""


def main(config: ReportConfig) -> str:
    path = config.path
    if not path.is_dir():
        raise FileNotFoundError(f"{path} is not a folder")
    if path.name.startswith("from_") and path.parent.name.startswith("task_transfer"):
        from experiments import task_transfer

        learner = path.parent.name.removeprefix("task_transfer").removeprefix("_") or "ddpg"
        present = tuple(
            c for c in task_transfer.CONDITIONS if any((path / c).glob("seed_*/metrics.jsonl"))
        )
        study = task_transfer.TaskTransferConfig(
            **task_transfer.parse_name(path.name),
            target=path.parent.parent.name,
            learner=learner,
            conditions=present,
            thresholds=tuple(config.thresholds[:2]),
            run_root=path.parent.parent.parent,
            report_only=True,
            video=False,
        )
        return task_transfer.report(study)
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
