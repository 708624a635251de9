"""Carrying a policy and a CVAE between tasks of other sizes through their feature map."""

import dataclasses

import jax
import numpy as np
import pytest

import tasks
from agents.cvae.config import CVAEConfig
from agents.her.normalization import mean_std
from experiments import io
from experiments.agent import Agent
from experiments.loop import train
from experiments.transfer import load_cvae_into, load_policy_into
from tests.helpers import TINY_AGENT, tiny_config

GUIDED = dataclasses.replace(TINY_AGENT, cvae=CVAEConfig(enabled=True, hidden_sizes=(16, 16)))


@pytest.mark.parametrize("learner", ["ddpg", "sac"])
def test_a_reach_policy_and_cvae_carried_to_push_act_as_on_reach(tmp_path, learner):
    source = tiny_config(tmp_path / "source", epochs=1, learner=learner, agent=GUIDED)
    train(source, progress=False)
    reach = tasks.load("fetch_reach").task.goal_spec
    push = tasks.load("fetch_push").task.goal_spec
    carried = dataclasses.replace(GUIDED.cvae, init_from=(str(source.run_dir),))
    source_agent = Agent(GUIDED, reach, learner)
    agent = Agent(dataclasses.replace(GUIDED, cvae=carried), push, learner)
    saved = io.load_checkpoint(source.run_dir / "checkpoints" / io.BEST)["state"]
    source_state = io.restore_like(
        source_agent.learner.init(jax.random.PRNGKey(0)), saved, "source"
    )
    state = agent.learner.init(jax.random.PRNGKey(1))
    state = load_policy_into(state, source.run_dir, agent.learner, "fetch_push")
    state = load_cvae_into(state, agent, source.run_dir, "fetch_push")
    # A push observation whose reach parts are a reach observation: the carried policy and
    # CVAE act on it as the source did on the reach observation (the object's parts enter
    # through zero weights until the target trains them).
    rng = np.random.default_rng(0)
    obs = rng.normal(size=(5, 25)).astype(np.float32)
    goal = rng.normal(size=(5, 3)).astype(np.float32) * 0.1
    # fetch_reach: grip_pos, gripper_state, grip_velp, gripper_vel, at their push places.
    reach_obs = np.concatenate([obs[:, 0:3], obs[:, 9:11], obs[:, 20:23], obs[:, 23:25]], -1)
    # The goals differ in meaning (the grip's target, the object's): the reach goal's rows are
    # dropped, as if the source saw its goal's mean (normalised to 0).
    mean, _ = mean_std(source_state.goal_stats, GUIDED.norm_eps)
    reach_goal = np.broadcast_to(np.asarray(mean), goal.shape)
    key = jax.random.PRNGKey(2)
    for policy in ("evaluation_action", "cvae_action"):
        here = getattr(agent.learner, policy)(agent.learner.policy_params(state), obs, goal, key)
        there = getattr(source_agent.learner, policy)(
            source_agent.learner.policy_params(source_state), reach_obs, reach_goal, key
        )
        np.testing.assert_allclose(np.asarray(here), np.asarray(there), atol=1e-5, err_msg=policy)
    if learner == "sac":
        return  # the loop is the learner's; one learner's run through it is enough here
    # And the carried run trains on push.
    target = tiny_config(
        tmp_path / "target",
        epochs=1,
        task="fetch_push",
        learner=learner,
        init_from=source.run_dir,
        agent=dataclasses.replace(GUIDED, cvae=carried),
    )
    summary = train(target, progress=False)
    assert summary["env_steps"] == 200


def test_tasks_that_share_no_feature_are_one_clear_error(tmp_path):
    source = tiny_config(tmp_path / "source", epochs=1, task="hand_reach")
    train(source, progress=False)
    target = tiny_config(tmp_path / "target", epochs=1, init_from=source.run_dir)
    with pytest.raises(ValueError, match=r"hand_reach \(observation 63, goal 15\).*fetch_reach"):
        train(target, progress=False)
    assert not target.run_dir.exists()


def test_a_task_transfer_study_carries_through_feature_maps_and_fuses_its_sources(tmp_path):
    import json

    from experiments import grid, study
    from experiments.studies import Study
    from experiments.studies._task_transfer import task_transfer_study

    def tiny(task, agent):
        return tiny_config(tmp_path, task=task, epochs=1, agent=agent)

    built = task_transfer_study(
        name="tiny_transfer",
        question="reach, then push",
        source=tiny("fetch_reach", GUIDED),
        also_from=(tiny("fetch_pick_and_place", GUIDED),),
        target=tiny("fetch_push", TINY_AGENT),
        guidance=dataclasses.replace(GUIDED.cvae, kl_weight=0.05, kl_min_std=0.2),
        thresholds=(0.5,),
    )
    keep = ("source", "source_1", "both", "cvae_fused")

    def few(cell):  # the sources' diagnosis, in 2 episodes
        return tuple(dataclasses.replace(e, episodes=2) for e in cell.evaluations)

    cells = tuple(dataclasses.replace(c, evaluations=few(c)) for c in built.cells if c.name in keep)
    transfer = Study(name=built.name, question=built.question, cells=cells, seeds=(0,))
    where = study.Where(tmp_path / "runs", tmp_path / "results")
    study.run(transfer, (0,), where, grid.RayOptions())

    def saved(name):
        kept = where.kept_dir(transfer, transfer.cell(name), 0)
        return json.loads((kept / "config.json").read_text())

    sources = [str(where.kept_dir(transfer, transfer.cell(n), 0)) for n in ("source", "source_1")]
    both, fused = saved("both"), saved("cvae_fused")
    assert both["task"] == "fetch_push" and both["init_from"] == sources[0]
    assert both["agent"]["cvae"]["init_from"] == sources[:1]
    assert fused["agent"]["cvae"]["init_from"] == sources and fused["init_from"] is None
    assert fused["agent"]["cvae"]["fusion"] == "ensemble" and fused["agent"]["cvae"]["enabled"]
    text = study.plan_text(transfer, study.plan(transfer, (0,), where))
    assert text.endswith("to train: 0, kept: 4, waiting: 0")

    # The sources' diagnosis on the target: pick-and-place's networks act on push (the same
    # parts); reach's cannot, and its record says why.
    def record(name, file):
        return json.loads((where.kept_dir(transfer, transfer.cell(name), 0) / file).read_text())

    assert 0.0 <= record("source_1", "actor_target.json")["success_rate"] <= 1.0
    assert 0.0 <= record("source_1", "cvae_target.json")["success_rate"] <= 1.0
    for file in ("actor_target.json", "cvae_target.json"):
        made = record("source", file)
        assert (
            made["success_rate"] is None and "other observation or goal parts" in made["not_made"]
        )
    assert record("source", "cvae_own.json")["success_rate"] is not None


@pytest.fixture(scope="module")
def member_runs(tmp_path_factory):
    """Two tiny fetch_reach runs with a CVAE each (seeds 0 and 1)."""
    root = tmp_path_factory.mktemp("members")
    members = []
    for seed in (0, 1):
        member = tiny_config(root, epochs=1, seed=seed, agent=GUIDED)
        train(member, progress=False)
        members.append(str(member.run_dir))
    return members


@pytest.mark.parametrize("fusion", ["ensemble", "distilled"])
def test_a_run_guided_by_several_fused_cvaes_trains(tmp_path, fusion, member_runs):
    members = member_runs
    cvae = dataclasses.replace(
        GUIDED.cvae, init_from=tuple(members), fusion=fusion, distill_steps=20, kl_weight=0.05
    )
    run = tiny_config(
        tmp_path / "fused",
        epochs=1,
        task="fetch_push",
        agent=dataclasses.replace(GUIDED, cvae=cvae),
    )
    summary = train(run, progress=False)
    assert summary["env_steps"] == 200
    records = io.read_metrics(run.run_dir)
    assert np.isfinite(records[-1]["loss/actor"]) and "cvae/loss" in records[-1]
