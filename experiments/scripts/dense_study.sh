#!/usr/bin/env bash
# Issue "multi-goal transfer study", part 6, on fetch_reach: the reward-weighted CVAE
# (--agent.cvae.data all_weighted: every transition weighted by its standardised return-to-go,
# temperature 1, IWAE objective) against the success filter (unmet_then_reached), both with
# --reward-type dense, for variance and KL guidance (alpha 0.05), 3 seeds, interleaved seed by
# seed; the published fetch_reach schedule (10 cycles of 2 episodes, batch 256), 10 epochs,
# 10 evaluation episodes, stopped at 0.97. Resumable: rerun the same command.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
for seed in ${SEEDS:-0 1 2}; do
  for data in all_weighted unmet_then_reached; do
    $PY -m experiments.cvae_study --preset published --task fetch_reach --variants variance kl --seeds "$seed" \
      --epochs 10 --num-envs 2 --batch-size 256 --eval-episodes 10 --reward-type dense \
      --cvae-data "$data"
    suffix=$([ "$data" = all_weighted ] && echo "_all_weighted" || echo "")
    for variant in variance kl; do
      $PY -m experiments.keep "runs/fetch_reach/cvae_${variant}${suffix}_dense/seed_${seed}"
    done
  done
done
