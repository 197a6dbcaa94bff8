"""The pose-pretrained encoder's file: a :mod:`simxr_bench.checkpoint` of method ``encoder``
holding plain dicts, tensors, strings and numbers only, so that it is read back with
``torch.load(weights_only=True)`` (no code runs on load).

Its ``config`` is an :class:`~.config.EncoderConfig`, ``model`` the
:class:`~.model.PoseEncoderNet`'s state dict (the backbone under ``encoder.``, the
joint head under ``head.``), ``dataset`` the identity of the dataset whose training
split it learned from, ``train_config`` the optimisation and the validation sequences,
``history`` one entry per epoch of each learning rate searched (training and validation
MPJPE, mm; ``selected`` marks the weights kept). A student that freezes it records
the file's SHA-256 (:attr:`PretrainedEncoder.sha256`).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import torch

from simxr_data.errors import InputError
from simxr_data.library import sha256_file

from ...checkpoint import checkpoint_file, load_checkpoint
from .config import EncoderConfig

METHOD = "encoder"
PREFIX = "encoder."  # the backbone's keys in the model's state dict
HEAD_PREFIX = "head."  # the joint head's


@dataclass(frozen=True, eq=False)
class PretrainedEncoder:
    """A pose-pretrained encoder as read from its file (module doc)."""

    path: Path  # the checkpoint file
    sha256: str  # of the file's bytes
    config: EncoderConfig
    state: dict[str, torch.Tensor]  # PoseEncoderNet's state dict
    dataset: dict  # SensorStream.identity() of the dataset it learned from
    train_config: dict
    history: list[dict]

    def backbone_state(self) -> dict[str, torch.Tensor]:
        """The :class:`~simxr_bench.policies.backbones.SiameseEncoder`'s state dict (a student's
        ``encoder``)."""
        return self._under(PREFIX)

    def head_state(self) -> dict[str, torch.Tensor]:
        """The linear joint head's state dict (a joint-latent student's ``encoder.head``)."""
        return self._under(HEAD_PREFIX)

    def _under(self, prefix: str) -> dict[str, torch.Tensor]:
        """The entries of the state dict under ``prefix``, named without it."""
        return {k[len(prefix) :]: v for k, v in self.state.items() if k.startswith(prefix)}

    def selected(self) -> dict:
        """The history entry of the weights kept (the lowest validation MPJPE)."""
        return next((h for h in self.history if h.get("selected")), {})


def load_encoder(path: str | Path) -> PretrainedEncoder:
    """Read an encoder's checkpoint (a file or its run folder; :func:`~simxr_bench.checkpoint.load_checkpoint`,
    ``weights_only=True``); anything else is a one-line :class:`~simxr_data.errors.InputError`
    naming the file."""
    target = checkpoint_file(path)
    if not target.exists():
        raise InputError(target, "encoder not found (train one: simxr-bench train encoder)")
    ckpt = load_checkpoint(target, METHOD)
    try:
        config = EncoderConfig.from_dict(ckpt.config)
        state = dict(ckpt.model)
    except (TypeError, ValueError) as exc:
        raise InputError(target, f"not an encoder of this toolkit's version ({exc})") from None
    return PretrainedEncoder(
        target,
        sha256_file(target),
        config,
        state,
        dict(ckpt.dataset or {}),
        dict(ckpt.train_config or {}),
        list(ckpt.history or []),
    )
