"""Where a study's CVAE transfer is lost, in likelihood: how likely the carried CVAE finds the
actions a policy trained on the next goal setting or target task takes there, against the CVAE
after it has trained there.

    python -m experiments.prior_likelihood goal_transfer_fetch_reach --conditions cvae cvae_relative
    python -m experiments.prior_likelihood task_transfer_hand_block_to_egg \
        --conditions cvae_seeing cvae_seeing_jumpstart --baseline scratch_here

For every seed and every cell of each condition that carries a CVAE (a goal-transfer chain's
step k -> k + 1, a task transfer's source -> target), where the study's kept files hold them: the
baseline's policy of that cell's setting or task (trained there from nothing, its kept
`best.npz`) acts `--episodes` evaluation episodes there, and the IWAE estimate of log p(a | s, g)
(K = `--likelihood-samples`) of its actions is taken under the CVAE the cell carried (`carried`:
before any training there) and under the cell's own CVAE (`trained`: after it). A prior that
generalises finds the new actions about as likely before training there as after (`gap` =
trained - carried near 0). Writes `<results>/<study>/prior_likelihood_<baseline>.json` and prints
a table of medians [range] per condition and step.
"""

import dataclasses
import json
import pathlib
import statistics

import tyro

from experiments import cli, io, studies
from experiments.config import env_kwargs
from experiments.evaluation import cvae_log_likelihood, policy_episodes
from experiments.study import CVAE, POLICY, RESULTS, Where


@dataclasses.dataclass(frozen=True, kw_only=True)
class PriorLikelihoodConfig:
    """Which study's kept chains to score."""

    study: tyro.conf.Positional[str]
    """A goal- or task-transfer study (`python -m experiments.study --list`)."""
    conditions: tuple[str, ...] = ("cvae", "cvae_relative")
    """Its guided conditions to score."""
    baseline: str = "scratch"
    """The condition whose policy of the cell's setting or task supplies the actions."""
    episodes: int = 100
    """Evaluation episodes of that policy."""
    likelihood_samples: int = 64
    """K of the IWAE estimate."""
    seed_offset: int = 40_009
    """The policy's episodes use seed + this (apart from every evaluation of the study)."""
    results: pathlib.Path = RESULTS
    """Where the study's runs are kept."""


def score(config: PriorLikelihoodConfig) -> list[dict]:
    """One record per (condition, step, seed) whose three files are kept."""
    study = studies.get(config.study)
    where = Where(results=config.results)
    cells = {(c.condition, c.stratum): c for c in study.cells}
    records = []
    for condition in config.conditions:
        found = [c for c in study.cells if c.condition == condition]
        if not found:
            raise ValueError(f"study {study.name} has no condition {condition!r}")
        carrying = [c for c in found if c.cvae_from]
        if not carrying:
            raise ValueError(f"condition {condition!r} carries no CVAE")
        for trained_cell in carrying:
            if len(trained_cell.cvae_from) > 1:
                raise ValueError(
                    f"cell {trained_cell.name} fuses the CVAEs of {len(trained_cell.cvae_from)} "
                    "cells: the likelihood view scores one carried CVAE"
                )
            # The CVAE it carried (at setting 0 of (d), the run it shares with (c)).
            carried_cell = study.cell(trained_cell.cvae_from[-1])
            actor_cell = cells.get((config.baseline, trained_cell.stratum))
            if actor_cell is None:
                continue
            for seed in study.seeds:
                folders = [
                    where.kept_dir(study, carried_cell, trained_cell.need_seed(seed)),
                    where.kept_dir(study, trained_cell, seed),
                ]
                actor = where.kept_dir(study, actor_cell, seed)
                if not (all((f / CVAE).exists() for f in folders) and (actor / POLICY).exists()):
                    continue
                saved = json.loads((actor / "config.json").read_text())
                episodes = policy_episodes(
                    saved["task"],
                    actor / POLICY,
                    config.episodes,
                    seed + config.seed_offset,
                    task_kwargs=env_kwargs(saved),
                )
                carried, trained = (
                    cvae_log_likelihood(
                        json.loads((f / "config.json").read_text()),
                        f / CVAE,
                        episodes,
                        seed,
                        config.likelihood_samples,
                    )
                    for f in folders
                )
                records.append(
                    dict(
                        condition=condition,
                        step=f"{carried_cell.stratum} -> {trained_cell.stratum}",
                        seed=seed,
                        carried=carried,
                        trained=trained,
                        gap=trained - carried,
                    )
                )
                print(json.dumps(records[-1]), flush=True)
    return records


def table(records: list[dict]) -> str:
    """Medians [min, max] over seeds of each condition's carried, trained and gap per step."""

    def cell(values):
        return f"{statistics.median(values):+.2f} [{min(values):+.2f}, {max(values):+.2f}]"

    lines = [
        "| condition | step | seeds | log p, carried CVAE | log p, after training there | gap |",
        "|---|---|---|---|---|---|",
    ]
    groups: dict[tuple[str, str], list[dict]] = {}
    for record in records:
        groups.setdefault((record["condition"], record["step"]), []).append(record)
    for (condition, step), found in groups.items():
        columns = (cell([r[name] for r in found]) for name in ("carried", "trained", "gap"))
        lines.append(f"| {condition} | {step} | {len(found)} | " + " | ".join(columns) + " |")
    return "\n".join(lines)


def main(config: PriorLikelihoodConfig) -> list[dict]:
    records = score(config)
    if not records:
        raise ValueError(f"study {config.study}: no chain step has its three files kept")
    out = config.results / config.study / f"prior_likelihood_{config.baseline}.json"
    settings = {**dataclasses.asdict(config), "results": str(config.results)}
    io.write_text_atomic(out, json.dumps({"config": settings, "records": records}, indent=1))
    print(table(records))
    print(f"wrote {out}")
    return records


if __name__ == "__main__":
    cli.run(main, PriorLikelihoodConfig)
