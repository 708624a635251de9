"""The throughput benchmark runs end to end on a tiny budget and reports positive rates."""

import json

from experiments import throughput


def test_throughput_smoke(tmp_path):
    config = throughput.ThroughputConfig(
        tasks=("fetch_reach",),
        batched_tasks=("fetch_reach",),
        num_envs=(2,),
        num_threads=(1,),
        steps=20,
        batched_env_steps=100,
        repeats=1,
        out=tmp_path / "t.json",
    )
    results = throughput.main(config)
    assert results["single"][0]["composer"] > 0
    assert results["batched"][0]["batch_floor"] > 0
    assert json.loads((tmp_path / "t.json").read_text())["batched"][0]["num_envs"] == 2
