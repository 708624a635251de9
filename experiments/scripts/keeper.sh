# Sourced by the grid scripts: `start_keeper DIR` keeps the finished runs below DIR into
# experiments/results/ every KEEP_EVERY minutes (default 30) in the background, until the
# script exits. Needs $PY.
start_keeper() {
  local dir=$1
  (
    while sleep $((60 * ${KEEP_EVERY:-30})); do
      [ -d "$dir" ] && $PY -m experiments.keep "$dir" || true
    done
  ) &
  keeper=$!
  trap 'pkill -P $keeper 2>/dev/null; kill $keeper 2>/dev/null' EXIT  # its sleep too
}
