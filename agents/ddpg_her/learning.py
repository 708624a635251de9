"""The DDPG + HER learner: a TrainingState and pure functions over it.

`make_learner(config, goal_spec)` returns the functions; nothing is jitted here (jit at the
boundary, `experiments.loop`), so tests run them jitted and not. One training cycle is
`n_batches` x (HER sample from the device-resident replay + SGD step) in a `lax.scan`, then one
Polyak update of the targets, as in baselines.
"""

import dataclasses
import functools
import math
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax

from agents import normalization
from agents.cvae import data as cvae_data
from agents.cvae import losses as cvae_losses
from agents.cvae.learning import CVAE, CVAEState, make_cvae
from agents.ddpg_her import her, losses
from agents.ddpg_her.config import DDPGConfig
from agents.ddpg_her.networks import Networks, make_networks
from agents.ddpg_her.replay import ReplayState
from agents.types import Episodes, Transitions
from tasks.common.goals import GoalSpec


class TrainingState(NamedTuple):
    """Everything the learner carries from one step to the next."""

    actor_params: dict
    critic_params: dict
    target_actor_params: dict
    target_critic_params: dict
    actor_opt_state: optax.OptState
    critic_opt_state: optax.OptState
    observation_stats: normalization.RunningStatistics
    goal_stats: normalization.RunningStatistics
    key: jax.Array
    steps: jax.Array
    cvae_state: CVAEState | None = None
    kl_log_alpha: jax.Array | None = None
    # A carried-over CVAE keeps the normaliser statistics it was trained with (observation,
    # goal); None: its conditions use the run's own statistics.
    cvae_stats: tuple | None = None


class PolicyParams(NamedTuple):
    """What acting needs: the actor, the normaliser statistics and (if it guides) the CVAE."""

    actor_params: dict
    observation_stats: normalization.RunningStatistics
    goal_stats: normalization.RunningStatistics
    cvae_params: dict | None = None
    cvae_variance_mean: jax.Array | None = None
    cvae_stats: tuple | None = None


@dataclasses.dataclass(frozen=True)
class Learner:
    """Pure functions of the DDPG + HER learner.

    Attributes:
        init: `key -> TrainingState`.
        preprocess: `(params, observation [B, O], goal [B, G]) -> inputs [B, O + G]`.
        cvae_condition: as `preprocess`, with the CVAE's own statistics where it has them.
        policy: `(PolicyParams, observation [B, O], goal [B, G]) -> action [B, A]`.
        sgd_step: `(state, Transitions) -> (state, metrics)`.
        train_cycle: `(state, ReplayState) -> (state, metrics)`.
        update_normalizer: `(state, Episodes) -> state`, from relabelled samples.
        target_update: `state -> state`, one Polyak step.
    """

    init: Callable
    preprocess: Callable
    cvae_condition: Callable
    policy: Callable
    sgd_step: Callable
    train_cycle: Callable
    update_normalizer: Callable
    target_update: Callable
    config: DDPGConfig
    goal_spec: GoalSpec
    cvae: CVAE | None = None
    parts: "Parts | None" = None


def policy_params(state: TrainingState) -> PolicyParams:
    cvae = state.cvae_state
    return PolicyParams(
        state.actor_params,
        state.observation_stats,
        state.goal_stats,
        None if cvae is None else cvae.params,
        None if cvae is None else cvae.variance_mean,
        state.cvae_stats,
    )


# |action| above this fraction of max_u counts as saturated (`actor/saturated_fraction`).
SATURATED = 0.99

# Range of a tuned alpha (`cvae.kl_target`): 1e-4 to 100.
KL_LOG_ALPHA_RANGE = (math.log(1e-4), math.log(100.0))


def kl_weight(config: DDPGConfig, state: TrainingState):
    """alpha of the KL term: fixed, linearly decayed over cycles, or tuned (log_alpha)."""
    cvae_config = config.cvae
    if cvae_config.kl_target is not None:
        return jnp.exp(state.kl_log_alpha)
    alpha = jnp.asarray(cvae_config.kl_weight, jnp.float32)
    if cvae_config.kl_weight_decay_cycles:
        cycles = state.steps // config.n_batches
        alpha = alpha * jnp.maximum(0.0, 1.0 - cycles / cvae_config.kl_weight_decay_cycles)
    return alpha


@dataclasses.dataclass(frozen=True)
class Parts:
    """What the learner's functions are built from (fixed for a run): its settings, the
    task's GoalSpec, the networks, the optimisers and the CVAE (or None)."""

    config: DDPGConfig
    goal_spec: GoalSpec
    networks: Networks
    actor_optimizer: optax.GradientTransformation
    critic_optimizer: optax.GradientTransformation
    discount: float
    cvae: CVAE | None

    @property
    def use_kl(self) -> bool:
        return self.cvae is not None and self.config.cvae.kl_weight > 0


def make_parts(config: DDPGConfig, goal_spec: GoalSpec) -> Parts:
    """Builds the networks, optimisers and CVAE of a run."""
    config.validate()
    cvae_config = config.cvae
    condition_dim = goal_spec.observation_dim + goal_spec.goal_dim
    cvae = (
        make_cvae(cvae_config, condition_dim, goal_spec.action_dim) if cvae_config.enabled else None
    )
    return Parts(
        config=config,
        goal_spec=goal_spec,
        networks=make_networks(config, goal_spec.action_dim),
        actor_optimizer=optax.adam(config.actor_learning_rate),
        critic_optimizer=optax.adam(config.critic_learning_rate),
        discount=config.discount(goal_spec.episode_length),
        cvae=cvae,
    )


def normalise(config: DDPGConfig, observation_stats, goal_stats, observation, goal):
    """Clipped, normalised `[observation, goal]`: `[B, O + G]` (baselines' preprocessing)."""
    clip, eps = config.clip_obs, config.norm_eps
    observation = normalization.normalize(
        observation_stats, jnp.clip(observation, -clip, clip), eps, config.norm_clip
    )
    goal = normalization.normalize(goal_stats, jnp.clip(goal, -clip, clip), eps, config.norm_clip)
    return jnp.concatenate([observation, goal], axis=-1)


def preprocess(parts: Parts, params, observation, goal):
    """The actor's and critic's input from the run's own normaliser statistics."""
    return normalise(parts.config, params.observation_stats, params.goal_stats, observation, goal)


def cvae_condition(parts: Parts, params, observation, goal):
    """The CVAE's condition: with a carried-over CVAE's own statistics where it has them."""
    if params.cvae_stats is None:
        return preprocess(parts, params, observation, goal)
    return normalise(parts.config, *params.cvae_stats, observation, goal)


def policy(parts: Parts, params: PolicyParams, observation, goal):
    """The deterministic policy mu(s, g): `[B, A]`."""
    return parts.networks.actor_apply(
        params.actor_params, preprocess(parts, params, observation, goal)
    )


def init(parts: Parts, key) -> TrainingState:
    """A fresh TrainingState."""
    config, goal_spec, networks, cvae = parts.config, parts.goal_spec, parts.networks, parts.cvae
    cvae_config = config.cvae
    actor_key, critic_key, state_key = jax.random.split(key, 3)
    inputs = jnp.zeros((1, goal_spec.observation_dim + goal_spec.goal_dim))
    actor_params = networks.actor_init(actor_key, inputs)
    critic_params = networks.critic_init(critic_key, inputs, jnp.zeros((1, goal_spec.action_dim)))
    return TrainingState(
        actor_params=actor_params,
        critic_params=critic_params,
        target_actor_params=actor_params,
        target_critic_params=critic_params,
        actor_opt_state=parts.actor_optimizer.init(actor_params),
        critic_opt_state=parts.critic_optimizer.init(critic_params),
        observation_stats=normalization.init_statistics(goal_spec.observation_dim),
        goal_stats=normalization.init_statistics(goal_spec.goal_dim),
        key=state_key,
        steps=jnp.zeros((), jnp.int32),
        cvae_state=None if cvae is None else cvae.init(jax.random.fold_in(key, 7)),
        kl_log_alpha=(
            jnp.log(jnp.asarray(max(cvae_config.kl_weight, 1e-8), jnp.float32))
            if parts.use_kl
            else None
        ),
        cvae_stats=(
            (
                normalization.init_statistics(goal_spec.observation_dim),
                normalization.init_statistics(goal_spec.goal_dim),
            )
            if cvae is not None and cvae_config.init_from
            else None
        ),
    )


def policy_kl(parts: Parts, cvae_params, condition, policy_mean, key):
    """KL(pi~ || p(a | s, g)) per example `[B]`, pi~ = N(mu, policy_std^2); the CVAE gets no
    gradient. Estimators: closed form against a moment-matched Gaussian of CVAE samples, or
    Monte Carlo with log p from the IWAE bound."""
    cvae, cvae_config = parts.cvae, parts.config.cvae
    cvae_params = jax.lax.stop_gradient(cvae_params)
    std = cvae_config.policy_std
    if cvae_config.kl_estimator == "moment":
        samples = cvae.sample(cvae_params, condition, key, cvae_config.kl_samples)
        return cvae_losses.moment_matched_kl(policy_mean, std, samples)

    def log_prob(actions, sample_key):
        return cvae.log_prob(cvae_params, condition, actions, sample_key)

    return cvae_losses.monte_carlo_kl(policy_mean, std, log_prob, key, cvae_config.kl_samples)


def q_filter_values(parts: Parts, state: TrainingState, inputs, condition, key):
    """`(Q(s, g, a_cvae), Q(s, g, mu(s, g)))` `[B]` of the Q-filter: the critic's rating of
    the CVAE's mean action (of `kl_samples` samples) and of the actor's current action."""
    config, networks = parts.config, parts.networks
    prior_samples = parts.cvae.sample(
        jax.lax.stop_gradient(state.cvae_state.params), condition, key, config.cvae.kl_samples
    )
    prior_action = jnp.clip(jnp.mean(prior_samples, axis=0), -config.max_u, config.max_u)
    actor_action = networks.actor_apply(state.actor_params, inputs)
    return (
        networks.critic_apply(state.critic_params, inputs, prior_action),
        networks.critic_apply(state.critic_params, inputs, actor_action),
    )


def critic_target(parts: Parts, state: TrainingState, next_inputs, reward):
    """The clipped TD target `[B]` from the target networks (baselines' HER target)."""
    networks = parts.networks
    next_action = networks.actor_apply(state.target_actor_params, next_inputs)
    next_q = networks.critic_apply(state.target_critic_params, next_inputs, next_action)
    return losses.critic_target(reward, next_q, parts.discount, parts.config.clip_return)


def actor_loss(
    parts: Parts,
    actor_params,
    state: TrainingState,
    inputs,
    condition,
    alpha,
    kl_key,
    q_filter=None,
):
    """The actor's loss: -Q + action L2 (baselines), plus alpha x the policy KL to the CVAE
    on the CVAE's rows (Q-filtered where `q_filter` gives the critic's two ratings).

    Returns:
        `(loss, (mean Q of the policy, policy KL, share kept by the Q-filter, saturated [A]))`.
    """
    config, networks = parts.config, parts.networks
    rows = slice(None, config.cvae.batch_size)
    action = networks.actor_apply(actor_params, inputs)

    def q_sum(a):
        return jnp.sum(networks.critic_apply(state.critic_params, inputs, a))

    q_policy, dq_da = jax.value_and_grad(q_sum)(action)
    loss = losses.policy_loss(action, dq_da, config.action_l2, config.max_u)
    kl, kept = jnp.zeros(()), jnp.ones(())
    if parts.use_kl:
        per_state = policy_kl(parts, state.cvae_state.params, condition, action[rows], kl_key)
        kl = jnp.mean(per_state)
        term = kl
        if q_filter is not None:
            term, kept = cvae_losses.q_filtered_mean(per_state, *q_filter)
        loss = loss + alpha * term
    # Actions pinned at the tanh's bounds pass (almost) no gradient back to the actor.
    saturated = jnp.mean(jnp.abs(action) > SATURATED * config.max_u, axis=0)
    return loss, (q_policy / action.shape[0], kl, kept, saturated)


def tuned_log_alpha(log_alpha, kl, target: float, learning_rate: float):
    """One step of alpha's tuning toward a target KL (as SPiRL tunes its prior weight): up
    while the KL exceeds the target, down below it. The clip keeps alpha finite where the
    target is below the KL's floor (the part mu cannot remove: pi~'s fixed std against the
    prior's spread)."""
    log_alpha = log_alpha + learning_rate * (jax.lax.stop_gradient(kl) - target)
    return jnp.clip(log_alpha, *KL_LOG_ALPHA_RANGE)


def sgd_step(parts: Parts, state: TrainingState, batch: Transitions, cvae_weights=None):
    """One SGD step of the critic, the actor and (if any) the CVAE on one HER batch.

    Returns:
        `(state, metrics)`.
    """
    config, networks, cvae = parts.config, parts.networks, parts.cvae
    cvae_config = config.cvae
    params = policy_params(state)
    key, cvae_key, kl_key = jax.random.split(state.key, 3)
    state = state._replace(key=key)
    inputs = preprocess(parts, params, batch.observation, batch.goal)
    next_inputs = preprocess(parts, params, batch.next_observation, batch.goal)
    target = critic_target(parts, state, next_inputs, batch.reward)

    def critic_loss_fn(critic_params):
        q = networks.critic_apply(critic_params, inputs, batch.action)
        return losses.critic_loss(q, target), q

    # The CVAE's rows: the first `cvae.batch_size` of the random batch (all by default).
    rows = slice(None, cvae_config.batch_size)
    condition = jax.lax.stop_gradient(
        inputs[rows]
        if state.cvae_stats is None
        else cvae_condition(parts, state, batch.observation[rows], batch.goal[rows])
    )
    alpha = kl_weight(config, state) if parts.use_kl else 0.0
    q_filter = None
    if parts.use_kl and cvae_config.q_filter:
        # States where the critic does not rate the prior's action higher get no KL.
        q_filter = q_filter_values(
            parts, state, inputs[rows], condition, jax.random.fold_in(kl_key, 1)
        )

    (critic_loss, q), critic_grads = jax.value_and_grad(critic_loss_fn, has_aux=True)(
        state.critic_params
    )
    (loss_actor, (q_policy, kl, kept, saturated)), actor_grads = jax.value_and_grad(
        actor_loss, argnums=1, has_aux=True
    )(parts, state.actor_params, state, inputs, condition, alpha, kl_key, q_filter)
    critic_updates, critic_opt_state = parts.critic_optimizer.update(
        critic_grads, state.critic_opt_state
    )
    actor_updates, actor_opt_state = parts.actor_optimizer.update(
        actor_grads, state.actor_opt_state
    )
    state = state._replace(
        critic_params=optax.apply_updates(state.critic_params, critic_updates),
        actor_params=optax.apply_updates(state.actor_params, actor_updates),
        critic_opt_state=critic_opt_state,
        actor_opt_state=actor_opt_state,
        steps=state.steps + 1,
    )
    metrics = {
        "loss/critic": critic_loss,
        "loss/actor": loss_actor,
        "q/mean": jnp.mean(q),
        "q/policy": q_policy,
        "q/target": jnp.mean(target),
        # Fraction of the batch whose action is within 1% of max_u, in its most saturated
        # dimension: near 1, the actor is stuck at its bounds.
        "actor/saturated_fraction": jnp.max(saturated),
        "her/relabelled_fraction": jnp.mean(batch.relabelled.astype(jnp.float32)),
        "her/reward": jnp.mean(batch.reward),
    }
    if cvae is not None:
        weights = jnp.ones_like(batch.reward) if cvae_weights is None else cvae_weights
        cvae_state, cvae_metrics = cvae.train_step(
            state.cvae_state, condition, batch.action[rows], weights[rows], cvae_key
        )
        state = state._replace(cvae_state=cvae_state)
        metrics.update(cvae_metrics)
        metrics.update(cvae_data.kept_fractions(weights[rows], batch.relabelled[rows]))
    if parts.use_kl:
        metrics.update({"cvae/policy_kl": kl, "cvae/kl_weight": alpha})
        if q_filter is not None:
            metrics["cvae/q_filter_fraction"] = kept
        if cvae_config.kl_target is not None:
            log_alpha = tuned_log_alpha(
                state.kl_log_alpha, kl, cvae_config.kl_target, config.actor_learning_rate
            )
            state = state._replace(kl_log_alpha=log_alpha)
    return state, metrics


def target_update(parts: Parts, state: TrainingState) -> TrainingState:
    """One Polyak step of the target networks (once per cycle, as baselines)."""
    step = 1.0 - parts.config.polyak
    return state._replace(
        target_actor_params=optax.incremental_update(
            state.actor_params, state.target_actor_params, step
        ),
        target_critic_params=optax.incremental_update(
            state.critic_params, state.target_critic_params, step
        ),
    )


def train_cycle(parts: Parts, state: TrainingState, replay: ReplayState):
    """`n_batches` x (HER sample from the replay + CVAE weights + SGD step) in a `lax.scan`,
    then one target update.

    Returns:
        `(state, metrics averaged over the cycle)`.
    """
    config, goal_spec = parts.config, parts.goal_spec

    def body(carry, _):
        key, sample_key = jax.random.split(carry.key)
        batch = her.sample_transitions(
            sample_key,
            replay,
            config.batch_size,
            config.replay_strategy,
            config.future_p,
            goal_spec.reward_fn,
        )
        weights = None
        if parts.cvae is not None:
            weights = cvae_data.transition_weights(
                config.cvae,
                replay.episodes,
                batch.episode,
                batch.step,
                batch.goal,
                goal_spec.success_fn,
                goal_spec.reward_fn,
                parts.discount,
            )
        return sgd_step(parts, carry._replace(key=key), batch, weights)

    state, metrics = jax.lax.scan(body, state, None, length=config.n_batches)
    return target_update(parts, state), jax.tree.map(jnp.mean, metrics)


def update_normalizer(parts: Parts, state: TrainingState, episodes: Episodes) -> TrainingState:
    """The normaliser statistics updated from HER-relabelled samples of the new episodes (as
    baselines)."""
    config = parts.config
    count, length = episodes.action.shape[:2]
    key, sample_key = jax.random.split(state.key)
    batch = her.sample_from_episodes(
        sample_key,
        episodes,
        count * length,
        config.replay_strategy,
        config.future_p,
        parts.goal_spec.reward_fn,
    )
    clip = config.clip_obs
    return state._replace(
        key=key,
        observation_stats=normalization.update(
            state.observation_stats, jnp.clip(batch.observation, -clip, clip)
        ),
        goal_stats=normalization.update(state.goal_stats, jnp.clip(batch.goal, -clip, clip)),
    )


def make_learner(config: DDPGConfig, goal_spec: GoalSpec) -> Learner:
    """The learner's pure functions for a task's GoalSpec (the top-level functions above,
    bound to this run's `Parts`)."""
    parts = make_parts(config, goal_spec)
    bind = functools.partial
    return Learner(
        init=bind(init, parts),
        preprocess=bind(preprocess, parts),
        cvae_condition=bind(cvae_condition, parts),
        policy=bind(policy, parts),
        sgd_step=bind(sgd_step, parts),
        train_cycle=bind(train_cycle, parts),
        update_normalizer=bind(update_normalizer, parts),
        target_update=bind(target_update, parts),
        config=config,
        goal_spec=goal_spec,
        cvae=parts.cvae,
        parts=parts,
    )
