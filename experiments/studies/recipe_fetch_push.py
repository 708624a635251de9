"""The recipe frontier on push: the published recipe (38 episodes and 40 SGD steps of batch 1024
a cycle, 256 x 3 networks) changed along the axes the time breakdown points at (the learner is
65 % of an epoch, the physics 28 %): batch, SGD steps, episodes per cycle, hidden width. Every
run stops at 0.9, 16 minutes or 3M env steps, evaluated every 47,500 steps."""

from experiments.studies._recipe import recipe_study

STUDY = recipe_study(
    name="recipe_fetch_push",
    task="fetch_push",
    points=(
        "published",
        "b512",
        "h128",
        "b512-h128",
        "b256",
        "s20",
        "e64",
        "e19-b512-h128",
        "s80-b512-h128",
    ),
    point_seeds=(("e64", (0,)), ("e19-b512-h128", (0,)), ("s80-b512-h128", (0,))),
    target=0.9,
    max_minutes=16.0,
)
