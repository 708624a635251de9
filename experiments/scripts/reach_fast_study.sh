#!/usr/bin/env bash
# Issue "a training recipe ... twice as fast", the fetch_reach comparison: our DDPG + HER with
# `--preset fast` (evaluated after every cycle of its episodes, 50 evaluation episodes), with the
# single-worker fetch_reach schedule `experiments.train` uses without a preset (10 cycles of 2
# episodes per 1000-step epoch, 10 evaluation episodes), and Stable-Baselines3 TQC + HER with the
# rl-zoo FetchReach settings on our GymGoalEnv (evaluated every 1000 steps on 10 episodes),
# 3 seeds, the three interleaved seed by seed in one session. SB3 runs where $SB3_PY has
# stable-baselines3 and sb3-contrib (skipped otherwise). Resumable: rerun the same command.
# Kept results go to experiments/results/fetch_reach/{reach_fast,reach_default,sb3_tqc}/.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
SB3_PY=${SB3_PY:-}
for seed in ${SEEDS:-0 1 2}; do
  for arm in reach_fast reach_default; do
    run=runs/fetch_reach/$arm/seed_${seed}
    if [ ! -f "$run/success_rate.png" ]; then
      args=(--task fetch_reach --seed "$seed" --experiment "$arm" --no-video --overwrite)
      if [ "$arm" = reach_fast ]; then
        args+=(--preset fast --cycles-per-epoch 1 --epochs 8)
      else
        args+=(--epochs 10)
      fi
      $PY -m experiments.train "${args[@]}"
    fi
    $PY -m experiments.keep "$run"
  done
  if [ -n "$SB3_PY" ]; then
    run=runs/fetch_reach/sb3_tqc/seed_${seed}
    if [ "$(wc -l < "$run/metrics.jsonl" 2>/dev/null || echo 0)" -lt 10 ]; then
      $SB3_PY -m experiments.baselines.sb3_her --algorithm tqc --task fetch_reach --seed "$seed" \
        --steps 10000 --eval-every 1000 --eval-episodes 10 --overwrite
    fi
    $PY -m experiments.keep "$run"
  fi
done
$PY -m experiments.summarize --seconds --thresholds 0.9 1.0 --paths \
  experiments/results/fetch_reach/{reach_fast,reach_default,sb3_tqc}
