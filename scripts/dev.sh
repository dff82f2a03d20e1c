#!/usr/bin/env bash
# The two commands of the README:
#   bash scripts/dev.sh run   [args...]  set up if needed, then run the main job
#   bash scripts/dev.sh test  [pytest args...]  set up if needed, lint (ruff, mypy), then
#                                               run the test suite
set -euo pipefail
ROOT="$(cd "$(dirname "${BASH_SOURCE[0]}")/.." && pwd)"
cd "$ROOT"

cmd="${1:-run}"
if [ "$cmd" = test ]; then
  python3 scripts/bootstrap.py --test
else
  python3 scripts/bootstrap.py
fi

# DDS stays on this machine (the mission's --range-peers adds unicast peers on purpose,
# see README "Range network"); each run gets its own domain unless the caller chose one.
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
unset ROS_STATIC_PEERS
export ROS_DOMAIN_ID="${ROS_DOMAIN_ID:-$(( ($$ % 100) + 1 ))}"
export PYTHONUNBUFFERED=1

[ $# -gt 0 ] && shift
case "$cmd" in
  run)
    exec .venv/bin/sounding mission "$@"
    ;;
  test)
    # the lint step (settings in pyproject.toml; the tools from requirements-dev.txt):
    # both must pass, or the test command fails with what they found
    echo "[lint] ruff check . (pyproject.toml)"
    if ! .venv/bin/ruff check .; then
      echo "dev.sh: ruff check . failed (above); the tests did not run" >&2
      exit 1
    fi
    echo "[lint] mypy: the library layers (pyproject.toml)"
    if ! .venv/bin/mypy; then
      echo "dev.sh: mypy failed (above); the tests did not run" >&2
      exit 1
    fi
    set +e
    # every core, at most four (SOUNDING_TEST_WORKERS=0 runs it in one process); a
    # worker takes whole files (test/conftest.py says why)
    .venv/bin/python -m pytest -n "${SOUNDING_TEST_WORKERS:-auto}" --maxprocesses 4 \
      --dist loadgroup test "$@"
    rc=$?
    set -e
    if [ "$rc" -eq 5 ]; then
      echo "dev.sh: pytest collected no tests; that is a failure" >&2
      exit 1
    fi
    exit "$rc"
    ;;
  *)
    echo "usage: bash scripts/dev.sh {run|test} [args...]" >&2
    exit 2
    ;;
esac
