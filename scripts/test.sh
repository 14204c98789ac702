#!/usr/bin/env bash
# README command 2: the whole test suite (needs ./scripts/setup.sh first).
set -euo pipefail
cd "$(dirname "$0")/.."
export NUMBA_THREADING_LAYER=${NUMBA_THREADING_LAYER:-workqueue}
export AMENT_PREFIX_PATH=${AMENT_PREFIX_PATH:-$PWD/.venv}
export ROS_AUTOMATIC_DISCOVERY_RANGE=LOCALHOST
exec .venv/bin/python -m pytest -q "$@"
