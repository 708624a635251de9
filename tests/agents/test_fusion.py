"""Fused CVAEs: the ensemble and the distilled CVAE reproduce their members' modes on a toy."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents.cvae import fusion
from agents.cvae.config import CVAEConfig
from agents.cvae.learning import make_cvae
from agents.her.normalization import RunningStatistics

TOY = CVAEConfig(enabled=True, hidden_sizes=(64, 64), latent_dim=2)
N = 1000.0


def _stats(mean, var):
    """Statistics of N values of a mean and variance: (observation [1], goal [1] at 0, 1)."""

    def one(m, v):
        return RunningStatistics(np.float32(N), np.array([m * N]), np.array([(v + m * m) * N]))

    return (one(mean, var), one(0.0, 1.0))


def _member(offset, seed):
    """A CVAE of a = offset + 0.2 c (+ noise) on conditions [c, 0] in its own units."""
    cvae = make_cvae(TOY, 2, 1)
    state = cvae.init(jax.random.PRNGKey(seed))
    step = jax.jit(cvae.train_step)
    rng = np.random.default_rng(seed)
    for i in range(1000):
        c = rng.normal(size=(256, 1)).astype(np.float32)
        action = (offset + 0.2 * c + 0.05 * rng.normal(size=c.shape)).astype(np.float32)
        condition = np.concatenate([c, np.zeros_like(c)], -1)
        state, _ = step(state, condition, action, jnp.ones(256), jax.random.PRNGKey(i))
    return state.params


@pytest.fixture(scope="module")
def members():
    # Member A saw raw x ~ N(0, 1); member B raw x ~ N(1, 2^2): their normalisers differ.
    stats = [_stats(0.0, 1.0), _stats(1.0, 4.0)]
    params = [_member(0.5, 0), _member(-0.5, 1)]
    pooled = fusion.pooled_statistics(stats)
    affine = fusion.member_affine(stats, pooled, 0.01)
    stacked = jax.tree.map(lambda *x: jnp.stack(x), *params)
    return stats, pooled, affine, stacked


def _pooled_condition(pooled, raw_x, rows):
    mean, var = 0.5, (1.0 + 5.0) / 2 - 0.25  # of the two members' raw x together
    total = np.asarray(pooled[0].total)[0] / N / 2
    assert total == pytest.approx(mean)
    x = (raw_x - mean) / np.sqrt(var)
    return np.tile(np.array([[x, 0.0]], np.float32), (rows, 1))


def test_member_affine_re_expresses_the_pooled_units():
    stats = [_stats(0.0, 1.0), _stats(1.0, 4.0)]
    pooled = fusion.pooled_statistics(stats)
    scale, shift = fusion.member_affine(stats, pooled, 0.01)
    x_raw = 1.0
    x_pooled = (x_raw - 0.5) / np.sqrt(2.75)
    np.testing.assert_allclose(x_pooled * scale[:, 0] + shift[:, 0], [1.0, 0.0], atol=1e-5)
    np.testing.assert_allclose(scale[:, 1], 1.0) and np.testing.assert_allclose(shift[:, 1], 0)


def test_the_ensemble_is_the_mixture_of_its_members(members):
    _, pooled, affine, stacked = members
    ensemble = fusion.make_ensemble_cvae(TOY, 2, 1, 2)
    params = {"members": stacked, "scale": affine[0], "shift": affine[1]}
    # Raw x = 1: member A (its c = 1) says 0.7, member B (its c = 0) says -0.5.
    condition = _pooled_condition(pooled, 1.0, 4000)
    samples = np.asarray(ensemble.sample(params, condition, jax.random.PRNGKey(0), 1))[0, :, 0]
    near_a, near_b = np.mean(np.abs(samples - 0.7) < 0.2), np.mean(np.abs(samples + 0.5) < 0.2)
    assert 0.4 < near_a < 0.6 and 0.4 < near_b < 0.6 and near_a + near_b > 0.95
    # Its density: about half member A's at A's mode, far above B's there.
    member = make_cvae(TOY, 2, 1)
    action = np.full((4000, 1), 0.7, np.float32)
    key = jax.random.PRNGKey(1)
    mixture = float(jnp.mean(ensemble.log_prob(params, condition, action, key)))
    member_a = float(
        jnp.mean(
            member.log_prob(
                jax.tree.map(lambda x: x[0], stacked),
                condition * affine[0][0] + affine[1][0],
                action,
                key,
            )
        )
    )
    assert mixture == pytest.approx(member_a - np.log(2), abs=0.3)
    # It trains: a step moves every member.
    state = ensemble.with_params(params)
    moved, _ = jax.jit(ensemble.train_step)(
        state, condition[:256], action[:256], jnp.ones(256), jax.random.PRNGKey(2)
    )
    for before, after in zip(
        jax.tree.leaves(params["members"]), jax.tree.leaves(moved.params["members"])
    ):
        assert not np.allclose(before, after)
    np.testing.assert_array_equal(moved.params["scale"], params["scale"])


def test_the_distilled_cvae_reproduces_each_member_under_its_embedding(members):
    _, pooled, affine, stacked = members
    rng = np.random.default_rng(3)
    raw = [rng.normal(0.0, 1.0, 2000), rng.normal(1.0, 2.0, 2000)]  # each member's own states
    conditions = np.stack(
        [np.stack([(x - 0.5) / np.sqrt(2.75), np.zeros_like(x)], -1) for x in raw]
    ).astype(np.float32)
    state, metrics = fusion.distill(
        TOY, 1, stacked, conditions, affine, jax.random.PRNGKey(4), 1000, 128
    )
    assert np.isfinite(metrics["loss"])
    _, _, sample, _ = fusion._distilled_functions(TOY, 2, 1, 2)
    condition = _pooled_condition(pooled, 1.0, 2000)
    for task, mode in ((0, 0.7), (1, -0.5)):
        samples = np.asarray(sample(state.params, condition, jax.random.PRNGKey(5), 1, task))
        assert abs(np.median(samples) - mode) < 0.1, (task, np.median(samples))
        assert np.mean(np.abs(samples - mode) < 0.2) > 0.8
    # The run's own task starts at the members' mean embedding.
    embedding = np.asarray(state.params["embedding"])
    np.testing.assert_allclose(embedding[2], embedding[:2].mean(0), atol=1e-6)
    run_cvae = fusion.make_run_cvae(
        dataclasses.replace(TOY, init_from=("a", "b"), fusion="distilled"), 2, 1
    )
    assert run_cvae.sample(state.params, condition, jax.random.PRNGKey(6), 3).shape == (3, 2000, 1)
