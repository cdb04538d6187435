#!/usr/bin/env bash
# The test command: ruff, mypy, then pytest. pytest runs inside a private network namespace
# with only loopback (unshare --net, as root), so that DDS discovery and udp_multicast never
# leave this machine. Without that namespace the tests marked `dds` are not run.
set -euo pipefail
cd "$(dirname "$0")/.."
VENV=$PWD/.venv
export PATH="$VENV/bin:$PATH"
export MPLBACKEND=Agg
# Compiled models of the tests in a cache of their own, not the user's.
export ROCKER_BOGIE_CACHE="${ROCKER_BOGIE_CACHE:-$PWD/build/test-cache}"
echo "[test] ruff"
ruff check rocker_bogie_sim test scripts setup.py
echo "[test] mypy"
mypy
echo "[test] pytest"
if [ "$(id -u)" = 0 ] && unshare --net true 2>/dev/null; then
  exec scripts/netns.sh python -m pytest "$@"
else
  echo "[test] no loopback-only network namespace (needs root and unshare --net): skipping tests marked dds" >&2
  exec python -m pytest -m "not dds" "$@"
fi
