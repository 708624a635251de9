"""Hand manipulation tasks: episodes, resting object, goal modes, action mapping, batching."""

import mujoco
import numpy as np
import pytest

import tasks
from tasks.adapter import GoalEnv
from tasks.batched import STATE_SPEC, BatchedGoalEnv
from tasks.common.goals import rotation_distance

HAND_TASKS = tasks.names_by_tag("manipulate")


@pytest.fixture(scope="module")
def hand_envs():
    return {name: GoalEnv(tasks.load(name, seed=0)) for name in HAND_TASKS}


@pytest.mark.parametrize("name", HAND_TASKS)
def test_episode_length_shapes_and_resting_object(hand_envs, name):
    env = hand_envs[name]
    spec = env.goal_spec
    assert (spec.observation_dim, spec.goal_dim, spec.action_dim) == (61, 7, 20)
    timestep = env.reset()
    start = timestep.observation.achieved_goal.copy()
    steps = 0
    while not timestep.last():
        timestep = env.step(np.zeros(20))  # neutral action: mid-range pose
        steps += 1
        assert timestep.observation.achieved_goal[2] > 0.04  # still in the palm
    assert steps == spec.episode_length == 100
    assert timestep.observation.observation.shape == (61,)
    # The object rests: it moves less than 2 cm over the whole episode.
    assert np.linalg.norm(timestep.observation.achieved_goal[:3] - start[:3]) < 0.02
    reward = spec.reward_fn(timestep.observation.achieved_goal, timestep.observation.desired_goal)
    assert reward == timestep.reward


def _goals(name, count=60, seed=3):
    env = GoalEnv(tasks.load(name, seed=seed))
    return np.stack([env.reset().observation.desired_goal for _ in range(count)]).astype(float)


def test_rotate_z_goals_only_change_yaw():
    quats = _goals("hand_block_rotate_z")[:, 3:]
    np.testing.assert_allclose(quats[:, 1:3], 0.0, atol=1e-6)  # rotations about z only
    yaw = 2 * np.arctan2(quats[:, 3], quats[:, 0])
    assert np.ptp(np.mod(yaw, 2 * np.pi)) > 3.0  # spread over the circle


def test_parallel_goals_keep_a_face_up():
    for quat in _goals("hand_block_rotate_parallel")[:, 3:]:
        matrix = np.empty(9)
        mujoco.mju_quat2Mat(matrix, quat / np.linalg.norm(quat))
        world_z_in_body = matrix.reshape(3, 3)[2]  # the body axes' z components
        assert np.isclose(np.abs(world_z_in_body).max(), 1.0, atol=1e-5)


def test_position_goals_follow_the_target_ranges():
    env = GoalEnv(tasks.load("hand_egg", seed=2))
    for _ in range(40):
        obs = env.reset().observation
        offset = obs.desired_goal[:3] - obs.achieved_goal[:3]
        assert -0.04 - 1e-4 <= offset[0] <= 0.04 + 1e-4
        assert -0.06 - 1e-4 <= offset[1] <= 0.02 + 1e-4
        assert -1e-4 <= offset[2] <= 0.06 + 1e-4


def test_success_needs_the_rotation_and_q_equals_minus_q(hand_envs):
    spec = hand_envs["hand_block_rotate_xyz"].goal_spec
    goal = np.array([1.0, 0.9, 0.17, 1.0, 0.0, 0.0, 0.0])
    assert spec.success_fn(goal, goal) == 1.0
    flipped = goal.copy()
    flipped[3:] *= -1
    assert spec.success_fn(flipped, goal) == 1.0
    turned = goal.copy()
    turned[3:] = [np.cos(0.1), np.sin(0.1), 0, 0]  # 0.2 rad away
    assert spec.success_fn(turned, goal) == 0.0
    assert rotation_distance(turned[3:], goal[3:]) == pytest.approx(0.2, abs=1e-6)
    # The pen ignores spin about its own axis.
    pen = hand_envs["hand_pen_rotate"].goal_spec
    spun = goal.copy()
    spun[3:] = [np.cos(0.5), 0, 0, np.sin(0.5)]
    assert pen.success_fn(spun, goal) == 1.0


def test_action_mapping_hits_both_ends_of_each_control_range(hand_envs):
    env = hand_envs["hand_block"]
    env.reset()
    task, data = env.task, env.physics.data
    low, high = task.layout.ctrl_low, task.layout.ctrl_high
    task.apply_action(data, np.ones(20))
    np.testing.assert_allclose(data.ctrl[task.layout.actuators], high)
    task.apply_action(data, -np.ones(20))
    np.testing.assert_allclose(data.ctrl[task.layout.actuators], low)
    task.apply_action(data, np.zeros(20))
    np.testing.assert_allclose(data.ctrl[task.layout.actuators], (low + high) / 2)


def test_bad_actions_and_settings(hand_envs):
    env = hand_envs["hand_egg"]
    env.reset()
    with pytest.raises(ValueError):
        env.step(np.zeros(4))
    with pytest.raises(ValueError):
        env.step(np.full(20, np.nan))
    assert env.step(np.zeros(20)).mid()
    with pytest.raises(ValueError, match="target_rotation"):
        tasks.load("hand_block", target_rotation="yaw")


@pytest.mark.parametrize(
    "name, kwargs",
    [
        ("hand_block_rotate_z", {}),
        ("hand_pen", {}),
        ("hand_reach", {}),
        ("hand_egg", {"touch_sensors": "continuous"}),
    ],
)
def test_batched_trajectories_are_bit_identical(name, kwargs):
    envs = [GoalEnv(tasks.load(name, seed=20 + i, **kwargs)) for i in range(2)]
    firsts = [env.reset() for env in envs]
    states = []
    for env in envs:
        state = np.empty(mujoco.mj_stateSize(env.physics.model.ptr, STATE_SPEC))
        mujoco.mj_getState(env.physics.model.ptr, env.physics.data.ptr, state, STATE_SPEC)
        states.append(state)
    batched = BatchedGoalEnv(name, 2, seed=0, num_threads=2, **kwargs)
    observation = batched.reset(np.stack(states))
    np.testing.assert_array_equal(observation.observation[0], firsts[0].observation.observation)
    np.testing.assert_array_equal(observation.desired_goal[1], firsts[1].observation.desired_goal)
    rng = np.random.default_rng(0)
    for _ in range(30):
        actions = rng.uniform(-1, 1, (2, 20))
        observation, reward, _ = batched.step(actions)
        for i, env in enumerate(envs):
            timestep = env.step(actions[i])
            np.testing.assert_array_equal(
                observation.observation[i], timestep.observation.observation
            )
            assert reward[i] == timestep.reward


def test_relative_control_centres_on_the_current_pose():
    env = GoalEnv(tasks.load("hand_block_rotate_z", seed=0, relative_control=True))
    env.reset()
    task, data = env.task, env.physics.data
    task.apply_action(data, np.zeros(20))
    layout = task.layout
    expected = data.qpos[layout.actuator_qpos] + np.where(
        layout.actuator_partner_qpos >= 0, data.qpos[np.maximum(layout.actuator_partner_qpos, 0)], 0
    )
    np.testing.assert_allclose(
        data.ctrl[layout.actuators], np.clip(expected, layout.ctrl_low, layout.ctrl_high)
    )


def test_a_user_defined_object_runs_in_the_hand():
    from tasks.entities.props import PrimitiveProp

    ball = PrimitiveProp("sphere", [0.025], 0.06, condim=4, name="ball")
    env = GoalEnv(tasks.load("hand_egg_rotate", seed=0, prop=ball))
    timestep = env.reset()
    assert timestep.observation.achieved_goal[2] > 0.04  # resting in the palm
    for _ in range(10):
        timestep = env.step(np.zeros(20))
    assert timestep.observation.observation.shape == (61,)


# --- touch sensors ---------------------------------------------------------------------------


def test_touch_sensors_feel_the_object_in_the_palm():
    continuous = GoalEnv(tasks.load("hand_block", seed=0, touch_sensors="continuous"))
    boolean = GoalEnv(tasks.load("hand_block", seed=0, touch_sensors="boolean"))
    assert continuous.goal_spec.observation_dim == boolean.goal_spec.observation_dim == 61 + 18
    names = [s.name for s in continuous.task.hand.touch_sensors]
    forces, contacts = [], []
    for env, out in ((continuous, forces), (boolean, contacts)):
        timestep = env.reset()
        for _ in range(5):
            timestep = env.step(np.zeros(20))
        out.append(timestep.observation.observation[61:])
    force, contact = forces[0], contacts[0]
    assert (force >= 0).all() and set(np.unique(contact)) <= {0.0, 1.0}
    np.testing.assert_array_equal(contact, (force > 0).astype(float))  # same seed, same state
    # The block rests on the palm: the palm feels about its weight (0.0709 kg).
    palm = force[[names.index("T_palm0"), names.index("T_palm1")]].sum()
    assert 0.3 < palm < 3.0
    # Without touch sensors the observation keeps the reference's 61 entries.
    assert GoalEnv(tasks.load("hand_block", seed=0)).goal_spec.observation_dim == 61
    with pytest.raises(ValueError, match="touch_sensors"):
        tasks.load("hand_block", touch_sensors="yes")


# --- hand_reach ------------------------------------------------------------------------------

# Fingertips (FF, MF, RF, LF, TH) at the reach start pose in the reference (robot-facts B10).
REFERENCE_TIPS = np.array(
    [
        [0.9917, 0.7975, 0.1522],
        [1.0209, 0.8017, 0.1519],
        [1.0422, 0.8075, 0.1552],
        [1.0662, 0.8231, 0.1643],
        [0.9505, 0.8403, 0.1617],
    ]
)


def test_hand_reach_episode_shapes_and_start_pose():
    env = GoalEnv(tasks.load("hand_reach", seed=0))
    spec = env.goal_spec
    assert (spec.observation_dim, spec.goal_dim, spec.action_dim) == (63, 15, 20)
    timestep = env.reset()
    obs = timestep.observation
    # Our MJCF's kinematics reproduce the reference's fingertips to a millimetre.
    np.testing.assert_allclose(obs.achieved_goal.reshape(5, 3), REFERENCE_TIPS, atol=1e-3)
    np.testing.assert_array_equal(obs.observation[48:], obs.achieved_goal)
    steps = 0
    while not timestep.last():
        timestep = env.step(np.zeros(20))
        steps += 1
    assert steps == spec.episode_length == 50
    assert timestep.observation.observation.shape == (63,)


def test_hand_reach_goals_bring_the_thumb_and_one_finger_together():
    env = GoalEnv(tasks.load("hand_reach", seed=5))
    start = env.reset().observation.achieved_goal.reshape(5, 3)
    moved_fingers, unchanged = [], 0
    for _ in range(200):
        obs = env.reset().observation
        goal = obs.desired_goal.reshape(5, 3)
        np.testing.assert_allclose(obs.achieved_goal.reshape(5, 3), start)  # fixed start pose
        moved = np.flatnonzero(np.linalg.norm(goal - start, axis=1) > 1e-9)
        if len(moved) == 0:
            unchanged += 1
            assert env.goal_spec.success_fn(obs.achieved_goal, obs.desired_goal) == 1.0
            continue
        assert moved.tolist()[-1] == 4 and len(moved) == 2  # the thumb and one finger
        moved_fingers.append(moved[0])
        # Each stops 5 mm short of a common meeting point, from opposite sides or not:
        # the two targets lie within 1 cm of each other, above and beyond the palm.
        assert np.linalg.norm(goal[4] - goal[moved[0]]) <= 0.01 + 1e-9
        middle = goal[[4, moved[0]]].mean(axis=0)
        np.testing.assert_allclose(middle, [1.0056, 0.8705, 0.19], atol=0.025)
    assert 8 <= unchanged <= 35  # probability 0.1 of 200
    assert set(moved_fingers) == {0, 1, 2, 3}


@pytest.mark.parametrize("name", ["hand_reach", "hand_block_rotate_z"])
def test_seeding_repeats_starts_and_goals(name):
    def first_observations(seed):
        env = GoalEnv(tasks.load(name, seed=seed))
        return [env.reset().observation for _ in range(3)]

    a, b, c = first_observations(4), first_observations(4), first_observations(5)
    for x, y in zip(a, b):
        np.testing.assert_array_equal(x.observation, y.observation)
        np.testing.assert_array_equal(x.desired_goal, y.desired_goal)
    assert any(not np.array_equal(x.desired_goal, z.desired_goal) for x, z in zip(a, c))


def test_hand_reach_bad_input():
    env = GoalEnv(tasks.load("hand_reach", seed=0))
    env.reset()
    with pytest.raises(ValueError):
        env.step(np.zeros(19))
    with pytest.raises(ValueError):
        env.step(np.full(20, np.inf))
    assert env.physics.data.time == 0.0  # the bad calls stepped nothing
    assert env.step(np.zeros(20)).mid()
    with pytest.raises(ValueError, match="reward_type"):
        tasks.load("hand_reach", reward_type="shaped")
    with pytest.raises(ValueError, match="threshold"):
        tasks.load("hand_reach", distance_threshold=0.0)
