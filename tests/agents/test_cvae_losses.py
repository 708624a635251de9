"""The CVAE's losses, the guidance's KL estimators and the Q-filter as pure functions, against
closed forms.

The CVAE here is a linear-Gaussian model whose every density is known: prior p(z) = N(0, 1),
decoder p(a | z) = N(z, SIGMA^2), so p(a) = N(0, 1 + SIGMA^2) and the exact posterior is
N(a / (1 + SIGMA^2), SIGMA^2 / (1 + SIGMA^2)); the encoder is that posterior with its mean
shifted by `params["shift"]`.
"""

import distrax
import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents.cvae import losses
from agents.cvae.config import CVAEConfig
from agents.cvae.networks import CVAENetworks, gaussian
from agents.sac_her.networks import policy_distribution

SIGMA = 0.5
POSTERIOR_STD = SIGMA / np.sqrt(1 + SIGMA**2)
ACTIONS = np.array([-1.5, -0.5, 0.0, 0.7, 2.0], np.float32)


def _linear_gaussian() -> CVAENetworks:
    def encode(params, condition, action):
        mean = action / (1 + SIGMA**2) + params["shift"]
        return mean, jnp.full_like(mean, POSTERIOR_STD)

    def prior(params, condition):
        zeros = jnp.zeros(condition.shape[:-1] + (1,))
        return zeros, jnp.ones_like(zeros)

    def decode(params, condition, z):
        return z, jnp.full_like(z, SIGMA)

    return CVAENetworks(None, encode, prior, decode, latent_dim=1, action_dim=1)


NETWORKS = _linear_gaussian()


def _batch(repeats: int):
    """Every action of ACTIONS `repeats` times: (condition [B, 1], action [B, 1])."""
    action = jnp.asarray(np.repeat(ACTIONS, repeats)[:, None])
    return jnp.zeros_like(action), action


def _log_marginal(action):
    return gaussian(jnp.zeros(1), jnp.full(1, np.sqrt(1 + SIGMA**2))).log_prob(action[:, None])


def _closed_form_elbo(action, shift):
    """E_q[log p(a | z)] and KL(q || p(z)) of the shifted posterior q = N(m, s^2)."""
    mean, std = action / (1 + SIGMA**2) + shift, POSTERIOR_STD
    log_likelihood = -0.5 * np.log(2 * np.pi * SIGMA**2) - ((action - mean) ** 2 + std**2) / (
        2 * SIGMA**2
    )
    kl = 0.5 * (std**2 + mean**2 - 1) - np.log(std)
    return log_likelihood, kl


def test_the_elbo_of_a_linear_gaussian_cvae_equals_its_closed_form():
    repeats = 20_000
    condition, action = _batch(repeats)
    for shift in (0.0, 0.6):
        params = {"shift": jnp.float32(shift)}
        log_likelihood, kl = losses.elbo_terms(
            params, NETWORKS, condition, action, jax.random.PRNGKey(0)
        )
        expected_likelihood, expected_kl = _closed_form_elbo(ACTIONS, shift)
        # The KL is analytic (distrax); the reconstruction term is one sample of z per row.
        np.testing.assert_allclose(kl.reshape(-1, repeats)[:, 0], expected_kl, rtol=1e-5)
        mean_likelihood = log_likelihood.reshape(-1, repeats).mean(axis=1)
        np.testing.assert_allclose(mean_likelihood, expected_likelihood, atol=0.02)
    # With the exact posterior the ELBO is log p(a) itself.
    exact_likelihood, exact_kl = _closed_form_elbo(ACTIONS, 0.0)
    np.testing.assert_allclose(exact_likelihood - exact_kl, _log_marginal(ACTIONS), rtol=1e-5)


def test_the_iwae_bound_is_above_the_elbo_tightens_with_samples_and_is_exact_at_the_posterior():
    repeats = 4000
    condition, action = _batch(repeats)
    key = jax.random.PRNGKey(1)
    log_marginal = float(np.mean(_log_marginal(ACTIONS)))
    exact = losses.iwae_log_prob({"shift": 0.0}, NETWORKS, condition, action, key, 3)
    # Every importance weight of the exact posterior is p(a): the estimate is log p(a).
    np.testing.assert_allclose(exact, np.repeat(_log_marginal(ACTIONS), repeats), rtol=1e-5)
    shifted = {"shift": jnp.float32(0.6)}
    bounds = [
        float(jnp.mean(losses.iwae_log_prob(shifted, NETWORKS, condition, action, key, k)))
        for k in (1, 4, 64)
    ]
    likelihood, kl = _closed_form_elbo(ACTIONS, 0.6)
    elbo = float(np.mean(likelihood - kl))
    assert bounds[0] == pytest.approx(elbo, abs=0.03)  # K = 1 is the ELBO (in expectation)
    assert elbo + 0.05 < bounds[1] < bounds[2] <= log_marginal + 0.01
    assert log_marginal - bounds[2] < 0.25 * (log_marginal - elbo)


def test_the_cvae_loss_follows_its_objective_and_its_data_weights():
    condition, action = _batch(1)
    weights = jnp.array([1.0, 1.0, 0.0, 1.0, 0.0])
    exact = {"shift": jnp.float32(0.0)}
    iwae = CVAEConfig(enabled=True, objective="iwae", iwae_samples=4)
    value, metrics = losses.cvae_loss(
        iwae, NETWORKS, exact, condition, action, weights, jax.random.PRNGKey(2)
    )
    # Rows of weight 0 drop out: the mean of -log p(a) over the three kept rows.
    kept = _log_marginal(ACTIONS)[np.asarray(weights) > 0]
    assert float(value) == pytest.approx(-float(np.mean(kept)), rel=1e-5)
    assert set(metrics) == {"cvae/log_prob"}
    assert float(metrics["cvae/log_prob"]) == pytest.approx(-float(value), rel=1e-6)
    elbo = CVAEConfig(enabled=True, beta=0.3)
    shifted = {"shift": jnp.float32(0.6)}
    value, metrics = losses.cvae_loss(
        elbo, NETWORKS, shifted, condition, action, weights, jax.random.PRNGKey(2)
    )
    assert set(metrics) == {"cvae/reconstruction", "cvae/kl"}
    expected = -metrics["cvae/reconstruction"] + 0.3 * metrics["cvae/kl"]
    assert float(value) == pytest.approx(float(expected), rel=1e-5)
    _, expected_kl = _closed_form_elbo(ACTIONS, 0.6)
    kept_kl = expected_kl[np.asarray(weights) > 0]
    assert float(metrics["cvae/kl"]) == pytest.approx(float(np.mean(kept_kl)), rel=1e-5)


def _gaussians(seed=0):
    rng = np.random.default_rng(seed)
    policy_mean = jnp.asarray(rng.normal(size=(64, 3)), jnp.float32)
    prior_mean = jnp.asarray(rng.normal(size=(64, 3)), jnp.float32)
    prior_std = jnp.asarray(rng.uniform(0.3, 0.8, (64, 3)), jnp.float32)
    return policy_mean, prior_mean, prior_std


def test_ddpg_kl_estimators_are_zero_for_the_same_gaussian_and_match_the_closed_form():
    policy_mean, prior_mean, prior_std = _gaussians()
    policy = distrax.MultivariateNormalDiag(policy_mean, jnp.full_like(policy_mean, 0.2))
    prior = distrax.MultivariateNormalDiag(prior_mean, prior_std)
    exact = policy.kl_divergence(prior)

    def log_prob_of(distribution):
        return lambda actions, key: distribution.log_prob(actions)

    key = jax.random.PRNGKey(2)
    same = losses.monte_carlo_kl(policy_mean, 0.2, log_prob_of(policy), key, 16)
    np.testing.assert_allclose(same, 0.0, atol=1e-5)
    monte_carlo = losses.monte_carlo_kl(policy_mean, 0.2, log_prob_of(prior), key, 4000)
    np.testing.assert_allclose(monte_carlo, exact, rtol=0.05, atol=0.1)
    own_samples = policy.sample(seed=jax.random.PRNGKey(1), sample_shape=20_000)
    np.testing.assert_allclose(
        losses.moment_matched_kl(policy_mean, 0.2, own_samples), 0.0, atol=2e-3
    )
    samples = prior.sample(seed=jax.random.PRNGKey(1), sample_shape=20_000)
    moment = losses.moment_matched_kl(policy_mean, 0.2, samples)
    np.testing.assert_allclose(moment, exact, rtol=0.05, atol=0.05)


def test_the_moment_matched_kl_floors_the_pull_of_a_prior_collapsed_at_the_action_bound():
    # Every sample clipped to +1 (a decoder whose mean sits at the bound): zero spread.
    samples = jnp.ones((8, 4, 2))
    mean = jnp.full((4, 2), 0.5)

    def pull(min_std):
        grad = jax.grad(lambda m: jnp.sum(losses.moment_matched_kl(m, 0.2, samples, min_std)))
        return np.asarray(grad(mean))

    # d/dmu of (mu - 1)^2 / (2 std^2) = (mu - 1) / std^2.
    np.testing.assert_allclose(pull(1e-3), -0.5 / 1e-6, rtol=1e-4)
    np.testing.assert_allclose(pull(0.2), -0.5 / 0.04, rtol=1e-4)


def test_sacs_kl_is_zero_for_its_own_policy_and_matches_the_closed_form_on_gaussians():
    policy_mean, prior_mean, prior_std = _gaussians(1)
    key = jax.random.PRNGKey(3)
    squashed = policy_distribution(0.5 * policy_mean, jnp.full_like(policy_mean, -1.0), 1.0)
    same = losses.sampled_kl(squashed, lambda a, _: squashed.log_prob(a), key, 16)
    np.testing.assert_allclose(same, 0.0, atol=1e-3)
    policy = distrax.MultivariateNormalDiag(policy_mean, jnp.full_like(policy_mean, 0.3))
    prior = distrax.MultivariateNormalDiag(prior_mean, prior_std)
    estimate = losses.sampled_kl(policy, lambda a, _: prior.log_prob(a), key, 20_000)
    np.testing.assert_allclose(estimate, policy.kl_divergence(prior), rtol=0.03, atol=0.02)
    # Its gradient reaches the policy's parameters through the reparameterised samples.
    grad = jax.grad(
        lambda m: jnp.sum(
            losses.sampled_kl(
                distrax.MultivariateNormalDiag(m, jnp.full_like(m, 0.3)),
                lambda a, _: prior.log_prob(a),
                key,
                64,
            )
        )
    )(policy_mean)
    assert float(jnp.abs(grad).max()) > 0


def test_the_q_filter_keeps_the_term_only_where_the_prior_is_rated_higher():
    values = jnp.array([1.0, 2.0, 3.0, 4.0])
    q_prior = jnp.array([0.0, 5.0, 0.0, 5.0])
    q_actor = jnp.ones(4)
    for function in (losses.q_filtered_mean, jax.jit(losses.q_filtered_mean)):
        mean, kept = function(values, q_prior, q_actor)
        assert float(mean) == pytest.approx((2.0 + 4.0) / 4)  # averaged over every state
        assert float(kept) == 0.5
    # A tie is not a preference: the prior's action must be rated strictly higher.
    _, kept = losses.q_filtered_mean(values, q_actor, q_actor)
    assert float(kept) == 0.0
    # Gradients reach the kept values only, never the critic's comparison.
    grad_values, grad_prior = jax.grad(
        lambda v, q: losses.q_filtered_mean(v, q, q_actor)[0], argnums=(0, 1)
    )(values, q_prior)
    np.testing.assert_allclose(grad_values, [0.0, 0.25, 0.0, 0.25])
    np.testing.assert_allclose(grad_prior, 0.0)
