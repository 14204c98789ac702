#!/usr/bin/env bash
# README command 1: set everything up, then run the default scene headless, leaving its
# outputs under out/ and printing its statistics.
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
mkdir -p out
export NUMBA_THREADING_LAYER=${NUMBA_THREADING_LAYER:-workqueue}
.venv/bin/flame-sim run --scene candle "$@"
