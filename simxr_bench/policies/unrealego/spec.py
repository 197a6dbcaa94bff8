"""UnrealEgo as a registered method (:mod:`simxr_bench.policies.registry`): a pose estimator
from the images alone, trained in two stages and evaluated per frame, without simulation
(so it builds no policy)."""

from __future__ import annotations

from dataclasses import dataclass

from ..options import option
from ..registry import MethodSpec, register
from .config import METHOD, UnrealEgoConfig
from .model import UnrealEgoNet


@dataclass(frozen=True)
class UnrealEgoTrainOptions:
    """``train unrealego``'s own options (the shared ones: :class:`~simxr_bench.train.run.RunOptions`)."""

    backbone: str = option("resnet18", kind="choice", choices=("resnet18", "small"))
    """resnet18: the paper's; small: a narrow CNN and a smaller autoencoder for CPU work, not the paper's."""
    norm: str = option("batch", kind="choice", choices=("batch", "group"))
    """Backbone normalisation (UnrealEgo's ResNet keeps BatchNorm)."""
    heatmap_joints: str = option("seen", kind="choice", choices=("seen", "no-head-neck"))
    """seen: a heatmap for every joint in frame somewhere in the training images; no-head-neck: all but Neck and
    Head (SimXR's rule).
    """
    sigma: float = option(1.0, kind="float", low=0.0, low_open=True)
    """Target Gaussians' standard deviation (heatmap pixels, a quarter of the image's resolution)."""
    heatmap_epochs: int = option(10, kind="int", low=0)
    """Stage 1 epochs (passes over the training frames)."""
    pose_epochs: int = option(10, kind="int", low=0)
    """Stage 2 epochs (stage 1 frozen)."""
    batch: int = option(16, kind="int", low=2)
    """Frames per Adam step."""
    lr: float = option(0.001, kind="float", low=0.0, low_open=True)
    """Adam learning rate of both stages."""
    no_lr_decay: bool = option(kind="flag")
    """Constant lr (default: linear decay over each stage's second half)."""
    frame_stride: int = option(1, kind="int", low=1)
    """Train on every k-th frame of each sequence."""
    checkpoint_every: int = option(500, kind="int", low=1)
    """Steps between checkpoints (also at every epoch's end)."""
    patience: int = option(0, kind="int", low=0)
    """Hold out --validation of the training sequences and end each stage once its validation loss has not fallen
    for this many epochs (the epochs become upper bounds); 0: train every epoch, no validation.
    """
    validation: float = option(0.1, kind="float", low=0.0, high=1.0, low_open=True, high_open=True)
    """With --patience: the share of the training sequences held out (the test split is never used)."""


TRAIN_HELP = """Train UnrealEgo (the paper's kinematic baseline): stage 1 heatmaps, then stage 2
3D joints in the headset frame with stage 1 frozen. No simulation.

Kill it at any time: the same command resumes from the last checkpoint.

\b
Examples:
  simxr-bench train unrealego --dataset data/quest2 --out runs/unrealego
  simxr-bench train unrealego --dataset data/quest2 --out runs/ue-cpu --backbone small --frame-stride 4
  simxr-bench train unrealego --dataset data/quest2 --out runs/ue-val --heatmap-epochs 30 --pose-epochs 30 --patience 2
"""

EVAL_HELP = """Evaluate a trained UnrealEgo on every frame of the split (no simulation).

Prints device-relative MPJPE, PA-MPJPE, acc and vel (mm; no Succ, no G-MPJPE, as
the paper), per-joint PA-MPJPE and the in-frame / visible analysis. On ADT shards
this is the same per-frame evaluation on the real images (the pose is
device-relative: no height protocol applies).

\b
Example:
  simxr-bench eval unrealego --checkpoint runs/unrealego --dataset data/quest2 --out runs/unrealego/test.json
"""

SPEC = register(
    MethodSpec(
        name=METHOD,
        summary="UnrealEgo: images -> 3D joints in the headset frame, per frame, no simulation",
        config=UnrealEgoConfig,
        build_model=UnrealEgoNet,
        build_policy=None,
        trainer="simxr_bench.train.unrealego:train_unrealego",
        evaluator="simxr_bench.eval.unrealego:evaluate_per_frame",
        train_options=UnrealEgoTrainOptions,
        train_help=TRAIN_HELP,
        eval_help=EVAL_HELP,
    )
)
