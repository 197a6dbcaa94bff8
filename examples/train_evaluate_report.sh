#!/usr/bin/env bash
# Train, evaluate and report a tiny SimXR run and a baseline (UnrealEgo) through the command line.
#
#     bash examples/train_evaluate_report.sh DATASET [RUNS]        # TINY=1 for a run of seconds
#
# DATASET is a rendered dataset (simxr-data render --out DATASET). Each command is a thin shell
# over the library calls of examples/train_evaluate_report.py; kill any `train` and run it again
# to resume. A few epochs teach little: the numbers show the chain works, not what SimXR reaches.
set -euo pipefail
DATASET=${1:?usage: bash examples/train_evaluate_report.sh DATASET [RUNS]}
RUNS=${2:-runs}
if [[ "${TINY:-0}" == 1 ]]; then
    SIMXR_LOOP=(--epochs 1 --envs 2 --horizon 8 --mini-epochs 2 --minibatch 16 --eval-every 0)
    UNREALEGO_LOOP=(--heatmap-epochs 1 --pose-epochs 1 --batch 8 --frame-stride 4)
    SPLIT=all QUIET=--quiet VIDEO=--no-video
else
    SIMXR_LOOP=(--epochs 6 --envs 4 --horizon 30 --mini-epochs 4 --minibatch 64 --replay 5000 --eval-every 0)
    UNREALEGO_LOOP=(--frame-stride 5)
    SPLIT=test QUIET= VIDEO=--video
fi

# SimXR: the student, a small CPU CNN per view (--backbone resnet18 is the paper's), distilled
# from the tracking teacher by DAgger; workers 0 simulates in the command's own process.
simxr-bench train simxr --dataset "$DATASET" --out "$RUNS/simxr" --backbone small --workers 0 "${SIMXR_LOOP[@]}" $QUIET
simxr-bench eval simxr --checkpoint "$RUNS/simxr" --dataset "$DATASET" --split $SPLIT --workers 0 \
    --out "$RUNS/simxr/test.json" $QUIET

# UnrealEgo: per-view heatmaps lifted to 3-D joints in the headset frame; no simulation.
simxr-bench train unrealego --dataset "$DATASET" --out "$RUNS/unrealego" --backbone small "${UNREALEGO_LOOP[@]}" $QUIET
simxr-bench eval unrealego --checkpoint "$RUNS/unrealego" --dataset "$DATASET" --split $SPLIT \
    --out "$RUNS/unrealego/test.json" $QUIET

# The report from the saved evaluations: report.md, report.html, one CSV per table, plots.
simxr-bench report "$RUNS/simxr" "$RUNS/unrealego" --out "$RUNS/report" $VIDEO
