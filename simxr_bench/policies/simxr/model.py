"""SimXR's student network (paper §3.3; ZhengyiLuo/SimXR's ``amp_resnet`` builder).

Per control step::

    images [B, V, h, w] uint8 --/255--> shared backbone per view --> [B, V x F]  (zeros without vision)
    proprioception [B, 358]  --running norm-->  ┐
    headset feature [B, 24|9] --running norm--> ┼ concat --> MLP (SiLU) [--> GRU] --> action [B, 69 (+6)]
    image latent [B, V x F] ────────────────────┘

The image latent is not normalised (SimXR leaves images out of its running
mean), except a frozen encoder's joint estimates (``config.latent == "joints"``: the
encoder's linear joint head stays on the backbone, [B, 72] in the headset frame, m),
which are standardised by their mean and spread over the training frames
(:meth:`SimXRNet.set_latent_statistics`), as the proprioception is. The last layer starts near zero, so an untrained student holds the
current pose (:mod:`simxr_bench.policies.action_space`).

With ``config.frozen_encoder`` the backbone holds a pose-pretrained encoder's
weights (:mod:`simxr_bench.policies.encoder`), takes no gradient and stays in eval
mode; since a frame's latent then never changes, a trainer may give ``forward`` the
latent itself (``latent=``, from a per-frame cache) instead of the images.
"""

from __future__ import annotations

import torch
from torch import nn

from simxr_data.skeleton import NUM_JOINTS

from ...layers import RunningNorm, mlp
from ...sim.features import PROPRIO_DIM
from ..action_space import action_dim
from ..backbones import JointReadout, SiameseEncoder, backbone_features, make_backbone
from .config import SimXRConfig


class SimXRNet(nn.Module):
    """The student (module doc). ``forward`` takes one step; with ``config.gru`` it also
    takes and returns the GRU's hidden state [B, gru_hidden]."""

    def __init__(self, config: SimXRConfig):
        super().__init__()
        self.config = config
        self.proprio_norm = RunningNorm(PROPRIO_DIM)
        self.headset_norm = RunningNorm(config.headset_dim) if config.headset else None
        self.joint_latent = config.latent == "joints"
        self.latent_dim = 3 * NUM_JOINTS if self.joint_latent else config.views * backbone_features(config.backbone)
        self.encoder = None
        if config.vision:
            self.encoder = SiameseEncoder(make_backbone(config.backbone, config.norm), config.views)
            if self.joint_latent:
                self.encoder = JointReadout(self.encoder, NUM_JOINTS)
        self.latent_norm = RunningNorm(self.latent_dim) if self.joint_latent else None
        if self.encoder is not None and config.frozen_encoder:
            self.encoder.requires_grad_(False)
        width = PROPRIO_DIM + config.headset_dim + self.latent_dim
        out = action_dim(config.residual)
        if config.gru:
            self.trunk = nn.Sequential(mlp([width, *config.mlp]), nn.SiLU())
            self.gru = nn.GRUCell(config.mlp[-1], config.gru_hidden)
            self.head = nn.Linear(config.gru_hidden, out)
        else:
            self.trunk = mlp([width, *config.mlp, out])
            self.gru, self.head = None, None
        last = self.head if self.head is not None else self.trunk[-1]
        with torch.no_grad():
            last.weight.mul_(0.01)
            last.bias.zero_()

    @property
    def frozen(self) -> bool:
        """Whether the backbone is a frozen pretrained encoder (module doc)."""
        return self.encoder is not None and bool(self.config.frozen_encoder)

    def load_frozen_encoder(
        self, backbone_state: dict[str, torch.Tensor], head_state: dict[str, torch.Tensor] | None = None
    ) -> None:
        """The frozen backbone's weights and, for a joint latent, its joint head's (a pretrained
        encoder's :meth:`~simxr_bench.policies.encoder.PretrainedEncoder.backbone_state` and
        ``head_state``)."""
        if not self.frozen:
            raise ValueError("this student trains its backbone end to end (config.frozen_encoder is empty)")
        if self.joint_latent:
            if head_state is None:
                raise ValueError("a joint latent reads the encoder's joint head: give its head_state")
            self.encoder.encoder.load_state_dict(backbone_state)
            self.encoder.head.load_state_dict(head_state)
        else:
            self.encoder.load_state_dict(backbone_state)

    def set_latent_statistics(self, latents: torch.Tensor) -> None:
        """A joint latent's normaliser from the latents [N, 72] of the training frames (module
        doc); nothing for a feature latent."""
        if self.latent_norm is not None:
            self.latent_norm.update(latents)

    def train(self, mode: bool = True) -> SimXRNet:
        super().train(mode)
        if self.frozen:
            self.encoder.eval()  # frozen: batch statistics (BatchNorm ablation) stay the pretrained ones
        return self

    def _normalised(self, latent: torch.Tensor) -> torch.Tensor:
        return latent if self.latent_norm is None else self.latent_norm(latent)

    def image_latent(self, images: torch.Tensor | None, batch: int) -> torch.Tensor:
        if self.encoder is None or images is None:
            return torch.zeros(batch, self.latent_dim, device=self.proprio_norm.mean.device)
        return self.encoder(images)

    def forward(
        self,
        proprio: torch.Tensor,
        headset: torch.Tensor | None,
        images: torch.Tensor | None,
        hidden: torch.Tensor | None = None,
        latent: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Actions [B, 69 (+6)] and the new hidden state (None without GRU). ``latent``
        [B, V x F], where given, stands for the images' (module doc)."""
        parts = [self.proprio_norm(proprio)]
        if self.headset_norm is not None:
            parts.append(self.headset_norm(headset))
        parts.append(self._normalised(latent if latent is not None else self.image_latent(images, proprio.shape[0])))
        x = self.trunk(torch.cat(parts, dim=-1))
        if self.gru is None:
            return x, None
        if hidden is None:
            hidden = torch.zeros(x.shape[0], self.config.gru_hidden, device=x.device)
        hidden = self.gru(x, hidden)
        return self.head(hidden), hidden

    def forward_sequence(
        self, proprio: torch.Tensor, headset: torch.Tensor, latent: torch.Tensor, first: torch.Tensor
    ) -> torch.Tensor:
        """GRU students: actions [T, B, 69 (+6)] over T steps of B environment histories
        (``proprio`` [T, B, 358], ``headset`` [T, B, H], ``latent`` [T, B, V x F], ``first``
        [T, B] bool: an episode starts there, the hidden state zeroed), from a zero hidden
        state. The same as :meth:`forward` step by step; the MLP and the head run on all T
        steps at once, only the GRU cell in turn."""
        if self.gru is None:
            raise ValueError("forward_sequence is for GRU students (config.gru)")
        t, b = proprio.shape[:2]
        parts = [self.proprio_norm(proprio)]
        if self.headset_norm is not None:
            parts.append(self.headset_norm(headset))
        parts.append(self._normalised(latent))
        x = self.trunk(torch.cat(parts, dim=-1))
        hidden = torch.zeros(b, self.config.gru_hidden, device=x.device)
        states = []
        for s in range(t):
            if s:
                hidden = hidden * (~first[s]).to(hidden.dtype)[:, None]
            hidden = self.gru(x[s], hidden)
            states.append(hidden)
        return self.head(torch.stack(states))

    def update_normalizers(self, proprio: torch.Tensor, headset: torch.Tensor | None) -> None:
        self.proprio_norm.update(proprio)
        if self.headset_norm is not None and headset is not None:
            self.headset_norm.update(headset)


def parameter_count(model: nn.Module) -> tuple[int, float]:
    """(parameters, size in MB as float32 weights)."""
    n = sum(p.numel() for p in model.parameters())
    return n, n * 4 / 1e6
