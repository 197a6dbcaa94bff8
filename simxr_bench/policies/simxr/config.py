"""SimXR's configuration: the student network and what it sees (paper §3.3, its public code)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..backbones import BACKBONES, NORMS
from ..config_io import DictConfig

HEADSET_FEATURES = {"code24": 24, "paper9": 9}
PAPER_MLP = (2048, 1536, 1024, 1024, 512, 512)
CPU_MLP = (512, 256)  # a head sized for the 2-core CPU scale over a frozen encoder's cached latents (not the paper's)
MLP_PRESETS = {"paper": PAPER_MLP, "cpu": CPU_MLP}
END_TO_END = "end-to-end"
FROZEN_POSE_PRETRAINED = "frozen, pose-pretrained"
FROZEN_JOINT_ESTIMATES = "frozen, pose-pretrained, joint estimates"
NO_ENCODER = "none"  # the no-vision ablation runs no backbone
ENCODER_KINDS = (END_TO_END, FROZEN_POSE_PRETRAINED, FROZEN_JOINT_ESTIMATES, NO_ENCODER)
#: what a student takes from its images: the backbone's features (SimXR's), or a frozen
#: pose-pretrained encoder's joint estimates (its linear head's output)
LATENTS = ("features", "joints")


def parse_mlp(text: str) -> tuple[int, ...]:
    """An MLP's hidden widths from ``paper``, ``cpu`` (:data:`MLP_PRESETS`) or ``W1,W2,...``;
    a ValueError for anything else."""
    if text in MLP_PRESETS:
        return MLP_PRESETS[text]
    try:
        widths = tuple(int(w) for w in text.split(","))
    except ValueError:
        widths = ()
    if not widths or min(widths) < 1:
        raise ValueError(f"{text!r} is not an MLP: give {' or '.join(MLP_PRESETS)} or widths such as 512,256")
    return widths


@dataclass(frozen=True)
class SimXRConfig(DictConfig):
    """The student network.

    ``views`` and ``image_size`` (h, w) come from the dataset it trains on.
    ``backbone``: ``resnet18`` (the paper's) or ``small`` (a narrow CNN for CPU
    work, not the paper's). ``norm``: ``group`` (GroupNorm(32), the paper's) or
    ``batch`` (ablation). ``vision`` False: the image latent is zeros and no
    backbone runs (headset-only ablation); ``headset`` False: no headset feature.
    ``headset_feature``: ``code24`` (SimXR's code: PHC's goal features for the
    head, 24-d) or ``paper9`` (the paper's rotation and position differences).
    ``gru``: a ``gru_hidden``-unit GRU after the MLP (Table A.4). ``residual``: the
    student also predicts the teacher's 6-d residual force (this project's
    teacher applies one; the paper's PHC teacher does not), held to ``residual_bound`` x
    body weight as the teacher's is. ``mlp``: the trunk's hidden widths (the paper's
    :data:`PAPER_MLP` by default; :data:`CPU_MLP` for the CPU scale).

    ``frozen_encoder``: the SHA-256 of a pose-pretrained encoder's file
    (:mod:`simxr_bench.policies.encoder`) whose weights the backbone holds, frozen
    (never trained, always in eval mode); "" (the default, the paper's): the backbone is
    trained end to end. ``latent`` (:data:`LATENTS`): ``features``, the backbone's
    pooled features per view (SimXR's, not normalised); ``joints`` (a frozen encoder
    only), the encoder's 24 joint estimates in the headset frame (its linear head's 72
    outputs, m), normalised by their mean and spread over the training frames.
    ``encoder_kind`` says which in words (:data:`ENCODER_KINDS`), as reports label the
    rows: it is derived from ``frozen_encoder``, ``latent`` and ``vision`` (any value given
    is replaced).
    """

    tuple_fields: ClassVar[tuple[str, ...]] = ("image_size", "mlp")

    views: int = 4
    image_size: tuple[int, int] = (120, 160)
    backbone: str = "resnet18"
    norm: str = "group"
    vision: bool = True
    headset: bool = True
    headset_feature: str = "code24"
    mlp: tuple[int, ...] = PAPER_MLP
    gru: bool = False
    gru_hidden: int = 512
    residual: bool = True
    residual_bound: float = 0.3
    frozen_encoder: str = ""
    latent: str = "features"
    encoder_kind: str = ""  # derived from frozen_encoder, latent and vision (__post_init__)

    def __post_init__(self) -> None:
        if self.backbone not in BACKBONES:
            raise ValueError(f"backbone must be one of {BACKBONES}, got {self.backbone!r}")
        if self.norm not in NORMS:
            raise ValueError(f"norm must be one of {NORMS}, got {self.norm!r}")
        if self.headset_feature not in HEADSET_FEATURES:
            raise ValueError(f"headset_feature must be one of {sorted(HEADSET_FEATURES)}, got {self.headset_feature!r}")
        if self.views < 1 or len(self.image_size) != 2 or not self.mlp:
            raise ValueError("views >= 1, image_size (h, w) and a non-empty mlp are needed")
        if self.frozen_encoder and not self.vision:
            raise ValueError("a frozen encoder needs vision (the no-vision ablation runs no backbone)")
        if self.latent not in LATENTS:
            raise ValueError(f"latent must be one of {LATENTS}, got {self.latent!r}")
        if self.latent == "joints" and not self.frozen_encoder:
            raise ValueError("a joint latent is a frozen pose-pretrained encoder's estimates: give frozen_encoder")
        if self.frozen_encoder:
            kind = FROZEN_JOINT_ESTIMATES if self.latent == "joints" else FROZEN_POSE_PRETRAINED
        else:
            kind = END_TO_END if self.vision else NO_ENCODER
        object.__setattr__(self, "encoder_kind", kind)  # derived (kept in the dict for reports)

    @property
    def headset_dim(self) -> int:
        return HEADSET_FEATURES[self.headset_feature] if self.headset else 0
