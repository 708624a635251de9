"""SAC + HER against DDPG + HER on push, the published recipe, 12 epochs."""

from agents.config import AgentConfig
from experiments.studies import Cell
from experiments.studies._arms import arms_study, run

STUDY = arms_study(
    name="learners_fetch_push",
    question="fetch_push: does SAC + HER learn faster than DDPG + HER on the same recipe?",
    arms=(
        Cell(name="cvae_vanilla", config=run("fetch_push", epochs=12), condition="ddpg"),
        Cell(
            name="sac_cvae_vanilla",
            config=run("fetch_push", epochs=12, learner="sac", agent=AgentConfig(batch_size=1024)),
            condition="sac",
        ),
    ),
    comparisons=(("sac", "ddpg"),),
)
