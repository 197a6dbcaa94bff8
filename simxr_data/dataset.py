"""Read a rendered dataset: ``simxr_data.Dataset(DIR)``, random access and torch.

>>> ds = Dataset("out/")                        # doctest: +SKIP
>>> frame = ds.frame(ds.sequence_ids[0], 10)    # one frame: images, poses, labels
>>> seq = ds.sequence(ds.sequence_ids[0])       # a whole sequence, stacked arrays
>>> loader = ds.dataloader(split="train", num_workers=2)

Random access reads only the chunks holding the asked frames (MCAP chunk
index), never whole shards. Every chunk read is checked against its CRC (and
each shard's summary against the footer's): damaged data raises
:class:`~simxr_data.errors.InputError` naming the shard and the sequence. Frames and units: world Z up, metres; poses 4x4
``T_world_x``; quaternions (x, y, z, w); pixels at the output size.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .shards.index import read_dataset_json, read_index
from .shards.messages import frame_time_ns
from .shards.reader import ShardPool, ShardReader, decode_depth, decode_image, decode_pose


@dataclass(frozen=True, eq=False)
class Frame:
    """One frame. Arrays per camera are in ``Dataset.cameras`` order (V cameras).

    Attributes:
        images: [V, h, w] uint8 monochrome images.
        masks: [V, h, w] uint8 body masks (255 = body), or None if not rendered.
        depth: [V, h, w] float32 range along the ray (m, 0 = no body), or None.
        headset_pose: [4, 4] T_world_headset.
        camera_poses: [V, 4, 4] T_world_camera.
        joints: [24, 3] global joint positions (m).
        local_quats: [24, 4] local joint rotations (x, y, z, w).
        root_translation: [3] pelvis position (m).
        uv: [V, 24, 2] joint pixels; in_frame, visible: [V, 24] bool.
        randomization: the drawn values of the frame.
    """

    images: np.ndarray
    masks: np.ndarray | None
    depth: np.ndarray | None
    headset_pose: np.ndarray
    camera_poses: np.ndarray
    joints: np.ndarray
    local_quats: np.ndarray
    root_translation: np.ndarray
    uv: np.ndarray
    in_frame: np.ndarray
    visible: np.ndarray
    randomization: dict[str, Any] = field(default_factory=dict)


class Dataset:
    """A dataset folder written by ``simxr-data render``."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.meta = read_dataset_json(self.root)
        self.rows = {r["sequence"]: r for r in read_index(self.root)}
        self.cameras: tuple[str, ...] = tuple(self.meta["cameras"])
        self._pool = ShardPool(self.root)
        self._info: dict[str, dict] = {}

    # ------------------------------------------------------------ index
    @property
    def sequence_ids(self) -> list[str]:
        return list(self.rows)

    def __len__(self) -> int:
        return len(self.rows)

    def frames(self, sequence: str) -> int:
        return int(self._row(sequence)["frames"])

    def split(self, name: str) -> list[str]:
        """Sequence ids of one split ("train" or "test")."""
        return [s for s, r in self.rows.items() if r["split"] == name]

    def _row(self, sequence: str) -> dict:
        if sequence not in self.rows:
            raise KeyError(f"no sequence {sequence!r} in {self.root}")
        return self.rows[sequence]

    def _time(self, sequence: str, frame: int) -> int:
        info = self.info(sequence)
        if not 0 <= frame < int(info["frames"]):
            raise IndexError(f"frame {frame} out of range for {sequence} ({info['frames']} frames)")
        return frame_time_ns(int(info["index"]), frame, float(info["fps"]))

    def info(self, sequence: str) -> dict:
        """The sequence's /sequence message: ids, fps, skeleton offsets, body, cameras."""
        if sequence not in self._info:
            row = self._row(sequence)
            t = int(row["start_time_ns"])
            reader = self._shard(row["shard"], sequence)
            for topic, _, data in reader.messages(t, t, ["/sequence"], sequence):
                try:
                    self._info[sequence] = reader.decode_project(topic, data)
                except ValueError as exc:  # damaged JSON or protobuf
                    raise reader.damaged(sequence, exc) from None
            if sequence not in self._info:
                raise InputError(self.root / row["shard"], f"no /sequence message for {sequence}")
        return self._info[sequence]

    # ------------------------------------------------------------ reading
    def _shard(self, shard: str, sequence: str):
        """The open reader of ``shard``; an unreadable shard's error names ``sequence`` too."""
        try:
            return self._pool.get(shard)
        except InputError as err:
            raise InputError(err.path, f"sequence {sequence}: {err.problem}") from None

    def _read(self, sequence: str, start: int, stop: int) -> list[Frame]:
        row = self._row(sequence)
        t0, t1 = self._time(sequence, start), self._time(sequence, stop - 1)
        per_time: dict[int, dict[str, bytes]] = {}
        reader = self._shard(row["shard"], sequence)
        for topic, t, data in reader.messages(t0, t1, sequence=sequence):
            if topic != "/sequence":
                per_time.setdefault(t, {})[topic] = data
        times = sorted(per_time)
        if len(times) != stop - start:
            raise InputError(
                self.root / row["shard"], f"{sequence}: expected {stop - start} frames, found {len(times)}"
            )
        info = self.info(sequence)
        T_hc = np.stack([np.asarray(info["cameras"][c]["T_headset_camera"], dtype=np.float64) for c in self.cameras])
        try:
            return [self._decode(per_time[t], T_hc, reader) for t in times]
        except Exception as exc:  # noqa: BLE001 - protobuf, JSON, PNG or shape errors: damaged data
            raise reader.damaged(sequence, exc) from None

    def _decode(self, msgs: dict[str, bytes], T_headset_cameras: np.ndarray, reader: ShardReader) -> Frame:
        cams = self.cameras
        images = np.stack([decode_image(msgs[f"/{c}/image"]) for c in cams])
        masks = np.stack([decode_image(msgs[f"/{c}/mask"]) for c in cams]) if f"/{cams[0]}/mask" in msgs else None
        depth = np.stack([decode_depth(msgs[f"/{c}/depth"]) for c in cams]) if f"/{cams[0]}/depth" in msgs else None
        state = reader.decode_project("/body/state", msgs["/body/state"])
        vis = reader.decode_project("/visibility", msgs["/visibility"])["cameras"]
        T_wh = decode_pose(msgs["/headset/pose"])
        return Frame(
            images=images,
            masks=masks,
            depth=depth,
            headset_pose=T_wh,
            camera_poses=T_wh @ T_headset_cameras,
            joints=np.asarray(state["joint_positions"]),
            local_quats=np.asarray(state["local_quats_xyzw"]),
            root_translation=np.asarray(state["root_translation"]),
            uv=np.stack([np.asarray(vis[c]["uv"]) for c in cams]),
            in_frame=np.stack([np.asarray(vis[c]["in_frame"], bool) for c in cams]),
            visible=np.stack([np.asarray(vis[c]["visible"], bool) for c in cams]),
            randomization=reader.decode_project("/randomization", msgs["/randomization"]),
        )

    def frame(self, sequence: str, index: int) -> Frame:
        """Frame ``index`` of ``sequence`` (reads one chunk or two)."""
        self.info(sequence)
        return self._read(sequence, index, index + 1)[0]

    def sequence(self, sequence: str, start: int = 0, stop: int | None = None) -> dict[str, np.ndarray]:
        """Frames ``start:stop`` stacked: images [T, V, h, w] uint8, headset_pose [T, 4, 4],
        camera_poses [T, V, 4, 4], joints [T, 24, 3], local_quats [T, 24, 4],
        root_translation [T, 3], uv [T, V, 24, 2], in_frame / visible [T, V, 24]
        (and masks / depth where rendered)."""
        self.info(sequence)
        stop = self.frames(sequence) if stop is None else stop
        frames = self._read(sequence, start, stop)
        out = {
            k: np.stack([getattr(f, k) for f in frames])
            for k in (
                "images",
                "headset_pose",
                "camera_poses",
                "joints",
                "local_quats",
                "root_translation",
                "uv",
                "in_frame",
                "visible",
            )
        }
        for k in ("masks", "depth"):
            if getattr(frames[0], k) is not None:
                out[k] = np.stack([getattr(f, k) for f in frames])
        return out

    # ------------------------------------------------------------ torch
    def torch_dataset(self, split: str | None = None):
        """A ``torch.utils.data.Dataset`` of whole sequences (see :class:`TorchSequences`)."""
        return TorchSequences(self, self.split(split) if split else self.sequence_ids)

    def dataloader(
        self, split: str | None = None, batch_size: int = 1, num_workers: int = 0, shuffle: bool = False, **kwargs
    ):
        """A DataLoader over sequences, zero-padded to the longest in each batch (``length`` [B])."""
        import torch

        return torch.utils.data.DataLoader(
            self.torch_dataset(split),
            batch_size=batch_size,
            shuffle=shuffle,
            num_workers=num_workers,
            collate_fn=pad_collate,
            **kwargs,
        )

    def __getstate__(self) -> dict:
        return {"root": self.root}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["root"])


# ------------------------------------------------------------------ torch
def _torch_base():
    import torch.utils.data

    return torch.utils.data.Dataset


class TorchSequences(_torch_base()):
    """Whole sequences as tensors: ``images`` [T, V, 1, h, w] uint8, ``headset_pose``
    [T, 4, 4], ``camera_poses`` [T, V, 4, 4], ``joints`` [T, 24, 3], ``local_quats``
    [T, 24, 4], ``root_translation`` [T, 3] (float32), ``uv`` [T, V, 24, 2], ``in_frame``
    and ``visible`` [T, V, 24] (bool), ``length`` T and the ``sequence`` id.

    Worker-safe: shard files are opened lazily in each DataLoader worker process.
    """

    def __init__(self, dataset: Dataset, sequences: list[str]):
        self.dataset, self.sequences = dataset, list(sequences)

    def __len__(self) -> int:
        return len(self.sequences)

    def __getitem__(self, i: int) -> dict:
        import torch

        seq = self.dataset.sequence(self.sequences[i])
        out = {k: torch.from_numpy(np.ascontiguousarray(v)) for k, v in seq.items()}
        out["images"] = out["images"].unsqueeze(2)
        for k in ("headset_pose", "camera_poses", "joints", "local_quats", "root_translation", "uv"):
            out[k] = out[k].float()
        out["length"] = int(seq["images"].shape[0])
        out["sequence"] = self.sequences[i]
        return out


def pad_collate(items: list[dict]) -> dict:
    """Stack sequences, zero-padding the time axis to the longest; ``length`` [B] holds T."""
    import torch

    T = max(it["length"] for it in items)
    out: dict[str, Any] = {
        "length": torch.tensor([it["length"] for it in items]),
        "sequence": [it["sequence"] for it in items],
    }
    for k, v in items[0].items():
        if not isinstance(v, torch.Tensor):
            continue
        batch = torch.zeros((len(items), T) + tuple(v.shape[1:]), dtype=v.dtype)
        for b, it in enumerate(items):
            batch[b, : it["length"]] = it[k]
        out[k] = batch
    return out
