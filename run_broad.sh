#!/bin/bash
# Pilot: the baseline and the fault-aware variant trained on multi_scenario's "broad" training
# set, seeds 8 and 9, fp32, the ten-seed study's code (4903aa9 + the set) and command; the paired
# controls are results/study/precision's fp32 runs of these seeds (same CPU kind, code, precision).
# Two folders at once, one job each, outside .gitignore. Rerun to resume.
cd /work/study10broad
export PYTHONPATH=/work/study10broad
echo 19 > /proc/self/autogroup 2>/dev/null || true
COMMON="--episodes 100 --extra-train eval_episodes 5 precision fp32 --fovs-deg 90 60 \
  --repeats 20 --sweep-repeats 10 --behaviours --no-probe --generalisation-repeats 10 --workers 1"
mkdir -p study_live
nice -n 19 /work/main/.venv/bin/python -m trainers.cli study --out study_live/broad_ufa \
  --variants uncertainty_fault_aug_broad --seeds 8 9 $COMMON > study_live/broad_ufa_log_$(date +%H%M).txt 2>&1 &
nice -n 19 /work/main/.venv/bin/python -m trainers.cli study --out study_live/broad_base \
  --variants baseline_broad --seeds 8 9 $COMMON > study_live/broad_base_log_$(date +%H%M).txt 2>&1 &
wait
