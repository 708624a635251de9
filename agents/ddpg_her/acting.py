"""Exploration for DDPG + HER rollouts (baselines `ddpg.py` `get_actions`)."""

import jax
import jax.numpy as jnp


def explore(key, action, noise_eps, random_eps, max_u: float):
    """Gaussian noise then, with probability `random_eps`, a uniform random action.

    Args:
        key: a JAX key.
        action: [B, A] deterministic actions.
        noise_eps: noise std (times max_u): a scalar, or [B, A] for state-dependent noise.
        random_eps: probability of a random action: a scalar or [B, 1].

    Returns:
        [B, A] actions in [-max_u, max_u].
    """
    noise_key, mask_key, random_key = jax.random.split(key, 3)
    noisy = action + noise_eps * max_u * jax.random.normal(noise_key, action.shape)
    noisy = jnp.clip(noisy, -max_u, max_u)
    random_action = jax.random.uniform(random_key, action.shape, minval=-max_u, maxval=max_u)
    use_random = jax.random.uniform(mask_key, action.shape[:-1] + (1,)) < random_eps
    return jnp.where(use_random, random_action, noisy)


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
