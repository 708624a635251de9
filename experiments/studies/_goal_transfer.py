"""What the goal-transfer studies share: a task's goal settings learnt one after another, under
five conditions, as cells of a `Study`.

For setting k: (a) `scratch`, random initialisation, vanilla HER; (b) `best_earlier`, starts
from the best policy (by evaluation success on its own setting) of every earlier run of its
chain; (c) `cvae`, random initialisation guided by one CVAE that was trained on every earlier
setting's data and keeps learning (carried from the chain's previous run, never frozen);
(d) `both`, (b) and (c); (e) `no_her`, DDPG without HER. Setting 0 of (b) is (a)'s run and
setting 0 of (d) is (c)'s. The last run of each chain is also evaluated on the task's standard
goal distribution. A study may add further guided conditions (`Variant`s); those of
`relative_variants` are (c') `cvae_relative`: (c) with a CVAE that sees only named parts
(`agent.cvae.condition_on`: goal-relative features and no absolute positions), so that what it
learnt in one setting meets the same inputs in the next; (c'') that CVAE also acting a share of
the behaviour steps; and (d'), (d''): each of those from the best earlier policy, as (d) is
(their chains start with a setting-0 run of their own, or, with `share_first_setting`, from
that of (c') and (c''): with nothing earlier, it is the same run).

Minutes compare only between runs on one kind of host. Where a study's variants train on other
hosts than its kept (a) did, `scratch_here` retrains (a) at the settings it names, as a condition
of its own that every variant is compared with (and that is compared with (a): the same runs,
whose ratio of minutes is the hosts' ratio of speed).

Where transfer is lost: every run of (c) and (d) evaluates its CVAE alone as a policy on its own
setting (`cvae_own.json`) and on the next one, before anything is trained there
(`cvae_next.json`), and every run of (a) and (b) its policy on the next setting
(`actor_next.json`): whether the prior acts well on goals it has not seen, beside what the
carried policy does there.
"""

import dataclasses

from agents.config import AgentConfig
from agents.cvae.config import CVAEConfig
from experiments.config import TrainConfig
from experiments.studies import Cell, Comparison, Evaluation, Study

CONDITIONS = ("scratch", "best_earlier", "cvae", "both", "no_her")
LABELS = (
    ("scratch", "(a) scratch"),
    ("best_earlier", "(b) best earlier policy"),
    ("cvae", "(c) accumulating CVAE"),
    ("both", "(d) both"),
    ("no_her", "(e) no HER"),
    ("scratch_here", "(a) scratch, again beside the variants"),
)
STANDARD_EVAL = "standard_eval.json"
DIAGNOSIS_EPISODES = 100
COMPARISONS = (
    *(Comparison(condition=c, baseline="scratch") for c in CONDITIONS[1:]),
    Comparison(condition="both", baseline="best_earlier"),
)


@dataclasses.dataclass(frozen=True, kw_only=True)
class Variant:
    """A further guided condition: (c), or (d) with `policy`, whose CVAE settings differ by
    `changes`. It keeps its own chain from setting 0 on (its CVAE is carried from its own
    earlier run, a (d) variant's policy from its own earlier runs) and is compared with (a),
    with the condition it varies, and with each of `compared_with`."""

    name: str
    label: str
    changes: tuple[tuple[str, object], ...]
    """`CVAEConfig` fields and their values, over the study's `guidance`."""
    policy: bool = False
    """Also start from the best earlier policy, as (d) does."""
    compared_with: tuple[str, ...] = ()
    first_setting_of: str = ""
    """The (c) variant whose setting-0 run this chain starts from, as (d) starts from (c)'s:
    one that differs from this one only by the earlier policy (`policy`) or by settings that
    act on a carried CVAE alone (`CVAEConfig.CARRIED_ONLY`); with nothing earlier at setting
    0, the two runs would be the same run. Empty: a setting-0 run of its own."""

    @property
    def varies(self) -> str:
        return "both" if self.policy else "cvae"


def relative_variants(
    parts: tuple[str, ...],
    prior_eps: float = 0.3,
    also: tuple[tuple[str, object], ...] = (),
    also_label: str = "",
    share_first_setting: bool = False,
) -> tuple[Variant, ...]:
    """(c') `cvae_relative`, the accumulating CVAE seeing only `parts` (goal-relative ones, no
    absolute position); (c'') `cvae_explore`, that CVAE also acting a `prior_eps` share of the
    behaviour steps so that the replay holds its successes; (d') `both_relative` and (d'')
    `both_explore`, each of those from the best earlier policy, compared with (b). `also`:
    further `CVAEConfig` changes every one of them makes (a cheaper guided step), named in
    their labels by `also_label`. `share_first_setting`: (d') and (d'') start from the
    setting-0 runs of (c') and (c'') (`Variant.first_setting_of`) instead of their own."""
    relative = (("condition_on", parts), *also)
    tail = f", {also_label}" if also_label else ""
    guided = (
        Variant(
            name="cvae_relative",
            label=f"(c') accumulating CVAE, goal-relative{tail}",
            changes=relative,
        ),
        Variant(
            name="cvae_explore",
            label=f"(c'') goal-relative CVAE, also an explorer{tail}",
            changes=(*relative, ("prior_eps", prior_eps)),
            compared_with=("cvae_relative",),
        ),
    )
    labels = (
        f"(d') best earlier policy + goal-relative CVAE{tail}",
        f"(d'') best earlier policy + goal-relative explorer CVAE{tail}",
    )
    return guided + tuple(
        _from_policy(variant, label, share_first_setting) for variant, label in zip(guided, labels)
    )


def _from_policy(variant: Variant, label: str, share_first_setting: bool) -> Variant:
    """The (d) variant of the (c) variant `variant`: its CVAE from the best earlier policy,
    compared with (b) and with the (d) variants of what `variant` is compared with."""
    return dataclasses.replace(
        variant,
        name=_both(variant.name),
        label=label,
        policy=True,
        compared_with=("best_earlier", *map(_both, variant.compared_with)),
        first_setting_of=variant.name if share_first_setting else "",
    )


def _same_first_run(variant: Variant, of: Variant | None) -> bool:
    """Whether `variant`'s setting-0 run is `of`'s: at setting 0 nothing is carried, so the
    earlier policy and the settings that act on a carried CVAE only change nothing."""
    if of is None or of.policy:
        return False
    mine, theirs = dict(variant.changes), dict(of.changes)
    differ = {k for k in mine.keys() | theirs.keys() if mine.get(k) != theirs.get(k)}
    return differ <= set(CVAEConfig.CARRIED_ONLY) and (variant.policy or bool(differ))


def _both(name: str) -> str:
    return name.replace("cvae", "both", 1)


@dataclasses.dataclass(frozen=True, kw_only=True)
class Schedule:
    """The shared schedule of every run of a goal-transfer study."""

    epochs: int
    cycles_per_epoch: int
    num_envs: int
    eval_episodes: int
    agent: AgentConfig
    """The learner's settings of (a); the other conditions change HER or the CVAE only."""
    guidance: CVAEConfig
    """The CVAE of the guided conditions (its `enabled` and `init_from` are set per cell)."""
    reward_type: str = "sparse"


def diagnosis(
    condition: str, guided: bool, index: int, settings: tuple[str, ...]
) -> tuple[Evaluation, ...]:
    """The evaluations of where transfer is lost (the module's docstring) for `condition`'s run
    of setting `index`; `guided`: the condition has a CVAE."""
    last = len(settings) - 1
    upcoming = (("goal_setting", settings[index + 1]),) if index < last else None
    found = []
    if guided:
        found.append(
            Evaluation(
                file="cvae_own.json", episodes=DIAGNOSIS_EPISODES, policy="cvae", required=False
            )
        )
        if upcoming:
            found.append(
                Evaluation(
                    file="cvae_next.json",
                    episodes=DIAGNOSIS_EPISODES,
                    policy="cvae",
                    task_settings=upcoming,
                    required=False,
                )
            )
    elif condition in ("scratch", "best_earlier") and upcoming:
        found.append(
            Evaluation(
                file="actor_next.json",
                episodes=DIAGNOSIS_EPISODES,
                task_settings=upcoming,
                required=False,
            )
        )
    return tuple(found)


def comparisons(
    conditions: tuple[str, ...], variants: tuple[Variant, ...], scratch_here: bool = False
) -> tuple:
    """The standard comparisons among `conditions`, then each variant's with (a), with (a)
    retrained beside it (`scratch_here`), with the condition it varies and with its
    `compared_with`."""
    standard = tuple(c for c in COMPARISONS if {c.condition, c.baseline} <= set(conditions))
    here = ("scratch_here",) if scratch_here else ()
    return (
        standard
        + tuple(Comparison(condition=c, baseline="scratch") for c in here)
        + tuple(
            Comparison(condition=v.name, baseline=baseline)
            for v in variants
            for baseline in ("scratch", *here, v.varies, *v.compared_with)
        )
    )


def goal_transfer_study(
    *,
    name: str,
    task: str,
    settings: tuple[str, ...],
    schedule: Schedule,
    thresholds: tuple[float, ...],
    question: str,
    conditions: tuple[str, ...] = CONDITIONS,
    variants: tuple[Variant, ...] = (),
    scratch_here: tuple[int, ...] = (),
    seeds: tuple[int, ...] = (0, 1, 2),
) -> Study:
    """The cells of every condition's chain over `settings`, in the order they can run, and of
    every variant's; then (a) again at the settings of the indices `scratch_here` (the
    module's docstring)."""
    by_name = {v.name: v for v in variants}
    for variant in variants:
        if variant.name in conditions or variant.varies not in conditions:
            raise ValueError(f"variant {variant.name!r}: a new name over a condition of the study")
        if variant.first_setting_of and not _same_first_run(
            variant, by_name.get(variant.first_setting_of)
        ):
            raise ValueError(
                f"variant {variant.name!r} starts from the setting-0 run of "
                f"{variant.first_setting_of!r}, which must be a variant of the study without "
                "the earlier policy and with the same changes but those that need a carried "
                f"CVAE ({', '.join(CVAEConfig.CARRIED_ONLY)}); and this one must differ from it "
                "by the earlier policy or by those"
            )
    first_of = {"best_earlier": "scratch", "both": "cvae"}
    first_of |= {v.name: v.first_setting_of for v in variants if v.first_setting_of}
    conditions = (*conditions, *(v.name for v in variants))
    base = TrainConfig(
        task=task,
        epochs=schedule.epochs,
        cycles_per_epoch=schedule.cycles_per_epoch,
        num_envs=schedule.num_envs,
        eval_episodes=schedule.eval_episodes,
        reward_type=schedule.reward_type,
        video=None,
        agent=schedule.agent,
    )
    guided = dataclasses.replace(schedule.guidance, enabled=True, init_from=())
    seeing = {"cvae": guided, "both": guided}
    seeing |= {v.name: dataclasses.replace(guided, **dict(v.changes)) for v in variants}
    with_policy = {"best_earlier", "both", *(v.name for v in variants if v.policy)}

    def cell_name(condition: str, index: int) -> str:
        if index == 0:  # nothing earlier: (b) is (a)'s run and (d) is (c)'s
            condition = first_of.get(condition, condition)
        return f"{condition}/{index}_{settings[index]}"

    cells: dict[str, Cell] = {}
    last = len(settings) - 1
    standard = Evaluation(
        file=STANDARD_EVAL,
        episodes=5 * schedule.eval_episodes,
        task_settings=(("goal_setting", None),),
    )

    for index, setting in enumerate(settings):
        for condition in conditions:
            name_k = cell_name(condition, index)
            earlier = [cell_name(condition, k) for k in range(index)]
            agent = schedule.agent
            if condition in seeing:
                agent = dataclasses.replace(agent, cvae=seeing[condition])
            if condition == "no_her":
                agent = dataclasses.replace(agent, replay_strategy="none")
            cell = Cell(
                name=name_k,
                config=dataclasses.replace(base, goal_setting=setting, agent=agent),
                policy_from=tuple(earlier) if condition in with_policy else (),
                cvae_from=tuple(earlier[-1:]) if condition in seeing else (),
                condition=condition,
                stratum=f"{index}_{setting}",
                evaluations=((standard,) if index == last else ())
                + diagnosis(condition, condition in seeing, index, settings),
            )
            if name_k in cells:  # setting 0 of (b) or a (d): the same run, now in two chains
                evaluations = tuple(dict.fromkeys((*cells[name_k].evaluations, *cell.evaluations)))
                cell = dataclasses.replace(cells[name_k], evaluations=evaluations)
            cells[name_k] = cell
    for index in scratch_here:
        scratch = cells[cell_name("scratch", index)]
        name_k = f"scratch_here/{index}_{settings[index]}"
        cells[name_k] = dataclasses.replace(
            scratch, name=name_k, condition="scratch_here", evaluations=()
        )
    return Study(
        name=name,
        question=question,
        cells=tuple(cells.values()),
        seeds=seeds,
        thresholds=thresholds,
        comparisons=comparisons(conditions, variants, bool(scratch_here)),
        labels=LABELS + tuple((v.name, v.label) for v in variants),
        sections=("transfer",),
    )
