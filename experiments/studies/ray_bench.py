"""The Ray benchmark: the same 8 short reach runs (vanilla HER, seeds 0-7, 5 epochs, 2
episodes a cycle, batch 256) made one after another with 2 threads each (cell `sequential`)
and on a local Ray instance of 2 workers x 1 thread (cell `ray`). `python -m
experiments.ray_bench` trains both cells, timing each, and keeps the times beside the runs;
the report shows them, and that the two grids learnt alike."""

from agents.config import AgentConfig
from experiments.config import TrainConfig
from experiments.studies import Cell
from experiments.studies._arms import arms_study

RUN = TrainConfig(
    task="fetch_reach",
    epochs=5,
    num_envs=2,
    eval_episodes=10,
    stop_at_success=None,
    video=None,
    agent=AgentConfig(batch_size=256),
)

STUDY = arms_study(
    name="ray_bench",
    question="fetch_reach: how much sooner does a grid of 8 runs finish on Ray (2 workers x 1 "
    "thread) than one run after another (2 threads each), with the same results?",
    arms=(Cell(name="sequential", config=RUN), Cell(name="ray", config=RUN)),
    comparisons=(("ray", "sequential"),),
    seeds=tuple(range(8)),
    sections=("wall_clock",),
)
