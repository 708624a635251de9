"""Copies the small files of runs into the kept results, so a clone regenerates every table and
figure: `python -m experiments.keep runs/fetch_push/cvae_kl`. The studies of
`experiments/studies/` keep their cells themselves (`keep_run`).

For every run directory below the given paths (a folder holding `metrics.jsonl`), its
`metrics.jsonl`, `config.json` and evaluation JSONs are copied to the same path below
`--results` (default `experiments/results/`), relative to `--run-root` (default `runs/`).
Checkpoints and videos stay behind; `host.json` (the CPU and package versions the run trained
on) is kept too. A run that has not finished (its metrics stop before its
configured last epoch and no budget or success stop was reached, `io.run_finished`) is a run
still training or one that was killed: it is skipped and named, so the kept results never hold a
curve cut short as if it were whole; `--partial` keeps it all the same.

A run kept before and trained again (its run directory lost and rebuilt: training is
deterministic for a config and seed on one machine) leaves the kept copy as it is when its curve
is the same but for the machine's timings, so the minutes a report quotes stay those of the
first run; a curve of the same settings that differs (another machine) replaces the kept one,
with a line naming the first epoch that differs.

Nothing kept is replaced by another run: a run whose settings differ from the kept copy's (any
setting but where and how it was written, `config.NOT_RESULTS`) is refused with a line naming
the first differing setting, and the command exits with an error once the rest are kept;
`--force` keeps it all the same and moves the old copy beside it (`replaced-<n>-<name>`). A run
kept with `--partial` never replaces a finished one.
"""

import dataclasses
import json
import pathlib
import shutil
import types

import tyro

from experiments import cli, io
from experiments.config import run_difference

KEPT = ("metrics.jsonl", "config.json", io.HOST)
HANDOFF = "handoff.json"  # a kept study cell's hand-off files and their SHA-256


def kept_names(run: pathlib.Path) -> tuple[str, ...]:
    """What is kept of `run`: `KEPT` and every evaluation record beside them (the run
    directory's other top-level JSON files: `standard_eval.json`, `cvae_own.json`, ...)."""
    records = sorted(p.name for p in run.glob("*.json") if p.name not in KEPT)
    return (*KEPT, *records)


@dataclasses.dataclass(frozen=True, kw_only=True)
class KeepConfig:
    """What to keep."""

    paths: tyro.conf.Positional[tuple[pathlib.Path, ...]]
    """Run directories or folders of them, below --run-root."""
    run_root: pathlib.Path = pathlib.Path("runs")
    """Root the runs live under; their paths below it are kept."""
    results: pathlib.Path = pathlib.Path("experiments/results")
    """Where kept results live."""
    partial: bool = False
    """Keep unfinished runs too (still training, or killed before their last epoch); an
    unfinished run never replaces a finished kept one."""
    force: bool = False
    """Keep a run whose settings differ from its kept copy's, moving the old copy beside it."""


class KeepRefused(ValueError):
    """A run would replace a kept one of other settings, or a finished one by an unfinished."""


class NotFinished(KeepRefused):
    """The run has not finished and `--partial` was not given: it is skipped."""


def unfinished(run: pathlib.Path) -> str | None:
    """Why `run` is not finished ("epoch 3 of 12"), or None when it is (or has no config.json
    to tell: a run of another tool is kept as it is)."""
    try:
        saved = json.loads((run / "config.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    if not isinstance(saved, dict) or not isinstance(saved.get("epochs"), int):
        return None
    stops = {name: saved.get(name) for name in ("max_env_steps", "max_minutes", "stop_at_success")}
    if io.run_finished(types.SimpleNamespace(run_dir=run, epochs=saved["epochs"], **stops)):
        return None
    records = io.read_metrics(run)
    done = records[-1]["epoch"] + 1 if records else 0
    return f"{done} of {saved['epochs']} epochs"


def differs(kept: list[dict], new: list[dict]) -> str | None:
    """Where two curves of one run differ ("epoch 3: eval/success_rate 0.3 kept, 0.28 now"),
    ignoring the fields that time the machine (`wall_clock`, `time/...`); None when the same."""

    def learning(record: dict) -> dict:
        return {k: v for k, v in record.items() if k != "wall_clock" and not k.startswith("time/")}

    for kept_record, new_record in zip(kept, new, strict=False):
        a, b = learning(kept_record), learning(new_record)
        if a != b:
            key = next(k for k in sorted(a.keys() | b.keys()) if a.get(k) != b.get(k))
            epoch = kept_record.get("epoch", "?")
            return f"epoch {epoch}: {key} {a.get(key)} kept, {b.get(key)} now"
    if len(kept) != len(new):
        return f"{len(kept)} epochs kept, {len(new)} now"
    return None


def _same_as_kept(run: pathlib.Path, target: pathlib.Path) -> bool:
    """Whether `target` already keeps `run`'s curve; says so, or what differs."""
    if not (target / "metrics.jsonl").exists():
        return False
    try:
        why = differs(io.read_metrics(target), io.read_metrics(run))
    except ValueError as error:  # a damaged kept copy: replaced
        why = str(error)
    if why is None:
        print(f"unchanged {target}: the same curve as kept (timings aside)")
        return True
    hosts = io.read_hosts(target), io.read_hosts(run)
    if None in hosts:
        which = "the kept copy" if hosts[0] is None else "this run"
        where = f"; {which} does not say which host it trained on"
    else:
        other = io.hosts_differ(*hosts)
        where = f"; another host: {other}" if other else "; on a host described the same"
    print(f"replaced {target}: its curve differs from the kept one ({why}{where})")
    return False


def _config_of(folder: pathlib.Path) -> dict | None:
    try:
        saved = json.loads((folder / "config.json").read_text())
    except (FileNotFoundError, json.JSONDecodeError):
        return None
    return saved if isinstance(saved, dict) else None


def _aside(target: pathlib.Path) -> pathlib.Path:
    """Moves a kept copy out of the way to `replaced-<n>-<name>` beside it; returns where."""
    n = 1
    while (aside := target.with_name(f"replaced-{n}-{target.name}")).exists():
        n += 1
    target.rename(aside)
    return aside


def keep_run(
    run: pathlib.Path, target: pathlib.Path, *, partial: bool = False, force: bool = False
) -> list[pathlib.Path]:
    """Copies the small files of the run directory `run` to `target` (the kept copy).

    Returns:
        The files written ([] when the kept copy already holds the same curve).

    Raises:
        NotFinished: `run` has not finished and `partial` is not set.
        KeepRefused: the kept copy is another run (other settings: unless `force`, which moves
            it aside) or is finished where `run` is not; nothing is written then.
    """
    run, target = pathlib.Path(run), pathlib.Path(target)
    if not partial and (why := unfinished(run)) is not None:
        raise NotFinished(f"{run}: not finished ({why}; --partial keeps it)")
    kept_config, new_config = _config_of(target), _config_of(run)
    if (target / "metrics.jsonl").exists():
        if unfinished(run) is not None and unfinished(target) is None:
            raise KeepRefused(
                f"{run} is not finished ({unfinished(run)}) and {target} keeps a finished run: "
                "an unfinished run never replaces a finished one"
            )
        why = None
        if kept_config is not None and new_config is not None:
            why = run_difference(kept_config, new_config)
        if why is not None:
            if not force:
                raise KeepRefused(
                    f"{run} is another run than the one kept in {target}: {why} (kept / this "
                    "run); --force keeps it and moves the kept copy beside it"
                )
            print(f"moved the kept copy of other settings ({why}) to {_aside(target)}")
    target.mkdir(parents=True, exist_ok=True)
    same = _same_as_kept(run, target)
    copied = []
    for name in kept_names(run):
        # An unchanged curve keeps its first copy's files; its host.json (which goes with that
        # copy's timings) is not replaced, nor added where there was none.
        if same and ((target / name).exists() or name == io.HOST):
            continue
        if (run / name).exists():
            shutil.copy2(run / name, target / name)
            copied.append(target / name)
        elif name == io.HOST and (target / name).exists():
            (target / name).unlink()  # the replaced copy's host, not this run's
    return copied


def main(config: KeepConfig) -> list[pathlib.Path]:
    root = config.run_root.resolve()
    copied, refused = [], []
    for path in config.paths:
        if not path.exists():
            raise FileNotFoundError(f"{path} does not exist")
        runs = sorted({metrics.parent for metrics in path.rglob("metrics.jsonl")})
        if (path / "metrics.jsonl").exists():
            runs = [path]
        for run in runs:
            try:
                relative = run.resolve().relative_to(root)
            except ValueError:
                raise ValueError(f"{run} is not below --run-root {config.run_root}") from None
            try:
                copied += keep_run(
                    run, config.results / relative, partial=config.partial, force=config.force
                )
            except NotFinished as error:
                print(f"skipped {error}")
            except KeepRefused as error:
                print(f"refused: {error}")
                refused.append(str(error))
    print(f"kept {len(copied)} files under {config.results}")
    if refused:
        raise KeepRefused(f"{len(refused)} run(s) refused, nothing of theirs kept: {refused[0]}")
    return copied


if __name__ == "__main__":
    cli.run(main, KeepConfig)
