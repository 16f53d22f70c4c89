#!/usr/bin/env bash
# Set up, then run the whole test suite (two workers). Extra arguments go to pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
export MPLBACKEND=Agg SDL_VIDEODRIVER=dummy
.venv/bin/python -m pytest -n 2 --durations=15 "$@"
