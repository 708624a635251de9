"""Running mean/std normalisation as pure functions (the baselines HER normaliser).

Statistics are sums in float32 and are updated from relabelled samples; normalised values are
clipped to +-clip. The standard deviation never falls below `eps` (baselines: 0.01).
"""

from typing import NamedTuple

import jax
import jax.numpy as jnp


class RunningStatistics(NamedTuple):
    """Sufficient statistics of the values seen so far.

    Attributes:
        count: [] number of values.
        total: [dim] sum of the values.
        total_squares: [dim] sum of their squares.
    """

    count: jax.Array
    total: jax.Array
    total_squares: jax.Array


def init_statistics(dim: int) -> RunningStatistics:
    return RunningStatistics(jnp.zeros((), jnp.float32), jnp.zeros(dim), jnp.zeros(dim))


def update(stats: RunningStatistics, values: jax.Array) -> RunningStatistics:
    """Adds `values` [..., dim] to the statistics."""
    flat = values.reshape(-1, values.shape[-1]).astype(jnp.float32)
    return RunningStatistics(
        stats.count + flat.shape[0],
        stats.total + flat.sum(axis=0),
        stats.total_squares + jnp.square(flat).sum(axis=0),
    )


def mean_std(stats: RunningStatistics, eps: float) -> tuple[jax.Array, jax.Array]:
    """Mean and standard deviation, std >= eps; (0, 1) before any update."""
    count = jnp.maximum(stats.count, 1.0)
    mean = stats.total / count
    variance = stats.total_squares / count - jnp.square(mean)
    std = jnp.sqrt(jnp.maximum(eps**2, variance))
    has_data = stats.count > 0
    return jnp.where(has_data, mean, 0.0), jnp.where(has_data, std, 1.0)


def normalize(stats: RunningStatistics, values: jax.Array, eps: float, clip: float) -> jax.Array:
    """(values - mean) / std, clipped to [-clip, clip]; values [..., dim]."""
    mean, std = mean_std(stats, eps)
    return jnp.clip((values - mean) / std, -clip, clip)
