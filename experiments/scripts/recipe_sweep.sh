#!/usr/bin/env bash
# Issue "a training recipe ... twice as fast": the recipe frontier on fetch_push. Each point
# changes the published recipe (38 episodes and 40 SGD steps of batch 1024 per cycle, 256x3
# networks) along one or two axes chosen from the time breakdown (the learner is 65 % of an
# epoch, the physics 28 %, evaluation 1 %): batch (b), SGD steps per cycle (s), episodes per
# cycle (e), hidden width (h). Every run stops at 0.9 (or 16 minutes), evaluated every 47,500
# steps; seeds interleaved (every point's seed 0, then seed 1, ...). Resumable: rerun it.
# SEEDS, POINTS, TASK, TARGET, MAX_MINUTES, MAX_ENV_STEPS and EVAL_EVERY override the grid
# (pick-and-place: TASK=fetch_pick_and_place TARGET=0.8 MAX_MINUTES=25 POINTS="published h128";
# the hand: TASK=hand_block_rotate_z TARGET=0.5 MAX_MINUTES=45 MAX_ENV_STEPS=6000000
# EVAL_EVERY=95000 POINTS=h128-s80); kept results go to experiments/results/.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
TASK=${TASK:-fetch_push}
POINTS=${POINTS:-published b512 h128 b512-h128 b256 s20 e64 e16-b512 b2048}
for seed in ${SEEDS:-0 1 2}; do
  for point in $POINTS; do
    $PY -m experiments.recipe_sweep --task "$TASK" --points "$point" --seeds "$seed" \
      --max-minutes "${MAX_MINUTES:-16}" --target "${TARGET:-0.9}" \
      --max-env-steps "${MAX_ENV_STEPS:-3000000}" --eval-every-steps "${EVAL_EVERY:-47500}"
    $PY -m experiments.keep "runs/$TASK/recipe/$point/seed_$seed"
  done
done
# shellcheck disable=SC2086
$PY -m experiments.recipe_sweep --task "$TASK" --points $POINTS --report-only \
  --run-root experiments/results --target "${TARGET:-0.9}"
