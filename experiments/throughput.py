"""Environment throughput beside the physics floor: `python -m experiments.throughput`.

Per task: control steps per second of the composer environment, of `GoalEnv`, and of the raw
physics floor (the task's control mapping then 20 x `mj_step` on the same compiled model, one
MjData). Then `BatchedGoalEnv` for
several `num_envs` and thread counts beside the batched floor: `mujoco.batch` stepping the same
model on the same threads with no task logic. All figures are medians over repeats, measured
in one run (the machine is shared and noisy: compare ratios, not absolute numbers across runs).
"""

import dataclasses
import json
import pathlib
import statistics
import time

import mujoco
import mujoco.batch
import numpy as np

import tasks
from experiments import cli
from tasks.adapter import GoalEnv
from tasks.batched import KERNEL_FIELDS, BatchedGoalEnv, BatchFields


@dataclasses.dataclass(frozen=True, kw_only=True)
class ThroughputConfig:
    """Settings of the throughput benchmark."""

    tasks: tuple[str, ...] = tasks.names_by_tag("fetch") + (
        "hand_block_rotate_z",
        "hand_egg_rotate",
    )
    """Tasks for the single-environment table."""
    batched_tasks: tuple[str, ...] = ("fetch_push", "hand_block_rotate_z")
    """Tasks for the batched table."""
    num_envs: tuple[int, ...] = (1, 2, 8, 32, 128)
    """Batch sizes to measure."""
    num_threads: tuple[int, ...] = (1, 2)
    """Thread counts to measure."""
    control_steps: int = 250
    """Control steps per single-environment repeat."""
    batched_env_steps: int = 6400
    """Environment steps (num_envs x control steps) per batched repeat, at least one episode."""
    repeats: int = 5
    """Repeats; the median is reported."""
    out: pathlib.Path = pathlib.Path("runs/bench/throughput.json")
    """Where to write the figures as JSON."""


def _median_rate(run, count: int, repeats: int) -> float:
    rates = []
    for _ in range(repeats):
        start = time.perf_counter()
        run()
        rates.append(count / (time.perf_counter() - start))
    return statistics.median(rates)


def single_env_rates(name: str, steps: int, repeats: int) -> dict:
    """Composer, GoalEnv and raw-physics control steps per second for one task."""
    rng = np.random.default_rng(0)
    env = tasks.load(name, seed=0)
    goal_env = GoalEnv(tasks.load(name, seed=0))
    actions = rng.uniform(-1, 1, size=(steps, goal_env.goal_spec.action_dim))

    def stepper(environment):
        def run():
            timestep = environment.reset()
            for action in actions:
                if timestep.last():
                    timestep = environment.reset()
                timestep = environment.step(action)

        return run

    run_composer, run_goal_env = stepper(env), stepper(goal_env)

    task = env.task
    substeps = task.physics_steps_per_control_step
    model = env.physics.model.ptr
    data = mujoco.MjData(model)
    env.reset()
    mujoco.mj_copyData(data, model, env.physics.data.ptr)

    def run_floor():
        # The task's own control mapping, then 20 x mj_step: no validation, no observation.
        for action in actions:
            task.apply_action(data, action)
            mujoco.mj_step(model, data, substeps)

    run_composer(), run_goal_env(), run_floor()  # warm-up
    return {
        "task": name,
        "composer": _median_rate(run_composer, steps, repeats),
        "goal_env": _median_rate(run_goal_env, steps, repeats),
        "physics_floor": _median_rate(run_floor, steps, repeats),
    }


def batched_rates(name: str, num_envs: int, num_threads: int, env_steps: int, repeats: int):
    """BatchedGoalEnv steps per second (stepping only, and with resets) and the batch floor."""
    rng = np.random.default_rng(0)
    env = BatchedGoalEnv(name, num_envs, seed=0, num_threads=num_threads)
    length = env.goal_spec.episode_length
    control_steps = max(length, int(np.ceil(env_steps / num_envs / length)) * length)
    actions = rng.uniform(-1, 1, size=(length, num_envs, env.goal_spec.action_dim))

    def run_episodes(include_reset: bool):
        for episode in range(control_steps // length):
            if include_reset or episode == 0:
                env.reset()
            else:
                env._step_count = 0  # benchmark only: keep stepping without the reset cost
            for action in actions:
                env.step(action)

    # The floor: the task's control mapping on the batch's fields, then raw mj_step of the
    # same model on the same threads; no validation, observation or reward.
    floor = mujoco.batch.Batch(env.model, num_envs, num_threads)
    floor.state[...] = env.sample_initial_states(num_envs)
    fields = BatchFields(floor, KERNEL_FIELDS)
    floor.forward()
    substeps = env.task.physics_steps_per_control_step

    def run_floor():
        for _ in range(control_steps // length):
            for action in actions:
                env.task.apply_action(fields, action)
                floor.step(nstep=substeps)

    count = control_steps * num_envs
    run_episodes(False), run_floor()  # warm-up
    return {
        "task": name,
        "num_envs": num_envs,
        "num_threads": num_threads,
        "batched": _median_rate(lambda: run_episodes(False), count, repeats),
        "batched_with_resets": _median_rate(lambda: run_episodes(True), count, repeats),
        "batch_floor": _median_rate(run_floor, count, repeats),
    }


def main(config: ThroughputConfig) -> dict:
    results = {"single": [], "batched": []}
    print("## Single environment (control steps per second, median of", config.repeats, ")")
    print("| task | composer | GoalEnv | physics floor | composer / floor |")
    print("|---|---|---|---|---|")
    single_by_task = {}
    for name in config.tasks:
        row = single_env_rates(name, config.control_steps, config.repeats)
        single_by_task[name] = row
        results["single"].append(row)
        print(
            f"| {name} | {row['composer']:.0f} | {row['goal_env']:.0f} | "
            f"{row['physics_floor']:.0f} | {row['composer'] / row['physics_floor']:.2f} |",
            flush=True,
        )
    print()
    print("## BatchedGoalEnv (environment steps per second, median of", config.repeats, ")")
    print(
        "| task | num_envs | threads | batched | with resets | batch floor | batched / floor "
        "| batched / composer |"
    )
    print("|---|---|---|---|---|---|---|---|")
    for name in config.batched_tasks:
        composer_rate = single_by_task.get(name) or single_env_rates(name, config.control_steps, 3)
        for num_threads in config.num_threads:
            for num_envs in config.num_envs:
                row = batched_rates(
                    name, num_envs, num_threads, config.batched_env_steps, config.repeats
                )
                results["batched"].append(row)
                print(
                    f"| {name} | {num_envs} | {num_threads} | {row['batched']:.0f} | "
                    f"{row['batched_with_resets']:.0f} | {row['batch_floor']:.0f} | "
                    f"{row['batched'] / row['batch_floor']:.2f} | "
                    f"{row['batched'] / composer_rate['composer']:.2f} |",
                    flush=True,
                )
    config.out.parent.mkdir(parents=True, exist_ok=True)
    config.out.write_text(json.dumps(results, indent=2))
    print(f"\nwrote {config.out}")
    return results


if __name__ == "__main__":
    cli.run(main, ThroughputConfig)
