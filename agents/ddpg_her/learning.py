"""The DDPG + HER learner: a TrainingState and pure functions over it.

`make_learner(config, goal_spec)` returns the functions; nothing is jitted here (jit at the
boundary, `experiments.loop`), so tests run them jitted and not. One training cycle is
`n_batches` x (HER sample from the device-resident replay + SGD step) in a `lax.scan`, then one
Polyak update of the targets, as in baselines.
"""

import dataclasses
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
from agents.ddpg_her.networks import make_networks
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


def make_learner(config: DDPGConfig, goal_spec: GoalSpec) -> Learner:
    """Builds the learner's pure functions for a task's GoalSpec."""
    config.validate()
    networks = make_networks(config, goal_spec.action_dim)
    discount = config.discount(goal_spec.episode_length)
    cvae_config = config.cvae
    condition_dim = goal_spec.observation_dim + goal_spec.goal_dim
    cvae = (
        make_cvae(cvae_config, condition_dim, goal_spec.action_dim) if cvae_config.enabled else None
    )
    use_kl = cvae is not None and cvae_config.kl_weight > 0
    actor_optimizer = optax.adam(config.actor_learning_rate)
    critic_optimizer = optax.adam(config.critic_learning_rate)

    def normalise(observation_stats, goal_stats, observation, goal):
        clip, eps = config.clip_obs, config.norm_eps
        observation = normalization.normalize(
            observation_stats, jnp.clip(observation, -clip, clip), eps, config.norm_clip
        )
        goal = normalization.normalize(
            goal_stats, jnp.clip(goal, -clip, clip), eps, config.norm_clip
        )
        return jnp.concatenate([observation, goal], axis=-1)

    def preprocess(params, observation, goal):
        return normalise(params.observation_stats, params.goal_stats, observation, goal)

    def cvae_condition(params, observation, goal):
        if params.cvae_stats is None:
            return preprocess(params, observation, goal)
        return normalise(*params.cvae_stats, observation, goal)

    def policy(params: PolicyParams, observation, goal):
        return networks.actor_apply(params.actor_params, preprocess(params, observation, goal))

    def init(key) -> TrainingState:
        actor_key, critic_key, state_key = jax.random.split(key, 3)
        inputs = jnp.zeros((1, goal_spec.observation_dim + goal_spec.goal_dim))
        actor_params = networks.actor_init(actor_key, inputs)
        critic_params = networks.critic_init(
            critic_key, inputs, jnp.zeros((1, goal_spec.action_dim))
        )
        return TrainingState(
            actor_params=actor_params,
            critic_params=critic_params,
            target_actor_params=actor_params,
            target_critic_params=critic_params,
            actor_opt_state=actor_optimizer.init(actor_params),
            critic_opt_state=critic_optimizer.init(critic_params),
            observation_stats=normalization.init_statistics(goal_spec.observation_dim),
            goal_stats=normalization.init_statistics(goal_spec.goal_dim),
            key=state_key,
            steps=jnp.zeros((), jnp.int32),
            cvae_state=None if cvae is None else cvae.init(jax.random.fold_in(key, 7)),
            kl_log_alpha=(
                jnp.log(jnp.asarray(max(cvae_config.kl_weight, 1e-8), jnp.float32))
                if use_kl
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

    def kl_term(cvae_params, condition, policy_mean, key):
        """KL(pi~ || p(a | s, g)) per example [B]; the CVAE gets no gradient."""
        cvae_params = jax.lax.stop_gradient(cvae_params)
        std = cvae_config.policy_std
        if cvae_config.kl_estimator == "moment":
            samples = cvae.sample(cvae_params, condition, key, cvae_config.kl_samples)
            return cvae_losses.moment_matched_kl(policy_mean, std, samples)

        def log_prob(actions, sample_key):
            return cvae.log_prob(cvae_params, condition, actions, sample_key)

        return cvae_losses.monte_carlo_kl(policy_mean, std, log_prob, key, cvae_config.kl_samples)

    def sgd_step(state: TrainingState, batch: Transitions, cvae_weights=None):
        params = policy_params(state)
        key, cvae_key, kl_key = jax.random.split(state.key, 3)
        state = state._replace(key=key)
        inputs = preprocess(params, batch.observation, batch.goal)
        next_inputs = preprocess(params, batch.next_observation, batch.goal)
        next_action = networks.actor_apply(state.target_actor_params, next_inputs)
        next_q = networks.critic_apply(state.target_critic_params, next_inputs, next_action)
        target = losses.critic_target(batch.reward, next_q, discount, config.clip_return)

        def critic_loss_fn(critic_params):
            q = networks.critic_apply(critic_params, inputs, batch.action)
            return losses.critic_loss(q, target), q

        # The CVAE's rows: the first `cvae.batch_size` of the random batch (all by default).
        rows = slice(None, cvae_config.batch_size)
        condition = jax.lax.stop_gradient(
            inputs[rows]
            if state.cvae_stats is None
            else cvae_condition(state, batch.observation[rows], batch.goal[rows])
        )
        alpha = kl_weight(config, state) if use_kl else 0.0
        q_filter = None
        if use_kl and cvae_config.q_filter:
            # The critic compares the CVAE's mean action with the actor's current one; states
            # where the prior is not better get no KL (no gradient through the comparison).
            filter_key = jax.random.fold_in(kl_key, 1)
            prior_samples = cvae.sample(
                jax.lax.stop_gradient(state.cvae_state.params),
                condition,
                filter_key,
                cvae_config.kl_samples,
            )
            prior_action = jnp.clip(jnp.mean(prior_samples, axis=0), -config.max_u, config.max_u)
            actor_action = networks.actor_apply(state.actor_params, inputs[rows])
            q_filter = (
                networks.critic_apply(state.critic_params, inputs[rows], prior_action),
                networks.critic_apply(state.critic_params, inputs[rows], actor_action),
            )

        def actor_loss_fn(actor_params):
            action = networks.actor_apply(actor_params, inputs)

            def q_sum(a):
                return jnp.sum(networks.critic_apply(state.critic_params, inputs, a))

            q_policy, dq_da = jax.value_and_grad(q_sum)(action)
            loss = losses.policy_loss(action, dq_da, config.action_l2, config.max_u)
            kl, kept = jnp.zeros(()), jnp.ones(())
            if use_kl:
                per_state = kl_term(state.cvae_state.params, condition, action[rows], kl_key)
                kl = jnp.mean(per_state)
                term = kl
                if q_filter is not None:
                    term, kept = cvae_losses.q_filtered_mean(per_state, *q_filter)
                loss = loss + alpha * term
            # Actions pinned at the tanh's bounds pass (almost) no gradient back to the actor.
            saturated = jnp.mean(jnp.abs(action) > SATURATED * config.max_u, axis=0)
            return loss, (q_policy / action.shape[0], kl, kept, saturated)

        (critic_loss, q), critic_grads = jax.value_and_grad(critic_loss_fn, has_aux=True)(
            state.critic_params
        )
        (actor_loss, (q_policy, kl, kept, saturated)), actor_grads = jax.value_and_grad(
            actor_loss_fn, has_aux=True
        )(state.actor_params)
        critic_updates, critic_opt_state = critic_optimizer.update(
            critic_grads, state.critic_opt_state
        )
        actor_updates, actor_opt_state = actor_optimizer.update(actor_grads, state.actor_opt_state)
        state = state._replace(
            critic_params=optax.apply_updates(state.critic_params, critic_updates),
            actor_params=optax.apply_updates(state.actor_params, actor_updates),
            critic_opt_state=critic_opt_state,
            actor_opt_state=actor_opt_state,
            steps=state.steps + 1,
        )
        metrics = {
            "loss/critic": critic_loss,
            "loss/actor": actor_loss,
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
        if use_kl:
            metrics.update({"cvae/policy_kl": kl, "cvae/kl_weight": alpha})
            if q_filter is not None:
                metrics["cvae/q_filter_fraction"] = kept
            if cvae_config.kl_target is not None:
                # As SPiRL: raise alpha while the KL exceeds its target, lower it below. The
                # clip keeps alpha finite where the target is below the KL's floor (the part of
                # the KL that mu cannot remove: pi~'s fixed std against the prior's spread).
                log_alpha = state.kl_log_alpha + config.actor_learning_rate * (
                    jax.lax.stop_gradient(kl) - cvae_config.kl_target
                )
                log_alpha = jnp.clip(log_alpha, *KL_LOG_ALPHA_RANGE)
                state = state._replace(kl_log_alpha=log_alpha)
        return state, metrics

    def target_update(state: TrainingState) -> TrainingState:
        step = 1.0 - config.polyak
        return state._replace(
            target_actor_params=optax.incremental_update(
                state.actor_params, state.target_actor_params, step
            ),
            target_critic_params=optax.incremental_update(
                state.critic_params, state.target_critic_params, step
            ),
        )

    def train_cycle(state: TrainingState, replay: ReplayState):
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
            if cvae is not None:
                weights = cvae_data.transition_weights(
                    cvae_config,
                    replay.episodes,
                    batch.episode,
                    batch.step,
                    batch.goal,
                    goal_spec.success_fn,
                    goal_spec.reward_fn,
                    discount,
                )
            return sgd_step(carry._replace(key=key), batch, weights)

        state, metrics = jax.lax.scan(body, state, None, length=config.n_batches)
        return target_update(state), jax.tree.map(jnp.mean, metrics)

    def update_normalizer(state: TrainingState, episodes: Episodes) -> TrainingState:
        # As baselines: statistics come from HER-relabelled samples of the new episodes.
        count, length = episodes.action.shape[:2]
        key, sample_key = jax.random.split(state.key)
        batch = her.sample_from_episodes(
            sample_key,
            episodes,
            count * length,
            config.replay_strategy,
            config.future_p,
            goal_spec.reward_fn,
        )
        clip = config.clip_obs
        return state._replace(
            key=key,
            observation_stats=normalization.update(
                state.observation_stats, jnp.clip(batch.observation, -clip, clip)
            ),
            goal_stats=normalization.update(state.goal_stats, jnp.clip(batch.goal, -clip, clip)),
        )

    return Learner(
        init=init,
        preprocess=preprocess,
        cvae_condition=cvae_condition,
        policy=policy,
        sgd_step=sgd_step,
        train_cycle=train_cycle,
        update_normalizer=update_normalizer,
        target_update=target_update,
        config=config,
        goal_spec=goal_spec,
        cvae=cvae,
    )
