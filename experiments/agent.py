"""A learner behind jit, and collection: `Agent` jits a learner's pure functions
(`agents.learner.Learner`, DDPG + HER or SAC + HER) once, so that every training cycle is one call
of the jitted `train_cycle` (n_batches x (HER sample + SGD step) + target update); `collect` runs
one episode in every copy of a `BatchedGoalEnv` with its policy."""

import time

import jax
import numpy as np

from agents.config import AgentConfig
from agents.her import replay as replay_lib
from agents.learner import PolicyParams
from agents.registry import make_learner
from agents.types import Episodes
from tasks.batched import BatchedGoalEnv
from tasks.common.goals import GoalSpec


class Agent:
    """The learner's functions behind jit, and a count of how often each was traced."""

    def __init__(self, config: AgentConfig, goal_spec: GoalSpec, learner: str = "ddpg"):
        self.config = config
        self.learner = make_learner(learner, config, goal_spec)
        self.trace_counts = {"train_cycle": 0, "act": 0}

        def train_cycle(state, replay):
            self.trace_counts["train_cycle"] += 1  # runs only while tracing
            return self.learner.train_cycle(state, replay)

        learner = self.learner

        def act(params: PolicyParams, observation, goal, key, explore: bool):
            self.trace_counts["act"] += 1
            if explore:
                return learner.behaviour_action(params, observation, goal, key)
            return learner.evaluation_action(params, observation, goal, key)

        def cvae_act(params: PolicyParams, observation, goal, key, explore: bool = False):
            del explore
            return learner.cvae_action(params, observation, goal, key)

        self.train_cycle = jax.jit(train_cycle)
        self.act = jax.jit(act, static_argnames="explore")
        self.cvae_act = jax.jit(cvae_act, static_argnames="explore")
        # The old replay is never used again: donate its buffers so the write happens in place.
        self.add = jax.jit(replay_lib.add, donate_argnums=0)
        self.update_normalizer = jax.jit(self.learner.update_normalizer)

    def policy_fn(self, params: PolicyParams, cvae: bool = False):
        """A NumPy policy `GoalObservation -> action` for one environment or a batch (the
        actor's, or with `cvae` the CVAE's alone)."""
        act = self.cvae_act if cvae else self.act

        def policy(goal_observation):
            observation = np.asarray(goal_observation.observation, np.float32)
            goal = np.asarray(goal_observation.desired_goal, np.float32)
            single = observation.ndim == 1
            if single:
                observation, goal = observation[None], goal[None]
            action = np.asarray(act(params, observation, goal, jax.random.PRNGKey(0), False))
            return action[0] if single else action

        return policy


def collect(
    env: BatchedGoalEnv,
    agent: Agent,
    params: PolicyParams,
    key,
    explore: bool,
    act=None,
    timings: dict | None = None,
):
    """Runs one episode in every copy of `env`, acting with `act` (default: `agent.act`).

    Args:
        timings: if given, seconds are added to its "physics" (reset and steps of the
            environments) and "acting" (the policy, host-device copies included) entries.

    Returns:
        `(Episodes [num_envs, ...] as NumPy, final-step success [num_envs], key)`.
    """
    clock = time.perf_counter
    physics_seconds, acting_seconds = 0.0, 0.0
    start = clock()
    observation = env.reset()
    physics_seconds += clock() - start
    observations, achieved, actions = [observation.observation], [observation.achieved_goal], []
    desired = observation.desired_goal
    success = np.zeros(env.num_envs, np.float32)
    act = agent.act if act is None else act
    for _ in range(env.goal_spec.episode_length):
        start = clock()
        key, act_key = jax.random.split(key)
        action = np.asarray(
            act(params, observation.observation, observation.desired_goal, act_key, explore)
        )
        middle = clock()
        observation, _, success = env.step(action)
        physics_seconds += clock() - middle
        acting_seconds += middle - start
        observations.append(observation.observation)
        achieved.append(observation.achieved_goal)
        actions.append(action)
    if timings is not None:
        timings["physics"] = timings.get("physics", 0.0) + physics_seconds
        timings["acting"] = timings.get("acting", 0.0) + acting_seconds
    length = env.goal_spec.episode_length
    episodes = Episodes(
        observation=np.stack(observations, axis=1),
        achieved_goal=np.stack(achieved, axis=1),
        desired_goal=np.repeat(desired[:, None], length, axis=1),
        action=np.stack(actions, axis=1).astype(np.float32),
    )
    return episodes, success, key
