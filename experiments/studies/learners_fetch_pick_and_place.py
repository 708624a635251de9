"""SAC + HER against DDPG + HER on pick-and-place, the published recipe, 12 epochs."""

from agents.config import AgentConfig
from experiments.studies import Cell
from experiments.studies._arms import arms_study, run

STUDY = arms_study(
    name="learners_fetch_pick_and_place",
    question="fetch_pick_and_place: does SAC + HER learn faster than DDPG + HER?",
    arms=(
        Cell(
            name="cvae_vanilla_learners",
            config=run("fetch_pick_and_place", epochs=12),
            condition="ddpg",
        ),
        Cell(
            name="sac_cvae_vanilla_learners",
            config=run(
                "fetch_pick_and_place", epochs=12, learner="sac", agent=AgentConfig(batch_size=1024)
            ),
            condition="sac",
        ),
    ),
    comparisons=(("sac", "ddpg"),),
)
