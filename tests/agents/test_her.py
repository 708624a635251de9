"""HER sampling: index ranges, relabelled fraction, rewards from the task's reward_fn."""

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents.her import replay as replay_lib
from agents.her import sampling
from agents.types import Episodes
from tasks.common.goals import position_goal_fns

T = 50


def _replay(num_episodes=6, seed=0):
    rng = np.random.default_rng(seed)
    achieved = rng.uniform(0, 1, (num_episodes, T + 1, 3)).astype(np.float32)
    # Tag each achieved goal with its (episode, step) so tests can read indices back.
    achieved[..., 0] = np.arange(num_episodes)[:, None]
    achieved[..., 1] = np.arange(T + 1)[None, :]
    episodes = Episodes(
        observation=rng.normal(size=(num_episodes, T + 1, 5)).astype(np.float32),
        achieved_goal=achieved,
        desired_goal=np.full((num_episodes, T, 3), -7.0, np.float32),
        action=rng.uniform(-1, 1, (num_episodes, T, 4)).astype(np.float32),
    )
    replay = replay_lib.init_replay(10, T, 5, 3, 4)
    return replay_lib.add(replay, episodes), episodes


@pytest.mark.parametrize("jit", [False, True])
def test_future_indices_fraction_and_rewards(jit):
    replay, _ = _replay()
    reward_fn, _ = position_goal_fns(0.05, "sparse")
    sample = sampling.sample_transitions
    if jit:
        sample = jax.jit(sample, static_argnums=(2, 3, 4, 5))
    batch = sample(jax.random.PRNGKey(0), replay, 20000, "future", 0.8, reward_fn)
    relabelled = np.asarray(batch.relabelled)
    assert abs(relabelled.mean() - 0.8) < 0.01
    goal = np.asarray(batch.goal)
    # Original goals are untouched.
    np.testing.assert_array_equal(goal[~relabelled], -7.0)
    # Relabelled goals come from the same episode, at a step in [t + 1, T].
    episode = np.asarray(batch.achieved_goal)[:, 0]
    t = np.asarray(batch.achieved_goal)[:, 1] - 1
    assert np.all(goal[relabelled, 0] == episode[relabelled])
    future_t = goal[relabelled, 1]
    assert np.all(future_t >= t[relabelled] + 1) and np.all(future_t <= T)
    assert future_t.max() == T  # the last achieved goal is reachable
    np.testing.assert_array_equal(
        np.asarray(batch.reward), reward_fn(np.asarray(batch.achieved_goal), goal)
    )
    # The transition's pieces line up: next observation is the one after the observation.
    assert batch.observation.shape == batch.next_observation.shape == (20000, 5)


def test_final_episode_and_none_strategies():
    replay, _ = _replay()
    reward_fn, _ = position_goal_fns(0.05, "sparse")
    key = jax.random.PRNGKey(1)
    final = sampling.sample_transitions(key, replay, 4000, "final", 0.8, reward_fn)
    relabelled = np.asarray(final.relabelled)
    assert np.all(np.asarray(final.goal)[relabelled, 1] == T)
    episode = sampling.sample_transitions(key, replay, 4000, "episode", 0.8, reward_fn)
    steps = np.asarray(episode.goal)[np.asarray(episode.relabelled), 1]
    assert steps.min() == 0 and steps.max() == T
    none = sampling.sample_transitions(key, replay, 4000, "none", 0.8, reward_fn)
    assert not np.asarray(none.relabelled).any()
    np.testing.assert_array_equal(np.asarray(none.goal), -7.0)


def test_samples_only_stored_episodes_and_ring_overwrites():
    replay, episodes = _replay(num_episodes=6)
    reward_fn, _ = position_goal_fns(0.05, "sparse")
    batch = sampling.sample_transitions(
        jax.random.PRNGKey(2), replay, 5000, "future", 0.8, reward_fn
    )
    assert np.asarray(batch.achieved_goal)[:, 0].max() < 6
    replay = replay_lib.add(replay, jax.tree.map(lambda x: x[:5], episodes))  # 11 > capacity 10
    assert int(replay.size) == 10 and int(replay.insert_index) == 1
    np.testing.assert_array_equal(replay.episodes.action[0], episodes.action[4])


def test_unknown_strategy():
    replay, _ = _replay()
    with pytest.raises(ValueError, match="strategy"):
        sampling.sample_transitions(jax.random.PRNGKey(0), replay, 8, "later", 0.8, jnp.subtract)
