"""Conditioning the CVAE on named parts (`agent.cvae.condition_on`): its input is exactly
those parts, an unknown part is one error naming the known ones, the goal-relative part is
desired minus achieved in the goal's normalised scale, and a run's CVAE so conditioned trains
and is carried by the next run of a chain."""

import dataclasses

import jax
import jax.numpy as jnp
import numpy as np
import pytest

from agents.checkpoint import CheckpointError
from agents.config import AgentConfig
from agents.cvae.config import CVAEConfig
from agents.her import normalization
from agents.her.preprocessing import (
    GOAL_RELATIVE,
    condition_parts,
    condition_size,
    cvae_condition,
)
from agents.learner import policy_params
from agents.registry import make_learner
from tasks.common.goals import GoalSpec, position_goal_fns
from tasks.common.kernels import FETCH_OBJECT_FIELDS

REWARD_FN, SUCCESS_FN = position_goal_fns(0.05, "sparse")
PUSH = GoalSpec(
    25,
    3,
    4,
    50,
    REWARD_FN,
    SUCCESS_FN,
    FETCH_OBJECT_FIELDS,
    (("object_target", 3),),
    achieved_field="object_pos",
)


def _learner(names):
    cvae = CVAEConfig(enabled=True, hidden_sizes=(8,), condition_on=names)
    return make_learner("ddpg", AgentConfig(hidden_sizes=(16,), cvae=cvae), PUSH)


def test_the_condition_is_exactly_the_named_parts():
    assert condition_size(PUSH, ()) == 28
    assert condition_size(PUSH, ("object_rel_pos", GOAL_RELATIVE, "gripper_state")) == 8
    with pytest.raises(ValueError, match="no part 'elbow'; its parts: grip_pos, object_pos"):
        condition_size(PUSH, ("elbow",))
    with pytest.raises(ValueError, match="names a part twice"):
        CVAEConfig(enabled=True, condition_on=("grip_pos", "grip_pos")).validate()
    learner = _learner(("object_rel_pos", "object_target"))
    state = learner.init(jax.random.PRNGKey(0))
    rng = np.random.default_rng(0)
    observation = jnp.asarray(rng.normal(size=(5, 25)), jnp.float32)
    goal = jnp.asarray(rng.normal(size=(5, 3)), jnp.float32)
    params = policy_params(state)
    condition = learner.cvae_condition(params, observation, goal)
    full = learner.preprocess(params, observation, goal)
    # object_rel_pos is observation dims 6-8; object_target the goal, after the 25 observation dims.
    np.testing.assert_array_equal(condition, jnp.concatenate([full[:, 6:9], full[:, 25:]], -1))
    samples = learner.cvae.sample(params.cvae_params, condition, jax.random.PRNGKey(1), 2)
    assert samples.shape == (2, 5, 4)


def test_the_goal_relative_part_is_desired_minus_achieved_in_the_goals_scale():
    learner = _learner((GOAL_RELATIVE,))
    state = learner.init(jax.random.PRNGKey(0))
    # Goal statistics of mean (1, 2, 3) and std (2, 2, 2): sums of four samples.
    values = jnp.asarray([[-1.0, 0.0, 1.0], [3.0, 4.0, 5.0], [-1.0, 0.0, 1.0], [3.0, 4.0, 5.0]])
    state = state._replace(goal_stats=normalization.update(state.goal_stats, values))
    observation = np.zeros((1, 25), np.float32)
    observation[0, 3:6] = (0.5, 1.0, 1.5)  # object_pos: the achieved goal
    goal = jnp.asarray([[1.5, 3.0, 4.5]])
    relative = cvae_condition(learner.parts, policy_params(state), observation, goal)
    np.testing.assert_allclose(relative, [[0.5, 1.0, 1.5]], rtol=1e-4)  # (g - ag) / 2
    # Translation-invariant: the same offset anywhere gives the same part.
    shifted = observation.copy()
    shifted[0, 3:6] += 0.3
    moved = cvae_condition(learner.parts, policy_params(state), shifted, goal + 0.3)
    np.testing.assert_allclose(moved, relative, rtol=1e-5)
    unnamed = dataclasses.replace(PUSH, achieved_field=None)
    with pytest.raises(ValueError, match="no part 'goal_minus_achieved'"):
        condition_size(unnamed, (GOAL_RELATIVE,))


def test_a_conditioned_cvae_trains_and_is_carried_down_a_chain(tmp_path):
    from agents.cvae.learning import load_cvae, make_cvae
    from experiments.loop import train
    from tests.helpers import TINY_AGENT, tiny_config

    cvae = CVAEConfig(
        enabled=True, hidden_sizes=(8,), kl_weight=0.05, condition_on=(GOAL_RELATIVE, "grip_velp")
    )
    first = tiny_config(
        tmp_path, epochs=1, agent=dataclasses.replace(TINY_AGENT, cvae=cvae), goal_setting=None
    )
    train(first, progress=False)
    saved = first.run_dir / "checkpoints" / "cvae.npz"
    load_cvae(saved, make_cvae(cvae, 6, 4))  # its input: 3 + 3 dims
    with pytest.raises(
        CheckpointError, match="trained on conditions 6 / actions 4, this run has 13"
    ):
        load_cvae(saved, make_cvae(cvae, 13, 4))
    carried = dataclasses.replace(cvae, init_from=(str(first.run_dir),))
    second = dataclasses.replace(
        first,
        experiment="next",
        goal_range=0.05,
        agent=dataclasses.replace(first.agent, cvae=carried),
    )
    summary = train(second, progress=False)
    assert np.isfinite(summary["final_eval_success"])


@pytest.mark.parametrize("name", ["hand_block_rotate_z", "hand_egg_rotate"])
def test_the_hand_objects_name_their_pose_as_the_achieved_goal(name):
    import tasks

    env = tasks.load(name)
    timestep = env.reset()
    spec = env.task.goal_spec
    offset, size = condition_parts(spec)[spec.achieved_field]
    observation = timestep.observation
    np.testing.assert_array_equal(
        observation["observation"][offset : offset + size], observation["achieved_goal"]
    )
    # So the cube's and the egg's CVAE can see the object's pose relative to its target.
    assert condition_size(spec, ("hand_qpos", "hand_qvel", GOAL_RELATIVE)) == 24 + 24 + 7
