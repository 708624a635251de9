#!/usr/bin/env bash
# Issue "cross-task transfer": the target task learnt (a) from scratch, (b) from the source's
# best policy, (c) guided by the source's CVAE (KL, its std floored at 0.2, learning on),
# (d) both; 3 seeds, interleaved seed by seed (the study's grid order). One source run (vanilla
# HER with a passive CVAE) serves every seed, as in the earlier carried-CVAE studies, or each
# seed has its own (SOURCE_PER_SEED=1); sources are trained first.
#   SOURCE_PER_SEED=1 PRESET=fast_hand SOURCE=hand_block_rotate_z TARGET=hand_egg_rotate EPOCHS=8 \
#     SOURCE_EPOCHS=13 THRESHOLDS="0.1 0.2" bash experiments/scripts/task_transfer_study.sh
#   SOURCE=fetch_push TARGET=fetch_pick_and_place EPOCHS=12 SOURCE_EPOCHS=12 \
#     bash experiments/scripts/task_transfer_study.sh
# Fused against single-source on a held-out task (after the cube -> egg study above, whose
# source run and (a), (c) it sets beside its own; FUSION=ensemble or distilled):
#   SOURCE_PER_SEED=1 PRESET=fast_hand SOURCE=hand_block_rotate_z ALSO_FROM=hand_pen_rotate \
#     TARGET=hand_egg_rotate CONDITIONS=cvae EPOCHS=8 SOURCE_EPOCHS=13 THRESHOLDS="0.1 0.2" \
#     bash experiments/scripts/task_transfer_study.sh
# SINGLE="scratch policy cvae both" (with ALSO_FROM) trains those conditions of the
# single-source study in the same grid (one job for the source run both carry from), so with
# RAY=1 and SOURCE_PER_SEED=1 one command runs a seed's whole cube -> egg unit, two at a time.
# RAY=1 runs every seed's conditions as one grid on local Ray, two runs side by side.
# SOURCE_PER_SEED=1 gives each seed its own source run (seed n's (b)-(d) carry from the
# source's seed n) instead of seed 0's for all: a seed's source and conditions then fit one
# sitting. That matters where runs/ does not outlive a sitting: a source trained again need
# not match the kept one (the hand's cube source of 2026-12-20 differed from its first epoch),
# so seeds that carry from one source run must run in its sitting. Cube -> egg runs this way.
# Budgets: an epoch is 50 cycles x 38 episodes (95k steps on Fetch, 190k on the hand, about
# 1 and 3 minutes here for one run alone; the hand's source, with its CVAE learning beside it,
# 3-4, and 3.5-4.3 for each of two hand runs side by side). The hand's source at 13 epochs
# (2.47M steps) is
# where `fast_hand` reached 0.5 on hand_block_rotate_z (docs/recipe.md, "The hand").
# Resumable: rerun the same command. Kept results go to experiments/results/.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
SOURCE=${SOURCE:-fetch_push}
TARGET=${TARGET:-fetch_pick_and_place}
# The published recipe unless PRESET says otherwise: `fast` is measured on fetch_push only.
PRESET=${PRESET:-published}
ALSO_FROM=${ALSO_FROM:-}
FUSION=${FUSION:-ensemble}
fused=() given=() study=from_$SOURCE source_seeds=0 sources=() single=() studies=()
if [ -n "${SOURCE_PER_SEED:-}" ]; then
  source_seeds=${SEEDS:-0 1 2}
else
  sources=(--source-run "runs/$SOURCE/task_transfer_source/seed_0")
fi
if [ -n "$ALSO_FROM" ]; then
  fused=(--also-from $ALSO_FROM --fusion "$FUSION")
  if [ -z "${SOURCE_PER_SEED:-}" ]; then
    given=(--also-from-runs)
    for task in $ALSO_FROM; do given+=("runs/$task/task_transfer_source/seed_0"); done
  fi
  study=from_${SOURCE}+${ALSO_FROM// /+}_$FUSION
  if [ -n "${SINGLE:-}" ]; then
    # shellcheck disable=SC2206
    single=(--single-conditions $SINGLE)
    studies=("runs/$TARGET/task_transfer/from_$SOURCE")
  fi
fi
studies+=("runs/$TARGET/task_transfer/$study")
# The source runs first (on Ray with RAY=1, so that several sources train side by side).
# shellcheck disable=SC2086
$PY -m experiments.task_transfer --preset "$PRESET" --source "$SOURCE" --target "$TARGET" \
  "${fused[@]}" --seeds $source_seeds --source-only --source-epochs "${SOURCE_EPOCHS:-12}" \
  ${RAY:+--ray}
for task in $SOURCE $ALSO_FROM; do $PY -m experiments.keep "runs/$task/task_transfer_source"; done
conditions=(--conditions ${CONDITIONS:-scratch policy cvae both})
if [ -n "${RAY:-}" ]; then
  # Every seed's conditions as one grid on a local Ray instance (two runs at a time here, one
  # thread each), finished runs kept every KEEP_EVERY minutes (default 30) while it runs.
  . experiments/scripts/keeper.sh
  start_keeper "${studies[@]}"
  # shellcheck disable=SC2086
  $PY -m experiments.task_transfer --preset "$PRESET" --source "$SOURCE" --target "$TARGET" \
    "${fused[@]}" "${given[@]}" "${conditions[@]}" "${single[@]}" --seeds ${SEEDS:-0 1 2} \
    --ray "${sources[@]}" --epochs "${EPOCHS:-12}" --thresholds ${THRESHOLDS:-0.5 0.9} \
    --no-video
  $PY -m experiments.keep "${studies[@]}"
else
for seed in ${SEEDS:-0 1 2}; do
  $PY -m experiments.task_transfer --preset "$PRESET" --source "$SOURCE" --target "$TARGET" \
    "${fused[@]}" "${given[@]}" \
    "${conditions[@]}" "${single[@]}" \
    --seeds "$seed" "${sources[@]}" --epochs "${EPOCHS:-12}" \
    --thresholds ${THRESHOLDS:-0.5 0.9} --no-video
  $PY -m experiments.keep "${studies[@]}"
done
fi
for dir in "${studies[@]}"; do
  $PY -m experiments.report "experiments/results/${dir#runs/}" --thresholds ${THRESHOLDS:-0.5 0.9}
done
