"""Removing the kept hand-offs that nothing left to do reads (`python -m experiments.study NAME
--prune-handoffs`), so that a finished chain leaves its curves and evaluations in git and not
its checkpoints.

A hand-off is kept while a cell still to train or evaluate (over the seeds given) reads it;
once every reader is kept it is removed, and handoff.json lists what remains. A cell of
another study, and a source that cells of every seed share (`Cell.needs_seed`: a new seed
reads it too), keep theirs. A cell declared later that reads a removed hand-off trains its
source again (`--plan` says so): run it before committing a finished chain, not while a
variant that reads the chain's runs is still to come.
"""

import json
import pathlib

from experiments import io, keep
from experiments.studies import Study
from experiments.study import CVAE, POLICY, Where, key, pairs, plan, reads


def still_read(steps) -> set[tuple[str, str]]:
    """(cell/seed key, hand-off file) read by a step that is not kept yet."""
    found = set()
    for step in steps:
        if step.action == "kept":
            continue
        need = step.cell.need_seed(step.seed)
        found |= {(key(name, need), POLICY) for name in step.cell.policy_from}
        found |= {(key(name, need), CVAE) for name in step.cell.cvae_from}
        by_file = {e.file: e for e in step.cell.evaluations}
        found |= {(step.key, reads(by_file[f])) for f in step.evaluations}
    return found


def prune(
    study: Study, seeds: tuple[int, ...], where: Where, only: tuple[str, ...] | None = None
) -> list[tuple[pathlib.Path, int]]:
    """Removes the kept hand-offs of `study`'s cells (for `seeds`; of the cells `only` and
    those they need, when given) that no cell of the study left to run reads.

    Returns:
        The files removed and their sizes in bytes.
    """
    steps = plan(study, seeds, where)
    needed = still_read(steps)
    chosen = {key(cell.name, seed) for cell, seed in pairs(study, seeds, only)}
    shared = {name for c in study.cells if c.needs_seed is not None for name in c.policy_from}
    shared |= {name for c in study.cells if c.needs_seed is not None for name in c.cvae_from}
    removed = []
    for step in steps:
        mine = step.cell.study is None and step.cell.name not in shared
        if step.key not in chosen or step.action != "kept" or not mine:
            continue
        kept = where.kept_dir(study, step.cell, step.seed)
        listing = kept / keep.HANDOFF
        if not listing.exists():
            continue
        listed = json.loads(listing.read_text())
        left = {name: sha for name, sha in listed.items() if (step.key, name) in needed}
        if left == listed:
            continue
        for name in sorted(set(listed) - set(left)):
            path = kept / name
            removed.append((path, path.stat().st_size if path.exists() else 0))
            path.unlink(missing_ok=True)
            if path.parent != kept and not any(path.parent.iterdir()):
                path.parent.rmdir()
        if left:
            io.write_text_atomic(listing, json.dumps(left, indent=2) + "\n")
        else:
            listing.unlink()
    return removed


def prune_text(study: Study, removed: list[tuple[pathlib.Path, int]]) -> str:
    if not removed:
        return f"{study.name}: every kept hand-off is still read by a cell left to run"
    return (
        f"{study.name}: removed {len(removed)} kept hand-offs that nothing left reads "
        f"({sum(size for _, size in removed) / 1e6:.1f} MB)"
    )
