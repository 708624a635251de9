#!/usr/bin/env bash
# Issue "multi-goal transfer study", part 1: the CVAE data filters side by side on fetch_push,
# KL from scratch (alpha 0.05, moment KL with 8 samples), 12 epochs = 1.14M steps, 3 seeds,
# the two filters interleaved seed by seed. Resumable: rerun the same command.
# Kept results (metrics.jsonl + config.json) are copied to experiments/results/ as runs finish.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
for seed in ${SEEDS:-0 1 2}; do
  for data in unmet_then_reached reached; do
    $PY -m experiments.cvae_study --preset published --task fetch_push --variants kl --seeds "$seed" --epochs 12 \
      --cvae-data "$data"
    suffix=$([ "$data" = reached ] && echo "_reached" || echo "")
    run=runs/fetch_push/cvae_kl${suffix}/seed_${seed}
    $PY -m experiments.evaluate "$run" --checkpoint latest.npz --policy cvae --episodes 100 \
      > "$run/cvae_policy_eval.json"
    $PY -m experiments.keep "$run"
  done
done
