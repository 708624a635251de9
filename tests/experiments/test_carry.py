"""Carrying a policy and a CVAE between tasks of other sizes through their feature map."""

import dataclasses

import jax
import numpy as np
import pytest

import tasks
from agents.cvae.config import CVAEConfig
from agents.normalization import mean_std
from experiments import io
from experiments.loop import Agent, load_cvae_into, load_policy_into, train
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


def _tiny_study(tmp_path, **settings):
    """A cross-task study from fetch_reach with tiny budgets."""
    from experiments import task_transfer

    tiny = dict(
        source="fetch_reach",
        seeds=(0,),
        source_epochs=1,
        epochs=1,
        num_envs=2,
        batch_size=32,
        n_batches=2,
        hidden_sizes=(16, 16),
        eval_episodes=2,
        cycles_per_epoch=2,
        run_root=tmp_path,
        video=False,
    )
    return task_transfer.TaskTransferConfig(**{**tiny, **settings})


def _recording_train(order, seed=False):
    """`train`, appending each run's (task, experiment[, seed]) to `order` first."""

    def train_fn(config):
        order.append((config.task, config.experiment) + ((config.seed,) if seed else ()))
        return train(config, progress=False)

    return train_fn


def test_task_transfer_runs_end_to_end_through_a_feature_map(tmp_path):
    from experiments import task_transfer

    order = []
    train_fn = _recording_train(order, seed=True)
    study = _tiny_study(tmp_path, target="fetch_push", conditions=("both",), video=True)
    table = task_transfer.main(study, train_fn=train_fn)
    assert order[0] == ("fetch_reach", "task_transfer_source", 0)
    assert [o[1].split("/")[-1] for o in order[1:]] == ["both"]
    out = tmp_path / "fetch_push" / "task_transfer" / "from_fetch_reach"
    import json

    saved = json.loads((out / "both" / "seed_0" / "config.json").read_text())
    source = str(tmp_path / "fetch_reach" / "task_transfer_source" / "seed_0")
    assert saved["init_from"] == source and saved["agent"]["cvae"]["init_from"] == [source]
    guided = saved["agent"]["cvae"]
    assert not guided["q_filter"] and guided["kl_weight"] == 0.05 and guided["kl_min_std"] == 0.2
    assert "source: fetch_reach" in table and "fetch_push: both" in table
    assert (out / "task_transfer.png").stat().st_size > 1000
    assert len((out / "task_transfer.csv").read_text().splitlines()) == 3
    assert (out / "both.mp4").stat().st_size > 1000
    # Finished runs are kept: the same command trains nothing.
    order.clear()
    task_transfer.main(study, train_fn=train_fn)
    assert order == []
    # The report rebuilds from the metrics alone.
    from experiments import report

    (out / "task_transfer.md").unlink()
    assert "fetch_push: both" in report.main(report.ReportConfig(path=out))
    assert (out / "task_transfer.md").exists()
    with pytest.raises(ValueError, match="excludes --source-run"):
        task_transfer.main(dataclasses.replace(study, source_only=True, source_run=out))
    with pytest.raises(ValueError, match="same task"):
        task_transfer.main(dataclasses.replace(study, target="fetch_reach"))


def test_a_fused_task_transfer_study_sets_the_single_source_runs_beside_its_own(tmp_path):
    import json

    from experiments import report, task_transfer

    order = []
    train_fn = _recording_train(order)
    single = _tiny_study(tmp_path, target="fetch_pick_and_place", conditions=("cvae",))
    task_transfer.main(single, train_fn=train_fn)
    fused = dataclasses.replace(single, also_from=("fetch_push",), fusion="ensemble")
    order.clear()
    table = task_transfer.main(fused, train_fn=train_fn)
    # The reach source run is the single study's (kept); push gets its own, then the fused run.
    name = "from_fetch_reach+fetch_push_ensemble"
    assert order == [
        ("fetch_push", "task_transfer_source"),
        ("fetch_pick_and_place", f"task_transfer/{name}/cvae"),
    ]
    out = tmp_path / "fetch_pick_and_place" / "task_transfer" / name
    saved = json.loads((out / "cvae" / "seed_0" / "config.json").read_text())["agent"]["cvae"]
    sources = [
        str(tmp_path / t / "task_transfer_source" / "seed_0") for t in ("fetch_reach", "fetch_push")
    ]
    assert saved["init_from"] == sources and saved["fusion"] == "ensemble"
    for row in (
        "source: fetch_push",
        "cvae (from fetch_reach alone)",
        "cvae (fetch_push fused, ensemble)",
    ):
        assert row in table, row
    # The report rebuilds it from the folder's name and the metrics alone.
    (out / "task_transfer.md").unlink()
    assert "cvae (fetch_push fused, ensemble)" in report.main(report.ReportConfig(path=out))
    with pytest.raises(ValueError, match="gives 2 runs for 1 --also-from"):
        task_transfer.main(dataclasses.replace(fused, also_from_runs=(out, out)))
    with pytest.raises(ValueError, match="named twice"):
        task_transfer.main(dataclasses.replace(fused, also_from=("fetch_reach",)))


def test_a_fused_study_trains_the_single_source_conditions_in_the_same_grid(tmp_path):
    from experiments import task_transfer

    order = []
    fused = _tiny_study(
        tmp_path,
        target="fetch_pick_and_place",
        also_from=("fetch_push",),
        conditions=("cvae",),
        single_conditions=("cvae",),
    )
    table = task_transfer.main(fused, train_fn=_recording_train(order))
    # The reach source run both sides carry from trains once, the single-source run first.
    name = "from_fetch_reach+fetch_push_ensemble"
    assert order == [
        ("fetch_reach", "task_transfer_source"),
        ("fetch_pick_and_place", "task_transfer/from_fetch_reach/cvae"),
        ("fetch_push", "task_transfer_source"),
        ("fetch_pick_and_place", f"task_transfer/{name}/cvae"),
    ]
    study = tmp_path / "fetch_pick_and_place" / "task_transfer"
    assert (study / "from_fetch_reach" / "task_transfer.md").exists()  # both reports
    assert "cvae (fetch_push fused, ensemble)" in table and "cvae (from fetch_reach alone)" in table
    order.clear()
    task_transfer.main(fused, train_fn=_recording_train(order))
    assert order == []  # finished runs are kept
    with pytest.raises(ValueError, match="needs --also-from"):
        task_transfer.main(dataclasses.replace(fused, also_from=()))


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


def _fake_run(folder, successes, epochs=None):
    """A run directory holding one evaluation per epoch (95k env steps each) of `successes`."""
    import json

    folder.mkdir(parents=True)
    epochs = len(successes) if epochs is None else epochs
    (folder / "config.json").write_text(json.dumps({"epochs": epochs}))
    lines = [
        json.dumps(
            {
                "epoch": i,
                "env_steps": 95_000 * (i + 1),
                "wall_clock": 60.0 * (i + 1),
                "eval/success_rate": s,
            }
        )
        for i, s in enumerate(successes)
    ]
    (folder / "metrics.jsonl").write_text("\n".join(lines) + "\n")


def test_the_report_pairs_each_condition_with_its_baseline_seed_by_seed(tmp_path):
    from experiments import task_transfer

    study = _tiny_study(
        tmp_path,
        target="fetch_push",
        seeds=(0, 1),
        thresholds=(0.1, 0.3),
        conditions=("scratch", "policy", "cvae", "both"),
    )
    out = study.study_dir
    curves = {
        "scratch": {0: [0.0, 0.1, 0.2], 1: [0.0, 0.0, 0.1]},
        "policy": {0: [0.2, 0.3, 0.4], 1: [0.1, 0.2, 0.1]},
        "cvae": {0: [0.0, 0.0, 0.0], 1: [0.0, 0.0]},  # seed 1 still running: left out
        "both": {0: [0.1, 0.1, 0.1]},
    }
    for condition, seeds in curves.items():
        for seed, successes in seeds.items():
            _fake_run(out / condition / f"seed_{seed}", successes, epochs=3)
    rows = {(r["condition"], r["baseline"]): r for r in task_transfer.paired(study)}
    assert set(rows) == {
        ("policy", "scratch"),
        ("cvae", "scratch"),
        ("both", "scratch"),
        ("both", "policy"),
    }
    policy = rows["policy", "scratch"]
    assert policy["seeds"] == [0, 1]
    np.testing.assert_allclose(policy["first"], [0.2, 0.1])
    np.testing.assert_allclose(policy["best"], [0.2, 0.1])
    np.testing.assert_allclose(policy["last"], [0.2, 0.0], atol=1e-9)
    assert policy["last_above_level_below"] == (1, 1, 0)
    # 0.1: policy at its first evaluation on both seeds, scratch at its second and third.
    np.testing.assert_allclose(policy["ratio_0.1"], [1 / 2, 1 / 3])
    # 0.3: policy's seed 0 only.
    assert policy["ratio_0.3"] == [] and policy["only_this_0.3"] == 1
    assert policy["neither_0.3"] == 1 and policy["only_base_0.3"] == 0
    cvae = rows["cvae", "scratch"]
    assert cvae["seeds"] == [0] and cvae["last_above_level_below"] == (0, 0, 1)
    assert cvae["only_base_0.1"] == 1
    assert rows["both", "policy"]["seeds"] == [0]
    np.testing.assert_allclose(rows["both", "policy"]["last"], [-0.3])
    table = task_transfer._paired_markdown(list(rows.values()), study.thresholds)
    assert "| policy | scratch | 0 1 | +0.15 [+0.10, +0.20] |" in table
    assert "1 reached only by the condition; 1 by neither" in table
    # A fused study compares its conditions with the single-source study's (a) and the same one.
    fused = dataclasses.replace(study, also_from=("fetch_pick_and_place",), conditions=("cvae",))
    _fake_run(fused.study_dir / "cvae" / "seed_0", [0.0, 0.1, 0.3])
    rows = task_transfer.paired(fused)
    assert [(r["condition"], r["baseline"]) for r in rows] == [
        ("cvae (fused ensemble)", "scratch (single source)"),
        ("cvae (fused ensemble)", "cvae (single source)"),
    ]
    np.testing.assert_allclose(rows[1]["last"], [0.3])
