"""The DDPG + HER learner: a TrainingState and pure functions over it.

`make_learner(config, goal_spec)` returns the functions; nothing is jitted here (jit at the
boundary, `experiments.loop`), so tests run them jitted and not. One training cycle is
`n_batches` x (HER sample from the device-resident replay + SGD step) in a `lax.scan`, then one
Polyak update of the targets, as in baselines.
"""

import dataclasses
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax

from agents import normalization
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


class PolicyParams(NamedTuple):
    """What acting needs: the actor and the normaliser statistics."""

    actor_params: dict
    observation_stats: normalization.RunningStatistics
    goal_stats: normalization.RunningStatistics


@dataclasses.dataclass(frozen=True)
class Learner:
    """Pure functions of the DDPG + HER learner.

    Attributes:
        init: `key -> TrainingState`.
        preprocess: `(params, observation [B, O], goal [B, G]) -> inputs [B, O + G]`.
        policy: `(PolicyParams, observation [B, O], goal [B, G]) -> action [B, A]`.
        sgd_step: `(state, Transitions) -> (state, metrics)`.
        train_cycle: `(state, ReplayState) -> (state, metrics)`.
        update_normalizer: `(state, Episodes) -> state`, from relabelled samples.
        target_update: `state -> state`, one Polyak step.
    """

    init: Callable
    preprocess: Callable
    policy: Callable
    sgd_step: Callable
    train_cycle: Callable
    update_normalizer: Callable
    target_update: Callable
    config: DDPGConfig
    goal_spec: GoalSpec


def policy_params(state: TrainingState) -> PolicyParams:
    return PolicyParams(state.actor_params, state.observation_stats, state.goal_stats)


def make_learner(config: DDPGConfig, goal_spec: GoalSpec) -> Learner:
    """Builds the learner's pure functions for a task's GoalSpec."""
    config.validate()
    networks = make_networks(config, goal_spec.action_dim)
    discount = config.discount(goal_spec.episode_length)
    actor_optimizer = optax.adam(config.actor_learning_rate)
    critic_optimizer = optax.adam(config.critic_learning_rate)

    def preprocess(params, observation, goal):
        clip = config.clip_obs
        observation = normalization.normalize(
            params.observation_stats,
            jnp.clip(observation, -clip, clip),
            config.norm_eps,
            config.norm_clip,
        )
        goal = normalization.normalize(
            params.goal_stats, jnp.clip(goal, -clip, clip), config.norm_eps, config.norm_clip
        )
        return jnp.concatenate([observation, goal], axis=-1)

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
        )

    def sgd_step(state: TrainingState, batch: Transitions):
        params = policy_params(state)
        inputs = preprocess(params, batch.observation, batch.goal)
        next_inputs = preprocess(params, batch.next_observation, batch.goal)
        next_action = networks.actor_apply(state.target_actor_params, next_inputs)
        next_q = networks.critic_apply(state.target_critic_params, next_inputs, next_action)
        target = losses.critic_target(batch.reward, next_q, discount, config.clip_return)

        def critic_loss_fn(critic_params):
            q = networks.critic_apply(critic_params, inputs, batch.action)
            return losses.critic_loss(q, target), q

        def actor_loss_fn(actor_params):
            action = networks.actor_apply(actor_params, inputs)

            def q_sum(a):
                return jnp.sum(networks.critic_apply(state.critic_params, inputs, a))

            q_policy, dq_da = jax.value_and_grad(q_sum)(action)
            loss = losses.policy_loss(action, dq_da, config.action_l2, config.max_u)
            return loss, q_policy / action.shape[0]

        (critic_loss, q), critic_grads = jax.value_and_grad(critic_loss_fn, has_aux=True)(
            state.critic_params
        )
        (actor_loss, q_policy), actor_grads = jax.value_and_grad(actor_loss_fn, has_aux=True)(
            state.actor_params
        )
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
            "her/relabelled_fraction": jnp.mean(batch.relabelled.astype(jnp.float32)),
            "her/reward": jnp.mean(batch.reward),
        }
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
            return sgd_step(carry._replace(key=key), batch)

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
        policy=policy,
        sgd_step=sgd_step,
        train_cycle=train_cycle,
        update_normalizer=update_normalizer,
        target_update=target_update,
        config=config,
        goal_spec=goal_spec,
    )
