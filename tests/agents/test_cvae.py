"""The CVAE over actions: multi-modality, bounds, the KL's pull, guidance, data filter (the
losses and KL estimators alone: test_cvae_losses.py)."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents.checkpoint import CheckpointError
from agents.cvae import data as cvae_data
from agents.cvae import losses
from agents.cvae.config import CVAEConfig
from agents.cvae.learning import load_cvae, make_cvae, save_cvae
from agents.her.cvae_policy import variance_noise_scale
from agents.types import Episodes
from tasks.common.goals import position_goal_fns

TOY = CVAEConfig(enabled=True, hidden_sizes=(64, 64), latent_dim=2)


def _train(config, make_batch, steps, seed=0):
    """`steps` training steps of a CVAE on batches drawn by `make_batch`, in one jitted scan."""
    cvae = make_cvae(config, 1, 1)
    state = cvae.init(jax.random.PRNGKey(seed))
    rng = np.random.default_rng(seed)
    conditions, actions = (np.stack(a) for a in zip(*(make_batch(rng) for _ in range(steps))))
    keys = jax.vmap(jax.random.PRNGKey)(jnp.arange(steps))

    def step(state, batch):
        condition, action, key = batch
        state, _ = cvae.train_step(state, condition, action, jnp.ones(len(action)), key)
        return state, None

    train = jax.jit(lambda state, batches: jax.lax.scan(step, state, batches)[0])
    return cvae, train(state, (conditions, actions, keys))


def _bimodal(rng, size=256):
    condition = rng.uniform(-1, 1, (size, 1)).astype(np.float32)
    sign = np.where(rng.uniform(size=(size, 1)) < 0.7, 1.0, -1.0)
    action = 0.2 * condition + 0.5 * sign + 0.05 * rng.normal(size=(size, 1))
    return condition, action.astype(np.float32)


@pytest.fixture(scope="module")
def bimodal_cvae():
    return _train(TOY, _bimodal, 2500)


def test_samples_cover_both_modes_where_a_gaussian_cannot(bimodal_cvae):
    cvae, state = bimodal_cvae
    condition = np.full((4000, 1), 0.3, np.float32)
    samples = np.asarray(cvae.sample(state.params, condition, jax.random.PRNGKey(1), 1))[0, :, 0]
    upper, lower = 0.06 + 0.5, 0.06 - 0.5  # the two modes at c = 0.3
    near_upper = np.mean(np.abs(samples - upper) < 0.15)
    near_lower = np.mean(np.abs(samples - lower) < 0.15)
    between = np.mean(np.abs(samples - 0.06) < 0.15)
    assert 0.55 < near_upper < 0.85 and 0.15 < near_lower < 0.4
    assert near_upper + near_lower > 0.75
    # The best single Gaussian for p(a | c = 0.3) (the mixture's mean and variance) puts far
    # more mass between the modes: mean 0.26, variance 0.7 * 0.3 * 1^2 + 0.05^2.
    from scipy import stats

    fitted = stats.norm(0.7 * upper + 0.3 * lower, np.sqrt(0.21 + 0.05**2))
    gaussian_between = fitted.cdf(0.21) - fitted.cdf(-0.09)
    assert gaussian_between > 0.2
    assert between < 0.5 * gaussian_between


def test_kl_gradient_moves_the_policy_toward_the_cvae_mode():
    def unimodal(rng, size=256):
        condition = rng.uniform(-1, 1, (size, 1)).astype(np.float32)
        return condition, (0.5 + 0.05 * rng.normal(size=(size, 1))).astype(np.float32)

    cvae, state = _train(TOY, unimodal, 800)
    condition = jnp.zeros((32, 1))
    for estimator in ("moment", "monte_carlo"):

        def kl(mean, estimator=estimator):
            if estimator == "moment":
                samples = cvae.sample(state.params, condition, jax.random.PRNGKey(0), 64)
                return jnp.mean(losses.moment_matched_kl(mean, 0.2, samples))
            return jnp.mean(
                losses.monte_carlo_kl(
                    mean,
                    0.2,
                    lambda a, k: cvae.log_prob(state.params, condition, a, k),
                    jax.random.PRNGKey(0),
                    32,
                )
            )

        mean, grad = jnp.zeros((32, 1)), jax.jit(jax.grad(kl))
        for _ in range(30):
            mean = mean - 0.0005 * grad(mean) * 32  # stable for a CVAE std near 0.05
        assert 0.3 < float(mean.mean()) < 0.7, estimator


def test_variance_scaled_noise_is_larger_where_the_data_is_spread():
    def heteroscedastic(rng, size=256):
        condition = rng.uniform(-1, 1, (size, 1)).astype(np.float32)
        spread = np.where(condition > 0, 0.4, 0.02)
        return condition, (spread * rng.normal(size=(size, 1))).astype(np.float32)

    cvae, state = _train(dataclasses.replace(TOY, variance_exploration=True), heteroscedastic, 1500)
    assert not np.allclose(state.variance_mean, 0.1)  # the running mean has moved
    conditions = jnp.array([[-0.5], [0.5]] * 16, jnp.float32)
    samples = cvae.sample(state.params, conditions, jax.random.PRNGKey(0), 64)
    scale = np.asarray(variance_noise_scale(samples, state.variance_mean, (0.25, 2.0)))
    assert scale[1::2].mean() > 2 * scale[0::2].mean()


def test_data_filter_selects_exactly_the_reached_transitions():
    _, success_fn = position_goal_fns(0.05, "sparse")
    reward_fn, _ = position_goal_fns(0.05, "sparse")
    length = 4
    achieved = np.zeros((2, length + 1, 3), np.float32)
    achieved[0, :, 0] = [0.0, 0.1, 0.2, 0.3, 0.4]  # episode 0 moves along x
    achieved[1, :, 0] = 9.0  # episode 1 never moves
    episodes = Episodes(
        np.zeros((2, length + 1, 2), np.float32),
        achieved,
        np.zeros((2, length, 3), np.float32),
        np.zeros((2, length, 1), np.float32),
    )
    episode = jnp.array([0, 0, 0, 0, 1, 1])
    step = jnp.array([0, 2, 3, 1, 0, 3])
    goal = jnp.array(
        [[0.3, 0, 0], [0.3, 0, 0], [0.3, 0, 0], [0.1, 0, 0], [9, 0, 0], [0, 0, 0]], jnp.float32
    )
    reached, steps_to_goal = cvae_data.reached_later(episodes, episode, step, goal, success_fn)
    # 0.3 is achieved at t' = 3: from t = 0 (3 steps) and t = 2 (1 step), not from t = 3.
    # 0.1 is achieved at t' = 1, before t = 1 + 1: not later. Episode 1 sits at its goal 9.
    assert reached.tolist() == [True, True, False, False, True, False]
    assert steps_to_goal.tolist() == [3, 1, 0, 0, 1, 0]
    # The default keeps only goals not yet met at t: episode 1, already at 9, is dropped.
    config = dataclasses.replace(TOY, time_decay=0.5)
    assert config.data == "unmet_then_reached"

    def weights_of(data):
        return cvae_data.transition_weights(
            dataclasses.replace(config, data=data),
            episodes, episode, step, goal, success_fn, reward_fn, 0.98,
        )  # fmt: skip

    np.testing.assert_allclose(weights_of(config.data), [np.exp(-1.0), 1, 0, 0, 0, 0], rtol=1e-6)
    weights = weights_of("reached")
    np.testing.assert_allclose(weights, [np.exp(-1.0), 1, 0, 0, 1, 0], rtol=1e-6)
    relabelled = jnp.array([False, False, True, True, True, True])
    fractions = jax.jit(cvae_data.kept_fractions)(weights, relabelled)
    assert float(fractions["cvae/kept_fraction_original"]) == 1.0  # both original goals kept
    assert float(fractions["cvae/kept_fraction_hindsight"]) == 0.25  # 1 of 4
    # Hindsight goals weigh `hindsight_weight`: 0 keeps the episodes' own goals alone.
    for share, expected in (
        (0.0, [np.exp(-1.0), 1, 0, 0, 0, 0]),
        (0.5, [np.exp(-1.0), 1, 0, 0, 0.5, 0]),
    ):
        own_goals = cvae_data.transition_weights(
            dataclasses.replace(config, data="reached", hindsight_weight=share),
            episodes, episode, step, goal, success_fn, reward_fn, 0.98, relabelled,
        )  # fmt: skip
        np.testing.assert_allclose(own_goals, expected, rtol=1e-6)
    with pytest.raises(ValueError, match="relabelled"):
        cvae_data.transition_weights(
            dataclasses.replace(config, hindsight_weight=0.0),
            episodes, episode, step, goal, success_fn, reward_fn, 0.98,
        )  # fmt: skip
    dense = dataclasses.replace(TOY, data="all_weighted")
    dense = cvae_data.transition_weights(
        dense, episodes, episode, step, goal, success_fn, reward_fn, 0.98
    )
    assert float(jnp.mean(dense)) == pytest.approx(1.0, rel=1e-5)
    assert float(dense[4]) > float(dense[5])  # at the goal all the way beats never


def test_cvae_checkpoint_round_trip_and_mismatch(tmp_path, bimodal_cvae):
    cvae, state = bimodal_cvae
    path = save_cvae(tmp_path / "cvae.npz", state, cvae)
    loaded, _ = load_cvae(path, cvae)
    for a, b in zip(jax.tree.leaves(state), jax.tree.leaves(loaded)):
        np.testing.assert_array_equal(a, b)
    with pytest.raises(CheckpointError, match="conditions"):
        load_cvae(path, make_cvae(TOY, 3, 1))
    path.write_bytes(b"not a checkpoint")
    with pytest.raises(CheckpointError, match="not a cvae-her-checkpoint"):
        load_cvae(path, cvae)


def test_bad_cvae_configs():
    with pytest.raises(ValueError, match="enabled"):
        CVAEConfig(variance_exploration=True).validate()
    with pytest.raises(ValueError, match="noise_scale_range"):
        CVAEConfig(enabled=True, noise_scale_range=(2.0, 1.0)).validate()
    with pytest.raises(ValueError, match="kl_target"):
        CVAEConfig(enabled=True, kl_target=1.0).validate()
    with pytest.raises(ValueError, match="cvae.batch_size"):
        CVAEConfig(enabled=True, batch_size=0).validate()
    with pytest.raises(ValueError, match="hindsight_weight must be >= 0"):
        CVAEConfig(enabled=True, hindsight_weight=-0.5).validate()
    with pytest.raises(ValueError, match="hindsight_weight must be >= 0"):
        CVAEConfig(enabled=True, hindsight_weight=float("nan")).validate()
    with pytest.raises(ValueError, match="kl_min_std"):
        CVAEConfig(enabled=True, kl_min_std=0.0).validate()
    with pytest.raises(ValueError, match="actions must be 'behaviour' or 'actor'"):
        CVAEConfig(enabled=True, actions="policy").validate()
    with pytest.raises(ValueError, match="q_filter"):
        CVAEConfig(enabled=True, q_filter=True).validate()
    from agents.config import AgentConfig

    with pytest.raises(ValueError, match="exceeds agent.batch_size"):
        AgentConfig(batch_size=32, cvae=CVAEConfig(enabled=True, batch_size=64)).validate()
    with pytest.raises(ValueError, match="update_every must be a positive integer"):
        CVAEConfig(enabled=True, update_every=0).validate()
    with pytest.raises(ValueError, match="n_batches \\(40\\) must be a multiple"):
        AgentConfig(n_batches=40, cvae=CVAEConfig(enabled=True, update_every=3)).validate()


GUIDED = {
    "variance": dict(enabled=True, variance_exploration=True, scale_random_eps=True),
    "kl_moment": dict(enabled=True, kl_weight=0.1),
    "kl_monte_carlo": dict(
        enabled=True, kl_weight=0.1, kl_estimator="monte_carlo", kl_samples=4, iwae_samples=2
    ),
    "both_auto_alpha": dict(enabled=True, variance_exploration=True, kl_weight=0.1, kl_target=1.0),
    "kl_scheduled": dict(enabled=True, kl_weight=0.1, kl_weight_decay_cycles=2),
    "kl_q_filter": dict(enabled=True, kl_weight=0.1, q_filter=True, data="reached"),
    "iwae_dense_weights": dict(
        enabled=True, objective="iwae", iwae_samples=2, data="all_weighted", time_decay=0.1
    ),
    # The CVAE on a quarter of the rows (only those rows are weighed and trained on), and on
    # every second SGD step.
    "kl_quarter_rows": dict(
        enabled=True, kl_weight=0.1, batch_size=8, data="all_weighted", update_every=2
    ),
}


def _guided_run(root, **cvae_settings):
    """A tiny fetch_reach run of one epoch with a CVAE of `cvae_settings`: (config, summary,
    its last metrics line)."""
    from agents.config import AgentConfig
    from experiments import io
    from experiments.loop import train
    from tests.helpers import tiny_config

    cvae = CVAEConfig(hidden_sizes=(16,), exploration_samples=4, **cvae_settings)
    agent = AgentConfig(
        hidden_sizes=(16, 16), batch_size=32, n_batches=2, buffer_size=2000, cvae=cvae
    )
    config = tiny_config(root, epochs=1, agent=agent)
    summary = train(config, progress=False)
    return config, summary, io.read_metrics(config.run_dir)[-1]


@pytest.mark.parametrize("name", list(GUIDED))
def test_every_guided_configuration_runs_a_training_run(tmp_path, name):
    config, summary, record = _guided_run(tmp_path, **GUIDED[name])
    cvae = config.agent.cvae
    assert np.isfinite(record["cvae/loss"])
    # HER relabels at most 80 % of the rows: the hindsight share of the kept ones is bounded.
    assert record["cvae/kept_fraction_hindsight"] <= record["cvae/data_fraction"] / 0.8
    assert ("cvae/q_filter_fraction" in record) == cvae.q_filter
    if cvae.kl_weight > 0:
        assert np.isfinite(record["cvae/policy_kl"])
        alpha = record["cvae/kl_weight"]
        if cvae.kl_target is not None:  # tuned: it has moved from its start
            assert alpha != pytest.approx(0.1, rel=1e-6) and 1e-4 <= alpha <= 100
        else:  # fixed, or decayed to half in the second of the epoch's 2 cycles
            assert alpha == pytest.approx(0.075 if cvae.kl_weight_decay_cycles else 0.1, rel=1e-5)
    assert summary["trace_counts"]["train_cycle"] == 1
    assert (config.run_dir / "checkpoints" / "cvae.npz").exists()


@pytest.fixture(scope="module")
def passive_cvae_run(tmp_path_factory):
    """A tiny run whose CVAE learns beside the agent and guides nothing (alpha 0)."""
    config, summary, record = _guided_run(tmp_path_factory.mktemp("passive"), enabled=True)
    assert np.isfinite(record["cvae/loss"]) and "cvae/policy_kl" not in record
    assert summary["trace_counts"]["train_cycle"] == 1
    return config


def test_the_cvae_alone_acts_as_a_policy(passive_cvae_run):
    from agents.learner import policy_params
    from experiments import evaluate
    from experiments.evaluation import evaluate_policy

    config = passive_cvae_run
    result = evaluate.main(evaluate.EvaluateConfig(path=config.run_dir, episodes=2, policy="cvae"))
    # The same episodes acted by the CVAE through the library give the same rate (deterministic).
    best = config.run_dir / "checkpoints" / "best.npz"
    seed = evaluate.EvaluateConfig(path=best).seed
    direct, _ = evaluate_policy("fetch_reach", best, 2, seed, policy="cvae")
    assert result["policy"] == "cvae" and result["success_rate"] == direct
    # Its action is the clipped mean of its samples, not the actor's action.
    _, (agent_fns, state) = evaluate_policy(
        "fetch_reach", config.run_dir / "checkpoints" / "latest.npz", 1, 0
    )
    params, key = policy_params(state), jax.random.PRNGKey(3)
    observation = jnp.zeros((5, 10)) + jnp.arange(5.0)[:, None]
    goal = jnp.ones((5, 3))
    action = np.asarray(agent_fns.cvae_act(params, observation, goal, key))
    condition = agent_fns.learner.cvae_condition(params, observation, goal)
    samples = agent_fns.learner.cvae.sample(
        params.cvae_params, condition, key, config.agent.cvae.kl_samples
    )
    np.testing.assert_allclose(action, np.clip(np.mean(samples, 0), -1, 1), rtol=1e-5, atol=1e-6)
    assert not np.allclose(action, agent_fns.act(params, observation, goal, key, False))


def test_the_cvae_against_its_actor_and_a_scaled_policy(passive_cvae_run):
    from agents.learner import policy_params
    from experiments import evaluate
    from experiments.evaluation import (
        _scaled,
        cvae_against_actor,
        evaluate_policy,
        policy_episodes,
    )

    run = passive_cvae_run.run_dir
    seed = evaluate.EvaluateConfig(path=run).seed
    latest = run / "checkpoints" / "latest.npz"
    result = evaluate.main(
        evaluate.EvaluateConfig(
            path=run, checkpoint="latest.npz", episodes=2, policy="cvae", against_actor=True
        )
    )
    found = result["against_actor"]
    # k is the least-squares fit of the CVAE's actions to the actor's on the actor's own states.
    episodes = policy_episodes("fetch_reach", latest, 2, seed)
    _, (agent, state) = evaluate_policy("fetch_reach", latest, 1, 0, policy="cvae")
    observation = np.asarray(episodes.observation)[:, :-1].reshape(-1, 10)
    goal = np.asarray(episodes.desired_goal).reshape(-1, 3)
    actor = np.asarray(episodes.action, np.float64).reshape(-1, 4)
    key = jax.random.PRNGKey(seed)
    cvae = np.asarray(agent.cvae_act(policy_params(state), observation, goal, key), np.float64)
    assert found["steps"] == actor.shape[0]
    np.testing.assert_allclose(found["shrink"], (cvae * actor).sum() / (actor**2).sum(), rtol=1e-4)
    assert -1 <= found["correlation_median"] <= 1 and found["rms_difference"] > 0
    assert found == cvae_against_actor("fetch_reach", latest, 2, seed)
    # A scaled policy acts the actor's actions times the scale, clipped to the bounds.
    params = policy_params(state)
    action = np.asarray(agent.act(params, observation, goal, key, False))
    for scale in (0.4, 3.0):
        scaled = _scaled(agent.act, scale, 1.0)(params, observation, goal, key, False)
        np.testing.assert_allclose(scaled, np.clip(scale * action, -1, 1), rtol=1e-6)
    shrunk = evaluate.main(evaluate.EvaluateConfig(path=run, episodes=2, action_scale=0.4))
    assert shrunk["action_scale"] == 0.4 and 0 <= shrunk["success_rate"] <= 1
    for bad in (0.0, -1.0, float("nan")):
        with pytest.raises(ValueError, match="action scale must be a positive number"):
            evaluate.main(evaluate.EvaluateConfig(path=run, episodes=2, action_scale=bad))
    with pytest.raises(ValueError, match="give --policy cvae"):
        evaluate.main(evaluate.EvaluateConfig(path=run, episodes=2, against_actor=True))


def test_diagnose_reads_the_run_and_a_passive_cvae_pulls_not(passive_cvae_run):
    from experiments import diagnose

    report = diagnose.main(diagnose.DiagnoseConfig(path=passive_cvae_run.run_dir, samples=64))
    assert len(report["saturated_fraction"]) == len(report["actor_mean"]) == 4
    assert len(report["cvae_mean"]) == 4
    # The KL's floor (pi~'s std against the CVAE's) is below the KL it bounds.
    assert report["policy_kl_floor"]["median"] <= report["policy_kl"]["max"]
    # The two pulls on the action: the critic's is there; a passive CVAE (alpha 0) pulls not.
    assert len(report["critic_pull_median"]) == 4 and max(report["critic_pull_median"]) > 0
    assert report["kl_weight"] == 0.0 and report["kl_pull_median"] == [0.0] * 4
    # Shares of states of collapsed / narrower-than-pi~ spread: nested, per dimension.
    for tight, loose in zip(report["cvae_std_below_0.01"], report["cvae_std_below_policy_std"]):
        assert tight <= loose


def test_a_frozen_carried_cvae_stays_as_saved_with_its_own_statistics(passive_cvae_run, tmp_path):
    from experiments import io
    from experiments.loop import train

    # The CVAE is saved alone and a new run in another goal setting can start from it,
    # frozen, guiding exploration; it keeps the normaliser statistics it was trained with.
    config = passive_cvae_run
    cvae = config.agent.cvae
    frozen = dataclasses.replace(
        cvae, frozen=True, init_from=(str(config.run_dir),), variance_exploration=True
    )
    follow = dataclasses.replace(
        config,
        run_root=tmp_path,
        experiment="follow",
        goal_range=0.05,
        agent=dataclasses.replace(config.agent, cvae=frozen),
    )
    train(follow, progress=False)
    train(dataclasses.replace(follow, epochs=2, resume=True), progress=False)
    before, source_stats = load_cvae(
        config.run_dir / "checkpoints" / "cvae.npz", make_cvae(cvae, 13, 4)
    )
    after, kept_stats = load_cvae(
        follow.run_dir / "checkpoints" / "cvae.npz", make_cvae(cvae, 13, 4)
    )
    for a, b in zip(jax.tree.leaves(before.params), jax.tree.leaves(after.params)):
        np.testing.assert_array_equal(a, b)
    for a, b in zip(source_stats.leaves, kept_stats.leaves):
        np.testing.assert_array_equal(a, b)
    own = io.load_checkpoint(follow.run_dir / "checkpoints" / "latest.npz")["state"].as_dict()
    assert not np.allclose(own[".goal_stats.total"], source_stats.as_dict()["[1].total"])


def test_a_carried_over_cvae_builds_its_conditions_with_its_own_statistics():
    from agents.config import AgentConfig
    from agents.ddpg_her.learning import make_learner
    from agents.her.normalization import init_statistics, update
    from agents.learner import policy_params
    from tasks.common.goals import GoalSpec

    spec = GoalSpec(5, 3, 2, 10, *position_goal_fns(0.05, "sparse"))
    plain = make_learner(AgentConfig(cvae=CVAEConfig(enabled=True)), spec)
    assert plain.init(jax.random.PRNGKey(0)).cvae_stats is None
    config = AgentConfig(cvae=CVAEConfig(enabled=True, init_from=("elsewhere",)))
    learner = make_learner(config, spec)
    state = learner.init(jax.random.PRNGKey(0))
    rng = np.random.default_rng(0)
    observation = jnp.asarray(rng.normal(size=(6, 5)), jnp.float32)
    goal = jnp.asarray(rng.normal(size=(6, 3)), jnp.float32)
    shifted = (
        update(init_statistics(5), observation + 3.0),
        update(init_statistics(3), goal - 2.0),
    )
    state = state._replace(cvae_stats=shifted)
    params = policy_params(state)
    condition = learner.cvae_condition(params, observation, goal)
    own = learner.preprocess(params, observation, goal)
    assert not np.allclose(condition, own)
    expected = learner.preprocess(
        params._replace(observation_stats=shifted[0], goal_stats=shifted[1]), observation, goal
    )
    np.testing.assert_allclose(condition, expected)


def test_return_weights_mean_the_same_at_every_reward_scale():
    returns = jnp.array([-40.0, -30.0, -10.0, 0.0])
    for function in (cvae_data.return_weights, jax.jit(cvae_data.return_weights)):
        weights = function(returns, 1.0)
        assert float(jnp.mean(weights)) == pytest.approx(1.0, rel=1e-5)
        np.testing.assert_allclose(function(returns / 20.0, 1.0), weights, rtol=1e-5)
        assert np.all(np.diff(np.asarray(weights)) > 0)  # higher return, more weight
    # One standard deviation apart: exp(temperature) times the weight.
    pair = cvae_data.return_weights(jnp.array([0.0, 2.0]), 0.7)
    assert float(pair[1] / pair[0]) == pytest.approx(np.exp(0.7 * 2.0), rel=1e-4)
    flat = cvae_data.return_weights(jnp.zeros(5), 1.0)
    np.testing.assert_allclose(flat, 1.0)
