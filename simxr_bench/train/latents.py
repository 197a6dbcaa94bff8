"""The image latents a trainer feeds its student: end to end, or a frozen encoder's, cached per frame.

A sequence's images are fixed by its reference frame, so with a frozen,
pose-pretrained backbone (:mod:`simxr_bench.policies.encoder`) the image latent
of every frame the training reads can be computed once. A trainer asks a
**latent provider** for the latents of (sequence index, frame) keys, the
sequences being its training sequences in order:

* :class:`EndToEndLatents` (the paper's training, the default): the rollout acts
  on the observation's images; a minibatch's latents come from its images, read
  from the :class:`~simxr_bench.sensors.SensorStream`, through the student's own
  backbone, with gradients into it;
* :class:`CachedLatents` (a frozen encoder): both come from a
  :class:`LatentTable`, so no backbone runs in training and the observations carry
  no images.

The cache is one file beside the run, ``RUN/latents.npz`` (numpy's npz, read
with ``allow_pickle=False``): ``latents`` [N, V x F] float32 (every frame of
every training sequence, in order), ``offsets`` [S + 1] (sequence s holds rows
``offsets[s]:offsets[s + 1]``) and ``header``, a JSON string: ``format``
("simxr-latents"), ``version``, ``dataset_hash`` (the dataset's
``config_hash``), ``encoder_sha256`` (of the encoder's file), ``sequences``,
``frames``, ``dim`` and ``latents_sha256`` (of the latents' bytes). It is
written to a temporary name and renamed (:func:`simxr_data.atomic.atomic_path`),
so a run killed while writing it leaves no cache, and the next run computes it
again. On load everything is checked: another dataset, another encoder, other
sequences or damaged latents are a one-line
:class:`~simxr_data.errors.InputError` naming the file (exit 2).
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

from simxr_data.atomic import atomic_path
from simxr_data.errors import InputError

from ..policies.encoder.file import PretrainedEncoder
from ..policies.simxr.model import SimXRNet
from ..sensors import SensorStream

CACHE_FILE = "latents.npz"
FORMAT = "simxr-latents"
VERSION = 1
_AGAIN = "delete it and run again to compute it anew"


@dataclass(frozen=True, eq=False)
class LatentTable:
    """Every frame's latent of some sequences (module doc: ``latents``, ``offsets``)."""

    sequences: tuple[str, ...]
    offsets: np.ndarray  # [S + 1] int64
    latents: np.ndarray  # [N, D] float32

    @property
    def dim(self) -> int:
        return int(self.latents.shape[1])

    def frames(self) -> list[int]:
        return np.diff(self.offsets).tolist()

    def rows(self, sequence: np.ndarray, frame: np.ndarray) -> np.ndarray:
        """Latents [B, D] of frames ``frame`` [B] of sequences ``sequence`` [B] (indices)."""
        return self.latents[self.offsets[np.asarray(sequence, np.int64)] + np.asarray(frame, np.int64)]

    def checksum(self) -> str:
        return hashlib.sha256(np.ascontiguousarray(self.latents).tobytes()).hexdigest()


@torch.no_grad()
def compute_latents(
    stream: SensorStream, sequences: list[str], encoder: nn.Module, device: torch.device | str = "cpu", batch: int = 64
) -> LatentTable:
    """The latents of every frame of ``sequences`` through ``encoder`` (a
    :class:`~simxr_bench.policies.backbones.SiameseEncoder`, run in eval mode), in
    batches of ``batch`` frames of one sequence."""
    was_training = encoder.training
    encoder.eval()
    parts, counts = [], []
    for name in sequences:
        images = stream.sensors(name).images
        for start in range(0, images.shape[0], batch):
            chunk = torch.from_numpy(np.ascontiguousarray(images[start : start + batch])).to(device)
            parts.append(encoder(chunk).float().cpu().numpy())
        counts.append(images.shape[0])
    encoder.train(was_training)
    offsets = np.concatenate([[0], np.cumsum(counts)]).astype(np.int64)
    return LatentTable(tuple(sequences), offsets, np.ascontiguousarray(np.concatenate(parts), dtype=np.float32))


def save_latent_cache(path: str | Path, table: LatentTable, dataset_hash: str, encoder_sha256: str) -> Path:
    """Write ``table`` atomically to ``path`` with its header (module doc); stale temporary
    files of an earlier, killed write are removed first."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    for stale in path.parent.glob(f".{path.name}.*.tmp"):
        stale.unlink(missing_ok=True)
    header = {
        "format": FORMAT,
        "version": VERSION,
        "dataset_hash": dataset_hash,
        "encoder_sha256": encoder_sha256,
        "sequences": list(table.sequences),
        "frames": table.frames(),
        "dim": table.dim,
        "latents_sha256": table.checksum(),
    }
    with atomic_path(path) as tmp, open(tmp, "wb") as f:
        np.savez(f, latents=table.latents, offsets=table.offsets, header=np.array(json.dumps(header)))
    return path


def load_latent_cache(
    path: str | Path,
    dataset_hash: str,
    encoder_sha256: str,
    sequences: list[str],
    encoder_file: str | Path = "--encoder",
) -> LatentTable:
    """Read and check a cache (module doc): it must hold the latents of ``sequences`` of the
    dataset with ``dataset_hash`` through the encoder with ``encoder_sha256`` (the file
    ``encoder_file``), undamaged; anything else is a one-line InputError naming ``path``."""
    path = Path(path)
    try:
        with np.load(path, allow_pickle=False) as data:
            header = json.loads(str(data["header"]))
            latents, offsets = data["latents"], data["offsets"]
    except Exception as exc:  # noqa: BLE001 - np.load and zipfile raise many types for a bad file
        raise InputError(path, f"is not a readable latent cache ({type(exc).__name__}); {_AGAIN}") from None
    if not isinstance(header, dict) or header.get("format") != FORMAT:
        raise InputError(path, f"is not a {FORMAT} file; {_AGAIN}")
    if int(header.get("version", 0)) > VERSION:
        raise InputError(path, f"latent cache version {header['version']} is newer than this toolkit's {VERSION}")
    if header.get("dataset_hash") != dataset_hash:
        raise InputError(
            path,
            f"holds the latents of another dataset (config hash {header.get('dataset_hash')}, this dataset's is "
            f"{dataset_hash}): train on the dataset of this run, or into another --out",
        )
    if header.get("encoder_sha256") != encoder_sha256:
        raise InputError(
            path,
            f"was computed with another encoder (SHA-256 {str(header.get('encoder_sha256'))[:12]}..., "
            f"{encoder_file} has {encoder_sha256[:12]}...): give the encoder this run started with, "
            "or train into another --out",
        )
    if header.get("sequences") != list(sequences):
        raise InputError(
            path,
            f"holds the latents of other sequences ({len(header.get('sequences') or [])} against this run's "
            f"{len(sequences)}): use the same split options, or train into another --out",
        )
    table = LatentTable(tuple(sequences), offsets.astype(np.int64), latents)
    if (
        latents.dtype != np.float32
        or latents.ndim != 2
        or offsets.shape != (len(sequences) + 1,)
        or table.frames() != header.get("frames")
        or int(offsets[-1]) != latents.shape[0]
        or table.checksum() != header.get("latents_sha256")
    ):
        raise InputError(path, f"is damaged (its latents do not match its header); {_AGAIN}")
    return table


def open_latent_cache(
    run_dir: str | Path,
    stream: SensorStream,
    sequences: list[str],
    encoder: nn.Module,
    encoder_sha256: str,
    encoder_file: str | Path = "--encoder",
    device: torch.device | str = "cpu",
) -> LatentTable:
    """The run's cache (``run_dir/latents.npz``), checked (:func:`load_latent_cache`); computed
    with ``encoder`` and written first where there is none. What is returned is what the
    file holds, read back and verified."""
    path = Path(run_dir) / CACHE_FILE
    dataset_hash = str(stream.identity().get("config_hash"))
    if not path.exists():
        table = compute_latents(stream, sequences, encoder, device)
        save_latent_cache(path, table, dataset_hash, encoder_sha256)
    return load_latent_cache(path, dataset_hash, encoder_sha256, sequences, encoder_file)


class EndToEndLatents:
    """The paper's training: latents from the images, through the student's own backbone
    (zeros without vision), with gradients (module doc)."""

    frozen = False  # the latents change as the backbone trains: computed in each step's graph

    def __init__(self, stream: SensorStream, sequences: list[str], model: SimXRNet, device: torch.device | str):
        self.stream, self.sequences, self.model, self.device = stream, sequences, model, device
        self.needs_images = model.encoder is not None  # the rollout's observations carry images

    def rollout(self, sequence: np.ndarray, frame: np.ndarray) -> np.ndarray | None:
        """The latents the rollout acts on: none, the student encodes the observed images."""
        return None

    def latent(self, sequence: np.ndarray, frame: np.ndarray) -> torch.Tensor:
        """[B, V x F] latents of a minibatch's (sequence index, frame) keys."""
        if self.model.encoder is None:
            return self.model.image_latent(None, len(sequence))
        images = np.stack([self.stream.sensors(self.sequences[int(s)]).images[int(f)] for s, f in zip(sequence, frame)])
        return self.model.image_latent(torch.from_numpy(images).to(self.device), len(sequence))


class CachedLatents:
    """A frozen encoder's latents from the run's :class:`LatentTable` (module doc)."""

    needs_images = False
    frozen = True  # a frame's latent never changes: a trainer may look it up once per update

    def __init__(self, table: LatentTable, device: torch.device | str):
        self.table, self.device = table, device

    def rollout(self, sequence: np.ndarray, frame: np.ndarray) -> np.ndarray:
        return self.table.rows(sequence, frame)

    def latent(self, sequence: np.ndarray, frame: np.ndarray) -> torch.Tensor:
        return torch.from_numpy(self.table.rows(sequence, frame)).to(self.device)


def check_encoder_fits(encoder: PretrainedEncoder, model: SimXRNet, stream: SensorStream) -> None:
    """A one-line InputError naming the encoder's file where it does not fit the student or
    the dataset: another SHA-256 than the student records, another backbone, other images,
    or another dataset (it must have learned from this dataset's training split)."""
    config, ec = model.config, encoder.config
    if encoder.sha256 != config.frozen_encoder:
        raise InputError(
            encoder.path,
            f"has SHA-256 {encoder.sha256[:12]}...; the student was built for {config.frozen_encoder[:12]}...",
        )
    if (ec.backbone, ec.norm) != (config.backbone, config.norm):
        raise InputError(
            encoder.path,
            f"is a {ec.backbone} backbone with {ec.norm} norm; the student's is {config.backbone} with {config.norm}",
        )
    if (ec.views, *ec.image_size) != (config.views, *config.image_size):
        raise InputError(
            encoder.path,
            f"sees {ec.views} views of {ec.image_size[1]}x{ec.image_size[0]}; the student "
            f"{config.views} of {config.image_size[1]}x{config.image_size[0]}",
        )
    ours = stream.identity().get("config_hash")
    if encoder.dataset.get("config_hash") != ours:
        raise InputError(
            encoder.path,
            f"was pretrained on another dataset (config hash {encoder.dataset.get('config_hash')}, this one's "
            f"{ours}): pretrain one on this dataset's training split (simxr-bench train encoder)",
        )


def latent_provider(
    stream: SensorStream,
    sequences: list[str],
    model: SimXRNet,
    run_dir: str | Path,
    encoder: PretrainedEncoder | None = None,
    device: torch.device | str = "cpu",
) -> EndToEndLatents | CachedLatents:
    """The provider of a student (module doc): with a frozen encoder (``model.frozen``, the
    encoder's file given as ``encoder``) its weights are loaded into the student's backbone
    and the run's cache opened (computed where there is none); else end to end."""
    if not model.frozen:
        if encoder is not None:
            raise ValueError("an encoder was given for a student that trains its backbone end to end")
        return EndToEndLatents(stream, sequences, model, device)
    if encoder is None:
        raise ValueError(
            f"the student freezes the encoder {model.config.frozen_encoder[:12]}...: give its file (--encoder)"
        )
    check_encoder_fits(encoder, model, stream)
    model.load_frozen_encoder(encoder.backbone_state(), encoder.head_state())
    table = open_latent_cache(run_dir, stream, sequences, model.encoder, encoder.sha256, encoder.path, device)
    if table.dim != model.latent_dim:
        raise InputError(
            Path(run_dir) / CACHE_FILE,
            f"holds latents of {table.dim} numbers; this student takes {model.latent_dim} "
            f"(latent {model.config.latent!r}): train into another --out",
        )
    model.set_latent_statistics(torch.from_numpy(table.latents))
    return CachedLatents(table, device)
