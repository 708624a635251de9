"""The tiny training run the end-to-end tests share: fetch_reach, 2 cycles of 2 episodes per
epoch, 16-unit networks, batch 32 (seconds per epoch once compiled)."""

import dataclasses
import pathlib

from agents.config import AgentConfig
from experiments.config import TrainConfig

TINY_AGENT = AgentConfig(hidden_sizes=(16, 16), batch_size=32, n_batches=2, buffer_size=2000)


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
        video=None,
        agent=TINY_AGENT,
    )
    return dataclasses.replace(config, **overrides)


def train_flags(config: TrainConfig) -> list[str]:
    """The `python -m experiments.train` flags of a tiny run's config."""
    return [
        f"--task={config.task}",
        f"--seed={config.seed}",
        f"--run-root={config.run_root}",
        f"--epochs={config.epochs}",
        f"--cycles-per-epoch={config.cycles_per_epoch}",
        f"--num-envs={config.num_envs}",
        f"--num-threads={config.num_threads}",
        f"--eval-episodes={config.eval_episodes}",
        "--video",
        "None",
        "--agent.hidden-sizes",
        *[str(size) for size in config.agent.hidden_sizes],
        f"--agent.batch-size={config.agent.batch_size}",
        f"--agent.n-batches={config.agent.n_batches}",
        f"--agent.buffer-size={config.agent.buffer_size}",
    ]
