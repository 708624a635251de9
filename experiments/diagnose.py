"""Looks inside a saved run: its actor and its CVAE on a HER batch from its own replay.

    python -m experiments.diagnose runs/fetch_push/cvae_kl_transfer_frozen/seed_2

Prints, on `--batch-size` transitions sampled from the run's replay (in `latest.npz`) with the
run's own relabelling: the share of actions at the actor's bounds per dimension (a saturated
tanh passes no gradient back), and, for a run with a CVAE, the moment-matched policy KL to it,
the part of that KL the actor's mean cannot remove (pi~'s fixed std against the CVAE's
spread), and the CVAE's per-dimension spread (median, and the shares of states where it is
below 0.01, samples clipped at a bound, and below pi~'s std). Per action dimension it also
sets the two pulls on the actor's action side by side: the critic's (median |dQ/da|, what the
DPG loss follows) and the KL term's (median alpha * |d KL / d mu|, alpha the run's weight at
the checkpoint; 0 for a passive CVAE), with the actor's and the CVAE's mean actions.
`--checkpoint best.npz` takes the parameters from another checkpoint of the run (the replay
still comes from `latest.npz`).
"""

import dataclasses
import json
import pathlib

import jax
import jax.numpy as jnp
import numpy as np
import tyro

import tasks
from agents.cvae import losses as cvae_losses
from agents.cvae.guidance import kl_weight
from agents.ddpg_her import learning
from agents.ddpg_her.learning import SATURATED
from agents.her import replay as replay_lib
from agents.her import sampling
from agents.learner import policy_params
from experiments import cli, io
from experiments.agent import Agent
from experiments.checkpoints import restore_replay, saved_learner
from experiments.config import env_kwargs, saved_agent_config


@dataclasses.dataclass(frozen=True, kw_only=True)
class DiagnoseConfig:
    """What to look at."""

    path: tyro.conf.Positional[pathlib.Path]
    """A run directory."""
    checkpoint: str = "latest.npz"
    """Checkpoint whose parameters are examined: latest.npz or best.npz."""
    samples: int = 4096
    """Transitions sampled from the replay."""
    seed: int = 0
    """Seed of the sample."""


def _quantiles(values) -> dict:
    values = np.asarray(values, np.float64)
    return {
        "mean": float(values.mean()),
        "median": float(np.median(values)),
        "p90": float(np.percentile(values, 90)),
        "p99": float(np.percentile(values, 99)),
        "max": float(values.max()),
    }


def load(config: DiagnoseConfig):
    """(agent, state of `config.checkpoint`, its payload, a replay sample of `config.samples`
    transitions from `latest.npz`) of a DDPG + HER run."""
    if config.samples < 1:
        raise ValueError(f"samples must be positive, got {config.samples}")
    latest = io.load_checkpoint(
        io.resolve_checkpoint(config.path, io.LATEST),
        required=("config", "state", "replay_episodes", "replay_size", "replay_insert_index"),
    )
    saved_config = latest["config"]
    agent_config = saved_agent_config(saved_config, str(config.path))
    goal_spec = tasks.load(saved_config["task"], **env_kwargs(saved_config)).task.goal_spec
    if saved_learner(saved_config) != "ddpg":
        raise ValueError(f"{config.path}: diagnose looks inside DDPG + HER runs only")
    agent = Agent(agent_config, goal_spec)
    checkpoint = io.resolve_checkpoint(config.path, config.checkpoint)
    payload = latest if checkpoint.name == "latest.npz" else io.load_checkpoint(checkpoint)
    state = agent.learner.init(jax.random.PRNGKey(0))
    state = io.restore_like(state, payload["state"], f"state of {checkpoint}")
    empty = replay_lib.init_replay(
        int(latest["replay_size"]),
        goal_spec.episode_length,
        goal_spec.observation_dim,
        goal_spec.goal_dim,
        goal_spec.action_dim,
    )
    batch = sampling.sample_transitions(
        jax.random.PRNGKey(config.seed),
        restore_replay(empty, latest),
        config.samples,
        agent_config.replay_strategy,
        agent_config.future_p,
        goal_spec.reward_fn,
    )
    return agent, state, dict(payload, checkpoint=str(checkpoint)), batch


def actor_report(agent, state, batch) -> dict:
    """The actor's saturation and mean action, and the critic's pull on it (dQ/da)."""
    params = policy_params(state)
    action = np.asarray(agent.learner.policy(params, batch.observation, batch.goal))
    inputs = agent.learner.preprocess(params, batch.observation, batch.goal)
    _, critic_pull = learning.critic_pull(
        agent.learner.parts, state.critic_params, inputs, jnp.asarray(action)
    )
    return {
        "saturated_fraction": (np.abs(action) > SATURATED * agent.config.max_u)
        .mean(0)
        .round(4)
        .tolist(),
        "actor_mean": action.mean(0).round(4).tolist(),
        "critic_pull_median": np.median(np.abs(np.asarray(critic_pull)), 0).round(5).tolist(),
    }


def cvae_report(agent, state, batch, seed: int) -> dict:
    """The CVAE beside the actor: the policy KL and its floor, the CVAE's spread, and the KL's
    pull on the action (alpha x dKL/da)."""
    params, cvae_config = policy_params(state), agent.config.cvae
    action = agent.learner.policy(params, batch.observation, batch.goal)
    condition = agent.learner.cvae_condition(params, batch.observation, batch.goal)
    samples = agent.learner.cvae.sample(
        params.cvae_params, condition, jax.random.PRNGKey(seed + 1), cvae_config.kl_samples
    )

    def policy_kl(mean):
        return cvae_losses.moment_matched_kl(
            mean, cvae_config.policy_std, samples, min_std=cvae_config.kl_min_std
        )

    kl_pull = np.asarray(jax.grad(lambda mean: jnp.sum(policy_kl(mean)))(jnp.asarray(action)))
    alpha = float(kl_weight(agent.config, state)) if cvae_config.kl_weight > 0 else 0.0
    spread = np.asarray(samples.std(0))
    return {
        "policy_kl": _quantiles(policy_kl(action)),
        "policy_kl_floor": _quantiles(policy_kl(samples.mean(0))),
        "cvae_std_median": np.median(spread, 0).round(4).tolist(),
        # Share of states whose CVAE spread has collapsed (clipped samples at a bound).
        "cvae_std_below_0.01": (spread < 0.01).mean(0).round(3).tolist(),
        # ... and below pi~'s own std (where a `kl_min_std` of policy_std binds).
        "cvae_std_below_policy_std": (spread < cvae_config.policy_std).mean(0).round(3).tolist(),
        "cvae_mean": np.asarray(samples.mean(0)).mean(0).round(4).tolist(),
        "kl_weight": alpha,
        "kl_pull_median": np.median(alpha * np.abs(kl_pull), 0).round(5).tolist(),
    }


def main(config: DiagnoseConfig) -> dict:
    agent, state, payload, batch = load(config)
    report = {
        "checkpoint": payload["checkpoint"],
        "env_steps": int(payload.get("env_steps", -1)),
        "transitions": config.samples,
        **actor_report(agent, state, batch),
    }
    if agent.learner.cvae is not None:
        report.update(cvae_report(agent, state, batch, config.seed))
    print(json.dumps(report, indent=2))
    return report


if __name__ == "__main__":
    cli.run(main, DiagnoseConfig)
