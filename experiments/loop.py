"""The training loop of every learner: collection on BatchedGoalEnv, the jitted learner,
evaluation, checkpoints.

The jit boundary is here: `Agent` jits the learner's pure functions (`agents.learner.Learner`,
DDPG + HER or SAC + HER) once, and every training cycle is one call of the jitted
`train_cycle` (40 x (HER sample + SGD step) + target update).
"""

import dataclasses
import json
import pathlib
import time

import jax
import jax.numpy as jnp
import numpy as np
from tqdm import tqdm

from agents import carry, normalization
from agents.ddpg_her import replay as replay_lib
from agents.ddpg_her.config import DDPGConfig
from agents.learner import PolicyParams, make_learner, policy_params
from agents.types import Episodes
from experiments import io
from experiments.config import (
    RESUME_MAY_CHANGE,
    TrainConfig,
    comparable,
    env_kwargs,
    saved_agent_config,
    setting_differences,
    to_dict,
)
from tasks.batched import BatchedGoalEnv
from tasks.common.goals import GoalSpec


class Agent:
    """The learner's functions behind jit, and a count of how often each was traced."""

    def __init__(self, config: DDPGConfig, goal_spec: GoalSpec, learner: str = "ddpg"):
        self.config = config
        self.learner = make_learner(learner, config, goal_spec)
        self.trace_counts = {"train_cycle": 0, "act": 0}

        def train_cycle(state, replay):
            self.trace_counts["train_cycle"] += 1  # runs only while tracing
            return self.learner.train_cycle(state, replay)

        learner = self.learner

        def act(params: PolicyParams, observation, goal, key, explore: bool):
            self.trace_counts["act"] += 1
            if explore:
                return learner.behaviour_action(params, observation, goal, key)
            return learner.evaluation_action(params, observation, goal, key)

        def cvae_act(params: PolicyParams, observation, goal, key, explore: bool = False):
            del explore
            return learner.cvae_action(params, observation, goal, key)

        self.train_cycle = jax.jit(train_cycle)
        self.act = jax.jit(act, static_argnames="explore")
        self.cvae_act = jax.jit(cvae_act, static_argnames="explore")
        # The old replay is never used again: donate its buffers so the write happens in place.
        self.add = jax.jit(replay_lib.add, donate_argnums=0)
        self.update_normalizer = jax.jit(self.learner.update_normalizer)

    def policy_fn(self, params: PolicyParams, cvae: bool = False):
        """A NumPy policy `GoalObservation -> action` for one environment or a batch (the
        actor's, or with `cvae` the CVAE's alone)."""
        act = self.cvae_act if cvae else self.act

        def policy(goal_observation):
            observation = np.asarray(goal_observation.observation, np.float32)
            goal = np.asarray(goal_observation.desired_goal, np.float32)
            single = observation.ndim == 1
            if single:
                observation, goal = observation[None], goal[None]
            action = np.asarray(act(params, observation, goal, jax.random.PRNGKey(0), False))
            return action[0] if single else action

        return policy


def collect(
    env: BatchedGoalEnv,
    agent: Agent,
    params: PolicyParams,
    key,
    explore: bool,
    act=None,
    timings: dict | None = None,
):
    """Runs one episode in every copy of `env`, acting with `act` (default: `agent.act`).

    Args:
        timings: if given, seconds are added to its "physics" (reset and steps of the
            environments) and "acting" (the policy, host-device copies included) entries.

    Returns:
        `(Episodes [num_envs, ...] as NumPy, final-step success [num_envs], key)`.
    """
    clock = time.perf_counter
    physics_seconds, acting_seconds = 0.0, 0.0
    start = clock()
    observation = env.reset()
    physics_seconds += clock() - start
    observations, achieved, actions = [observation.observation], [observation.achieved_goal], []
    desired = observation.desired_goal
    success = np.zeros(env.num_envs, np.float32)
    act = agent.act if act is None else act
    for _ in range(env.goal_spec.episode_length):
        start = clock()
        key, act_key = jax.random.split(key)
        action = np.asarray(
            act(params, observation.observation, observation.desired_goal, act_key, explore)
        )
        middle = clock()
        observation, _, success = env.step(action)
        physics_seconds += clock() - middle
        acting_seconds += middle - start
        observations.append(observation.observation)
        achieved.append(observation.achieved_goal)
        actions.append(action)
    if timings is not None:
        timings["physics"] = timings.get("physics", 0.0) + physics_seconds
        timings["acting"] = timings.get("acting", 0.0) + acting_seconds
    length = env.goal_spec.episode_length
    episodes = Episodes(
        observation=np.stack(observations, axis=1),
        achieved_goal=np.stack(achieved, axis=1),
        desired_goal=np.repeat(desired[:, None], length, axis=1),
        action=np.stack(actions, axis=1).astype(np.float32),
    )
    return episodes, success, key


def _replay_payload(replay: replay_lib.ReplayState) -> dict:
    size = int(replay.size)
    return {
        "replay_episodes": jax.tree.map(lambda x: np.asarray(x[:size]), replay.episodes),
        "replay_size": size,
        "replay_insert_index": int(replay.insert_index),
    }


def _restore_replay(empty: replay_lib.ReplayState, saved: dict) -> replay_lib.ReplayState:
    size = saved["replay_size"]
    if not isinstance(size, int) or not 0 <= size <= empty.episodes.action.shape[0]:
        raise io.CheckpointError(f"checkpoint replay size {size!r} does not fit this replay")
    template = jax.tree.map(lambda x: x[:size], empty.episodes)
    stored = io.restore_like(template, saved["replay_episodes"], "replay")
    episodes = jax.tree.map(lambda full, x: full.at[:size].set(x), empty.episodes, stored)
    return replay_lib.ReplayState(
        episodes, jnp.asarray(size, jnp.int32), jnp.asarray(saved["replay_insert_index"], jnp.int32)
    )


def load_policy_into(state, path: pathlib.Path, learner, task: str | None = None) -> object:
    """Copies the networks, targets and normaliser of a saved run (`learner.policy_fields`)
    into `state`; the saved run must have been trained by the same learner. A run of another
    task with other parts (`GoalSpec.observation_fields`) is carried through their feature map
    (`agents.carry`); `task` names this run's task in messages."""
    payload = io.load_checkpoint(io.resolve_checkpoint(path))
    saved = payload["state"]
    if not isinstance(saved, io.SavedTree):
        raise io.CheckpointError(f"checkpoint {path} holds no training state")
    source = saved_learner(payload.get("config"))
    if source != learner.name:
        raise ValueError(
            f"--init-from {path}: trained by --learner {source}, this run is {learner.name}"
        )
    sizes = _saved_sizes(saved)
    fmap = source_feature_map(
        payload.get("config"), sizes, learner.goal_spec, task, f"--init-from {path}"
    )
    # Only the policy's parts: the source may have had a CVAE, or none, whatever this run has.
    restored = {}
    for field in learner.policy_fields:
        part = saved.subtree(f".{field}")
        if fmap is not None and field in ("observation_stats", "goal_stats"):
            part = carry.carry_stats(part, getattr(fmap, field.split("_")[0]))
        elif fmap is not None:
            part = carry.carry_params(part, fmap.condition_rows(), sum(fmap.source_dims))
        restored[field] = io.restore_like(getattr(state, field), part, f"{field} of {path}")
    return state._replace(**restored)


def _saved_sizes(saved) -> tuple[int | None, int | None]:
    """(observation, goal) sizes of a saved training state, from its normaliser statistics."""
    tree = saved.as_dict()
    sizes = []
    for name in ("observation_stats", "goal_stats"):
        total = tree.get(f".{name}.total")
        sizes.append(None if total is None else int(np.shape(total)[-1]))
    return tuple(sizes)


def source_feature_map(saved_config, sizes, goal_spec, task: str | None, what: str):
    """How a saved network's inputs map onto this run's task: None when they are the same
    (same task, or same sizes and parts), else the `FeatureMap` of the two tasks.

    Raises:
        ValueError: naming both tasks and their sizes, when no feature transform maps one
            onto the other.
    """
    from tasks.adapter import feature_map

    here = (goal_spec.observation_dim, goal_spec.goal_dim)
    config = saved_config if isinstance(saved_config, dict) else {}
    source_task = config.get("task")
    if None in sizes or (tuple(sizes) == here and source_task in (None, task)):
        return None
    if source_task is None:
        raise ValueError(
            f"{what}: trained on a task of observation {sizes[0]}, goal {sizes[1]} that it does "
            f"not name; this run's task has observation {here[0]}, goal {here[1]}"
        )
    import tasks

    source_spec = tasks.load(source_task, **env_kwargs(config)).task.goal_spec
    try:
        fmap = feature_map(source_spec, goal_spec, source_task, task or "this run's task")
    except ValueError as error:
        raise ValueError(f"{what}: {error}") from None
    if fmap.identity:
        return None
    print(f"{what}: carried through the feature map {fmap.describe()}", flush=True)
    return fmap


def _random_state(saved, what: str):
    """A NumPy `RandomState.get_state()` tuple from a checkpoint, checked."""
    if not (
        isinstance(saved, tuple)
        and len(saved) == 5
        and saved[0] == "MT19937"
        and isinstance(saved[1], np.ndarray)
        and saved[1].shape == (624,)
    ):
        raise io.CheckpointError(f"checkpoint {what} is not a random state")
    return saved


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


def _train(config: TrainConfig, progress: bool) -> dict:
    run_dir = config.run_dir
    start = io.inspect_run_dir(run_dir, overwrite=config.overwrite, resume=config.resume)
    config_dict = to_dict(config)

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
    start_epoch, env_steps, elapsed, best_success = 0, 0, 0.0, -1.0
    kept_records = []
    if start == "resume":
        latest = run_dir / "checkpoints" / io.LATEST
        payload = io.load_checkpoint(latest, required=io.RESUME_KEYS)
        check_resumable(payload["config"], config)
        state = io.restore_like(state, payload["state"], "training state")
        replay = _restore_replay(replay, payload)
        act_key = io.restore_like(act_key, payload["act_key"], "act_key")
        train_random = _random_state(payload["train_env_random_state"], "train_env_random_state")
        eval_random = _random_state(payload["eval_env_random_state"], "eval_env_random_state")
        train_env.random_state.set_state(train_random)
        eval_env.random_state.set_state(eval_random)
        start_epoch = int(payload["epoch"]) + 1
        env_steps, elapsed = int(payload["env_steps"]), float(payload["elapsed"])
        best_success = float(payload["best_success"])
        # The metrics up to the checkpoint's epoch: a kill may have come before or after the
        # epoch's line was written, so that line is taken from the checkpoint itself.
        metrics_path = run_dir / "metrics.jsonl"
        before = io.read_metrics(metrics_path) if metrics_path.exists() else []
        kept_records = [r for r in before if r.get("epoch", -1) < payload["epoch"]]
        if "record" in payload:
            kept_records.append(payload["record"])
        else:  # converted from format 1, which wrote the line before the checkpoint
            kept_records += [r for r in before if r.get("epoch", -1) == payload["epoch"]]
    else:
        if config.init_from is not None:
            state = load_policy_into(state, config.init_from, agent.learner, config.task)
        if config.agent.cvae.init_from:
            state = load_cvae_into(state, agent, config.agent.cvae.init_from, config.task)

    # Everything checked: only now is the directory touched.
    if start == "replace":
        print(f"replacing {run_dir}", flush=True)
    io.open_run_dir(run_dir, start)
    # The settings the run goes on with; a resumed one may carry a longer budget or another target.
    io.write_text_atomic(run_dir / "config.json", json.dumps(config_dict, indent=2))
    io.record_host(run_dir, start_epoch)  # the CPU and package versions it trains on
    log = io.MetricsLog(run_dir / "metrics.jsonl")
    log.truncate(kept_records)

    episode_steps = config.num_envs * spec.episode_length
    epochs = range(start_epoch, config.epochs)
    bar = tqdm(
        epochs,
        desc=f"{config.task} seed {config.seed}",
        disable=not progress,
        initial=start_epoch,
        total=config.epochs,
    )
    record = kept_records[-1] if kept_records else {}
    checkpoint_seconds = 0.0
    clock = time.perf_counter
    for epoch in bar:
        epoch_start = clock()
        cycle_metrics, train_success = [], []
        timings = {"physics": 0.0, "acting": 0.0}
        store_seconds, learner_seconds = 0.0, 0.0
        for _ in range(config.cycles):
            episodes, success, act_key = collect(
                train_env, agent, policy_params(state), act_key, explore=True, timings=timings
            )
            start = clock()
            replay = agent.add(replay, episodes)
            state = agent.update_normalizer(state, episodes)
            jax.block_until_ready((replay, state))
            middle = clock()
            # HER sampling, the SGD steps and the target update: one jitted call. Waiting for
            # it here charges its time to the learner, not to the next acting step.
            state, metrics = jax.block_until_ready(agent.train_cycle(state, replay))
            learner_seconds += clock() - middle
            store_seconds += middle - start
            cycle_metrics.append(metrics)
            train_success.append(np.mean(success, dtype=np.float64))
            env_steps += episode_steps
        start = clock()
        _, eval_success, _ = collect(eval_env, agent, policy_params(state), act_key, False)
        eval_seconds = clock() - start
        metrics = jax.tree.map(lambda *x: float(np.mean(x)), *cycle_metrics)
        epoch_seconds = clock() - epoch_start
        elapsed += epoch_seconds
        record = {
            "epoch": epoch,
            "env_steps": env_steps,
            "sgd_steps": int(state.steps),
            "wall_clock": elapsed,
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
        record = {key: io._plain(value) for key, value in record.items()}
        payload = {
            "config": config_dict,
            "epoch": epoch,
            "env_steps": env_steps,
            "elapsed": elapsed,
            "state": state,
            "eval_success": record["eval/success_rate"],
        }
        start = clock()
        if record["eval/success_rate"] >= best_success:
            best_success = record["eval/success_rate"]
            io.save_checkpoint(run_dir / "checkpoints" / io.BEST, payload)
        io.save_checkpoint(
            run_dir / "checkpoints" / io.LATEST,
            {
                **payload,
                "best_success": best_success,
                "record": record,
                **_replay_payload(replay),
                "act_key": np.asarray(act_key),
                "train_env_random_state": train_env.random_state.get_state(),
                "eval_env_random_state": eval_env.random_state.get_state(),
            },
        )
        # After the checkpoint: a resume takes this epoch's line from the checkpoint.
        log.write(record)
        checkpoint_seconds = clock() - start
        if progress:
            bar.write(_time_line(epoch, record))
        bar.set_postfix(
            success=f"{record['eval/success_rate']:.2f}",
            steps=env_steps,
            sps=f"{record['time/env_steps_per_second']:.0f}",
        )
        if io.budget_spent(record, config):
            break
    bar.close()

    start = time.perf_counter()
    outputs = finish_run(config, agent, state)
    outputs["finish_seconds"] = time.perf_counter() - start
    video_seconds = outputs.get("video_seconds", 0.0)
    print(
        f"finish: {outputs['finish_seconds']:.1f}s (video {video_seconds:.1f}s, plot and CVAE "
        f"{outputs['finish_seconds'] - video_seconds:.1f}s)"
    )
    return {
        "run_dir": str(run_dir),
        "final_eval_success": record.get("eval/success_rate"),
        "best_eval_success": best_success,
        "env_steps": env_steps,
        "wall_clock": elapsed,
        "trace_counts": dict(agent.trace_counts),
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


def _time_line(epoch: int, record: dict) -> str:
    """One line of where an epoch's time went, in seconds and shares of the epoch."""
    total = sum(record[f"time/{key}"] for key in TIME_KEYS) or 1.0
    parts = [
        f"{key} {record[f'time/{key}']:.1f}s ({record[f'time/{key}'] / total:.0%})"
        for key in TIME_KEYS
    ]
    return f"epoch {epoch}: " + ", ".join(parts)


def load_cvae_into(state, agent: Agent, paths, task: str | None = None):
    """Replaces the run's CVAE with the ones saved by other runs (`cvae.npz` or its run dir):
    one, or several fused (`agent.cvae.fusion`, agents/cvae/fusion.py).

    A CVAE keeps the normaliser statistics of the run that trained it: its conditions are built
    with them (the new run's own statistics start afresh and describe other data); a fused one
    takes its members' pooled statistics. A CVAE of another task with other parts is carried
    through their feature map (`agents.carry`).
    """

    from agents.cvae import fusion
    from agents.cvae.learning import load_cvae, make_cvae

    if agent.learner.cvae is None:
        raise ValueError("agent.cvae.init_from needs --agent.cvae.enabled")
    paths = [paths] if isinstance(paths, str | pathlib.Path) else list(paths)
    run_cvae = agent.learner.cvae
    spec = agent.learner.goal_spec
    member_cvae = run_cvae
    if len(paths) > 1:
        single = dataclasses.replace(run_cvae.config, init_from=())
        member_cvae = make_cvae(single, run_cvae.condition_dim, run_cvae.action_dim)
    members = []
    for path in map(pathlib.Path, paths):
        if path.is_dir():
            path = path / "checkpoints" / io.CVAE
        what = f"agent.cvae.init_from {path}"
        maps = []

        def feature_map_of(normalizer, path=path, what=what, maps=maps):
            sizes = tuple(int(np.shape(normalizer.as_dict()[f"[{i}].total"])[-1]) for i in (0, 1))
            config_path = path.parent.parent / "config.json"
            saved_config = json.loads(config_path.read_text()) if config_path.exists() else None
            maps.append(source_feature_map(saved_config, sizes, spec, task, what))
            return maps[-1]

        cvae_state, normalizer = load_cvae(path, member_cvae, feature_map_of)
        if normalizer is None:
            raise ValueError(f"CVAE {path} was saved without its normaliser statistics")
        stats = io.restore_like(state.cvae_stats, normalizer, f"normaliser statistics of {path}")
        members.append((path, cvae_state, stats, maps[0] if maps else None))
    if len(members) == 1:
        return state._replace(cvae_state=members[0][1], cvae_stats=members[0][2])
    eps = agent.config.norm_eps
    pooled = fusion.pooled_statistics([stats for _, _, stats, _ in members])
    affine = fusion.member_affine([stats for _, _, stats, _ in members], pooled, eps)
    stacked = jax.tree.map(lambda *x: jnp.stack(x), *[m[1].params for m in members])
    pooled = jax.tree.map(lambda t, v: jnp.asarray(v, t.dtype), state.cvae_stats, pooled)
    if run_cvae.config.fusion == "ensemble":
        params = {"members": stacked, "scale": affine[0], "shift": affine[1]}
        return state._replace(cvae_state=run_cvae.with_params(params), cvae_stats=pooled)
    conditions = np.stack(
        [_member_conditions(path, fmap, pooled, agent.config) for path, _, _, fmap in members]
    )
    cvae_state, metrics = fusion.distill(
        run_cvae.config,
        run_cvae.action_dim,
        stacked,
        conditions,
        affine,
        jax.random.PRNGKey(0),
        run_cvae.config.distill_steps,
        run_cvae.config.batch_size or 256,
    )
    summary = ", ".join(f"{key} {value:.3f}" for key, value in metrics.items())
    print(f"distilled {len(members)} CVAEs: {summary}", flush=True)
    return state._replace(cvae_state=cvae_state, cvae_stats=pooled)


def _member_conditions(cvae_path: pathlib.Path, fmap, pooled, config, rows: int = 4096):
    """[rows, O + G] states of a CVAE's own run (from its replay in `latest.npz`) in this run's
    layout (parts of this task the member's lacks at the pooled mean), normalised with the
    pooled statistics: what the distilled CVAE learns the member's actions on."""
    latest = cvae_path.parent / io.LATEST
    payload = io.load_checkpoint(latest, required=("replay_episodes",))
    episodes = payload["replay_episodes"].as_dict()
    observation = np.asarray(episodes[".observation"])[:, :-1]
    goal = np.asarray(episodes[".desired_goal"])
    observation = observation.reshape(-1, observation.shape[-1])
    goal = goal.reshape(-1, goal.shape[-1])
    pick = np.random.default_rng(0).integers(0, len(observation), rows)
    parts = []
    for values, stats, index in (
        (observation[pick], pooled[0], None if fmap is None else fmap.observation),
        (goal[pick], pooled[1], None if fmap is None else fmap.goal),
    ):
        if index is not None:
            mean = np.asarray(normalization.mean_std(stats, config.norm_eps)[0])
            values = np.where(index >= 0, values[:, np.maximum(index, 0)], mean)
        parts.append(normalization.normalize(stats, values, config.norm_eps, config.norm_clip))
    return np.concatenate(parts, axis=-1)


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
    if config.video:
        from experiments import render

        video_start = time.perf_counter()
        video = config.run_dir / "final_policy.mp4"
        render_config = render.RenderConfig(
            task=config.task,
            out=video,
            episodes=config.video_episodes,
            seed=config.seed + 7,
        )
        frames, successes = render.render_episodes(
            render_config, agent.policy_fn(policy_params(state)), config.env_kwargs
        )
        render.write_video(video, frames)
        render.write_png(video.with_suffix(".png"), frames[len(frames) // 2])
        outputs["video"] = str(video)
        outputs["video_success"] = successes
        outputs["video_seconds"] = time.perf_counter() - video_start
    return outputs


def evaluate_policy(
    task: str,
    checkpoint: pathlib.Path,
    episodes: int,
    seed: int,
    num_threads: int = 0,
    policy: str = "actor",
    task_kwargs: dict | None = None,
) -> tuple[float, tuple[Agent, object]]:
    """Final-step success rate of a saved policy over `episodes` episodes, and the policy.

    `policy="cvae"` acts with the run's CVAE alone (`Agent.cvae_act`) instead of its actor.
    `task_kwargs` replaces the run's own task settings (e.g. the standard goal distribution
    for a policy trained on one goal setting).
    """
    if policy not in ("actor", "cvae"):
        raise ValueError(f"policy must be 'actor' or 'cvae', got {policy!r}")
    payload = io.load_checkpoint(checkpoint)
    saved_config = payload.get("config", {})
    try:
        agent_config = saved_agent_config(saved_config, str(checkpoint))
    except ValueError as error:
        raise io.CheckpointError(str(error)) from None
    if policy == "cvae" and not agent_config.cvae.enabled:
        raise ValueError(f"--policy cvae: the run of {checkpoint} has no CVAE")
    options = env_kwargs(saved_config) if task_kwargs is None else task_kwargs
    env = BatchedGoalEnv(task, episodes, seed=seed, num_threads=num_threads, **options)
    agent = Agent(agent_config, env.goal_spec, saved_learner(saved_config))
    state = agent.learner.init(jax.random.PRNGKey(0))
    saved = payload["state"]
    if not isinstance(saved, io.SavedTree):
        raise io.CheckpointError(f"checkpoint {checkpoint} holds no training state")
    # Only what acting reads: a kept hand-off holds the policy's fields alone.
    fields = (*agent.learner.policy_fields, *(("cvae_state", "cvae_stats") * (policy == "cvae")))
    restored = {
        field: io.restore_like(
            getattr(state, field), saved.subtree(f".{field}"), f"{field} of {checkpoint}"
        )
        for field in fields
    }
    state = state._replace(**restored)
    act = agent.cvae_act if policy == "cvae" else agent.act
    _, success, _ = collect(env, agent, policy_params(state), jax.random.PRNGKey(seed), False, act)
    return float(np.mean(success, dtype=np.float64)), (agent, state)


def check_resumable(saved_config: dict, config: TrainConfig) -> None:
    """Raises CheckpointError naming each setting of a resumed run that differs from its
    checkpoint's. Every setting is compared except `RESUME_MAY_CHANGE` (budgets, outputs,
    starting points already used); settings added since the checkpoint count as defaults."""
    if not isinstance(saved_config, dict):
        raise io.CheckpointError("--resume: the checkpoint holds no settings")
    try:
        saved = comparable(saved_config, "--resume: the checkpoint")
    except ValueError as error:
        raise io.CheckpointError(str(error)) from None
    current = comparable(to_dict(config), "this run")
    differences = setting_differences(saved, current, RESUME_MAY_CHANGE)
    if differences:
        raise io.CheckpointError(
            "--resume: this run's settings differ from its checkpoint's: "
            + "; ".join(
                f"{name} is {a!r} in the checkpoint, {b!r} now" for name, a, b in differences
            )
        )


def saved_learner(saved_config) -> str:
    """The learner of a saved run's config (runs saved before SAC existed: DDPG)."""
    from agents.learner import LEARNERS

    name = saved_config.get("learner", "ddpg") if isinstance(saved_config, dict) else "ddpg"
    if name not in LEARNERS:
        raise io.CheckpointError(f"the checkpoint's learner {name!r} is not one of {LEARNERS}")
    return name
