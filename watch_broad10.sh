#!/bin/bash
# Every 2 minutes: start whatever unfinished folders of the ten-seed broad study can run (three
# jobs at most, resume_broad10.sh). Start it with nohup; it dies with the machine.
cd /work/study10broad
while true; do
  n=$(pgrep -fc "trainers.cli study --out study_live/broad10_")
  [ "$n" -lt 3 ] && ./resume_broad10.sh >> study_live/watch.log 2>&1
  sleep 120
done
