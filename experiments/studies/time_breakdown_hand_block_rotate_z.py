"""Where an epoch's time goes on the hand, for three recipes: two epochs of 10 cycles each, one
seed, the time breakdown in seconds per 100k env steps (a measurement of cost, not of
learning: the report makes no comparison of success)."""

import dataclasses

from experiments import presets
from experiments.config import TrainConfig
from experiments.studies import Cell
from experiments.studies._arms import arms_study

PROBE = TrainConfig(task="hand_block_rotate_z", epochs=2, video=None)


def probe(preset: str, **agent) -> TrainConfig:
    """Two epochs of 10 cycles of the recipe `preset` (its agent settings changed by `agent`)."""
    config = dataclasses.replace(presets.apply(PROBE, preset), cycles_per_epoch=10)
    return dataclasses.replace(config, agent=dataclasses.replace(config.agent, **agent))


STUDY = arms_study(
    name="time_breakdown_hand_block_rotate_z",
    question="hand_block_rotate_z: how much of an epoch is physics, acting and learning, for "
    "the published recipe, the fast one and the fast one with 80 SGD steps a cycle?",
    arms=(
        Cell(name="published", config=probe("published")),
        Cell(name="fast", config=probe("fast")),
        Cell(name="h128s80", config=probe("fast", n_batches=80)),
    ),
    seeds=(0,),
    sections=("time",),
)
