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


def _random_quaternions(rng, count):
    q = rng.normal(size=(count, 4))
    return q / np.linalg.norm(q, axis=-1, keepdims=True)


def test_rotation_distance_properties():
    from tasks.common.goals import axis_distance, quaternion_multiply, rotation_distance

    rng = np.random.default_rng(0)
    a, b = _random_quaternions(rng, 500), _random_quaternions(rng, 500)
    d = rotation_distance(a, b)
    np.testing.assert_allclose(d, rotation_distance(b, a), atol=1e-6)  # symmetric
    np.testing.assert_allclose(rotation_distance(a, a), 0.0, atol=1e-6)  # zero at equality
    np.testing.assert_allclose(rotation_distance(a, -a), 0.0, atol=1e-6)  # q == -q
    np.testing.assert_allclose(d, rotation_distance(-a, b), atol=1e-6)
    assert np.all((d >= 0) & (d <= np.pi + 1e-6))
    # A rotation by angle t about any axis is t away.
    angle = rng.uniform(0, np.pi, 500)
    axis = rng.normal(size=(500, 3))
    axis /= np.linalg.norm(axis, axis=-1, keepdims=True)
    turn = np.concatenate([np.cos(angle / 2)[:, None], np.sin(angle / 2)[:, None] * axis], -1)
    np.testing.assert_allclose(rotation_distance(quaternion_multiply(turn, a), a), angle, atol=1e-5)
    # The pen's distance ignores spin about its own (local z) axis.
    spin = np.stack([np.cos(angle / 2), 0 * angle, 0 * angle, np.sin(angle / 2)], -1)
    np.testing.assert_allclose(axis_distance(quaternion_multiply(a, spin), a), 0.0, atol=1e-3)
    np.testing.assert_allclose(rotation_distance(quaternion_multiply(a, spin), a), angle, atol=1e-5)
    np.testing.assert_allclose(
        np.asarray(jax.jit(rotation_distance)(a, b)), d, atol=1e-4
    )  # float32 under jit
