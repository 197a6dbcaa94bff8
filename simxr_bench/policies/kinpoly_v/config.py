"""KinPoly-v's configuration: SimXR's inputs and network, a kinematic output, the teacher that executes it."""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

from ...teachers.registry import parse_teacher_name
from ..config_io import DictConfig
from ..simxr.config import PAPER_MLP, SimXRConfig


@dataclass(frozen=True)
class KinPolyVConfig(DictConfig):
    """The estimator and the imitator that turns its predictions into motion.

    The network fields mean what they mean for SimXR
    (:class:`~simxr_bench.policies.simxr.config.SimXRConfig`): ``views`` and
    ``image_size`` (h, w) from the dataset, ``backbone`` (``resnet18``, the paper's,
    or ``small``, a CPU stand-in), ``norm``, ``vision`` (False: image latent zeros),
    ``headset`` and ``headset_feature``, ``mlp``, ``frozen_encoder``, ``latent`` and
    ``encoder_kind`` (a pose-pretrained backbone, frozen; "": end to end). The output is the next frame's
    kinematic pose and velocity (:mod:`.pose`), not an action.

    ``teacher`` and ``teacher_residual`` (x body weight) name the imitator that
    tracks each prediction, in training and at evaluation (the paper: its PHC
    imitator; here the tracking teacher with its bounded residual force by default, or
    a trained teacher named with its checkpoint, ``residual:PATH`` or ``ppo:PATH``:
    :func:`~simxr_bench.policies.registry.parse_teacher_name`; the evaluation reads that
    checkpoint again, from the same path).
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
    teacher: str = "tracking"
    teacher_residual: float = 0.3
    frozen_encoder: str = ""
    latent: str = "features"
    encoder_kind: str = ""  # derived (SimXRConfig)

    def __post_init__(self) -> None:
        object.__setattr__(self, "encoder_kind", self.network().encoder_kind)  # SimXR's checks, the kind filled in
        parse_teacher_name(self.teacher)
        if self.teacher_residual < 0:
            raise ValueError(f"teacher_residual must be >= 0, got {self.teacher_residual}")

    def network(self) -> SimXRConfig:
        """The SimXR configuration of the shared inputs and trunk (per-frame, no residual output)."""
        return SimXRConfig(
            views=self.views,
            image_size=tuple(self.image_size),
            backbone=self.backbone,
            norm=self.norm,
            vision=self.vision,
            headset=self.headset,
            headset_feature=self.headset_feature,
            mlp=tuple(self.mlp),
            gru=False,
            residual=False,
            frozen_encoder=self.frozen_encoder,
            latent=self.latent,
            encoder_kind=self.encoder_kind,
        )
