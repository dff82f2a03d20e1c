#!/usr/bin/env bash
# CI on clean clones, again and again: each pass clones this repository into an
# empty temporary folder (nothing beside it, as on a user's machine) and runs `CI=true bash
# .ci/run` there: the README's set-up and test command from scratch, skips counted as
# failures (issue 24). With HOG=1 both cores are kept busy by a CPU hog throughout.
#
#   bash scripts/clean_clone_ci.sh [RUNS]          # RUNS defaults to 10
#   HOG=1 bash scripts/clean_clone_ci.sh 3         # the same under a CPU hog
#   COMMIT=<ref> bash scripts/clean_clone_ci.sh 2  # another commit than HEAD
#
# Prints one line per pass (commit, rc, pytest's summary, seconds) and a summary; each
# pass's log stays in build/clean-clone-ci/. Exits 1 when any pass failed. DDS stays on
# loopback: .ci/run's suite sets ROS_AUTOMATIC_DISCOVERY_RANGE and its own domains.
set -uo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
RUNS="${1:-10}"
HOG="${HOG:-0}"
LOGS="$ROOT/build/clean-clone-ci"
mkdir -p "$LOGS"
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
failed=0
hogs=()
stop_hogs() {
  for pid in "${hogs[@]}"; do kill "$pid" 2>/dev/null; done
  hogs=()
}
trap stop_hogs EXIT
if [ "$HOG" != 0 ]; then
  for _ in $(seq 1 "$(nproc)"); do
    ( while :; do :; done ) &
    hogs+=("$!")
  done
fi
label=$([ "$HOG" != 0 ] && echo loaded || echo idle)
# every pass tests the commit HEAD was when the script started (COMMIT=<ref> picks
# another), whatever is committed meanwhile: N passes in a row are of one commit
commit=$(git -C "$ROOT" rev-parse --short "${COMMIT:-HEAD}")
for i in $(seq 1 "$RUNS"); do
  dir=$(mktemp -d)
  log="$LOGS/$label-$i-$commit.log"
  t0=$(date +%s)
  git clone -q "$ROOT" "$dir/sounding_ros" && \
    git -C "$dir/sounding_ros" checkout -q "$commit" && \
    (cd "$dir/sounding_ros" && CI=true timeout 5400 bash .ci/run) >"$log" 2>&1
  rc=$?
  summary=$(grep -E "^(=+ )?[0-9]+ (passed|failed)" "$log" | tail -1 | tr -d '=')
  printf '%-6s pass %2d  %s  rc %d  %-45s %5d s\n' "$label" "$i" "$commit" "$rc" \
    "${summary:-no summary}" $(( $(date +%s) - t0 ))
  if [ "$rc" -ne 0 ]; then
    failed=$(( failed + 1 ))
    grep -E "^FAILED|^ERROR" "$log" | head
  fi
  rm -rf "$dir"
done
echo "clean-clone CI ($label): $(( RUNS - failed )) of $RUNS passes green; logs in $LOGS"
[ "$failed" -eq 0 ]
