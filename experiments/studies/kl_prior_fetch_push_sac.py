"""SAC + HER with the KL toward a CVAE, learnt from scratch beside it or carried frozen from a
left-quarter push run, against SAC's vanilla HER (the SAC arm of `learners_fetch_push`)."""

from agents.config import AgentConfig
from agents.cvae.config import CVAEConfig
from experiments.config import VIDEO
from experiments.studies import Cell
from experiments.studies._arms import KL, arms_study, run
from experiments.studies.learners_fetch_push import STUDY as LEARNERS

LEFT_QUARTER = dict(goal_offset=(0.0, 0.075, 0.0), goal_range=0.075)
SAC_KL = CVAEConfig(enabled=True, batch_size=256, **KL)
SAC_KL_FROZEN = CVAEConfig(enabled=True, batch_size=256, frozen=True, **KL)
# SAC + HER on the published recipe, 12 epochs.
SAC = dict(epochs=12, learner="sac", agent=AgentConfig(batch_size=1024))

STUDY = arms_study(
    name="kl_prior_fetch_push_sac",
    question="fetch_push, SAC + HER: does the exact KL toward a CVAE, learnt beside it or "
    "carried frozen from the left quarter, beat SAC's vanilla HER?",
    arms=(
        Cell(
            name="cvae_only_left",
            config=run(
                "fetch_push",
                epochs=12,
                stop_at_success=None,
                video=VIDEO,
                cvae=CVAEConfig(enabled=True),
                **LEFT_QUARTER,
            ),
            condition="source",
            seeds=(0,),
        ),
        Cell(
            name="sac_cvae_kl_cb256",
            config=run(
                "fetch_push",
                **SAC,
                cvae=SAC_KL,
            ),
        ),
        Cell(
            name="sac_cvae_kl_transfer_frozen_cb256_from_left",
            config=run(
                "fetch_push",
                **SAC,
                cvae=SAC_KL_FROZEN,
            ),
            cvae_from=("cvae_only_left",),
            needs_seed=0,
        ),
        Cell(
            name="sac_cvae_vanilla",
            config=LEARNERS.cell("sac_cvae_vanilla").config,
            study=LEARNERS.name,
            condition="sac_vanilla",
        ),
    ),
    comparisons=(
        ("sac_cvae_kl_cb256", "sac_vanilla"),
        ("sac_cvae_kl_transfer_frozen_cb256_from_left", "sac_vanilla"),
    ),
)
