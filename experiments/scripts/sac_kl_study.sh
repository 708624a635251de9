#!/usr/bin/env bash
# Issue "SAC + HER", the KL benchmark on fetch_push: SAC + HER with the method's exact KL
# (Monte Carlo on reparameterised policy samples, log p from the CVAE's IWAE bound, alpha 0.05)
# from scratch and toward the frozen CVAE carried from the left quarter (the source DDPG + HER
# study used: a passive-CVAE vanilla run on `--goal-offset 0 0.075 0 --goal-range 0.075`,
# 12 epochs, remade here), against SAC vanilla (kept by learner_push_study.sh). 3 seeds, the
# two arms interleaved seed by seed, published schedule. Resumable: rerun the same command.
# CVAE_BATCH=256 trains the CVAE and estimates the KL on 256 rows of each batch
# (`--cvae-batch-size`, runs named ..._cb256): 10.7 GFLOP per SGD step instead of 28.9 (SAC
# vanilla: 4.6; XLA's count), so about 50 instead of 130 minutes a run here (estimated from
# the FLOPs and SAC vanilla's 100 s of learner per epoch).
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
source=runs/fetch_push/cvae_only_left/seed_0
if [ ! -f "$source/checkpoints/cvae.npz" ]; then
  resume=$([ -f "$source/checkpoints/latest.npz" ] && echo "--resume" || echo "")
  $PY -m experiments.train --preset published --task fetch_push --experiment cvae_only_left \
    --epochs 12 --no-video --goal-offset 0 0.075 0 --goal-range 0.075 --agent.cvae.enabled \
    $resume
  $PY -m experiments.keep "$source"
fi
for seed in ${SEEDS:-0 1 2}; do
  for from in "" "$source"; do
    args=(--preset published --task fetch_push --variants kl --seeds "$seed" --epochs 12
      --learner sac ${CVAE_BATCH:+--cvae-batch-size "$CVAE_BATCH"})
    if [ -n "$from" ]; then args+=(--cvae-from "$from" --freeze-cvae --tag from_left); fi
    $PY -m experiments.cvae_study "${args[@]}"
  done
  # Both arms of the seed, as cvae_study names them (sac_cvae_kl[_cb256],
  # sac_cvae_kl_transfer_frozen[_cb256]_from_left); keep skips unfinished runs.
  $PY -m experiments.keep runs/fetch_push/sac_cvae_kl*/seed_"$seed"
done
