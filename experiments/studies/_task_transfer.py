"""What the task-transfer studies share: a source task learnt first, then a similar target task
learnt under four conditions, as cells of a `Study`.

The source is learnt by vanilla HER with a CVAE beside it that learns from the actions that
reached their goal and guides nothing. The target: (a) `scratch`, random initialisation,
vanilla HER; (b) `policy`, starting from the source's best policy (networks and normaliser);
(c) `cvae`, random initialisation, guided by the source's CVAE, which keeps learning on the
target; (d) `both`. Tasks of other sizes are carried through their feature map
(`tasks.common.features`). Further source tasks (`also_from`) add (c′) `cvae_fused`: (c) with
the CVAEs of every source fused into one prior (`agent.cvae.fusion`). Named parts (`seeing`)
add (c″) `cvae_seeing`: (c) with a CVAE that sees only those parts (`agent.cvae.condition_on`),
learnt by a source run of its own, `source_seeing`; `seeing_variants` add further target
conditions on that source's CVAE (other guidance of the same prior), and `source_variants`
further source runs whose seeing CVAE learns otherwise (other data), each evaluated, and kept,
for what its CVAE does alone on the source and on the target.

Minutes compare only between runs on one kind of host: `scratch_here` trains (a) again, as a
condition of its own that (c″) and the `seeing_variants` are compared with (and that is compared
with (a): the same runs, whose ratio of minutes is the hosts' ratio of speed).

Where transfer is lost: every source run evaluates its CVAE alone as a policy on its own task
(`cvae_own.json`) and on the target before anything is trained there (`cvae_target.json`), and
its policy on the target (`actor_target.json`), where its hand-offs are kept. The seeing
conditions evaluate their CVAE alone on the target after training there (`cvae_own.json`), and
`scratch_here` its best policy (`actor_own.json`); their kept copies keep that CVAE and that
policy (`Cell.keeps`) for `experiments.prior_likelihood` (how likely the carried and the trained
CVAE find the actions of a policy learnt on the target from nothing).
"""

import dataclasses

from agents.cvae.config import CVAEConfig
from experiments.config import TrainConfig
from experiments.studies import CVAE, POLICY, Cell, Comparison, Evaluation, Study

DIAGNOSIS_EPISODES = 100

LABELS = (
    ("source", "source"),
    ("scratch", "(a) scratch"),
    ("policy", "(b) source policy"),
    ("cvae", "(c) source CVAE"),
    ("both", "(d) both"),
    ("cvae_fused", "(c') fused CVAEs"),
    ("source_seeing", "source, CVAE seeing named parts"),
    ("cvae_seeing", "(c'') source CVAE seeing named parts"),
    ("scratch_here", "(a) scratch, again beside the variants"),
)


def diagnosis(target_task: str) -> tuple[Evaluation, ...]:
    """A source run's evaluations of where transfer is lost (the module's docstring)."""
    on_target = (("task", target_task),)
    return (
        Evaluation(
            file="cvae_own.json", episodes=DIAGNOSIS_EPISODES, policy="cvae", required=False
        ),
        Evaluation(
            file="cvae_target.json",
            episodes=DIAGNOSIS_EPISODES,
            policy="cvae",
            task_settings=on_target,
            required=False,
        ),
        Evaluation(
            file="actor_target.json",
            episodes=DIAGNOSIS_EPISODES,
            task_settings=on_target,
            required=False,
        ),
    )


def own(policy: str) -> tuple[Evaluation, ...]:
    """A target run's evaluation of its CVAE alone (`policy="cvae"`) or its best policy
    (`"actor"`) on the target."""
    return (Evaluation(file=f"{policy}_own.json", episodes=DIAGNOSIS_EPISODES, policy=policy),)


def task_transfer_study(
    *,
    name: str,
    question: str,
    source: TrainConfig,
    target: TrainConfig,
    guidance: CVAEConfig,
    thresholds: tuple[float, ...],
    shared_source_seed: int | None = None,
    also_from: tuple[TrainConfig, ...] = (),
    seeing: tuple[str, ...] = (),
    seeing_variants: tuple[tuple, ...] = (),
    source_variants: tuple[tuple[str, str, tuple[tuple[str, object], ...]], ...] = (),
    scratch_here: bool = False,
    also_compare: tuple[tuple[str, str], ...] = (),
) -> Study:
    """The source cell(s) and the target's conditions.

    Args:
        source: the source run (its CVAE on, guiding nothing).
        target: the target's run of (a); the others add the policy or the guided CVAE.
        guidance: the CVAE of (c), (d) and (c′) (`enabled` and `init_from` are set here).
        shared_source_seed: one source run of this seed for every seed of the target;
            None: a source run per seed.
        also_from: source runs of further tasks whose CVAEs are fused into (c′).
        seeing: the named parts the CVAE of (c″) and of its source run sees (none: no (c″)).
        seeing_variants: (name, label, `CVAEConfig` changes[, source]) of further conditions
            guided by the CVAE of `source` (default `source_seeing`, or one of
            `source_variants`), each (c″) with those changes, compared with scratch and with
            (c″).
        source_variants: (name, label, `CVAEConfig` changes) of further source runs, each
            `source_seeing` with those changes, their CVAE evaluated alone on the source and
            the target (required) and kept.
        scratch_here: (a) again, for minutes on the host (c″) and its variants train on.
        also_compare: further (condition, baseline) comparisons among the cells above.
    """
    if (seeing_variants or source_variants) and not seeing:
        raise ValueError("seeing and source variants change source_seeing: they need seeing")
    seeds = None if shared_source_seed is None else (shared_source_seed,)
    common = dict(condition="source", seeds=seeds, evaluations=diagnosis(target.task))
    cells = [Cell(name="source", config=source, stratum=source.task, **common)]
    for index, further in enumerate(also_from):
        cells.append(
            Cell(name=f"source_{index + 1}", config=further, stratum=further.task, **common)
        )
    guided = _with_cvae(target, dataclasses.replace(guidance, enabled=True))
    arm = dict(stratum=target.task, needs_seed=shared_source_seed)
    cells += [
        Cell(name="scratch", config=target, condition="scratch", stratum=target.task),
        Cell(name="policy", config=target, policy_from=("source",), condition="policy", **arm),
        Cell(name="cvae", config=guided, cvae_from=("source",), condition="cvae", **arm),
        Cell(
            name="both",
            config=guided,
            policy_from=("source",),
            cvae_from=("source",),
            condition="both",
            **arm,
        ),
    ]
    comparisons = [
        Comparison(condition=c, baseline="scratch") for c in ("policy", "cvae", "both")
    ] + [Comparison(condition="both", baseline="policy")]
    if also_from:
        names = ("source", *(f"source_{i + 1}" for i in range(len(also_from))))
        cells.append(
            Cell(name="cvae_fused", config=guided, cvae_from=names, condition="cvae_fused", **arm)
        )
        comparisons += [
            Comparison(condition="cvae_fused", baseline="scratch"),
            Comparison(condition="cvae_fused", baseline="cvae"),
        ]
    if seeing:

        def sees(config: TrainConfig) -> TrainConfig:
            return _with_cvae(config, dataclasses.replace(config.agent.cvae, condition_on=seeing))

        cells.append(
            Cell(
                name="source_seeing",
                config=sees(source),
                stratum=source.task,
                **{**common, "condition": "source_seeing"},
            )
        )
        cells.append(
            Cell(
                name="cvae_seeing",
                config=sees(guided),
                cvae_from=("source_seeing",),
                condition="cvae_seeing",
                evaluations=own("cvae"),
                keeps=(CVAE,),
                **arm,
            )
        )
        comparisons += [
            Comparison(condition="cvae_seeing", baseline="scratch"),
            Comparison(condition="cvae_seeing", baseline="cvae"),
        ]
    labels = list(LABELS)
    # A source variant's CVAE alone, on the source and the target, is what it is run for.
    required = tuple(
        dataclasses.replace(e, required=True) if e.policy == "cvae" else e
        for e in diagnosis(target.task)
    )
    for variant, label, changes in source_variants:
        cells.append(
            Cell(
                name=variant,
                config=_with_cvae_changes(sees(source), changes),
                stratum=source.task,
                **{**common, "condition": variant, "evaluations": required},
                keeps=(CVAE,),
            )
        )
        comparisons.append(Comparison(condition=variant, baseline="source_seeing"))
        labels.append((variant, label))
    sources = ("source_seeing", *(v[0] for v in source_variants))
    for variant, label, changes, *source_of in seeing_variants:
        carried = source_of[0] if source_of else "source_seeing"
        if carried not in sources:
            raise ValueError(
                f"seeing variant {variant!r}: unknown source {carried!r}; known: "
                f"{', '.join(sources)}"
            )
        cells.append(
            Cell(
                name=variant,
                config=_with_cvae_changes(sees(guided), changes),
                cvae_from=(carried,),
                condition=variant,
                evaluations=own("cvae"),
                keeps=(CVAE,),
                **arm,
            )
        )
        comparisons += [
            Comparison(condition=variant, baseline="scratch"),
            Comparison(condition=variant, baseline="cvae_seeing"),
        ]
        labels.append((variant, label))
    if scratch_here:
        cells.append(
            Cell(
                name="scratch_here",
                config=target,
                condition="scratch_here",
                stratum=target.task,
                evaluations=own("actor"),
                keeps=(POLICY,),
            )
        )
        seeing_conditions = ("cvae_seeing",) * bool(seeing) + tuple(v[0] for v in seeing_variants)
        comparisons += [Comparison(condition="scratch_here", baseline="scratch")] + [
            Comparison(condition=c, baseline="scratch_here") for c in seeing_conditions
        ]
    comparisons += [Comparison(condition=c, baseline=b) for c, b in also_compare]
    return Study(
        name=name,
        question=question,
        cells=tuple(cells),
        thresholds=thresholds,
        comparisons=tuple(comparisons),
        labels=tuple(labels),
    )


def _with_cvae(config: TrainConfig, cvae: CVAEConfig) -> TrainConfig:
    return dataclasses.replace(config, agent=dataclasses.replace(config.agent, cvae=cvae))


def _with_cvae_changes(config: TrainConfig, changes) -> TrainConfig:
    """`config` with its CVAE's settings changed by the (name, value) pairs `changes`."""
    return _with_cvae(config, dataclasses.replace(config.agent.cvae, **dict(changes)))
