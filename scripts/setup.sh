#!/usr/bin/env bash
# Set up (or update) the project's virtual environment in .venv with one extra: `train` (what the
# main job needs) or `test` (the default: everything, with interop: TorchRL, RLlib, SuperSuit,
# Stable-Baselines3, for tests/test_interop_*.py and examples/).
# torch==2.13.0 (CPU) goes in first, so that the project's torch range installs nothing more.
set -euo pipefail
cd "$(dirname "$0")/.."
EXTRA=${1:-test}
case "$EXTRA" in
    train|test) ;;
    *) echo "scripts/setup.sh: unknown extra '$EXTRA'; valid extras: train, test" >&2; exit 2 ;;
esac
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet "torch==2.13.0"
.venv/bin/python -m pip install --quiet -e ".[$EXTRA]"
