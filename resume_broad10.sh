#!/bin/bash
# Resume the ten-seed broad study after a lost session: start each study folder that is not
# running and not finished, three jobs at most on the two cores (so that a core does not idle
# while one folder ends: base, ufa and aug2 first; aug when base is finished).
# A folder is finished when its last seed's 33 cells exist.
cd /work/study10broad
done_folder() {  # $1 folder, $2 variant, $3 last seed
  [ "$(find study_live/$1/cells/$2-seed$3 -name summary.json 2>/dev/null | wc -l)" = 33 ]
}
running() { pgrep -f "study --out study_live/$1 " > /dev/null; }
jobs=0
for spec in base:baseline_broad:7 ufa:uncertainty_fault_aug_broad:7 aug2:baseline_aug_broad:9 \
    aug:baseline_aug_broad:4; do
  IFS=: read f v last <<< "$spec"
  if running broad10_$f; then echo "broad10_$f running"; jobs=$((jobs + 1)); continue; fi
  if done_folder broad10_$f $v $last; then echo "broad10_$f finished"; continue; fi
  if [ $jobs -ge 3 ]; then echo "broad10_$f waits (three jobs already)"; continue; fi
  nohup ./run_broad10.sh $f > /dev/null 2>&1 &
  echo "broad10_$f started"; jobs=$((jobs + 1))
done
