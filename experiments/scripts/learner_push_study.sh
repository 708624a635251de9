#!/usr/bin/env bash
# Issue "SAC + HER", benchmark on fetch_push: DDPG + HER against SAC + HER on the same schedule
# (38 episodes and 40 SGD steps of batch 1024 per cycle, 50 evaluation episodes, 12 epochs =
# 1.14M steps, stopped at 0.97), 3 seeds, the two learners interleaved seed by seed.
# Resumable: rerun the same command. Kept results go to experiments/results/.
# TASK=fetch_pick_and_place runs the same pair on pick-and-place; TAG=NAME suffixes both arms'
# experiment names (cvae_vanilla_NAME, sac_cvae_vanilla_NAME), so they stand beside kept runs
# of the same name (pick-and-place's cvae_vanilla is the klfloor study's vanilla arm).
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
TASK=${TASK:-fetch_push}
TAG=${TAG:-}
for seed in ${SEEDS:-0 1 2}; do
  for learner in ddpg sac; do
    $PY -m experiments.cvae_study --preset published --task "$TASK" --variants vanilla --seeds "$seed" \
      --epochs 12 --learner "$learner" ${TAG:+--tag "$TAG"}
  done
  # Both arms of the seed: cvae_vanilla[_TAG] and sac_cvae_vanilla[_TAG].
  $PY -m experiments.keep runs/"$TASK"/*cvae_vanilla${TAG:+_$TAG}/seed_"$seed"
done
