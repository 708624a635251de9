"""Does the CVAE help the Shadow Hand reach its fingertip goals: vanilla HER against variance-
scaled exploration, the KL toward the CVAE in the actor loss, and both?"""

from agents.cvae.config import CVAEConfig
from experiments.studies import Cell
from experiments.studies._arms import KL, arms_study, run

# The CVAE learns from actions that reached their goal (the filter these runs used).
REACHED = dict(data="reached", kl_samples=8)
ARMS = {
    "cvae_vanilla": CVAEConfig(enabled=False, **REACHED),
    "cvae_variance": CVAEConfig(enabled=True, variance_exploration=True, **REACHED),
    "cvae_kl": CVAEConfig(enabled=True, kl_weight=KL["kl_weight"], **REACHED),
    "cvae_both": CVAEConfig(
        enabled=True, variance_exploration=True, kl_weight=KL["kl_weight"], **REACHED
    ),
}

STUDY = arms_study(
    name="cvae_hand_reach",
    question="hand_reach: does the CVAE's variance exploration, its KL, or both beat vanilla HER?",
    arms=tuple(
        Cell(name=name, config=run("hand_reach", epochs=6, cvae=cvae), seeds=None)
        for name, cvae in ARMS.items()
    ),
    comparisons=(
        ("cvae_variance", "cvae_vanilla"),
        ("cvae_kl", "cvae_vanilla"),
        ("cvae_both", "cvae_vanilla"),
    ),
    thresholds=(0.1, 0.25),
)
