"""Does the CVAE help? Vanilla HER against the CVAE guidance variants, over seeds.

    python -m experiments.cvae_study --task fetch_push --seeds 0 1 2

Runs each variant for each seed in turn (`experiments.loop.train`, experiment name
`cvae_<variant>`), then writes a table (`runs/<task>/cvae_study.md`: env steps and minutes to
0.5 and 0.9 eval success, median and range over seeds) and the curves
(`runs/<task>/cvae_study.png`). Runs that exist are resumed or kept, so an interrupted study
continues where it stopped.
"""

import dataclasses
import functools
import pathlib
from typing import Literal

import tasks
from agents.cvae.config import CVAEConfig
from experiments import cli, grid, io, plot, presets, summarize
from experiments.config import TrainConfig

Variant = Literal["vanilla", "variance", "kl", "both"]


@dataclasses.dataclass(frozen=True, kw_only=True)
class CVAEStudyConfig(grid.RayOptions):
    """The study's grid and the shared training settings."""

    task: str = "fetch_push"
    """Task to train."""
    # `published`, not `fast`: every kept result of this study (and the CVAEs the transfer
    # arms carry) is on the published schedule, and a rerun with the defaults regenerates them.
    preset: presets.PresetName = "published"
    seeds: tuple[int, ...] = (0, 1, 2)
    """Seeds of every variant."""
    variants: tuple[Variant, ...] = ("vanilla", "variance", "kl", "both")
    """vanilla HER, + variance-scaled exploration, + KL in the actor loss, + both."""
    epochs: int = 21
    """Epochs per run (21 x 50 cycles x 38 episodes = 2M steps on the Fetch tasks)."""
    num_envs: int = 38
    """Episodes per cycle."""
    batch_size: int = 1024
    """SGD batch size."""
    n_batches: int = 40
    """SGD steps per cycle."""
    hidden_sizes: tuple[int, ...] = (256, 256, 256)
    """Hidden widths of the actor and critic; other than the default, the runs are named
    `..._h<W1>x<W2>...`."""
    eval_episodes: int = 50
    """Evaluation episodes per epoch."""
    stop_at_success: float | None = 0.97
    """Stop a run at this evaluation success."""
    learner: Literal["ddpg", "sac"] = "ddpg"
    """The learner of every run (`experiments.train --learner`); SAC's runs are named
    `sac_cvae_<variant>...`."""
    kl_weight: float = 0.05
    """alpha of the KL variants."""
    kl_target: float | None = None
    """Tune alpha of the KL variants toward this policy KL, in nats, starting from `kl_weight`
    (`--agent.cvae.kl-target`); the runs are named `..._kltarget<X>`."""
    kl_estimator: Literal["moment", "monte_carlo"] = "moment"
    """KL estimator of the KL variants."""
    kl_samples: int = 8
    """Samples of the KL estimate (8: half the CVAE default, for the study's time budget)."""
    cvae_batch_size: int | None = None
    """Rows of each SGD batch the CVAE trains on and the KL is estimated on
    (`--agent.cvae.batch-size`; None: the whole batch); set, the guided runs are named
    `..._cb<N>`. It cuts the CVAE's share of the learner's FLOPs in proportion (the Monte-Carlo
    KL of SAC + HER on fetch_push sizes: 28.9 GFLOP per SGD step of batch 1024, 10.7 with 256)."""
    q_filter: bool = False
    """Q-filter the KL of the KL variants (`--agent.cvae.q-filter`); runs named `..._qfilter`."""
    kl_min_std: float = CVAEConfig.kl_min_std
    """Floor of the moment-matched CVAE std of the KL variants (`--agent.cvae.kl-min-std`);
    other than the default, the runs are named `..._klstd<X>`."""
    cvae_data: Literal["unmet_then_reached", "reached", "all_weighted"] = "unmet_then_reached"
    """What the CVAE learns from (`--agent.cvae.data`); `reached` (the setting before the
    default filter existed) names the runs `..._reached`; `all_weighted` (every transition
    weighted by its standardised return-to-go, trained with the IWAE bound) `..._all_weighted`."""
    weight_temperature: float = 1.0
    """Temperature of `all_weighted` (`--agent.cvae.weight-temperature`)."""
    reward_type: Literal["sparse", "dense"] = "sparse"
    """Reward of every run; `dense` names the runs `..._dense`."""
    cycles_per_epoch: int | None = None
    """Training cycles per epoch (None: the task's published number)."""
    cvae_from: str | None = None
    """Start every guided variant from this run's CVAE (transfer from other goal settings)."""
    freeze_cvae: bool = False
    """Keep a carried-over CVAE fixed."""
    goal_offset: tuple[float, float, float] | None = None
    """Goal setting of every run (Fetch tasks; see `experiments.train --goal-offset`)."""
    goal_range: float | None = None
    """Goal setting of every run (Fetch tasks; see `experiments.train --goal-range`)."""
    tag: str | None = None
    """Suffix of the experiment names
    (`cvae_<variant>[_transfer[_frozen]][_kltarget<X>][_<tag>]`), e.g. the goal setting's name,
    so that the grids of several settings live side by side."""
    run_root: pathlib.Path = pathlib.Path("runs")
    """Root of the runs."""
    report_only: bool = False
    """Train nothing: tabulate and plot the runs of the grid that exist (unfinished ones are
    named above the table)."""


def variant_config(study: CVAEStudyConfig, variant: str, seed: int) -> TrainConfig:
    """The TrainConfig of one cell of the grid."""
    cvae = CVAEConfig(
        enabled=variant != "vanilla",
        variance_exploration=variant in ("variance", "both"),
        kl_weight=study.kl_weight if variant in ("kl", "both") else 0.0,
        kl_estimator=study.kl_estimator,
        kl_samples=study.kl_samples,
        batch_size=study.cvae_batch_size if variant != "vanilla" else None,
        data=study.cvae_data,
        objective="iwae" if study.cvae_data == "all_weighted" else "elbo",
        weight_temperature=study.weight_temperature,
        q_filter=study.q_filter and variant in ("kl", "both"),
        kl_min_std=study.kl_min_std,
        kl_target=study.kl_target if variant in ("kl", "both") else None,
        init_from=(study.cvae_from,) if study.cvae_from and variant != "vanilla" else (),
        frozen=study.freeze_cvae and study.cvae_from is not None and variant != "vanilla",
    )
    suffix = ""
    if study.cvae_from and variant != "vanilla":
        suffix = "_transfer_frozen" if study.freeze_cvae else "_transfer"
    if study.kl_target is not None and variant in ("kl", "both"):
        suffix += f"_kltarget{study.kl_target:g}"
    if study.q_filter and variant in ("kl", "both"):
        suffix += "_qfilter"
    if study.kl_min_std != CVAEConfig.kl_min_std and variant in ("kl", "both"):
        suffix += f"_klstd{study.kl_min_std:g}"
    if study.cvae_batch_size is not None and variant != "vanilla":
        suffix += f"_cb{study.cvae_batch_size}"
    if study.cvae_data != "unmet_then_reached" and variant != "vanilla":
        suffix += f"_{study.cvae_data}"
    if study.reward_type != "sparse":
        suffix += f"_{study.reward_type}"
    if study.hidden_sizes != CVAEStudyConfig.hidden_sizes:
        suffix += "_h" + "x".join(str(width) for width in study.hidden_sizes)
    if study.tag:
        suffix += f"_{study.tag}"
    prefix = "" if study.learner == "ddpg" else f"{study.learner}_"
    return TrainConfig(
        task=study.task,
        seed=seed,
        experiment=f"{prefix}cvae_{variant}{suffix}",
        learner=study.learner,
        run_root=study.run_root,
        epochs=study.epochs,
        reward_type=study.reward_type,
        stop_at_success=study.stop_at_success,
        goal_offset=study.goal_offset,
        goal_range=study.goal_range,
        video=False,
        **presets.train_settings(study, cvae=cvae),
    )


def main(study: CVAEStudyConfig, train_fn=None) -> str:
    experiments, unfinished, jobs = [], [], []
    for variant in study.variants:
        for seed in study.seeds:
            config = variant_config(study, variant, seed)
            if study.report_only:
                if config.run_dir.exists() and not io.run_finished(config):
                    unfinished.append(f"{config.experiment}/seed_{seed}")
                continue
            config = grid.threads_for(study, config)
            jobs.append(
                grid.Job(str(config.run_dir), functools.partial(grid.train_run, config, train_fn))
            )
        experiments.append(config.run_dir.parent)
    grid.run_jobs(jobs, study)
    experiments = [path for path in experiments if any(path.glob("seed_*"))]
    if not experiments:
        raise FileNotFoundError(f"no runs of this grid under {study.run_root / study.task}")
    out = study.run_root / study.task
    # One budget for every arm: runs that went on longer (reused ones) are cut at it.
    episode_length = tasks.load(study.task).task.goal_spec.episode_length
    budget = study.epochs * config.cycles * study.num_envs * episode_length
    rows = [summarize.summarize(path, max_steps=budget) for path in experiments]
    table = f"Budget: {budget} env steps per run.\n\n" + summarize.markdown(rows)
    if unfinished:
        table = f"Unfinished runs, shown as far as they got: {', '.join(unfinished)}.\n" + table
    (out / "cvae_study.md").write_text(table + "\n")
    plot.plot_runs(
        experiments,
        out / "cvae_study.png",
        [f"{p.name} ({len(list(p.glob('seed_*')))} seeds)" for p in experiments],
        title=f"{study.task}: HER with and without CVAE guidance",
    )
    print(table)
    return table


if __name__ == "__main__":
    cli.run(main, CVAEStudyConfig)
