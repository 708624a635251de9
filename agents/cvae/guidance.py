"""The KL guidance's weight alpha, shared by every learner: fixed, linearly decayed over
training cycles, jump-started toward a carried prior, or tuned toward a target divergence."""

import math

import jax
import jax.numpy as jnp

# Range of a tuned alpha (`cvae.kl_target`): 1e-4 to 100.
KL_LOG_ALPHA_RANGE = (math.log(1e-4), math.log(100.0))


def kl_weight(config, state):
    """alpha of the KL term: fixed, linearly decayed over cycles, falling from
    `kl_weight_start` to `kl_weight` where the CVAE is carried, or tuned (log_alpha).

    Args:
        config: the agent settings (`cvae`, `n_batches`).
        state: a learner state with `steps` (SGD steps) and `kl_log_alpha`.
    """
    cvae_config = config.cvae
    if cvae_config.kl_target is not None:
        return jnp.exp(state.kl_log_alpha)
    alpha = jnp.asarray(cvae_config.kl_weight, jnp.float32)
    cycles = _cycles(config, state)
    if cvae_config.kl_weight_decay_cycles:
        alpha = alpha * jnp.maximum(0.0, 1.0 - cycles / cvae_config.kl_weight_decay_cycles)
    if cvae_config.kl_weight_start is not None and cvae_config.init_from:
        left = jnp.maximum(0.0, 1.0 - cycles / cvae_config.kl_weight_start_cycles)
        alpha = alpha + (cvae_config.kl_weight_start - alpha) * left
    return alpha


def holding(config, state):
    """Whether a carried CVAE still keeps its parameters this cycle (`cvae.hold_cycles`): a
    scalar bool, or None where it never does (nothing carried, or no hold)."""
    cvae_config = config.cvae
    if not (cvae_config.hold_cycles and cvae_config.init_from):
        return None
    return _cycles(config, state) < cvae_config.hold_cycles


def _cycles(config, state):
    """The training cycles before this SGD step (a cycle is `n_batches` steps)."""
    return state.steps // config.n_batches


def tuned_log_alpha(log_alpha, kl, target: float, learning_rate: float):
    """One step of alpha's tuning toward a target KL (as SPiRL tunes its prior weight): up
    while the KL exceeds the target, down below it. The clip keeps alpha finite where the
    target is below the KL's floor (the part the policy cannot remove, e.g. pi~'s fixed std
    against the prior's spread)."""
    log_alpha = log_alpha + learning_rate * (jax.lax.stop_gradient(kl) - target)
    return jnp.clip(log_alpha, *KL_LOG_ALPHA_RANGE)


def kl_metrics_and_alpha(config, state, kl, alpha, kept, q_filtered: bool):
    """The KL's logged metrics, and the state with alpha tuned where `kl_target` is set."""
    cvae_config = config.cvae
    metrics = {"cvae/policy_kl": kl, "cvae/kl_weight": alpha}
    if q_filtered:
        metrics["cvae/q_filter_fraction"] = kept
    if cvae_config.kl_target is not None:
        log_alpha = tuned_log_alpha(
            state.kl_log_alpha, kl, cvae_config.kl_target, config.actor_learning_rate
        )
        state = state._replace(kl_log_alpha=log_alpha)
    return state, metrics
