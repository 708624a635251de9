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
