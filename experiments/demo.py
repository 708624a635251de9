"""`make demo` (`python -m experiments.demo`): trains DDPG + HER on fetch_reach from scratch,
then plots and renders it.

Writes runs/fetch_reach/demo/seed_0/ (metrics, checkpoints, success_rate.png and
final_policy.mp4). A few minutes on a 2-core machine.
"""

import json

from experiments import cli
from experiments.config import TrainConfig
from experiments.loop import train


def main() -> dict:
    config = TrainConfig(task="fetch_reach", experiment="demo", epochs=10, overwrite=True)
    summary = train(config)
    print(json.dumps(summary, indent=2))
    return summary


if __name__ == "__main__":
    cli.run(main)
