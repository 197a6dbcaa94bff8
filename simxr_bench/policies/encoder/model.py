"""The pose-pretrained encoder: the students' siamese backbone and a linear joint head.

::

    images [B, V, h, w] uint8 --/255--> shared backbone per view --> latent [B, V x F]
    latent --linear--> joints [B, 24, 3], headset frame (m)

The latent is exactly the students' image latent
(:class:`~simxr_bench.policies.backbones.SiameseEncoder`: same modules, same parameter
names under ``encoder.``), so its weights load into a student's backbone as they are.
The head is linear, so its validation error measures how much pose the latent holds
linearly (a linear probe). Its bias starts at the training frames' mean pose.
"""

from __future__ import annotations

import torch

from ..backbones import JointReadout, SiameseEncoder, make_backbone
from .config import EncoderConfig


class PoseEncoderNet(JointReadout):
    """Backbone (``encoder``) and linear head (``head``) (module doc); the students' joint
    latent (:class:`~simxr_bench.policies.backbones.JointReadout`) is the same network."""

    def __init__(self, config: EncoderConfig):
        super().__init__(SiameseEncoder(make_backbone(config.backbone, config.norm), config.views), config.joints)
        self.config = config

    @property
    def latent_dim(self) -> int:
        return self.encoder.features

    def set_mean_pose(self, joints: torch.Tensor) -> None:
        """The head's bias to a mean pose [J, 3] (m), its weights small: training starts at it."""
        with torch.no_grad():
            self.head.weight.mul_(0.01)
            self.head.bias.copy_(joints.reshape(-1))

    def forward(self, images: torch.Tensor) -> torch.Tensor:
        """Joints [B, J, 3] in the headset frame (m) of images [B, V, h, w]."""
        return super().forward(images).reshape(images.shape[0], self.config.joints, 3)
