"""Evaluates a saved policy: `python -m experiments.evaluate runs/fetch_reach/default/seed_0`.

Reports the final-step success rate over N episodes and can render a video.
"""

import dataclasses
import json
import pathlib
from typing import Literal

import numpy as np
import tyro

from experiments import (
    cli,  # noqa: E402
    io,
)
from experiments.config import env_kwargs
from experiments.evaluation import cvae_against_actor, evaluate_policy


@dataclasses.dataclass(frozen=True, kw_only=True)
class EvaluateConfig:
    """What to evaluate."""

    path: tyro.conf.Positional[pathlib.Path]
    """A run directory or a checkpoint file."""
    checkpoint: str = "best.npz"
    """Which checkpoint of a run directory: best.npz or latest.npz."""
    episodes: int = 100
    """Number of evaluation episodes."""
    seed: int = 12345
    """Seed of the evaluation episodes."""
    video: pathlib.Path | None = None
    """Also render --video-episodes episodes to this MP4 (and its middle frame to a PNG
    beside it)."""
    video_episodes: int = 2
    """Episodes in the video."""
    policy: Literal["actor", "cvae"] = "actor"
    """Act with the run's actor, or with its CVAE alone (the mean of `agent.cvae.kl_samples`
    actions drawn from p(a | s, g)): how good the prior is as a policy by itself."""
    action_scale: float = 1.0
    """Multiply every action the policy takes by this (clipped to the bounds): how much of a
    shrunk policy the task tolerates (a CVAE whose actions are the actor's times k acts about
    as the actor at `--action-scale k`)."""
    against_actor: bool = False
    """With `--policy cvae`: also compare the CVAE's actions with the actor's on the actor's own
    evaluation states (`shrink`: least-squares k of a_cvae = k a_actor; the median correlation
    over action dimensions)."""


def main(config: EvaluateConfig) -> dict:
    if config.episodes < 1:
        raise ValueError(f"episodes must be positive, got {config.episodes}")
    checkpoint = io.resolve_checkpoint(config.path, config.checkpoint)
    payload = io.load_checkpoint(checkpoint)
    task = payload["config"].get("task") if isinstance(payload["config"], dict) else None
    if not isinstance(task, str):
        raise io.CheckpointError(f"{checkpoint} names no task in its settings")
    if config.against_actor and config.policy != "cvae":
        raise ValueError("--against-actor compares the CVAE with the actor: give --policy cvae")
    success, (agent, state) = evaluate_policy(
        task,
        checkpoint,
        config.episodes,
        config.seed,
        policy=config.policy,
        action_scale=config.action_scale,
    )
    result = {
        "checkpoint": str(checkpoint),
        "task": task,
        "policy": config.policy,
        "episodes": config.episodes,
        "success_rate": success,
    }
    if config.action_scale != 1.0:
        result["action_scale"] = config.action_scale
    if config.against_actor:
        result["against_actor"] = cvae_against_actor(task, checkpoint, config.episodes, config.seed)
    if config.video is not None:
        from agents.learner import policy_params
        from experiments import render

        render_config = render.RenderConfig(
            task=task,
            video=config.video,
            video_episodes=config.video_episodes,
            seed=config.seed,
        )
        policy = agent.policy_fn(policy_params(state), cvae=config.policy == "cvae")
        if config.action_scale != 1.0:
            unscaled, max_u = policy, agent.config.max_u

            def policy(goal_observation):
                return np.clip(config.action_scale * unscaled(goal_observation), -max_u, max_u)

        _, successes = render.record(render_config, policy, env_kwargs(payload["config"]))
        result["video"], result["video_success"] = str(config.video), successes
    print(json.dumps(result, indent=2))
    return result


if __name__ == "__main__":
    cli.run(main, EvaluateConfig)
