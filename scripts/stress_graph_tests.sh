#!/usr/bin/env bash
# Run the graph, fault and recorder tests again and again, then again with both cores
# kept busy by a CPU hog, and count the failures: a test that passes only at one
# machine's speed shows up here (issue 24). Needs the set-up (bash scripts/dev.sh test
# once); DDS stays on loopback, each pass in a domain of its own.
#
#   bash scripts/stress_graph_tests.sh [RUNS] [pytest args...]   # RUNS defaults to 10
#   HOG=0 bash scripts/stress_graph_tests.sh 3                    # skip the loaded half
#   IDLE=0 bash scripts/stress_graph_tests.sh 10                  # only the loaded half
#
# Prints one line per pass (rc, passed/failed counts, seconds), then a summary; the logs
# of every pass stay in build/stress/. Exits 1 when any pass failed.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
RUNS="${1:-10}"
[ $# -gt 0 ] && shift
HOG="${HOG:-1}"
IDLE="${IDLE:-1}"
TESTS=(test/test_graph.py test/test_graph_faults.py test/test_recorder_faults.py)
PY=.venv/bin/python
[ -x "$PY" ] || { echo "stress: no .venv; run bash scripts/dev.sh test once" >&2; exit 2; }
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST PYTHONUNBUFFERED=1
unset ROS_STATIC_PEERS
LOGS=build/stress
mkdir -p "$LOGS"
failed=0
hogs=()

stop_hogs() {
  for pid in "${hogs[@]}"; do kill "$pid" 2>/dev/null; done
  hogs=()
}
trap stop_hogs EXIT

one_pass() {   # label, index, pytest args...
  local label="$1" index="$2" log="$LOGS/$1-$2.log" t0 rc summary
  shift 2
  t0=$(date +%s)
  ROS_DOMAIN_ID=$(( 150 + index )) timeout 1800 "$PY" -m pytest -q -p no:cacheprovider \
    "${TESTS[@]}" "$@" >"$log" 2>&1
  rc=$?
  summary=$(grep -E "^(=+ )?[0-9]+ (passed|failed)" "$log" | tail -1 | tr -d '=')
  printf '%-6s pass %2d  rc %d  %-40s %4d s\n' "$label" "$index" "$rc" "${summary:-no summary}" \
    $(( $(date +%s) - t0 ))
  [ "$rc" -eq 0 ] || { failed=$(( failed + 1 )); grep -E "^FAILED|^ERROR" "$log" | head; }
}

if [ "$IDLE" != 0 ]; then
  for i in $(seq 1 "$RUNS"); do one_pass idle "$i" "$@"; done
fi
if [ "$HOG" != 0 ]; then
  # one busy loop per core, for as long as the loaded passes run
  for _ in $(seq 1 "$(nproc)"); do
    ( while :; do :; done ) &
    hogs+=("$!")
  done
  for i in $(seq 1 "$RUNS"); do one_pass loaded "$i" "$@"; done
  stop_hogs
fi
echo "stress: $failed failed pass(es) of $(( RUNS * ((HOG != 0) + (IDLE != 0)) )); logs in $LOGS/"
[ "$failed" -eq 0 ]
