"""Fused CVAEs: several per-task CVAEs as one prior p(a | s, g) for another task.

A run guided by several CVAEs (`--agent.cvae.init-from A B ...`) fuses them in one of two ways
(`--agent.cvae.fusion`):

- `ensemble`: the equal-weight mixture of the members, p(a | s, g) = (1/K) sum_k p_k(a | s, g).
  Samples draw a member per row, log p is the log-mean-exp of the members' IWAE estimates; the
  members keep learning on the new run's data, each on its own bound.
- `distilled`: one CVAE conditioned on [s, g, e_task], a learned task embedding, trained on
  actions sampled from each member on the states of its own task (`distill`); the new run's
  task gets an embedding of its own, started at the members' mean and learned with the rest.

Each member was trained with its own normaliser. The fused CVAE takes conditions normalised
with the members' pooled statistics (`pooled_statistics`), and feeds member k the affine
re-expression of that condition in its own normalised units (`member_affine`:
x_k = x * scale_k + shift_k, exact up to the normaliser's clip), held as constants in the
parameters.
"""

import jax
import jax.numpy as jnp
import numpy as np
import optax

from agents.cvae.config import CVAEConfig
from agents.cvae.learning import CVAE, build_cvae, make_cvae
from agents.her import normalization

EMBEDDING_DIM = 8


def make_run_cvae(config: CVAEConfig, condition_dim: int, action_dim: int) -> CVAE:
    """The CVAE of a run: one model, or the fusion of its `init_from` members."""
    if len(config.init_from) < 2:
        return make_cvae(config, condition_dim, action_dim)
    if config.fusion == "ensemble":
        return make_ensemble_cvae(config, condition_dim, action_dim, len(config.init_from))
    return make_distilled_cvae(config, condition_dim, action_dim, len(config.init_from))


def pooled_statistics(member_stats):
    """The members' normaliser statistics summed: what all their data together give."""
    return jax.tree.map(lambda *x: sum(np.asarray(v, np.float64) for v in x), *member_stats)


def member_affine(member_stats, pooled, eps: float):
    """(scale [K, C], shift [K, C]) taking a condition normalised with `pooled` into each
    member's own normalised units: x_k = (x * s + m - m_k) / s_k."""
    mean, std = (np.concatenate(parts) for parts in _mean_std(pooled, eps))
    scales, shifts = [], []
    for stats in member_stats:
        mean_k, std_k = (np.concatenate(parts) for parts in _mean_std(stats, eps))
        scales.append(std / std_k)
        shifts.append((mean - mean_k) / std_k)
    return np.stack(scales).astype(np.float32), np.stack(shifts).astype(np.float32)


def _mean_std(stats, eps):
    pairs = [normalization.mean_std(part, eps) for part in stats]
    return [np.asarray(m) for m, _ in pairs], [np.asarray(s) for _, s in pairs]


def make_ensemble_cvae(config: CVAEConfig, condition_dim: int, action_dim: int, members: int):
    """The mixture of `members` CVAEs of one architecture. Parameters: `{"members": stacked
    member parameters, "scale", "shift": [K, C] (constants)}`."""
    base = make_cvae(config, condition_dim, action_dim)
    keys = lambda key: jax.random.split(key, members)  # noqa: E731

    def member_conditions(params, condition):
        scale = jax.lax.stop_gradient(params["scale"])[:, None, :]
        shift = jax.lax.stop_gradient(params["shift"])[:, None, :]
        return condition[None] * scale + shift  # [K, B, C]

    def init_params(key):
        stacked = jax.vmap(lambda k: base.init(k).params)(keys(key))
        identity = jnp.ones((members, condition_dim)), jnp.zeros((members, condition_dim))
        return {"members": stacked, "scale": identity[0], "shift": identity[1]}

    def loss(params, condition, action, weights, key):
        values, metrics = jax.vmap(base.loss, in_axes=(0, 0, None, None, 0))(
            params["members"], member_conditions(params, condition), action, weights, keys(key)
        )
        return jnp.sum(values), jax.tree.map(jnp.mean, metrics)

    def sample(params, condition, key, num_samples: int):
        sample_key, pick_key = jax.random.split(key)
        every = jax.vmap(base.sample, in_axes=(0, 0, 0, None))(
            params["members"], member_conditions(params, condition), keys(sample_key), num_samples
        )  # [K, M, B, A]
        pick = jax.random.randint(pick_key, every.shape[1:3], 0, members)  # [M, B]
        return jnp.take_along_axis(every, pick[None, ..., None], axis=0)[0]

    def log_prob(params, condition, action, key):
        each = jax.vmap(base.log_prob, in_axes=(0, 0, None, 0))(
            params["members"], member_conditions(params, condition), action, keys(key)
        )  # [K, B]
        return jax.nn.logsumexp(each, axis=0) - jnp.log(members)

    return build_cvae(config, condition_dim, action_dim, init_params, loss, sample, log_prob)


def _distilled_functions(config: CVAEConfig, condition_dim: int, action_dim: int, members: int):
    """(init_params, loss, sample, log_prob) of the distilled CVAE; `loss` and `sample` take
    the task row (an int or [B] ints; default K, the run's own task)."""
    student = make_cvae(config, condition_dim + EMBEDDING_DIM, action_dim)

    def conditioned(params, condition, task):
        embedding = params["embedding"][task]
        embedding = jnp.broadcast_to(embedding, condition.shape[:-1] + (EMBEDDING_DIM,))
        return jnp.concatenate([condition, embedding], axis=-1)

    def init_params(key):
        student_key, embedding_key = jax.random.split(key)
        embedding = jax.random.normal(embedding_key, (members + 1, EMBEDDING_DIM))
        return {"student": student.init(student_key).params, "embedding": embedding}

    def loss(params, condition, action, weights, key, task=members):
        inputs = conditioned(params, condition, task)
        return student.loss(params["student"], inputs, action, weights, key)

    def sample(params, condition, key, num_samples: int, task=members):
        inputs = conditioned(params, condition, task)
        return student.sample(params["student"], inputs, key, num_samples)

    def log_prob(params, condition, action, key):
        inputs = conditioned(params, condition, members)
        return student.log_prob(params["student"], inputs, action, key)

    return init_params, loss, sample, log_prob


def make_distilled_cvae(config: CVAEConfig, condition_dim: int, action_dim: int, members: int):
    """One CVAE over [condition, task embedding]. Parameters: `{"student": its parameters,
    "embedding": [K + 1, E]}`; rows 0..K-1 are the members' tasks, row K the run's own."""
    functions = _distilled_functions(config, condition_dim, action_dim, members)
    return build_cvae(config, condition_dim, action_dim, *functions)


def distill(
    config: CVAEConfig,
    action_dim: int,
    members_params,
    conditions,
    affine,
    key,
    steps: int,
    batch_size: int,
):
    """Trains a distilled CVAE on actions its members sample on their own tasks' states.

    Args:
        config: the run's CVAE settings (the members' architecture).
        action_dim: the actions' size.
        members_params: the members' parameters, stacked [K, ...].
        conditions: [K, N, C] each member's states, normalised as the fused CVAE's inputs.
        affine: `member_affine`'s (scale, shift) [K, C] each.
        steps, batch_size: SGD steps; rows per member per step.

    Returns:
        `(CVAEState, metrics of the last step)`, the run's own task embedding set to the mean
        of the members'.
    """
    members, _, condition_dim = conditions.shape
    member_cvae = make_cvae(config, condition_dim, action_dim)
    functions = _distilled_functions(config, condition_dim, action_dim, members)
    init_params, loss = functions[:2]
    cvae = build_cvae(config, condition_dim, action_dim, *functions)
    optimizer = optax.adam(config.learning_rate)
    scale, shift = (jnp.asarray(x)[:, None] for x in affine)
    conditions = jnp.asarray(conditions)
    tasks = jnp.repeat(jnp.arange(members), batch_size)

    def step(carry, step_key):
        params, opt_state = carry
        row_key, act_key, loss_key = jax.random.split(step_key, 3)
        rows = jax.random.randint(row_key, (members, batch_size, 1), 0, conditions.shape[1])
        condition = jnp.take_along_axis(conditions, rows, axis=1)  # [K, b, C]
        actions = jax.vmap(lambda p, c, k: member_cvae.sample(p, c, k, 1)[0])(
            members_params, condition * scale + shift, jax.random.split(act_key, members)
        )
        flat_condition = condition.reshape(-1, condition_dim)
        flat_action = actions.reshape(-1, actions.shape[-1])
        weights = jnp.ones(flat_action.shape[0])
        (value, metrics), grads = jax.value_and_grad(loss, has_aux=True)(
            params, flat_condition, flat_action, weights, loss_key, tasks
        )
        updates, opt_state = optimizer.update(grads, opt_state)
        return (optax.apply_updates(params, updates), opt_state), {"loss": value, **metrics}

    params = init_params(jax.random.fold_in(key, 0))
    (params, _), metrics = jax.jit(lambda carry, keys: jax.lax.scan(step, carry, keys))(
        (params, optimizer.init(params)), jax.random.split(key, steps)
    )
    embedding = params["embedding"].at[members].set(jnp.mean(params["embedding"][:members], 0))
    state = cvae.with_params({**params, "embedding": embedding})
    return state, jax.tree.map(lambda x: float(x[-1]), metrics)
