"""The CVAE p(a | s, g) as every learner acts with it: its mean action (the CVAE alone as a
policy, and the prior's action the Q-filter rates), its spread (the exploration scale of
`variance_exploration`) and its samples as behaviour actions (`prior_eps`). `params` is a
learner's `PolicyParams`."""

import jax
import jax.numpy as jnp

from agents.her.preprocessing import cvae_condition


def prior_action(parts, cvae_params, condition, key, samples=None):
    """The clipped mean of `kl_samples` actions drawn from p(a | s, g) (the mean the
    moment-matched KL pulls the actor toward), `[B, A]`; of `samples` `[M, B, A]` where
    they are drawn already."""
    config = parts.config
    if samples is None:
        samples = parts.cvae.sample(cvae_params, condition, key, config.cvae.kl_samples)
    return jnp.clip(jnp.mean(samples, axis=0), -config.max_u, config.max_u)


def cvae_action(parts, params, observation, goal, key):
    """The CVAE alone as a policy: its `prior_action` at (s, g), `[B, A]`."""
    condition = cvae_condition(parts, params, observation, goal)
    return prior_action(parts, params.cvae_params, condition, key)


def cvae_noise_scale(parts, params, observation, goal, key):
    """The CVAE's per-state, per-dimension exploration scale `[B, A]`:
    clip(sqrt(var / running mean var), low, high) of `exploration_samples` actions."""
    cvae_config = parts.config.cvae
    condition = cvae_condition(parts, params, observation, goal)
    samples = parts.cvae.sample(params.cvae_params, condition, key, cvae_config.exploration_samples)
    return variance_noise_scale(samples, params.cvae_variance_mean, cvae_config.noise_scale_range)


def variance_noise_scale(cvae_samples, variance_mean, scale_range):
    """Noise scale from the CVAE's spread: clip(sqrt(var / running mean var), low, high).

    Args:
        cvae_samples: [M, B, A] actions sampled from p(a | s, g).
        variance_mean: [A] running mean of that variance over training batches.
        scale_range: (low, high).

    Returns:
        [B, A] multipliers of the exploration noise: above 1 where the CVAE is unsure or the
        good actions are spread, below 1 where it is sure.
    """
    variance = jnp.var(cvae_samples, axis=0)
    scale = jnp.sqrt(variance / jnp.maximum(variance_mean, 1e-8))
    return jnp.clip(scale, *scale_range)


def with_prior_actions(parts, params, observation, goal, key, action):
    """`action` `[B, A]` with each row replaced, with probability `cvae.prior_eps`, by one
    sample of p(a | s, g) (clipped to the action range): the prior as an explorer."""
    config = parts.config
    sample_key, mask_key = jax.random.split(key)
    condition = cvae_condition(parts, params, observation, goal)
    prior = parts.cvae.sample(params.cvae_params, condition, sample_key, 1)[0]
    use_prior = jax.random.uniform(mask_key, action.shape[:-1] + (1,)) < config.cvae.prior_eps
    return jnp.where(use_prior, jnp.clip(prior, -config.max_u, config.max_u), action)
