#!/usr/bin/env bash
# Sensitivity of the sensor-malfunction result to what the blind beams read.
# The reference report (results/reproduce/) uses the paper's 0.1 m; here the same two committed
# policies, the same scene and seeds (20 robots, seeds 10000-10049, deterministic actions) with the blind beams at
# 0.4 m (0.1 of the 4 m range: the paper's "0.1" read as a normalised scan), 1 m and 4 m (the
# max range: "nothing there"). Run from the repository root: bash results/malfunction_fill/run.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
out=results/malfunction_fill/evals
for policy in baseline uncertainty; do
  for fov in 150 120 90 60; do
    for fill in 0.4 1 4; do
      .venv/bin/uncertain-crowd evaluate --policy "results/sac/$policy" \
          --scenario sensor_malfunction --repeats 50 --seed 10000 --effective-fov-deg "$fov" \
          --malfunction-fill-m "$fill" --workers 2 --no-save-poses --no-progress \
          --out "$out/$policy-fov$fov-fill$fill" > /dev/null
      echo "$policy fov $fov fill $fill done"
    done
  done
done
# the uncertainty-aware policy's other two modes, every FOV and fill (0.1 m included: the report
# ran the sweep in the balanced mode only)
for mode in over_confident over_conservative; do
  for fov in 150 120 90 60; do
    for fill in 0.1 0.4 1 4; do
      .venv/bin/uncertain-crowd evaluate --policy results/sac/uncertainty --mode "$mode" \
          --scenario sensor_malfunction --repeats 50 --seed 10000 --effective-fov-deg "$fov" \
          --malfunction-fill-m "$fill" --workers 2 --no-save-poses --no-progress \
          --out "$out/uncertainty-$mode-fov$fov-fill$fill" > /dev/null
      echo "uncertainty $mode fov $fov fill $fill done"
    done
  done
done
find "$out" -name outcome_rates.png -delete
.venv/bin/python results/malfunction_fill/plot.py
