"""Does what was learnt rotating a cube make rotating an egg faster to learn, carried as the
cube's policy, its CVAE, both, the cube's and the pen's CVAEs fused, or a CVAE of the cube that
sees only the hand and the object's pose relative to its target (guiding by the KL alone, or
also acting and followed first, as pick-and-place's (c''') does; learnt from the behaviour or
distilled from the actor)?"""

from agents.config import AgentConfig
from agents.cvae.config import CVAEConfig
from experiments.config import TrainConfig
from experiments.studies._task_transfer import task_transfer_study
from experiments.studies.goal_transfer_fetch_pick_and_place import CHEAP

# The hand's `fast` recipe: 38 episodes a cycle, batch 1024, 80 SGD steps, 128 x 3 networks.
LEARNER = AgentConfig(hidden_sizes=(128, 128, 128), batch_size=1024, n_batches=80)
SOURCE = dict(
    epochs=13,
    num_envs=38,
    eval_episodes=50,
    video=None,
    agent=AgentConfig(
        hidden_sizes=(128, 128, 128), batch_size=1024, n_batches=80, cvae=CVAEConfig(enabled=True)
    ),
)

STUDY = task_transfer_study(
    name="task_transfer_hand_block_to_egg",
    question="the hand's cube (rotate z), then the egg: does the cube's policy, its CVAE, both, "
    "the cube's and the pen's CVAEs fused, or a cube CVAE that sees only the hand and the "
    "object's pose relative to its target (guiding, or also acting and followed first; learnt "
    "from the behaviour or distilled from the actor) make the egg faster to learn?",
    source=TrainConfig(task="hand_block_rotate_z", **SOURCE),
    also_from=(TrainConfig(task="hand_pen_rotate", **SOURCE),),
    target=TrainConfig(
        task="hand_egg_rotate", epochs=8, num_envs=38, eval_episodes=50, video=None, agent=LEARNER
    ),
    guidance=CVAEConfig(kl_weight=0.05, kl_samples=8, kl_min_std=0.2),
    thresholds=(0.1, 0.2),
    # (c''): a prior over the hand's own state and the object's pose relative to its target,
    # nothing of where the object is: what rotating a cube and an egg share.
    seeing=("hand_qpos", "hand_qvel", "goal_minus_achieved"),
    # (c''') what transferred across pick-and-place's goal settings, on that prior: it also
    # acts a 0.3 share of the behaviour steps, and is held still for the first 100 cycles (two
    # of the egg's eight epochs) while alpha falls from 20 to 0.05, on the cheap guided step
    # but for its width: the CVAE is the cube source's, 256 x 2.
    seeing_variants=(
        (
            "cvae_seeing_jumpstart",
            "(c''') seeing named parts, explorer, held and followed first, cheap step",
            (
                *((name, value) for name, value in CHEAP if name != "hidden_sizes"),
                ("prior_eps", 0.3),
                ("hold_cycles", 100),
                ("kl_weight_start", 20.0),
                ("kl_weight_start_cycles", 100),
            ),
        ),
        # (c''') on the distilled cube CVAE, which goes on learning the egg actor's actions.
        (
            "cvae_distilled_jumpstart",
            "(c''') on the distilled CVAE",
            (
                *((name, value) for name, value in CHEAP if name != "hidden_sizes"),
                ("prior_eps", 0.3),
                ("hold_cycles", 100),
                ("kl_weight_start", 20.0),
                ("kl_weight_start_cycles", 100),
                ("actions", "actor"),
            ),
            "source_distilled",
        ),
    ),
    also_compare=(("cvae_distilled_jumpstart", "cvae_seeing_jumpstart"),),
    # The seeing source's CVAE acts 0.01-0.02 alone on its own cube (its policy 0.40-0.44):
    # its data are nearly all hindsight goals, poses the noisy behaviour happened to reach. A
    # source whose CVAE learns from the cube's own goals only, the actions that met the goal
    # the task set: does that prior act?
    source_variants=(
        (
            "source_own_goals",
            "source, CVAE seeing named parts, own goals only",
            (("hindsight_weight", 0.0),),
        ),
        # Its actions are the actor's times about 0.5 (`evaluate --policy cvae
        # --against-actor`), and the actor so shrunk does what the CVAE does: the behaviour's
        # noise and uniform random share pull the CVAE's mean toward 0. A CVAE that learns the
        # actor's own actions at the kept states: the policy distilled into what it sees.
        (
            "source_distilled",
            "source, CVAE seeing named parts, learning the actor's actions",
            (("actions", "actor"),),
        ),
    ),
    # (a)'s kept runs came from other hosts than the seeing conditions': (a) again beside them,
    # for minutes on one host.
    scratch_here=True,
)
