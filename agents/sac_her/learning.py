"""The SAC + HER learner: a TrainingState and pure functions over it, behind the shared
`agents.learner.Learner` interface; `config` is the run's `agents.config.AgentConfig`.

Tanh-squashed Gaussian actor, twin critics with the minimum in the target, the entropy
temperature tuned toward a target entropy, the HER target clipping, the shared normaliser and
HER sampler and the shared training cycle (`n_batches` SGD steps in a `lax.scan`, then one
Polyak update of the target critics). The KL to the CVAE is the method's own form for a
stochastic policy: KL(pi(a | s, g) || p(a | s, g)) by Monte Carlo on reparameterised samples of
pi, with log p from the CVAE's IWAE bound.
"""

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax

from agents.cvae import losses as cvae_losses
from agents.cvae.fusion import make_run_cvae
from agents.cvae.learning import CVAE, CVAEState
from agents.her import normalization, training
from agents.her.cvae_policy import prior_action
from agents.her.preprocessing import condition_size, preprocess
from agents.learner import Learner, bind, policy_params
from agents.sac_her import acting, losses
from agents.sac_her.networks import Networks, make_networks, policy_distribution
from agents.types import Transitions
from tasks.common.goals import GoalSpec

# |action| above this fraction of max_u counts as saturated (`actor/saturated_fraction`).
SATURATED = 0.99


class TrainingState(NamedTuple):
    """Everything the SAC + HER learner carries from one step to the next."""

    actor_params: dict
    critic_params: dict
    target_critic_params: dict
    actor_opt_state: optax.OptState
    critic_opt_state: optax.OptState
    log_temperature: jax.Array
    temperature_opt_state: optax.OptState
    observation_stats: normalization.RunningStatistics
    goal_stats: normalization.RunningStatistics
    key: jax.Array
    steps: jax.Array
    cvae_state: CVAEState | None = None
    kl_log_alpha: jax.Array | None = None
    cvae_stats: tuple | None = None


@dataclasses.dataclass(frozen=True)
class Parts:
    """What the learner's functions are built from (fixed for a run)."""

    config: object
    goal_spec: GoalSpec
    networks: Networks
    actor_optimizer: optax.GradientTransformation
    critic_optimizer: optax.GradientTransformation
    temperature_optimizer: optax.GradientTransformation
    discount: float
    target_entropy: float
    cvae: CVAE | None

    @property
    def use_kl(self) -> bool:
        return self.cvae is not None and self.config.cvae.kl_weight > 0


def make_parts(config, goal_spec: GoalSpec) -> Parts:
    """Builds the networks, optimisers and CVAE of a run."""
    config.validate()
    sac = config.sac
    condition_dim = condition_size(goal_spec, config.cvae.condition_on)
    cvae = (
        make_run_cvae(config.cvae, condition_dim, goal_spec.action_dim)
        if config.cvae.enabled
        else None
    )
    temperature_rate = sac.temperature_learning_rate or config.actor_learning_rate
    return Parts(
        config=config,
        goal_spec=goal_spec,
        networks=make_networks(config, goal_spec.action_dim),
        actor_optimizer=optax.adam(config.actor_learning_rate),
        critic_optimizer=optax.adam(config.critic_learning_rate),
        temperature_optimizer=optax.adam(temperature_rate),
        discount=config.discount(goal_spec.episode_length),
        target_entropy=(
            -float(goal_spec.action_dim) if sac.target_entropy is None else sac.target_entropy
        ),
        cvae=cvae,
    )


def init(parts: Parts, key) -> TrainingState:
    """A fresh TrainingState."""
    goal_spec, networks = parts.goal_spec, parts.networks
    actor_key, critic_key, state_key = jax.random.split(key, 3)
    inputs = jnp.zeros((1, goal_spec.observation_dim + goal_spec.goal_dim))
    actor_params = networks.actor_init(actor_key, inputs)
    critic_params = networks.critic_init(critic_key, inputs, jnp.zeros((1, goal_spec.action_dim)))
    log_temperature = jnp.log(jnp.asarray(parts.config.sac.initial_temperature, jnp.float32))
    return TrainingState(
        actor_params=actor_params,
        critic_params=critic_params,
        target_critic_params=critic_params,
        actor_opt_state=parts.actor_optimizer.init(actor_params),
        critic_opt_state=parts.critic_optimizer.init(critic_params),
        log_temperature=log_temperature,
        temperature_opt_state=parts.temperature_optimizer.init(log_temperature),
        observation_stats=normalization.init_statistics(goal_spec.observation_dim),
        goal_stats=normalization.init_statistics(goal_spec.goal_dim),
        key=state_key,
        steps=jnp.zeros((), jnp.int32),
        **training.init_cvae_fields(parts, key),
    )


def distribution(parts: Parts, actor_params, inputs):
    """pi(. | s, g) for normalised inputs `[B, O + G]`."""
    mean, log_std = parts.networks.actor_apply(actor_params, inputs)
    return policy_distribution(mean, log_std, parts.config.max_u)


def mode(parts: Parts, actor_params, inputs):
    """max_u * tanh(mean): the deterministic action `[B, A]`."""
    mean, _ = parts.networks.actor_apply(actor_params, inputs)
    return parts.config.max_u * jnp.tanh(mean)


def policy_kl(parts: Parts, cvae_params, policy, condition, key):
    """KL(pi(. | s, g) || p(. | s, g)) per state `[B]`: Monte Carlo on `kl_samples`
    reparameterised samples of pi, log p from the IWAE bound; the CVAE gets no gradient."""
    cvae = parts.cvae
    cvae_params = jax.lax.stop_gradient(cvae_params)

    def log_prob(actions, sample_key):
        return cvae.log_prob(cvae_params, condition, actions, sample_key)

    return cvae_losses.sampled_kl(policy, log_prob, key, parts.config.cvae.kl_samples)


def q_filter_values(parts: Parts, state: TrainingState, inputs, condition, key, samples=None):
    """`(Q(s, g, a_cvae), Q(s, g, mode of pi))` `[B]` of the Q-filter, each the minimum of
    the twin critics; a_cvae is the mean of `kl_samples` CVAE samples (SAC's KL samples pi,
    not the CVAE, so `samples` is None here)."""
    networks = parts.networks
    prior = prior_action(parts, jax.lax.stop_gradient(state.cvae_state.params), condition, key)
    actor_action = mode(parts, state.actor_params, inputs)
    q_prior = networks.critic_apply(state.critic_params, inputs, prior)
    q_actor = networks.critic_apply(state.critic_params, inputs, actor_action)
    return jnp.min(q_prior, axis=0), jnp.min(q_actor, axis=0)


def critic_target(parts: Parts, state: TrainingState, next_inputs, reward, temperature, key):
    """The clipped soft TD target `[B]` from a' ~ pi(. | s') and the target critics."""
    next_action, next_log_prob = distribution(
        parts, state.actor_params, next_inputs
    ).sample_and_log_prob(seed=key)
    next_q = parts.networks.critic_apply(state.target_critic_params, next_inputs, next_action)
    return losses.critic_target(
        reward, next_q, next_log_prob, temperature, parts.discount, parts.config.clip_return
    )


def actor_loss(
    parts: Parts,
    actor_params,
    state: TrainingState,
    inputs,
    condition,
    temperature,
    alpha,
    key,
    q_filter=None,
):
    """SAC's actor loss, plus alpha x KL(pi || p) on the CVAE's rows (Q-filtered where
    `q_filter` gives the critic's two ratings).

    Returns:
        `(loss, (mean min-Q of the policy, mean log pi, policy KL, share kept, saturated [A]))`.
    """
    config = parts.config
    rows = slice(None, config.cvae.batch_size)
    action_key, kl_key = jax.random.split(key)
    # One forward pass of the actor serves the loss, the KL rows and the saturation metric.
    mean, log_std = parts.networks.actor_apply(actor_params, inputs)
    policy = policy_distribution(mean, log_std, config.max_u)
    action, log_prob = policy.sample_and_log_prob(seed=action_key)
    q = parts.networks.critic_apply(state.critic_params, inputs, action)
    loss = losses.actor_loss(q, log_prob, temperature)
    kl, kept = jnp.zeros(()), jnp.ones(())
    if parts.use_kl:
        row_policy = policy_distribution(mean[rows], log_std[rows], config.max_u)
        per_state = policy_kl(parts, state.cvae_state.params, row_policy, condition, kl_key)
        kl = jnp.mean(per_state)
        term = kl
        if q_filter is not None:
            term, kept = cvae_losses.q_filtered_mean(per_state, *q_filter)
        loss = loss + alpha * term
    saturated = jnp.mean(jnp.abs(jnp.tanh(mean)) > SATURATED, axis=0)
    return loss, (jnp.mean(jnp.min(q, axis=0)), jnp.mean(log_prob), kl, kept, saturated)


def temperature_step(parts: Parts, state: TrainingState, log_prob):
    """One Adam step of log(temperature) toward the target entropy (none if not tuned)."""
    if not parts.config.sac.tune_temperature:
        return state
    grad = jax.grad(losses.temperature_loss)(state.log_temperature, log_prob, parts.target_entropy)
    updates, opt_state = parts.temperature_optimizer.update(grad, state.temperature_opt_state)
    return state._replace(
        log_temperature=optax.apply_updates(state.log_temperature, updates),
        temperature_opt_state=opt_state,
    )


def sgd_step(
    parts: Parts,
    state: TrainingState,
    batch: Transitions,
    cvae_weights=None,
    train_cvae=True,
    cvae_rows=None,
):
    """One SGD step of the twin critics, the actor, the temperature and (if any, and
    `train_cvae`) the CVAE on
    one HER batch; every loss from the same pre-update parameters (as the DDPG learner).

    Returns:
        `(state, metrics)`.
    """
    networks = parts.networks
    params = policy_params(state)
    key, cvae_key, kl_key, target_key, actor_key = jax.random.split(state.key, 5)
    state = state._replace(key=key)
    inputs = preprocess(parts, params, batch.observation, batch.goal)
    next_inputs = preprocess(parts, params, batch.next_observation, batch.goal)
    temperature = jnp.exp(state.log_temperature)
    target = critic_target(parts, state, next_inputs, batch.reward, temperature, target_key)

    def critic_loss_fn(critic_params):
        q = networks.critic_apply(critic_params, inputs, batch.action)
        return losses.critic_loss(q, target), q

    guided = training.guidance_inputs(
        parts,
        state,
        inputs,
        batch,
        kl_key,
        q_filter_values,
        train_rows=cvae_rows,
        actor_action=lambda rows: mode(parts, state.actor_params, rows),
    )
    condition, alpha, q_filter = guided.condition, guided.alpha, guided.q_filter
    (critic_loss, q), critic_grads = jax.value_and_grad(critic_loss_fn, has_aux=True)(
        state.critic_params
    )
    (loss_actor, (q_policy, log_prob, kl, kept, saturated)), actor_grads = jax.value_and_grad(
        actor_loss, argnums=1, has_aux=True
    )(
        parts,
        state.actor_params,
        state,
        inputs,
        condition,
        temperature,
        alpha,
        actor_key,
        q_filter,
    )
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
    state = temperature_step(parts, state, log_prob)
    metrics = training.step_metrics(critic_loss, loss_actor, q, q_policy, target, saturated, batch)
    metrics["sac/temperature"], metrics["sac/entropy"] = temperature, -log_prob
    state, guidance_metrics = training.guidance_step(
        parts, state, guided, batch, cvae_weights, cvae_key, kl, kept, train_cvae
    )
    metrics.update(guidance_metrics)
    return state, metrics


def target_update(parts: Parts, state: TrainingState) -> TrainingState:
    """One Polyak step of the target critics (SAC has no target actor)."""
    step = 1.0 - parts.config.polyak
    return state._replace(
        target_critic_params=optax.incremental_update(
            state.critic_params, state.target_critic_params, step
        )
    )


# Fields of the state that `--init-from` copies.
POLICY_FIELDS = (
    "actor_params",
    "critic_params",
    "target_critic_params",
    "log_temperature",
    "observation_stats",
    "goal_stats",
)


def make_learner(config, goal_spec: GoalSpec) -> Learner:
    """The learner's pure functions for a task's GoalSpec (the top-level functions above,
    bound to this run's `Parts`)."""
    return bind(
        "sac",
        make_parts(config, goal_spec),
        POLICY_FIELDS,
        init=init,
        behaviour_action=acting.behaviour_action,
        evaluation_action=acting.evaluation_action,
        sgd_step=sgd_step,
        target_update=target_update,
    )
