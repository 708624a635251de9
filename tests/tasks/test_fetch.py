"""Fetch tasks: episode structure, semantics of actions, physics sanity, sampling, bad input."""

import jax
import numpy as np
import pytest
from dm_control import composer

import tasks
from agents.scripted import scripted_policy
from tasks.adapter import GoalEnv
from tasks.common.assets import asset_path
from tasks.entities.props import PrimitiveProp
from tests.conftest import run_episode, zeros

FETCH_TASKS = tasks.names_by_tag("fetch")
OBJECT_TASKS = tasks.names_by_tag("object")


@pytest.mark.parametrize("name", FETCH_TASKS)
def test_episode_has_exactly_50_steps_and_matching_specs(goal_envs, name):
    env = goal_envs[name]
    spec = env.goal_spec
    for _ in range(2):  # a second episode must be exact too
        timesteps = run_episode(env, zeros)
        assert len(timesteps) == spec.episode_length + 1 == 51
        assert timesteps[0].first() and timesteps[-1].last()
        assert all(t.mid() for t in timesteps[1:-1])
        assert timesteps[-1].discount == 1.0
    obs = timesteps[-1].observation
    assert obs.observation.shape == (spec.observation_dim,)
    assert obs.achieved_goal.shape == obs.desired_goal.shape == (spec.goal_dim,)
    assert obs.observation.dtype == np.float32
    for array, array_spec in zip(obs, env.observation_spec()):
        array_spec.validate(array)
    assert spec.observation_dim == (10 if name == "fetch_reach" else 25)
    assert spec.action_dim == 4


@pytest.mark.parametrize("name", FETCH_TASKS)
def test_sparse_rewards_match_reward_fn_numpy_and_jit(goal_envs, name):
    env = goal_envs[name]
    policy = scripted_policy(name)
    timesteps = run_episode(env, policy)
    rewards = np.array([t.reward for t in timesteps[1:]])
    achieved = np.stack([t.observation.achieved_goal for t in timesteps[1:]])
    desired = np.stack([t.observation.desired_goal for t in timesteps[1:]])
    assert set(np.unique(rewards)) <= {-1.0, 0.0}
    np.testing.assert_array_equal(rewards, env.goal_spec.reward_fn(achieved, desired))
    jitted = jax.jit(env.goal_spec.reward_fn)(achieved, desired)
    np.testing.assert_array_equal(rewards, np.asarray(jitted))


def test_dense_reward_is_negative_distance():
    env = GoalEnv(tasks.load("fetch_push", seed=1, reward_type="dense"))
    env.reset()
    timestep = env.step(np.array([0.3, 0.0, 0.0, 0.0]))
    distance = np.linalg.norm(
        timestep.observation.achieved_goal - timestep.observation.desired_goal
    )
    assert timestep.reward == pytest.approx(-distance, abs=1e-6)


@pytest.mark.parametrize("axis", [0, 1, 2])
@pytest.mark.parametrize("sign", [1.0, -1.0])
def test_action_moves_grip_along_its_axis(goal_envs, axis, sign):
    env = goal_envs["fetch_reach"]
    start = env.reset().observation.observation[:3].copy()
    action = np.zeros(4)
    action[axis] = 0.5 * sign
    for _ in range(5):
        timestep = env.step(action)
    moved = timestep.observation.observation[:3] - start
    assert sign * moved[axis] > 0.06  # 5 steps x 2.5 cm, less the weld's lag
    others = np.delete(moved, axis)
    assert np.all(np.abs(others) < 0.2 * abs(moved[axis]))


def test_fingers_open_and_close_in_pick_and_place(goal_envs):
    env = goal_envs["fetch_pick_and_place"]
    env.reset()
    for _ in range(5):
        timestep = env.step(np.array([0.0, 0.0, 0.0, 1.0]))
    opened = timestep.observation.observation[9:11]
    assert np.all(opened > 0.045)
    for _ in range(5):
        timestep = env.step(np.array([0.0, 0.0, 0.0, -1.0]))
    assert np.all(timestep.observation.observation[9:11] < 0.005)


def test_blocked_gripper_ignores_finger_action(goal_envs):
    env = goal_envs["fetch_push"]
    env.reset()
    for _ in range(5):
        timestep = env.step(np.array([0.0, 0.0, 0.0, 1.0]))
    assert np.all(np.abs(timestep.observation.observation[9:11]) < 1e-3)


@pytest.mark.parametrize("name", OBJECT_TASKS)
def test_object_rests_on_table_under_zero_actions(goal_envs, name):
    timesteps = run_episode(goal_envs[name], zeros)
    positions = np.stack([t.observation.achieved_goal for t in timesteps])
    drift = np.linalg.norm(positions - positions[0], axis=-1).max()
    assert drift < 1e-3
    assert positions[0, 2] == pytest.approx(goal_envs[name].task.object_rest_height, abs=1e-6)


@pytest.mark.parametrize("name", FETCH_TASKS)
def test_object_and_goal_samples_stay_in_range(name):
    env = GoalEnv(tasks.load(name, seed=7))
    task = env.task
    grip = task.initial_gripper_xpos
    config = {
        "fetch_reach": (0.15, 0.15, np.zeros(3)),
        "fetch_push": (0.15, 0.15, np.zeros(3)),
        "fetch_pick_and_place": (0.15, 0.15, np.zeros(3)),
        "fetch_slide": (0.1, 0.3, np.array([0.4, 0.0, 0.0])),
    }
    obj_range, target_range, offset = config[name]
    lifted = []
    for _ in range(200):
        obs = env.reset().observation
        goal = obs.desired_goal.astype(np.float64)
        low, high = grip + offset - target_range, grip + offset + target_range
        assert np.all(goal[:2] >= low[:2] - 1e-5) and np.all(goal[:2] <= high[:2] + 1e-5)
        if name == "fetch_reach":
            assert low[2] - 1e-5 <= goal[2] <= high[2] + 1e-5
            continue
        rest = task.object_rest_height
        assert rest - 1e-5 <= goal[2] <= rest + 0.45 + 1e-5
        lifted.append(goal[2] > rest + 1e-6)
        start = obs.achieved_goal.astype(np.float64)
        offset_xy = start[:2] - grip[:2]
        assert np.all(np.abs(offset_xy) <= obj_range + 1e-5)
        assert np.linalg.norm(offset_xy) >= 0.1 - 1e-5
    if name == "fetch_pick_and_place":
        assert 0.4 < np.mean(lifted) < 0.6
    elif name != "fetch_reach":
        assert not any(lifted)


@pytest.mark.parametrize("name", FETCH_TASKS)
def test_seeding(name):
    first = [GoalEnv(tasks.load(name, seed=s)).reset().observation for s in (3, 3, 4)]
    for a, b in zip(first[0], first[1]):
        np.testing.assert_array_equal(a, b)
    assert not np.array_equal(first[0].desired_goal, first[2].desired_goal)


def test_scripted_pick_and_place_and_push_succeed(goal_envs):
    for name, required in (("fetch_pick_and_place", 0.9), ("fetch_push", 0.8)):
        env, policy = goal_envs[name], scripted_policy(name)
        successes = []
        for _ in range(20):
            run_episode(env, policy)
            successes.append(env.is_success)
        assert np.mean(successes) >= required, (name, successes)


def test_scripted_reach_succeeds(goal_envs):
    env = goal_envs["fetch_reach"]
    run_episode(env, scripted_policy("fetch_reach"))
    assert env.is_success == 1.0


def test_unknown_task_name_lists_close_matches():
    with pytest.raises(ValueError, match="fetch_push"):
        tasks.load("fetch_psh")
    with pytest.raises(ValueError, match="unknown task"):
        tasks.make_task("no_such_task")


def test_bad_settings_raise_clear_errors():
    with pytest.raises(ValueError, match="reward_type"):
        tasks.load("fetch_push", reward_type="shaped")
    with pytest.raises(ValueError, match="threshold"):
        tasks.load("fetch_push", distance_threshold=-1.0)
    with pytest.raises(ValueError, match="bad settings"):
        tasks.load("fetch_push", no_such_setting=1)
    with pytest.raises(ValueError, match="prop"):
        tasks.load("fetch_reach", prop=PrimitiveProp("sphere", [0.02], 1.0))
    # A TypeError raised inside a task is its own bug, not reported as bad settings.
    with pytest.raises(TypeError, match="not supported between"):
        tasks.load("fetch_push", distance_threshold="0.05")


@pytest.mark.parametrize(
    "bad", [np.zeros(3), np.zeros((1, 4)), np.array([np.nan, 0, 0, 0]), np.array([0, np.inf, 0, 0])]
)
def test_bad_actions_raise_and_env_stays_usable(goal_envs, bad):
    env = goal_envs["fetch_push"]
    env.reset()
    before = env.physics.data.qpos.copy()
    with pytest.raises(ValueError):
        env.step(bad)
    np.testing.assert_array_equal(before, env.physics.data.qpos)
    with pytest.raises(ValueError):
        env.environment.step(bad)  # the composer path validates too
    assert env.step(np.zeros(4)).mid()


def test_actions_outside_range_are_clipped():
    results = []
    for action in (np.array([5.0, -7.0, 3.0, 9.0]), np.array([1.0, -1.0, 1.0, 1.0])):
        env = GoalEnv(tasks.load("fetch_pick_and_place", seed=2))
        env.reset()
        results.append(env.step(action).observation.observation)
    np.testing.assert_array_equal(results[0], results[1])


def test_a_user_defined_object_runs_in_push():
    ball = PrimitiveProp("sphere", size=[0.03], mass=0.5, rgba=[0.2, 0.8, 0.2, 1], name="ball")
    env = GoalEnv(tasks.load("fetch_push", seed=0, prop=ball))
    timesteps = run_episode(env, zeros)
    assert len(timesteps) == 51
    # The ball's frame is the achieved goal and it rests on the table at its radius.
    assert timesteps[0].observation.achieved_goal[2] == pytest.approx(0.43, abs=2e-3)


def test_composer_observables_are_enabled_and_consistent():
    env = tasks.load("fetch_push", seed=0)
    timestep = env.reset()
    assert set(timestep.observation) == {
        "observation",
        "achieved_goal",
        "desired_goal",
        "is_success",
    }
    observation, achieved, desired = env.task.observe(env.physics.data)
    np.testing.assert_array_equal(timestep.observation["observation"], observation)
    timestep = env.step(np.array([0.2, 0.1, 0.0, 0.0]))
    observation, achieved, desired = env.task.observe(env.physics.data)
    np.testing.assert_array_equal(timestep.observation["observation"], observation)
    assert isinstance(env, composer.Environment)


def test_asset_paths_exist():
    assert asset_path("fetch", "robot.xml").exists()
    assert asset_path("fetch", "scene.xml").exists()
    with pytest.raises(FileNotFoundError):
        asset_path("fetch", "missing.xml")
