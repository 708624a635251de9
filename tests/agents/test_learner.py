"""DDPG pieces: normaliser, losses with hand-computed values, Polyak, jit agreement."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents.config import AgentConfig
from agents.cvae import guidance
from agents.ddpg_her import acting, losses
from agents.ddpg_her.learning import make_learner
from agents.her import losses as her_losses
from agents.her import normalization
from agents.her import replay as replay_lib
from agents.her.preprocessing import cvae_condition, preprocess
from agents.learner import policy_params
from agents.types import Episodes, Transitions
from tasks.common.goals import GoalSpec, position_goal_fns

REWARD_FN, SUCCESS_FN = position_goal_fns(0.05, "sparse")
SPEC = GoalSpec(6, 3, 4, 50, REWARD_FN, SUCCESS_FN)
TINY = AgentConfig(hidden_sizes=(16, 16), batch_size=32, n_batches=3, buffer_size=5000)


def test_normalizer_matches_numpy():
    rng = np.random.default_rng(0)
    values = rng.normal(3.0, 2.0, size=(1000, 4)).astype(np.float32)
    values[:, 3] = 1.5  # constant: std falls back to eps
    stats = normalization.init_statistics(4)
    for chunk in np.split(values, 4):
        stats = normalization.update(stats, jnp.asarray(chunk))
    mean, std = normalization.mean_std(stats, eps=0.01)
    np.testing.assert_allclose(mean, values.mean(0), rtol=1e-4, atol=1e-4)
    np.testing.assert_allclose(std[:3], values[:, :3].std(0), rtol=1e-3)
    assert float(std[3]) == pytest.approx(0.01, rel=1e-2)
    normalized = normalization.normalize(stats, jnp.asarray(values), 0.01, 5.0)
    expected = np.clip((values - values.mean(0)) / np.maximum(values.std(0), 0.01), -5, 5)
    np.testing.assert_allclose(normalized[:, :3], expected[:, :3], rtol=1e-2, atol=1e-3)
    assert float(jnp.abs(normalized).max()) <= 5.0
    jitted = jax.jit(normalization.normalize, static_argnums=(2, 3))(stats, values, 0.01, 5.0)
    np.testing.assert_allclose(jitted, normalized, rtol=1e-5, atol=1e-4)


def test_critic_target_and_loss_by_hand():
    reward = jnp.array([-1.0, 0.0, -1.0])
    next_q = jnp.array([-10.0, 5.0, -100.0])
    target = her_losses.critic_target(reward, next_q, 0.98, clip_return=True)
    # -1 - 9.8 = -10.8; 0 + 4.9 clipped to 0; -1 - 98 = -99 clipped to -50.
    np.testing.assert_allclose(target, [-10.8, 0.0, -50.0], rtol=1e-6)
    unclipped = her_losses.critic_target(reward, next_q, 0.98, clip_return=False)
    np.testing.assert_allclose(unclipped, [-10.8, 4.9, -99.0], rtol=1e-6)
    q = jnp.array([-10.0, 1.0, -49.0])
    expected = np.mean(np.square(np.array([-10.8, 0.0, -50.0]) - np.array([-10.0, 1.0, -49.0])))
    assert float(her_losses.critic_loss(q, target)) == pytest.approx(expected, rel=1e-6)
    assert float(jax.jit(her_losses.critic_loss)(q, target)) == pytest.approx(expected, rel=1e-6)
    # No gradient flows into the target.
    grad = jax.grad(
        lambda nq: her_losses.critic_loss(q, her_losses.critic_target(reward, nq, 0.98, True))
    )
    np.testing.assert_array_equal(grad(next_q), 0.0)


def test_policy_loss_gradient_is_minus_q_gradient_plus_l2():
    action = jnp.array([[0.5, -0.2], [0.1, 0.9]])
    dq_da = jnp.array([[1.0, 2.0], [-3.0, 0.5]])
    value = losses.policy_loss(action, dq_da, action_l2=1.0, max_u=1.0)
    expected = np.mean(0.5 * np.sum(np.square(dq_da), -1)) + np.mean(np.square(action))
    assert float(value) == pytest.approx(expected, rel=1e-6)
    grad = jax.grad(lambda a: losses.policy_loss(a, dq_da, 1.0, 1.0))(action)
    # d/da [-mean_b(Q)] = -dq_da / B; d/da [mean(a^2)] = 2a / (B * A).
    np.testing.assert_allclose(grad, -dq_da / 2 + 2 * action / 4, rtol=1e-6)


def _transitions(rng, batch=32):
    return Transitions(
        observation=jnp.asarray(rng.normal(size=(batch, 6)), jnp.float32),
        goal=jnp.asarray(rng.normal(size=(batch, 3)), jnp.float32),
        action=jnp.asarray(rng.uniform(-1, 1, (batch, 4)), jnp.float32),
        reward=jnp.asarray(-(rng.uniform(size=batch) > 0.5).astype(np.float32)),
        next_observation=jnp.asarray(rng.normal(size=(batch, 6)), jnp.float32),
        achieved_goal=jnp.asarray(rng.normal(size=(batch, 3)), jnp.float32),
        relabelled=jnp.zeros(batch, bool),
        episode=jnp.zeros(batch, jnp.int32),
        step=jnp.zeros(batch, jnp.int32),
    )


def test_sgd_step_same_jitted_and_not_and_polyak_step_is_exact():
    learner = make_learner(TINY, SPEC)
    state = learner.init(jax.random.PRNGKey(0))
    batch = _transitions(np.random.default_rng(0))
    eager_state, eager_metrics = learner.sgd_step(state, batch)
    jit_state, jit_metrics = jax.jit(learner.sgd_step)(state, batch)
    for a, b in zip(jax.tree.leaves(eager_state), jax.tree.leaves(jit_state)):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-6)
    assert float(eager_metrics["loss/critic"]) == pytest.approx(
        float(jit_metrics["loss/critic"]), rel=1e-5
    )
    assert int(eager_state.steps) == 1
    # Polyak: target <- 0.95 target + 0.05 main, exactly.
    updated = learner.target_update(eager_state)
    for main, old, new in zip(
        jax.tree.leaves(eager_state.actor_params),
        jax.tree.leaves(eager_state.target_actor_params),
        jax.tree.leaves(updated.target_actor_params),
    ):
        np.testing.assert_allclose(new, 0.95 * old + 0.05 * main, rtol=1e-6, atol=1e-7)


def test_train_cycle_compiles_once_and_learns_a_fixed_batch():
    from experiments.agent import Agent

    agent = Agent(TINY, SPEC)
    state = agent.learner.init(jax.random.PRNGKey(0))
    rng = np.random.default_rng(0)
    episodes = Episodes(
        jnp.asarray(rng.normal(size=(4, 51, 6)), jnp.float32),
        jnp.asarray(rng.uniform(size=(4, 51, 3)), jnp.float32),
        jnp.asarray(rng.uniform(size=(4, 50, 3)), jnp.float32),
        jnp.asarray(rng.uniform(-1, 1, (4, 50, 4)), jnp.float32),
    )
    replay = replay_lib.init_replay(100, 50, 6, 3, 4)
    losses_seen = []
    for _ in range(5):
        replay = agent.add(replay, episodes)
        state = agent.update_normalizer(state, episodes)
        state, metrics = agent.train_cycle(state, replay)
        losses_seen.append(float(metrics["loss/critic"]))
    assert agent.trace_counts["train_cycle"] == 1
    assert int(state.steps) == 5 * TINY.n_batches
    assert float(state.observation_stats.count) == 5 * 4 * 50
    assert all(np.isfinite(losses_seen))


def test_exploration_noise_and_random_actions():
    key = jax.random.PRNGKey(0)
    action = jnp.zeros((20000, 4))
    explored = np.asarray(acting.explore(key, action, 0.2, 0.3, 1.0))
    assert np.all(np.abs(explored) <= 1.0)
    # 30% of rows are uniform: P(some |a_i| > 0.8) = 0.3 * (1 - 0.8^4) = 0.177; Gaussian rows
    # (std 0.2) almost never get there.
    assert 0.15 < np.mean(np.abs(explored).max(axis=1) > 0.8) < 0.205
    assert np.median(explored.std(axis=1)) < 0.3
    none = np.asarray(acting.explore(key, action, 0.0, 0.0, 1.0))
    np.testing.assert_array_equal(none, 0.0)


@pytest.mark.parametrize(
    "bad, match",
    [
        (dict(actor_learning_rate=-1e-3), "actor_learning_rate"),
        (dict(polyak=1.5), "polyak"),
        (dict(replay_strategy="later"), "replay_strategy"),
        (dict(batch_size=0), "batch_size"),
        (dict(gamma=1.0), "gamma"),
    ],
)
def test_bad_agent_configs(bad, match):
    with pytest.raises(ValueError, match=match):
        AgentConfig(**bad).validate()


def _episodes(rng, count=4):
    return Episodes(
        jnp.asarray(rng.normal(size=(count, 51, 6)), jnp.float32),
        jnp.asarray(rng.uniform(size=(count, 51, 3)), jnp.float32),
        jnp.asarray(rng.uniform(size=(count, 50, 3)), jnp.float32),
        jnp.asarray(rng.uniform(-1, 1, (count, 50, 4)), jnp.float32),
    )


def _close_trees(a, b):
    for x, y in zip(jax.tree.leaves(a), jax.tree.leaves(b)):
        np.testing.assert_allclose(x, y, rtol=1e-5, atol=1e-6)


def test_cycle_normalizer_policy_and_exploration_jitted_and_not():
    learner = make_learner(TINY, SPEC)
    rng = np.random.default_rng(1)
    episodes = _episodes(rng)
    state = learner.init(jax.random.PRNGKey(0))
    replay = replay_lib.add(replay_lib.init_replay(20, 50, 6, 3, 4), episodes)
    _close_trees(
        learner.update_normalizer(state, episodes),
        jax.jit(learner.update_normalizer)(state, episodes),
    )
    state = learner.update_normalizer(state, episodes)
    _close_trees(learner.train_cycle(state, replay), jax.jit(learner.train_cycle)(state, replay))
    observation, goal = episodes.observation[:, 0], episodes.desired_goal[:, 0]
    params = policy_params(state)
    _close_trees(
        learner.policy(params, observation, goal),
        jax.jit(learner.policy)(params, observation, goal),
    )
    key = jax.random.PRNGKey(3)
    action = learner.policy(params, observation, goal)
    _close_trees(
        acting.explore(key, action, 0.2, 0.3, 1.0),
        jax.jit(acting.explore, static_argnums=(4,))(key, action, 0.2, 0.3, 1.0),
    )
    dq_da = jnp.ones_like(action)
    _close_trees(
        losses.policy_loss(action, dq_da, 1.0, 1.0),
        jax.jit(losses.policy_loss, static_argnums=(2, 3))(action, dq_da, 1.0, 1.0),
    )


def test_checkpoint_round_trip_is_exact(tmp_path):
    from experiments import io

    learner = make_learner(TINY, SPEC)
    state = learner.init(jax.random.PRNGKey(0))
    state, _ = learner.sgd_step(state, _transitions(np.random.default_rng(0)))
    path = io.save_checkpoint(tmp_path / "c.npz", {"state": state, "epoch": 3, "name": "x"})
    payload = io.load_checkpoint(path, required=("state",))
    assert payload["epoch"] == 3 and payload["name"] == "x"
    restored = io.restore_like(state, payload["state"], "state")
    for a, b in zip(jax.tree.leaves(state), jax.tree.leaves(restored)):
        np.testing.assert_array_equal(a, b)
        assert np.asarray(a).dtype == np.asarray(b).dtype


@pytest.mark.parametrize("target, rises", [(0.0, True), (1e3, False)])
def test_tuned_kl_weight_moves_toward_its_target_and_stays_in_range(target, rises):
    from agents.cvae.config import CVAEConfig

    cvae = CVAEConfig(
        enabled=True, hidden_sizes=(16,), kl_weight=0.05, kl_samples=4, kl_target=target
    )
    config = dataclasses.replace(TINY, cvae=cvae, actor_learning_rate=1.0)
    learner = make_learner(config, SPEC)
    episodes = _episodes(np.random.default_rng(2))
    replay = replay_lib.add(replay_lib.init_replay(20, 50, 6, 3, 4), episodes)
    state = learner.update_normalizer(learner.init(jax.random.PRNGKey(0)), episodes)
    start = float(guidance.kl_weight(config, state))
    cycle = jax.jit(learner.train_cycle)
    for _ in range(20):
        state, metrics = cycle(state, replay)
    alpha = float(guidance.kl_weight(config, state))
    assert np.isclose(start, 0.05)
    # The KL is positive, so a target of 0 raises alpha and a target of 1000 lowers it; with
    # the (large) step size the clip of the range is reached and holds.
    assert (alpha > start) if rises else (alpha < start)
    low, high = np.exp(guidance.KL_LOG_ALPHA_RANGE)
    assert low * 0.999 <= alpha <= high * 1.001
    assert np.isclose(alpha, high if rises else low, rtol=1e-3)
    assert np.isfinite(float(metrics["loss/actor"]))


def test_a_carried_cvae_holds_still_and_its_jump_started_kl_weight_falls_to_its_floor():
    from agents.cvae.config import CVAEConfig

    cvae = CVAEConfig(
        enabled=True,
        hidden_sizes=(16,),
        kl_weight=0.05,
        kl_samples=4,
        kl_weight_start=1.0,
        kl_weight_start_cycles=4,
        hold_cycles=2,
    )
    episodes = _episodes(np.random.default_rng(2))
    replay = replay_lib.add(replay_lib.init_replay(20, 50, 6, 3, 4), episodes)
    config = dataclasses.replace(TINY, cvae=dataclasses.replace(cvae, init_from=("c.npz",)))
    learner = make_learner(config, SPEC)
    state = learner.update_normalizer(learner.init(jax.random.PRNGKey(0)), episodes)
    cycle = jax.jit(learner.train_cycle)
    alphas, here, moved = [], [], []
    own = dataclasses.replace(TINY, cvae=cvae)
    for _ in range(6):
        # Toward a CVAE learnt in this run (no `init_from`), at the same step count.
        here.append(float(guidance.kl_weight(own, state)))
        assert guidance.holding(own, state) is None
        before = state.cvae_state
        state, metrics = cycle(state, replay)
        alphas.append(float(metrics["cvae/kl_weight"]))
        moved.append(
            any(
                not np.array_equal(a, b)
                for a, b in zip(jax.tree.leaves(before), jax.tree.leaves(state.cvae_state))
            )
        )
        assert np.isfinite(float(metrics["cvae/loss"]))
    # The carried CVAE (parameters, optimiser, step count) keeps still for 2 cycles, then learns.
    assert moved == [False, False, True, True, True, True]
    # The weight each cycle's SGD steps used (their mean over the cycle's 3 steps, which all
    # count the same cycle): 1.0 at cycle 0, a quarter of the way down each cycle, the floor
    # from cycle 4 on; toward a CVAE learnt here, the floor throughout.
    np.testing.assert_allclose(alphas, [1.0, 0.7625, 0.525, 0.2875, 0.05, 0.05], rtol=1e-5)
    np.testing.assert_allclose(here, [0.05] * 6, rtol=1e-5)
    # Bad schedules are refused, each with one line naming the setting.
    for bad, match in (
        (dict(kl_weight=0.0), "kl_weight_start needs kl_weight > 0"),
        (dict(kl_target=1.0), "kl_weight_start is a schedule of its own"),
        (dict(kl_weight_decay_cycles=3), "kl_weight_start is a schedule of its own"),
        (dict(kl_weight_start_cycles=0), "kl_weight_start_cycles must be positive"),
        (dict(hold_cycles=-1), "hold_cycles must be >= 0"),
    ):
        with pytest.raises(ValueError, match=match):
            dataclasses.replace(cvae, **bad).validate()


def test_saturated_fraction_reports_an_actor_stuck_at_its_bounds():
    learner = make_learner(TINY, SPEC)
    state = learner.init(jax.random.PRNGKey(0))
    batch = _transitions(np.random.default_rng(4), batch=256)
    _, fresh = learner.sgd_step(state, batch)
    assert float(fresh["actor/saturated_fraction"]) < 0.05
    # Scaled-up weights drive the tanh's inputs far out: every action sits at +-max_u.
    stuck = state._replace(actor_params=jax.tree.map(lambda w: 100.0 * w, state.actor_params))
    _, pinned = learner.sgd_step(stuck, batch)
    assert float(pinned["actor/saturated_fraction"]) > 0.95


def test_the_learner_imports_without_the_physics():
    import subprocess
    import sys

    code = (
        "import sys, agents.ddpg_her.learning, tasks.goal_settings; "
        "assert 'dm_control' not in sys.modules and 'mujoco' not in sys.modules, 'physics'"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert result.returncode == 0, result.stderr[-500:]


def _guided_parts_and_state(**cvae_settings):
    from agents.cvae.config import CVAEConfig
    from agents.ddpg_her import learning

    cvae = CVAEConfig(enabled=True, hidden_sizes=(8,), kl_weight=0.5, kl_samples=4, **cvae_settings)
    parts = learning.make_parts(dataclasses.replace(TINY, cvae=cvae), SPEC)
    state = learning.init(parts, jax.random.PRNGKey(0))
    batch = _transitions(np.random.default_rng(1))
    params = policy_params(state)
    inputs = preprocess(parts, params, batch.observation, batch.goal)
    condition = cvae_condition(parts, params, batch.observation, batch.goal)
    return learning, parts, state, batch, inputs, condition


def test_actor_loss_adds_the_kl_only_where_the_q_filter_keeps_the_state():
    learning, parts, state, _, inputs, condition = _guided_parts_and_state(q_filter=True)
    key = jax.random.PRNGKey(3)
    batch_size = inputs.shape[0]

    def loss(alpha, q_filter):
        return learning.actor_loss(
            parts, state.actor_params, state, inputs, condition, alpha, key, q_filter
        )

    plain, (_, kl, kept, _) = loss(0.0, None)
    guided, _ = loss(0.5, None)
    assert float(kl) > 0 and float(kept) == 1.0
    assert float(guided) == pytest.approx(float(plain) + 0.5 * float(kl), rel=1e-5)
    # The Q-filter gets the critic's rating of the prior's action; the actor's own comes from
    # the loss's forward pass (Q is at most 0 here: rewards are -1 or 0).
    higher, lower = jnp.full(batch_size, 1e9), jnp.full(batch_size, -1e9)
    # The critic prefers the actor's action everywhere: no KL at all, nothing pulls.
    filtered, (_, _, kept, _) = loss(0.5, lower)
    assert float(kept) == 0.0 and float(filtered) == pytest.approx(float(plain), rel=1e-6)
    grad_plain = jax.grad(
        lambda p: learning.actor_loss(parts, p, state, inputs, condition, 0.0, key, None)[0]
    )(state.actor_params)
    grad_filtered = jax.grad(
        lambda p: learning.actor_loss(parts, p, state, inputs, condition, 0.5, key, lower)[0]
    )(state.actor_params)
    for a, b in zip(jax.tree.leaves(grad_plain), jax.tree.leaves(grad_filtered)):
        np.testing.assert_allclose(a, b, rtol=1e-5, atol=1e-7)
    # The prior is preferred everywhere: the whole KL counts.
    kept_all, (_, _, kept, _) = loss(0.5, higher)
    assert float(kept) == 1.0 and float(kept_all) == pytest.approx(float(guided), rel=1e-5)
    # Jitted and not agree.
    jitted = jax.jit(loss)(0.5, higher)[0]
    assert float(jitted) == pytest.approx(float(kept_all), rel=1e-5)


def test_the_learner_parts_run_alone_jitted_and_not():
    learning, parts, state, batch, inputs, condition = _guided_parts_and_state(
        q_filter=True, kl_target=1.0
    )
    next_inputs = preprocess(parts, policy_params(state), batch.next_observation, batch.goal)
    target = learning.critic_target(parts, state, next_inputs, batch.reward)
    clip = -1.0 / (1.0 - parts.discount)
    assert target.shape == (32,) and float(target.min()) >= clip and float(target.max()) <= 0
    np.testing.assert_allclose(
        jax.jit(learning.critic_target, static_argnums=0)(parts, state, next_inputs, batch.reward),
        target,
        rtol=1e-6,
    )
    q_prior = learning.q_filter_values(parts, state, inputs, condition, jax.random.PRNGKey(0))
    assert q_prior.shape == (32,)
    # alpha's tuning: up while the KL exceeds its target, down below, inside its range.
    up = guidance.tuned_log_alpha(jnp.zeros(()), 3.0, 1.0, 0.1)
    down = guidance.tuned_log_alpha(jnp.zeros(()), 0.0, 1.0, 0.1)
    assert float(up) == pytest.approx(0.2) and float(down) == pytest.approx(-0.1)
    assert float(guidance.tuned_log_alpha(jnp.zeros(()), 1e9, 0.0, 1.0)) == pytest.approx(
        guidance.KL_LOG_ALPHA_RANGE[1]
    )
    stepped, metrics = learning.sgd_step(parts, state, batch)
    jitted, jit_metrics = jax.jit(learning.sgd_step, static_argnums=0)(parts, state, batch)
    for a, b in zip(jax.tree.leaves(stepped), jax.tree.leaves(jitted)):
        np.testing.assert_allclose(a, b, rtol=2e-4, atol=2e-5)
    # The Q-filter's share is that of the states where the critic rates the prior's action
    # (the mean of the KL's own CVAE samples, drawn with the step's KL key) above the actor's.
    kl_key = jax.random.split(state.key, 3)[2]
    samples = learning.kl_samples(parts, state, condition, kl_key)
    assert samples.shape == (parts.config.cvae.kl_samples, 32, 4)
    q_prior = learning.q_filter_values(parts, state, inputs, condition, None, samples)
    actor_action = parts.networks.actor_apply(state.actor_params, inputs)
    q_actor = parts.networks.critic_apply(state.critic_params, inputs, actor_action)
    share = float(np.mean(np.asarray(q_prior) > np.asarray(q_actor)))
    assert float(metrics["cvae/q_filter_fraction"]) == pytest.approx(share, abs=1e-6)
    assert float(stepped.kl_log_alpha) != float(state.kl_log_alpha)


def test_the_step_draws_its_cvae_samples_once_and_computes_the_same_loss():
    """Drawn once (`kl_samples`) and shared by the KL and the Q-filter, the CVAE samples give
    the loss and the prior's rating that each drew on its own with that key before."""
    learning, parts, state, _, inputs, condition = _guided_parts_and_state(q_filter=True)
    key = jax.random.PRNGKey(11)
    samples = learning.kl_samples(parts, state, condition, key)
    own = learning.q_filter_values(parts, state, inputs, condition, key)
    shared = learning.q_filter_values(parts, state, inputs, condition, None, samples)
    np.testing.assert_allclose(shared, own, rtol=1e-6)

    def loss(samples):
        return learning.actor_loss(
            parts, state.actor_params, state, inputs, condition, 0.5, key, own, samples
        )

    (drawn_here, (_, kl_here, kept_here, _)), (drawn_once, (_, kl_once, kept_once, _)) = (
        loss(None),
        loss(samples),
    )
    assert float(kl_here) > 0 and float(kept_here) == float(kept_once)
    np.testing.assert_allclose(drawn_once, drawn_here, rtol=1e-6)
    np.testing.assert_allclose(kl_once, kl_here, rtol=1e-6)


def _guided_cycle(episodes=None, agent_changes=(), learner="ddpg", **cvae_changes):
    """One jitted cycle of a tiny learner (`agent_changes` over its settings) guided by an
    8-row CVAE over a fixed replay.

    Returns `(config, state, replay, state after, metrics)`."""
    from agents import registry
    from agents.cvae.config import CVAEConfig

    cvae = CVAEConfig(
        enabled=True,
        hidden_sizes=(8,),
        kl_weight=0.5,
        kl_samples=4,
        **{"batch_size": 8, **cvae_changes},
    )
    config = dataclasses.replace(
        TINY, cvae=cvae, n_batches=cvae.update_every, **dict(agent_changes)
    )
    learner = registry.make_learner(learner, config, SPEC)
    episodes = _episodes(np.random.default_rng(4)) if episodes is None else episodes
    replay = replay_lib.add(replay_lib.init_replay(20, 50, 6, 3, 4), episodes)
    state = learner.update_normalizer(learner.init(jax.random.PRNGKey(0)), episodes)
    return config, state, replay, *jax.jit(learner.train_cycle)(state, replay)


def _kept_rows_of_step(config, state, replay, step):
    """Whether the data filter keeps each row of the cycle's batch of SGD step `step` (1 on),
    drawn as the cycle draws it (each step splits a sampling key off the state's, and the step
    three keys off the rest)."""
    from agents.cvae import data as cvae_data
    from agents.her import sampling

    key = state.key
    for _ in range(step):
        key, sample_key = jax.random.split(key)
        key = jax.random.split(key, 3)[0]
    batch = sampling.sample_transitions(
        sample_key, replay, 32, config.replay_strategy, config.future_p, REWARD_FN
    )
    weights = cvae_data.transition_weights(
        config.cvae,
        replay.episodes,
        batch.episode,
        batch.step,
        batch.goal,
        SUCCESS_FN,
        REWARD_FN,
        0.98,
    )
    return np.asarray(weights) > 0


@pytest.mark.parametrize("update_every", [1, 2])
def test_the_cvae_weighs_and_trains_on_its_own_rows_and_steps_only(update_every):
    """With `cvae.batch_size` set, the cycle weighs only the CVAE's rows (the first of the
    random HER batch) and trains on them with the weights the whole batch's would give them;
    with `update_every` 2 it trains on the cycle's second step only and reports that step's
    metrics."""
    config, state, replay, after, metrics = _guided_cycle(update_every=update_every)
    assert int(after.cvae_state.steps) == int(state.cvae_state.steps) + 1
    kept = _kept_rows_of_step(config, state, replay, update_every)
    # Hindsight goals are met later: the rows differ, so the shares tell the rows apart.
    assert 0 < kept[:8].mean() and kept[:8].mean() != kept.mean()
    assert float(metrics["cvae/data_fraction"]) == pytest.approx(kept[:8].mean())


def test_hindsight_weight_zero_trains_the_cvae_on_the_episodes_own_goals_only():
    """With `hindsight_weight` 0 the cycle's CVAE keeps no relabelled row, and keeps the
    original-goal rows the default keeps: its data fraction is theirs."""
    episodes = _episodes(np.random.default_rng(4))
    # Two of the four episodes meet their own goal at step 40 (their achieved goal there).
    desired = episodes.desired_goal.at[:2].set(episodes.achieved_goal[:2, 40:41])
    episodes = episodes._replace(desired_goal=desired)
    _, _, _, _, default = _guided_cycle(episodes, batch_size=None)
    _, _, _, _, own = _guided_cycle(episodes, batch_size=None, hindsight_weight=0.0)
    assert float(default["cvae/kept_fraction_original"]) > 0
    assert float(default["cvae/kept_fraction_hindsight"]) > 0
    assert float(own["cvae/kept_fraction_hindsight"]) == 0.0
    assert float(own["cvae/kept_fraction_original"]) == float(
        default["cvae/kept_fraction_original"]
    )
    assert float(own["cvae/data_fraction"]) < float(default["cvae/data_fraction"])


@pytest.mark.parametrize("learner", ["ddpg", "sac"])
def test_actions_actor_trains_the_cvae_on_the_actors_own_actions(learner):
    """Under `cvae.actions actor` the CVAE learns the actor's deterministic action at each kept
    row's state and goal, not the stored behaviour action: its step over a replay of random
    actions is the default's step over the same replay whose actions are the actor's (no
    relabelling, so the rows' goals are the episodes' own), and not the default's over the
    random actions."""
    from agents import registry

    episodes = _episodes(np.random.default_rng(4))
    # Two of the four episodes meet their own goal at step 40: their earlier rows are kept.
    desired = episodes.desired_goal.at[:2].set(episodes.achieved_goal[:2, 40:41])
    episodes = episodes._replace(desired_goal=desired)
    plain = {"replay_strategy": "none"}
    config, state, _, random_after, _ = _guided_cycle(episodes, plain, learner, batch_size=None)
    actor = registry.make_learner(learner, config, SPEC).evaluation_action(
        policy_params(state),
        episodes.observation[:, :-1].reshape(-1, 6),
        episodes.desired_goal.reshape(-1, 3),
    )
    acted = episodes._replace(action=jnp.reshape(actor, episodes.action.shape))
    *_, acted_after, _ = _guided_cycle(acted, plain, learner, batch_size=None)
    *_, distilled, metrics = _guided_cycle(
        episodes, plain, learner, batch_size=None, actions="actor"
    )
    assert 0 < float(metrics["cvae/data_fraction"]) < 1
    _close_trees(distilled.cvae_state.params, acted_after.cvae_state.params)
    assert not np.allclose(
        jax.tree.leaves(distilled.cvae_state.params)[0],
        jax.tree.leaves(random_after.cvae_state.params)[0],
    )


def test_the_cvae_trains_on_the_kept_rows_of_the_whole_batch_under_train_rows_kept():
    """`train_rows kept` weighs every row of the batch and gives the CVAE's `batch_size` rows
    to the kept ones first: its data fraction is the batch's kept count over its rows (up to
    1), not the first rows' share, and the KL's rows stay the first."""
    config, state, replay, first_state, first = _guided_cycle(train_rows="first")
    *_, kept_state, chosen = _guided_cycle(train_rows="kept")
    whole = _kept_rows_of_step(config, state, replay, 1)
    kept = int(whole.sum())
    assert 0 < kept
    assert float(first["cvae/data_fraction"]) == pytest.approx(whole[:8].mean())
    assert float(chosen["cvae/data_fraction"]) == pytest.approx(min(kept, 8) / 8)
    assert float(chosen["cvae/data_fraction"]) > float(first["cvae/data_fraction"])
    # The same actor-critic step either way (the KL's rows and the CVAE they read are the
    # same): only the CVAE's own training differs.
    np.testing.assert_allclose(
        jax.tree.leaves(kept_state.actor_params)[0],
        jax.tree.leaves(first_state.actor_params)[0],
        rtol=1e-5,
    )
    assert not np.allclose(
        jax.tree.leaves(kept_state.cvae_state.params)[0],
        jax.tree.leaves(first_state.cvae_state.params)[0],
    )


def test_train_rows_is_validated():
    from agents.cvae.config import CVAEConfig

    with pytest.raises(ValueError, match="train_rows"):
        CVAEConfig(enabled=True, train_rows="best").validate()
