#!/bin/bash
# Usage (from anywhere): bash results/study/broad/collect.sh [STUDY_LIVE], STUDY_LIVE the
# worktree's study folders (default ../study10broad/study_live beside this checkout).
# Copy every finished run (policy.pt and all 33 cells) of the broad-set study folders
# (the pilot: broad_base, broad_ufa, seeds 8 and 9; the ten-seed study: broad10_base, broad10_ufa,
# seeds 0-7; broad10_aug and broad10_aug2, seeds 0-4 and 5-9) into results/study/broad/, then
# rewrite its report over the seeds that every variant has finished. Prints what it did. Rerun
# as runs finish.
set -euo pipefail
cd "$(dirname "$0")/../../.."
M=$PWD; D=$M/results/study/broad; L=$(realpath "${1:-../study10broad/study_live}")
mkdir -p $D/cells
for f in broad_base broad_ufa broad10_base broad10_ufa broad10_aug broad10_aug2; do
  [ -d $L/$f ] || continue
  for run in $L/$f/*-seed*; do
    [ -d "$run" ] || continue
    r=$(basename $run)
    n=$( (find $L/$f/cells/$r -name summary.json 2>/dev/null || true) | wc -l)
    if [ "$n" != 33 ] || [ ! -f $run/policy.pt ]; then
      echo "$f/$r not finished ($n cells)"; continue
    fi
    if [ -f $D/$r/policy.pt ] && cmp -s $run/policy.pt $D/$r/policy.pt; then continue; fi
    rm -rf $D/$r $D/cells/$r; mkdir -p $D/$r
    cp -r $run/{config.json,metrics.csv,eval.csv,tb,policy.pt,best_policy.pt} $D/$r/
    cp -r $L/$f/cells/$r $D/cells/$r
    echo "$f/$r copied"
  done
  [ -f $L/$f/invocations.csv ] && cp $L/$f/invocations.csv $D/invocations_$f.csv
done
# seeds finished by every variant present; while fewer than five (the report's verdicts need
# five), the report leaves out the variant with the fewest finished runs (e.g. a variant whose
# first runs are other seeds)
shared() { S=""; for s in 0 1 2 3 4 5 6 7 8 9; do
  ok=1; for v in $V; do [ -d $D/$v-seed$s ] || ok=0; done; if [ $ok = 1 ]; then S="$S $s"; fi
  done; }
V=$(ls -d $D/*-seed* | xargs -n1 basename | sed 's/-seed[0-9]*$//' | sort -u)
shared
while [ "$(echo $S | wc -w)" -lt 5 ] && [ "$(echo $V | wc -w)" -gt 1 ]; do
  fewest=$(for v in $V; do echo "$(ls -d $D/$v-seed* | wc -l) $v"; done | sort -n | head -1 \
    | cut -d' ' -f2)
  echo "fewer than five seeds shared by every variant ($S ): the report leaves out $fewest"
  V=$(echo $V | tr ' ' '\n' | grep -vx "$fewest"); shared
done
echo "variants: $(echo $V) seeds:$S"
cd $M && OMP_NUM_THREADS=1 .venv/bin/python -m trainers.cli study --out results/study/broad \
  --variants $V --seeds $S \
  --episodes 100 --extra-train eval_episodes 5 --fovs-deg 90 60 --repeats 20 --sweep-repeats 10 \
  --behaviours --no-probe --generalisation-repeats 10 --report-only | tail -1
# the in-training curves of both studies (results/study/training_curves.{md,png})
.venv/bin/python results/study/training_curves.py results/study/ten_seeds results/study/broad \
  --out results/study/training_curves > /dev/null
