#!/usr/bin/env bash
# The main job: set up, then run the default rollout (20 robots in the sensor-malfunction scene)
# and write an animation and an outcome table to runs/. Extra arguments go to `rollout`.
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh
.venv/bin/uncertain-crowd rollout "$@"
