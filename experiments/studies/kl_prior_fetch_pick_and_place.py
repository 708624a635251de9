"""The KL toward a frozen CVAE carried from a left-quarter pick-and-place run (14 epochs), with
the Q-filter or with the CVAE's std floored at 0.2, against vanilla HER. Two source runs of the
same settings, made on two days: `cvae_only_left` (the Q-filter's arms) and `cvae_only_left_b`
(the floor's)."""

import dataclasses

from agents.cvae.config import CVAEConfig
from experiments.studies import Cell
from experiments.studies._arms import KL, arms_study, run

SOURCE = run(
    "fetch_pick_and_place",
    epochs=14,
    stop_at_success=None,
    goal_offset=(0.0, 0.075, 0.0),
    goal_range=0.075,
    cvae=CVAEConfig(enabled=True, data="reached", kl_samples=8),
)
FROZEN = CVAEConfig(enabled=True, frozen=True, **KL)


def _arm(name: str, source: str, seeds, epochs: int = 12, **cvae) -> Cell:
    return Cell(
        name=name,
        config=run("fetch_pick_and_place", epochs=epochs, cvae=dataclasses.replace(FROZEN, **cvae)),
        cvae_from=(source,),
        needs_seed=0,
        seeds=seeds,
    )


STUDY = arms_study(
    name="kl_prior_fetch_pick_and_place",
    question="fetch_pick_and_place: does the KL toward a frozen left-quarter CVAE beat vanilla "
    "HER, with the Q-filter or with the CVAE's std floored at 0.2?",
    arms=(
        Cell(name="cvae_only_left", config=SOURCE, condition="source", seeds=(0,)),
        Cell(name="cvae_only_left_b", config=SOURCE, condition="source_b", seeds=(0,)),
        Cell(name="cvae_vanilla", config=run("fetch_pick_and_place", epochs=12)),
        _arm("cvae_kl_transfer_frozen_from_left14", "cvae_only_left", (0, 1)),
        _arm(
            "cvae_kl_transfer_frozen_qfilter_from_left14", "cvae_only_left", (0, 1), q_filter=True
        ),
        _arm(
            "cvae_kl_transfer_frozen_klstd0.2_from_left14", "cvae_only_left_b", None, kl_min_std=0.2
        ),
        _arm("cvae_kl_transfer_frozen_from_left14b", "cvae_only_left_b", None, epochs=6),
        _arm(
            "cvae_kl_transfer_frozen_qfilter_from_left14b",
            "cvae_only_left_b",
            (2,),
            epochs=6,
            q_filter=True,
        ),
    ),
    comparisons=(
        ("cvae_kl_transfer_frozen_from_left14", "cvae_vanilla"),
        ("cvae_kl_transfer_frozen_qfilter_from_left14", "cvae_vanilla"),
        ("cvae_kl_transfer_frozen_klstd0.2_from_left14", "cvae_vanilla"),
        ("cvae_kl_transfer_frozen_qfilter_from_left14", "cvae_kl_transfer_frozen_from_left14"),
    ),
)
