"""SAC + HER against DDPG + HER on reach, the published schedule (10 epochs of 10 cycles), and
Stable-Baselines3's SAC + HER beside them."""

from experiments.config import TrainConfig
from experiments.studies import Cell
from experiments.studies._arms import arms_study
from experiments.studies._sb3 import sb3_reach

STUDY = arms_study(
    name="learners_fetch_reach",
    question="fetch_reach: does SAC + HER learn faster than DDPG + HER?",
    arms=(
        Cell(
            name="learner_ddpg",
            config=TrainConfig(task="fetch_reach", epochs=10, video=None),
            condition="ddpg",
        ),
        Cell(
            name="learner_sac",
            config=TrainConfig(task="fetch_reach", epochs=10, learner="sac", video=None),
            condition="sac",
        ),
        sb3_reach("sac"),
    ),
    comparisons=(("sac", "ddpg"), ("sac", "sb3_sac")),
    thresholds=(0.9, 1.0),
)
