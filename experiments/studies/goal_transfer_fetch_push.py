"""The goal-transfer grid of pick-and-place on push: the same schedule and conditions."""

from experiments.studies._goal_transfer import goal_transfer_study
from experiments.studies.goal_transfer_fetch_pick_and_place import SCHEDULE

STUDY = goal_transfer_study(
    name="goal_transfer_fetch_push",
    task="fetch_push",
    settings=("far_left", "far_right", "near_left", "near_right", "centre"),
    schedule=SCHEDULE,
    thresholds=(0.5, 0.9),
    question="push's five goal settings one after another, with pick-and-place's budget: does "
    "the earlier policy, an accumulating CVAE, or both make the next setting faster to learn?",
)
