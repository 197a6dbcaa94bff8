"""The pose-pretrained encoder's configuration: the students' backbone and what it sees."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from simxr_data.skeleton import NUM_JOINTS

from ..backbones import BACKBONES, NORMS
from ..config_io import DictConfig


@dataclass(frozen=True)
class EncoderConfig(DictConfig):
    """``views`` and ``image_size`` (h, w, upright as the students see them) come from the
    dataset; ``backbone`` (``small`` or ``resnet18``) and ``norm`` mean what they mean for
    :class:`~simxr_bench.policies.simxr.config.SimXRConfig`, so that the encoder's weights
    are a student's backbone's, view for view. The head regresses ``joints`` 3-D joints in
    the headset frame (m)."""

    tuple_fields: ClassVar[tuple[str, ...]] = ("image_size",)

    views: int = 4
    image_size: tuple[int, int] = (120, 160)
    backbone: str = "small"
    norm: str = "group"
    joints: int = NUM_JOINTS

    def __post_init__(self) -> None:
        if self.backbone not in BACKBONES:
            raise ValueError(f"backbone must be one of {BACKBONES}, got {self.backbone!r}")
        if self.norm not in NORMS:
            raise ValueError(f"norm must be one of {NORMS}, got {self.norm!r}")
        if self.views < 1 or len(self.image_size) != 2 or self.joints < 1:
            raise ValueError("views >= 1, image_size (h, w) and joints >= 1 are needed")
