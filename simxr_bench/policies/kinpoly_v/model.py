"""KinPoly-v's estimator: SimXR's network (:class:`~simxr_bench.policies.simxr.model.SimXRNet`)
with a kinematic output head.

Per control step::

    images [B, V, h, w] uint8 --/255--> shared backbone per view --> [B, V x F]  (zeros without vision)
    proprioception [B, 358]  --running norm-->  ┐
    headset feature [B, 24|9] --running norm--> ┼ concat --> MLP (SiLU) --> change of pose [B, 222]
    image latent [B, V x F] ────────────────────┘

The output is the change from the simulated state to the next frame's pose
and velocity in the layout of :mod:`.pose` (prediction = ``current_pose(state)``
+ output). The last layer starts near zero, so an untrained estimator asks
the imitator to hold the current pose and velocity. Inputs, backbones,
normalisers and trunk are SimXR's own code; only the last layer differs.
"""

from __future__ import annotations

import torch
from torch import nn

from ..simxr.model import SimXRNet
from .config import KinPolyVConfig
from .pose import POSE_DIM


class KinPolyNet(SimXRNet):
    """The estimator (module doc); ``self.config`` is the shared SimXR part, ``self.kinpoly`` the whole."""

    def __init__(self, config: KinPolyVConfig):
        super().__init__(config.network())
        self.kinpoly = config
        width = self.trunk[-1].in_features
        self.trunk[-1] = nn.Linear(width, POSE_DIM)
        with torch.no_grad():
            self.trunk[-1].weight.mul_(0.01)
            self.trunk[-1].bias.zero_()

    def predict(
        self,
        proprio: torch.Tensor,
        headset: torch.Tensor | None,
        images: torch.Tensor | None,
        latent: torch.Tensor | None = None,
    ) -> torch.Tensor:
        """The change of pose [B, 222] (:mod:`.pose`) for one step's inputs (``latent``: as
        :meth:`SimXRNet.forward`)."""
        out, _ = self(proprio, headset, images, None, latent)
        return out
