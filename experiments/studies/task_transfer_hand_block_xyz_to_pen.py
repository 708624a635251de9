"""Does what was learnt rotating a cube to any orientation make rotating a pen faster to
learn, carried as the cube's policy, its CVAE, or both?"""

from agents.cvae.config import CVAEConfig
from experiments.config import TrainConfig
from experiments.studies._task_transfer import task_transfer_study
from experiments.studies.task_transfer_hand_block_to_egg import LEARNER, SOURCE

STUDY = task_transfer_study(
    name="task_transfer_hand_block_xyz_to_pen",
    question="the hand's cube (any orientation), then the pen: does the cube's policy, its "
    "CVAE, or both make the pen faster to learn?",
    source=TrainConfig(task="hand_block_rotate_xyz", **SOURCE),
    target=TrainConfig(
        task="hand_pen_rotate", epochs=8, num_envs=38, eval_episodes=50, video=None, agent=LEARNER
    ),
    guidance=CVAEConfig(kl_weight=0.05, kl_samples=8, kl_min_std=0.2),
    thresholds=(0.05, 0.1),
)
