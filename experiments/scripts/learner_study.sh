#!/usr/bin/env bash
# Issue "SAC + HER", benchmark on fetch_reach: DDPG + HER against SAC + HER on the published
# fetch_reach schedule (10 cycles of 2 episodes per epoch, 10 evaluation episodes, 10 epochs =
# 10k steps), and Stable-Baselines3 SAC + HER with the rl-zoo FetchReach settings on our
# GymGoalEnv (evaluated every 1000 steps on 10 episodes), 3 seeds, the three interleaved seed by
# seed in one session. SB3 runs where $SB3_PY has stable-baselines3 (skipped otherwise).
# Resumable: rerun the same command. Kept results go to experiments/results/.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
SB3_PY=${SB3_PY:-}
for seed in ${SEEDS:-0 1 2}; do
  for learner in ddpg sac; do
    run=runs/fetch_reach/learner_${learner}/seed_${seed}
    if [ ! -f "$run/success_rate.png" ]; then
      resume=$([ -f "$run/checkpoints/latest.npz" ] && echo "--resume" || echo "")
      $PY -m experiments.train --task fetch_reach --learner "$learner" --seed "$seed" \
        --experiment "learner_${learner}" --epochs 10 --no-video $resume
    fi
    $PY -m experiments.keep "$run"
  done
  if [ -n "$SB3_PY" ]; then
    run=runs/fetch_reach/sb3_sac/seed_${seed}
    if [ "$(wc -l < "$run/metrics.jsonl" 2>/dev/null || echo 0)" -lt 10 ]; then
      $SB3_PY -m experiments.baselines.sb3_her --algorithm sac --task fetch_reach --seed "$seed" \
        --steps 10000 --eval-every 1000 --eval-episodes 10 --overwrite
    fi
    $PY -m experiments.keep "$run"
  fi
done
