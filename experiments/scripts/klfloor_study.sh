#!/usr/bin/env bash
# Issue "multi-goal transfer study", part 2, continued: the saturation's cause. The KL's pull
# on mu is (mu - m) / std^2 with std the spread of the CVAE's samples, floored at 1e-3; where
# the CVAE is narrow (below pi~'s 0.2 on 8-12 % of states, `experiments.diagnose`) the pull is
# 1/std^2 per unit and those states set the actor's direction. This reruns the failing
# setting (KL alpha 0.05 toward the frozen left-quarter CVAE of qfilter_study.sh, 12 epochs,
# no Q-filter) with the floor at pi~'s own std,
# `--kl-min-std 0.2`, and, as its control on the same source run, the 1e-3 floor (tag
# `from_left14b`: the `from_left14` runs of qfilter_study.sh may have had another remake of
# the source). The kept controls ran CONTROL_EPOCHS=6 (the saturation came in the first two
# epochs; a longer budget did not fit the session). Needs qfilter_study.sh's source run;
# resumable: rerun the same command (a larger CONTROL_EPOCHS extends the kept controls).
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
source=runs/fetch_pick_and_place/cvae_only_left/seed_0
if [ ! -f "$source/checkpoints/cvae.npz" ]; then
  echo "no source CVAE at $source: run experiments/scripts/qfilter_study.sh first" >&2
  exit 1
fi
for seed in ${SEEDS:-0 1 2}; do
  $PY -m experiments.cvae_study --preset published --task fetch_pick_and_place --variants kl \
    --seeds "$seed" --epochs 12 --cvae-from "$source" --freeze-cvae --tag from_left14 \
    --no-q-filter --kl-min-std "${MIN_STD:-0.2}"
  $PY -m experiments.keep \
    "runs/fetch_pick_and_place/cvae_kl_transfer_frozen_klstd${MIN_STD:-0.2}_from_left14/seed_${seed}"
  $PY -m experiments.cvae_study --preset published --task fetch_pick_and_place --variants kl \
    --seeds "$seed" --epochs "${CONTROL_EPOCHS:-12}" --cvae-from "$source" --freeze-cvae \
    --tag from_left14b --no-q-filter
  $PY -m experiments.keep "runs/fetch_pick_and_place/cvae_kl_transfer_frozen_from_left14b/seed_${seed}"
done
