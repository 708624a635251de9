"""Exploration for DDPG + HER rollouts (baselines `ddpg.py` `get_actions`)."""

import jax
import jax.numpy as jnp


def explore(key, action, noise_eps: float, random_eps: float, max_u: float):
    """Gaussian noise then, with probability `random_eps`, a uniform random action.

    Args:
        key: a JAX key.
        action: [B, A] deterministic actions.

    Returns:
        [B, A] actions in [-max_u, max_u].
    """
    noise_key, mask_key, random_key = jax.random.split(key, 3)
    noisy = action + noise_eps * max_u * jax.random.normal(noise_key, action.shape)
    noisy = jnp.clip(noisy, -max_u, max_u)
    random_action = jax.random.uniform(random_key, action.shape, minval=-max_u, maxval=max_u)
    use_random = jax.random.uniform(mask_key, action.shape[:-1] + (1,)) < random_eps
    return jnp.where(use_random, random_action, noisy)
