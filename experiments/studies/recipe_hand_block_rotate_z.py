"""The hand's recipe: 128 x 3 networks and 80 SGD steps a cycle (the hand's physics is 60-75 %
of an epoch, so SGD steps are cheap beside it) to 0.5 on the block's z rotation, every run
stopping there, at 45 minutes or at 6M env steps, evaluated every 95,000 steps. The published
recipe did not run beside it: the report has no comparison."""

from experiments.studies._recipe import recipe_study

STUDY = recipe_study(
    name="recipe_hand_block_rotate_z",
    task="hand_block_rotate_z",
    points=("h128-s80",),
    target=0.5,
    max_minutes=45.0,
    max_env_steps=6_000_000,
    eval_every_steps=95_000,
)
