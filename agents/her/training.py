"""The training cycle of every learner and the parts of an SGD step they share: the normaliser's
update, the CVAE's fields of a fresh state, the CVAE's step and the KL's weight, the logged
metrics.

A learner's `sgd_step(parts, state, batch, cvae_weights, train_cvae, cvae_rows)` and
`target_update(parts, state)` plug into `train_cycle`; `parts` is the learner's fixed parts
(`config`, `goal_spec`, `cvae`, `discount`, `use_kl`) and `state` its TrainingState (`key`,
`steps`, the normaliser statistics, `cvae_state`, `kl_log_alpha`, `cvae_stats`).
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp

from agents.cvae import data as cvae_data
from agents.cvae import guidance
from agents.her import normalization, sampling
from agents.her.preprocessing import cvae_condition
from agents.types import Episodes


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


def update_normalizer(parts, state, episodes: Episodes):
    """The normaliser statistics updated from HER-relabelled samples of the new episodes (as
    baselines)."""
    config = parts.config
    count, length = episodes.action.shape[:2]
    key, sample_key = jax.random.split(state.key)
    batch = sampling.sample_from_episodes(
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
    """What one SGD step's CVAE and KL term work on: the KL's rows of the batch (the first
    `cvae.batch_size`, a random subset; all by default) and their condition, alpha, what the
    learner's Q-filter needs (or None), the CVAE samples of its KL (or None), and the rows the
    CVAE trains on with their condition (the KL's unless `cvae.train_rows` is `kept`), and
    whether a carried CVAE holds still this step (`guidance.holding`; None: it never does)."""

    rows: slice
    condition: jax.Array
    alpha: jax.Array
    q_filter: object
    samples: jax.Array | None = None
    train_rows: object = None
    train_condition: jax.Array | None = None
    hold: jax.Array | None = None
    targets: jax.Array | None = None


def guidance_inputs(
    parts,
    state,
    inputs,
    batch,
    key,
    q_filter_values,
    kl_samples=None,
    train_rows=None,
    actor_action=None,
) -> Guidance:
    """The `Guidance` of one SGD step.

    Args:
        key: the KL's key.
        q_filter_values: `(parts, state, inputs, condition, key, samples) -> what the learner's
            Q-filter needs`, the learner's own rating of the CVAE's action.
        kl_samples: `(parts, state, condition, key) -> [M, B', A]`: where the learner's KL is
            estimated from CVAE samples (DDPG's moment form), they are drawn once here, with
            `key`, and the Q-filter rates their mean: one set of CVAE samples a step.
        train_rows: the indices [B'] of the rows the CVAE trains on (`train_cycle`'s choice
            under `cvae.train_rows kept`); None: the KL's rows.
        actor_action: `inputs [B', O + G] -> [B', A]`, the actor's deterministic action before
            the step's update: what the CVAE learns under `cvae.actions actor` (`targets`).
    """
    cvae_config = parts.config.cvae

    def condition_of(rows):
        return jax.lax.stop_gradient(
            inputs[rows]
            if state.cvae_stats is None and not cvae_config.condition_on
            else cvae_condition(parts, state, batch.observation[rows], batch.goal[rows])
        )

    rows = slice(None, cvae_config.batch_size)
    condition = condition_of(rows)
    if train_rows is None:
        train_rows, train_condition = rows, condition
    else:
        train_condition = condition_of(train_rows)
    alpha = guidance.kl_weight(parts.config, state) if parts.use_kl else 0.0
    samples = kl_samples(parts, state, condition, key) if parts.use_kl and kl_samples else None
    q_filter = None
    if parts.use_kl and cvae_config.q_filter:
        # States where the critic does not rate the prior's action higher get no KL.
        q_filter = q_filter_values(
            parts, state, inputs[rows], condition, jax.random.fold_in(key, 1), samples
        )
    hold = guidance.holding(parts.config, state)
    targets = None
    if parts.cvae is not None and cvae_config.actions == "actor":
        targets = jax.lax.stop_gradient(actor_action(inputs[train_rows]))
    return Guidance(
        rows, condition, alpha, q_filter, samples, train_rows, train_condition, hold, targets
    )


def guidance_step(parts, state, guided: Guidance, batch, weights, key, kl, kept, train_cvae=True):
    """After the actor's and critic's step: one CVAE step on its rows (with their data
    weights; none where not `train_cvae`, nor, in effect, while a carried CVAE holds) and
    alpha's tuning. Returns `(state, metrics)`."""
    metrics = {}
    if parts.cvae is not None and train_cvae:
        rows = guided.train_rows
        weights = jnp.ones_like(batch.reward[rows]) if weights is None else weights
        targets = batch.action[rows] if guided.targets is None else guided.targets
        cvae_state, metrics = parts.cvae.train_step(
            state.cvae_state, guided.train_condition, targets, weights, key
        )
        if guided.hold is not None:  # a carried CVAE that does not learn yet: loss measured
            cvae_state = jax.tree.map(
                lambda kept, new: jnp.where(guided.hold, kept, new), state.cvae_state, cvae_state
            )
        state = state._replace(cvae_state=cvae_state)
        metrics.update(cvae_data.kept_fractions(weights, batch.relabelled[rows]))
    if parts.use_kl:
        state, kl_metrics = guidance.kl_metrics_and_alpha(
            parts.config, state, kl, guided.alpha, kept, guided.q_filter is not None
        )
        metrics.update(kl_metrics)
    return state, metrics


def train_cycle(parts, sgd_step, target_update, state, replay):
    """`n_batches` x (HER sample from the replay + CVAE data weights + `sgd_step`) in a
    `lax.scan` (the CVAE trained on one step in `cvae.update_every`), then one
    `target_update`: the training cycle of every learner.

    Returns:
        `(state, metrics averaged over the cycle)`.
    """
    config, goal_spec = parts.config, parts.goal_spec

    every = config.cvae.update_every if parts.cvae is not None else 1

    def one_step(carry, train_cvae):
        key, sample_key = jax.random.split(carry.key)
        batch = sampling.sample_transitions(
            sample_key,
            replay,
            config.batch_size,
            config.replay_strategy,
            config.future_p,
            goal_spec.reward_fn,
        )
        weights, train_rows = None, None
        if parts.cvae is not None and train_cvae:
            # Only the CVAE's rows (the first `cvae.batch_size`) are weighed, the rest of the
            # batch trains the actor and critic alone; or, under `train_rows kept`, every row
            # is, and the CVAE trains on the kept ones (in random order, then the others).
            choose = config.cvae.train_rows == "kept" and config.cvae.batch_size is not None
            rows = slice(None, None if choose else config.cvae.batch_size)
            weights = cvae_data.transition_weights(
                config.cvae,
                replay.episodes,
                batch.episode[rows],
                batch.step[rows],
                batch.goal[rows],
                goal_spec.success_fn,
                goal_spec.reward_fn,
                parts.discount,
                batch.relabelled[rows],
            )
            if choose:
                order = jax.random.uniform(jax.random.fold_in(sample_key, 1), weights.shape)
                score = (weights > 0).astype(jnp.float32) + 0.5 * order
                _, train_rows = jax.lax.top_k(score, config.cvae.batch_size)
                weights = weights[train_rows]
        return sgd_step(parts, carry._replace(key=key), batch, weights, train_cvae, train_rows)

    def body(carry, _):
        # `every` SGD steps, the last of them also the CVAE's (`cvae.update_every`; unrolled,
        # so that no step branches): the actor's and critic's metrics are the group's mean,
        # the CVAE's its one step's.
        steps = []
        for index in range(every):
            carry, metrics = one_step(carry, index == every - 1)
            steps.append(metrics)
        last = steps[-1]
        shared = [key for key in last if all(key in m for m in steps)]
        merged = {key: jnp.mean(jnp.stack([m[key] for m in steps]), axis=0) for key in shared}
        return carry, {**last, **merged}

    state, metrics = jax.lax.scan(body, state, None, length=config.n_batches // every)
    return target_update(parts, state), jax.tree.map(jnp.mean, metrics)
