# Sourced by the grid scripts: `start_keeper DIR...` keeps the finished runs below each DIR
# into experiments/results/ every KEEP_EVERY minutes (default 30) in the background, until the
# script exits. Needs $PY.
start_keeper() {
  local dirs=("$@")
  (
    while sleep $((60 * ${KEEP_EVERY:-30})); do
      for dir in "${dirs[@]}"; do
        [ -d "$dir" ] && $PY -m experiments.keep "$dir" || true
      done
    done
  ) &
  keeper=$!
  trap 'pkill -P $keeper 2>/dev/null; kill $keeper 2>/dev/null' EXIT  # its sleep too
}
