#!/usr/bin/env bash
# The ten-seed study's cells for one longer-trained actor: `full` (20 repeats), five malfunctions
# at FOV 90 and the four generalisation scenes healthy (10 repeats each), exactly as the study
# evaluates them (deterministic actions, one repeat at a time). Run it from a checkout of the
# study's code (commit 4903aa9: the fault detector these actors trained with), e.g.
#   git worktree add ../study10 4903aa9 && cd ../study10
#   bash <this repository>/results/study/longer_training/evaluate.sh POLICY_FILE OUT_FOLDER
# with the project's virtual environment active (its python first on PATH).
set -euo pipefail
policy=$1 out=$2
ev() { name=$1; shift
  [ -f "$out/$name/summary.json" ] && return 0
  OMP_NUM_THREADS=1 python -m trainers.cli evaluate --policy "$policy" --torch-threads 1 \
    --no-progress --out "$out/$name" "$@" | grep -E "^  success"; }
ev full --scenario sensor_malfunction --n-robots 20 --repeats 20 --seed 0
for m in "fill0.1 fill 0.1" "fill4 fill 4.0" "noise noise" "dropout dropout" "stuck stuck"; do
  set -- $m
  fill=(); [ $# -eq 3 ] && fill=(--malfunction-fill-m "$3")
  ev "$1-fov90" --scenario sensor_malfunction --n-robots 20 --repeats 10 --seed 0 \
    --effective-fov-deg 90 --malfunction "$2" "${fill[@]}"
done
for g in pillar_room office cluttered_corridor; do
  ev "gen-$g" --scenario "$g" --repeats 10 --seed 900000
done
ev gen-crowd --scenario random --n-robots 24 --env-options world_size 7.0 --repeats 10 --seed 900000
