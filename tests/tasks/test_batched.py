"""BatchedGoalEnv: same trajectories as the composer path, same start distribution, bad input."""

import mujoco
import numpy as np
import pytest
from scipy import stats

import tasks
from agents.scripted import scripted_policy
from tasks.adapter import GoalEnv
from tasks.batched import STATE_SPEC, BatchedGoalEnv, PhysicsDivergenceError

FETCH_TASKS = tasks.names_by_tag("fetch")


def _state(env: GoalEnv) -> np.ndarray:
    model, data = env.physics.model.ptr, env.physics.data.ptr
    state = np.empty(mujoco.mj_stateSize(model, STATE_SPEC))
    mujoco.mj_getState(model, data, state, STATE_SPEC)
    return state


@pytest.mark.parametrize("name", FETCH_TASKS)
def test_trajectories_are_bit_identical_to_the_composer_path(name):
    num_envs = 3
    composer_envs = [GoalEnv(tasks.load(name, seed=10 + i)) for i in range(num_envs)]
    first = [env.reset() for env in composer_envs]
    batched = BatchedGoalEnv(name, num_envs, seed=0, num_threads=2)
    observation = batched.reset(np.stack([_state(env) for env in composer_envs]))
    for i, timestep in enumerate(first):
        for a, b in zip(observation, timestep.observation):
            np.testing.assert_array_equal(a[i], b)
    rng = np.random.default_rng(1)
    scripted = scripted_policy(name)
    for step in range(50):
        # Mix scripted and random actions so contacts and grasps happen.
        actions = scripted(observation) if step % 3 else rng.uniform(-1.5, 1.5, (num_envs, 4))
        observation, reward, success = batched.step(actions)
        for i, env in enumerate(composer_envs):
            timestep = env.step(actions[i])
            for a, b in zip(observation, timestep.observation):
                np.testing.assert_array_equal(a[i], b)
            assert reward[i] == timestep.reward
            assert success[i] == env.is_success
    assert timestep.last()


@pytest.mark.parametrize("name", ["fetch_push", "fetch_pick_and_place"])
def test_start_distribution_matches_the_composer_environment(name):
    count = 300
    batched = BatchedGoalEnv(name, count, seed=0, num_threads=1)
    observation = batched.reset()
    env = GoalEnv(tasks.load(name, seed=1))
    composer_obs = [env.reset().observation for _ in range(count)]
    for field in ("achieved_goal", "desired_goal"):
        ours = getattr(observation, field)
        theirs = np.stack([getattr(o, field) for o in composer_obs])
        for axis in range(3):
            if np.ptp(theirs[:, axis]) < 1e-9:  # a constant (the table height)
                np.testing.assert_allclose(ours[:, axis], theirs[:, axis], atol=1e-6)
                continue
            result = stats.ks_2samp(ours[:, axis], theirs[:, axis])
            assert result.pvalue > 0.01, (field, axis, result)


def test_seeding_is_reproducible_and_seeds_differ():
    a = BatchedGoalEnv("fetch_push", 4, seed=5).reset()
    b = BatchedGoalEnv("fetch_push", 4, seed=5).reset()
    c = BatchedGoalEnv("fetch_push", 4, seed=6).reset()
    np.testing.assert_array_equal(a.desired_goal, b.desired_goal)
    np.testing.assert_array_equal(a.observation, b.observation)
    assert not np.array_equal(a.desired_goal, c.desired_goal)
    # Copies within one batch start differently.
    assert len({tuple(g) for g in a.desired_goal}) == 4


def test_one_env_and_episode_end():
    env = BatchedGoalEnv("fetch_reach", 1, seed=0)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((1, 4)))
    observation = env.reset()
    assert observation.observation.shape == (1, 10)
    for _ in range(50):
        observation, reward, success = env.step(np.zeros((1, 4)))
    assert reward.shape == success.shape == (1,)
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((1, 4)))
    env.reset()
    env.step(np.zeros((1, 4)))


def test_bad_input_raises_before_stepping():
    env = BatchedGoalEnv("fetch_push", 2, seed=0)
    env.reset()
    before = env.get_states()
    for bad in (np.zeros((3, 4)), np.zeros(4), np.array([[0, 0, 0, 0], [np.nan, 0, 0, 0]])):
        with pytest.raises(ValueError):
            env.step(bad)
    np.testing.assert_array_equal(before, env.get_states())
    with pytest.raises(ValueError, match="environments \\[1\\]"):
        env.step(np.array([[0, 0, 0, 0], [0, np.inf, 0, 0]]))
    with pytest.raises(ValueError):
        env.reset(np.zeros((2, 3)))
    with pytest.raises(ValueError):
        BatchedGoalEnv("fetch_push", 0)
    with pytest.raises(ValueError, match="fetch_push"):
        BatchedGoalEnv("fetch_pushh", 2)


def test_a_diverging_copy_is_named_and_the_others_are_kept():
    env = BatchedGoalEnv("fetch_push", 3, seed=0, num_threads=1)
    env.reset()
    reference = BatchedGoalEnv("fetch_push", 3, seed=0, num_threads=1)
    reference.reset(env.get_states())
    env.data.qvel[1, :] = 1e30  # blow up copy 1
    with pytest.raises(PhysicsDivergenceError) as error:
        env.step(np.zeros((3, 4)))
    assert error.value.env_ids.tolist() == [1]
    reference.step(np.zeros((3, 4)))
    for i in (0, 2):
        np.testing.assert_array_equal(env.get_states()[i], reference.get_states()[i])
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros((3, 4)))
