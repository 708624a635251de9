"""Studies as data: one short module per study declares its cells, thresholds and comparisons;
`python -m experiments.study NAME` runs, resumes, keeps and reports any of them.

A study module defines `STUDY`, a `Study`. Its cells are complete run configurations (the same
`TrainConfig` that `experiments.train` takes) with a name and the cells they need: a chain's
earlier settings (`policy_from`: start from the best policy of those cells; `cvae_from`: carry
their CVAE), a transfer's source run. The engine (`experiments.study`) gives every cell its seed,
its run directory (from the cell's name) and the paths of what it needs.
"""

import dataclasses
import importlib
import pkgutil
from typing import Literal

from experiments.config import TrainConfig


@dataclasses.dataclass(frozen=True, kw_only=True)
class Evaluation:
    """An evaluation of a finished cell's best policy, written beside its metrics as `file`.

    Attributes:
        file: the JSON file it writes in the run directory (kept with the run).
        episodes: evaluation episodes.
        task_settings: run settings that replace the cell's own for the evaluation (e.g.
            `{"goal_setting": None}`: the task's standard goal distribution; `{"task": NAME}`:
            another task of the same observation layout).
        policy: "actor" (the best policy) or "cvae" (the run's final CVAE alone as a policy:
            the one a later run carries).
        seed_offset: added to the cell's seed to seed the evaluation's episodes.
        required: a kept cell without the hand-off this evaluation reads (kept before it was
            declared) is trained again; when False it is evaluated where its hand-off is kept
            and left out (a "-" in the report) where not.
    """

    file: str
    episodes: int
    task_settings: tuple[tuple[str, object], ...] = ()
    policy: Literal["actor", "cvae"] = "actor"
    seed_offset: int = 31_337
    required: bool = True


# The hand-offs a kept run may hold: its best policy and its final CVAE.
POLICY, CVAE = "checkpoints/best.npz", "checkpoints/cvae.npz"


@dataclasses.dataclass(frozen=True, kw_only=True)
class Cell:
    """One run of a study, for every seed.

    Attributes:
        name: its folder below the study and task (`scratch/0_far_left`); unique in the study.
        config: the run's whole configuration; the engine sets its seed, run root, experiment
            name, `init_from` and `agent.cvae.init_from`.
        policy_from: cells (same seed) whose best policy, by evaluation success on its own
            setting, this run starts from (`init_from`).
        cvae_from: cells (same seed) whose CVAEs this run carries (`agent.cvae.init_from`;
            several are fused).
        condition: the arm it belongs to (a curve of the report).
        stratum: the setting it is an arm on (a panel of the report; comparisons pair cells of
            one stratum and seed).
        evaluations: evaluations of its best policy once it has finished.
        keeps: hand-offs (`POLICY`, `CVAE`) its kept copy holds though no later cell reads
            them, for the tools that read kept runs (`experiments.prior_likelihood`).
        seeds: the seeds it runs (None: the study's); a source run shared by every seed of
            the cells that need it runs one.
        needs_seed: the seed of the cells it needs (None: its own seed).
        study: the study that trains and keeps this cell, when it is another's (a shared
            baseline): this study reads its kept runs and never trains it.
        external: the run is another tool's (a Stable-Baselines3 arm): the module and
            arguments of `python -m ...` that make it, given `--seed` and `--run-root`; the
            engine runs it with `--external-python` (a Python that has the tool), and `config`
            names only its task.
    """

    name: str
    config: TrainConfig
    policy_from: tuple[str, ...] = ()
    cvae_from: tuple[str, ...] = ()
    condition: str = ""
    stratum: str = ""
    evaluations: tuple[Evaluation, ...] = ()
    keeps: tuple[str, ...] = ()
    seeds: tuple[int, ...] | None = None
    needs_seed: int | None = None
    study: str | None = None
    external: tuple[str, ...] = ()

    def __post_init__(self):
        unknown = set(self.keeps) - {POLICY, CVAE}
        if unknown:
            raise ValueError(f"cell {self.name}: keeps {sorted(unknown)}: not {POLICY} or {CVAE}")

    @property
    def needs(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys((*self.policy_from, *self.cvae_from)))

    def need_seed(self, seed: int) -> int:
        """The seed of the cells that this cell's run of `seed` needs."""
        return seed if self.needs_seed is None else self.needs_seed


@dataclasses.dataclass(frozen=True, kw_only=True)
class Comparison:
    """One comparison a study reports: `condition` against `baseline`, cell by cell paired on
    the same stratum and seed (strata where either has no cell are left out).

    Attributes:
        strata: the strata it covers (empty: every stratum both have).
    """

    condition: str
    baseline: str
    strata: tuple[str, ...] = ()

    @property
    def name(self) -> str:
        return f"{self.condition} vs {self.baseline}"


SECTIONS = ("time", "frontier", "wall_clock", "transfer")


@dataclasses.dataclass(frozen=True, kw_only=True)
class Study:
    """A study: its cells, what it measures and how it is reported.

    Attributes:
        name: the study's name (its module's, its folder under runs/ and the kept results).
        question: one line: what it asks.
        cells: every cell, each after the cells it needs.
        seeds: the seeds it runs by default.
        thresholds: success levels whose steps are reported (the first is the headline).
        comparisons: the comparisons it reports, with intervals.
        labels: condition -> its name in tables and figures.
        sections: further parts of its report: "time" (each condition's minutes to the first
            threshold and seconds per 100k env steps of physics, acting, learner and
            evaluation), "frontier" (a figure: minutes against env steps to the first
            threshold, one point per condition), "wall_clock" (the grid's wall-clock times,
            from `wall_clock.json` of its kept results, written by `experiments.ray_bench`),
            "transfer" (per condition, each later stratum's steps to the first threshold over
            those of its chain's first stratum, paired by seed: the goal-transfer studies').
    """

    name: str
    question: str
    cells: tuple[Cell, ...]
    seeds: tuple[int, ...] = (0, 1, 2)
    thresholds: tuple[float, ...] = (0.5, 0.9)
    comparisons: tuple[Comparison, ...] = ()
    labels: tuple[tuple[str, str], ...] = ()
    sections: tuple[str, ...] = ()

    def __post_init__(self):
        unknown = [name for name in self.sections if name not in SECTIONS]
        if unknown:
            raise ValueError(
                f"study {self.name}: unknown report section {unknown[0]!r}; known: "
                f"{', '.join(SECTIONS)}"
            )
        seen = set()
        for cell in self.cells:
            if cell.name in seen:
                raise ValueError(f"study {self.name}: cell {cell.name} is declared twice")
            missing = [name for name in cell.needs if name not in seen]
            if missing:
                raise ValueError(
                    f"study {self.name}: cell {cell.name} needs {missing[0]}, which is not "
                    "declared before it"
                )
            seen.add(cell.name)
            self._check_carried_cvaes(cell)
        conditions = {cell.condition for cell in self.cells}
        for comparison in self.comparisons:
            for arm in (comparison.condition, comparison.baseline):
                if arm not in conditions:
                    raise ValueError(
                        f"study {self.name}: comparison {comparison.name} names {arm!r}, not "
                        f"one of its conditions {sorted(conditions)}"
                    )

    # The settings that shape a CVAE's networks: a carried CVAE is loaded into the reading
    # run's networks, so a cell and the cells whose CVAE it reads must agree on them.
    CVAE_SHAPE = ("hidden_sizes", "latent_dim", "condition_on")

    def _check_carried_cvaes(self, cell: Cell) -> None:
        """A cell that reads the CVAE of earlier cells has a CVAE of their shape: found when
        the study is declared, not when the source has trained and the cell loads it."""
        if not cell.cvae_from or cell.external:
            return
        mine = cell.config.agent.cvae
        for name in cell.cvae_from:
            source = self.cell(name)
            theirs = source.config.agent.cvae
            if not theirs.enabled:
                raise ValueError(
                    f"study {self.name}: cell {cell.name} reads the CVAE of {name}, which "
                    "trains none (its agent.cvae.enabled is off)"
                )
            for field in self.CVAE_SHAPE:
                if getattr(mine, field) != getattr(theirs, field):
                    raise ValueError(
                        f"study {self.name}: cell {cell.name} reads the CVAE of {name}, whose "
                        f"agent.cvae.{field} is {getattr(theirs, field)!r}, but its own is "
                        f"{getattr(mine, field)!r}: the carried CVAE would not load"
                    )

    def cell(self, name: str) -> Cell:
        for cell in self.cells:
            if cell.name == name:
                return cell
        raise KeyError(f"study {self.name} has no cell {name!r}")

    @property
    def conditions(self) -> tuple[str, ...]:
        """The conditions, in the order of `labels`, then in the cells' order."""
        present = dict.fromkeys(cell.condition for cell in self.cells)
        ordered = [name for name, _ in self.labels if name in present]
        return tuple(dict.fromkeys([*ordered, *present]))

    @property
    def strata(self) -> tuple[str, ...]:
        return tuple(dict.fromkeys(cell.stratum for cell in self.cells))

    def label(self, condition: str) -> str:
        return dict(self.labels).get(condition, condition)


def names() -> tuple[str, ...]:
    """The registered studies: every module of this package that defines `STUDY`."""
    found = []
    for module in pkgutil.iter_modules(__path__):
        if not module.name.startswith("_") and hasattr(_module(module.name), "STUDY"):
            found.append(module.name)
    return tuple(sorted(found))


def _module(name: str):
    return importlib.import_module(f"{__name__}.{name}")


def get(name: str) -> Study:
    """The study called `name`, or the `STUDY` of the Python file `name` (a path ending in
    `.py`: a researcher's own study, outside this package).

    Raises:
        ValueError: no such study (naming the closest and the known ones), or a file that
            does not exist or defines no `STUDY`.
    """
    import difflib

    if name.endswith(".py"):
        return _from_file(name)
    known = names()
    if name not in known:
        close = difflib.get_close_matches(name, known, n=1)
        hint = f"did you mean {close[0]!r}? " if close else ""
        raise ValueError(f"unknown study {name!r}; {hint}known: {', '.join(known)}")
    return _module(name).STUDY


def _from_file(name: str) -> Study:
    import importlib.util
    import pathlib

    path = pathlib.Path(name)
    if not path.is_file():
        raise ValueError(f"no study file {path}")
    spec = importlib.util.spec_from_file_location(f"{__name__}._file_{path.stem}", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    study = getattr(module, "STUDY", None)
    if not isinstance(study, Study):
        raise ValueError(f"study file {path} defines no STUDY (a experiments.studies.Study)")
    return study
