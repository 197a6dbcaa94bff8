#!/usr/bin/env bash
# The measured CPU runs of docs/methods.md ("Measured here"), end to end, into DIR (default runs/):
#   bash scripts/simxr_cpu_run.sh [DIR]
# About 3 hours on a 2-core machine: run A trains the small-CNN and the headset-only students side by side
# (one core each, 50 minutes), run B the small-CNN student alone (56 epochs, at most 55 minutes), then the
# baselines.
set -euo pipefail
D=${1:-runs}
mkdir -p "$D"
simxr-data render --rig quest2 --out "$D/q40" --sequences 40 --frames-per-sequence 150 --workers 2 --quiet
for split in train test; do
  simxr-bench eval imitator --dataset "$D/q40" --split "$split" --residual 0.3 --workers 2 --quiet \
    --out "$D/teacher_$split.json"
done
COMMON=(--dataset "$D/q40" --teacher-residual 0.3 --envs 8 --horizon 150 --mini-epochs 12 --minibatch 128
        --replay 30000 --eval-every 4 --teacher-mix 0.9 --teacher-mix-epochs 24 --workers 1 --quiet)
A=(--epochs 100000 --threads 1 --max-minutes 50)
simxr-bench train simxr --out "$D/simxr_small" --backbone small "${COMMON[@]}" "${A[@]}" &
simxr-bench train simxr --out "$D/simxr_novis" --no-vision "${COMMON[@]}" "${A[@]}" &
wait
simxr-bench train simxr --out "$D/simxr_small2" --backbone small "${COMMON[@]}" --epochs 56 --threads 2 --max-minutes 55
# The baselines side by side (about 20 minutes): KinPoly-v (small CNN, its predicted pose tracked by the teacher)
# and UnrealEgo (small CNN, every 5th training frame, 8 + 8 epochs).
simxr-bench train kinpoly-v --out "$D/kinpoly_v" --backbone small "${COMMON[@]}" --teacher-mix-epochs 10 \
  --epochs 100000 --threads 1 --max-minutes 20 &
simxr-bench train unrealego --dataset "$D/q40" --out "$D/unrealego" --backbone small --frame-stride 5 \
  --heatmap-epochs 8 --pose-epochs 8 --quiet &
wait
simxr-bench eval unrealego --checkpoint "$D/unrealego" --dataset "$D/q40" --split test --quiet --out "$D/unrealego/test.json"
for run in simxr_small simxr_novis simxr_small2 kinpoly_v; do
  method=simxr; [ "$run" = kinpoly_v ] && method=kinpoly-v
  for split in train test; do
    simxr-bench eval "$method" --checkpoint "$D/$run" --dataset "$D/q40" --split "$split" --envs 16 --workers 2 --quiet \
      --out "$D/$run/$split.json"
  done
done
simxr-bench report "$D/simxr_small2/test.json" "$D/simxr_small/test.json" "$D/simxr_novis/test.json" \
  "$D/kinpoly_v/test.json" "$D/unrealego/test.json" "$D/teacher_test.json" --out "$D/report"
