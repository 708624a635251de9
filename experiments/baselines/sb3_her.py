"""Stable-Baselines3 SAC or TQC + HER on our `GymGoalEnv`, written as one of our runs.

    python -m experiments.baselines.sb3_her --algorithm sac --task fetch_reach --seed 0

The rl-zoo FetchReach settings (rl-baselines3-zoo `hyperparams/sac.yml` and `tqc.yml`,
FetchReach: buffer 1e6, batch 256, gamma 0.95, learning rate 1e-3, `ent_coef="auto"`, 1000
learning starts, HER `future` with 4 sampled goals; TQC with 2 x 64 networks and one
critic, sb3-contrib's `TimeFeatureWrapper` and `VecNormalize` observations, as `tqc.yml` sets
(`env_wrapper`, `normalize: True`); SB3's defaults otherwise). Every `--eval-every` training
steps the deterministic policy is evaluated on `--eval-episodes` episodes (final-step success,
as our runs) and one line is written to `metrics.jsonl`, with `wall_clock` counting training
time only (evaluation excluded, as in our runs), so `experiments.summarize` and
`experiments.plot` read it like any other run. Needs stable-baselines3 (and sb3-contrib for
TQC) in the environment; it is not one of cvae-her's dependencies.
"""

import dataclasses
import json
import pathlib
import time
from typing import Literal

import numpy as np

from experiments import cli, io


@dataclasses.dataclass(frozen=True, kw_only=True)
class SB3Config:
    """One Stable-Baselines3 run."""

    algorithm: Literal["sac", "tqc"] = "sac"
    """SB3's SAC, or sb3-contrib's TQC."""
    task: str = "fetch_reach"
    """Registered task name."""
    seed: int = 0
    """Seed of SB3 and the environments."""
    steps: int = 10_000
    """Training environment steps."""
    eval_every: int = 1_000
    """Evaluate after every this many training steps."""
    eval_episodes: int = 10
    """Evaluation episodes."""
    stop_at_success: float | None = None
    """Stop after the first evaluation with this success."""
    run_root: pathlib.Path = pathlib.Path("runs")
    """Root of the runs: the run is <run-root>/<task>/sb3_<algorithm>/seed_<seed>/."""
    overwrite: bool = False
    """Replace an existing run directory."""


# rl-baselines3-zoo, hyperparams/{sac,tqc}.yml, FetchReach (the values, not the files).
_SAC_ZOO = dict(
    buffer_size=1_000_000,
    batch_size=256,
    gamma=0.95,
    learning_rate=1e-3,
    learning_starts=1000,
    ent_coef="auto",
)
ZOO = {
    "sac": _SAC_ZOO,
    "tqc": {**_SAC_ZOO, "policy_kwargs": dict(net_arch=[64, 64], n_critics=1)},
}
# The zoo's environment settings: a time feature in the observation, observations normalised
# by running statistics (VecNormalize with the algorithm's gamma; HER stores and relabels the
# unnormalised observations).
ZOO_ENV = {
    "sac": dict(time_feature=False, normalize=False),
    "tqc": dict(time_feature=True, normalize=True),
}


def _envs(config: SB3Config, env, eval_env):
    """(training env, evaluation env, obs -> the policy's input) with the zoo's wrappers."""
    wrap = ZOO_ENV[config.algorithm]
    if wrap["time_feature"]:
        from sb3_contrib.common.wrappers import TimeFeatureWrapper

        env, eval_env = TimeFeatureWrapper(env), TimeFeatureWrapper(eval_env)
    if not wrap["normalize"]:
        return env, eval_env, lambda observation: observation
    from stable_baselines3.common.vec_env import DummyVecEnv, VecNormalize

    train_env = VecNormalize(DummyVecEnv([lambda: env]), gamma=ZOO[config.algorithm]["gamma"])
    return train_env, eval_env, train_env.normalize_obs


def _model(config: SB3Config, env):
    from stable_baselines3 import SAC, HerReplayBuffer

    if config.algorithm == "tqc":
        from sb3_contrib import TQC as Algorithm
    else:
        Algorithm = SAC
    return Algorithm(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future"),
        seed=config.seed,
        verbose=0,
        **ZOO[config.algorithm],
    )


def evaluate(model, env, episodes: int, prepare=lambda observation: observation) -> float:
    """Final-step success of the deterministic policy over `episodes` episodes; `prepare`
    maps an observation to the policy's input (the training statistics' normalisation)."""
    successes = []
    for _ in range(episodes):
        observation, info = env.reset()
        done = False
        while not done:
            action, _ = model.predict(prepare(observation), deterministic=True)
            observation, _, terminated, truncated, info = env.step(action)
            done = terminated or truncated
        successes.append(float(info["is_success"]))
    return float(np.mean(successes))


def main(config: SB3Config) -> dict:
    import torch

    # With dm_control imported first, torch 2.13's first optimizer crashed (a segfault in its
    # compile wrapper); one optimizer step before the import avoids it.
    torch.optim.Adam([torch.zeros(1, requires_grad=True)]).step()
    from tasks.gym_adapter import GymGoalEnv

    run_dir = config.run_root / config.task / f"sb3_{config.algorithm}" / f"seed_{config.seed}"
    with io.RunLock(run_dir):  # one writer per run folder, as experiments.train
        start = io.inspect_run_dir(run_dir, overwrite=config.overwrite, resume=False)
        env, eval_env = GymGoalEnv(config.task), GymGoalEnv(config.task)
        env.reset(seed=config.seed)
        eval_env.reset(seed=config.seed + 100_003)
        env, eval_env, prepare = _envs(config, env, eval_env)
        model = _model(config, env)
        io.open_run_dir(run_dir, start)
        settings = {**dataclasses.asdict(config), "run_root": str(config.run_root)}
        settings["sb3"] = dict(ZOO[config.algorithm], env=ZOO_ENV[config.algorithm])
        io.write_text_atomic(run_dir / "config.json", json.dumps(settings, indent=2))
        log = io.MetricsLog(run_dir / "metrics.jsonl")
        log.truncate([])
        trained, elapsed, epoch, success = 0, 0.0, 0, 0.0
        while trained < config.steps:
            begin = time.perf_counter()
            model.learn(config.eval_every, reset_num_timesteps=False, progress_bar=False)
            elapsed += time.perf_counter() - begin
            trained += config.eval_every
            success = evaluate(model, eval_env, config.eval_episodes, prepare)
            log.write(
                {
                    "epoch": epoch,
                    "env_steps": trained,
                    "wall_clock": elapsed,
                    "eval/success_rate": success,
                }
            )
            print(
                f"{config.algorithm} seed {config.seed}: {trained} steps, {elapsed:.1f} s, "
                f"success {success:.2f}"
            )
            epoch += 1
            if config.stop_at_success is not None and success >= config.stop_at_success:
                break
        return {
            "run_dir": str(run_dir),
            "env_steps": trained,
            "wall_clock": elapsed,
            "success": success,
        }


if __name__ == "__main__":
    cli.run(main, SB3Config)
