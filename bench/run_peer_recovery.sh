#!/usr/bin/env bash
# The recovery half of the RocketPy peer check: Calisto with its drogue and main, calm and
# in a wind, RocketPy (peer venv) then ours (bench/README.md). Not part of CI.
#   bash bench/run_peer_recovery.sh           # REPEAT=5 timed flights each by default
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"
OURS_PY="${OURS_PY:-$ROOT/.venv/bin/python}"
PEER_PY="${PEER_VENV:-$ROOT/build/peer-venv}/bin/python"
REPEAT="${REPEAT:-5}"
bash bench/setup_peer.sh
mkdir -p build/bench
"$PEER_PY" bench/make_calisto_yaml.py --check
"$PEER_PY" bench/peer_recovery_rocketpy.py --repeat "$REPEAT"
"$OURS_PY" bench/peer_recovery_compare.py --repeat "$REPEAT"
