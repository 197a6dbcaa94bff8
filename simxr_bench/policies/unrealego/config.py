"""UnrealEgo's configuration: the two-stage pose estimator and what it sees.

Akada et al., "UnrealEgo: A New Dataset for Robust Egocentric 3D Human Motion
Capture", ECCV 2022 (code: github.com/hiroyasuakada/UnrealEgo), as adapted by
SimXR (Luo et al., CVPR 2024) to monochrome images from four headset cameras.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from simxr_data.skeleton import JOINT_INDEX, NUM_JOINTS

from ..backbones import NORMS
from ..config_io import DictConfig

#: channels of the backbone's feature maps at 1/4, 1/8, 1/16 and 1/32 of the input
PYRAMID_CHANNELS: dict[str, tuple[int, int, int, int]] = {"resnet18": (64, 128, 256, 512), "small": (8, 16, 32, 64)}
#: stage 2 (autoencoder) sizes per backbone: conv channels, hidden fully connected widths
AE_CHANNELS: dict[str, tuple[int, int, int]] = {"resnet18": (64, 128, 256), "small": (16, 32, 64)}
AE_HIDDEN: dict[str, tuple[int, ...]] = {"resnet18": (2048, 512), "small": (256, 128)}
#: the heatmap-less joints of SimXR's rule on this skeleton (its code drops head and neck)
HEAD_NECK: tuple[int, ...] = (JOINT_INDEX["Neck"], JOINT_INDEX["Head"])
METHOD = "unrealego"  # the checkpoints' and run folders' method name
STRIDE = 32  # the encoder's total stride: padded image sides are multiples of it
HEATMAP_STRIDE = 4  # heatmaps are at 1/4 of the padded image


@dataclass(frozen=True)
class UnrealEgoConfig(DictConfig):
    """The network (stage 1 heatmaps, stage 2 autoencoder) and its targets.

    ``views`` and ``image_size`` (h, w, pixels, upright as the method sees them)
    come from the dataset it trains on. ``backbone``: ``resnet18`` (the paper's,
    one input channel) or ``small`` (a narrow CNN for CPU work, not the paper's);
    ``backbone_norm``: ``batch`` (UnrealEgo's ResNet keeps BatchNorm) or ``group``.
    ``heatmap_joints``: indices (SMPL-24 order) of the joints that get a heatmap
    in every view; the 3D output always has all 24 joints. ``sigma``: the target
    Gaussians' standard deviation in heatmap pixels. ``decoder``: the U-Net
    decoder's widths after layer4, layer3, layer2 and layer1 (None: the views
    times the backbone's widths, which for four ResNet-18 views is SimXR's
    2048, 2048, 1024, 1024). ``ae_channels``, ``ae_hidden``, ``latent``,
    ``pose_hidden``: stage 2 (None: per backbone, :data:`AE_CHANNELS`,
    :data:`AE_HIDDEN`; UnrealEgo's latent is 20, its pose head 32, 32).
    """

    tuple_fields: ClassVar[tuple[str, ...]] = (
        "image_size",
        "heatmap_joints",
        "decoder",
        "ae_channels",
        "ae_hidden",
        "pose_hidden",
    )

    views: int = 4
    image_size: tuple[int, int] = (120, 160)
    backbone: str = "resnet18"
    backbone_norm: str = "batch"
    heatmap_joints: tuple[int, ...] = tuple(j for j in range(NUM_JOINTS) if j not in HEAD_NECK)
    sigma: float = 1.0
    decoder: tuple[int, int, int, int] | None = None
    ae_channels: tuple[int, int, int] | None = None
    ae_hidden: tuple[int, ...] | None = None
    latent: int = 20
    pose_hidden: tuple[int, ...] = (32, 32)

    def __post_init__(self) -> None:
        if self.backbone not in PYRAMID_CHANNELS:  # a backbone with a feature pyramid (model.pyramid)
            raise ValueError(f"backbone must be one of {tuple(PYRAMID_CHANNELS)}, got {self.backbone!r}")
        if self.backbone_norm not in NORMS:
            raise ValueError(f"backbone_norm must be one of {NORMS}, got {self.backbone_norm!r}")
        if self.views < 1 or len(self.image_size) != 2 or min(self.image_size) < 1:
            raise ValueError("views >= 1 and an image_size (h, w) of positive sides are needed")
        joints = self.heatmap_joints
        if not joints or len(set(joints)) != len(joints) or not all(0 <= j < NUM_JOINTS for j in joints):
            raise ValueError(f"heatmap_joints must be distinct joint indices in [0, {NUM_JOINTS}), got {joints}")
        if self.sigma <= 0 or self.latent < 1:
            raise ValueError("sigma > 0 and latent >= 1 are needed")

    # ------------------------------------------------------------ derived sizes
    @property
    def padded_size(self) -> tuple[int, int]:
        """(h, w) after zero padding at the bottom and right to multiples of 32 (120 -> 128)."""
        return tuple(STRIDE * math.ceil(s / STRIDE) for s in self.image_size)  # type: ignore[return-value]

    @property
    def heatmap_size(self) -> tuple[int, int]:
        """(h, w) of the heatmaps: a quarter of the padded image (32 x 40 for 120 x 160)."""
        return tuple(s // HEATMAP_STRIDE for s in self.padded_size)  # type: ignore[return-value]

    @property
    def num_heatmaps(self) -> int:
        return len(self.heatmap_joints)

    @property
    def pyramid(self) -> tuple[int, int, int, int]:
        return PYRAMID_CHANNELS[self.backbone]

    @property
    def decoder_widths(self) -> tuple[int, int, int, int]:
        if self.decoder is not None:
            return tuple(self.decoder)  # type: ignore[return-value]
        c = self.pyramid
        return (self.views * c[3], self.views * c[3], self.views * c[2], self.views * c[2])

    @property
    def ae_channel_widths(self) -> tuple[int, int, int]:
        return tuple(self.ae_channels or AE_CHANNELS[self.backbone])  # type: ignore[return-value]

    @property
    def ae_hidden_widths(self) -> tuple[int, ...]:
        return tuple(self.ae_hidden or AE_HIDDEN[self.backbone])

    # ------------------------------------------------------------ (de)serialising
