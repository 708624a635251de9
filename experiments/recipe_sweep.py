"""The recipe frontier: minutes against env steps to a success target, one point per recipe.

    python -m experiments.recipe_sweep --task fetch_push --points published b512 b256-e16
    python -m experiments.recipe_sweep --task fetch_push --points published b512 --report-only

A point is the base recipe (`--base`, a preset of `experiments.presets`) changed by the tokens
of its name, joined by "-": `b<N>` batch size, `s<N>` SGD steps per cycle, `e<N>` episodes per
cycle, `h<W>` hidden width (three layers), `v<N>` evaluation episodes, `t<N>` threads of the
environments; `published` (or the base's name) alone is the base. Only schedule and sizes
change; the algorithm's arithmetic stays as published.

Every run stops at its first evaluation that reaches `--target` (or at `--max-minutes`), and is
evaluated every `--eval-every-steps` env steps whatever its episodes per cycle, so that every
point's steps to the target are measured at the same resolution. The seeds are interleaved
(seed 0 of every point, then seed 1, ...), so the load of the machine falls on every point
alike. Runs live in `<run-root>/<task>/recipe/<point>/seed_<n>/` and are resumed or kept, so
an interrupted sweep continues; the table (`recipe_sweep.md`, `.csv`) and the frontier
(`recipe_frontier.png`) are written next to them.
"""

import dataclasses
import functools
import pathlib
import re

import numpy as np

import tasks
from experiments import cli, grid, io, presets, summarize
from experiments.config import TrainConfig

TOKENS = {
    "b": "batch_size",
    "s": "n_batches",
    "e": "num_envs",
    "h": "hidden_sizes",
    "v": "eval_episodes",
    "t": "num_threads",
}
TIME_KEYS = ("physics", "acting", "learner", "evaluation")


@dataclasses.dataclass(frozen=True, kw_only=True)
class RecipeSweepConfig(grid.RayOptions):
    """The sweep's points and its shared settings."""

    task: str = "fetch_push"
    """Task of every run."""
    points: tuple[str, ...] = ("published",)
    """Recipes, named by their changes to the base (see the module docstring)."""
    base: str = "published"
    """The preset every point changes."""
    seeds: tuple[int, ...] = (0, 1, 2)
    """Seeds of every point."""
    target: float = 0.9
    """Evaluation success at which a run stops; the frontier's "to target"."""
    max_minutes: float = 15.0
    """A run that has not reached the target by then stops (counted as not reached)."""
    max_env_steps: int = 3_000_000
    """... or by this many env steps."""
    eval_every_steps: int = 47_500
    """Env steps between evaluations (rounded to whole cycles)."""
    run_root: pathlib.Path = pathlib.Path("runs")
    """Root of the runs."""
    report_only: bool = False
    """Train nothing: tabulate and draw the runs that exist."""


def parse_point(name: str, base: presets.Recipe) -> tuple[presets.Recipe, int]:
    """(recipe, environment threads; 0 = all CPUs) of a point's name.

    Raises:
        ValueError: an unknown or malformed token.
    """
    values, threads = dataclasses.asdict(base), 0
    if name in ("published", "base") or name in presets.PRESETS:
        return presets.get(name) if name in presets.PRESETS else base, 0
    for token in name.split("-"):
        match = re.fullmatch(r"([a-z])(\d+)", token)
        if not match or match.group(1) not in TOKENS:
            known = ", ".join(f"{k}<N> ({v})" for k, v in TOKENS.items())
            raise ValueError(f"bad token {token!r} in point {name!r}; known: {known}")
        field, number = TOKENS[match.group(1)], int(match.group(2))
        if number < 1:
            raise ValueError(f"{token!r} in point {name!r}: the number must be positive")
        if field == "hidden_sizes":
            values[field] = (number,) * len(base.hidden_sizes)
        elif field == "num_threads":
            threads = number
        else:
            values[field] = number
    return presets.Recipe(**values), threads


@functools.cache
def _episode_length(task: str) -> int:
    return tasks.load(task).task.goal_spec.episode_length


def point_config(study: RecipeSweepConfig, point: str, seed: int) -> TrainConfig:
    """The TrainConfig of one point and seed."""
    recipe, threads = parse_point(point, presets.get(study.base))
    episode_length = _episode_length(study.task)
    cycles = max(1, round(study.eval_every_steps / (recipe.num_envs * episode_length)))
    return TrainConfig(
        task=study.task,
        seed=seed,
        experiment=f"recipe/{point}",
        run_root=study.run_root,
        epochs=10_000,
        num_threads=threads,
        stop_at_success=study.target,
        max_minutes=study.max_minutes,
        max_env_steps=study.max_env_steps,
        video=False,
        **{**presets.train_settings(recipe), "cycles_per_epoch": cycles},
    ).validate()


def point_row(study: RecipeSweepConfig, point: str) -> dict:
    """The table row of a point: summarize's row plus the median seconds per 100k env steps
    of each part of the time breakdown."""
    path = study.run_root / study.task / "recipe" / point
    row = summarize.summarize(path, thresholds=(study.target,), skip_unevaluated=True)
    row["point"] = point
    row["recipe"] = parse_point(point, presets.get(study.base))[0].short()
    per_seed = {key: [] for key in TIME_KEYS}
    for run in sorted(path.glob("seed_*")):
        records = [r for r in io.read_metrics(run) if "time/learner" in r]
        steps = records[-1]["env_steps"] if records else 0
        for key in TIME_KEYS:
            if steps:
                per_seed[key].append(1e5 * sum(r[f"time/{key}"] for r in records) / steps)
    row["seconds_per_100k"] = {
        key: float(np.median(v)) if v else float("nan") for key, v in per_seed.items()
    }
    return row


def table(rows: list[dict], target: float) -> tuple[str, str]:
    """(Markdown, CSV) of the sweep's rows."""
    head = (
        f"| point | recipe (per cycle) | seeds | steps to {target} | minutes to {target} | "
        "s per 100k steps: physics / acting / learner / evaluation |"
    )
    lines = [head, "|---|---|---|---|---|---|"]
    csv = [
        "point,seed_count,reached,steps_median,steps_min,steps_max,minutes_median,"
        "minutes_min,minutes_max," + ",".join(f"s_per_100k_{k}" for k in TIME_KEYS)
    ]
    for row in rows:
        steps, minutes = row[f"steps_to_{target}"], row[f"minutes_to_{target}"]
        missed = row[f"missed_{target}"]
        suffix = f" ({missed} not reached)" if missed else ""
        share = " / ".join(f"{row['seconds_per_100k'][k]:.1f}" for k in TIME_KEYS)
        lines.append(
            f"| {row['point']} | {row['recipe']} | {row['seeds']} | "
            f"{summarize._spread(steps, summarize._steps)}{suffix} | "
            f"{summarize._spread(minutes, lambda v: f'{v:.1f}')} | {share} |"
        )

        def stats(values):
            if not values:
                return ",,"
            return f"{np.median(values):g},{min(values):g},{max(values):g}"

        csv.append(
            f"{row['point']},{row['seeds']},{len(steps)},{stats(steps)},{stats(minutes)},"
            + ",".join(f"{row['seconds_per_100k'][k]:.3f}" for k in TIME_KEYS)
        )
    return "\n".join(lines), "\n".join(csv)


def plot_frontier(rows: list[dict], target: float, path: pathlib.Path, title: str) -> None:
    """Minutes against env steps to the target: each point's median with its seeds' range."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(7, 5))
    for row in rows:
        steps = np.asarray(row[f"steps_to_{target}"], float) / 1e6
        minutes = np.asarray(row[f"minutes_to_{target}"], float)
        if not len(steps):
            continue
        x, y = np.median(steps), np.median(minutes)
        ax.errorbar(
            x,
            y,
            xerr=[[x - steps.min()], [steps.max() - x]],
            yerr=[[y - minutes.min()], [minutes.max() - y]],
            fmt="o",
            capsize=3,
        )
        missed = row[f"missed_{target}"]
        label = f"{row['point']} ({row['seeds']} seed{'s' * (row['seeds'] > 1)}"
        label += f", {missed} missed)" if missed else ")"
        ax.annotate(label, (x, y), textcoords="offset points", xytext=(5, 5), fontsize=8)
    ax.set_xlabel(f"env steps to {target} (M)")
    ax.set_ylabel(f"minutes to {target}")
    ax.set_title(title)
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)


def main(study: RecipeSweepConfig, train_fn=None) -> str:
    jobs = []
    for seed in study.seeds:  # interleaved: every point's seed 0 first
        for point in study.points:
            config = grid.threads_for(study, point_config(study, point, seed))
            if not study.report_only:
                job = functools.partial(grid.train_run, config, train_fn)
                jobs.append(grid.Job(str(config.run_dir), job))
    grid.run_jobs(jobs, study)
    out = study.run_root / study.task / "recipe"
    rows = [
        point_row(study, point)
        for point in study.points
        if any((out / point).glob("seed_*/metrics.jsonl"))
    ]
    if not rows:
        raise FileNotFoundError(f"no runs of this sweep under {out}")
    markdown, csv = table(rows, study.target)
    (out / "recipe_sweep.md").write_text(markdown + "\n")
    (out / "recipe_sweep.csv").write_text(csv + "\n")
    plot_frontier(rows, study.target, out / "recipe_frontier.png", f"{study.task}: recipes")
    print(markdown)
    return markdown


if __name__ == "__main__":
    cli.run(main, RecipeSweepConfig)
