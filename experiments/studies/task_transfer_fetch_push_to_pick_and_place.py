"""Does what was learnt pushing a block make picking and placing it faster to learn, carried
as the push policy, as its CVAE, or both?"""

from agents.config import AgentConfig
from agents.cvae.config import CVAEConfig
from experiments.config import TrainConfig
from experiments.studies._task_transfer import task_transfer_study

# 12 epochs of 50 cycles of 38 episodes, batch 1024, 256 x 3 networks (the published width).
LEARNER = AgentConfig(batch_size=1024, n_batches=40)
RUN = dict(epochs=12, num_envs=38, eval_episodes=50, video=None)

STUDY = task_transfer_study(
    name="task_transfer_fetch_push_to_pick_and_place",
    question="push, then pick-and-place: does push's policy, its CVAE, or both make "
    "pick-and-place faster to learn?",
    source=TrainConfig(
        task="fetch_push", agent=AgentConfig(batch_size=1024, cvae=CVAEConfig(enabled=True)), **RUN
    ),
    target=TrainConfig(task="fetch_pick_and_place", agent=LEARNER, **RUN),
    guidance=CVAEConfig(kl_weight=0.05, kl_samples=8, kl_min_std=0.2),
    thresholds=(0.5, 0.9),
    shared_source_seed=0,  # one push run (seed 0) is the source of every seed
)
