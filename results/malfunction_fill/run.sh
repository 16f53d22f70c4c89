#!/usr/bin/env bash
# Sensitivity of the sensor-malfunction result to what the blind beams read.
# The reference report (results/reproduce/) uses the paper's 0.1 m; here the same two committed
# policies, the same scene and seeds (20 robots, seeds 10000-10049, deterministic actions) with
# the blind beams at 0.4 m (0.1 of the 4 m range: the paper's "0.1" read as a normalised scan),
# 1 m and 4 m (the max range: "nothing there"), then the uncertainty-aware policy's other two
# modes at every fill (0.1 m included: the report ran the sweep in the balanced mode only).
# Run from the repository root: bash results/malfunction_fill/run.sh
set -euo pipefail
cd "$(dirname "$0")/../.."
out=results/malfunction_fill/evals

# cell NAME FILL FOV [EVALUATE OPTIONS...]: one evaluation into $out/NAME-fov<FOV>-fill<FILL>
cell() {
  local name=$1 fill=$2 fov=$3
  shift 3
  .venv/bin/uncertain-crowd evaluate "$@" --scenario sensor_malfunction --repeats 50 \
      --seed 10000 --effective-fov-deg "$fov" --malfunction-fill-m "$fill" --workers 2 \
      --no-save-poses --no-progress --out "$out/$name-fov$fov-fill$fill" > /dev/null
  echo "$name fov $fov fill $fill done"
}

for fov in 150 120 90 60; do
  for fill in 0.4 1 4; do
    for policy in baseline uncertainty; do
      cell "$policy" "$fill" "$fov" --policy "results/sac/$policy"
    done
  done
  for fill in 0.1 0.4 1 4; do
    for mode in over_confident over_conservative; do
      cell "uncertainty-$mode" "$fill" "$fov" --policy results/sac/uncertainty --mode "$mode"
    done
  done
done
find "$out" -name outcome_rates.png -delete
.venv/bin/python results/malfunction_fill/plot.py
