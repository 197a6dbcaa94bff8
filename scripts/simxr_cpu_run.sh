#!/usr/bin/env bash
# The measured CPU run of docs/methods.md ("Measured here"), end to end, into DIR (default runs/):
#   bash scripts/simxr_cpu_run.sh [DIR]
# About 2 hours on a 2-core machine: the two students train side by side, one core each.
set -euo pipefail
D=${1:-runs}
mkdir -p "$D"
simxr-data render --rig quest2 --out "$D/q40" --sequences 40 --frames-per-sequence 150 --workers 2 --quiet
simxr-bench eval imitator --dataset "$D/q40" --split train --residual 0.3 --workers 2 --quiet --out "$D/teacher_train.json"
COMMON=(--dataset "$D/q40" --teacher-residual 0.3 --envs 8 --horizon 150 --mini-epochs 12 --minibatch 128
        --replay 30000 --epochs 100000 --eval-every 4 --workers 1 --threads 1 --max-minutes 50 --quiet)
simxr-bench train simxr --out "$D/simxr_small" --backbone small "${COMMON[@]}" &
simxr-bench train simxr --out "$D/simxr_novis" --no-vision "${COMMON[@]}" &
wait
for run in simxr_small simxr_novis; do
  for split in train test; do
    simxr-bench eval simxr --checkpoint "$D/$run" --dataset "$D/q40" --split "$split" --envs 16 --workers 2 --quiet \
      --out "$D/$run/$split.json"
  done
done
simxr-bench report "$D/simxr_small/test.json" "$D/simxr_novis/test.json" "$D/teacher_train.json" --out "$D/report"
