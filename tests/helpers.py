"""The tiny training run the end-to-end tests share: fetch_reach, 2 cycles of 2 episodes per
epoch, 16-unit networks, batch 32 (seconds per epoch once compiled)."""

import dataclasses
import pathlib

from agents.ddpg_her.config import DDPGConfig
from experiments.config import TrainConfig

TINY_AGENT = DDPGConfig(hidden_sizes=(16, 16), batch_size=32, n_batches=2, buffer_size=2000)


def tiny_config(run_root: pathlib.Path, **overrides) -> TrainConfig:
    """A tiny fetch_reach run under `run_root` (3 epochs, no video), with `overrides`."""
    config = TrainConfig(
        task="fetch_reach",
        seed=0,
        run_root=run_root,
        epochs=3,
        cycles_per_epoch=2,
        num_envs=2,
        eval_episodes=2,
        video=False,
        agent=TINY_AGENT,
    )
    return dataclasses.replace(config, **overrides)
