#!/usr/bin/env bash
# README command 1: set everything up, then run the default scene (candle) headless, leaving
# its outputs under out/ (PNG render, Rerun .rrd, MCAP) and printing its statistics.
# Extra arguments go to `flame-sim run` (e.g. --duration 10 --json).
set -euo pipefail
cd "$(dirname "$0")/.."
./scripts/setup.sh
mkdir -p out
export NUMBA_THREADING_LAYER=${NUMBA_THREADING_LAYER:-workqueue}
.venv/bin/flame-sim run --scene candle --render out/candle.png --rerun out/candle.rrd \
  --mcap out/candle.mcap "$@"
