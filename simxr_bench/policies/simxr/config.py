"""SimXR's configuration: the student network and what it sees (paper §3.3, its public code)."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ..backbones import BACKBONES, NORMS
from ..config_io import DictConfig

HEADSET_FEATURES = {"code24": 24, "paper9": 9}
PAPER_MLP = (2048, 1536, 1024, 1024, 512, 512)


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
    body weight as the teacher's is.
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

    def __post_init__(self) -> None:
        if self.backbone not in BACKBONES:
            raise ValueError(f"backbone must be one of {BACKBONES}, got {self.backbone!r}")
        if self.norm not in NORMS:
            raise ValueError(f"norm must be one of {NORMS}, got {self.norm!r}")
        if self.headset_feature not in HEADSET_FEATURES:
            raise ValueError(f"headset_feature must be one of {sorted(HEADSET_FEATURES)}, got {self.headset_feature!r}")
        if self.views < 1 or len(self.image_size) != 2 or not self.mlp:
            raise ValueError("views >= 1, image_size (h, w) and a non-empty mlp are needed")

    @property
    def headset_dim(self) -> int:
        return HEADSET_FEATURES[self.headset_feature] if self.headset else 0
