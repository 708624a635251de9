"""Acting for DDPG + HER rollouts: the behaviour policy with its exploration (baselines
`ddpg.py` `get_actions`, with the CVAE's variance scaling) and the evaluation policy. Pure
functions of the learner's `Parts` and its `PolicyParams`; jit at the boundary. The CVAE alone
as a policy is shared by every learner (`agents.her.cvae_policy.cvae_action`)."""

import jax
import jax.numpy as jnp

from agents.her.cvae_policy import cvae_noise_scale, with_prior_actions
from agents.her.preprocessing import preprocess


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


def deterministic_action(parts, params, observation, goal):
    """mu(s, g) `[B, A]`."""
    inputs = preprocess(parts, params, observation, goal)
    return parts.networks.actor_apply(params.actor_params, inputs)


def evaluation_action(parts, params, observation, goal, key=None):
    """The deterministic policy mu(s, g) `[B, A]` (evaluation, videos)."""
    del key
    return deterministic_action(parts, params, observation, goal)


def behaviour_action(parts, params, observation, goal, key):
    """The collection policy: mu(s, g) with Gaussian noise and random actions (baselines),
    the noise (and optionally the random-action probability) scaled per state and dimension by
    the CVAE's spread where `variance_exploration` is on, and a `prior_eps` share of the
    actions drawn from the CVAE.

    Args:
        parts: the DDPG + HER learner's `Parts`. params: its `PolicyParams`.
        observation: [B, O]. goal: [B, G]. key: a JAX key.

    Returns:
        [B, A] actions in [-max_u, max_u].
    """
    config = parts.config
    cvae_config = config.cvae
    action = deterministic_action(parts, params, observation, goal)
    noise_eps, random_eps = config.noise_eps, config.random_eps
    if cvae_config.variance_exploration:
        sample_key, key = jax.random.split(key)
        scale = cvae_noise_scale(parts, params, observation, goal, sample_key)
        noise_eps = noise_eps * scale
        if cvae_config.scale_random_eps:
            random_eps = jnp.clip(random_eps * scale.mean(-1, keepdims=True), 0, 1)
    if cvae_config.prior_eps == 0:
        return explore(key, action, noise_eps, random_eps, config.max_u)
    prior_key, key = jax.random.split(key)
    action = explore(key, action, noise_eps, random_eps, config.max_u)
    return with_prior_actions(parts, params, observation, goal, prior_key, action)
