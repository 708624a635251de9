"""CVAE objectives and the KL estimators of the guidance, as top-level pure functions.

ELBO (Kingma & Welling 2014; conditional form, Sohn et al. 2015):
  log p(a | s, g) >= E_q[log p(a | z, s, g)] - KL(q(z | a, s, g) || p(z | s, g)).
IWAE (Burda, Grosse & Salakhutdinov 2016): log (1/K) sum_k p(a | z_k) p(z_k) / q(z_k | a),
z_k ~ q, a tighter bound that rises with K; it also estimates log p(a | s, g).
KL(pi || p(a | s, g)) of the guidance: DDPG's of pi~ = N(mu, policy_std^2), against a
moment-matched Gaussian of CVAE samples or by Monte Carlo; SAC's of its own policy by Monte
Carlo (`sampled_kl`); and the Q-filter that keeps the term where the critic prefers the prior.
"""

import distrax
import jax
import jax.numpy as jnp

from agents.cvae.networks import CVAENetworks, gaussian


def elbo_terms(params, networks: CVAENetworks, condition, action, key):
    """Per-example reconstruction log-likelihood and KL, each [B]."""
    q_mean, q_std = networks.encode(params, condition, action)
    z = q_mean + q_std * jax.random.normal(key, q_mean.shape)
    d_mean, d_std = networks.decode(params, condition, z)
    log_likelihood = gaussian(d_mean, d_std).log_prob(action)
    p_mean, p_std = networks.prior(params, condition)
    kl = gaussian(q_mean, q_std).kl_divergence(gaussian(p_mean, p_std))
    return log_likelihood, kl


def weighted_mean(values, weights):
    return jnp.sum(values * weights) / jnp.maximum(jnp.sum(weights), 1e-8)


def elbo_loss(params, networks, condition, action, weights, key, beta: float = 1.0):
    """-E_q[log p(a | z, s, g)] + beta KL(q || p), weighted mean over the batch.

    Args:
        condition: [B, C] normalised (observation, goal).
        action: [B, A].
        weights: [B] non-negative data weights (0 drops a transition).
    """
    log_likelihood, kl = elbo_terms(params, networks, condition, action, key)
    return weighted_mean(-log_likelihood + beta * kl, weights), (log_likelihood, kl)


def cvae_loss(config, networks, params, condition, action, weights, key):
    """The CVAE's training loss of `config.objective` and its metrics.

    Args:
        config: the `CVAEConfig` (`objective`, `beta`, `iwae_samples`).
        networks: the CVAE's `CVAENetworks`.
        condition: [B, C]. action: [B, A]. weights: [B] data weights.

    Returns:
        `(loss, metrics)`: the negative IWAE bound with the weighted mean IWAE estimate of
        log p(a | s, g) (`cvae/log_prob`), or the negative ELBO with its weighted mean
        reconstruction log-likelihood and KL (`cvae/reconstruction`, `cvae/kl`).
    """
    if config.objective == "iwae":
        value, log_prob = iwae_loss(
            params, networks, condition, action, weights, key, config.iwae_samples
        )
        return value, {"cvae/log_prob": weighted_mean(log_prob, weights)}
    value, (log_likelihood, kl) = elbo_loss(
        params, networks, condition, action, weights, key, config.beta
    )
    return value, {
        "cvae/reconstruction": weighted_mean(log_likelihood, weights),
        "cvae/kl": weighted_mean(kl, weights),
    }


def iwae_log_prob(params, networks, condition, action, key, num_samples: int):
    """The IWAE estimate of log p(a | s, g) with K = num_samples, [B]."""
    q_mean, q_std = networks.encode(params, condition, action)
    z = q_mean + q_std * jax.random.normal(key, (num_samples,) + q_mean.shape)  # [K, B, Z]
    posterior = gaussian(q_mean, q_std)
    p_mean, p_std = networks.prior(params, condition)
    prior = gaussian(p_mean, p_std)

    def log_weight(z_k):
        d_mean, d_std = networks.decode(params, condition, z_k)
        return (
            gaussian(d_mean, d_std).log_prob(action) + prior.log_prob(z_k) - posterior.log_prob(z_k)
        )

    log_weights = jax.vmap(log_weight)(z)  # [K, B]
    return jax.nn.logsumexp(log_weights, axis=0) - jnp.log(num_samples)


def iwae_loss(params, networks, condition, action, weights, key, num_samples: int):
    """Negative weighted IWAE bound."""
    log_prob = iwae_log_prob(params, networks, condition, action, key, num_samples)
    return weighted_mean(-log_prob, weights), log_prob


def sample_actions(params, networks: CVAENetworks, condition, key, num_samples: int):
    """Actions from p(a | s, g): z from the conditional prior, then the decoder, [M, B, A]."""
    prior_key, decoder_key = jax.random.split(key)
    p_mean, p_std = networks.prior(params, condition)
    z = p_mean + p_std * jax.random.normal(prior_key, (num_samples,) + p_mean.shape)
    d_mean, d_std = jax.vmap(lambda z_m: networks.decode(params, condition, z_m))(z)
    actions = d_mean + d_std * jax.random.normal(decoder_key, d_mean.shape)
    return jnp.clip(actions, -1.0, 1.0)


def gaussian_kl(mean_p, std_p, mean_q, std_q):
    """KL(N(mean_p, std_p^2) || N(mean_q, std_q^2)) for diagonal Gaussians, summed: [B]."""
    return distrax.MultivariateNormalDiag(mean_p, std_p).kl_divergence(
        distrax.MultivariateNormalDiag(mean_q, std_q)
    )


def moment_matched_kl(policy_mean, policy_std, cvae_samples, min_std: float = 1e-3):
    """KL(pi~ || N(m, v)) with m, v the per-dimension moments of CVAE samples [M, B, A].

    Differentiable in `policy_mean`; no gradient reaches the samples (the CVAE).
    """
    samples = jax.lax.stop_gradient(cvae_samples)
    mean = samples.mean(axis=0)
    std = jnp.maximum(samples.std(axis=0), min_std)
    return gaussian_kl(policy_mean, jnp.broadcast_to(policy_std, policy_mean.shape), mean, std)


def monte_carlo_kl(policy_mean, policy_std, log_prob_fn, key, num_samples: int):
    """E_{a ~ pi~}[log pi~(a) - log p(a | s, g)] from `num_samples` reparameterised samples.

    Args:
        policy_mean: [B, A] mu(s, g).
        policy_std: scalar or [A].
        log_prob_fn: `(actions [B, A], key) -> log p(a | s, g) [B]`, e.g. the IWAE estimate
            with the CVAE's parameters held fixed.
    """
    std = jnp.broadcast_to(policy_std, policy_mean.shape)
    keys = jax.random.split(key, num_samples + 1)
    noise = jax.random.normal(keys[0], (num_samples,) + policy_mean.shape)
    actions = policy_mean + std * noise  # [M, B, A]
    log_policy = jax.vmap(lambda a: gaussian(policy_mean, std).log_prob(a))(actions)
    log_prior = jax.vmap(log_prob_fn)(actions, keys[1:])
    return jnp.mean(log_policy - log_prior, axis=0)


def sampled_kl(policy, log_prob_fn, key, num_samples: int):
    """KL(pi || p) per state `[B]` of a distrax policy (SAC's tanh-Gaussian): the mean over
    `num_samples` reparameterised a_m ~ pi of log pi(a_m | s) - log p(a_m | s, g).

    Args:
        policy: pi(. | s, g), a distrax distribution of batch shape [B].
        log_prob_fn: `(actions [B, A], key) -> log p(a | s, g) [B]`, e.g. the IWAE estimate
            with the CVAE's parameters held fixed.
    """
    sample_key, prior_key = jax.random.split(key)
    actions, log_policy = policy.sample_and_log_prob(seed=sample_key, sample_shape=num_samples)
    log_prior = jax.vmap(log_prob_fn)(actions, jax.random.split(prior_key, num_samples))
    return jnp.mean(log_policy - log_prior, axis=0)


def q_filtered_mean(values, q_prior, q_actor):
    """The Q-filter of Nair et al. 2018 ("Overcoming Exploration in Reinforcement Learning with
    Demonstrations", eq. 5): a guidance term counts on a state only where the critic rates the
    prior's action above the actor's.

    Args:
        values: [B] the per-state term (here KL(pi~ || p)).
        q_prior: [B] Q(s, g, a_prior), the CVAE's mean action.
        q_actor: [B] Q(s, g, mu(s, g)).

    Returns:
        `(mean over all B states of the kept values (0 elsewhere), share of states kept)`; no
        gradient flows through the mask.
    """
    mask = jax.lax.stop_gradient((q_prior > q_actor).astype(values.dtype))
    return jnp.mean(mask * values), jnp.mean(mask)
