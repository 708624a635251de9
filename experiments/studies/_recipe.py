"""Recipe sweeps: minutes against env steps to a success target, one cell per recipe.

A point is a base recipe (a preset of `experiments.presets`) changed by the tokens of its
name, joined by "-": `b<N>` batch size, `s<N>` SGD steps per cycle, `e<N>` episodes per cycle,
`h<W>` hidden width (three layers), `v<N>` evaluation episodes, `t<N>` threads of the
environments; `published` (or a preset's name) alone is that preset. Only schedule and sizes
change; the algorithm's arithmetic stays as published.

Every run stops at its first evaluation that reaches the target (or at its minutes or env
steps), and is evaluated every `eval_every_steps` env steps whatever its episodes per cycle,
so that every point's steps to the target are measured at the same resolution. The engine runs
the seeds interleaved (every point's seed 0, then seed 1, ...), so the load of the machine falls
on every point alike; the report adds each point's time breakdown and the frontier figure.
"""

import dataclasses
import re

import tasks
from experiments import presets
from experiments.config import TrainConfig
from experiments.studies import Cell, Comparison, Study

TOKENS = {
    "b": "batch_size",
    "s": "n_batches",
    "e": "num_envs",
    "h": "hidden_sizes",
    "v": "eval_episodes",
    "t": "num_threads",
}


def parse_point(name: str, base: presets.Recipe) -> tuple[presets.Recipe, int]:
    """(recipe, environment threads; 0 = all CPUs) of a point's name.

    Raises:
        ValueError: an unknown or malformed token.
    """
    values, threads = dataclasses.asdict(base), 0
    if name in ("published", "base") or name in presets.PRESETS:
        return presets.get(name) if name in presets.PRESETS else base, 0
    for token in name.split("-"):
        match = re.fullmatch(r"([a-z])(\d+)", token)
        if not match or match.group(1) not in TOKENS:
            known = ", ".join(f"{k}<N> ({v})" for k, v in TOKENS.items())
            raise ValueError(f"bad token {token!r} in point {name!r}; known: {known}")
        field, number = TOKENS[match.group(1)], int(match.group(2))
        if number < 1:
            raise ValueError(f"{token!r} in point {name!r}: the number must be positive")
        if field == "hidden_sizes":
            values[field] = (number,) * len(base.hidden_sizes)
        elif field == "num_threads":
            threads = number
        else:
            values[field] = number
    return presets.Recipe(**values), threads


def point_config(
    task: str,
    point: str,
    *,
    target: float,
    max_minutes: float,
    max_env_steps: int,
    eval_every_steps: int,
    base: str = "published",
) -> TrainConfig:
    """The run of one point: the recipe, evaluated every `eval_every_steps` (whole cycles),
    stopping at `target`, `max_minutes` or `max_env_steps`."""
    recipe, threads = parse_point(point, presets.get(base))
    cycles = max(1, round(eval_every_steps / (recipe.num_envs * tasks.episode_length(task))))
    return TrainConfig(
        task=task,
        epochs=10_000,
        num_threads=threads,
        stop_at_success=target,
        max_minutes=max_minutes,
        max_env_steps=max_env_steps,
        video=None,
        **{**presets.train_settings(recipe), "cycles_per_epoch": cycles},
    ).validate()


def recipe_study(
    *,
    name: str,
    task: str,
    points: tuple[str, ...],
    target: float,
    max_minutes: float,
    max_env_steps: int = 3_000_000,
    eval_every_steps: int = 47_500,
    base: str = "published",
    seeds: tuple[int, ...] = (0, 1, 2),
    point_seeds: tuple[tuple[str, tuple[int, ...]], ...] = (),
) -> Study:
    """A sweep of `points` on `task`, each against the base (when the base is a point), in
    steps and minutes to `target`; `point_seeds` gives a point fewer seeds than the study's."""
    fewer = dict(point_seeds)
    cells = tuple(
        Cell(
            name=point,
            config=point_config(
                task,
                point,
                target=target,
                max_minutes=max_minutes,
                max_env_steps=max_env_steps,
                eval_every_steps=eval_every_steps,
                base=base,
            ),
            condition=point,
            stratum=task,
            seeds=fewer.get(point),
        )
        for point in points
    )
    reference = base if base in points else None
    comparisons = tuple(
        Comparison(condition=point, baseline=reference)
        for point in points
        if reference is not None and point != reference
    )
    return Study(
        name=name,
        question=f"{task}: which recipe reaches {target} success in the fewest minutes, and at "
        "how many env steps?",
        cells=cells,
        seeds=seeds,
        thresholds=(target,),
        comparisons=comparisons,
        sections=("time", "frontier"),
    )
