"""DDPG's actor loss as a top-level pure function, through rlax and batched with vmap.

Actor: the deterministic policy gradient (Silver et al. 2014) plus an L2 penalty on actions
(baselines `ddpg.py`). The critic's clipped TD target and loss (Lillicrap et al. 2016 with
HER's clipping) are every learner's: `agents.her.losses`.
"""

import jax
import jax.numpy as jnp
import rlax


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
