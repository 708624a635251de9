"""Task feature transforms: declared parts match the tasks' values; maps round-trip and raise."""

import numpy as np
import pytest

import tasks
from tasks.adapter import GoalEnv, feature_map, from_shared, shared_space, to_shared


def _parts(spec, observation):
    out, start = {}, 0
    for name, size in spec.observation_fields:
        out[name] = observation[start : start + size]
        start += size
    return out


@pytest.mark.parametrize(
    "task, part",
    [
        ("fetch_reach", "grip_pos"),
        ("fetch_push", "object_pos"),
        ("hand_reach", "fingertip_pos"),
        ("hand_block_rotate_z", "object_pose"),
        ("hand_egg_rotate", "object_pose"),
    ],
)
def test_declared_parts_hold_what_their_names_say(task, part):
    env = GoalEnv(tasks.load(task, seed=0))
    spec = env.goal_spec
    assert sum(size for _, size in spec.observation_fields) == spec.observation_dim
    assert sum(size for _, size in spec.goal_fields) == spec.goal_dim
    timestep = env.reset()
    for _ in range(3):
        timestep = env.step(np.random.default_rng(0).uniform(-1, 1, spec.action_dim))
    obs = timestep.observation
    # The part the achieved goal is made of, at its declared place.
    np.testing.assert_allclose(_parts(spec, obs.observation)[part], obs.achieved_goal, atol=1e-6)
    if task.startswith("fetch_push"):
        parts = _parts(spec, obs.observation)
        np.testing.assert_allclose(
            parts["object_rel_pos"], parts["object_pos"] - parts["grip_pos"], atol=1e-6
        )


def test_touch_sensors_are_a_part_of_their_own():
    spec = tasks.load("hand_block_rotate_z", touch_sensors="boolean").task.goal_spec
    assert spec.observation_dim == 79 and spec.observation_fields[-1] == ("touch_boolean", 18)


def test_shared_space_round_trips_and_checks_shapes():
    reach = tasks.load("fetch_reach").task.goal_spec.observation_fields
    push = tasks.load("fetch_push").task.goal_spec.observation_fields
    space = shared_space(reach, push)
    assert sum(size for _, size in space) == 25  # reach's parts are all among push's
    values = np.random.default_rng(0).normal(size=(4, 2, 10)).astype(np.float32)
    shared = to_shared(values, reach, space)
    assert shared.shape == (4, 2, 25) and shared.dtype == np.float32
    np.testing.assert_array_equal(from_shared(shared, space, reach), values)
    assert np.count_nonzero(shared) == values.size
    with pytest.raises(ValueError, match="last axis of 10"):
        to_shared(values[..., :9], reach, space)
    with pytest.raises(ValueError, match="last axis of 25"):
        from_shared(shared[..., :24], space, reach)
    with pytest.raises(ValueError, match="sizes 3 and 4"):
        shared_space((("grip_pos", 3),), (("grip_pos", 4),))


def test_feature_maps_between_tasks():
    spec = {name: tasks.load(name).task.goal_spec for name in ("hand_reach", "hand_block_rotate_z")}
    fmap = feature_map(
        spec["hand_reach"], spec["hand_block_rotate_z"], "hand_reach", "hand_block_rotate_z"
    )
    assert fmap.shared == ("hand_qpos", "hand_qvel")
    assert fmap.learned == ("object_velp", "object_velr_body", "object_pose", "object_target_pose")
    assert fmap.dropped == ("fingertip_pos", "fingertip_targets")
    assert fmap.observation.shape == (61,) and fmap.goal.shape == (7,)
    np.testing.assert_array_equal(fmap.observation[:48], np.arange(48))
    assert (fmap.observation[48:] == -1).all() and (fmap.goal == -1).all()
    rows = fmap.condition_rows()
    assert rows.shape == (68,) and (rows[48:] == -1).all()
    same = feature_map(spec["hand_block_rotate_z"], spec["hand_block_rotate_z"], "a", "b")
    assert same.identity and (same.condition_rows() == np.arange(68)).all()
    push = tasks.load("fetch_push").task.goal_spec
    with pytest.raises(ValueError, match=r"hand_reach \(observation 63, goal 15\).*fetch_push"):
        feature_map(spec["hand_reach"], push, "hand_reach", "fetch_push")
