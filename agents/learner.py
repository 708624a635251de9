"""What a learner is, and the parts every learner shares.

A learner is a set of pure functions over its own state (a NamedTuple of arrays), built for one
task's `GoalSpec` by `make_learner(name, config, goal_spec)`:

- `init(key) -> state`; `policy_params(state) -> PolicyParams` (what acting needs);
- `behaviour_action(params, observation, goal, key)`: the collection policy, exploration and
  the CVAE's variance scaling included; `evaluation_action(...)`: the deterministic policy;
  `cvae_action(...)`: the CVAE alone as a policy;
- `train_cycle(state, replay) -> (state, metrics)`: one cycle of HER sampling and SGD steps,
  jitted once by the loop; `sgd_step(state, batch)`, `target_update(state)` its parts;
- `update_normalizer(state, episodes)`: the normaliser from relabelled samples;
- `policy_fields`: the state fields that `--init-from` copies from a saved run.

`experiments` sees only this interface: collection, the replay, the HER sampler, evaluation,
checkpoints (the whole state is saved and restored as a tree), `--init-from`, the CVAE and its
guidance are the same for every learner. The state of every learner carries `actor_params`,
`observation_stats`, `goal_stats`, `key`, `steps` (SGD steps), `cvae_state`, `kl_log_alpha`
and `cvae_stats`.
"""

import dataclasses
import functools
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp

from agents import normalization
from agents.cvae import data as cvae_data
from agents.cvae import guidance
from agents.ddpg_her import her
from agents.types import Episodes

LEARNERS = ("ddpg", "sac")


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
    """A learner's pure functions (see the module's docstring), bound to one run's parts.

    Attributes:
        name: "ddpg" or "sac".
        policy: the deterministic policy `(PolicyParams, observation [B, O], goal [B, G]) ->
            action [B, A]` (the evaluation action without its key).
        preprocess: `(params, observation, goal) -> inputs [B, O + G]`, normalised.
        cvae_condition: as `preprocess`, with a carried-over CVAE's own statistics.
        parts: the learner's fixed parts (networks, optimisers, CVAE, settings).
    """

    name: str
    init: Callable
    policy_params: Callable
    behaviour_action: Callable
    evaluation_action: Callable
    cvae_action: Callable
    policy: Callable
    preprocess: Callable
    cvae_condition: Callable
    sgd_step: Callable
    train_cycle: Callable
    target_update: Callable
    update_normalizer: Callable
    policy_fields: tuple[str, ...]
    config: object
    goal_spec: object
    cvae: object = None
    parts: object = None


def bind(
    name: str,
    parts,
    policy_fields,
    *,
    init,
    behaviour_action,
    evaluation_action,
    sgd_step,
    target_update,
) -> Learner:
    """A `Learner` of a learner's top-level functions bound to its `parts`, with the shared
    ones (preprocessing, the normaliser, the training cycle, the CVAE as a policy)."""
    bound = functools.partial
    return Learner(
        name=name,
        init=bound(init, parts),
        policy_params=policy_params,
        behaviour_action=bound(behaviour_action, parts),
        evaluation_action=bound(evaluation_action, parts),
        cvae_action=bound(cvae_action, parts),
        policy=bound(evaluation_action, parts),
        preprocess=bound(preprocess, parts),
        cvae_condition=bound(cvae_condition, parts),
        sgd_step=bound(sgd_step, parts),
        train_cycle=bound(train_cycle, parts, sgd_step, target_update),
        target_update=bound(target_update, parts),
        update_normalizer=bound(update_normalizer, parts),
        policy_fields=policy_fields,
        config=parts.config,
        goal_spec=parts.goal_spec,
        cvae=parts.cvae,
        parts=parts,
    )


def make_learner(name: str, config, goal_spec) -> Learner:
    """The learner called `name` ("ddpg" or "sac") for a task's GoalSpec."""
    if name == "ddpg":
        from agents.ddpg_her.learning import make_learner as make
    elif name == "sac":
        from agents.sac_her.learning import make_learner as make
    else:
        raise ValueError(f"unknown learner {name!r}; known: {', '.join(LEARNERS)}")
    return make(config, goal_spec)


def policy_params(state) -> PolicyParams:
    """The `PolicyParams` of any learner's state."""
    cvae = state.cvae_state
    return PolicyParams(
        state.actor_params,
        state.observation_stats,
        state.goal_stats,
        None if cvae is None else cvae.params,
        None if cvae is None else cvae.variance_mean,
        state.cvae_stats,
    )


def normalise(config, observation_stats, goal_stats, observation, goal):
    """Clipped, normalised `[observation, goal]`: `[B, O + G]` (baselines' preprocessing)."""
    clip, eps = config.clip_obs, config.norm_eps
    observation = normalization.normalize(
        observation_stats, jnp.clip(observation, -clip, clip), eps, config.norm_clip
    )
    goal = normalization.normalize(goal_stats, jnp.clip(goal, -clip, clip), eps, config.norm_clip)
    return jnp.concatenate([observation, goal], axis=-1)


def preprocess(parts, params, observation, goal):
    """The networks' input from the run's own normaliser statistics."""
    return normalise(parts.config, params.observation_stats, params.goal_stats, observation, goal)


def cvae_condition(parts, params, observation, goal):
    """The CVAE's condition: with a carried-over CVAE's own statistics where it has them."""
    if params.cvae_stats is None:
        return preprocess(parts, params, observation, goal)
    return normalise(parts.config, *params.cvae_stats, observation, goal)


def init_cvae_fields(parts, key) -> dict:
    """The CVAE fields of a fresh state: `cvae_state`, `kl_log_alpha`, `cvae_stats`."""
    config, goal_spec, cvae = parts.config, parts.goal_spec, parts.cvae
    cvae_config = config.cvae
    return {
        "cvae_state": None if cvae is None else cvae.init(jax.random.fold_in(key, 7)),
        "kl_log_alpha": (
            jnp.log(jnp.asarray(max(cvae_config.kl_weight, 1e-8), jnp.float32))
            if parts.use_kl
            else None
        ),
        "cvae_stats": (
            (
                normalization.init_statistics(goal_spec.observation_dim),
                normalization.init_statistics(goal_spec.goal_dim),
            )
            if cvae is not None and cvae_config.init_from
            else None
        ),
    }


def cvae_action(parts, params: PolicyParams, observation, goal, key):
    """The CVAE alone as a policy: the mean of `kl_samples` actions drawn from p(a | s, g)
    (the mean the moment-matched KL pulls the actor toward), `[B, A]`."""
    config = parts.config
    condition = cvae_condition(parts, params, observation, goal)
    samples = parts.cvae.sample(params.cvae_params, condition, key, config.cvae.kl_samples)
    return jnp.clip(jnp.mean(samples, axis=0), -config.max_u, config.max_u)


def cvae_noise_scale(parts, params: PolicyParams, observation, goal, key):
    """The CVAE's per-state, per-dimension exploration scale `[B, A]`:
    clip(sqrt(var / running mean var), low, high) of `exploration_samples` actions."""
    cvae_config = parts.config.cvae
    condition = cvae_condition(parts, params, observation, goal)
    samples = parts.cvae.sample(params.cvae_params, condition, key, cvae_config.exploration_samples)
    return variance_noise_scale(samples, params.cvae_variance_mean, cvae_config.noise_scale_range)


def variance_noise_scale(cvae_samples, variance_mean, scale_range):
    """Noise scale from the CVAE's spread: clip(sqrt(var / running mean var), low, high).

    Args:
        cvae_samples: [M, B, A] actions sampled from p(a | s, g).
        variance_mean: [A] running mean of that variance over training batches.
        scale_range: (low, high).

    Returns:
        [B, A] multipliers of the exploration noise: above 1 where the CVAE is unsure or the
        good actions are spread, below 1 where it is sure.
    """
    variance = jnp.var(cvae_samples, axis=0)
    scale = jnp.sqrt(variance / jnp.maximum(variance_mean, 1e-8))
    return jnp.clip(scale, *scale_range)


def update_normalizer(parts, state, episodes: Episodes):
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


def step_metrics(critic_loss, actor_loss, q, q_policy, target, saturated, batch) -> dict:
    """The metrics every learner logs for one SGD step."""
    return {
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


class Guidance(NamedTuple):
    """What one SGD step's CVAE and KL term work on: the CVAE's rows of the batch (the first
    `cvae.batch_size`, a random subset; all by default), their condition, alpha, and the
    critic's two ratings of the Q-filter (or None)."""

    rows: slice
    condition: jax.Array
    alpha: jax.Array
    q_filter: tuple | None


def guidance_inputs(parts, state, inputs, batch, key, q_filter_values) -> Guidance:
    """The `Guidance` of one SGD step; `q_filter_values(parts, state, inputs, condition, key)`
    is the learner's own rating of the CVAE's and the actor's actions."""
    cvae_config = parts.config.cvae
    rows = slice(None, cvae_config.batch_size)
    condition = jax.lax.stop_gradient(
        inputs[rows]
        if state.cvae_stats is None
        else cvae_condition(parts, state, batch.observation[rows], batch.goal[rows])
    )
    alpha = guidance.kl_weight(parts.config, state) if parts.use_kl else 0.0
    q_filter = None
    if parts.use_kl and cvae_config.q_filter:
        # States where the critic does not rate the prior's action higher get no KL.
        q_filter = q_filter_values(
            parts, state, inputs[rows], condition, jax.random.fold_in(key, 1)
        )
    return Guidance(rows, condition, alpha, q_filter)


def guidance_step(parts, state, guided: Guidance, batch, weights, key, kl, kept):
    """After the actor's and critic's step: one CVAE step on its rows (with their data
    weights) and alpha's tuning. Returns `(state, metrics)`."""
    from agents.cvae import data as cvae_data

    metrics = {}
    if parts.cvae is not None:
        rows = guided.rows
        weights = jnp.ones_like(batch.reward) if weights is None else weights
        cvae_state, metrics = parts.cvae.train_step(
            state.cvae_state, guided.condition, batch.action[rows], weights[rows], key
        )
        state = state._replace(cvae_state=cvae_state)
        metrics.update(cvae_data.kept_fractions(weights[rows], batch.relabelled[rows]))
    if parts.use_kl:
        state, kl_metrics = guidance.kl_metrics_and_alpha(
            parts.config, state, kl, guided.alpha, kept, guided.q_filter is not None
        )
        metrics.update(kl_metrics)
    return state, metrics


def train_cycle(parts, sgd_step, target_update, state, replay):
    """`n_batches` x (HER sample from the replay + CVAE data weights + `sgd_step`) in a
    `lax.scan`, then one `target_update`: the training cycle of every learner.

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
