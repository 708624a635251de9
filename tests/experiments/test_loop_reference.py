"""The training loop reproduces the metrics it gave before it was split into modules
(`experiments.loop`, `.agent`, `.checkpoints`, `.transfer`): a tiny fetch_reach run of DDPG
guided by a CVAE with the KL and variance exploration, seed 0, against the metrics
the single-module loop wrote on 2026-12-21 under the suite's XLA flags of then (optimisation
level 0; they still match with the CPU fusion emitters, turned off since, as below;
`data/loop_reference.json`, every key but the wall-clock and the time breakdown). Counts and
success rates must be equal; the losses and statistics equal to float32 rounding (rtol 1e-5: on
this machine they are bit for bit, another CPU's vector units may round the last bits
differently)."""

import dataclasses
import json
import pathlib

import numpy as np
import pytest

from agents.cvae.config import CVAEConfig
from experiments import io
from experiments.loop import train
from tests.helpers import TINY_AGENT, tiny_config

REFERENCE = json.loads((pathlib.Path(__file__).parent / "data/loop_reference.json").read_text())
GUIDED = dataclasses.replace(
    TINY_AGENT,
    cvae=CVAEConfig(
        enabled=True,
        hidden_sizes=(8,),
        kl_weight=0.05,
        kl_samples=2,
        variance_exploration=True,
    ),
)
# The loop is the learners' own; the run that exercises most of it: DDPG guided by its CVAE.
RUNS = {"ddpg_cvae": (GUIDED, "ddpg")}
EXACT = ("epoch", "env_steps", "sgd_steps", "train/success_rate", "eval/success_rate")


@pytest.mark.parametrize("name", sorted(RUNS))
def test_the_loop_reproduces_its_reference_metrics(tmp_path, name):
    agent, learner = RUNS[name]
    config = tiny_config(tmp_path, experiment=name, agent=agent, learner=learner)
    train(config, progress=False)
    records = io.read_metrics(config.run_dir)
    expected = REFERENCE[name]
    assert len(records) == len(expected) == 3
    for record, reference in zip(records, expected):
        kept = {k: v for k, v in record.items() if k != "wall_clock" and not k.startswith("time/")}
        assert set(kept) == set(reference), set(kept) ^ set(reference)
        for key in EXACT:
            assert kept[key] == reference[key], (name, key)
        for key in set(reference) - set(EXACT):
            np.testing.assert_allclose(kept[key], reference[key], rtol=1e-5, err_msg=key)
