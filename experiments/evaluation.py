"""A saved policy's success: `evaluate_policy` loads what acting needs from a checkpoint (a run's,
or a kept hand-off holding the policy alone) and runs one batch of evaluation episodes with the
actor, or with the CVAE alone; `evaluate_cvae` acts with a saved CVAE alone (`cvae.npz`, what a
later run carries), on any of the task's goal settings; `policy_episodes` gives a saved policy's
episodes, `cvae_log_likelihood` how likely a saved CVAE finds their actions and
`cvae_against_actor` how a run's CVAE acting alone differs from its actor."""

import dataclasses
import pathlib

import jax
import numpy as np

from agents.learner import policy_params
from agents.types import Episodes
from experiments import io
from experiments.agent import Agent, collect
from experiments.checkpoints import saved_learner
from experiments.config import env_kwargs, saved_agent_config
from experiments.transfer import load_cvae_into
from tasks.batched import BatchedGoalEnv


def evaluate_policy(
    task: str,
    checkpoint: pathlib.Path,
    episodes: int,
    seed: int,
    num_threads: int = 0,
    policy: str = "actor",
    task_kwargs: dict | None = None,
    action_scale: float = 1.0,
) -> tuple[float, tuple[Agent, object]]:
    """Final-step success rate of a saved policy over `episodes` episodes, and the policy.

    `policy="cvae"` acts with the run's CVAE alone (`Agent.cvae_act`) instead of its actor.
    `task_kwargs` replaces the run's own task settings (e.g. the standard goal distribution
    for a policy trained on one goal setting). `action_scale` multiplies every action the
    policy takes (clipped to the action bounds): how much a task tolerates a shrunk policy.
    """
    if not (np.isfinite(action_scale) and action_scale > 0):
        raise ValueError(f"action scale must be a positive number, got {action_scale}")
    env, agent, state = _saved_policy(
        task, checkpoint, episodes, seed, num_threads, policy, task_kwargs
    )
    act = agent.cvae_act if policy == "cvae" else agent.act
    if action_scale != 1.0:
        act = _scaled(act, action_scale, agent.config.max_u)
    _, success, _ = collect(env, agent, policy_params(state), jax.random.PRNGKey(seed), False, act)
    return float(np.mean(success, dtype=np.float64)), (agent, state)


def _scaled(act, scale: float, max_u: float):
    """`act` with its actions times `scale`, clipped to [-max_u, max_u]."""

    def scaled(params, observation, goal, key, explore):
        return np.clip(
            scale * np.asarray(act(params, observation, goal, key, explore)), -max_u, max_u
        )

    return scaled


def cvae_against_actor(
    task: str, checkpoint: pathlib.Path, episodes: int, seed: int, num_threads: int = 0
) -> dict:
    """How a saved run's CVAE acting alone differs from its actor, on the states of the actor's
    own evaluation episodes: `shrink`, the least-squares k of `a_cvae = k a_actor` (1: the
    CVAE acts as the actor; below 1: a shrunk copy), the median over action dimensions of the
    two actions' correlation, and their root-mean-square sizes and distance."""
    env, agent, state = _saved_policy(task, checkpoint, episodes, seed, num_threads, "cvae", None)
    params = policy_params(state)
    found, _, _ = collect(env, agent, params, jax.random.PRNGKey(seed), False)
    spec, steps = agent.learner.goal_spec, found.action.shape[1]
    observation = np.asarray(found.observation)[:, :steps].reshape(-1, spec.observation_dim)
    goal = np.asarray(found.desired_goal).reshape(-1, spec.goal_dim)
    actor = np.asarray(found.action, np.float64).reshape(-1, spec.action_dim)
    key = jax.random.PRNGKey(seed)
    cvae = np.asarray(agent.cvae_act(params, observation, goal, key), np.float64)
    correlations = [
        np.corrcoef(cvae[:, j], actor[:, j])[0, 1]
        for j in range(spec.action_dim)
        if actor[:, j].std() > 0 and cvae[:, j].std() > 0
    ]
    return {
        "steps": int(actor.shape[0]),
        "shrink": float(np.sum(cvae * actor) / max(np.sum(actor**2), 1e-12)),
        "correlation_median": float(np.median(correlations)) if correlations else None,
        "rms_actor": float(np.sqrt(np.mean(actor**2))),
        "rms_cvae": float(np.sqrt(np.mean(cvae**2))),
        "rms_difference": float(np.sqrt(np.mean((cvae - actor) ** 2))),
    }


def policy_episodes(
    task: str,
    checkpoint: pathlib.Path,
    episodes: int,
    seed: int,
    task_kwargs: dict | None = None,
    num_threads: int = 0,
) -> Episodes:
    """`episodes` evaluation episodes (no exploration) of the saved policy's actor, as
    `evaluate_policy` runs them."""
    env, agent, state = _saved_policy(
        task, checkpoint, episodes, seed, num_threads, "actor", task_kwargs
    )
    found, _, _ = collect(env, agent, policy_params(state), jax.random.PRNGKey(seed), False)
    return found


def _saved_policy(task, checkpoint, episodes, seed, num_threads, policy, task_kwargs):
    """`(env, agent, state)`: the evaluation environments and the saved policy's state, with
    only what acting reads restored."""
    if policy not in ("actor", "cvae"):
        raise ValueError(f"policy must be 'actor' or 'cvae', got {policy!r}")
    payload = io.load_checkpoint(checkpoint)
    saved_config = payload.get("config", {})
    agent_config = _agent_config(saved_config, checkpoint)
    if policy == "cvae" and not agent_config.cvae.enabled:
        raise ValueError(f"--policy cvae: the run of {checkpoint} has no CVAE")
    env, agent = _env_and_agent(
        task, saved_config, agent_config, episodes, seed, num_threads, task_kwargs
    )
    state = agent.learner.init(jax.random.PRNGKey(0))
    saved = payload["state"]
    if not isinstance(saved, io.SavedTree):
        raise io.CheckpointError(f"checkpoint {checkpoint} holds no training state")
    # Only what acting reads: a kept hand-off holds the policy's fields alone.
    fields = (*agent.learner.policy_fields, *(("cvae_state", "cvae_stats") * (policy == "cvae")))
    restored = {
        field: io.restore_like(
            getattr(state, field), saved.subtree(f".{field}"), f"{field} of {checkpoint}"
        )
        for field in fields
    }
    return env, agent, state._replace(**restored)


def evaluate_cvae(
    saved_config: dict,
    cvae: pathlib.Path,
    episodes: int,
    seed: int,
    task_kwargs: dict | None = None,
    num_threads: int = 0,
) -> float:
    """Final-step success rate over `episodes` episodes of the CVAE saved at `cvae` acting
    alone (the mean of its samples, `Agent.cvae_act`), built as the run of `saved_config`
    built it, on that run's task with `task_kwargs` (default: the run's own settings).

    Raises:
        ValueError: the run has no CVAE, or its settings are not this version's.
    """
    env, agent, params = _saved_cvae(saved_config, cvae, episodes, seed, task_kwargs, num_threads)
    _, success, _ = collect(env, agent, params, jax.random.PRNGKey(seed), False, agent.cvae_act)
    return float(np.mean(success, dtype=np.float64))


def cvae_log_likelihood(
    saved_config: dict, cvae: pathlib.Path, episodes: Episodes, seed: int, samples: int = 64
) -> float:
    """The mean over every step of `episodes` of the IWAE estimate (K = `samples`) of
    log p(a | s, g) under the CVAE saved at `cvae`, built as the run of `saved_config` built
    it: how likely the CVAE finds those actions (a prior that generalises to a goal setting
    finds the actions of a policy trained there about as likely as a CVAE trained there does).

    Raises:
        ValueError: the run has no CVAE, or its settings are not this version's.
    """
    _, agent, params = _saved_cvae(saved_config, cvae, 1, seed, None, 0, iwae_samples=samples)
    spec, steps = agent.learner.goal_spec, episodes.action.shape[1]
    observation = np.asarray(episodes.observation)[:, :steps].reshape(-1, spec.observation_dim)
    goal = np.asarray(episodes.desired_goal).reshape(-1, spec.goal_dim)
    action = np.asarray(episodes.action).reshape(-1, spec.action_dim)
    condition = agent.learner.cvae_condition(params, observation, goal)
    log_p = agent.learner.cvae.log_prob(
        params.cvae_params, condition, action, jax.random.PRNGKey(seed)
    )
    return float(np.mean(np.asarray(log_p), dtype=np.float64))


def _saved_cvae(saved_config, cvae, episodes, seed, task_kwargs, num_threads, **settings):
    """`(env, agent, params)`: evaluation environments and the CVAE saved at `cvae` in a learner
    built as the run of `saved_config` built its own (`settings` over its CVAE settings)."""
    agent_config = _agent_config(saved_config, cvae)
    if not agent_config.cvae.enabled:
        raise ValueError(f"the run of {cvae} has no CVAE")
    # A CVAE from a file: the agent's CVAE conditions on the file's own statistics.
    carried = dataclasses.replace(agent_config.cvae, init_from=(str(cvae),), **settings)
    agent_config = dataclasses.replace(agent_config, cvae=carried)
    task = saved_config["task"]
    env, agent = _env_and_agent(
        task, saved_config, agent_config, episodes, seed, num_threads, task_kwargs
    )
    state = load_cvae_into(agent.learner.init(jax.random.PRNGKey(0)), agent, cvae, task)
    return env, agent, policy_params(state)


def _agent_config(saved_config: dict, what: pathlib.Path):
    """The agent settings of a saved run's config, a bad one a CheckpointError naming `what`."""
    try:
        return saved_agent_config(saved_config, str(what))
    except ValueError as error:
        raise io.CheckpointError(str(error)) from None


def _env_and_agent(task, saved_config, agent_config, episodes, seed, num_threads, task_kwargs):
    """One batch of `episodes` evaluation environments of `task` (the run's own settings, or
    `task_kwargs`) and the run's learner for them."""
    options = env_kwargs(saved_config) if task_kwargs is None else task_kwargs
    env = BatchedGoalEnv(task, episodes, seed=seed, num_threads=num_threads, **options)
    return env, Agent(agent_config, env.goal_spec, saved_learner(saved_config))
