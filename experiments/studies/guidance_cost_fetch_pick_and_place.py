"""Guidance at a fraction of its cost on pick-and-place: the goal-transfer study's (c) on its
first setting (a fresh CVAE guiding the learner on the far-left quarter, nothing carried), with
the CVAE trained and the KL estimated on a quarter of each batch (256 of 1,024 rows), the CVAE as
narrow as the agent (128 x 2), the KL's moment estimate from 4 samples instead of 8, the CVAE
trained on every second SGD step, and its 256 rows the actions the data filter keeps of all
1,024 (`train_rows kept`; on push a CVAE on a random quarter of the rows saw a quarter of the
kept actions and the KL's gain was lost, `guidance_cost_fetch_push`): 1.3 x a vanilla
SGD step, against 5.3 x for the step (c) takes (`docs/throughput.md`, `python -m
experiments.learner_throughput --agent.hidden-sizes 128 128 128 --batch-sizes 1024 --variants
vanilla kl kl_quarter_narrow_4_every_2_kept --agent.cvae.kl-min-std 0.2`). Does the cheap step
keep the steps (c) saves over scratch there? (c) and scratch are the goal-transfer study's kept
cells."""

import dataclasses

from experiments.studies import Cell
from experiments.studies._arms import arms_study
from experiments.studies.goal_transfer_fetch_pick_and_place import CHEAP
from experiments.studies.goal_transfer_fetch_pick_and_place import STUDY as GOAL


def _cheap(cell: Cell) -> Cell:
    agent = cell.config.agent
    cvae = dataclasses.replace(agent.cvae, **dict(CHEAP))
    return Cell(
        name=cell.name.replace(cell.condition, "cvae_cheap", 1),
        config=dataclasses.replace(cell.config, agent=dataclasses.replace(agent, cvae=cvae)),
        condition="cvae_cheap",
        stratum=cell.stratum,
    )


def _shared(name: str) -> Cell:
    """The goal-transfer study's kept cell `name`, read and never trained here."""
    return dataclasses.replace(GOAL.cell(name), study=GOAL.name, evaluations=())


STUDY = arms_study(
    name="guidance_cost_fetch_pick_and_place",
    question="fetch_pick_and_place, far-left quarter: does the guided step at 1.3 x a "
    "vanilla one (the KL on a quarter of the rows, a 128 x 2 CVAE trained every second step on "
    "the batch's kept actions, 4 KL samples) keep the steps the full one saves?",
    arms=(
        _cheap(GOAL.cell("cvae/0_far_left")),
        _shared("cvae/0_far_left"),
        _shared("scratch/0_far_left"),
    ),
    comparisons=(
        ("cvae_cheap", "scratch"),
        ("cvae_cheap", "cvae"),
        ("cvae", "scratch"),
    ),
    sections=("time",),
)
