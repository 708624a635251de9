"""The reach goal-transfer chain with the dense reward (minus the distance to the goal): does
the accumulating CVAE (c) help there, learning from the success filter or from every action
weighted by its return (`all_weighted`, an IWAE objective), the data a dense reward offers?"""

import dataclasses

from experiments.studies._goal_transfer import Variant, goal_transfer_study
from experiments.studies.goal_transfer_fetch_reach import SCHEDULE, SETTINGS
from experiments.studies.goal_transfer_fetch_reach import STUDY as SPARSE

STUDY = goal_transfer_study(
    name="goal_transfer_fetch_reach_dense",
    task="fetch_reach",
    settings=SETTINGS,
    # The sparse chain's schedule and guidance, so that the two chains compare.
    schedule=dataclasses.replace(SCHEDULE, reward_type="dense"),
    thresholds=SPARSE.thresholds,
    seeds=(0, 1, 2),  # `--seeds 3 4` adds the sparse chain's other two
    conditions=("scratch", "best_earlier", "cvae"),
    variants=(
        Variant(
            name="cvae_weighted",
            label="(c) accumulating CVAE, return-weighted",
            changes=(("data", "all_weighted"), ("objective", "iwae")),
        ),
    ),
    question="reach's five goal settings one after another with the dense reward: does an "
    "accumulating CVAE, from the success filter or return-weighted, make the next setting "
    "faster to learn?",
)
