"""The fast recipe on reach (38 episodes a cycle, batch 1024, 128 x 3 networks, one cycle an
epoch) against the published one and Stable-Baselines3's TQC + HER: who reaches 0.9 sooner?"""

from agents.config import AgentConfig
from experiments.config import TrainConfig
from experiments.studies import Cell
from experiments.studies._arms import arms_study
from experiments.studies._sb3 import sb3_reach

FAST = TrainConfig(
    task="fetch_reach",
    epochs=8,
    cycles_per_epoch=1,
    num_envs=38,
    eval_episodes=50,
    video=None,
    agent=AgentConfig(hidden_sizes=(128, 128, 128), batch_size=1024),
)

STUDY = arms_study(
    name="reach_fast",
    question="fetch_reach: does the fast recipe reach 0.9 sooner than the published one and "
    "than SB3's TQC + HER?",
    arms=(
        Cell(name="reach_fast", config=FAST),
        Cell(name="reach_default", config=TrainConfig(task="fetch_reach", epochs=10, video=None)),
        sb3_reach("tqc"),
    ),
    comparisons=(
        ("reach_default", "sb3_tqc"),
        ("reach_fast", "reach_default"),
        ("reach_fast", "sb3_tqc"),
    ),
    thresholds=(0.9, 1.0),
)
