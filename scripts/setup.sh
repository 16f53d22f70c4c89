#!/usr/bin/env bash
# Set up (or update) the project's virtual environment in .venv with one extra of pyproject.toml:
# `train` (what the main job needs), `notebooks`, `interop` (TorchRL, RLlib, SuperSuit,
# Stable-Baselines3), `ray`, `vmas` (the simulator benchmarks/vs_vmas.py compares with), or `test`
# (the default: everything the whole test suite needs).
# torch==2.13.0 (CPU) goes in first, so that the project's torch range installs nothing more.
set -euo pipefail
cd "$(dirname "$0")/.."
EXTRA=${1:-test}
EXTRAS="train notebooks interop ray vmas test"
case " $EXTRAS " in
    *" $EXTRA "*) ;;
    *) echo "scripts/setup.sh: unknown extra '$EXTRA'; valid extras: ${EXTRAS// /, }" >&2; exit 2 ;;
esac
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet "torch==2.13.0"
.venv/bin/python -m pip install --quiet -e ".[$EXTRA]"
