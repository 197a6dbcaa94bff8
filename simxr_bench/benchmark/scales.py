"""The benchmark's scales: how big each step of ``simxr-bench run`` is.

A :class:`Scale` is plain data: the dataset to render, the settings shared by
the distilled students, and each run's length. Three are defined:

* ``smoke``: every step of the benchmark on a tiny dataset, a few epochs each,
  to check that the whole chain works (minutes on a 2-core CPU). Its numbers
  mean nothing.
* ``small``: the 2-core CPU scale: 640 sequences x 60 frames (128 test
  sequences), the narrow CNN pretrained on the training split's poses and
  frozen (its joint estimates cached per frame, so a student distils at
  simulator speed), a CPU-sized head, DAgger with replay and a teacher
  mixture, each training evaluation on 128 drawn training sequences, two seeds
  per run.
* ``paper``: the SimXR paper's scale (Luo et al., CVPR 2024, Tables 1 and
  A.2): about 2.2 M rendered frames, the ResNet-18 student distilled from
  about 1e8 samples with 512 environments x 32 steps per epoch; for a GPU
  machine. :data:`PAPER_COST` states what it takes.

At every scale the distilled runs it compares (SimXR, each ablation, KinPoly-v)
share everything but what their variant changes, by construction: one sample
budget (``budget`` simulation samples; wall time never stops a run), one
teacher and residual bound, one teacher-mixture schedule (in samples), one
replay and one optimiser (``distill``), and the same seeds. The PPO ablation
keeps the same residual action and bound and drops only the DAgger-only
options (:data:`~.plan.DAGGER_ONLY`).
"""

from __future__ import annotations

from dataclasses import dataclass, field


@dataclass(frozen=True)
class Scale:
    name: str
    sequences: int  # rendered (built-in motion unless a library is given), split 8:2
    frames: int  # per sequence
    backbone: str  # of the students, KinPoly-v and the pretrained encoder ("small", "keypoints" or "resnet18")
    distill: tuple[str, ...]  # options shared by the DAgger runs (simxr-bench train simxr / kinpoly-v)
    budget: int  # simulation samples of every distilled run (SimXR, each ablation, KinPoly-v)
    unrealego: tuple[str, ...]  # options of simxr-bench train unrealego
    unrealego_backbone: str  # its heatmap network's ("small" or "resnet18": one with a feature pyramid)
    seeds: int = 1  # training seeds per run (simxr-bench run --seeds overrides)
    #: options of ``simxr-bench train encoder``: the vision students (and KinPoly-v) train over
    #: its frozen, pose-pretrained encoder (a BatchNorm one for the BN ablation); None: end to end
    encoder: tuple[str, ...] | None = None
    #: what the vision runs take from that encoder: "features" (its pooled features, as SimXR's
    #: backbone gives them) or "joints" (its joint estimates; simxr-bench train --encoder-latent)
    encoder_latent: str = "features"
    student: tuple[str, ...] = ()  # network options of every distilled run (e.g. the head's widths)
    eval_envs: int = 8
    gru: bool = True  # train the GRU variant (Table A.4)
    note: str = ""
    cost: dict = field(default_factory=dict)


SMOKE = Scale(
    name="smoke",
    sequences=5,
    frames=40,
    backbone="small",
    distill=(
        "--teacher-residual",
        "0.3",
        "--envs",
        "2",
        "--horizon",
        "20",
        "--mini-epochs",
        "1",
        "--minibatch",
        "32",
        "--eval-every",
        "0",
        "--checkpoint-every",
        "1",
    ),
    budget=40,  # one epoch of 2 environments x 20 steps
    unrealego=("--heatmap-epochs", "1", "--pose-epochs", "1", "--frame-stride", "4", "--batch", "8"),
    unrealego_backbone="small",
    encoder=("--epochs", "1", "--frame-stride", "4", "--batch", "8"),
    encoder_latent="joints",
    student=("--mlp", "64,64"),
    eval_envs=2,
    note="checks the chain end to end; its numbers mean nothing",
)

SMALL = Scale(
    name="small",
    sequences=640,  # 8:2, so 128 test sequences: one sequence is 0.8 points of Succ
    frames=60,
    backbone="small",
    distill=(
        "--teacher-residual",
        "0.3",
        "--envs",
        "8",
        "--horizon",
        "150",
        "--mini-epochs",
        "12",
        "--minibatch",
        "128",
        "--replay",
        "30000",
        "--eval-every",
        "20",
        "--eval-sequences",
        "128",
        "--checkpoint-every",
        "10",
        "--teacher-mix",
        "0.9",
        "--teacher-mix-samples",
        "57600",
    ),
    budget=96_000,  # 80 epochs of 8 environments x 150 steps, over cached latents
    # each heatmap epoch over every 10th training frame (about 2,800) takes about 3 min on one core
    unrealego=("--heatmap-epochs", "6", "--pose-epochs", "6", "--frame-stride", "10", "--patience", "2"),
    unrealego_backbone="small",
    seeds=2,
    encoder=("--epochs", "15", "--patience", "3", "--lr", "3e-3", "--frame-stride", "2"),
    encoder_latent="joints",
    student=("--mlp", "cpu"),
    eval_envs=8,
    note="2-core CPU scale: 512 training and 128 test sequences of 2 s, about 1/60 of the paper's training "
    "frames; two seeds per run",
)

# 512 environments x 32 steps = 16,384 samples per epoch; 6,100 epochs = 1e8 samples (SimXR's Table A.2)
PAPER = Scale(
    name="paper",
    sequences=5169,
    frames=430,
    backbone="resnet18",
    distill=(
        "--teacher-residual",
        "0.3",
        "--envs",
        "512",
        "--horizon",
        "32",
        "--mini-epochs",
        "6",
        "--minibatch",
        "1024",
        "--eval-every",
        "100",
    ),
    budget=6100 * 512 * 32,
    unrealego=("--heatmap-epochs", "10", "--pose-epochs", "10"),
    unrealego_backbone="resnet18",
    eval_envs=64,
    note="the paper's scale; needs a GPU",
)

SCALES = {s.name: s for s in (SMOKE, SMALL, PAPER)}

# What the paper scale takes, from the paper and from this toolkit's measured CPU rates
# (benchmarks/bench_render.py, benchmarks/bench_distill.py on a 2-core machine).
PAPER_COST = {
    "frames rendered": "2.2 M (5169 sequences x 430 frames; the paper: 1758 k train + 458 k test)",
    "rendering": "about 20 h on 2 CPU cores at the measured 30 frames/s; spread it with more workers",
    "distillation samples per student": "1.0e8 (6100 epochs x 512 environments x 32 steps)",
    "student runs": "7 (SimXR, no vision, no headset, BN, GRU, PPO from scratch, KinPoly-v)",
    "GPU time per student": "about 3-15 GPU-hours on an H100 for the network (estimate from the ResNet-18's "
    "FLOPs and SimXR's 6 passes per sample), bound in practice by the CPU simulation "
    "of 512 humanoids; the paper: 3 days per run",
    "on this CPU": "0.7 samples/s for the ResNet-18 student: 1e8 samples would take over 4 years",
}
