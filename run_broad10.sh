#!/bin/bash
# The broad-set study over ten training seeds: baseline_broad and uncertainty_fault_aug_broad,
# seeds 0-7 here (8 and 9: the pilot, run_broad.sh, same command), fp32, the ten-seed study's
# code (4903aa9 + the broad set) and command. One folder per variant, one job each, outside
# .gitignore; $1 = base, ufa, aug or aug2 (baseline_aug_broad, seeds 0-4 and 5-9: two folders,
# so that two jobs can share its runs). Rerun to resume.
cd /work/study10broad
export PYTHONPATH=/work/study10broad
echo 19 > /proc/self/autogroup 2>/dev/null || true
COMMON="--episodes 100 --extra-train eval_episodes 5 precision fp32 --fovs-deg 90 60 \
  --repeats 20 --sweep-repeats 10 --behaviours --no-probe --generalisation-repeats 10 --workers 1"
case "$1" in
  base) V=baseline_broad ;;
  ufa) V=uncertainty_fault_aug_broad ;;
  aug|aug2) V=baseline_aug_broad ;;
  *) echo "usage: $0 base|ufa|aug|aug2"; exit 2 ;;
esac
SEEDS="0 1 2 3 4 5 6 7"  # 8 and 9: the pilot
[ "$1" = aug ] && SEEDS="0 1 2 3 4"; [ "$1" = aug2 ] && SEEDS="5 6 7 8 9"  # no pilot of it
mkdir -p study_live
exec nice -n 19 /work/main/.venv/bin/python -m trainers.cli study --out study_live/broad10_$1 \
  --variants $V --seeds $SEEDS $COMMON > study_live/broad10_$1_log_$(date +%H%M).txt 2>&1
