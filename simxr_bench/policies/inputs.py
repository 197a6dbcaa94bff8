"""The inputs every image-and-headset student reads (SimXR, KinPoly-v): an
:class:`~simxr_bench.policies.base.Observation` turned into the network's three inputs
(proprioception, headset feature, images); the trainers store exactly these, so what is
learned is what is acted on.

``config`` is any network configuration with SimXR's input fields: ``headset``,
``headset_feature`` ("code24" | "paper9"), ``vision``, ``views`` and ``image_size``.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import torch

from ..sim.features import headset_feature, headset_tracking_feature, proprioception
from ..sim.state import SimState
from .base import Observation


def input_fields(shared: Any, views: int, image_size: tuple[int, int], vision: dict) -> dict:
    """The input fields above of a network configuration, from ``train``'s shared options
    (``no_vision``, ``no_headset``, ``headset_feature``), the dataset's views and image size
    (h, w), and the vision options' network fields (backbone, norm, head, frozen encoder)."""
    return {
        "views": views,
        "image_size": image_size,
        **vision,
        "vision": not shared.no_vision,
        "headset": not shared.no_headset,
        "headset_feature": shared.headset_feature,
    }


@dataclass(frozen=True)
class StudentInputs:
    """The network's inputs for a batch [B]: float32 arrays and uint8 images (or None);
    ``latent``, where given, the frozen encoder's latent of those images (from a cache),
    which the network takes instead of running its backbone."""

    proprio: np.ndarray  # [B, 358]
    headset: np.ndarray  # [B, 24 | 9 | 0]
    images: np.ndarray | None  # [B, V, h, w] uint8
    latent: np.ndarray | None = None  # [B, V x F] float32


def student_inputs(config: Any, obs: Observation, latent: np.ndarray | None = None) -> StudentInputs:
    """The network's inputs of a batched observation (module doc); with ``latent`` (the
    frozen encoder's latent of the observation's images) the observation needs no images."""
    s = obs.state
    proprio = proprioception(s.body_pos, s.body_rot, s.body_linvel, s.body_angvel).astype(np.float32)
    batch = proprio.shape[0]
    if not config.headset:
        head = np.zeros((batch, 0), np.float32)
    else:
        sim_T, sim_vel = obs.simulated_headset()
        if config.headset_feature == "paper9":
            head = headset_feature(s.body_rot[:, 0], sim_T, obs.headset_pose)
        else:
            head = headset_tracking_feature(
                s.body_pos[:, 0], s.body_rot[:, 0], sim_T, sim_vel, obs.headset_pose, obs.headset_velocity
            )
        head = head.astype(np.float32)
    images = None
    if config.vision and latent is None:
        if obs.images is None:
            raise ValueError("this student uses images, and the observation has none")
        if obs.images.shape[1:] != (config.views, *config.image_size):
            raise ValueError(
                f"images of shape {obs.images.shape[1:]}; the student was built for "
                f"{(config.views, *config.image_size)}"
            )
        images = obs.images
    return StudentInputs(proprio, head, images, latent)


def as_tensors(
    inputs: StudentInputs,
    device: torch.device | str = "cpu",
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor | None]:
    """The inputs as tensors on ``device`` (images stay uint8 until the network)."""
    images = None if inputs.images is None else torch.from_numpy(np.ascontiguousarray(inputs.images)).to(device)
    return torch.from_numpy(inputs.proprio).to(device), torch.from_numpy(inputs.headset).to(device), images


def latent_tensor(inputs: StudentInputs, device: torch.device | str = "cpu") -> torch.Tensor | None:
    """The inputs' cached latent as a tensor on ``device`` (None where there is none)."""
    return None if inputs.latent is None else torch.from_numpy(inputs.latent).to(device)


def batch_one(obs: Observation) -> Observation:
    """A single observation as a batch of one."""
    return Observation(
        None if obs.images is None else obs.images[None],
        obs.headset_pose[None],
        obs.headset_velocity[None],
        obs.T_head_headset[None],
        np.asarray(obs.body_weight, dtype=np.float64).reshape(1),
        SimState.stack([obs.state]),
    )
