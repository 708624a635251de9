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


def test_hand_goal_settings_sample_only_inside_their_regions():
    import math

    import numpy as np
    from scipy.spatial.transform import Rotation

    from tasks import goal_settings
    from tasks.hand import PARALLEL_UP_FACES, _up_face, sample_rotation

    random_state = np.random.RandomState(0)
    for setting in goal_settings.SETTINGS["hand_block_rotate_z"]:
        low, high = setting.goal_rotation.yaw_range
        for _ in range(200):
            quat = sample_rotation("z", random_state, setting.goal_rotation)
            yaw = 2 * math.atan2(quat[3], quat[0])  # a turn about z: (cos, 0, 0, sin) of yaw / 2
            turns = (yaw - low) / (2 * math.pi)
            assert low - 1e-9 <= yaw - 2 * math.pi * math.floor(turns) <= high + 1e-9
    for setting in goal_settings.SETTINGS["hand_block_rotate_parallel"]:
        region = setting.goal_rotation
        faces = {_up_face(sample_rotation("parallel", random_state, region)) for _ in range(200)}
        assert faces <= set(region.up_faces or goal_settings.FACES)
        assert len(faces) == len(region.up_faces or goal_settings.FACES)
    assert sorted(set(PARALLEL_UP_FACES)) == sorted(goal_settings.FACES)
    for setting in goal_settings.SETTINGS["hand_egg_rotate"]:
        region = setting.goal_rotation
        axes = np.stack(
            [
                Rotation.from_quat(
                    sample_rotation("xyz", random_state, region), scalar_first=True
                ).apply([0.0, 0.0, 1.0])
                for _ in range(200)
            ]
        )
        angles = np.arccos(np.clip(axes @ np.asarray(region.cone_axis), -1, 1))
        assert angles.max() <= region.cone_angle + 1e-9
        assert angles.mean() > region.cone_angle / 3  # spread over the cone, not a point
    # The default region keeps the task's own distribution, draw for draw.
    a, b = np.random.RandomState(3), np.random.RandomState(3)
    for mode in ("z", "parallel", "xyz"):
        np.testing.assert_array_equal(
            sample_rotation(mode, a), sample_rotation(mode, b, goal_settings.RotationRegion())
        )


def test_a_hand_goal_setting_reaches_the_task_and_bad_regions_raise():
    import numpy as np
    import pytest

    import tasks
    from tasks import goal_settings

    kwargs = goal_settings.task_kwargs("hand_block_rotate_z", "yaw_left")
    env = tasks.load("hand_block_rotate_z", seed=0, **kwargs)
    env.reset()
    for _ in range(20):
        _, quat = env.task.sample_goal(env.physics, env.random_state)
        yaw = 2 * np.arctan2(quat[3], quat[0])
        assert np.radians(45) - 1e-9 <= yaw <= np.radians(135) + 1e-9
    cone = goal_settings.task_kwargs("hand_egg_rotate", "up")
    with pytest.raises(ValueError, match="cone_axis needs a task with xyz"):
        tasks.load("hand_block_rotate_z", **cone)
    with pytest.raises(ValueError, match="unknown goal setting 'yaw_lef'.*did you mean 'yaw_left'"):
        goal_settings.get("hand_block_rotate_z", "yaw_lef")
