"""DDPG losses as top-level pure functions, through rlax and batched with vmap.

Critic: Lillicrap et al. 2016 (DDPG) with the HER target clipping of Andrychowicz et al. 2017
(baselines `ddpg.py`): target = clip(r + gamma * Q'(s', g, pi'(s', g)), -1/(1 - gamma), 0).
Actor: the deterministic policy gradient (Silver et al. 2014) plus an L2 penalty on actions.
"""

import jax
import jax.numpy as jnp
import rlax


def critic_target(reward, next_q, discount: float, clip_return: bool):
    """Clipped one-step targets.

    Args:
        reward: [B] rewards r_t.
        next_q: [B] target critic at (s_{t+1}, g, pi'(s_{t+1}, g)).
        discount: gamma.
        clip_return: clip to [-1/(1 - gamma), 0] (returns of -1/0 rewards live there).

    Returns:
        [B] targets, with no gradient.
    """
    target = reward + discount * next_q
    if clip_return:
        target = jnp.clip(target, -1.0 / (1.0 - discount), 0.0)
    return jax.lax.stop_gradient(target)


def critic_loss(q, target):
    """Mean squared TD error, mean((target - q)^2), as baselines' Q loss.

    Args:
        q: [B] critic values at (s_t, g, a_t).
        target: [B] targets from `critic_target`.
    """
    # rlax.td_learning with a zero discount turns a precomputed target into the TD error.
    zeros = jnp.zeros_like(q)
    td_error = jax.vmap(rlax.td_learning)(q, target, zeros, zeros)
    return 2.0 * jnp.mean(rlax.l2_loss(td_error))


def policy_loss(action, dq_da, action_l2: float, max_u: float):
    """DPG loss plus `action_l2 * mean((action / max_u)^2)`.

    Args:
        action: [B, A] pi(s, g) (differentiable in the actor's parameters).
        dq_da: [B, A] gradient of the critic w.r.t. the action at pi(s, g).

    Returns:
        Scalar; its gradient in the actor parameters equals that of
        -mean(Q(s, g, pi(s, g))) + action_l2 * mean((pi / max_u)^2).
    """
    dpg = jax.vmap(rlax.dpg_loss)(action, dq_da)  # [B, A] per-dimension 0.5 * dq_da^2
    return jnp.mean(jnp.sum(dpg, axis=-1)) + action_l2 * jnp.mean(jnp.square(action / max_u))
