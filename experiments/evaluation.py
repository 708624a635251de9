"""A saved policy's success: `evaluate_policy` loads what acting needs from a checkpoint (a run's,
or a kept hand-off holding the policy alone) and runs one batch of evaluation episodes with the
actor, or with the CVAE alone; `evaluate_cvae` acts with a saved CVAE alone (`cvae.npz`, what a
later run carries), on any of the task's goal settings."""

import dataclasses
import pathlib

import jax
import numpy as np

from agents.learner import policy_params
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
) -> tuple[float, tuple[Agent, object]]:
    """Final-step success rate of a saved policy over `episodes` episodes, and the policy.

    `policy="cvae"` acts with the run's CVAE alone (`Agent.cvae_act`) instead of its actor.
    `task_kwargs` replaces the run's own task settings (e.g. the standard goal distribution
    for a policy trained on one goal setting).
    """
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
    state = state._replace(**restored)
    act = agent.cvae_act if policy == "cvae" else agent.act
    _, success, _ = collect(env, agent, policy_params(state), jax.random.PRNGKey(seed), False, act)
    return float(np.mean(success, dtype=np.float64)), (agent, state)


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
    agent_config = _agent_config(saved_config, cvae)
    if not agent_config.cvae.enabled:
        raise ValueError(f"the run of {cvae} has no CVAE")
    # A CVAE from a file: the agent's CVAE conditions on the file's own statistics.
    carried = dataclasses.replace(agent_config.cvae, init_from=(str(cvae),))
    agent_config = dataclasses.replace(agent_config, cvae=carried)
    task = saved_config["task"]
    env, agent = _env_and_agent(
        task, saved_config, agent_config, episodes, seed, num_threads, task_kwargs
    )
    state = load_cvae_into(agent.learner.init(jax.random.PRNGKey(0)), agent, cvae, task)
    params = policy_params(state)
    _, success, _ = collect(env, agent, params, jax.random.PRNGKey(seed), False, agent.cvae_act)
    return float(np.mean(success, dtype=np.float64))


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
