"""The learners by their `--learner` name: each name's `make_learner(config, goal_spec)`."""

from agents.ddpg_her.learning import make_learner as make_ddpg
from agents.learner import Learner
from agents.sac_her.learning import make_learner as make_sac

LEARNERS = {"ddpg": make_ddpg, "sac": make_sac}


def make_learner(name: str, config, goal_spec) -> Learner:
    """The learner called `name` ("ddpg" or "sac") for a task's GoalSpec."""
    if name not in LEARNERS:
        raise ValueError(f"unknown learner {name!r}; known: {', '.join(LEARNERS)}")
    return LEARNERS[name](config, goal_spec)
