"""With the dense reward on push, should the CVAE learn from every action weighted by its
return (`all_weighted`, an IWAE objective) or from the success filter? Variance exploration and
the KL on each, against vanilla HER with the same reward (as `dense_fetch_reach` asks on
reach)."""

from agents.cvae.config import CVAEConfig
from experiments.studies import Cell
from experiments.studies._arms import KL, arms_study, run
from experiments.studies.dense_fetch_reach import WEIGHTED

GUIDANCE = {
    "vanilla_dense": CVAEConfig(),
    "cvae_variance_dense": CVAEConfig(enabled=True, variance_exploration=True, kl_samples=8),
    "cvae_variance_all_weighted_dense": CVAEConfig(
        enabled=True, variance_exploration=True, kl_samples=8, **WEIGHTED
    ),
    "cvae_kl_dense": CVAEConfig(enabled=True, **KL),
    "cvae_kl_all_weighted_dense": CVAEConfig(enabled=True, **KL, **WEIGHTED),
}

STUDY = arms_study(
    name="dense_fetch_push",
    question="fetch_push, dense reward: does the return-weighted CVAE beat the success filter, "
    "for variance exploration and for the KL, and does either beat vanilla HER?",
    arms=tuple(
        Cell(name=name, config=run("fetch_push", epochs=12, reward_type="dense", cvae=cvae))
        for name, cvae in GUIDANCE.items()
    ),
    comparisons=(
        ("cvae_variance_all_weighted_dense", "cvae_variance_dense"),
        ("cvae_kl_all_weighted_dense", "cvae_kl_dense"),
        *((name, "vanilla_dense") for name in GUIDANCE if name != "vanilla_dense"),
    ),
)
