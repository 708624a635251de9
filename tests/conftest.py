"""Shared fixtures: environments are costly to compile, so tests reuse them per module.

Most of the suite's time is XLA compiling tiny learners, not running them: the tests compile
with LLVM's optimisation off (`--xla_backend_optimization_level=0`: a tiny run's training cycle
compiles in a third of the time; what it computes is the same program) and with XLA's CPU fusion
emitters off (`--xla_cpu_use_fusion_emitters=false`: each eager op and each small jitted function
compiles in about 0.6 x the time, measured on a 2-core AMD EPYC host), and XLA's persistent
compilation cache, in a directory that lives as long as the test session and is shared by all
its processes, compiles each distinct program once (each `Agent` jits its own closures, so jit's
in-memory cache cannot see a repeat).
"""

import atexit
import os
import shutil
import tempfile

os.environ.setdefault("MUJOCO_GL", "egl")
if "--xla_backend_optimization_level" not in os.environ.get("XLA_FLAGS", ""):
    os.environ["XLA_FLAGS"] = " ".join(
        [
            os.environ.get("XLA_FLAGS", ""),
            "--xla_backend_optimization_level=0",
            "--xla_cpu_use_fusion_emitters=false",
        ]
    ).strip()

# One cache for the whole session: the first process (pytest-xdist's controller, or pytest
# without it) makes it and removes it at exit; every process started after it inherits it through
# the environment, which JAX reads at import (the xdist workers, CLI subprocesses, Ray workers),
# so a program compiled in one worker is not compiled again in another. (No size limit: a limit
# turns on JAX's file lock and eviction scan, which made the suite slower; an entry read while
# another process writes it fails to decompress, and JAX then compiles it, with a warning.)
if "CVAE_HER_TEST_XLA_CACHE" not in os.environ:
    os.environ["CVAE_HER_TEST_XLA_CACHE"] = tempfile.mkdtemp(prefix="cvae_her_xla_cache_")
    atexit.register(shutil.rmtree, os.environ["CVAE_HER_TEST_XLA_CACHE"], ignore_errors=True)
_COMPILATION_CACHE = os.environ["CVAE_HER_TEST_XLA_CACHE"]
os.environ["JAX_COMPILATION_CACHE_DIR"] = _COMPILATION_CACHE
os.environ["JAX_PERSISTENT_CACHE_MIN_COMPILE_TIME_SECS"] = "0"
os.environ["JAX_PERSISTENT_CACHE_MIN_ENTRY_SIZE_BYTES"] = "0"

import jax  # noqa: E402

assert jax.config.jax_compilation_cache_dir == _COMPILATION_CACHE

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


# The reliability suite's verdicts: each test in tests/reliability is marked `verdict(...)`
# (clear error, nothing lost, resumed exactly), and the terminal summary counts the passed tests
# by verdict. Here, not in tests/reliability/conftest.py: under pytest-xdist only this conftest
# is loaded by the controller, which writes the summary.
import collections  # noqa: E402

VERDICTS = ("clear error", "nothing lost", "resumed exactly")


def pytest_configure(config):
    config.addinivalue_line("markers", "verdict(name): what a reliability test shows")


def pytest_collection_modifyitems(items):
    for item in items:
        marker = item.get_closest_marker("verdict")
        if marker is not None and marker.args[0] not in VERDICTS:
            raise pytest.UsageError(f"{item.nodeid}: unknown verdict {marker.args[0]!r}")


def pytest_terminal_summary(terminalreporter):
    counts, failed = collections.Counter(), collections.Counter()
    for outcome, bucket in (("passed", counts), ("failed", failed)):
        for report in terminalreporter.stats.get(outcome, []):
            verdict = dict(report.user_properties).get("verdict")
            if report.when == "call" and verdict is not None:
                bucket[verdict] += 1
    if counts or failed:
        terminalreporter.write_sep("-", "reliability verdicts (passed / failed)")
        for verdict in VERDICTS:
            terminalreporter.write_line(f"{verdict}: {counts[verdict]} / {failed[verdict]}")


@pytest.hookimpl(hookwrapper=True)
def pytest_runtest_makereport(item, call):
    outcome = yield
    marker = item.get_closest_marker("verdict")
    if marker is not None:  # user_properties travel with the report to an xdist controller
        outcome.get_result().user_properties.append(("verdict", marker.args[0]))
