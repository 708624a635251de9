"""The DDPG + HER learner: a TrainingState and pure functions over it.

`make_learner(config, goal_spec)` returns the `agents.learner.Learner` of DDPG + HER; nothing
is jitted here (jit at the boundary, `experiments.loop`), so tests run the parts jitted and not.
One training cycle is `n_batches` x (HER sample from the device-resident replay + SGD step) in
a `lax.scan`, then one Polyak update of the targets, as in baselines (`agents.her.training
.train_cycle`, shared with SAC + HER). `config` is the run's `agents.config.AgentConfig`.
"""

import dataclasses
from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax

from agents.cvae import losses as cvae_losses
from agents.cvae.fusion import make_run_cvae
from agents.cvae.learning import CVAE, CVAEState
from agents.ddpg_her import acting, losses
from agents.ddpg_her.networks import Networks, make_networks
from agents.her import losses as her_losses
from agents.her import normalization, training
from agents.her.cvae_policy import prior_action
from agents.her.preprocessing import condition_size, preprocess
from agents.learner import Learner, bind, policy_params
from agents.types import Transitions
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


# |action| above this fraction of max_u counts as saturated (`actor/saturated_fraction`).
SATURATED = 0.99


@dataclasses.dataclass(frozen=True)
class Parts:
    """What the learner's functions are built from (fixed for a run): its settings (the
    `AgentConfig`), the task's GoalSpec, the networks, the optimisers and the CVAE (or None)."""

    config: object
    goal_spec: GoalSpec
    networks: Networks
    actor_optimizer: optax.GradientTransformation
    critic_optimizer: optax.GradientTransformation
    discount: float
    cvae: CVAE | None

    @property
    def use_kl(self) -> bool:
        return self.cvae is not None and self.config.cvae.kl_weight > 0


def make_parts(config, goal_spec: GoalSpec) -> Parts:
    """Builds the networks, optimisers and CVAE of a run."""
    config.validate()
    cvae_config = config.cvae
    condition_dim = condition_size(goal_spec, config.cvae.condition_on)
    cvae = (
        make_run_cvae(cvae_config, condition_dim, goal_spec.action_dim)
        if cvae_config.enabled
        else None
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


def init(parts: Parts, key) -> TrainingState:
    """A fresh TrainingState."""
    goal_spec, networks = parts.goal_spec, parts.networks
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
        **training.init_cvae_fields(parts, key),
    )


def kl_samples(parts: Parts, state: TrainingState, condition, key):
    """The `kl_samples` CVAE samples `[M, B, A]` of the moment-matched KL (the CVAE gets no
    gradient); None for the Monte-Carlo estimate, which samples pi~ instead."""
    cvae_config = parts.config.cvae
    if cvae_config.kl_estimator != "moment":
        return None
    params = jax.lax.stop_gradient(state.cvae_state.params)
    return parts.cvae.sample(params, condition, key, cvae_config.kl_samples)


def policy_kl(parts: Parts, cvae_params, condition, policy_mean, key, samples=None):
    """KL(pi~ || p(a | s, g)) per example `[B]`, pi~ = N(mu, policy_std^2), no gradient to the
    CVAE: closed form against a moment-matched Gaussian of CVAE samples (the step's `samples`,
    or drawn with `key`), or Monte Carlo with log p from the IWAE bound."""
    cvae, cvae_config = parts.cvae, parts.config.cvae
    cvae_params = jax.lax.stop_gradient(cvae_params)
    std = cvae_config.policy_std
    if cvae_config.kl_estimator == "moment":
        if samples is None:
            samples = cvae.sample(cvae_params, condition, key, cvae_config.kl_samples)
        return cvae_losses.moment_matched_kl(
            policy_mean, std, samples, min_std=cvae_config.kl_min_std
        )

    def log_prob(actions, sample_key):
        return cvae.log_prob(cvae_params, condition, actions, sample_key)

    return cvae_losses.monte_carlo_kl(policy_mean, std, log_prob, key, cvae_config.kl_samples)


def q_filter_values(parts: Parts, state: TrainingState, inputs, condition, key, samples=None):
    """Q(s, g, a_cvae) `[B]`, the critic's rating of the CVAE's mean action (of the step's KL
    `samples`, or drawn with `key`): the Q-filter's side; the actor's, Q(s, g, mu), comes from
    the actor loss's own forward pass."""
    params = jax.lax.stop_gradient(state.cvae_state.params)
    prior = prior_action(parts, params, condition, key, samples)
    return parts.networks.critic_apply(state.critic_params, inputs, prior)


def critic_target(parts: Parts, state: TrainingState, next_inputs, reward):
    """The clipped TD target `[B]` from the target networks (baselines' HER target)."""
    networks = parts.networks
    next_action = networks.actor_apply(state.target_actor_params, next_inputs)
    next_q = networks.critic_apply(state.target_critic_params, next_inputs, next_action)
    return her_losses.critic_target(reward, next_q, parts.discount, parts.config.clip_return)


def critic_pull(parts: Parts, critic_params, inputs, action):
    """`((sum of Q(s, g, a) over the batch, Q [B]), dQ/da [B, A])` at `action`: the critic's
    pull on the actor's action, what the DPG loss follows, and its rating per state."""

    def q_sum(a):
        q = parts.networks.critic_apply(critic_params, inputs, a)
        return jnp.sum(q), q

    return jax.value_and_grad(q_sum, has_aux=True)(action)


def actor_loss(
    parts: Parts,
    actor_params,
    state: TrainingState,
    inputs,
    condition,
    alpha,
    kl_key,
    q_filter=None,
    samples=None,
):
    """The actor's loss: -Q + action L2 (baselines), plus alpha x the policy KL to the CVAE on
    its rows (of the step's CVAE `samples` where drawn; Q-filtered where `q_filter` gives the
    critic's rating of the prior's action, against this pass's rating of the actor's).

    Returns:
        `(loss, (mean Q of the policy, policy KL, share kept by the Q-filter, saturated [A]))`.
    """
    config, networks = parts.config, parts.networks
    rows = slice(None, config.cvae.batch_size)
    action = networks.actor_apply(actor_params, inputs)

    (q_policy, q_actor), dq_da = critic_pull(parts, state.critic_params, inputs, action)
    loss = losses.policy_loss(action, dq_da, config.action_l2, config.max_u)
    kl, kept = jnp.zeros(()), jnp.ones(())
    if parts.use_kl:
        params = state.cvae_state.params
        per_state = policy_kl(parts, params, condition, action[rows], kl_key, samples)
        kl = jnp.mean(per_state)
        term = kl
        if q_filter is not None:
            q_actor = jax.lax.stop_gradient(q_actor[rows])
            term, kept = cvae_losses.q_filtered_mean(per_state, q_filter, q_actor)
        loss = loss + alpha * term
    # Actions pinned at the tanh's bounds pass (almost) no gradient back to the actor.
    saturated = jnp.mean(jnp.abs(action) > SATURATED * config.max_u, axis=0)
    return loss, (q_policy / action.shape[0], kl, kept, saturated)


def sgd_step(
    parts: Parts,
    state: TrainingState,
    batch: Transitions,
    cvae_weights=None,
    train_cvae=True,
    cvae_rows=None,
):
    """One SGD step of the critic, the actor and (if any, and `train_cvae`) the CVAE on one HER
    batch (the CVAE on `cvae_rows`, indices, where given; `cvae_weights` are theirs).

    Returns:
        `(state, metrics)`.
    """
    networks = parts.networks
    params = policy_params(state)
    key, cvae_key, kl_key = jax.random.split(state.key, 3)
    state = state._replace(key=key)
    inputs = preprocess(parts, params, batch.observation, batch.goal)
    next_inputs = preprocess(parts, params, batch.next_observation, batch.goal)
    target = critic_target(parts, state, next_inputs, batch.reward)

    def critic_loss_fn(critic_params):
        q = networks.critic_apply(critic_params, inputs, batch.action)
        return her_losses.critic_loss(q, target), q

    guided = training.guidance_inputs(
        parts,
        state,
        inputs,
        batch,
        kl_key,
        q_filter_values,
        kl_samples,
        cvae_rows,
        lambda rows: networks.actor_apply(state.actor_params, rows),
    )
    condition, alpha, q_filter, samples = (
        guided.condition,
        guided.alpha,
        guided.q_filter,
        guided.samples,
    )

    (critic_loss, q), critic_grads = jax.value_and_grad(critic_loss_fn, has_aux=True)(
        state.critic_params
    )
    (loss_actor, (q_policy, kl, kept, saturated)), actor_grads = jax.value_and_grad(
        actor_loss, argnums=1, has_aux=True
    )(parts, state.actor_params, state, inputs, condition, alpha, kl_key, q_filter, samples)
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
    metrics = training.step_metrics(critic_loss, loss_actor, q, q_policy, target, saturated, batch)
    state, guidance_metrics = training.guidance_step(
        parts, state, guided, batch, cvae_weights, cvae_key, kl, kept, train_cvae
    )
    metrics.update(guidance_metrics)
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


# Fields of the state that `--init-from` copies: the policy, its critic and the normaliser
# (the source may have had a CVAE, or none, whatever the new run has).
POLICY_FIELDS = (
    "actor_params",
    "critic_params",
    "target_actor_params",
    "target_critic_params",
    "observation_stats",
    "goal_stats",
)


def make_learner(config, goal_spec: GoalSpec) -> Learner:
    """The learner's pure functions for a task's GoalSpec (the top-level functions above,
    bound to this run's `Parts`)."""
    return bind(
        "ddpg",
        make_parts(config, goal_spec),
        POLICY_FIELDS,
        init=init,
        behaviour_action=acting.behaviour_action,
        evaluation_action=acting.evaluation_action,
        sgd_step=sgd_step,
        target_update=target_update,
    )
