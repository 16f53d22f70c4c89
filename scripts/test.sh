#!/usr/bin/env bash
# Set up, lint with ruff, then run the whole test suite (two workers). Extra arguments go to
# pytest.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh test
.venv/bin/ruff check .  # lint first (rules in pyproject.toml's [tool.ruff])
.venv/bin/mypy  # types of uncertain_crowd, policies and trainers (pyproject.toml's [tool.mypy])
export MPLBACKEND=Agg SDL_VIDEODRIVER=dummy
.venv/bin/python -m pytest -n 2 --durations=15 "$@"
