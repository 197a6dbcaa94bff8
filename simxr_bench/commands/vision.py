"""The students' vision options (``--encoder``, ``--mlp`` of ``train simxr`` and ``train kinpoly-v``)
and what they make of the network's fields."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import click
from click.core import ParameterSource

from ..policies.encoder.file import PretrainedEncoder, load_encoder
from ..policies.simxr.config import parse_mlp


def _mlp_option(ctx: click.Context, param: click.Parameter, value: str) -> tuple[int, ...]:
    try:
        return parse_mlp(value)
    except ValueError as exc:
        raise click.BadParameter(str(exc)) from None


def vision_options(f):
    """``--encoder PATH`` and ``--mlp``."""
    options = [
        click.option(
            "--encoder",
            type=click.Path(path_type=Path),
            help="A pose-pretrained encoder (run folder or checkpoint of simxr-bench train encoder), kept frozen: "
            "its backbone and norm are the student's, and the latent of every training frame is computed once "
            "into RUN/latents.npz (checked against the dataset and the encoder on every start). Default: the "
            "backbone trains end to end (the paper's).",
        ),
        click.option(
            "--mlp",
            default="paper",
            show_default=True,
            callback=_mlp_option,
            metavar="paper|cpu|W1,W2,...",
            help="The trunk's hidden widths: paper (2048,1536,1024,1024,512,512), cpu (512,256: sized for the "
            "2-core CPU scale over cached latents, not the paper's) or a list.",
        ),
    ]
    for option in reversed(options):
        f = option(f)
    return f


@dataclass(frozen=True)
class Vision:
    """The network fields the vision options set, and the encoder's file (None: end to end)."""

    backbone: str
    norm: str
    mlp: tuple[int, ...]
    frozen_encoder: str
    encoder: PretrainedEncoder | None

    def fields(self) -> dict:
        return {"backbone": self.backbone, "norm": self.norm, "mlp": self.mlp, "frozen_encoder": self.frozen_encoder}

    def describe(self, no_vision: bool) -> str:
        if no_vision:
            return "no backbone (--no-vision)"
        if self.encoder is None:
            return f"backbone {self.backbone}, end to end"
        return f"backbone {self.backbone}, frozen, pose-pretrained ({self.encoder.path}, {self.frozen_encoder[:12]}...)"


def student_vision(
    ctx: click.Context, encoder: Path | None, backbone: str, norm: str, no_vision: bool, mlp: tuple[int, ...]
) -> Vision:
    """The options' network fields: with ``--encoder`` its backbone and norm (a different
    ``--backbone`` or ``--norm`` given too is a usage error, as is ``--no-vision``)."""
    if encoder is None:
        return Vision(backbone, norm, mlp, "", None)
    if no_vision:
        raise click.UsageError("--encoder freezes the student's backbone; the --no-vision ablation runs none: drop one")
    pretrained = load_encoder(encoder)
    for name, given, theirs in (
        ("backbone", backbone, pretrained.config.backbone),
        ("norm", norm, pretrained.config.norm),
    ):
        if ctx.get_parameter_source(name) is not ParameterSource.DEFAULT and given != theirs:
            raise click.UsageError(f"--{name} {given}: the encoder {encoder} has {theirs}; drop --{name}")
    return Vision(pretrained.config.backbone, pretrained.config.norm, mlp, pretrained.sha256, pretrained)
