"""The fast recipe (128 x 3 networks) against the published one on pick-and-place: minutes and
env steps to 0.8, every run stopping there, at 25 minutes or at 3M env steps."""

from experiments.studies._recipe import recipe_study

STUDY = recipe_study(
    name="recipe_fetch_pick_and_place",
    task="fetch_pick_and_place",
    points=("published", "h128"),
    target=0.8,
    max_minutes=25.0,
)
