"""Shared fixtures: environments are costly to compile, so tests reuse them per module."""

import os

os.environ.setdefault("MUJOCO_GL", "egl")

import numpy as np  # noqa: E402
import pytest  # noqa: E402

import tasks  # noqa: E402
from tasks.adapter import GoalEnv  # noqa: E402


@pytest.fixture(scope="module")
def goal_envs():
    """One GoalEnv per Fetch task, seeded, shared within a test module."""
    return {name: GoalEnv(tasks.load(name, seed=0)) for name in tasks.names_by_tag("fetch")}


def run_episode(env, policy):
    """Runs one episode; returns the list of timesteps (first included)."""
    timesteps = [env.reset()]
    while not timesteps[-1].last():
        timesteps.append(env.step(policy(timesteps[-1].observation)))
    return timesteps


def zeros(_):
    return np.zeros(4)
