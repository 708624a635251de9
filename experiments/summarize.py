"""Tables of runs: `python -m experiments.summarize runs/fetch_push/default ...`.

For each path (a run or a folder of seed_* runs): seeds, best and final evaluation success, and
the environment steps and wall-clock minutes at which the evaluation success first reached each
threshold, as the median and the [min, max] over seeds (a seed that never got there counts as
missing and is shown as a count).
`--max-steps` cuts every run at the same budget, so runs that went on longer compare fairly.
"""

import dataclasses
import json
import pathlib

import numpy as np
import tyro

from experiments import cli
from experiments.config import run_difference
from experiments.io import read_metrics
from experiments.plot import seed_runs


def first_reach(records, threshold: float, key: str = "eval/success_rate"):
    """(env_steps, minutes) of the first record with `key` >= threshold, or None."""
    for record in records:
        if record.get(key, -1) >= threshold - 1e-6:  # float32 success rates: 0.9 is 0.8999...8
            return record["env_steps"], record["wall_clock"] / 60
    return None


def paired_reach(hits) -> dict:
    """Per seed (condition's `first_reach`, baseline's `first_reach`): the ratios condition /
    baseline of steps and of minutes where both reached the threshold, and how many seeds only
    the condition, only the baseline or neither reached it."""
    both = [(mine, base) for mine, base in hits if mine and base]
    return {
        "steps": [mine[0] / base[0] for mine, base in both],
        "minutes": [mine[1] / base[1] for mine, base in both],
        "only_this": sum(bool(mine) and not base for mine, base in hits),
        "only_base": sum(bool(base) and not mine for mine, base in hits),
        "neither": sum(not mine and not base for mine, base in hits),
    }


def paired_reach_cell(ratios, only_this, only_base, neither, words) -> str:
    """One table cell of `paired_reach`: the ratios' median [min, max] (seeds), then the counts,
    each with its words from `words` (only_this, only_base)."""
    parts = []
    if ratios:
        median = float(np.median(ratios))
        parts.append(f"{median:.2f} [{min(ratios):.2f}, {max(ratios):.2f}] ({len(ratios)})")
    for count, text in ((only_this, words[0]), (only_base, words[1]), (neither, "by neither")):
        if count:
            parts.append(f"{count} {text}")
    return "; ".join(parts)


def pace(records) -> float:
    """Seconds per 100k env steps of the run's median epoch (wall-clock between evaluations).

    A median, so a few epochs slowed by other work on the machine (or the first epoch's
    compilation) do not move it: the run's own cost per step where minutes are not comparable.
    """
    seconds = np.diff([0.0, *(r["wall_clock"] for r in records)])
    steps = np.diff([0, *(r["env_steps"] for r in records)])
    return float(np.median(1e5 * seconds[steps > 0] / steps[steps > 0]))


def format_steps(value: float) -> str:
    """Env steps as "1.33M", "998k" or "2.5k"."""
    if value >= 1e6:
        return f"{value / 1e6:.2f}M"
    return f"{value / 1e3:.0f}k" if value >= 1e4 else f"{value / 1e3:.1f}k"


def spread(values, fmt):
    """The median of `values` and, for more than one, their [min, max], each through `fmt`."""
    if not values:
        return "not reached"
    values = np.asarray(values, float)
    text = fmt(np.median(values))
    if len(values) > 1:
        text += f" [{fmt(values.min())}, {fmt(values.max())}]"
    return text


def check_seeds(path: pathlib.Path, runs: list[pathlib.Path]) -> None:
    """Checks that the runs of one row are seeds of one run: their config.json files differ in
    nothing but the seed and where they were written (`config.NOT_RESULTS`).

    Raises:
        ValueError: one line naming two runs and their first differing setting.
    """
    configs = []
    for run in runs:
        try:
            saved = json.loads((run / "config.json").read_text())
        except (FileNotFoundError, json.JSONDecodeError):
            continue  # a run of another tool, or an old copy without its settings
        if isinstance(saved, dict):
            configs.append((run, saved))
    for run, saved in configs[1:]:
        why = run_difference(configs[0][1], saved, ignore=("seed",))
        if why is not None:
            raise ValueError(
                f"{path}: {run.name} is not another seed of {configs[0][0].name}: they differ in "
                f"{why}; a report row is the seeds of one run"
            )


def summarize(
    path: pathlib.Path,
    thresholds=(0.5, 0.9),
    max_steps: int | None = None,
    skip_unevaluated: bool = False,
) -> dict:
    """One table row of a run or a folder of seed_* runs.

    Args:
        skip_unevaluated: leave out seeds with no evaluation yet (a study in progress)
            instead of raising.

    Raises:
        ValueError: a seed without evaluations (unless skipped), or none left; runs that are
            not seeds of one run (`check_seeds`).
    """
    runs = seed_runs(path)
    check_seeds(path, runs)
    per_seed = [read_metrics(run) for run in runs]
    evaluated = [any("eval/success_rate" in record for record in r) for r in per_seed]
    if skip_unevaluated:
        runs = [run for run, ok in zip(runs, evaluated) if ok]
        per_seed = [records for records, ok in zip(per_seed, evaluated) if ok]
        if not runs:
            raise ValueError(f"no run under {path} holds an evaluation yet")
    for run, records in zip(runs, per_seed):
        if not any("eval/success_rate" in record for record in records):
            raise ValueError(f"{run / 'metrics.jsonl'} holds no evaluation yet")
    per_seed = [[r for r in records if "eval/success_rate" in r] for records in per_seed]
    if max_steps is not None:
        per_seed = [[r for r in records if r["env_steps"] <= max_steps] for records in per_seed]
        if any(not records for records in per_seed):
            raise ValueError(f"{path}: a run has no evaluation within {max_steps} env steps")
    row = {
        "path": str(path),
        "seeds": len(runs),
        "best": [max(r["eval/success_rate"] for r in records) for records in per_seed],
        "final": [records[-1]["eval/success_rate"] for records in per_seed],
        "steps": [records[-1]["env_steps"] for records in per_seed],
        "pace": [pace(records) for records in per_seed],
    }
    for threshold in thresholds:
        hits = [first_reach(records, threshold) for records in per_seed]
        row[f"steps_to_{threshold}"] = [h[0] for h in hits if h]
        row[f"minutes_to_{threshold}"] = [h[1] for h in hits if h]
        row[f"missed_{threshold}"] = sum(h is None for h in hits)
    return row


def markdown(rows, thresholds=(0.5, 0.9), seconds: bool = False) -> str:
    """The rows as a Markdown table; `seconds`: wall-clock in seconds, not minutes."""
    unit, scale = ("seconds", 60.0) if seconds else ("minutes", 1.0)
    header = "| run | seeds | best eval success | final |"
    rule = "|---|---|---|---|"
    for threshold in thresholds:
        header += f" steps to {threshold} | {unit} to {threshold} |"
        rule += "---|---|"
    header += " s per 100k steps (median epoch) |"
    rule += "---|"
    lines = [header, rule]
    for row in rows:
        line = (
            f"| {row['path']} | {row['seeds']} | {spread(row['best'], lambda v: f'{v:.2f}')} | "
            f"{spread(row['final'], lambda v: f'{v:.2f}')} |"
        )
        for threshold in thresholds:
            missed = row[f"missed_{threshold}"]
            suffix = f" ({missed} seed(s) not reached)" if missed else ""
            steps = spread(row[f"steps_to_{threshold}"], format_steps)
            clock = spread(row[f"minutes_to_{threshold}"], lambda v: f"{v * scale:.1f}")
            line += f" {steps}{suffix} | {clock} |"
        line += f" {spread(row['pace'], lambda v: f'{v:.0f}')} |"
        lines.append(line)
    return "\n".join(lines)


@dataclasses.dataclass(frozen=True, kw_only=True)
class SummarizeConfig:
    """Which runs to tabulate."""

    paths: tyro.conf.Positional[tuple[pathlib.Path, ...]]
    """Run directories or folders of seed_* runs; one row each."""
    thresholds: tuple[float, ...] = (0.5, 0.9)
    """Evaluation-success thresholds to time."""
    max_steps: int | None = None
    """Ignore evaluations after this many env steps (one budget for every run)."""
    seconds: bool = False
    """Wall-clock to each threshold in seconds instead of minutes (short runs: fetch_reach)."""


def main(config: SummarizeConfig) -> str:
    rows = [summarize(p, config.thresholds, config.max_steps) for p in config.paths]
    table = markdown(rows, config.thresholds, config.seconds)
    print(table)
    return table


if __name__ == "__main__":
    cli.run(main, SummarizeConfig)
