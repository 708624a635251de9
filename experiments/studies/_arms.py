"""What the single-setting studies share: arms of one task compared over seeds, and the
recipe they ran on."""

import dataclasses

from agents.config import AgentConfig
from agents.cvae.config import CVAEConfig
from experiments.config import TrainConfig
from experiments.studies import Cell, Comparison, Study

# The published recipe of these studies (19 workers x 2 episodes a cycle, batch 1024 as the
# baselines' 19 x 256 / MPI-averaged step): 38 episodes, 50 evaluation episodes, a run stops
# at 0.97 evaluation success. The CVAE's KL estimate is its moment form of 8 samples.
PUBLISHED = dict(num_envs=38, eval_episodes=50, stop_at_success=0.97, video=None)
KL = dict(kl_weight=0.05, kl_samples=8)


def run(task: str, *, epochs: int, cvae: CVAEConfig | None = None, **settings) -> TrainConfig:
    """A run of the published recipe on `task` (batch 1024); `settings` override it."""
    agent = settings.pop("agent", AgentConfig(batch_size=1024))
    if cvae is not None:
        agent = dataclasses.replace(agent, cvae=cvae)
    return TrainConfig(task=task, epochs=epochs, agent=agent, **{**PUBLISHED, **settings})


def arms_study(
    *,
    name: str,
    question: str,
    arms: tuple[Cell, ...],
    comparisons: tuple[tuple[str, str], ...] = (),
    thresholds: tuple[float, ...] = (0.5, 0.9),
    seeds: tuple[int, ...] = (0, 1, 2),
    sections: tuple[str, ...] = (),
) -> Study:
    """A study of `arms` (each its own condition, on its task's stratum) and the comparisons
    (condition, baseline) between them."""
    cells = tuple(
        dataclasses.replace(
            cell, condition=cell.condition or cell.name, stratum=cell.stratum or cell.config.task
        )
        for cell in arms
    )
    return Study(
        name=name,
        question=question,
        cells=cells,
        thresholds=thresholds,
        comparisons=tuple(Comparison(condition=c, baseline=b) for c, b in comparisons),
        seeds=seeds,
        sections=sections,
    )
