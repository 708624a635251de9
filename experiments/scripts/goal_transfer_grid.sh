#!/usr/bin/env bash
# Issue "multi-goal transfer study", part 4: an object task's grid, in units that each finish
# within one sitting of this machine. A chain needs the checkpoints of its earlier settings, so
# a unit is whole chains: (a)+(b) of a seed (b starts from a's setting 0), (c)+(d) of a seed
# (d's setting 0 is c's), or (e) of a seed. Each unit is kept (metrics and configs) into
# experiments/results/ as soon as it finishes; a unit whose runs exist in runs/ resumes.
#   UNITS="ab e" SEEDS=0 bash experiments/scripts/goal_transfer_grid.sh      # one sitting
#   TASK=fetch_push UNITS="ab cd e" SEEDS="0 1 2" bash experiments/scripts/goal_transfer_grid.sh
# Then the report of every unit kept so far, from the kept metrics alone:
#   python -m experiments.report experiments/results/fetch_pick_and_place/goal_transfer
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
TASK=${TASK:-fetch_pick_and_place}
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
      "$video" ${EXTRA:-}
    $PY -m experiments.keep "runs/$TASK/goal_transfer"
  done
done
