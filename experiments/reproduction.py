"""How closely the retrained cells of a study reproduce the curves they replaced, read from git's
history of the kept files.

    python -m experiments.reproduction goal_transfer_fetch_pick_and_place

A cell is trained again when its kept copy lacks what a later cell reads (a hand-off lost with
an earlier machine's `runs/`); its new curve replaces the kept one, and the old one stays in
git's history. For every kept run of the study whose `metrics.jsonl` has more than one committed
version, this prints the first committed version's evaluation success against today's, epoch by
epoch: the largest gap at an epoch both have, the mean over those epochs and the last
evaluation of each. Nothing is trained or written; it needs the clone's history (not a shallow
clone).
"""

import dataclasses
import json
import pathlib
import subprocess

import tyro

from experiments import cli, studies
from experiments.studies import Study
from experiments.study import RESULTS, Where
from experiments.summarize import spread

METRIC = "eval/success_rate"


@dataclasses.dataclass(frozen=True, kw_only=True)
class ReproductionConfig:
    """Which study's retrained cells to compare with their first kept curves."""

    study: tyro.conf.Positional[str]
    """A study (`python -m experiments.study --list`)."""
    results: pathlib.Path = RESULTS
    """Where the study's runs are kept (inside a git work tree)."""


def versions(path: pathlib.Path) -> list[tuple[str, str]]:
    """(commit, text) of each committed version of `path`, oldest first; [] where it is not
    kept now or git does not track it."""
    if not path.is_file():
        return []
    where = dict(cwd=path.parent, capture_output=True, text=True)
    found = subprocess.run(
        ["git", "log", "--format=%H", "--", path.name], **where, check=False
    ).stdout.split()
    texts = []
    for commit in reversed(found):
        # `commit:./name`: the path relative to the working directory.
        shown = subprocess.run(["git", "show", f"{commit}:./{path.name}"], **where, check=False)
        if shown.returncode == 0:  # absent at a commit that deleted it
            texts.append((commit, shown.stdout))
    return texts


def curve(text: str) -> dict[int, float]:
    """epoch -> evaluation success of a `metrics.jsonl`'s text."""
    rows = (json.loads(line) for line in text.splitlines() if line.strip())
    return {row["epoch"]: row[METRIC] for row in rows if METRIC in row}


def compare(first: dict[int, float], now: dict[int, float]) -> dict:
    """The gap between two curves over the epochs both have."""
    common = sorted(set(first) & set(now))
    if not common:
        raise ValueError("the two curves share no epoch")
    return dict(
        epochs=len(common),
        largest_gap=max(abs(now[e] - first[e]) for e in common),
        mean_first=sum(first[e] for e in common) / len(common),
        mean_now=sum(now[e] for e in common) / len(common),
        end_first=first[max(first)],
        end_now=now[max(now)],
    )


def records(study: Study, where: Where) -> list[dict]:
    """One record per kept run of `study` that was kept more than once, with a different
    curve."""
    found = []
    for cell in study.cells:
        if cell.study not in (None, study.name):
            continue  # another study's cell, compared there
        for seed in study.seeds:
            history = versions(where.kept_dir(study, cell, seed) / "metrics.jsonl")
            if len(history) < 2 or history[0][1] == history[-1][1]:
                continue
            first, now = curve(history[0][1]), curve(history[-1][1])
            found.append(
                dict(
                    cell=cell.name,
                    seed=seed,
                    versions=len(history),
                    first_commit=history[0][0][:7],
                    **compare(first, now),
                )
            )
    return found


def table(found: list[dict]) -> str:
    """The records as a table, then one line over all of them."""
    lines = [
        "| cell | seed | kept versions | epochs | largest gap at an epoch | mean success, "
        "first kept / now | last evaluation, first kept / now |",
        "|---|---|---|---|---|---|---|",
    ]
    for r in found:
        lines.append(
            f"| {r['cell']} | {r['seed']} | {r['versions']} (first {r['first_commit']}) | "
            f"{r['epochs']} | {r['largest_gap']:.2f} | {r['mean_first']:.2f} / "
            f"{r['mean_now']:.2f} | {r['end_first']:.2f} / {r['end_now']:.2f} |"
        )
    gaps = spread([r["largest_gap"] for r in found], "{:.2f}".format)
    shifts = spread([r["mean_now"] - r["mean_first"] for r in found], "{:+.2f}".format)
    lines += [
        "",
        f"{len(found)} kept runs replaced; the largest gap at an epoch: median {gaps}; "
        f"mean success, now - first kept: median {shifts}.",
    ]
    return "\n".join(lines)


def main(config: ReproductionConfig) -> list[dict]:
    found = records(studies.get(config.study), Where(results=config.results))
    if not found:
        print(f"study {config.study}: no kept run was replaced")
    else:
        print(table(found))
    return found


if __name__ == "__main__":
    cli.run(main, ReproductionConfig)
