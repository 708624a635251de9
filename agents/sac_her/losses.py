"""SAC losses as top-level pure functions (Haarnoja et al. 2018a, b), with the HER target
clipping of Andrychowicz et al. 2017.

Critic target: clip(r + gamma * (min_i Q'_i(s', a') - temperature * log pi(a' | s')),
-1/(1 - gamma), 0), a' ~ pi(. | s'). Actor: E_{a ~ pi}[temperature * log pi(a | s) -
min_i Q_i(s, a)] (reparameterised). Temperature: -log(temperature) * (log pi + target entropy),
the form of Stable-Baselines3 (a gradient step on log temperature). The clip and the squared TD
error are every learner's (`agents.her.losses`); the KL to the CVAE is `agents.cvae.losses
.sampled_kl`.
"""

import jax
import jax.numpy as jnp

from agents.her import losses as her_losses


def critic_target(reward, next_q, next_log_prob, temperature, discount: float, clip_return: bool):
    """Clipped soft one-step targets `[B]`, with no gradient.

    Args:
        reward: [B]. next_q: [2, B] target critics at (s', a'), a' ~ pi(. | s').
        next_log_prob: [B] log pi(a' | s'). temperature: the entropy temperature.
    """
    soft_value = jnp.min(next_q, axis=0) - temperature * next_log_prob
    return her_losses.critic_target(reward, soft_value, discount, clip_return)


def critic_loss(q, target):
    """Sum over the two critics of mean((target - Q_i)^2). q: [2, B]; target: [B]."""
    return jnp.sum(jax.vmap(her_losses.critic_loss, in_axes=(0, None))(q, target))


def actor_loss(q, log_prob, temperature):
    """mean(temperature * log pi(a | s) - min_i Q_i(s, a)). q: [2, B]; log_prob: [B]."""
    return jnp.mean(temperature * log_prob - jnp.min(q, axis=0))


def temperature_loss(log_temperature, log_prob, target_entropy: float):
    """-mean(log temperature * (log pi + target entropy)): its gradient raises the
    temperature while the policy's entropy (-log pi) is below the target, lowers it above."""
    return -jnp.mean(log_temperature * jax.lax.stop_gradient(log_prob + target_entropy))
