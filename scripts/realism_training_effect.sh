#!/usr/bin/env bash
# Issue 33, item 3: does the calibrated Aria sensor model change what a SimXR student does on real
# frames? Two aria renders that differ only in --sensor-model (same seed: same motions, bodies,
# outfits, lights, rooms), one small-scale SimXR student on each (the small scale's distillation
# settings, docs/results/bench_small), both evaluated on the ADT sample's real shards.
# A handful of real frames shows a direction, not a significant difference.
#
# Both students train the same number of epochs (the same samples); each is also evaluated on the
# other's test split.
#
# usage: bash scripts/realism_training_effect.sh ADT_SEQUENCE_FOLDER OUT [SEQUENCES FRAMES EPOCHS]
set -euo pipefail
adt=${1:?ADT sequence folder (holding video.vrs)}
out=${2:?output folder}
sequences=${3:-24}
frames=${4:-150}
epochs=${5:-9}
mkdir -p "$out"
simxr-data adt-shards "$adt" --rig aria --out "$out/adt" --workers 1
distill=(--backbone small --teacher-residual 0.3 --envs 8 --horizon 150 --mini-epochs 12 --minibatch 128
  --replay 30000 --eval-every 4 --teacher-mix 0.9 --teacher-mix-epochs 12 --epochs "$epochs" --workers 2 --quiet)
for model in generic aria-slam; do
  simxr-data render --rig aria --sequences "$sequences" --frames-per-sequence "$frames" --workers 2 --quiet \
    --sensor-model "$model" --out "$out/render_$model"
  simxr-data realism "$out/render_$model" --real "$adt/video.vrs" --out "$out/realism_$model" > "$out/realism_$model.txt"
  simxr-bench train simxr --dataset "$out/render_$model" --out "$out/run_$model" "${distill[@]}"
  simxr-bench eval simxr --checkpoint "$out/run_$model" --dataset "$out/render_$model" --split test \
    --out "$out/run_$model/test.json" --quiet
  simxr-bench eval simxr --checkpoint "$out/run_$model" --dataset "$out/adt" --split all \
    --out "$out/run_$model/adt.json" --quiet
done
simxr-bench eval simxr --checkpoint "$out/run_generic" --dataset "$out/render_aria-slam" --split test \
  --out "$out/run_generic/test_on_aria_slam.json" --quiet
simxr-bench eval simxr --checkpoint "$out/run_aria-slam" --dataset "$out/render_generic" --split test \
  --out "$out/run_aria-slam/test_on_generic.json" --quiet
echo "done: $out/run_generic/adt.json and $out/run_aria-slam/adt.json"
