#!/bin/bash
# The ten-seed study's runs continued from 100 to 150 episodes (every variant, equal budget):
# each run is forked from /work/study10/runs/study10 (its checkpoint and replay buffer
# hard-linked; that folder is left as it was) and resumed bit for bit; then every cell anew.
# Rerun this script to resume (finished runs and cells are kept).
cd /work/study10ext
export PYTHONPATH=/work/study10ext
# nice alone does not yield to other sessions (the kernel groups CPU time by session: autogroup)
echo 19 > /proc/self/autogroup 2>/dev/null || true
exec nice -n 19 /work/main/.venv/bin/python -m trainers.cli study --out runs/study10_150 \
  --warm-start /work/study10/runs/study10 \
  --variants baseline baseline_aug uncertainty_fault_aug --seeds 0 1 2 3 4 5 6 7 8 9 \
  --episodes 150 --extra-train eval_episodes 5 --fovs-deg 90 60 --repeats 20 \
  --sweep-repeats 10 --behaviours --no-probe --generalisation-repeats 10 --workers 2
