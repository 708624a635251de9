"""The throughput benchmark runs end to end on a tiny budget and reports positive rates."""

import json

from experiments import throughput


def test_throughput_smoke(tmp_path):
    config = throughput.ThroughputConfig(
        tasks=("fetch_reach",),
        batched_tasks=("fetch_reach",),
        num_envs=(2,),
        num_threads=(1,),
        control_steps=20,
        batched_env_steps=100,
        repeats=1,
        out=tmp_path / "t.json",
    )
    results = throughput.main(config)
    assert results["single"][0]["composer"] > 0
    assert results["batched"][0]["batch_floor"] > 0
    assert json.loads((tmp_path / "t.json").read_text())["batched"][0]["num_envs"] == 2


def test_learner_flops_count_the_cvae_and_shrink_with_its_batch():
    import dataclasses

    from experiments import learner_throughput

    agent = learner_throughput.LearnerThroughputConfig().agent

    def flops_of(variant, rows):
        config = dataclasses.replace(agent, cvae=dataclasses.replace(agent.cvae, batch_size=rows))
        return learner_throughput.measure(config, 256, 0, variant)["flops_per_step"]

    flops = {
        (variant, rows): flops_of(variant, rows)
        for variant, rows in [("vanilla", None), ("cvae", None), ("kl", None), ("kl", 64)]
    }
    assert flops["vanilla", None] < flops["kl", 64] < flops["kl", None]
    # The KL term costs on top of the CVAE's own training step.
    assert flops["vanilla", None] < flops["cvae", None] < flops["kl", None]
    # The CVAE's training and the KL term scale with the CVAE's rows: a quarter of the batch,
    # about a quarter of their FLOPs.
    share = (flops["kl", 64] - flops["vanilla", None]) / (
        flops["kl", None] - flops["vanilla", None]
    )
    assert 0.15 < share < 0.35
    # Fewer KL samples cost less; the CVAE trained on one step in two, less again: its
    # training step is about half of what the CVAE adds, so every second step saves a
    # quarter or more of it.
    cheap = {v: flops_of(v, None) for v in ("kl_quarter_narrow_4", "kl_quarter_narrow_4_every_2")}
    assert cheap["kl_quarter_narrow_4_every_2"] < cheap["kl_quarter_narrow_4"]
    added = cheap["kl_quarter_narrow_4"] - flops["vanilla", None]
    saved = cheap["kl_quarter_narrow_4"] - cheap["kl_quarter_narrow_4_every_2"]
    assert 0.2 < saved / added < 0.5


def test_the_q_filter_rates_the_kls_own_samples_at_little_cost():
    """The Q-filter rates the mean of the KL's CVAE samples and takes the actor's rating from
    the actor loss's forward pass: it adds one critic pass on the CVAE's rows, not another set
    of CVAE samples (before, it drew its own: 58 % of what the CVAE and the KL cost)."""
    import dataclasses

    from experiments import learner_throughput

    agent = learner_throughput.LearnerThroughputConfig().agent

    def flops_of(variant, **cvae):
        config = dataclasses.replace(agent, cvae=dataclasses.replace(agent.cvae, **cvae))
        return learner_throughput.measure(config, 256, 0, variant)["flops_per_step"]

    vanilla, kl, filtered = flops_of("vanilla"), flops_of("kl"), flops_of("kl", q_filter=True)
    assert 0 < (filtered - kl) / (kl - vanilla) < 0.2


def test_the_cvae_learning_the_actors_actions_adds_one_actor_pass():
    """`cvae.actions actor` adds the actor's forward pass on the CVAE's rows (its targets) to the
    cheap guided step: more FLOPs than the step it changes, and a small share of what the CVAE
    and the KL add."""
    import dataclasses

    from experiments import learner_throughput

    agent = learner_throughput.LearnerThroughputConfig().agent
    agent = dataclasses.replace(agent, n_batches=2)
    flops = {
        v: learner_throughput.measure(agent, 256, 0, v)["flops_per_step"]
        for v in ("vanilla", "kl_quarter_narrow_4_every_2", "kl_quarter_narrow_4_every_2_actor")
    }
    cheap, actor = flops["kl_quarter_narrow_4_every_2"], flops["kl_quarter_narrow_4_every_2_actor"]
    assert 0 < (actor - cheap) / (cheap - flops["vanilla"]) < 0.2
