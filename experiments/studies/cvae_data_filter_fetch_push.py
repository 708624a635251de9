"""Which actions should the CVAE learn from on push: those that met a goal they had not met
before (`unmet_then_reached`), or every action that reached its goal (`reached`)? The KL
variant on each, against vanilla HER (the DDPG arm of `learners_fetch_push`)."""

from agents.cvae.config import CVAEConfig
from experiments.studies import Cell
from experiments.studies._arms import KL, arms_study, run
from experiments.studies.learners_fetch_push import STUDY as LEARNERS

STUDY = arms_study(
    name="cvae_data_filter_fetch_push",
    question="fetch_push: does the KL toward a CVAE of newly met goals, or of every reached "
    "one, beat vanilla HER?",
    arms=(
        Cell(
            name="cvae_kl", config=run("fetch_push", epochs=12, cvae=CVAEConfig(enabled=True, **KL))
        ),
        Cell(
            name="cvae_kl_reached",
            config=run(
                "fetch_push", epochs=12, cvae=CVAEConfig(enabled=True, data="reached", **KL)
            ),
        ),
        Cell(
            name="cvae_vanilla",
            config=LEARNERS.cell("cvae_vanilla").config,
            study=LEARNERS.name,
            condition="vanilla",
        ),
    ),
    comparisons=(
        ("cvae_kl", "vanilla"),
        ("cvae_kl_reached", "vanilla"),
        ("cvae_kl", "cvae_kl_reached"),
    ),
)
