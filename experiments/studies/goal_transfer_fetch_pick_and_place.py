"""Does what was learnt on earlier goal settings of pick-and-place make the next one faster to
learn, carried as the best earlier policy, as one accumulating CVAE, or both?"""

from agents.config import AgentConfig
from agents.cvae.config import CVAEConfig
from experiments.studies._goal_transfer import (
    Schedule,
    Variant,
    goal_transfer_study,
    relative_variants,
)

# 16 epochs of 50 cycles of 38 episodes (1.52M steps) a setting, the `fast` recipe's learner
# (batch 1024, 40 SGD steps a cycle, 128 x 3 networks): 12 epochs were too few for a quadrant
# learnt from scratch (the left-quarter source reached 0.56 at 1.14M steps with 256 x 3
# networks; 128 x 3 ones need about a third more steps, the recipe sweep).
SCHEDULE = Schedule(
    epochs=16,
    cycles_per_epoch=50,
    num_envs=38,
    eval_episodes=50,
    agent=AgentConfig(hidden_sizes=(128, 128, 128), batch_size=1024, n_batches=40),
    # The KL toward the CVAE (alpha 0.05, moment estimate of 8 samples) with the CVAE's std
    # floored at the policy's own 0.2: the floor 1e-3 saturated the actor toward a strong CVAE.
    guidance=CVAEConfig(kl_weight=0.05, kl_samples=8, kl_min_std=0.2),
)

# What the goal-relative CVAE sees: the goal relative to the object, the object relative to the
# grip, the fingers, the object's orientation and every velocity; no absolute position.
RELATIVE = (
    "goal_minus_achieved",
    "object_rel_pos",
    "gripper_state",
    "object_euler",
    "object_velp_rel_grip",
    "object_velr",
    "grip_velp",
    "gripper_vel",
)

# The guided step at 1.3 x a vanilla one: the CVAE trained and the KL estimated on 256 of the
# 1,024 rows (the CVAE's the actions the data filter keeps of the whole batch), the CVAE as
# narrow as the agent, 4 KL samples, the CVAE trained every second SGD step.
# `guidance_cost_fetch_pick_and_place` found it keeps (c)'s steps to 0.5 on setting 0 (1.00
# [0.92, 1.11] x, 3 seeds) at about half of (c)'s learner time.
CHEAP = (
    ("batch_size", 256),
    ("hidden_sizes", (128, 128)),
    ("kl_samples", 4),
    ("update_every", 2),
    ("train_rows", "kept"),
)

VARIANTS = relative_variants(
    RELATIVE, also=CHEAP, also_label="1.3 x step", share_first_setting=True
)
_EXPLORE = next(v for v in VARIANTS if v.name == "cvae_explore")

# (c''') (c'') with the carried CVAE held still and followed first: at the start of each later
# setting it does not learn for 100 cycles (two epochs), and alpha starts at 20 and falls to the
# study's 0.05 over those cycles, so that the actor first does what the carried CVAE's mean
# does (0.27-0.46 success alone on setting 1, 0.49-0.74 on setting 2, where (c'')'s actor
# starts from nothing) while the critic learns. A pilot with alpha from 1.0 and the CVAE
# learning from the start (seed 0, setting 1): 0.04, 0.06, 0.26 at the first three
# evaluations, (c'')'s 0.04, 0.04, 0.16, with the CVAE alone down from 0.38 to 0.22 after
# 50 cycles. Its setting-0 run is (c'')'s: nothing is carried there.
JUMP_START = Variant(
    name="cvae_jumpstart",
    label="(c''') goal-relative explorer CVAE, held and followed first, 1.3 x step",
    changes=(
        *_EXPLORE.changes,
        ("hold_cycles", 100),
        ("kl_weight_start", 20.0),
        ("kl_weight_start_cycles", 100),
    ),
    # and with (b): at setting 4 and on the standard distribution it is level with or above
    # the earlier policy without carrying it.
    compared_with=("cvae_explore", "best_earlier"),
    first_setting_of="cvae_explore",
)

STUDY = goal_transfer_study(
    name="goal_transfer_fetch_pick_and_place",
    task="fetch_pick_and_place",
    settings=("far_left", "far_right", "near_left", "near_right", "raised"),
    schedule=SCHEDULE,
    thresholds=(0.5, 0.9),
    # (c'), (c''), (d') and (d''), as on reach but on the cheap step; the grid's first aim is
    # settings 0-2 of each (`--cells cvae_explore/2_near_left` runs that chain).
    # (d') and (d'') start from the setting-0 runs of (c') and (c''): the same runs (a setting-0
    # run of (d'') of its own, seeds 0 and 1, had (c'')'s curve and CVAE to the byte).
    variants=(*VARIANTS, JUMP_START),
    # (a)'s kept runs of settings 1 and 2 came mostly from a host twice as fast as the one the
    # variants train on: (a) again there, for minutes on one host, at setting 1. At settings
    # 2-4 the kept (a) mostly never reaches 0.5, and the variants' later runs came from a third
    # host, three times faster: there the page bounds the minutes instead.
    scratch_here=(1,),
    question="pick-and-place's five goal settings one after another: does the earlier policy, "
    "an accumulating CVAE, or both make the next setting faster to learn?",
)
