"""Trains a learner: `python -m experiments.train --task fetch_push --seed 0 ...`.

Every setting is a flag (`--help` lists them with their help lines); the run is written to
`runs/<task>/<experiment>/seed_<n>/` (config.json, metrics.jsonl, checkpoints/, plot, video).
"""

import json

from experiments import cli
from experiments.config import TrainConfig
from experiments.loop import train


def main(config: TrainConfig) -> dict:
    summary = train(config)
    print(json.dumps(summary, indent=2))
    return summary


if __name__ == "__main__":
    cli.run(main, TrainConfig)
