"""Acting for DDPG + HER rollouts: the behaviour policy with its exploration (baselines
`ddpg.py` `get_actions`, with the CVAE's variance scaling), the evaluation policy, and the CVAE
alone as a policy. Pure functions of a `Learner` and its `PolicyParams`; jit at the boundary."""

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


def evaluation_action(learner, params, observation, goal, key=None):
    """The deterministic policy mu(s, g) `[B, A]` (evaluation, videos)."""
    del key
    return learner.policy(params, observation, goal)


def behaviour_action(learner, params, observation, goal, key):
    """The collection policy: mu(s, g) with Gaussian noise and random actions (baselines),
    the noise (and optionally the random-action probability) scaled per state and dimension by
    the CVAE's spread where `variance_exploration` is on.

    Args:
        learner: a DDPG + HER `Learner`. params: its `PolicyParams`.
        observation: [B, O]. goal: [B, G]. key: a JAX key.

    Returns:
        [B, A] actions in [-max_u, max_u].
    """
    config = learner.config
    cvae_config = config.cvae
    action = learner.policy(params, observation, goal)
    noise_eps, random_eps = config.noise_eps, config.random_eps
    if cvae_config.variance_exploration:
        sample_key, key = jax.random.split(key)
        condition = learner.cvae_condition(params, observation, goal)
        samples = learner.cvae.sample(
            params.cvae_params, condition, sample_key, cvae_config.exploration_samples
        )
        scale = variance_noise_scale(
            samples, params.cvae_variance_mean, cvae_config.noise_scale_range
        )
        noise_eps = noise_eps * scale
        if cvae_config.scale_random_eps:
            random_eps = jnp.clip(random_eps * scale.mean(-1, keepdims=True), 0, 1)
    return explore(key, action, noise_eps, random_eps, config.max_u)


def cvae_action(learner, params, observation, goal, key):
    """The CVAE alone as a policy: the mean of `kl_samples` actions drawn from p(a | s, g)
    (the mean the moment-matched KL pulls the actor toward), `[B, A]`."""
    config = learner.config
    condition = learner.cvae_condition(params, observation, goal)
    samples = learner.cvae.sample(params.cvae_params, condition, key, config.cvae.kl_samples)
    return jnp.clip(jnp.mean(samples, axis=0), -config.max_u, config.max_u)
