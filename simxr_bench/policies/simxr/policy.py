"""SimXR behind the :class:`~simxr_bench.policies.base.Policy` interface: the student's
inputs (:mod:`..inputs`) through :class:`~.model.SimXRNet` to the teacher's action.
"""

from __future__ import annotations

import numpy as np
import torch

from ...teachers.base import Action
from ..action_space import decode
from ..base import Observation, Policy
from ..inputs import StudentInputs, as_tensors, batch_one, latent_tensor, student_inputs
from .config import SimXRConfig
from .model import SimXRNet

__all__ = ["SimXRPolicy", "StudentInputs", "as_tensors", "latent_tensor", "student_inputs"]


class SimXRPolicy(Policy):
    """The student's deterministic action for each observation (GRU memory per environment)."""

    name = "simxr"

    def __init__(self, model: SimXRNet):
        self.model = model.eval()
        self.config: SimXRConfig = model.config
        self._hidden: torch.Tensor | None = None

    @property
    def uses_images(self) -> bool:
        return self.config.vision

    def reset(self, mask: np.ndarray | None = None) -> None:
        if self._hidden is None or mask is None:
            self._hidden = None
        else:
            self._hidden[torch.from_numpy(np.asarray(mask, bool))] = 0.0

    @torch.no_grad()
    def act_vectors(self, inputs: StudentInputs) -> np.ndarray:
        """Predicted action vectors [B, 69 (+6)] (:mod:`..action_space`)."""
        device = self.model.proprio_norm.mean.device
        proprio, head, images = as_tensors(inputs, device)
        latent = latent_tensor(inputs, device)
        if self._hidden is not None and self._hidden.shape[0] != proprio.shape[0]:
            self._hidden = None
        out, self._hidden = self.model(proprio, head, images, self._hidden, latent)
        return out.double().cpu().numpy()

    def act(self, observation: Observation) -> Action:
        single = not observation.batched
        obs = batch_one(observation) if single else observation
        pd, residual = decode(
            self.act_vectors(student_inputs(self.config, obs)), obs.state, obs.body_weight, self.config.residual_bound
        )
        if single:
            return Action(pd[0], None if residual is None else residual[0])
        return Action(pd, residual)
