"""The training loop of every learner, top to bottom: `train` checks a run's settings and takes
its folder's lock, builds the environments and the agent (`experiments.agent`), resumes it
(`experiments.checkpoints`) or starts it from other runs (`experiments.transfer`), then runs its
epochs (`run_epoch`: collection cycles, each one jitted learner call, then an evaluation),
saving checkpoints and a metrics line after each, and finishes (plot, CVAE, video).
"""

import dataclasses
import json
import time

import jax
import numpy as np
from tqdm import tqdm

from agents.her import replay as replay_lib
from agents.learner import policy_params
from experiments import checkpoints, io, transfer
from experiments.agent import Agent, collect
from experiments.config import TrainConfig, to_dict
from tasks.batched import BatchedGoalEnv


def train(config: TrainConfig, progress: bool = True) -> dict:
    """Runs (or resumes) a training run and writes its outputs under `config.run_dir`.

    Everything is checked before the run directory is touched: the settings, the task, the
    checkpoints to resume or start from. Only then is an `--overwrite`n run deleted.

    Returns:
        A summary: final and best evaluation success, env steps, wall-clock, paths.

    The run holds its folder's lock (`io.RunLock`) from before anything is read there to the
    end: a second writer of the same folder is refused with the holder's pid and host.

    Raises:
        ValueError: a bad setting. RunDirectoryExistsError, CheckpointError, RunLockedError:
            see experiments.io.
    """
    config.validate()
    if config.resume and not config.run_dir.exists():  # before the lock makes the folder
        raise io.CheckpointError(f"--resume: {config.run_dir} does not exist")
    with io.RunLock(config.run_dir, wait=config.lock_wait):
        return _train(config, progress)


@dataclasses.dataclass
class Run:
    """What a run carries from epoch to epoch."""

    config: TrainConfig
    agent: Agent
    train_env: BatchedGoalEnv
    eval_env: BatchedGoalEnv
    state: object
    replay: replay_lib.ReplayState
    act_key: jax.Array
    start_epoch: int = 0
    env_steps: int = 0
    elapsed: float = 0.0
    best_success: float = -1.0
    records: list = dataclasses.field(default_factory=list)


def _train(config: TrainConfig, progress: bool) -> dict:
    run_dir = config.run_dir
    start = io.inspect_run_dir(run_dir, overwrite=config.overwrite, resume=config.resume)
    run = build(config)
    if start == "resume":
        resumed = checkpoints.resume(
            config, run.state, run.replay, run.act_key, run.train_env, run.eval_env
        )
        run = dataclasses.replace(run, **resumed._asdict())
    else:
        if config.init_from is not None:
            run.state = transfer.load_policy_into(
                run.state, config.init_from, run.agent.learner, config.task
            )
        if config.agent.cvae.init_from:
            run.state = transfer.load_cvae_into(
                run.state, run.agent, config.agent.cvae.init_from, config.task
            )
    # Everything checked: only now is the directory touched.
    if start == "replace":
        print(f"replacing {run_dir}", flush=True)
    io.open_run_dir(run_dir, start)
    # The settings the run goes on with; a resumed one may carry a longer budget or another target.
    config_dict = to_dict(config)
    io.write_text_atomic(run_dir / "config.json", json.dumps(config_dict, indent=2))
    io.record_host(run_dir, run.start_epoch)  # the CPU and package versions it trains on
    log = io.MetricsLog(run_dir / "metrics.jsonl")
    log.truncate(run.records)

    bar = tqdm(
        range(run.start_epoch, config.epochs),
        desc=f"{config.task} seed {config.seed}",
        disable=not progress,
        initial=run.start_epoch,
        total=config.epochs,
    )
    record = run.records[-1] if run.records else {}
    checkpoint_seconds = 0.0
    for epoch in bar:
        record = run_epoch(run, epoch, checkpoint_seconds)
        start = time.perf_counter()
        best = record["eval/success_rate"] >= run.best_success
        run.best_success = max(run.best_success, record["eval/success_rate"])
        payload = {
            "config": config_dict,
            "epoch": epoch,
            "env_steps": run.env_steps,
            "elapsed": run.elapsed,
            "state": run.state,
            "eval_success": record["eval/success_rate"],
        }
        checkpoints.save_epoch(
            run_dir,
            payload,
            best=best,
            best_success=run.best_success,
            record=record,
            replay=run.replay,
            act_key=run.act_key,
            train_env=run.train_env,
            eval_env=run.eval_env,
        )
        log.write(record)  # after the checkpoint: a resume takes this line from it
        checkpoint_seconds = time.perf_counter() - start
        if progress:
            bar.write(time_line(epoch, record))
        bar.set_postfix(
            success=f"{record['eval/success_rate']:.2f}",
            steps=run.env_steps,
            sps=f"{record['time/env_steps_per_second']:.0f}",
        )
        if io.budget_spent(record, config):
            break
    bar.close()
    return summary(run, record)


def build(config: TrainConfig) -> Run:
    """A run's environments, agent, initial state, empty replay and acting key."""
    train_env = BatchedGoalEnv(
        config.task,
        config.num_envs,
        seed=config.seed,
        num_threads=config.num_threads,
        **config.env_kwargs,
    )
    eval_env = BatchedGoalEnv(
        config.task,
        config.eval_episodes,
        seed=config.seed + 100_003,
        num_threads=config.num_threads,
        **config.env_kwargs,
    )
    spec = train_env.goal_spec
    capacity = max(1, config.agent.buffer_size // spec.episode_length)
    if config.agent.batch_size > config.agent.buffer_size:
        raise ValueError(
            f"agent.batch_size {config.agent.batch_size} is larger than the replay "
            f"(agent.buffer_size {config.agent.buffer_size})"
        )
    agent = Agent(config.agent, spec, config.learner)
    init_key, act_key = jax.random.split(jax.random.PRNGKey(config.seed))
    state = agent.learner.init(init_key)
    replay = replay_lib.init_replay(
        capacity, spec.episode_length, spec.observation_dim, spec.goal_dim, spec.action_dim
    )
    return Run(config, agent, train_env, eval_env, state, replay, act_key)


def run_epoch(run: Run, epoch: int, checkpoint_seconds: float) -> dict:
    """One epoch: `config.cycles` cycles of collection (one episode in every training copy),
    storage and one jitted learner call, then an evaluation; returns the epoch's metrics line
    (`checkpoint_seconds`: the previous epoch's checkpointing, written after its line)."""
    config, agent, clock = run.config, run.agent, time.perf_counter
    episode_steps = config.num_envs * run.train_env.goal_spec.episode_length
    epoch_start = clock()
    cycle_metrics, train_success = [], []
    timings = {"physics": 0.0, "acting": 0.0}
    store_seconds, learner_seconds = 0.0, 0.0
    for _ in range(config.cycles):
        episodes, success, run.act_key = collect(
            run.train_env, agent, policy_params(run.state), run.act_key, True, timings=timings
        )
        start = clock()
        run.replay = agent.add(run.replay, episodes)
        run.state = agent.update_normalizer(run.state, episodes)
        jax.block_until_ready((run.replay, run.state))
        middle = clock()
        # HER sampling, the SGD steps and the target update: one jitted call. Waiting for
        # it here charges its time to the learner, not to the next acting step.
        run.state, metrics = jax.block_until_ready(agent.train_cycle(run.state, run.replay))
        learner_seconds += clock() - middle
        store_seconds += middle - start
        cycle_metrics.append(metrics)
        train_success.append(np.mean(success, dtype=np.float64))
        run.env_steps += episode_steps
    start = clock()
    _, eval_success, _ = collect(run.eval_env, agent, policy_params(run.state), run.act_key, False)
    eval_seconds = clock() - start
    metrics = jax.tree.map(lambda *x: float(np.mean(x)), *cycle_metrics)
    epoch_seconds = clock() - epoch_start
    run.elapsed += epoch_seconds
    record = {
        "epoch": epoch,
        "env_steps": run.env_steps,
        "sgd_steps": int(run.state.steps),
        "wall_clock": run.elapsed,
        "train/success_rate": float(np.mean(train_success, dtype=np.float64)),
        "eval/success_rate": float(np.mean(eval_success, dtype=np.float64)),
        "time/env_steps_per_second": config.cycles * episode_steps / epoch_seconds,
        # Where the epoch's time went (s); checkpointing is the previous epoch's (it is
        # written after the record), the final video is in the run's summary.
        "time/physics": timings["physics"],
        "time/acting": timings["acting"],
        "time/replay_and_normalizer": store_seconds,
        "time/learner": learner_seconds,
        "time/evaluation": eval_seconds,
        "time/checkpoint": checkpoint_seconds,
        **metrics,
    }
    return {key: io.plain(value) for key, value in record.items()}


def summary(run: Run, record: dict) -> dict:
    """Finishes the run (`finish_run`) and returns its summary."""
    start = time.perf_counter()
    outputs = finish_run(run.config, run.agent, run.state)
    outputs["finish_seconds"] = time.perf_counter() - start
    video_seconds = outputs.get("video_seconds", 0.0)
    print(
        f"finish: {outputs['finish_seconds']:.1f}s (video {video_seconds:.1f}s, plot and CVAE "
        f"{outputs['finish_seconds'] - video_seconds:.1f}s)"
    )
    return {
        "run_dir": str(run.config.run_dir),
        "final_eval_success": record.get("eval/success_rate"),
        "best_eval_success": run.best_success,
        "env_steps": run.env_steps,
        "wall_clock": run.elapsed,
        "trace_counts": dict(run.agent.trace_counts),
        **outputs,
    }


TIME_KEYS = (
    "physics",
    "acting",
    "replay_and_normalizer",
    "learner",
    "evaluation",
    "checkpoint",
)


def time_line(epoch: int, record: dict) -> str:
    """One line of where an epoch's time went, in seconds and shares of the epoch."""
    total = sum(record[f"time/{key}"] for key in TIME_KEYS) or 1.0
    parts = [
        f"{key} {record[f'time/{key}']:.1f}s ({record[f'time/{key}'] / total:.0%})"
        for key in TIME_KEYS
    ]
    return f"epoch {epoch}: " + ", ".join(parts)


def finish_run(config: TrainConfig, agent: Agent, state) -> dict:
    """Writes the success plot, the CVAE alone and (optionally) a video of the final policy."""
    from experiments import plot

    outputs = {"plot": str(plot.plot_runs([config.run_dir], config.run_dir / "success_rate.png"))}
    if agent.learner.cvae is not None:
        from agents.cvae.learning import save_cvae

        normalizer = state.cvae_stats
        if normalizer is None:
            normalizer = (state.observation_stats, state.goal_stats)
        path = save_cvae(
            config.run_dir / "checkpoints" / io.CVAE,
            state.cvae_state,
            agent.learner.cvae,
            normalizer,
        )
        outputs["cvae"] = str(path)
    if config.video is not None:
        from experiments import render

        video_start = time.perf_counter()
        render_config = render.RenderConfig(
            task=config.task,
            video=config.run_dir / config.video,
            video_episodes=config.video_episodes,
            seed=config.seed + 7,
        )
        video, successes = render.record(
            render_config, agent.policy_fn(policy_params(state)), config.env_kwargs
        )
        outputs["video"] = str(video)
        outputs["video_success"] = successes
        outputs["video_seconds"] = time.perf_counter() - video_start
    return outputs
