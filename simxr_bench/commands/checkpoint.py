"""``simxr-bench checkpoint upgrade OLD NEW``: a thin shell over :func:`simxr_bench.checkpoint.upgrade_checkpoint`."""

from __future__ import annotations

from pathlib import Path

import click

from ..checkpoint import load_checkpoint, upgrade_checkpoint


@click.group("checkpoint")
def checkpoint_group() -> None:
    """Checkpoint files (the project's format: simxr_bench/checkpoint.py)."""


@click.command("upgrade")
@click.argument("old", type=click.Path(path_type=Path))
@click.argument("new", type=click.Path(path_type=Path))
def upgrade_command(old: Path, new: Path) -> None:
    """Rewrite the checkpoint OLD, which you trust, in the safe form at NEW.

    Every command reads checkpoints with PyTorch's restricted loader
    (torch.load(weights_only=True)), which refuses files that hold Python
    objects, as loading those can run any code. Checkpoints written by older
    versions of the toolkit may hold such objects (numpy arrays). This command
    reads OLD with the unrestricted loader: run it only on a file you made
    yourself or otherwise trust. NEW (a file, or a run folder) then holds only
    tensors and plain values and loads everywhere.
    """
    target = upgrade_checkpoint(old, new)
    ckpt = load_checkpoint(target)
    click.echo(f"{old} -> {target}: {ckpt.method} checkpoint in the safe form (epoch {ckpt.epoch})")


checkpoint_group.add_command(upgrade_command)
