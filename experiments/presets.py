"""Training recipes: named schedules and sizes, `--preset NAME` on train and the study modules.

A recipe fixes what issue "a training recipe for this 2-core machine" lets change (schedule,
sizes), never the algorithm's arithmetic (target clipping, HER `future` with k = 4, the
normaliser, action L2, Polyak 0.95 stay as published):

- `published`: the 19-worker-equivalent schedule the studies have used (38 episodes and 40 SGD
  steps of batch 1024 per cycle, 256 x 3 networks, 50 evaluation episodes after each epoch of
  the task's published number of cycles);
- `fast`: the fastest point of the measured frontier on fetch_push (study `recipe_fetch_push`,
  3 seeds, docs/results/recipe_fetch_push.md): the published schedule with 128 x 3 networks, 0.9
  in 6.3 [4.6, 6.7] minutes against the published recipe's 8.8 [8.0, 10.2] in the same
  sessions (1.4 x; the goal of 2 x is not met), at 1.33M [1.04M, 1.47M] steps instead of 998k;
  on fetch_pick_and_place, to 0.8: 11.4 [10.9, 11.8] minutes against 14.0 [8.7, 19.3] (1.2 x,
  2 of 3 seeds), at 2.04M [2.04M, 2.52M] steps instead of 1.71M.
- `fast_hand`: `fast` with 80 SGD steps per cycle instead of 40, for the Shadow Hand, whose
  physics is 60-75 % of an epoch, so SGD steps are cheap beside it (study
  `recipe_hand_block_rotate_z`, point `h128-s80`, 3 seeds: 0.5 evaluation success in 2.28M
  [2.19M, 2.47M] steps and 33.4 [30.5, 33.8] minutes, 3 of 3 seeds; the published recipe was
  not run beside it).

`apply(config, name)` sets a recipe's values on a `TrainConfig` (the sizes go to `agent`) or a
study config (fields of the same names); `experiments.cli.run` applies `--preset NAME` before it
parses the other flags, so explicit flags override the preset.
"""

import dataclasses
from typing import Annotated

import tyro


@dataclasses.dataclass(frozen=True, kw_only=True)
class Recipe:
    """The schedule and sizes of a run (None: the task's own)."""

    num_envs: int
    """Episodes collected per cycle."""
    batch_size: int
    """Transitions per SGD step."""
    n_batches: int
    """SGD steps per cycle."""
    hidden_sizes: tuple[int, ...]
    """Hidden widths of the actor and the critic."""
    eval_episodes: int
    """Evaluation episodes per epoch."""
    cycles_per_epoch: int | None
    """Cycles between evaluations (None: the published 50, 10 for fetch_reach)."""

    def short(self) -> str:
        """e.g. "38 episodes, 40 x batch 1024, 256x256x256" (the schedule, one cell)."""
        width = "x".join(str(w) for w in self.hidden_sizes)
        text = f"{self.num_envs} episodes, {self.n_batches} x batch {self.batch_size}, {width}"
        return text + f", {self.eval_episodes} eval episodes"

    def describe(self) -> str:
        cycles = (
            "the published cycles per epoch"
            if self.cycles_per_epoch is None
            else f"{self.cycles_per_epoch} cycles per epoch"
        )
        width = "x".join(str(w) for w in self.hidden_sizes)
        return (
            f"{self.num_envs} episodes and {self.n_batches} SGD steps of batch {self.batch_size}"
            f" per cycle, {width} networks, {self.eval_episodes} evaluation episodes after"
            f" {cycles}"
        )


PRESETS: dict[str, Recipe] = {
    "published": Recipe(
        num_envs=38,
        batch_size=1024,
        n_batches=40,
        hidden_sizes=(256, 256, 256),
        eval_episodes=50,
        cycles_per_epoch=None,
    ),
}
PRESETS["fast"] = dataclasses.replace(PRESETS["published"], hidden_sizes=(128, 128, 128))
PRESETS["fast_hand"] = dataclasses.replace(PRESETS["fast"], n_batches=80)
NAMES = tuple(PRESETS)
AGENT_FIELDS = ("batch_size", "n_batches", "hidden_sizes")


def help_text() -> str:
    """What each preset sets (the `--preset` help line)."""
    parts = "; ".join(f"{name}: {recipe.describe()}" for name, recipe in PRESETS.items())
    return f"A named recipe ({parts}); explicit flags override it. None: the settings as given."


# The `preset` field of TrainConfig and the study configs, its help generated from PRESETS.
PresetName = Annotated[str | None, tyro.conf.arg(help=help_text())]


def get(name: str) -> Recipe:
    """The recipe called `name`.

    Raises:
        ValueError: an unknown name, listing the known ones.
    """
    if name not in PRESETS:
        raise ValueError(f"unknown preset {name!r}; known: {', '.join(PRESETS)}")
    return PRESETS[name]


def apply(config, name: str):
    """`config` (a TrainConfig or a study config) with the recipe `name`'s values, and its
    `preset` field set to `name`. A setting the config has not (a study without a width
    option) is left to the config; the sizes of a TrainConfig go to its `agent`."""
    recipe = get(name)
    fields = {field.name for field in dataclasses.fields(config)}
    values = dataclasses.asdict(recipe)
    agent_values = {}
    if "agent" in fields:
        agent_values = {key: values.pop(key) for key in AGENT_FIELDS}
    top = {key: value for key, value in values.items() if key in fields}
    if "preset" in fields:
        top["preset"] = name
    if agent_values:
        top["agent"] = dataclasses.replace(config.agent, **agent_values)
    return dataclasses.replace(config, **top)


def train_settings(source, **agent_settings) -> dict:
    """The TrainConfig settings of a recipe held by `source` (a Recipe, or a study config
    with fields of the same names): episodes, evaluation, cycles, and the agent's sizes with
    `agent_settings` (its CVAE, ...)."""
    from agents.config import AgentConfig

    return dict(
        num_envs=source.num_envs,
        eval_episodes=source.eval_episodes,
        cycles_per_epoch=source.cycles_per_epoch,
        agent=AgentConfig(
            batch_size=source.batch_size,
            n_batches=source.n_batches,
            hidden_sizes=tuple(source.hidden_sizes),
            **agent_settings,
        ),
    )


def preset_in(argv: list[str]) -> str | None:
    """The value of `--preset NAME` or `--preset=NAME` in `argv` (the last one), or None."""
    name = None
    for index, arg in enumerate(argv):
        if arg == "--preset" and index + 1 < len(argv):
            name = argv[index + 1]
        elif arg.startswith("--preset="):
            name = arg.split("=", 1)[1]
    return None if name in (None, "None") else name
