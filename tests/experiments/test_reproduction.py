"""A retrained cell's curve against the one it replaced, read from git's history."""

import json
import pathlib
import subprocess

import pytest

from experiments import reproduction, study
from experiments.studies import Cell, Study
from tests.helpers import tiny_config


def _git(root: pathlib.Path, *args: str) -> None:
    subprocess.run(
        ["git", "-c", "user.name=t", "-c", "user.email=t@t", *args],
        cwd=root,
        check=True,
        capture_output=True,
    )


def _metrics(path: pathlib.Path, success: list[float]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    rows = ({"epoch": e, "eval/success_rate": s} for e, s in enumerate(success))
    path.write_text("".join(json.dumps(r) + "\n" for r in rows))


def test_a_replaced_curve_is_compared_with_its_first_kept_version(tmp_path):
    config = tiny_config(pathlib.Path("unused"))
    toy = Study(
        name="toy",
        question="two cells",
        seeds=(0, 1),
        cells=(Cell(name="a/0", config=config, condition="a", stratum="0"),),
    )
    where = study.Where(tmp_path / "runs", tmp_path / "results")
    _git(tmp_path, "init", "-q")
    kept = [where.kept_dir(toy, toy.cell("a/0"), seed) / "metrics.jsonl" for seed in (0, 1)]
    _metrics(kept[0], [0.1, 0.5, 0.8])
    _metrics(kept[1], [0.0, 0.2, 0.4])
    _git(tmp_path, "add", ".")
    _git(tmp_path, "commit", "-qm", "first kept")
    _metrics(kept[0], [0.2, 0.2, 0.7, 0.9])  # retrained: one epoch more
    _git(tmp_path, "commit", "-qam", "retrained")
    _metrics(kept[0], [0.1, 0.3, 0.6, 0.9])  # and again
    _git(tmp_path, "commit", "-qam", "retrained again")

    found = reproduction.records(toy, where)
    # Seed 1 was never replaced; seed 0 against its first kept version, over epochs 0-2.
    assert [(r["cell"], r["seed"], r["versions"], r["epochs"]) for r in found] == [("a/0", 0, 3, 3)]
    (record,) = found
    assert record["largest_gap"] == pytest.approx(0.2)
    assert record["mean_first"] == pytest.approx(1.4 / 3)
    assert record["mean_now"] == pytest.approx(1.0 / 3)
    assert (record["end_first"], record["end_now"]) == (0.8, 0.9)
    text = reproduction.table(found)
    assert "| a/0 | 0 | 3 (first " in text
    assert "1 kept runs replaced; the largest gap at an epoch: median 0.20" in text


def test_curves_with_no_common_epoch_are_an_error():
    with pytest.raises(ValueError, match="share no epoch"):
        reproduction.compare({0: 0.1}, {1: 0.2})
