"""Acting for SAC + HER rollouts: the behaviour policy samples pi(a | s, g) (SAC's own
exploration; the CVAE's variance scaling multiplies the Gaussian's std before the tanh), the
evaluation policy is its mode max_u * tanh(mean)."""

import jax
import jax.numpy as jnp

from agents.her.cvae_policy import cvae_noise_scale, with_prior_actions
from agents.her.preprocessing import preprocess


def gaussian(parts, params, observation, goal):
    """`(mean [B, A], log_std [B, A])` of the policy's Gaussian before the tanh."""
    inputs = preprocess(parts, params, observation, goal)
    return parts.networks.actor_apply(params.actor_params, inputs)


def evaluation_action(parts, params, observation, goal, key=None):
    """The deterministic policy max_u * tanh(mean(s, g)) `[B, A]` (evaluation, videos)."""
    del key
    mean, _ = gaussian(parts, params, observation, goal)
    return parts.config.max_u * jnp.tanh(mean)


def behaviour_action(parts, params, observation, goal, key):
    """A sample of pi(a | s, g), with the std scaled per state and dimension by the CVAE's
    spread where `variance_exploration` is on, and a `prior_eps` share of the actions drawn
    from the CVAE. `[B, A]` in [-max_u, max_u]."""
    config = parts.config
    mean, log_std = gaussian(parts, params, observation, goal)
    std = jnp.exp(log_std)
    if config.cvae.variance_exploration:
        sample_key, key = jax.random.split(key)
        std = std * cvae_noise_scale(parts, params, observation, goal, sample_key)
    prior_key = None
    if config.cvae.prior_eps > 0:
        prior_key, key = jax.random.split(key)
    action = config.max_u * jnp.tanh(mean + std * jax.random.normal(key, mean.shape))
    if prior_key is None:
        return action
    return with_prior_actions(parts, params, observation, goal, prior_key, action)
