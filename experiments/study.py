"""Runs, resumes, keeps and reports any study of `experiments/studies/`:

    python -m experiments.study --list
    python -m experiments.study goal_transfer_fetch_reach --plan
    python -m experiments.study goal_transfer_fetch_reach [--seeds 0 1 2] [--ray]
    python -m experiments.study goal_transfer_fetch_reach --report-only
    python -m experiments.study my_study.py --plan      # your own file that defines STUDY

Every cell of a study is one `experiments.train` run per seed, in
`runs/<study>/<task>/<cell>/seed_<n>/`. As a cell finishes, the study keeps it under
`experiments/results/<study>/<task>/<cell>/seed_<n>/`: its metrics, config, host and evaluation
records (`experiments.keep.keep_run`, which refuses a run of other settings than the kept one),
and the small hand-off files that later cells read, as the project's own checkpoints: the best
policy (`checkpoints/best.npz`, its policy's networks and normaliser only) for a cell that
others start from or that is evaluated, the CVAE (`checkpoints/cvae.npz`) for one whose CVAE is
carried, listed with their SHA-256 in `handoff.json`. A cell that needs an earlier one reads
the kept hand-off, so a fresh clone with an empty `runs/` continues a study; a kept cell without
the hand-off a later cell needs (kept before that cell was declared) keeps it from its finished
run when `runs/` still holds that run with the kept curve, and is trained again otherwise (its
kept curve then checks the retrained one). A hand-off that `handoff.json` lists but that is
missing or damaged is an error naming it; nothing kept is overwritten.
"""

import dataclasses
import hashlib
import json
import pathlib
import time

import tyro

from experiments import cli, grid, io, keep
from experiments.studies import CVAE, POLICY, Cell, Evaluation, Study

RUNS, RESULTS = pathlib.Path("runs"), pathlib.Path("experiments/results")
HANDOFF = keep.HANDOFF


class HandoffError(io.CheckpointError):
    """A kept hand-off listed in handoff.json is missing or damaged."""


@dataclasses.dataclass(frozen=True)
class Where:
    """Where a study's runs train and where they are kept."""

    run_root: pathlib.Path = RUNS
    results: pathlib.Path = RESULTS

    def run_dir(self, study: Study, cell: Cell, seed: int) -> pathlib.Path:
        owner = cell.study or study.name
        return self.run_root / owner / cell.config.task / cell.name / f"seed_{seed}"

    def kept_dir(self, study: Study, cell: Cell, seed: int) -> pathlib.Path:
        owner = cell.study or study.name
        return self.results / owner / cell.config.task / cell.name / f"seed_{seed}"


def handed_on(study: Study) -> dict[str, set[str]]:
    """cell name -> its hand-offs that later cells read (its best policy, its CVAE), and those
    it keeps for the tools that read kept runs."""
    out: dict[str, set[str]] = {cell.name: set(cell.keeps) for cell in study.cells}
    for cell in study.cells:
        for name in cell.policy_from:
            out[name].add(POLICY)
        for name in cell.cvae_from:
            out[name].add(CVAE)
    return out


def handoffs(study: Study) -> dict[str, tuple[str, ...]]:
    """cell name -> the hand-off files its kept copy may hold (`POLICY`, `CVAE`): those later
    cells read, and those its evaluations read (to evaluate a kept copy)."""
    out = handed_on(study)
    for cell in study.cells:
        for evaluation in cell.evaluations:
            out[cell.name].add(reads(evaluation))
    return {name: tuple(sorted(files)) for name, files in out.items()}


def reads(evaluation: Evaluation) -> str:
    """The hand-off an evaluation reads: the best policy, or the CVAE alone."""
    return CVAE if evaluation.policy == "cvae" else POLICY


def _sha256(path: pathlib.Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def handoff_present(kept: pathlib.Path, files: tuple[str, ...]) -> bool:
    """Whether the kept copy `kept` holds the hand-off `files`, checked against handoff.json.

    Returns:
        False when it has no handoff.json (a cell kept before the study kept hand-offs) or one
        that does not list them.

    Raises:
        HandoffError: a listed file is missing or its SHA-256 differs (damaged), named.
    """
    if not files:
        return True
    try:
        listed = json.loads((kept / HANDOFF).read_text())
    except FileNotFoundError:
        return False
    except json.JSONDecodeError as error:
        raise HandoffError(f"{kept / HANDOFF} is damaged: {error}") from None
    if not isinstance(listed, dict) or not set(files) <= set(listed):
        return False
    for name in files:
        path = kept / name
        if not path.exists():
            raise HandoffError(
                f"kept hand-off {path} is missing ({kept / HANDOFF} lists it); restore it from "
                "git (git checkout -- PATH) or delete the cell's kept folder to train it again"
            )
        if _sha256(path) != listed[name]:
            raise HandoffError(
                f"kept hand-off {path} is damaged (its SHA-256 differs from {kept / HANDOFF}); "
                "restore it from git (git checkout -- PATH) or delete the cell's kept folder "
                "to train it again"
            )
    return True


def _finished(folder: pathlib.Path) -> bool:
    return (folder / "metrics.jsonl").exists() and keep.unfinished(folder) is None


@dataclasses.dataclass(frozen=True)
class Step:
    """What a study does for one cell and seed: "train" (train or resume, then keep),
    "evaluate" (a kept cell's missing evaluation, from its kept policy), "keep" (a kept cell
    that lacks a hand-off a later cell needs, kept again from its finished run in `runs/`,
    then its missing evaluations), "kept", or "borrowed" (another study's cell, not kept yet:
    that study trains it)."""

    cell: Cell
    seed: int
    action: str
    why: str = ""
    evaluations: tuple[str, ...] = ()
    """With "evaluate" or "keep": the evaluation files to make."""
    handoffs: tuple[str, ...] = ()
    """With "keep": the hand-offs its kept copy lacks."""

    @property
    def key(self) -> str:
        return key(self.cell.name, self.seed)


def key(name: str, seed: int) -> str:
    return f"{name}/seed_{seed}"


def needed(step_cell: Cell, seed: int) -> list[str]:
    """The keys of the (cell, seed) steps that a cell's run of `seed` needs."""
    return [key(name, step_cell.need_seed(seed)) for name in step_cell.needs]


def pairs(
    study: Study, seeds: tuple[int, ...], only: tuple[str, ...] | None = None
) -> list[tuple[Cell, int]]:
    """The (cell, seed) runs of `seeds` (of the cells `only`, when given: a cell's name, or the
    part of it before a `/`, as a goal-transfer condition's whole chain), and the runs they
    need (a chain's earlier cells, a shared source run of another seed), seed by seed (every
    cell's seed 0, then seed 1, ...: the arms of a study are interleaved, so the machine's load
    falls on each alike), each after the runs it needs.

    Raises:
        ValueError: `only` names a cell the study has not.
    """

    def chosen(cell: Cell, name: str) -> bool:
        return cell.name == name or cell.name.startswith(f"{name}/")

    for name in only or ():
        if not any(chosen(cell, name) for cell in study.cells):
            known = ", ".join(cell.name for cell in study.cells)
            raise ValueError(f"study {study.name} has no cell {name!r}; its cells: {known}")
    wanted = {
        key(cell.name, seed)
        for cell in study.cells
        for seed in seeds
        if (cell.seeds is None or seed in cell.seeds)
        and (only is None or any(chosen(cell, name) for name in only))
    }
    for cell in reversed(study.cells):  # the runs they need, transitively
        for seed in {int(k.rsplit("_", 1)[1]) for k in wanted if k.startswith(f"{cell.name}/")}:
            wanted.update(needed(cell, seed))
    every = sorted({int(k.rsplit("_", 1)[1]) for k in wanted})
    ordered: list[tuple[Cell, int]] = []
    placed: set[str] = set()

    def place(cell: Cell, seed: int) -> None:
        if key(cell.name, seed) in placed:
            return
        for name in cell.needs:  # declared before it, so this ends
            place(study.cell(name), cell.need_seed(seed))
        placed.add(key(cell.name, seed))
        ordered.append((cell, seed))

    for seed in every:
        for cell in study.cells:
            if key(cell.name, seed) in wanted:
                place(cell, seed)
    return ordered


def plan(
    study: Study, seeds: tuple[int, ...], where: Where, only: tuple[str, ...] | None = None
) -> list[Step]:
    """Each cell's step for each seed, in the order they can run.

    A cell is kept when its kept copy is finished, with its evaluations, and holds the
    hand-offs that a cell still to run needs; a kept cell that lacks such a hand-off is
    trained again.

    Raises:
        HandoffError: a kept hand-off that handoff.json lists is missing or damaged.
        StudyChanged: a kept run is another run than its cell declares.
    """
    files, read_later = handoffs(study), handed_on(study)
    runs = pairs(study, seeds, only)
    dependents: dict[str, list[str]] = {key(cell.name, seed): [] for cell, seed in runs}
    for cell, seed in runs:
        for name in needed(cell, seed):
            dependents[name].append(key(cell.name, seed))
    action: dict[str, Step] = {}
    for cell, seed in reversed(runs):  # a run's dependents come after it
        kept = where.kept_dir(study, cell, seed)
        absent = [e for e in cell.evaluations if not (kept / e.file).exists()]
        waited_on = any(action[k].action == "train" for k in dependents[key(cell.name, seed)])
        needs_files = tuple(
            f
            for f in files[cell.name]
            if (waited_on and f in read_later[cell.name])
            or f in cell.keeps
            or any(e.required and reads(e) == f for e in absent)
        )
        missing = [e.file for e in absent if e.required or handoff_present(kept, (reads(e),))]
        if (kept / "config.json").exists() and not cell.external:
            check_kept(study, cell, seed, kept)
        if cell.external and not _finished(kept):
            step = Step(cell, seed, "external", "another tool's run: --external-python trains it")
        elif cell.study is not None:  # another study's cell: read, never trained here
            step = Step(cell, seed, "kept" if _finished(kept) else "borrowed", cell.study)
        elif not _finished(kept):
            step = Step(cell, seed, "train")
        elif not handoff_present(kept, needs_files):
            if _has_handoffs(where.run_dir(study, cell, seed), kept, needs_files):
                why = "its hand-offs again, from its finished run here"
                # A required evaluation's hand-off is among `needs_files`.
                evaluations = tuple(
                    e.file
                    for e in absent
                    if reads(e) in needs_files or handoff_present(kept, (reads(e),))
                )
                step = Step(cell, seed, "keep", why, evaluations, needs_files)
            else:
                step = Step(cell, seed, "train", "again: its kept copy lacks a hand-off")
        elif missing:
            step = Step(cell, seed, "evaluate", ", ".join(missing), tuple(missing))
        else:
            step = Step(cell, seed, "kept")
        action[key(cell.name, seed)] = step
    return [action[key(cell.name, seed)] for cell, seed in runs]


def _has_handoffs(run: pathlib.Path, kept: pathlib.Path, files: tuple[str, ...]) -> bool:
    """Whether the finished run `run` holds `files` and is the run kept in `kept` (the same
    settings and curve): its hand-offs can be kept again without training it again."""
    from experiments.config import run_difference

    if not _finished(run) or not all((run / f).exists() for f in files):
        return False
    try:
        same = run_difference(_config_of(kept), _config_of(run)) is None
        return same and keep.differs(io.read_metrics(kept), io.read_metrics(run)) is None
    except (OSError, ValueError):
        return False


class StudyChanged(ValueError):
    """A kept cell's settings are not the study's for it: the study file changed since."""


def check_kept(study: Study, cell: Cell, seed: int, kept: pathlib.Path) -> None:
    """Raises StudyChanged when the kept run at `kept` is another run than the cell declares."""
    from experiments.config import run_difference, to_dict

    declared = to_dict(dataclasses.replace(cell.config, seed=seed))
    why = run_difference(_config_of(kept), declared)
    if why is not None:
        raise StudyChanged(
            f"study {study.name}: the kept {kept} is another run than cell {cell.name} declares "
            f"({why}: kept / declared); rename the cell or move the kept folder away"
        )


def _config_of(folder: pathlib.Path) -> dict:
    return json.loads((folder / "config.json").read_text())


def _best_success(folder: pathlib.Path) -> float:
    return max(r.get("eval/success_rate", -1.0) for r in io.read_metrics(folder))


def source(study: Study, name: str, seed: int, where: Where, file: str) -> pathlib.Path:
    """The folder a later cell reads cell `name`'s hand-off `file` from: its kept copy when that
    holds it (so a run reads the same files on a fresh clone), else its finished run."""
    cell = study.cell(name)
    kept = where.kept_dir(study, cell, seed)
    if _finished(kept) and handoff_present(kept, (file,)):
        return kept
    run = where.run_dir(study, cell, seed)
    if _finished(run) and (run / file).exists():
        return run
    raise HandoffError(f"cell {name} seed {seed} has no {file} kept in {kept} nor in {run}")


def cell_config(study: Study, cell: Cell, seed: int, where: Where):
    """The cell's run config for `seed`, with the paths of what it starts from."""
    config = dataclasses.replace(
        cell.config, seed=seed, run_root=where.run_root / study.name, experiment=cell.name
    )
    need = cell.need_seed(seed)
    if cell.policy_from:
        folders = [source(study, name, need, where, POLICY) for name in cell.policy_from]
        best, value = None, -2.0
        for folder in folders:  # the best by evaluation success on its own setting; ties: later
            if (success := _best_success(folder)) >= value:
                best, value = folder, success
        config = dataclasses.replace(config, init_from=best)
    if cell.cvae_from:
        paths = tuple(str(source(study, n, need, where, CVAE)) for n in cell.cvae_from)
        cvae = dataclasses.replace(config.agent.cvae, init_from=paths)
        config = dataclasses.replace(config, agent=dataclasses.replace(config.agent, cvae=cvae))
    return config


def evaluate(cell_seed: int, evaluation: Evaluation, folder: pathlib.Path, out: pathlib.Path):
    """Writes `evaluation` of the best policy in `folder` (a run or its kept copy) to `out`."""
    from experiments.config import env_kwargs
    from experiments.evaluation import evaluate_cvae, evaluate_policy

    saved = _config_of(folder)
    settings = {**saved, **dict(evaluation.task_settings)}
    options = env_kwargs(settings)
    seed = cell_seed + evaluation.seed_offset
    if (why := _other_layout(saved, settings)) is not None:
        print(f"{out / evaluation.file}: not made: {why}")
        record = {"episodes": evaluation.episodes, "success_rate": None, "not_made": why}
        io.write_text_atomic(out / evaluation.file, json.dumps(record) + "\n")
        return
    if evaluation.policy == "cvae":  # built as the run built it, acting on `settings`' task
        success = evaluate_cvae(
            {**saved, "task": settings["task"]}, folder / CVAE, evaluation.episodes, seed, options
        )
    else:
        success, _ = evaluate_policy(
            settings["task"], folder / POLICY, evaluation.episodes, seed, task_kwargs=options
        )
    record = {"episodes": evaluation.episodes, "success_rate": success}
    io.write_text_atomic(out / evaluation.file, json.dumps(record) + "\n")


def _other_layout(saved: dict, settings: dict) -> str | None:
    """Why a run's networks cannot act on the evaluation's task (None: they can)."""
    if settings["task"] == saved["task"]:
        return None
    import tasks
    from experiments.config import env_kwargs
    from tasks.common.features import feature_map

    source, target = (
        tasks.load(c["task"], **env_kwargs(c)).task.goal_spec for c in (saved, settings)
    )
    try:  # the networks carry over unchanged only through an identity map
        same = feature_map(source, target, saved["task"], settings["task"]).identity
    except ValueError:
        same = False
    if same and source.action_dim == target.action_dim:
        return None
    return f"{saved['task']} and {settings['task']} have other observation or goal parts"


def keep_cell(
    run: pathlib.Path, kept: pathlib.Path, files: tuple[str, ...], add: bool = False
) -> None:
    """Keeps a finished run and its hand-off `files` (the best policy trimmed to what
    `--init-from` and acting read; the CVAE as the run saved it), compressed, and listed with
    their SHA-256 in handoff.json. `add`: the kept copy is of this run already, and the
    hand-offs it holds intact stay as they are (only the others are written)."""
    from agents import checkpoint

    keep.keep_run(run, kept)
    listed = {}
    if add and (kept / HANDOFF).exists():
        listed = json.loads((kept / HANDOFF).read_text())
        handoff_present(kept, tuple(listed))  # raises, naming it, if one is damaged
    for name in files:
        if name in listed:
            continue
        (kept / name).parent.mkdir(parents=True, exist_ok=True)
        if name == POLICY:
            payload = io.load_checkpoint(run / name)
            state = payload["state"]
            fields = _kept_fields(payload["config"])
            pairs = [
                (p, leaf)
                for p, leaf in zip(state.paths, state.leaves)
                if any(p == f".{f}" or p.startswith((f".{f}.", f".{f}[")) for f in fields)
            ]
            trimmed = checkpoint.SavedTree(tuple(p for p, _ in pairs), tuple(v for _, v in pairs))
            small = {k: payload[k] for k in ("config", "epoch", "env_steps", "eval_success")}
            checkpoint.save(kept / name, {**small, "state": trimmed}, kind="run", compress=True)
        else:  # the same arrays and manifest, deflated: a third smaller
            payload = checkpoint.load(run / name)
            kind = payload.pop("kind")
            checkpoint.save(kept / name, payload, kind=kind, compress=True)
        listed[name] = _sha256(kept / name)
    if listed:
        io.write_text_atomic(kept / HANDOFF, json.dumps(listed, indent=2) + "\n")


def _kept_fields(saved_config: dict) -> tuple[str, ...]:
    """The state fields a policy hand-off keeps: what `--init-from` copies and acting reads."""
    from agents.ddpg_her.learning import POLICY_FIELDS as DDPG
    from agents.sac_her.learning import POLICY_FIELDS as SAC

    return SAC if saved_config.get("learner") == "sac" else DDPG


def run_step(study: Study, step: Step, where: Where, threads: int | None, *_results) -> str:
    """One job of the grid: trains (or resumes) and keeps a cell, or evaluates a kept one."""
    cell, seed = step.cell, step.seed
    kept = where.kept_dir(study, cell, seed)
    if step.action == "keep":
        files = tuple(sorted({*handed_on(study)[cell.name], *step.handoffs}))
        keep_cell(where.run_dir(study, cell, seed), kept, files, add=True)
    if step.action in ("evaluate", "keep"):
        for evaluation in cell.evaluations:
            if evaluation.file in step.evaluations:
                evaluate(seed, evaluation, kept, kept)
        return str(kept)
    config = cell_config(study, cell, seed, where)
    if threads is not None:
        config = dataclasses.replace(config, num_threads=threads)
    run = config.run_dir
    grid.train_run(config)
    for evaluation in cell.evaluations:
        if not (run / evaluation.file).exists():
            evaluate(seed, evaluation, run, run)
    # Its evaluations are made: it keeps only what later cells read.
    keep_cell(run, kept, tuple(sorted(handed_on(study)[cell.name])))
    return str(kept)


def run_external(step: Step, where: Where, study: Study, python: str, *_results) -> str:
    """Makes an external cell's run with `python -m ...` (another tool) and keeps it."""
    import subprocess

    run_root = where.run_root / study.name
    command = [python, "-m", *step.cell.external, "--seed", str(step.seed)]
    subprocess.run([*command, "--run-root", str(run_root)], check=True)
    run = where.run_dir(study, step.cell, step.seed)
    keep.keep_run(run, where.kept_dir(study, step.cell, step.seed))
    return str(run)


def run(
    study: Study,
    seeds: tuple[int, ...],
    where: Where,
    options: grid.RayOptions,
    external_python: str | None = None,
    only: tuple[str, ...] | None = None,
) -> dict:
    """Runs every step that is not kept (of the cells `only` and those they need, when given),
    each after the steps of the cells it needs; external cells only with `external_python`."""
    import functools

    steps = plan(study, seeds, where, only)
    if external_python is None:
        skipped = [step for step in steps if step.action == "external"]
        for step in skipped:
            print(f"skipped {step.key}: {step.why} (python -m experiments.study --help)")
        steps = [step for step in steps if step.action != "external"]
    borrowed = [step for step in steps if step.action == "borrowed"]
    if borrowed:
        owner = borrowed[0].why
        raise ValueError(
            f"study {study.name} reads {borrowed[0].key} of study {owner}, which is not kept "
            f"yet: run python -m experiments.study {owner} first"
        )
    todo = {step.key for step in steps if step.action != "kept"}
    threads = options.cpus_per_run if options.ray_enabled else None
    jobs = []
    for step in steps:
        if step.key not in todo:
            continue
        after = tuple(k for k in needed(step.cell, step.seed) if k in todo)
        if step.action == "external":
            job = functools.partial(run_external, step, where, study, external_python)
        else:
            job = functools.partial(run_step, study, step, where, threads)
        short = step.action in ("evaluate", "keep")
        jobs.append(grid.Job(step.key, job, after, short=short))
    return grid.run_jobs(jobs, options)


def plan_text(study: Study, steps: list[Step]) -> str:
    lines = [f"{study.name}: {study.question}"]
    waiting = 0
    train = {s.key for s in steps if s.action == "train"}
    for step in steps:
        if step.action == "kept":
            continue
        if step.action == "borrowed":
            waiting += 1
            lines.append(f"  wait   {step.key} (kept by study {step.why}: run it first)")
            continue
        if step.action == "external":
            waiting += 1
            lines.append(f"  wait   {step.key} ({step.why})")
            continue
        blocked = [k for k in needed(step.cell, step.seed) if k in train]
        if step.action == "train" and blocked:
            waiting += 1
            lines.append(f"  wait   {step.key} (after {', '.join(blocked)})")
        else:
            why = f" ({step.why})" if step.why else ""
            lines.append(f"  {step.action:<6} {step.key}{why}")
    kept = sum(step.action in ("kept", "evaluate", "keep") for step in steps)
    to_train = len(steps) - kept - waiting
    lines.append(f"to train: {to_train}, kept: {kept}, waiting: {waiting}")
    return "\n".join(lines)


@dataclasses.dataclass(frozen=True, kw_only=True)
class StudyConfig(grid.RayOptions):
    """Which study and what to do with it."""

    name: tyro.conf.Positional[str | None] = None
    """The study (`--list` names them), or a Python file that defines `STUDY` (your own)."""
    list: bool = False
    """Print one line per study (its name, then what it asks) and exit."""
    seeds: tuple[int, ...] | None = None
    """Seeds (default: the study's own)."""
    cells: tuple[str, ...] | None = None
    """Only these cells (and the cells they need): a cell's name, or its part before a `/` (a
    goal-transfer condition's whole chain, as `cvae`); default: every cell."""
    plan: bool = False
    """Print what would train, what is kept and what waits for what; train nothing."""
    report_only: bool = False
    """Train nothing: rebuild the study's report from its kept files."""
    prune_handoffs: bool = False
    """Train nothing: remove the kept hand-offs that no cell left to run reads (a finished
    chain's checkpoints; of `--cells` only, when given), then rebuild the report."""
    run_root: pathlib.Path = RUNS
    """Where the runs train (`<run-root>/<study>/...`)."""
    results: pathlib.Path = RESULTS
    """Where finished cells are kept (`<results>/<study>/...`)."""
    docs: pathlib.Path = pathlib.Path("docs/results")
    """Where the report is written (`<docs>/<study>.md`)."""
    external_python: str | None = None
    """A Python with the other tool installed (Stable-Baselines3 and sb3-contrib) that makes the
    study's external cells; without it they are skipped."""


def main(config: StudyConfig) -> str:
    from experiments import studies, study_report

    if config.list:
        text = "\n".join(f"{name}: {studies.get(name).question}" for name in studies.names())
        print(text)
        return text
    if config.name is None:
        raise ValueError("name a study (python -m experiments.study --list names them)")
    study = studies.get(config.name)
    seeds = study.seeds if config.seeds is None else tuple(config.seeds)
    where = Where(config.run_root, config.results)
    if config.plan:
        text = plan_text(study, plan(study, seeds, where, config.cells))
        print(text)
        return text
    if config.prune_handoffs:
        from experiments.study_prune import prune, prune_text

        print(prune_text(study, prune(study, seeds, where, config.cells)))
    elif not config.report_only:
        start = time.perf_counter()
        run(study, seeds, where, config, config.external_python, config.cells)
        print(f"{study.name}: every cell kept ({time.perf_counter() - start:.0f} s)")
    return study_report.write(study, where, config.docs)


if __name__ == "__main__":
    cli.run(main, StudyConfig)
