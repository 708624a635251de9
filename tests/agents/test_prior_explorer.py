"""The prior as an explorer (`agent.cvae.prior_eps`): the stated share of the behaviour actions
is drawn from the CVAE, counted over a rollout of many steps; with every action drawn from it
the behaviour no longer depends on the actor; and 0 leaves acting exactly as it was."""

import jax
import numpy as np
import pytest

from agents.config import AgentConfig
from agents.cvae.config import CVAEConfig
from agents.learner import policy_params
from agents.registry import make_learner
from tasks.common.goals import GoalSpec, position_goal_fns

REWARD_FN, SUCCESS_FN = position_goal_fns(0.05, "sparse")
SPEC = GoalSpec(6, 3, 4, 50, REWARD_FN, SUCCESS_FN)


def _learner(name: str, prior_eps: float, **settings):
    cvae = CVAEConfig(enabled=True, hidden_sizes=(8,), prior_eps=prior_eps)
    config = AgentConfig(hidden_sizes=(16,), cvae=cvae, **settings)
    learner = make_learner(name, config, SPEC)
    return learner, learner.init(jax.random.PRNGKey(0))


def _observations(rows: int, seed: int):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(rows, 6)).astype(np.float32), rng.normal(size=(rows, 3)).astype(
        np.float32
    )


def test_the_stated_share_of_ddpg_behaviour_actions_comes_from_the_prior():
    # No noise and no random actions: a behaviour action that is not mu(s, g) is the prior's.
    learner, state = _learner("ddpg", 0.3, noise_eps=0.0, random_eps=0.0)
    act = jax.jit(learner.behaviour_action)
    params, key, drawn = policy_params(state), jax.random.PRNGKey(1), []
    for step in range(50):  # a rollout of 50 steps in 64 environments
        key, step_key = jax.random.split(key)
        observation, goal = _observations(64, step)
        behaviour = np.asarray(act(params, observation, goal, step_key))
        mu = np.asarray(learner.evaluation_action(params, observation, goal))
        drawn.append(np.any(np.abs(behaviour - mu) > 1e-6, axis=-1))
    share = np.mean(drawn)  # binomial sd 0.008 over 3,200 actions
    assert share == pytest.approx(0.3, abs=0.03)
    # Off, acting is the policy's alone (and the key is used as it always was).
    plain, _ = _learner("ddpg", 0.0, noise_eps=0.0, random_eps=0.0)
    observation, goal = _observations(64, 0)
    np.testing.assert_array_equal(
        plain.behaviour_action(params, observation, goal, key),
        plain.evaluation_action(params, observation, goal),
    )


@pytest.mark.parametrize("name", ["ddpg", "sac"])
def test_with_every_action_from_the_prior_the_actor_does_not_matter(name):
    learner, state = _learner(name, 1.0)
    other = state._replace(
        actor_params=jax.tree.map(lambda w: w + 0.5, state.actor_params)
    )  # another actor, the same CVAE
    observation, goal = _observations(32, 3)
    key = jax.random.PRNGKey(2)
    a = learner.behaviour_action(policy_params(state), observation, goal, key)
    b = learner.behaviour_action(policy_params(other), observation, goal, key)
    np.testing.assert_array_equal(a, b)
    assert float(np.abs(np.asarray(a)).max()) <= 1.0
    # ... while without the prior the two actors act differently.
    plain, _ = _learner(name, 0.0)
    c = plain.behaviour_action(policy_params(state), observation, goal, key)
    d = plain.behaviour_action(policy_params(other), observation, goal, key)
    assert not np.allclose(c, d)


def test_bad_prior_shares_are_one_clear_error():
    with pytest.raises(ValueError, match=r"prior_eps must be in \[0, 1\]"):
        CVAEConfig(enabled=True, prior_eps=1.5).validate()
    with pytest.raises(ValueError, match="needs --agent.cvae.enabled"):
        CVAEConfig(prior_eps=0.2).validate()
