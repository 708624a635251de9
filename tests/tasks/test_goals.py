"""Goal functions: broadcasting, NumPy/JAX agreement, jit."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from tasks.common.goals import goal_distance, position_goal_fns


def test_broadcasts_over_leading_axes_and_agrees_with_jax():
    rng = np.random.default_rng(0)
    achieved = rng.normal(size=(4, 5, 3)).astype(np.float32) * 0.05
    desired = rng.normal(size=(4, 5, 3)).astype(np.float32) * 0.05
    reward_fn, success_fn = position_goal_fns(0.05, "sparse")
    reward = reward_fn(achieved, desired)
    assert reward.shape == (4, 5) and reward.dtype == np.float32
    np.testing.assert_array_equal(reward, success_fn(achieved, desired) - 1.0)
    np.testing.assert_array_equal(reward, np.asarray(jax.jit(reward_fn)(achieved, desired)))
    np.testing.assert_array_equal(reward, np.asarray(reward_fn(jnp.asarray(achieved), desired)))
    distance = np.linalg.norm(achieved - desired, axis=-1)
    np.testing.assert_array_equal(reward, -(distance >= 0.05).astype(np.float32))


def test_dense_reward_and_distance():
    reward_fn, _ = position_goal_fns(0.05, "dense")
    achieved, desired = np.array([0.0, 0.0, 0.0]), np.array([0.3, 0.4, 0.0])
    assert goal_distance(achieved, desired) == pytest.approx(0.5)
    assert reward_fn(achieved, desired) == pytest.approx(-0.5)
    assert float(jax.jit(reward_fn)(achieved, desired)) == pytest.approx(-0.5)


def test_bad_goal_settings():
    with pytest.raises(ValueError):
        position_goal_fns(0.0, "sparse")
    with pytest.raises(ValueError):
        position_goal_fns(0.05, "shaped")
