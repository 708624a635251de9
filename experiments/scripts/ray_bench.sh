#!/usr/bin/env bash
# Issue "run the studies on Ray", benchmark: a grid of 8 short fetch_reach runs (vanilla HER,
# seeds 0-7, 5 epochs of the published schedule) run sequentially with 2 threads per run,
# then on a local Ray instance with 2 workers x 1 thread (--cpus-per-run 1). Writes the two
# wall-clock times to experiments/results/ray_bench/timing.json and keeps the runs' metrics.
set -euo pipefail
cd "$(dirname "$0")/../.."
PY=${PY:-.venv/bin/python}
out=experiments/results/ray_bench
mkdir -p "$out"
common=(--task fetch_reach --variants vanilla --seeds 0 1 2 3 4 5 6 7 --epochs 5 --num-envs 2
  --batch-size 256 --eval-episodes 10 --stop-at-success None)
rm -rf runs/ray_bench
start=$(date +%s.%N)
$PY -m experiments.cvae_study "${common[@]}" --run-root runs/ray_bench/sequential
middle=$(date +%s.%N)
$PY -m experiments.cvae_study "${common[@]}" --run-root runs/ray_bench/ray --ray --cpus-per-run 1
end=$(date +%s.%N)
$PY - "$start" "$middle" "$end" > "$out/timing.json" <<'PYEOF'
import json, sys
start, middle, end = map(float, sys.argv[1:])
print(json.dumps({"runs": 8, "sequential_seconds": round(middle - start, 1),
                  "ray_2x1_seconds": round(end - middle, 1),
                  "speedup": round((middle - start) / (end - middle), 2)}, indent=2))
PYEOF
cat "$out/timing.json"
$PY -m experiments.keep runs/ray_bench --run-root runs/ray_bench --results "$out"
