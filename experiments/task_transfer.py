"""The cross-task transfer study: does what was learnt on one task help a similar one?

    python -m experiments.task_transfer --source hand_block_rotate_z --target hand_egg_rotate
    python -m experiments.task_transfer --source fetch_push --target fetch_pick_and_place \\
        --source-run runs/fetch_push/task_transfer_source/seed_0

The source task is learnt by vanilla HER with a CVAE beside it that learns from the actions
that reached their goal and guides nothing (`<run-root>/<source>/task_transfer_source/
seed_<n>/`, one per seed; or one given run for every seed, `--source-run`). The target is then
learnt under four conditions: (a) `scratch`: random initialisation, vanilla HER; (b) `policy`:
starting from the source's best policy (networks and normaliser); (c) `cvae`: random
initialisation, guided by the source's CVAE, which keeps learning on the target; (d) `both`.
Tasks of other sizes are carried through their feature map (`tasks.common.features`, the
parts the source lacks start at zero weight); tasks that share no feature are one clear error.

Every run is one `experiments.loop.train` call in `<run-root>/<target>/task_transfer/
from_<source>/<condition>/seed_<n>/`, resumed or kept when it exists; the source runs and the
conditions are a grid (`experiments.grid`: sequential, or on Ray with `--ray`), each condition
after the source run it carries from. The report (`task_transfer.md` / `.csv`: steps and minutes
to the thresholds per condition, median [min, max] over seeds; below it each condition against
(a), (d) against (b) and a fused study's against the single-source (a) and same condition,
paired by seed (`paired`); `task_transfer.png`: the curves; a video per condition of seed 0) is
rebuilt from the runs' metrics alone (`--report-only`).

Fused CVAEs: `--also-from hand_pen_rotate` fuses the CVAEs of further source tasks with the
source's into the one prior of (c) and (d) (`--fusion ensemble` or `distilled`,
agents/cvae/fusion.py); the policy of (b) and (d) is still the source's. Each further task gets
its own source runs (or one given run each, `--also-from-runs`), and the study lives in
`from_<source>+<further>..._<fusion>/`, whose report sets the single-source study's runs of the
same pair beside its own where they exist (the held-out-task comparison):

    python -m experiments.task_transfer --source hand_block_rotate_z --also-from hand_pen_rotate \
        --target hand_egg_rotate --conditions cvae --single-conditions scratch policy cvae both

`--single-conditions` puts that single-source study's conditions in the same grid (the source
run both carry from is one job), so one command trains both sides of the comparison.
"""

import csv
import dataclasses
import functools
import math
import pathlib
from typing import Literal

import numpy as np

from agents.cvae.config import CVAEConfig
from experiments import cli, grid, guidance, io, plot, presets, summarize
from experiments.config import TrainConfig

Condition = Literal["scratch", "policy", "cvae", "both"]
CONDITIONS: tuple[str, ...] = ("scratch", "policy", "cvae", "both")
SOURCE = "task_transfer_source"


@dataclasses.dataclass(frozen=True, kw_only=True)
class TaskTransferConfig(grid.RayOptions, guidance.GuidanceOptions):
    """The study's pair of tasks, its grid and the shared training settings."""

    source: str = "hand_block_rotate_z"
    """The task learnt first."""
    target: str = "hand_egg_rotate"
    """The task learnt with what the source gave."""
    preset: presets.PresetName = "fast"
    learner: Literal["ddpg", "sac"] = "ddpg"
    """The learner of every run; SAC's runs live in `task_transfer_sac/` and
    `task_transfer_source_sac/`."""
    seeds: tuple[int, ...] = (0, 1, 2)
    """Seeds of the source runs and of every condition."""
    conditions: tuple[Condition, ...] = tuple(CONDITIONS)  # type: ignore[assignment]
    """Which of (a)-(d) to run."""
    source_run: pathlib.Path | None = None
    """One run of the source task (with a CVAE) to carry from for every seed; None: a source
    run per seed, trained by the study."""
    also_from: tuple[str, ...] = ()
    """Further source tasks whose CVAEs are fused with the source's into the prior of (c) and
    (d); empty: the source's CVAE alone."""
    also_from_runs: tuple[pathlib.Path, ...] = ()
    """One run (with a CVAE) of each `also_from` task, in order, for every seed; empty: source
    runs per seed, trained by the study."""
    fusion: Literal["ensemble", "distilled"] = "ensemble"
    """How several source CVAEs become one prior (with `also_from`)."""
    single_conditions: tuple[Condition, ...] = ()
    """With `also_from`: these conditions of the single-source study (`from_<source>`) in the
    same grid, sharing its source runs, so that one command trains both sides of the
    comparison and keeps every core busy; both reports are written."""
    source_epochs: int = 12
    """Epochs of each source run the study trains."""
    epochs: int = 12
    """Epochs of each target run."""
    num_envs: int = 38
    """Episodes per cycle."""
    batch_size: int = 1024
    """SGD batch size."""
    n_batches: int = 40
    """SGD steps per cycle."""
    hidden_sizes: tuple[int, ...] = (128, 128, 128)
    """Hidden widths of the actor and the critic."""
    eval_episodes: int = 50
    """Evaluation episodes per epoch."""
    cycles_per_epoch: int | None = None
    """Cycles per epoch (None: the task's published number)."""
    stop_at_success: float | None = None
    """Stop a run at this evaluation success (None: every run uses its whole budget)."""
    thresholds: tuple[float, float] = (0.5, 0.9)
    """Evaluation success levels the table times (the hand tasks: lower ones)."""
    run_root: pathlib.Path = pathlib.Path("runs")
    """Root of the runs."""
    report_only: bool = False
    """Train nothing: rebuild the report from the runs that exist."""
    source_only: bool = False
    """Train the seeds' source runs only (to share one with `--source-run` afterwards)."""
    video: bool = True
    """Render a video per condition of the seed-0 run (needs its checkpoint)."""

    @property
    def suffix(self) -> str:
        return "" if self.learner == "ddpg" else f"_{self.learner}"

    @property
    def name(self) -> str:
        """The study's folder name: `from_<source>`, or with further sources fused
        `from_<source>+<further>..._<fusion>`."""
        if not self.also_from:
            return f"from_{self.source}"
        return "from_" + "+".join((self.source, *self.also_from)) + f"_{self.fusion}"

    @property
    def study_dir(self) -> pathlib.Path:
        return self.run_root / self.target / f"task_transfer{self.suffix}" / self.name

    @property
    def sources(self) -> tuple[tuple[str, pathlib.Path | None], ...]:
        """(task, the given run or None: one per seed, trained here) of every source task, the
        policy's source first."""
        given = self.also_from_runs or (None,) * len(self.also_from)
        return ((self.source, self.source_run), *zip(self.also_from, given, strict=True))


def parse_name(name: str) -> dict:
    """The source fields of a study folder's name (`TaskTransferConfig.name`'s inverse)."""
    tasks = name.removeprefix("from_")
    if "+" not in tasks:
        return {"source": tasks}
    tasks, _, fusion = tasks.rpartition("_")
    source, *further = tasks.split("+")
    return {"source": source, "also_from": tuple(further), "fusion": fusion}


def _train_config(study: TaskTransferConfig, cvae: CVAEConfig, **settings) -> TrainConfig:
    return TrainConfig(
        run_root=study.run_root,
        learner=study.learner,
        stop_at_success=study.stop_at_success,
        video=False,
        **presets.train_settings(study, cvae=cvae),
        **settings,
    )


def source_config(study: TaskTransferConfig, seed: int, task: str | None = None) -> TrainConfig:
    """The source run of a seed (of the source task, or of `task`, a further one): vanilla HER
    with a CVAE that learns and does not guide."""
    return _train_config(
        study,
        CVAEConfig(enabled=True),
        task=task or study.source,
        seed=seed,
        experiment=SOURCE + study.suffix,
        epochs=study.source_epochs,
    )


def condition_config(
    study: TaskTransferConfig, condition: str, seed: int, source, *further
) -> TrainConfig:
    """The TrainConfig of one condition of one seed, carrying from the `source` run (and
    fusing the CVAEs of the `further` source runs with its own)."""
    cvae = study.cvae_config(condition in ("cvae", "both"), tuple(map(str, (source, *further))))
    if further:
        cvae = dataclasses.replace(cvae, fusion=study.fusion)
    return _train_config(
        study,
        cvae,
        task=study.target,
        seed=seed,
        experiment=f"task_transfer{study.suffix}/{study.name}/{condition}",
        epochs=study.epochs,
        init_from=pathlib.Path(source) if condition in ("policy", "both") else None,
    )


def _source_run(study, seed: int, train_fn, task=None, dependencies=()) -> str:
    del dependencies
    return grid.train_run(grid.threads_for(study, source_config(study, seed, task)), train_fn)


def _condition_run(study, condition: str, seed: int, train_fn, trained) -> str:
    runs = []
    if condition != "scratch":
        trained = iter(trained)  # the trained source runs, in the order of `study.sources`
        runs = [given if given is not None else next(trained) for _, given in study.sources]
    config = grid.threads_for(study, condition_config(study, condition, seed, *runs or (None,)))
    return grid.train_run(config, train_fn)


def single_study(study: TaskTransferConfig, conditions=None) -> TaskTransferConfig:
    """The single-source study of a fused one (the same pair, the source's CVAE alone), with
    `conditions` (default: the fused study's `single_conditions`)."""
    return dataclasses.replace(
        study,
        also_from=(),
        also_from_runs=(),
        conditions=study.single_conditions if conditions is None else conditions,
        single_conditions=(),
    )


def jobs(study: TaskTransferConfig, train_fn=None) -> list[grid.Job]:
    """The grid: each seed's source runs (of the tasks without a given run), then its
    conditions; with `single_conditions`, the single-source study's runs of each seed first
    (a source run both need is one job)."""
    studies = [single_study(study), study] if study.single_conditions else [study]
    out, keys = [], set()
    for seed in study.seeds:
        for one in studies:
            for job in _seed_jobs(one, seed, train_fn):
                if job.key not in keys:
                    keys.add(job.key)
                    out.append(job)
    return out


def _seed_jobs(study: TaskTransferConfig, seed: int, train_fn) -> list[grid.Job]:
    out, after = [], []
    if any(c != "scratch" for c in study.conditions) or study.source_only:
        for task, given in study.sources:
            if given is not None:
                continue
            key = str(source_config(study, seed, task).run_dir)
            out.append(grid.Job(key, functools.partial(_source_run, study, seed, train_fn, task)))
            after.append(key)
    if study.source_only:
        return out
    for condition in study.conditions:
        key = str(study.study_dir / condition / f"seed_{seed}")
        run = functools.partial(_condition_run, study, condition, seed, train_fn)
        out.append(grid.Job(key, run, tuple(after) if condition != "scratch" else ()))
    return out


def _check(study: TaskTransferConfig) -> None:
    import tasks

    names = (study.source, *study.also_from)
    for name in (*names, study.target):
        if name not in tasks.ALL:
            tasks.make_task(name)  # raises, naming close matches
    if study.target in names:
        raise ValueError(f"source and target are the same task ({study.target})")
    if len(set(names)) < len(names):
        raise ValueError(f"a source task is named twice: {' '.join(names)}")
    if study.also_from_runs and len(study.also_from_runs) != len(study.also_from):
        raise ValueError(
            f"--also-from-runs gives {len(study.also_from_runs)} runs for "
            f"{len(study.also_from)} --also-from tasks; give one per task, or none"
        )
    if study.single_conditions and not study.also_from:
        raise ValueError(
            "--single-conditions adds a single-source study to a fused one; it needs --also-from"
        )
    if study.source_only and study.source_run is not None:
        raise ValueError("--source-only trains the source runs; it excludes --source-run")
    for flag, run in (("--source-run", study.source_run),) + tuple(
        ("--also-from-runs", run) for run in study.also_from_runs
    ):
        if run is not None and not (run / "checkpoints" / io.CVAE).exists():
            raise FileNotFoundError(f"{flag} {run} has no saved CVAE")


def main(study: TaskTransferConfig, train_fn=None) -> str:
    _check(study)
    if not study.report_only:
        grid.run_jobs(jobs(study, train_fn), study)
    if study.source_only:
        return "trained the source runs of seeds " + " ".join(map(str, study.seeds))
    single = report(single_study(study)) + "\n\n" if study.single_conditions else ""
    return single + report(study)


def report(study: TaskTransferConfig) -> str:
    """Writes the table (Markdown, CSV), the curves and the videos from the runs' metrics."""
    out = study.study_dir
    folders, rows = [], []
    for task, given in study.sources:
        sources = study.run_root / task / (SOURCE + study.suffix)
        if given is None and any(sources.glob("seed_*/metrics.jsonl")):
            try:
                row = summarize.summarize(sources, study.thresholds, skip_unevaluated=True)
                rows.append({**row, "path": f"source: {task}"})
            except ValueError:
                pass
    beside = []  # the single-source study's runs beside a fused one's
    if study.also_from:
        single = single_study(study, CONDITIONS)
        label = f"from {study.source} alone"
        beside = [(f"{c} ({label})", single.study_dir / c) for c in CONDITIONS]
    label = f" ({'+'.join(study.also_from)} fused, {study.fusion})" if study.also_from else ""
    ours = [(f"{condition}{label}", out / condition) for condition in study.conditions]
    for name, folder in beside + ours:
        if not any(folder.glob("seed_*/metrics.jsonl")):
            continue
        try:
            row = summarize.summarize(folder, study.thresholds, skip_unevaluated=True)
        except ValueError:  # no seed evaluated yet
            continue
        rows.append({**row, "path": f"{study.target}: {name}"})
        folders.append((name, folder))
    if not folders:
        raise FileNotFoundError(f"no runs of this study under {out}")
    table = summarize.markdown(rows, study.thresholds)
    pairs = paired(study)
    if pairs:
        table += "\n\n" + _paired_markdown(pairs, study.thresholds)
    io.write_text_atomic(out / "task_transfer.md", table + "\n")
    with open(out / "task_transfer.csv", "w", newline="") as file:
        writer = csv.writer(file)
        writer.writerow(
            ["run", "seeds", "best_median", "final_median"]
            + [f"{k}_{t}" for t in study.thresholds for k in ("steps_median", "missed")]
            + ["seconds_per_100k_median"]
        )
        for row in rows:
            cells = [row["path"], row["seeds"], np.median(row["best"]), np.median(row["final"])]
            for t in study.thresholds:
                steps = row[f"steps_to_{t}"]
                cells += [np.median(steps) if steps else "", row[f"missed_{t}"]]
            writer.writerow([*cells, np.median(row["pace"])])
    # Curves whose best stays below 0.5 (the hand tasks in a short budget) are drawn up to the
    # first tenth at least 0.05 above it, not to 1, so their differences can be seen.
    peak = max(max(row["best"]) for row in rows if row["path"].startswith(study.target))
    plot.plot_runs(
        [folder for _, folder in folders],
        out / "task_transfer.png",
        [condition for condition, _ in folders],
        title=f"{' + '.join((study.source, *study.also_from))} -> {study.target}",
        ymax=None if peak >= 0.5 else math.ceil(peak * 10 + 0.5) / 10,
    )
    if study.video:
        from experiments import evaluate

        for _, folder in folders:
            if not folder.is_relative_to(out):
                continue  # the single-source study's runs have their own report
            video = out / f"{folder.name}.mp4"
            best = folder / "seed_0" / "checkpoints" / io.BEST
            if not video.exists() and best.exists():
                evaluate.main(
                    evaluate.EvaluateConfig(path=best, episodes=2, video=video, video_episodes=2)
                )
    print(table)
    return table


def _baselines(study: TaskTransferConfig) -> list[tuple[str, pathlib.Path, str, pathlib.Path]]:
    """(name, folder, baseline's name, baseline's folder) of every comparison the study makes:
    each condition against (a), and (d) against (b) (the guidance on top of the carried policy);
    a fused study's conditions against the single-source study's (a) and its same condition."""
    if study.also_from:
        single = single_study(study, CONDITIONS).study_dir
        name = f"fused {study.fusion}"
        return [
            (f"{c} ({name})", study.study_dir / c, f"{b} (single source)", single / b)
            for c in study.conditions
            for b in dict.fromkeys(("scratch", c))
        ]
    out, present = study.study_dir, set(study.conditions)
    pairs = [(c, "scratch") for c in ("policy", "cvae", "both") if c in present]
    pairs += [("both", "policy")] if {"both", "policy"} <= present else []
    return [(c, out / c, b, out / b) for c, b in pairs]


def _finished_seeds(folder: pathlib.Path) -> dict[str, list[dict]]:
    """seed_<n> -> its evaluation records, for the seeds that finished (`keep.unfinished`)."""
    from experiments import keep

    seeds = {}
    for run in sorted(folder.glob("seed_*")):
        if not (run / "metrics.jsonl").exists() or keep.unfinished(run) is not None:
            continue
        records = [r for r in io.read_metrics(run) if "eval/success_rate" in r]
        if records:
            seeds[run.name] = records
    return seeds


def _deltas(pairs, pick) -> list[float]:
    """pick(condition's successes) - pick(baseline's) per pair of evaluation records."""

    def successes(records):
        return [r["eval/success_rate"] for r in records]

    return [pick(successes(a)) - pick(successes(b)) for a, b in pairs]


def paired(study: TaskTransferConfig) -> list[dict]:
    """Every comparison of `_baselines`, seed by seed over the seeds both runs finished: the
    differences (condition minus baseline) of the first evaluation, the best and the last; how
    many seeds end above, level with and below the baseline; and per threshold the ratios of
    steps to it (condition / baseline) where both reached it, with the counts of seeds where
    only one of the two or neither did."""
    rows = []
    for name, folder, base_name, base_folder in _baselines(study):
        mine, base = _finished_seeds(folder), _finished_seeds(base_folder)
        seeds = [seed for seed in mine if seed in base]
        if not seeds:
            continue
        pairs = [(mine[seed], base[seed]) for seed in seeds]
        last = _deltas(pairs, lambda values: values[-1])
        row = {
            "condition": name,
            "baseline": base_name,
            "seeds": [int(seed.removeprefix("seed_")) for seed in seeds],
            "first": _deltas(pairs, lambda values: values[0]),
            "best": _deltas(pairs, max),
            "last": last,
            "last_above_level_below": tuple(
                sum(test(d) for d in last)
                for test in (lambda d: d > 1e-6, lambda d: abs(d) <= 1e-6, lambda d: d < -1e-6)
            ),
        }
        for threshold in study.thresholds:
            hits = [tuple(summarize.first_reach(r, threshold) for r in pair) for pair in pairs]
            reach = summarize.paired_reach(hits)
            row[f"ratio_{threshold}"] = reach["steps"]
            for key in ("only_this", "only_base", "neither"):
                row[f"{key}_{threshold}"] = reach[key]
        rows.append(row)
    return rows


def _paired_markdown(rows: list[dict], thresholds) -> str:
    def spread(values):
        return summarize._spread(values, lambda v: f"{v:+.2f}")

    def steps(row, threshold):
        return summarize.paired_reach_cell(
            row[f"ratio_{threshold}"],
            *(row[f"{k}_{threshold}"] for k in ("only_this", "only_base", "neither")),
            words=("reached only by the condition", "only by the baseline"),
        )

    header = " | ".join(f"steps to {t}" for t in thresholds)
    lines = [
        "Paired by seed over the seeds both runs finished (condition minus baseline, median "
        "[min, max]; steps to a threshold as condition / baseline where both reached it, "
        "below 1 is sooner):",
        "",
        f"| condition | baseline | seeds | after 1 epoch | best | last "
        f"| last above / level / below | {header} |",
        "|---|---|---|---|---|---|---|" + "---|" * len(thresholds),
    ]
    for row in rows:
        above = " / ".join(map(str, row["last_above_level_below"]))
        cells = " | ".join(steps(row, t) for t in thresholds)
        lines.append(
            f"| {row['condition']} | {row['baseline']} | {' '.join(map(str, row['seeds']))} "
            f"| {spread(row['first'])} | {spread(row['best'])} | {spread(row['last'])} "
            f"| {above} | {cells} |"
        )
    return "\n".join(lines)


if __name__ == "__main__":
    cli.run(main, TaskTransferConfig)
