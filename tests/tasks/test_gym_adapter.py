"""GymGoalEnv: Gymnasium-Robotics goal conventions, used the way SB3's HER uses them."""

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")

from tasks.gym_adapter import GymGoalEnv  # noqa: E402


def test_sb3_style_usage():
    env = GymGoalEnv("fetch_push")
    observation, info = env.reset(seed=0)
    assert set(observation) == {"observation", "achieved_goal", "desired_goal"}
    assert env.observation_space.contains(observation)
    assert "is_success" in info
    steps, truncated = 0, False
    achieved, desired, rewards = [], [], []
    while not truncated:
        observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert not terminated
        achieved.append(observation["achieved_goal"])
        desired.append(observation["desired_goal"])
        rewards.append(reward)
        steps += 1
    assert steps == 50
    # SB3's HerReplayBuffer calls compute_reward on whole batches of relabelled goals.
    batch_reward = env.compute_reward(np.stack(achieved), np.stack(desired), [info] * steps)
    assert batch_reward.shape == (50,)
    np.testing.assert_array_equal(batch_reward, np.array(rewards))
    relabelled = env.compute_reward(np.stack(achieved), np.stack(achieved), None)
    np.testing.assert_array_equal(relabelled, np.zeros(50))


def test_reset_seed_is_reproducible():
    first = GymGoalEnv("fetch_reach").reset(seed=5)[0]
    second = GymGoalEnv("fetch_reach").reset(seed=5)[0]
    np.testing.assert_array_equal(first["desired_goal"], second["desired_goal"])


def test_every_task_is_a_gymnasium_id_that_makes_and_steps():
    import gymnasium
    import numpy as np

    import tasks
    from tasks import gym_adapter

    assert set(gym_adapter.IDS) == set(tasks.ALL)
    assert gym_adapter.IDS["fetch_pick_and_place"] == "cvae_her/FetchPickAndPlace-v0"
    for name, gym_id in gym_adapter.IDS.items():
        env = gymnasium.make(gym_id)
        observation, info = env.reset(seed=0)
        spec = env.unwrapped._spec
        assert env.spec.max_episode_steps == spec.episode_length, name
        assert tasks.episode_length(name) == spec.episode_length, name
        assert observation["observation"].shape == (spec.observation_dim,), name
        observation, reward, terminated, truncated, info = env.step(env.action_space.sample())
        assert np.isfinite(reward) and not terminated and not truncated and "is_success" in info
        env.close()
    dense = gymnasium.make("cvae_her/FetchReach-v0", reward_type="dense")
    dense.reset(seed=0)
    assert -1.0 < dense.step(np.zeros(4, np.float32))[1] < 0.0  # minus a distance, not {-1, 0}


def test_goal_env_step_before_the_first_reset_raises():
    import pytest

    import tasks
    from tasks.adapter import GoalEnv

    env = GoalEnv(tasks.load("fetch_reach", seed=0))
    with pytest.raises(RuntimeError, match="before the first reset"):
        env.step([0.0, 0.0, 0.0, 0.0])
    env.reset()
    assert env.step([0.0, 0.0, 0.0, 0.0]).mid()


def test_registered_ids_vectorise_as_gymnasium_and_sb3_build_them():
    """`make_vec_env` of Stable-Baselines3 is `gymnasium.make(id, **env_kwargs)` per copy,
    seeded per copy; Gymnasium's own `make_vec` builds the same copies."""
    import tasks.gym_adapter  # noqa: F401

    envs = gymnasium.make_vec(
        "cvae_her/FetchReach-v0",
        num_envs=2,
        vectorization_mode="sync",
        reward_type="dense",
    )
    observation, info = envs.reset(seed=[0, 1])
    assert observation["desired_goal"].shape == (2, 3)
    assert not np.array_equal(observation["desired_goal"][0], observation["desired_goal"][1])
    steps = 0
    while True:
        observation, reward, terminated, truncated, info = envs.step(envs.action_space.sample())
        steps += 1
        assert reward.shape == (2,) and np.all(reward <= 0) and np.any(reward < 0)
        if truncated.any():
            break
    assert steps == 50 and truncated.all() and not terminated.any()
    envs.close()
