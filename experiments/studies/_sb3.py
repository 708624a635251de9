"""The Stable-Baselines3 arms of the learner comparisons (`experiments.baselines.sb3_her`, run
with a Python that has stable-baselines3 and sb3-contrib: `--external-python`)."""

from experiments.config import TrainConfig
from experiments.studies import Cell


def sb3_reach(algorithm: str) -> Cell:
    """SB3's `algorithm` + HER on fetch_reach with the RL Zoo's settings: 10,000 steps,
    evaluated every 1,000 on 10 episodes."""
    return Cell(
        name=f"sb3_{algorithm}",
        config=TrainConfig(task="fetch_reach"),
        condition=f"sb3_{algorithm}",
        external=(
            "experiments.baselines.sb3_her",
            *("--algorithm", algorithm, "--task", "fetch_reach", "--steps", "10000"),
            *("--eval-every", "1000", "--eval-episodes", "10"),
        ),
    )
