"""Guidance at a fraction of its cost: the KL toward the learner's own CVAE on push, with the
CVAE trained and the KL estimated on a quarter of each batch (256 of 1,024 rows), against the
same KL on every row (`cvae_data_filter_fetch_push`'s arm) and vanilla HER. Does the cheap step
keep the steps the KL saves? Its cost per SGD step beside vanilla's is measured in one process
by `python -m experiments.learner_throughput --variants vanilla kl --agent.cvae.batch-size 256`.
The quarter lost the KL's gain (3 seeds); `cvae_kl_quarter_kept` asks whether that is the CVAE's
data: its 256 rows are the kept actions of all 1,024 (`--agent.cvae.train-rows kept`).
"""

import dataclasses

from agents.cvae.config import CVAEConfig
from experiments.studies import Cell
from experiments.studies._arms import KL, arms_study, run
from experiments.studies.cvae_data_filter_fetch_push import STUDY as FILTER

STUDY = arms_study(
    name="guidance_cost_fetch_push",
    question="fetch_push: does the KL on a quarter of each batch (1.24 x a vanilla step's "
    "FLOPs, against 1.94 x) keep the steps the KL on every row saves?",
    arms=(
        Cell(
            name="cvae_kl_quarter",
            config=run(
                "fetch_push", epochs=12, cvae=CVAEConfig(enabled=True, batch_size=256, **KL)
            ),
        ),
        # The same, its CVAE on the kept actions of the whole batch (256 rows of them where
        # there are that many): a random quarter holds a quarter of the kept actions.
        Cell(
            name="cvae_kl_quarter_kept",
            config=run(
                "fetch_push",
                epochs=12,
                cvae=CVAEConfig(enabled=True, batch_size=256, train_rows="kept", **KL),
            ),
        ),
        # The filter study's arms as it keeps them (its vanilla arm is learners_fetch_push's).
        dataclasses.replace(FILTER.cell("cvae_kl"), study=FILTER.name),
        FILTER.cell("cvae_vanilla"),
    ),
    comparisons=(
        ("cvae_kl_quarter", "vanilla"),
        ("cvae_kl_quarter", "cvae_kl"),
        ("cvae_kl", "vanilla"),
        ("cvae_kl_quarter_kept", "cvae_kl_quarter"),
        ("cvae_kl_quarter_kept", "cvae_kl"),
        ("cvae_kl_quarter_kept", "vanilla"),
    ),
    sections=("time",),
)
