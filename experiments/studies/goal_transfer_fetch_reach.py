"""The goal-transfer grid on reach, the cheap one: does the earlier policy or an accumulating
CVAE make the next goal setting faster to learn?"""

from agents.config import AgentConfig
from agents.cvae.config import CVAEConfig
from experiments.studies._goal_transfer import Schedule, goal_transfer_study, relative_variants

# What the goal-relative CVAE sees: the goal relative to the grip and the arm's own motion, no
# position.
RELATIVE = ("goal_minus_achieved", "gripper_state", "grip_velp", "gripper_vel")

SETTINGS = ("far_left", "far_right", "near_left", "near_right", "raised")
# The published learner (2 episodes a cycle, batch 256, 256 x 3 networks); reach learns a
# quadrant in 1-3k steps, so an epoch is 2 cycles (200 steps): 10-cycle epochs did not
# tell the conditions apart.
SCHEDULE = Schedule(
    epochs=15,
    cycles_per_epoch=2,
    num_envs=2,
    eval_episodes=20,
    agent=AgentConfig(hidden_sizes=(256, 256, 256), batch_size=256, n_batches=40),
    # This grid ran before the KL's std floor was raised: 1e-3 and the Q-filter.
    guidance=CVAEConfig(kl_weight=0.05, kl_samples=8, kl_min_std=1e-3, q_filter=True),
)


STUDY = goal_transfer_study(
    name="goal_transfer_fetch_reach",
    task="fetch_reach",
    settings=SETTINGS,
    schedule=SCHEDULE,
    thresholds=(0.9, 1.0),
    seeds=(0, 1, 2, 3, 4),  # reach is cheap
    variants=relative_variants(RELATIVE),
    question="reach's five goal settings one after another: does the earlier policy, an "
    "accumulating CVAE, or both make the next setting faster to learn?",
)
