"""Learner throughput: SGD steps per second beside the floor from FLOPs and matmul rate.

    python -m experiments.learner_throughput
    python -m experiments.learner_throughput --batch-sizes 1024 --variants vanilla variance kl
    python -m experiments.learner_throughput --variants kl --agent.cvae.batch-size 256

The floor is (measured float32 matrix-multiply rate) / (FLOPs of one SGD step, from XLA's cost
analysis of the compiled step): the most SGD steps per second the network's arithmetic allows.

Variants (`--variants`): `vanilla` DDPG + HER; `cvae` adds the CVAE's training step alone (a
CVAE that learns beside the agent and guides nothing, as the transfer studies' source runs);
`variance` adds the CVAE's training step and the running mean of its sampled-action variance
(what variance-scaled exploration adds to the learner); `kl` adds the CVAE's training step and
the moment-matched KL term with 8 CVAE samples (the CVAE study's setting); `kl_mc` the
Monte-Carlo KL with 8 samples of pi~ and the IWAE estimate (K = 8) of log p(a | s, g);
`kl_quarter` the moment KL with the CVAE trained and the KL estimated on a quarter of each
batch; `kl_quarter_narrow` that with the CVAE's two hidden layers as wide as the agent's;
`kl_quarter_narrow_4` that with the moment KL of 4 CVAE samples instead of 8;
`kl_quarter_narrow_4_every_2` that with the CVAE trained on every second SGD step;
`kl_quarter_narrow_4_every_2_kept` that with the CVAE's rows the kept ones of the whole batch
(`--agent.cvae.train-rows kept`: the data filter runs on every row);
`kl_quarter_narrow_4_every_2_actor` that with the CVAE learning the actor's own actions
(`--agent.cvae.actions actor`: one more actor pass on the CVAE's rows).
Every learner's cycles are timed in turn (vanilla's first), and its step time and FLOPs are
given as ratios to vanilla's of the same process.
"""

import dataclasses
import functools
import statistics
import time
from typing import Literal

import jax
import jax.numpy as jnp
import numpy as np

from agents.config import AgentConfig
from agents.her import replay as replay_lib
from agents.types import Episodes
from experiments import cli
from experiments.agent import Agent
from tasks.common.goals import GoalSpec, position_goal_fns


@dataclasses.dataclass(frozen=True, kw_only=True)
class LearnerThroughputConfig:
    """Settings of the learner benchmark."""

    batch_sizes: tuple[int, ...] = (256, 1024)
    """Batch sizes to measure (each replaces `agent.batch_size`)."""
    cycles: int = 5
    """Timed training cycles (of n_batches SGD steps) per batch size; the median is reported
    (at least 1)."""
    matmul_size: int = 1024
    """Side of the square float32 matrices of the matmul-rate measurement."""
    variants: tuple[
        Literal[
            "vanilla",
            "cvae",
            "variance",
            "kl",
            "kl_mc",
            "kl_quarter",
            "kl_quarter_narrow",
            "kl_quarter_narrow_4",
            "kl_quarter_narrow_4_every_2",
            "kl_quarter_narrow_4_every_2_kept",
            "kl_quarter_narrow_4_every_2_actor",
        ],
        ...,
    ] = ("vanilla",)
    """Learners to measure (see the module docstring): each sets its CVAE settings over
    `agent.cvae`'s (so `--agent.cvae.batch-size 256 --variants kl` measures the KL with 256
    CVAE rows)."""
    agent: AgentConfig = dataclasses.field(
        default_factory=lambda: AgentConfig(hidden_sizes=(256, 256, 256))
    )
    """The learner's settings, as `experiments.train` takes them."""


# Each variant's CVAE settings, set over the agent's own.
VARIANTS = {
    "vanilla": dict(enabled=False),
    "cvae": dict(enabled=True),
    "variance": dict(enabled=True, variance_exploration=True),
    "kl": dict(enabled=True, kl_weight=0.05, kl_samples=8),
    "kl_mc": dict(
        enabled=True, kl_weight=0.05, kl_estimator="monte_carlo", kl_samples=8, iwae_samples=8
    ),
    "kl_quarter": dict(enabled=True, kl_weight=0.05, kl_samples=8),
    "kl_quarter_narrow": dict(enabled=True, kl_weight=0.05, kl_samples=8),
    "kl_quarter_narrow_4": dict(enabled=True, kl_weight=0.05, kl_samples=4),
    "kl_quarter_narrow_4_every_2": dict(enabled=True, kl_weight=0.05, kl_samples=4, update_every=2),
    "kl_quarter_narrow_4_every_2_kept": dict(
        enabled=True, kl_weight=0.05, kl_samples=4, update_every=2, train_rows="kept"
    ),
    "kl_quarter_narrow_4_every_2_actor": dict(
        enabled=True, kl_weight=0.05, kl_samples=4, update_every=2, actions="actor"
    ),
}


def variant_cvae(agent: AgentConfig, batch_size: int, variant: str):
    """The CVAE settings of `variant` over `agent.cvae`'s: `kl_quarter` trains the CVAE and
    estimates the KL on a quarter of the batch's rows, `kl_quarter_narrow` (and `_4`) also with
    the CVAE's hidden layers as wide as the agent's (two of them)."""
    cvae = dataclasses.replace(agent.cvae, **VARIANTS[variant])
    if variant.startswith("kl_quarter"):
        cvae = dataclasses.replace(cvae, batch_size=max(1, batch_size // 4))
    if variant.startswith("kl_quarter_narrow"):
        cvae = dataclasses.replace(cvae, hidden_sizes=agent.hidden_sizes[:2])
    return cvae


def matmul_rate(size: int, repeats: int = 10) -> float:
    """Measured float32 matrix-multiply rate in FLOP/s (median)."""
    a = jnp.ones((size, size), jnp.float32)
    matmul = jax.jit(lambda x: x @ x)
    matmul(a).block_until_ready()
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        matmul(a).block_until_ready()
        times.append(time.perf_counter() - start)
    return 2 * size**3 / statistics.median(times)


def _fetch_push_spec() -> GoalSpec:
    reward_fn, success_fn = position_goal_fns(0.05, "sparse")
    return GoalSpec(25, 3, 4, 50, reward_fn, success_fn)


def measure(agent: AgentConfig, batch_size: int, cycles: int, variant: str = "vanilla") -> dict:
    """FLOPs of one SGD step of `agent` (batch `batch_size`, the CVAE settings of `variant`)
    and, with `cycles` > 0, the SGD steps per second of its training cycle and the share of
    the cycle that HER sampling takes."""
    learner = Prepared(agent, batch_size, variant, timed=cycles >= 1)
    if cycles < 1:  # the FLOP count only
        return learner.row
    for _ in range(cycles):
        learner.time_cycle()
    return learner.result()


class Prepared:
    """One learner compiled and warmed up on a fixed replay, whose cycles can be timed one at a
    time: `main` times every learner's cycles in turn, so that the machine's drift falls on
    each alike and their ratios are of the same minutes."""

    def __init__(self, agent: AgentConfig, batch_size: int, variant: str, timed: bool = True):
        spec = _fetch_push_spec()
        cvae = variant_cvae(agent, batch_size, variant)
        self.config = config = dataclasses.replace(agent, batch_size=batch_size, cvae=cvae)
        self.agent = Agent(config, spec)
        state = self.agent.learner.init(jax.random.PRNGKey(0))
        rng = np.random.default_rng(0)
        episodes = Episodes(
            jnp.asarray(rng.normal(size=(38, 51, 25)), jnp.float32),
            jnp.asarray(rng.normal(size=(38, 51, 3)), jnp.float32),
            jnp.asarray(rng.normal(size=(38, 50, 3)), jnp.float32),
            jnp.asarray(rng.uniform(-1, 1, (38, 50, 4)), jnp.float32),
        )
        self.replay = self.agent.add(replay_lib.init_replay(1000, 50, 25, 3, 4), episodes)
        # The FLOP count reads shapes only: untimed, the normaliser keeps its initial statistics
        # (its update is a program of its own to compile).
        self.state = self.agent.update_normalizer(state, episodes) if timed else state
        batch = _transitions(self.agent, self.replay, batch_size)
        sgd_step = self.agent.learner.sgd_step
        flops = _flops(sgd_step, self.state, batch)
        every = cvae.update_every if cvae.enabled else 1
        if every > 1:  # one step in `every` trains the CVAE: the mean over them
            plain = _flops(functools.partial(sgd_step, train_cvae=False), self.state, batch)
            flops = (flops + (every - 1) * plain) / every
        self.row = {"variant": variant, "batch_size": batch_size, "flops_per_step": float(flops)}
        self.times: list[float] = []
        self.sample_times: list[float] = []
        self.sample = None

    def time_cycle(self) -> None:
        """Times one training cycle, and one cycle's worth of HER sampling alone."""
        if self.sample is None:  # compile and warm up both
            self.state, _ = self.agent.train_cycle(self.state, self.replay)
            jax.block_until_ready(self.state)
            agent, replay, config = self.agent, self.replay, self.config

            def samples(key):  # a cycle's n_batches samples in one jitted call, as in the cycle
                keys = jax.random.split(key, config.n_batches)
                return jax.lax.map(
                    lambda k: _transitions(agent, replay, config.batch_size, k), keys
                )

            self.sample = jax.jit(samples)
            jax.block_until_ready(self.sample(jax.random.PRNGKey(2)))
        start = time.perf_counter()
        self.state, _ = self.agent.train_cycle(self.state, self.replay)
        jax.block_until_ready(self.state)
        self.times.append(time.perf_counter() - start)
        start = time.perf_counter()
        jax.block_until_ready(self.sample(jax.random.PRNGKey(3 + len(self.times))))
        self.sample_times.append(time.perf_counter() - start)

    def result(self) -> dict:
        """The FLOPs row with the medians of the timed cycles."""
        cycle = statistics.median(self.times)
        return {
            **self.row,
            "sgd_steps_per_second": self.config.n_batches / cycle,
            "her_sampling_share": statistics.median(self.sample_times) / cycle,
        }


def _flops(function, *args) -> float:
    """FLOPs of `function(*args)` compiled, from XLA's cost analysis."""
    cost = jax.jit(function).lower(*args).compile().cost_analysis()
    return float((cost[0] if isinstance(cost, list) else cost)["flops"])


def _transitions(agent, replay, batch_size, key=None):
    from agents.her import sampling

    config = agent.config
    return sampling.sample_transitions(
        jax.random.PRNGKey(1) if key is None else key,
        replay,
        batch_size,
        config.replay_strategy,
        config.future_p,
        agent.learner.goal_spec.reward_fn,
    )


def main(config: LearnerThroughputConfig) -> list[dict]:
    if config.cycles < 1:
        raise ValueError(f"cycles must be at least 1, got {config.cycles}")
    rate = matmul_rate(config.matmul_size)
    print(f"float32 matmul ({config.matmul_size}^2): {rate / 1e9:.1f} GFLOP/s")
    if config.agent.cvae.batch_size is not None:
        print(f"CVAE rows per SGD step: {config.agent.cvae.batch_size}")
    print(f"hidden sizes: {'x'.join(str(w) for w in config.agent.hidden_sizes)}")
    print(
        "| learner | batch | SGD steps/s | GFLOP per step | floor (steps/s) | achieved / floor "
        "| HER sampling share of the cycle | step time / vanilla's | FLOPs / vanilla's |"
    )
    print("|---|---|---|---|---|---|---|---|---|")
    rows = []
    vanilla = {}  # batch size -> vanilla's row, measured first in this process
    # Vanilla first, so that every other learner's cost is a ratio to it; the cycles of every
    # learner are timed in turn, so the ratios are of the same minutes on a noisy machine.
    variants = sorted(config.variants, key=lambda v: v != "vanilla")
    prepared = [
        Prepared(config.agent, batch_size, variant)
        for variant in variants
        for batch_size in config.batch_sizes
    ]
    for _ in range(config.cycles):
        for learner in prepared:
            learner.time_cycle()
    for learner in prepared:
        row = learner.result()
        variant, batch_size = row["variant"], row["batch_size"]
        floor = rate / row["flops_per_step"]
        row.update(floor_steps_per_second=floor, matmul_flops_per_second=rate)
        if variant == "vanilla":
            vanilla[batch_size] = row
        ratios = "| - | - |"
        if batch_size in vanilla:
            base = vanilla[batch_size]
            row["time_ratio"] = base["sgd_steps_per_second"] / row["sgd_steps_per_second"]
            row["flops_ratio"] = row["flops_per_step"] / base["flops_per_step"]
            ratios = f"| {row['time_ratio']:.2f} | {row['flops_ratio']:.2f} |"
        rows.append(row)
        print(
            f"| {variant} | {batch_size} | {row['sgd_steps_per_second']:.0f} | "
            f"{row['flops_per_step'] / 1e9:.3f} | {floor:.0f} | "
            f"{row['sgd_steps_per_second'] / floor:.2f} | {row['her_sampling_share']:.0%} "
            + ratios,
            flush=True,
        )
    return rows


if __name__ == "__main__":
    cli.run(main, LearnerThroughputConfig)
