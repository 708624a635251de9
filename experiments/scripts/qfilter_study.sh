#!/usr/bin/env bash
# Issue "multi-goal transfer study", part 2: the Q-filter on the setting where KL toward a strong
# carried-over CVAE saturated the actor (fetch_pick_and_place). The source is remade as before:
# a passive-CVAE HER run on left-quarter goals, 14 epochs (1.33M steps), with the CVAE data
# filter of that time (`reached`). Then KL (alpha 0.05, frozen source CVAE) with and without
# the Q-filter, 3 seeds each, interleaved seed by seed. Resumable: rerun the same command.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
source=runs/fetch_pick_and_place/cvae_only_left/seed_0
if [ ! -f "$source/checkpoints/cvae.npz" ]; then
  resume=$([ -f "$source/checkpoints/latest.npz" ] && echo "--resume" || echo "")
  $PY -m experiments.train --task fetch_pick_and_place --experiment cvae_only_left --epochs 14 \
    --num-envs 38 --eval-episodes 50 --no-video --goal-offset 0 0.075 0 --goal-range 0.075 \
    --agent.batch-size 1024 --agent.cvae.enabled --agent.cvae.kl-samples 8 \
    --agent.cvae.data reached $resume
  $PY -m experiments.keep "$source"
fi
for seed in ${SEEDS:-0 1 2}; do
  for filter in --q-filter --no-q-filter; do
    $PY -m experiments.cvae_study --preset published --task fetch_pick_and_place --variants kl --seeds "$seed" \
      --epochs 12 --cvae-from "$source" --freeze-cvae --tag from_left14 $filter
    suffix=$([ "$filter" = --q-filter ] && echo "_qfilter" || echo "")
    $PY -m experiments.keep "runs/fetch_pick_and_place/cvae_kl_transfer_frozen${suffix}_from_left14/seed_${seed}"
  done
done
