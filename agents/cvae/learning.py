"""The CVAE learner: state, one training step, sampling, and its own checkpoints.

Self-contained: `make_cvae(config, condition_dim, action_dim)` gives pure functions over a
`CVAEState`; `save_cvae` / `load_cvae` write and read it alone, so a CVAE trained in one run can
be carried into another (other goal settings, another task with the same sizes).
"""

import dataclasses
import functools
import pathlib
from collections.abc import Callable
from typing import NamedTuple

import jax
import jax.numpy as jnp
import optax

from agents import carry, checkpoint
from agents.cvae import losses
from agents.cvae.config import CVAEConfig
from agents.cvae.networks import make_cvae_networks

# Conditions per training batch used for the running mean of the sampled-action variance.
VARIANCE_SUBSET = 64


class CVAEState(NamedTuple):
    """Parameters, optimiser state and the running mean of the sampled-action variance."""

    params: dict
    opt_state: optax.OptState
    variance_mean: jax.Array  # [A], for the variance-scaled exploration noise
    steps: jax.Array


@dataclasses.dataclass(frozen=True)
class CVAE:
    """Pure functions of the CVAE.

    Attributes:
        init: `key -> CVAEState`.
        loss: `(params, condition [B, C], action [B, A], weights [B], key) -> (loss, metrics)`.
        train_step: `(state, condition, action, weights, key) -> (state, metrics)`.
        sample: `(params, condition [B, C], key, num_samples) -> actions [M, B, A]`.
        log_prob: `(params, condition, action, key) -> [B]` IWAE estimate of log p(a | s, g).
        with_params: `params -> CVAEState` with a fresh optimiser.
    """

    init: Callable
    loss: Callable
    train_step: Callable
    sample: Callable
    log_prob: Callable
    config: CVAEConfig
    condition_dim: int
    action_dim: int
    with_params: Callable


def make_cvae(config: CVAEConfig, condition_dim: int, action_dim: int) -> CVAE:
    """Builds the CVAE's pure functions (one model; `agents.cvae.fusion.make_run_cvae` builds
    the fused ones a run guided by several CVAEs has)."""
    latent_dim = config.latent_dim or 2 * action_dim
    networks = make_cvae_networks(config.hidden_sizes, latent_dim, action_dim)

    def init_params(key):
        return networks.init(key, jnp.zeros((1, condition_dim)), jnp.zeros((1, action_dim)))

    def sample(params, condition, key, num_samples: int):
        return losses.sample_actions(params, networks, condition, key, num_samples)

    def log_prob(params, condition, action, key):
        return losses.iwae_log_prob(params, networks, condition, action, key, config.iwae_samples)

    loss = functools.partial(losses.cvae_loss, config, networks)
    return build_cvae(config, condition_dim, action_dim, init_params, loss, sample, log_prob)


def build_cvae(
    config: CVAEConfig, condition_dim: int, action_dim: int, init_params, loss, sample, log_prob
) -> CVAE:
    """A CVAE of given parameter, loss, sampling and density functions, with the state,
    optimiser and training step every CVAE shares."""
    optimizer = optax.adam(config.learning_rate)

    def with_params(params) -> CVAEState:
        """A state of these parameters with a fresh optimiser (a fused CVAE's start)."""
        return CVAEState(
            params,
            optimizer.init(params),
            jnp.full((action_dim,), 0.1, jnp.float32),
            jnp.zeros((), jnp.int32),
        )

    def init(key) -> CVAEState:
        return with_params(init_params(key))

    def train_step(state: CVAEState, condition, action, weights, key):
        loss_key, sample_key = jax.random.split(key)
        if config.frozen:
            # A carried-over CVAE stays as it came: its loss on this run's data is measured only.
            value, metrics = loss(state.params, condition, action, weights, loss_key)
            params, opt_state = state.params, state.opt_state
        else:
            (value, metrics), grads = jax.value_and_grad(loss, has_aux=True)(
                state.params, condition, action, weights, loss_key
            )
            updates, opt_state = optimizer.update(grads, state.opt_state)
            params = optax.apply_updates(state.params, updates)
        metrics = {
            "cvae/loss": value,
            "cvae/data_fraction": jnp.mean((weights > 0).astype(jnp.float32)),
            **metrics,
        }
        variance_mean = state.variance_mean
        if config.variance_exploration:
            # Running mean of the per-dimension variance of sampled actions (the noise scale's
            # unit). A subset of the batch is plenty for a running mean and keeps the step cheap.
            subset = condition[:VARIANCE_SUBSET]
            samples = sample(params, subset, sample_key, config.exploration_samples)
            variance = jnp.mean(jnp.var(samples, axis=0), axis=0)
            variance_mean = 0.99 * state.variance_mean + 0.01 * variance
            metrics["cvae/action_variance"] = jnp.mean(variance)
        return CVAEState(params, opt_state, variance_mean, state.steps + 1), metrics

    return CVAE(
        init, loss, train_step, sample, log_prob, config, condition_dim, action_dim, with_params
    )


def save_cvae(path: pathlib.Path, state: CVAEState, cvae: CVAE, normalizer=None) -> pathlib.Path:
    """Writes a CVAE alone (with the normaliser statistics its conditions were built with) as
    a checkpoint of kind "cvae" (`agents.checkpoint`)."""
    payload = {
        "config": dataclasses.asdict(cvae.config),
        "condition_dim": cvae.condition_dim,
        "action_dim": cvae.action_dim,
        "state": checkpoint.as_tree(state),
        "normalizer": None if normalizer is None else checkpoint.as_tree(normalizer),
    }
    return checkpoint.save(path, payload, kind="cvae")


def load_cvae(path: pathlib.Path, cvae: CVAE, feature_map_of=None) -> tuple[CVAEState, object]:
    """Reads a CVAE saved by `save_cvae` into the shapes of `cvae`.

    Args:
        feature_map_of: `(saved normaliser statistics) -> FeatureMap or None`: how the saved
            CVAE's conditions map onto this run's (`tasks.common.features`); with a map, the
            CVAE and its statistics are carried through it (`agents.carry`).

    Returns:
        The CVAE state and the saved normaliser statistics (a `SavedTree`, or None).

    Raises:
        CheckpointError: the file is missing, corrupt, not a CVAE, or its sizes differ.
    """
    payload = checkpoint.load(
        path, kind="cvae", required=("condition_dim", "action_dim", "state", "normalizer")
    )
    fmap = None
    if feature_map_of is not None and payload["normalizer"] is not None:
        fmap = feature_map_of(payload["normalizer"])
    if fmap is not None:
        rows = fmap.condition_rows()
        payload["state"] = carry.carry_params(payload["state"], rows, sum(fmap.source_dims))
        normalizer = payload["normalizer"]
        parts = [
            carry.carry_stats(normalizer.subtree(f"[{i}]"), index)
            for i, index in enumerate((fmap.observation, fmap.goal))
        ]
        payload["normalizer"] = checkpoint.SavedTree(
            tuple(f"[{i}]{path}" for i, part in enumerate(parts) for path in part.paths),
            tuple(leaf for part in parts for leaf in part.leaves),
        )
        payload["condition_dim"] = len(rows)
    sizes = (payload["condition_dim"], payload["action_dim"])
    if sizes != (cvae.condition_dim, cvae.action_dim):
        raise checkpoint.CheckpointError(
            f"CVAE {path} was trained on conditions {sizes[0]} / actions {sizes[1]}, this run "
            f"has {cvae.condition_dim} / {cvae.action_dim}"
        )
    template = cvae.init(jax.random.PRNGKey(0))
    state = checkpoint.restore_like(template, payload["state"], f"CVAE {path}")
    return state, payload["normalizer"]
