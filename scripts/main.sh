#!/usr/bin/env bash
# The main job: set up, train a small uncertainty-unaware SAC policy with the quick preset
# (40 episodes of multi_scenario, batch 128, about 5-7 minutes on 2 cores), evaluate its best
# checkpoint (best_policy.pt: the in-training evaluation's best, on held-out multi_scenario
# episodes) in the sensor-malfunction scene (20 robots, 10 seeded repeats, rates with 95% Wilson
# intervals and a figure), and record an animation of it. Everything goes to
# runs/main-<date-time>/.
# Extra arguments go to `uncertain-crowd train` (e.g. `--policy uncertainty --predictor
# results/predictor/predictor.pt` for the uncertainty-aware policy).
set -euo pipefail
cd "$(dirname "$0")/.."
bash scripts/setup.sh train
run="main-$(date +%Y%m%d-%H%M%S)"
.venv/bin/uncertain-crowd train --policy baseline --preset quick --run-name "$run" "$@"
policy="runs/$run/best_policy.pt"  # written by the in-training evaluations
[ -f "$policy" ] || policy="runs/$run/policy.pt"  # none with --eval-episodes 0: the last actor
.venv/bin/uncertain-crowd evaluate --policy "$policy" --scenario sensor_malfunction \
    --repeats 10 --out "runs/$run/eval_sensor_malfunction"
.venv/bin/uncertain-crowd rollout --policy "$policy" --scenario sensor_malfunction \
    --episodes 1 --out "runs/$run"
echo
echo "Training curves: tensorboard --logdir runs/$run/tb"
echo "Evaluation:      runs/$run/eval_sensor_malfunction/ (summary.json, outcome_rates.png)"
