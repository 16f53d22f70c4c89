#!/usr/bin/env bash
# Set up (or update) the project's virtual environment in .venv with one extra of pyproject.toml:
# `train` (what the main job needs), `notebooks` (train, the notebook kernel and JupyterLab),
# `light` (SuperSuit, for the light MARL clients: no torch, Ray or RLlib), `interop` (TorchRL,
# RLlib, SuperSuit, Stable-Baselines3), `ray`, `benchmarl`, `vmas` (the simulator
# benchmarks/vs_vmas.py compares with), `navground` (navground-learning, the peer env of
# benchmarks/vs_navground.py), or `test` (the default: everything the whole test suite needs).
# The valid extras are read from pyproject.toml's [project.optional-dependencies].
# torch==2.13.0 (CPU) goes in first, so that the project's torch range installs nothing more.
set -euo pipefail
cd "$(dirname "$0")/.."
EXTRA=${1:-test}
# the names of the tables' `name = [` lines in [project.optional-dependencies]
EXTRAS=$(awk '/^\[/ { section = ($0 == "[project.optional-dependencies]") }
              section && /^[A-Za-z0-9_-]+ *= *\[/ { sub(/ *=.*/, ""); printf "%s ", $0 }' \
             pyproject.toml)
EXTRAS=${EXTRAS% }
if [ -z "$EXTRAS" ]; then
    echo "scripts/setup.sh: no extras found in pyproject.toml's [project.optional-dependencies]" >&2
    exit 2
fi
KNOWN=0
for NAME in $EXTRAS; do
    if [ "$NAME" = "$EXTRA" ]; then KNOWN=1; fi
done
if [ "$KNOWN" = 0 ]; then
    echo "scripts/setup.sh: unknown extra '$EXTRA'; valid extras: ${EXTRAS// /, }" >&2
    exit 2
fi
PYTHON=${PYTHON:-python3}
if [ ! -x .venv/bin/python ]; then
    "$PYTHON" -m venv .venv
fi
.venv/bin/python -m pip install --quiet --upgrade pip
.venv/bin/python -m pip install --quiet "torch==2.13.0"
.venv/bin/python -m pip install --quiet -e ".[$EXTRA]"
