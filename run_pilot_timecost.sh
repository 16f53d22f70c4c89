#!/bin/bash
# Pilot: the fault-aware variant with a time cost of 0.01 per step, on the ten-seed study's worst
# seeds (1, then 0), with the study's code, budget and cells. Rerun to resume.
cd /work/study10ext
export PYTHONPATH=/work/study10ext
exec /work/main/.venv/bin/python -m trainers.cli study --out runs/pilot_timecost \
  --variants uncertainty_fault_aug_timecost --seeds 1 0 \
  --episodes 100 --extra-train eval_episodes 5 --fovs-deg 90 60 --repeats 20 \
  --sweep-repeats 10 --behaviours --no-probe --generalisation-repeats 10 --workers 1
