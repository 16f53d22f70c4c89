#!/bin/bash
# Pilot: the fault-aware variant and the baseline with a time cost of 0.01 per step, on the
# ten-seed study's worst fault-aware seeds (1, then 0), with the study's code, budget and cells.
# fp32 like the ten-seed study's runs (the machine's auto would pick bf16 here).
# Rerun to resume (WORKERS=2 for two jobs at once; the default is one). The folder is outside .gitignore so that it outlives a lost session.
cd /work/study10ext
export PYTHONPATH=/work/study10ext
echo 19 > /proc/self/autogroup 2>/dev/null || true
exec nice -n 19 /work/main/.venv/bin/python -m trainers.cli study --out pilot_live/pilot_timecost \
  --variants uncertainty_fault_aug_timecost baseline_timecost --seeds 1 0 \
  --episodes 100 --extra-train eval_episodes 5 precision fp32 --fovs-deg 90 60 --repeats 20 \
  --sweep-repeats 10 --behaviours --no-probe --generalisation-repeats 10 --workers "${WORKERS:-1}"
