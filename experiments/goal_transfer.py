"""The multi-goal transfer study: a task's goal settings learnt one after another.

    python -m experiments.goal_transfer --task fetch_reach --seeds 0 1 2
    python -m experiments.goal_transfer --list [--plot-settings docs/images/goal_settings.png]

For each seed the settings (`tasks.goal_settings`) are learnt in order; for setting k:
(a) `scratch`: random initialisation, vanilla HER; (b) `best_earlier`: starts from the best
policy, by evaluation success on its own setting, of all earlier runs of the chain (the kept
best is carried through the chain); (c) `cvae`: random initialisation, guided by one CVAE that
was trained on every earlier setting's data and keeps learning (it is loaded from the
previous run of the chain, never frozen); (d) `both`: (b) and (c); (e) `no_her`: DDPG without
HER (`replay_strategy none`). Setting 0 of (b) is (a)'s run and setting 0 of (d) is (c)'s:
with nothing earlier they are the same run. Each run is one `experiments.loop.train` call in
`<run-root>/<task>/goal_transfer/<condition>/<k>_<setting>/seed_<n>/`, so an interrupted study
resumes its runs and keeps the finished ones, and a run's `config.json` names the run it carries
a policy (`init_from`) or a CVAE (`agent.cvae.init_from`) from.

The report (`report`, rebuilt from the runs' metrics.jsonl alone, so kept results regenerate
it) writes `goal_transfer.md` / `.csv` (steps and minutes to the thresholds per condition and
setting, median [min, max] over seeds; the last run of each chain also on the task's standard
goal distribution; and every condition against (a) seed by seed, `against_scratch`: its steps
and minutes over (a)'s on the same setting and seed), one figure per condition (a curve per
setting), a figure of steps to the thresholds per setting and condition, and a video per
condition on the last setting.
"""

import csv
import dataclasses
import functools
import json
import pathlib
import shutil
from typing import Literal

import numpy as np

from agents.ddpg_her.config import DDPGConfig
from experiments import cli, grid, guidance, io, keep, presets, summarize
from experiments.config import TrainConfig, env_kwargs

Condition = Literal["scratch", "best_earlier", "cvae", "both", "no_her"]
CONDITIONS: tuple[str, ...] = ("scratch", "best_earlier", "cvae", "both", "no_her")
# Shared schedule of every run, by task: fetch_reach the published one (2 episodes, batch 256,
# 10 cycles per epoch); the object tasks the 19-worker one the cvae study used.
# fetch_reach learns a quadrant in 1-3k steps, so its epochs are 2 cycles (200 steps) long:
# an evaluation every 200 steps tells the conditions apart (10-cycle epochs did not).
SCHEDULES = {
    "fetch_reach": dict(
        epochs=15,
        cycles_per_epoch=2,
        num_envs=2,
        batch_size=256,
        n_batches=40,
        hidden_sizes=(256, 256, 256),
        eval_episodes=20,
    ),
    # The object tasks: 16 epochs of 50 cycles (1.52M steps) of the `fast` preset
    # (`experiments.presets`). 12 were too few for a quadrant of pick-and-place learnt from
    # scratch: the left-quarter source reached 0.56 at 1.14M steps with 256 x 3 networks, and
    # 128 x 3 ones need about a third more steps (the recipe sweep).
    "default": dict(
        epochs=16,
        cycles_per_epoch=50,
        **{
            name: getattr(presets.get("fast"), name)
            for name in ("num_envs", "batch_size", "n_batches", "hidden_sizes", "eval_episodes")
        },
    ),
}
THRESHOLDS = {"fetch_reach": (0.9, 1.0), "default": (0.5, 0.9)}
STANDARD_EVAL = "standard_eval.json"


@dataclasses.dataclass(frozen=True, kw_only=True)
class GoalTransferConfig(grid.RayOptions, guidance.GuidanceOptions):
    """The study's grid and its shared settings (None: the task's schedule in SCHEDULES)."""

    task: str = "fetch_reach"
    """fetch_reach, fetch_push or fetch_pick_and_place."""
    preset: presets.PresetName = None
    seeds: tuple[int, ...] = (0, 1, 2)
    """Seeds; each is one chain per condition."""
    settings: tuple[str, ...] | None = None
    """Goal settings in the order learnt; None: the task's five (see --list)."""
    conditions: tuple[Condition, ...] = tuple(CONDITIONS)  # type: ignore[assignment]
    """Which of (a)-(e) to run."""
    epochs: int | None = None
    """Epochs per setting (fetch_reach 15 x 200 steps; object tasks 16 x 95,000)."""
    cycles_per_epoch: int | None = None
    """Training cycles between evaluations (fetch_reach 2; object tasks the published 50)."""
    num_envs: int | None = None
    """Episodes per cycle."""
    batch_size: int | None = None
    """SGD batch size."""
    n_batches: int | None = None
    """SGD steps per cycle."""
    hidden_sizes: tuple[int, ...] | None = None
    """Hidden widths of the actor and the critic."""
    eval_episodes: int | None = None
    """Evaluation episodes per epoch (and of the standard-distribution evaluation x 5)."""
    stop_at_success: float | None = None
    """Stop a run at this evaluation success (None: every run uses its whole budget)."""
    learner: Literal["ddpg", "sac"] = "ddpg"
    """The learner of every run (`experiments.train --learner`); SAC's study lives in
    `<run-root>/<task>/goal_transfer_sac/`."""
    run_root: pathlib.Path = pathlib.Path("runs")
    """Root of the runs."""
    report_only: bool = False
    """Train nothing: rebuild the report from the runs that exist."""
    restore_kept: bool = False
    """Before the grid runs, copy the kept results (--results) of the runs whose checkpoints
    nothing left to train needs back below the run root, so they count as done and are not
    trained again (after the run root was lost, or on a fresh clone)."""
    results: pathlib.Path = pathlib.Path("experiments/results")
    """Where kept results live (`experiments.keep`), for --restore-kept."""
    video: bool = True
    """Render a video per condition of the last setting's seed-0 run (needs its checkpoint)."""
    list: bool = False
    """Print the task's goal settings and exit."""
    plot_settings: pathlib.Path | None = None
    """With --list: also draw the goal regions of the three tasks (top view) to this PNG."""

    def schedule(self) -> dict:
        base = SCHEDULES.get(self.task, SCHEDULES["default"])
        given = {name: getattr(self, name) for name in base}
        return {name: base[name] if given[name] is None else given[name] for name in base}

    @property
    def setting_names(self) -> tuple[str, ...]:
        from tasks import goal_settings

        if self.settings is None:
            return goal_settings.names(self.task)
        for name in self.settings:
            goal_settings.get(self.task, name)  # raises on an unknown name
        return tuple(self.settings)

    @property
    def thresholds(self) -> tuple[float, float]:
        return THRESHOLDS.get(self.task, THRESHOLDS["default"])

    @property
    def study_dir(self) -> pathlib.Path:
        return self.run_root / self.task / study_name(self.learner)


def study_name(learner: str = "ddpg") -> str:
    """The study's folder below the task: goal_transfer (DDPG), goal_transfer_sac."""
    return "goal_transfer" if learner == "ddpg" else f"goal_transfer_{learner}"


def run_experiment(condition: str, index: int, setting: str, learner: str = "ddpg") -> str:
    """The experiment name (a path below the task) of one cell; setting 0 of best_earlier and
    both are the scratch and cvae runs."""
    if index == 0:
        condition = {"best_earlier": "scratch", "both": "cvae"}.get(condition, condition)
    return f"{study_name(learner)}/{condition}/{index}_{setting}"


def run_config(
    study: GoalTransferConfig,
    condition: str,
    index: int,
    seed: int,
    init_from: pathlib.Path | None = None,
    cvae_from: pathlib.Path | None = None,
) -> TrainConfig:
    """The TrainConfig of one cell of the grid."""
    setting = study.setting_names[index]
    schedule = study.schedule()
    cvae = study.cvae_config(
        condition in ("cvae", "both"), (str(cvae_from),) if cvae_from is not None else ()
    )
    agent = DDPGConfig(
        batch_size=schedule["batch_size"],
        n_batches=schedule["n_batches"],
        hidden_sizes=tuple(schedule["hidden_sizes"]),
        replay_strategy="none" if condition == "no_her" else "future",
        cvae=cvae,
    )
    return TrainConfig(
        task=study.task,
        seed=seed,
        experiment=run_experiment(condition, index, setting, study.learner),
        learner=study.learner,
        run_root=study.run_root,
        epochs=schedule["epochs"],
        cycles_per_epoch=schedule["cycles_per_epoch"],
        num_envs=schedule["num_envs"],
        eval_episodes=schedule["eval_episodes"],
        stop_at_success=study.stop_at_success,
        goal_setting=setting,
        init_from=init_from if condition in ("best_earlier", "both") else None,
        video=False,
        agent=agent,
    )


def best_run(run_dirs: list[pathlib.Path]) -> pathlib.Path:
    """The run with the highest evaluation success of all its epochs (ties: the later run).

    Raises:
        FileNotFoundError: a run without metrics.
    """
    best, best_value = None, -1.0
    for run_dir in run_dirs:
        value = max(record.get("eval/success_rate", -1.0) for record in io.read_metrics(run_dir))
        if value >= best_value:
            best, best_value = run_dir, value
    if best is None:
        raise FileNotFoundError("no earlier run to start from")
    return best


def chain_run(study, condition: str, index: int, seed: int, train_fn, earlier) -> str:
    """Trains (or resumes, or keeps) setting `index` of one condition's chain for one seed;
    `earlier`: the chain's run directories of the settings before it (their results)."""
    earlier = [pathlib.Path(run) for run in earlier]
    init_from = best_run(earlier) if index and condition in ("best_earlier", "both") else None
    cvae_from = earlier[-1] if index and condition in ("cvae", "both") else None
    config = grid.threads_for(
        study, run_config(study, condition, index, seed, init_from, cvae_from)
    )
    return grid.train_run(config, train_fn)


def standard_evaluation(study, seed: int, last) -> str:
    """Evaluates the best policy of a chain's last run on the task's standard goal
    distribution (once; written to its `standard_eval.json`)."""
    from experiments.loop import evaluate_policy

    (last,) = [pathlib.Path(run) for run in last]
    standard = last / STANDARD_EVAL
    if not standard.exists():
        saved = json.loads((last / "config.json").read_text())
        options = env_kwargs({**saved, "goal_setting": None})
        episodes = 5 * study.schedule()["eval_episodes"]
        success, _ = evaluate_policy(
            study.task,
            last / "checkpoints" / io.BEST,
            episodes,
            seed + 31_337,
            task_kwargs=options,
        )
        io.write_text_atomic(
            standard, json.dumps({"episodes": episodes, "success_rate": success}) + "\n"
        )
    return str(standard)


def chain_dirs(study: GoalTransferConfig, condition: str, seed: int) -> list[pathlib.Path]:
    """The run directories of one condition's chain for one seed, setting by setting."""
    return [
        study.run_root
        / study.task
        / run_experiment(condition, index, setting, study.learner)
        / f"seed_{seed}"
        for index, setting in enumerate(study.setting_names)
    ]


def jobs(study: GoalTransferConfig, train_fn=None) -> list[grid.Job]:
    """The study's grid: every setting of every condition's chain for every seed (a setting
    after the runs it starts from), then the standard evaluation of each chain's last run.
    Cells that are one run (setting 0 of best_earlier and scratch) are one job."""
    out, listed = [], set()
    for seed in study.seeds:
        for condition in study.conditions:
            chain = []
            for index, key in enumerate(map(str, chain_dirs(study, condition, seed))):
                if key not in listed:
                    run = functools.partial(chain_run, study, condition, index, seed, train_fn)
                    out.append(grid.Job(key, run, tuple(chain)))
                    listed.add(key)
                chain.append(key)
            evaluation = f"{chain[-1]}/{STANDARD_EVAL}"
            if evaluation not in listed:
                run = functools.partial(standard_evaluation, study, seed)
                out.append(grid.Job(evaluation, run, (chain[-1],), short=True))
                listed.add(evaluation)
    return out


CARRYING = ("best_earlier", "cvae", "both")  # conditions whose runs start from earlier ones


def restore_kept(study: GoalTransferConfig) -> list[pathlib.Path]:
    """Copies kept runs back below the run root where that loses nothing: a run is restored
    when its kept copy is finished, its run directory holds no metrics, and nothing still to
    train needs its checkpoint (every later run of each carrying chain it is in, of all five
    conditions, is kept finished too, and a chain's last run has its standard evaluation
    kept). Restored runs have no checkpoint, so no video. Returns the restored runs."""

    def kept(path: pathlib.Path) -> pathlib.Path:
        return study.results / path.relative_to(study.run_root)

    @functools.cache  # a run is asked about once per chain it is in
    def done(path: pathlib.Path) -> bool:
        if path.name == STANDARD_EVAL:
            return kept(path).exists()
        return (kept(path) / "metrics.jsonl").exists() and keep.unfinished(kept(path)) is None

    needed: dict[pathlib.Path, set] = {}  # run -> what needs its checkpoint
    for seed in study.seeds:
        for condition in CONDITIONS:  # all five: a later study of the others needs them too
            chain = chain_dirs(study, condition, seed)
            for index, run in enumerate(chain):
                needed.setdefault(run, set())
                if condition in CARRYING:
                    needed[run].update(chain[index + 1 :])
            needed[chain[-1]].add(chain[-1] / STANDARD_EVAL)
    restored = []
    for run, later in needed.items():
        if (run / "metrics.jsonl").exists() or not done(run) or not all(map(done, later)):
            continue
        run.mkdir(parents=True, exist_ok=True)
        for name in keep.KEPT:
            if (kept(run) / name).exists():
                shutil.copy2(kept(run) / name, run / name)
        restored.append(run)
    print(f"restored {len(restored)} kept runs below {study.run_root} (no run left needs them)")
    return restored


def main(study: GoalTransferConfig, train_fn=None) -> str:
    from tasks import goal_settings

    if study.list:
        lines = [f"{study.task}:"] + [
            f"  {s.name:<18}"
            + (
                f" offset {s.target_offset}, half-width {s.target_range} m"
                if s.target_offset is not None
                else ""
            )
            + (f", lifted with p {s.air_probability}" if s.air_probability is not None else "")
            + f": {s.description}"
            for s in goal_settings.SETTINGS.get(study.task, ())
        ]
        if study.plot_settings is not None:
            lines.append(f"wrote {plot_settings(study.plot_settings)}")
        text = "\n".join(lines)
        print(text)
        return text
    study.setting_names  # noqa: B018  (raises on an unknown task or setting)
    if study.restore_kept:
        restore_kept(study)
    if not study.report_only:
        grid.run_jobs(jobs(study, train_fn), study)
    return report(study)


def discover(study_dir: pathlib.Path) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """(settings in their order, conditions) of the runs under a study folder, from the
    folder names `<condition>/<k>_<setting>` alone (for a report of kept results).

    Raises:
        FileNotFoundError: no runs of the study there.
    """
    settings, conditions = {}, set()
    for metrics in study_dir.glob("*/*/seed_*/metrics.jsonl"):
        condition, cell = metrics.parts[-4], metrics.parts[-3]
        index, _, setting = cell.partition("_")
        if condition in CONDITIONS and index.isdigit():
            settings[int(index)] = setting
            conditions.add(condition)
    if not settings:
        raise FileNotFoundError(f"no goal transfer runs under {study_dir}")
    ordered = tuple(settings[index] for index in sorted(settings))
    return ordered, tuple(c for c in CONDITIONS if c in conditions)


def _cells(study: GoalTransferConfig):
    for condition in study.conditions:
        for index, setting in enumerate(study.setting_names):
            folder = (
                study.run_root
                / study.task
                / run_experiment(condition, index, setting, study.learner)
            )
            yield condition, index, setting, folder


def report(study: GoalTransferConfig) -> str:
    """Writes the study's table (Markdown, CSV), figures and videos from the runs' metrics."""
    from experiments import plot

    out = study.study_dir
    thresholds = study.thresholds
    rows, csv_rows = [], []
    steps_to = {}  # (condition, index) -> steps to the lower threshold per seed
    evaluated = set()
    for condition, index, setting, folder in _cells(study):
        if not any(folder.glob("seed_*/metrics.jsonl")):
            continue
        try:  # seeds still before their first evaluation are left out
            row = summarize.summarize(folder, thresholds, skip_unevaluated=True)
        except ValueError:
            continue
        evaluated.add(folder)
        row["path"] = f"{condition} / {index}_{setting}"
        rows.append(row)
        steps_to[condition, index] = (
            row[f"steps_to_{thresholds[0]}"],
            row[f"missed_{thresholds[0]}"],
        )
        standard = [
            json.loads((run / STANDARD_EVAL).read_text())["success_rate"]
            for run in sorted(folder.glob("seed_*"))
            if (run / STANDARD_EVAL).exists()
        ]
        csv_rows.append(
            {
                "condition": condition,
                "setting": setting,
                "index": index,
                "seeds": row["seeds"],
                "best_median": float(np.median(row["best"])),
                "final_median": float(np.median(row["final"])),
                **{
                    f"steps_to_{t}_median": (
                        float(np.median(row[f"steps_to_{t}"])) if row[f"steps_to_{t}"] else ""
                    )
                    for t in thresholds
                },
                **{f"missed_{t}": row[f"missed_{t}"] for t in thresholds},
                "seconds_per_100k_median": float(np.median(row["pace"])),
                "standard_eval_median": float(np.median(standard)) if standard else "",
            }
        )
    if not rows:
        raise FileNotFoundError(f"no runs of this study under {out}")
    out.mkdir(parents=True, exist_ok=True)
    table = summarize.markdown(rows, thresholds)
    standard_lines = [
        f"- {r['condition']}: {r['standard_eval_median']:.2f}"
        for r in csv_rows
        if r["standard_eval_median"] != "" and r["index"] == len(study.setting_names) - 1
    ]
    if standard_lines:
        table += "\n\nLast setting's best policy on the standard goal distribution (median):\n"
        table += "\n".join(standard_lines)
    paired = against_scratch(study)
    if paired:
        table += "\n\n" + _paired_markdown(paired, thresholds)
    io.write_text_atomic(out / "goal_transfer.md", table + "\n")
    with open(out / "goal_transfer.csv", "w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=list(csv_rows[0]))
        writer.writeheader()
        writer.writerows(csv_rows)
    for condition in study.conditions:
        folders = [
            (setting, folder)
            for c, _, setting, folder in _cells(study)
            if c == condition and folder in evaluated
        ]
        if folders:
            plot.plot_runs(
                [folder for _, folder in folders],
                out / f"{condition}.png",
                [setting for setting, _ in folders],
                title=f"{study.task}, {condition}: one curve per goal setting (in order learnt)",
            )
    _plot_steps_to(study, steps_to, out / "steps_to_success.png")
    if study.video:
        _videos(study, out)
    print(table)
    return table


def _seed_runs(folder: pathlib.Path) -> dict:
    """seed_<n> -> (its metrics records, whether it finished: `keep.unfinished`), for the seeds
    that logged a record."""
    runs = {}
    for run in sorted(folder.glob("seed_*")):
        records = io.read_metrics(run) if (run / "metrics.jsonl").exists() else []
        if records:
            runs[run.name] = (records, keep.unfinished(run) is None)
    return runs


def against_scratch(study: GoalTransferConfig) -> list[dict]:
    """Each condition against (a) on the same setting, seed by seed: the ratios of steps and of
    minutes to each threshold (condition / scratch) over the seeds where both reached it, and
    how many seeds only one of the two reached. A seed still running counts once it reached
    the threshold or finished (`keep.unfinished`: its epochs or another stop; a run short of
    them that missed it is left out: it may still get there).
    """
    cells = {(c, i): (s, f) for c, i, s, f in _cells(study)}
    runs = {folder: _seed_runs(folder) for folder in {f for _, f in cells.values()}}
    rows, seen = [], set()
    for (condition, index), (setting, folder) in cells.items():
        scratch = cells.get(("scratch", index))
        # Setting 0 of (b) is (a)'s run and of (d) is (c)'s: compared once, as (c).
        if condition == "scratch" or scratch is None or folder in seen | {scratch[1]}:
            continue
        seen.add(folder)
        pair = [
            (runs[folder][n], runs[scratch[1]][n]) for n in runs[folder] if n in runs[scratch[1]]
        ]
        row, paired = {"condition": condition, "index": index, "setting": setting}, False
        for threshold in study.thresholds:
            hits = [
                tuple(summarize.first_reach(records, threshold) for records, _ in seeds)
                for seeds in pair
            ]
            # A pair counts once each side reached the threshold or finished.
            done = [
                (mine, base)
                for (mine, base), seeds in zip(hits, pair)
                if all(
                    hit is not None or finished for hit, (_, finished) in zip((mine, base), seeds)
                )
            ]
            paired = paired or bool(done)
            reach = summarize.paired_reach(done)
            row[f"steps_{threshold}"] = reach["steps"]
            row[f"minutes_{threshold}"] = reach["minutes"]
            row[f"only_this_{threshold}"] = reach["only_this"]
            row[f"only_scratch_{threshold}"] = reach["only_base"]
            row[f"neither_{threshold}"] = reach["neither"]
        if paired:
            rows.append(row)
    return rows


def _ratio_cell(row: dict, key: str, threshold: float) -> str:
    cell = summarize.paired_reach_cell(
        row[f"{key}_{threshold}"],
        *(row[f"{k}_{threshold}"] for k in ("only_this", "only_scratch", "neither")),
        words=("reached only here", "reached only by (a)"),
    )
    return cell or "no finished pair"


def _paired_markdown(rows: list[dict], thresholds) -> str:
    header = " | ".join(f"steps to {t} | minutes to {t}" for t in thresholds)
    lines = [
        "Against (a) on the same setting and seed (condition / scratch: below 1 is sooner; "
        "median [min, max] (seeds where both reached it)):",
        "",
        f"| condition / setting | {header} |",
        "|---|" + "---|" * (2 * len(thresholds)),
    ]
    for row in rows:
        cells = " | ".join(
            f"{_ratio_cell(row, 'steps', t)} | {_ratio_cell(row, 'minutes', t)}" for t in thresholds
        )
        lines.append(f"| {row['condition']} / {row['index']}_{row['setting']} | {cells} |")
    return "\n".join(lines)


def _plot_steps_to(study: GoalTransferConfig, steps_to: dict, path: pathlib.Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    names = study.setting_names
    figure, axis = plt.subplots(figsize=(9, 4))
    width = 0.8 / max(1, len(study.conditions))
    for offset, condition in enumerate(study.conditions):
        for index in range(len(names)):
            values, missed = steps_to.get((condition, index), ([], 0))
            x = index + (offset - (len(study.conditions) - 1) / 2) * width
            if not values:
                if missed:  # no seed got there: a cross on the axis
                    axis.plot(x, 0, "x", color=f"C{offset}", ms=8, label=f"{condition} (never)")
                continue
            median = float(np.median(values))
            axis.bar(
                x,
                median,
                width,
                color=f"C{offset}",
                label=condition if index == 0 or (condition, 0) not in steps_to else None,
                yerr=[[median - min(values)], [max(values) - median]],
                capsize=2,
                hatch="//" if missed else None,
            )
    axis.set_xticks(range(len(names)), [f"{i}: {n}" for i, n in enumerate(names)])
    axis.set_ylabel(f"env steps to {study.thresholds[0]} success")
    axis.set_title(
        f"{study.task}: steps to {study.thresholds[0]} (median, min-max; hatched: a seed missed)"
    )
    handles, labels = axis.get_legend_handles_labels()
    unique = dict(zip(labels, handles))
    axis.legend(unique.values(), unique.keys(), fontsize=8)
    axis.grid(alpha=0.3, axis="y")
    figure.tight_layout()
    figure.savefig(path, dpi=100)
    plt.close(figure)


def _videos(study: GoalTransferConfig, out: pathlib.Path) -> None:
    from experiments import evaluate

    last = len(study.setting_names) - 1
    setting = study.setting_names[last]
    for condition in study.conditions:
        run = (
            study.run_root
            / study.task
            / run_experiment(condition, last, setting, study.learner)
            / "seed_0"
        )
        video = out / f"{condition}_{last}_{setting}.mp4"
        if video.exists() or not (run / "checkpoints" / io.BEST).exists():
            continue
        evaluate.main(evaluate.EvaluateConfig(path=run, episodes=2, video=video, video_episodes=2))


def plot_settings(path: pathlib.Path, samples: int = 300) -> pathlib.Path:
    """Draws the goals each setting draws (top view, relative to the gripper's start), one
    panel per task, over the standard region; the goals come from the tasks themselves."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    import tasks
    from tasks import goal_settings

    task_names = [task for task in goal_settings.SETTINGS if task.startswith("fetch_")]
    figure, axes = plt.subplots(1, len(task_names), figsize=(4.2 * len(task_names), 4.4))
    for axis, task in zip(axes, task_names):
        for index, setting in enumerate(goal_settings.SETTINGS[task]):
            env = tasks.load(task, seed=index, **setting.task_kwargs())
            env.reset()
            grip = env.task.initial_gripper_xpos
            goals = np.stack(
                [env.task.sample_goal(env.random_state) - grip for _ in range(samples)]
            )
            lifted = goals[:, 2] > goals[:, 2].min() + 1e-3 if env.task.prop is not None else None
            axis.scatter(
                goals[:, 1], goals[:, 0], s=4, alpha=0.5, color=f"C{index}", label=setting.name
            )
            if lifted is not None and lifted.any():
                axis.scatter(
                    goals[lifted, 1], goals[lifted, 0], s=10, facecolors="none", color=f"C{index}"
                )
        axis.add_patch(
            plt.Rectangle((-0.15, -0.15), 0.3, 0.3, fill=False, ls="--", color="k", lw=1)
        )
        axis.set_title(task)
        axis.set_xlabel("y from the gripper's start (m), + left")
        axis.set_ylabel("x from the gripper's start (m), + away from the robot")
        axis.set_xlim(0.2, -0.2)  # the robot's left on the left, as seen from behind it
        axis.set_ylim(-0.2, 0.2)
        axis.set_aspect("equal")
        axis.legend(fontsize=7, loc="upper right", markerscale=3)
    figure.suptitle("Goal settings (top view; dashed: the standard region; rings: lifted goals)")
    figure.tight_layout()
    path = pathlib.Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.savefig(path, dpi=100)
    plt.close(figure)
    return path


if __name__ == "__main__":
    cli.run(main, GoalTransferConfig)
