"""With a dense reward on reach, should the CVAE learn from every action weighted by its
return (`all_weighted`, an IWAE objective) or from the success filter? Variance exploration
and the KL on each."""

from agents.config import AgentConfig
from agents.cvae.config import CVAEConfig
from experiments.config import TrainConfig
from experiments.studies import Cell
from experiments.studies._arms import KL, arms_study

WEIGHTED = dict(data="all_weighted", objective="iwae")
GUIDANCE = {
    "cvae_variance_dense": CVAEConfig(enabled=True, variance_exploration=True, kl_samples=8),
    "cvae_kl_dense": CVAEConfig(enabled=True, **KL),
    "cvae_variance_all_weighted_dense": CVAEConfig(
        enabled=True, variance_exploration=True, kl_samples=8, **WEIGHTED
    ),
    "cvae_kl_all_weighted_dense": CVAEConfig(enabled=True, **KL, **WEIGHTED),
}


def _reach(cvae: CVAEConfig) -> TrainConfig:
    """The published reach schedule (10 epochs of 10 cycles of 2 episodes), dense reward."""
    return TrainConfig(
        task="fetch_reach",
        epochs=10,
        reward_type="dense",
        stop_at_success=0.97,
        video=None,
        agent=AgentConfig(cvae=cvae),
    )


STUDY = arms_study(
    name="dense_fetch_reach",
    question="fetch_reach, dense reward: does the return-weighted CVAE beat the success filter, "
    "for variance exploration and for the KL?",
    arms=tuple(Cell(name=name, config=_reach(cvae)) for name, cvae in GUIDANCE.items()),
    comparisons=(
        ("cvae_variance_all_weighted_dense", "cvae_variance_dense"),
        ("cvae_kl_all_weighted_dense", "cvae_kl_dense"),
    ),
    thresholds=(0.9, 1.0),
)
