#!/usr/bin/env bash
# Creates .venv (Python 3.11) with the pinned dependencies and flame_sim installed editable.
set -euo pipefail
cd "$(dirname "$0")/.."
PYTHON=${PYTHON:-python3.11}
if [ ! -x .venv/bin/python ]; then
  "$PYTHON" -m venv .venv
fi
.venv/bin/pip install --quiet --disable-pip-version-check -r requirements.txt
.venv/bin/pip install --quiet --disable-pip-version-check --no-deps -e .
echo "flame_sim: .venv ready ($(.venv/bin/python --version))"
