#!/usr/bin/env bash
# Issue "multi-goal transfer study", part 4: an object task's grid, in units that each finish
# within one sitting of this machine. A chain needs the checkpoints of its earlier settings, so
# a unit is whole chains: (a)+(b) of a seed (b starts from a's setting 0), (c)+(d) of a seed
# (d's setting 0 is c's), or (e) of a seed. Each unit is kept (metrics and configs) into
# experiments/results/ as soon as it finishes; a unit whose runs exist in runs/ resumes.
#   UNITS="ab e" SEEDS=0 bash experiments/scripts/goal_transfer_grid.sh      # one sitting
#   TASK=fetch_push UNITS="ab cd e" SEEDS="0 1 2" bash experiments/scripts/goal_transfer_grid.sh
# RAY=1 runs the whole grid (every seed, condition and setting) as one study on a local Ray
# instance instead: two runs at a time on this machine's 2 cores (one thread each), each chain
# in order, the next ready run starting as soon as a core frees; `experiments.keep` keeps only
# finished runs, so KEEP_EVERY (minutes, default 30) keeps the finished ones while it runs:
#   RAY=1 SEEDS="0 1 2" nohup bash experiments/scripts/goal_transfer_grid.sh > grid.log &
# A grid longer than a sitting whose runs/ may be lost between sittings runs in stages whose
# chains fit one, so each stage's results are kept before the next (EXTRA passes options):
#   RAY=1 SEEDS="1 2" EXTRA="--conditions scratch best_earlier no_her" bash experiments/scripts/goal_transfer_grid.sh
# Ray starts the ready run with the longest chain left, so the seeds of a stage advance side by
# side; where one seed's chains already outlast a sitting (pick-and-place (c)/(d): 5 settings of
# about 50 minutes), stage one seed at a time (SEEDS=1), so its chains finish a sitting sooner
# (one seed's (c)/(d) chains are still about 3.6 h of both cores: longer than a 3 h sitting).
# Kept runs whose checkpoints no run left to train needs are copied back into runs/ first
# (`--restore-kept`), so a grid whose runs/ was lost, or a fresh clone, trains only what is
# missing; RESTORE=0 trains everything that runs/ lacks.
# Then the report of every unit kept so far, from the kept metrics alone:
#   python -m experiments.report experiments/results/fetch_pick_and_place/goal_transfer
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
TASK=${TASK:-fetch_pick_and_place}
restore=$([ "${RESTORE:-1}" = 0 ] || echo --restore-kept)
if [ -n "${RAY:-}" ]; then
  . experiments/scripts/keeper.sh
  start_keeper "runs/$TASK/goal_transfer"
  # shellcheck disable=SC2086
  $PY -m experiments.goal_transfer --task "$TASK" --seeds ${SEEDS:-0 1 2} --ray --video $restore ${EXTRA:-}
  $PY -m experiments.keep "runs/$TASK/goal_transfer"
  exit 0
fi
for seed in ${SEEDS:-0 1 2}; do
  for unit in ${UNITS:-ab cd e}; do
    case $unit in
      ab) conditions="scratch best_earlier" ;;
      cd) conditions="cvae both" ;;
      e) conditions="no_her" ;;
      *) echo "unknown unit $unit (ab, cd or e)" >&2; exit 2 ;;
    esac
    # Seed 0 renders the videos of these conditions' last setting, while runs/ has them.
    video=$([ "$seed" = 0 ] && echo --video || echo --no-video)
    # shellcheck disable=SC2086
    $PY -m experiments.goal_transfer --task "$TASK" --seeds "$seed" --conditions $conditions \
      "$video" $restore ${EXTRA:-}
    $PY -m experiments.keep "runs/$TASK/goal_transfer"
  done
done
