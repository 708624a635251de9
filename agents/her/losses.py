"""The critics' TD losses of every learner, as top-level pure functions through rlax.

HER's target clipping (Andrychowicz et al. 2017, baselines `ddpg.py`): with rewards in
[-1, 0] every return lies in [-1/(1 - gamma), 0], and so must the one-step targets.
"""

import jax
import jax.numpy as jnp
import rlax


def critic_target(reward, next_q, discount: float, clip_return: bool):
    """Clipped one-step targets.

    Args:
        reward: [B] rewards r_t.
        next_q: [B] the next state's value (DDPG: the target critic at (s_{t+1}, g,
            pi'(s_{t+1}, g)); SAC: its soft value).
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
