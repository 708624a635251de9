"""A run's checkpoints and its resume: what an epoch saves (`save_epoch`: `best.npz` when the
evaluation is the best so far, `latest.npz` always, with the replay, the key and the
environments' random states), what a resumed run reads back (`resume`), each part checked, and
whether a run may resume from a checkpoint at all (`check_resumable`)."""

import pathlib
from typing import NamedTuple

import jax
import jax.numpy as jnp
import numpy as np

from agents.her import replay as replay_lib
from experiments import io
from experiments.config import (
    RESUME_MAY_CHANGE,
    TrainConfig,
    comparable,
    setting_differences,
    to_dict,
)


def replay_payload(replay: replay_lib.ReplayState) -> dict:
    """The filled part of the replay, as a checkpoint stores it."""
    size = int(replay.size)
    return {
        "replay_episodes": jax.tree.map(lambda x: np.asarray(x[:size]), replay.episodes),
        "replay_size": size,
        "replay_insert_index": int(replay.insert_index),
    }


def restore_replay(empty: replay_lib.ReplayState, saved: dict) -> replay_lib.ReplayState:
    """`empty` filled with a checkpoint's replay (`replay_payload`), checked against it."""
    size = saved["replay_size"]
    if not isinstance(size, int) or not 0 <= size <= empty.episodes.action.shape[0]:
        raise io.CheckpointError(f"checkpoint replay size {size!r} does not fit this replay")
    template = jax.tree.map(lambda x: x[:size], empty.episodes)
    stored = io.restore_like(template, saved["replay_episodes"], "replay")
    episodes = jax.tree.map(lambda full, x: full.at[:size].set(x), empty.episodes, stored)
    return replay_lib.ReplayState(
        episodes, jnp.asarray(size, jnp.int32), jnp.asarray(saved["replay_insert_index"], jnp.int32)
    )


def random_state(saved, what: str):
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


def save_epoch(
    run_dir: pathlib.Path,
    payload: dict,
    *,
    best: bool,
    best_success: float,
    record: dict,
    replay: replay_lib.ReplayState,
    act_key,
    train_env,
    eval_env,
) -> None:
    """Saves an epoch's checkpoints: `payload` (config, epoch, state, ...) as `best.npz` when
    `best`, and as `latest.npz` with what a resume needs besides (the replay, the acting key,
    the environments' random states, the epoch's metrics line)."""
    if best:
        io.save_checkpoint(run_dir / "checkpoints" / io.BEST, payload)
    io.save_checkpoint(
        run_dir / "checkpoints" / io.LATEST,
        {
            **payload,
            "best_success": best_success,
            "record": record,
            **replay_payload(replay),
            "act_key": np.asarray(act_key),
            "train_env_random_state": train_env.random_state.get_state(),
            "eval_env_random_state": eval_env.random_state.get_state(),
        },
    )


class Resumed(NamedTuple):
    """What a resumed run goes on from."""

    state: object
    replay: replay_lib.ReplayState
    act_key: jax.Array
    start_epoch: int
    env_steps: int
    elapsed: float
    best_success: float
    records: list


def resume(config: TrainConfig, state, replay, act_key, train_env, eval_env) -> Resumed:
    """The run's latest checkpoint restored into the fresh `state`, `replay` and `act_key`
    (shapes and dtypes checked), the environments' random states set from it, and the metrics
    lines up to its epoch (a kill may have come before or after the epoch's line was written,
    so that line is taken from the checkpoint itself).

    Raises:
        CheckpointError: a missing, damaged or mismatched checkpoint, or other settings.
    """
    run_dir = config.run_dir
    payload = io.load_checkpoint(run_dir / "checkpoints" / io.LATEST, required=io.RESUME_KEYS)
    check_resumable(payload["config"], config)
    state = io.restore_like(state, payload["state"], "training state")
    replay = restore_replay(replay, payload)
    act_key = io.restore_like(act_key, payload["act_key"], "act_key")
    train_random = random_state(payload["train_env_random_state"], "train_env_random_state")
    eval_random = random_state(payload["eval_env_random_state"], "eval_env_random_state")
    train_env.random_state.set_state(train_random)
    eval_env.random_state.set_state(eval_random)
    metrics_path = run_dir / "metrics.jsonl"
    before = io.read_metrics(metrics_path) if metrics_path.exists() else []
    records = [r for r in before if r.get("epoch", -1) < payload["epoch"]]
    if "record" in payload:
        records.append(payload["record"])
    else:  # converted from format 1, which wrote the line before the checkpoint
        records += [r for r in before if r.get("epoch", -1) == payload["epoch"]]
    return Resumed(
        state,
        replay,
        act_key,
        int(payload["epoch"]) + 1,
        int(payload["env_steps"]),
        float(payload["elapsed"]),
        float(payload["best_success"]),
        records,
    )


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
    from agents.registry import LEARNERS

    name = saved_config.get("learner", "ddpg") if isinstance(saved_config, dict) else "ddpg"
    if name not in LEARNERS:
        raise io.CheckpointError(
            f"the checkpoint's learner {name!r} is not one of {tuple(LEARNERS)}"
        )
    return name
