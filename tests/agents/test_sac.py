"""SAC + HER pieces: its losses by hand, the entropy temperature, the KL in the actor's loss,
the Q-filter, and every part jitted and not (the KL estimators alone: test_cvae_losses.py)."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents.config import AgentConfig
from agents.her import replay as replay_lib
from agents.her.preprocessing import cvae_condition, preprocess
from agents.learner import policy_params
from agents.registry import make_learner
from agents.sac_her import learning, losses
from agents.sac_her.config import SACConfig
from tests.agents.test_learner import SPEC, _close_trees, _episodes, _transitions

TINY = AgentConfig(hidden_sizes=(16, 16), batch_size=32, n_batches=3, buffer_size=5000)


def test_soft_target_takes_the_smaller_critic_and_the_entropy_then_clips():
    reward = jnp.array([-1.0, 0.0, -1.0])
    next_q = jnp.array([[-10.0, 5.0, -100.0], [-12.0, 3.0, -90.0]])
    next_log_prob = jnp.array([1.0, -2.0, 0.0])
    target = losses.critic_target(reward, next_q, next_log_prob, 0.5, 0.98, clip_return=True)
    # -1 + 0.98 (-12 - 0.5) = -13.25; 0 + 0.98 (3 + 1) > 0 clips to 0; -1 - 98 clips to -50.
    np.testing.assert_allclose(target, [-13.25, 0.0, -50.0], rtol=1e-6)
    q = jnp.array([[-13.0, 0.5, -50.0], [-14.0, 0.0, -49.0]])
    expected = np.mean(np.square([0.25, 0.5, 0.0])) + np.mean(np.square([-0.75, 0.0, 1.0]))
    assert float(losses.critic_loss(q, target)) == pytest.approx(expected, rel=1e-6)
    # The actor's loss: temperature x log pi minus the smaller critic.
    log_prob = jnp.array([-1.0, 2.0, 0.5])
    expected = np.mean(0.5 * np.array([-1.0, 2.0, 0.5]) - np.array([-14.0, 0.0, -50.0]))
    assert float(losses.actor_loss(q, log_prob, 0.5)) == pytest.approx(expected, rel=1e-6)


@pytest.mark.parametrize("target_entropy, rises", [(10.0, True), (-100.0, False)])
def test_the_temperature_moves_toward_its_target_entropy(target_entropy, rises):
    config = dataclasses.replace(TINY, sac=SACConfig(target_entropy=target_entropy))
    learner = make_learner("sac", config, SPEC)
    episodes = _episodes(np.random.default_rng(2))
    replay = replay_lib.add(replay_lib.init_replay(20, 50, 6, 3, 4), episodes)
    state = learner.update_normalizer(learner.init(jax.random.PRNGKey(0)), episodes)
    start = float(jnp.exp(state.log_temperature))
    cycle = jax.jit(learner.train_cycle)
    for _ in range(5):
        state, metrics = cycle(state, replay)
    temperature = float(jnp.exp(state.log_temperature))
    assert start == pytest.approx(0.1, rel=1e-6)
    # The entropy of the 4-D policy lies between the two targets: the temperature rises
    # while it is below the target and falls while it is above.
    assert -100 < float(metrics["sac/entropy"]) < 10
    assert (temperature > start * 1.005) if rises else (temperature < start / 1.005)
    # Not tuned: it stays where it started.
    fixed = dataclasses.replace(
        config, sac=SACConfig(target_entropy=target_entropy, tune_temperature=False)
    )
    state, _ = jax.jit(make_learner("sac", fixed, SPEC).train_cycle)(state, replay)
    assert float(jnp.exp(state.log_temperature)) == pytest.approx(temperature, rel=1e-6)


def _guided(**cvae_settings):
    from agents.cvae.config import CVAEConfig

    cvae = CVAEConfig(
        enabled=True,
        hidden_sizes=(8,),
        kl_weight=0.5,
        kl_samples=2,
        iwae_samples=2,
        **cvae_settings,
    )
    parts = learning.make_parts(dataclasses.replace(TINY, cvae=cvae), SPEC)
    state = learning.init(parts, jax.random.PRNGKey(0))
    batch = _transitions(np.random.default_rng(1))
    params = policy_params(state)
    inputs = preprocess(parts, params, batch.observation, batch.goal)
    condition = cvae_condition(parts, params, batch.observation, batch.goal)
    return parts, state, batch, inputs, condition


def test_the_kl_joins_the_actor_loss_only_where_the_q_filter_keeps_the_state():
    parts, state, _, inputs, condition = _guided(q_filter=True)
    key = jax.random.PRNGKey(3)
    higher, lower = jnp.ones(inputs.shape[0]), jnp.zeros(inputs.shape[0])

    def loss(alpha, q_filter, actor_params=state.actor_params):
        return learning.actor_loss(
            parts, actor_params, state, inputs, condition, 0.1, alpha, key, q_filter
        )

    # Jitted (alpha is traced: one program with the filter, one without; op by op, the same
    # checks compiled each of the loss's and its gradient's operations on its own: 31 s, now 15 s).
    jitted = jax.jit(loss)
    plain, (_, _, kl, kept, _) = jitted(0.0, None)
    guided, _ = jitted(0.5, None)
    # log p of a CVAE is a density: KL(pi || p) is an estimate, not bounded below by 0 on
    # a finite sample, but it is finite and it enters with weight alpha.
    assert np.isfinite(float(kl)) and float(kept) == 1.0
    assert float(guided) == pytest.approx(float(plain) + 0.5 * float(kl), rel=1e-4, abs=1e-5)
    filtered, (_, _, _, kept, _) = jitted(0.5, (lower, higher))
    assert float(kept) == 0.0 and float(filtered) == pytest.approx(float(plain), rel=1e-6)
    kept_all, (_, _, _, kept, _) = jitted(0.5, (higher, lower))
    assert float(kept) == 1.0 and float(kept_all) == pytest.approx(float(guided), rel=1e-5)
    # The KL's gradient reaches the actor (the KL is of the policy itself, mean and std).
    grad = jax.jit(jax.grad(lambda p: jitted(0.5, None, p)[0] - jitted(0.0, None, p)[0]))(
        state.actor_params
    )
    assert max(float(jnp.abs(g).max()) for g in jax.tree.leaves(grad)) > 0
    # And the same op by op.
    eager = loss(0.5, (higher, lower))[0]
    assert float(eager) == pytest.approx(float(kept_all), rel=1e-5)


def test_the_sac_parts_agree_jitted_and_not():
    parts, state, batch, inputs, condition = _guided(q_filter=True, kl_target=1.0)
    learner = make_learner("sac", parts.config, SPEC)
    eager_state, eager_metrics = learner.sgd_step(state, batch)
    jit_state, jit_metrics = jax.jit(learner.sgd_step)(state, batch)
    _close_trees(eager_state, jit_state)
    for key in ("loss/critic", "loss/actor", "sac/entropy", "cvae/policy_kl"):
        assert float(eager_metrics[key]) == pytest.approx(float(jit_metrics[key]), rel=1e-4)
    # The Q-filter's share: states where the twin critics' minimum rates the prior's action
    # above the policy's mode, with the key the step draws the prior's samples from.
    from agents.sac_her import learning

    kl_key = jax.random.split(state.key, 5)[2]
    q_prior, q_actor = learning.q_filter_values(
        parts, state, inputs, condition, jax.random.fold_in(kl_key, 1)
    )
    share = float(np.mean(np.asarray(q_prior) > np.asarray(q_actor)))
    assert float(eager_metrics["cvae/q_filter_fraction"]) == pytest.approx(share, abs=1e-6)
    assert int(eager_state.steps) == 1
    # Polyak on the target critics, exactly; SAC keeps no target actor.
    updated = learner.target_update(eager_state)
    for main, old, new in zip(
        jax.tree.leaves(eager_state.critic_params),
        jax.tree.leaves(eager_state.target_critic_params),
        jax.tree.leaves(updated.target_critic_params),
    ):
        np.testing.assert_allclose(new, 0.95 * old + 0.05 * main, rtol=1e-6, atol=1e-7)
    assert not hasattr(updated, "target_actor_params")
    # The cycle, the normaliser and both policies.
    episodes = _episodes(np.random.default_rng(1))
    replay = replay_lib.add(replay_lib.init_replay(20, 50, 6, 3, 4), episodes)
    normalised = learner.update_normalizer(state, episodes)
    _close_trees(normalised, jax.jit(learner.update_normalizer)(state, episodes))
    _close_trees(
        learner.train_cycle(normalised, replay), jax.jit(learner.train_cycle)(normalised, replay)
    )
    params = policy_params(normalised)
    observation, goal, key = episodes.observation[:, 0], episodes.desired_goal[:, 0], None
    mode = learner.evaluation_action(params, observation, goal, key)
    _close_trees(mode, jax.jit(learner.evaluation_action)(params, observation, goal, key))
    key = jax.random.PRNGKey(5)
    sampled = learner.behaviour_action(params, observation, goal, key)
    _close_trees(sampled, jax.jit(learner.behaviour_action)(params, observation, goal, key))
    assert float(jnp.abs(sampled).max()) <= 1.0 and float(jnp.abs(sampled - mode).max()) > 0.01
    target = learning.critic_target(parts, state, inputs, batch.reward, 0.1, key)
    assert target.shape == (32,) and -50.0 <= float(target.min()) <= float(target.max()) <= 0


def test_the_variance_scaling_widens_the_sampled_actions():
    from agents.cvae.config import CVAEConfig

    cvae = CVAEConfig(enabled=True, hidden_sizes=(8,), variance_exploration=True)
    learner = make_learner("sac", dataclasses.replace(TINY, cvae=cvae), SPEC)
    state = learner.init(jax.random.PRNGKey(0))
    observation = jnp.asarray(np.random.default_rng(0).normal(size=(512, 6)), jnp.float32)
    goal = jnp.zeros((512, 3))
    spread = []
    for variance_mean in (1e3, 1e-6):  # the CVAE looks sure (scale 0.25), then unsure (2)
        params = policy_params(state)._replace(cvae_variance_mean=jnp.full(4, variance_mean))
        action = learner.behaviour_action(params, observation, goal, jax.random.PRNGKey(1))
        mode = learner.evaluation_action(params, observation, goal)
        spread.append(float(jnp.std(action - mode)))
    assert spread[1] > 2 * spread[0]
