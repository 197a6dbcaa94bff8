"""``adt-shards``: ADT sequences as dataset shards, in the format of ``simxr-data render``.

Per ADT sequence folder (one shard, ``shard-NNNNN.mcap``, NNNNN its place in
the sorted list of folders):

1. **Frames** are the SLAM captures of ``video.vrs`` (30 Hz, both cameras
   together) inside the time the skeleton and the device trajectory cover
   (an end sample is held for up to one skeleton interval).
2. **Body**: the ADT skeleton interpolated to the capture times and fitted
   with SMPL-24 (:func:`~simxr_data.adt.fit.fit_sequence`) per run of tracked
   frames; runs longer than ``max_frames`` are split. Each piece is one
   sequence of the shard, named as ``fit-smpl`` names its clips
   (``adt_<sequence>_<run>_<piece>``); its skeleton (fitted bone lengths) is in
   the /sequence message.
3. **Headset**: ``T_world_headset = T_world_device @ T_device_cpf`` (ADT's
   trajectory, the VRS calibration's CPF), the rig's headset frame.
4. **Images**: monochrome as recorded, turned upright (Aria's SLAM cameras are
   mounted sideways; one clockwise quarter turn, as SimXR does) and area-
   resized to the output size (default: the rig's 160x120 turned, i.e. 120
   wide and 160 high). Camera models: the VRS calibration, turned and rescaled
   exactly (:mod:`simxr_data.cameras.rotate`).
5. **Labels**: uv and in-frame flags of the fitted joints from the real
   calibration. There is no rendered body to depth-test against, so
   ``visible`` equals ``in_frame`` (the /sequence message says so:
   ``"visibility": "in_frame"``).

The split is seeded and by ADT sequence (8:2 by default, as the paper).
/randomization carries no drawn values, only where the frame came from
(``{"source": "adt", "device_time_ns": ..., "vrs_frame": ...}``). Writing is
locked, resumable and atomic like ``render`` (the same helpers:
:mod:`simxr_data.locking`, :mod:`simxr_data.shards.dataset_writer`,
:mod:`simxr_data.pool`): a second run into the folder is refused, intact
finished shards are kept, a failed start leaves no dataset.json, index.parquet
and dataset.json are written last.
"""

from __future__ import annotations

import contextlib
import functools
import json
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

import cv2
import numpy as np
from scipy.spatial.transform import Rotation

from ..body import load_body
from ..cameras.rotate import turn_image
from ..errors import InputError
from ..frame_records import CameraFrame
from ..library import assign_split
from ..motion import MAX_SEQUENCE_FRAMES, MotionClip
from ..pool import run_jobs
from ..render.labels import CameraLabels, joint_labels, project_joints
from ..rig import Rig, load_rig, resolve_rig_path, upright_rig
from ..shards.calibration import calibration_fields
from ..shards.dataset_writer import DatasetWriter, config_hash, index_rows
from ..shards.frames import BodyFrame, write_frame_messages
from ..shards.index import describe_dataset
from ..shards.messages import frame_time_ns, sequence_cameras
from ..shards.writer import ShardInfo, ShardWriter
from ..skeleton import JOINT_INDEX
from ..timing import StageTimer
from .correspondence import CORE
from .fit import FitConfig, fit_sequence
from .fit_library import ADT_MIN_FRAMES, joints_at, valid_runs
from .reader import AdtSequence, device_poses_at, find_sequences, read_sequence
from .vrs import (
    SLAM_STREAMS,
    DepthRecording,
    SlamRecording,
    open_depth_recording,
    open_slam_recording,
)

HEAD = JOINT_INDEX["Head"]
PIECES_PER_SEQUENCE = 1000  # sequence index = folder index * this + piece (log times stay unique)


@dataclass(frozen=True)
class AdtShardConfig:
    """Arguments of :func:`write_adt_shards` (everything but ``out``, ``workers``,
    ``progress`` and ``command`` enters the dataset's configuration hash)."""

    path: Path
    out: Path
    rig: str = "aria"
    output_size: tuple[int, int] | None = None  # (width, height) upright; None: the rig's, turned
    seed: int = 0  # split seed
    test_fraction: float = 0.2
    min_frames: int = ADT_MIN_FRAMES
    max_frames: int = MAX_SEQUENCE_FRAMES
    fit: FitConfig = field(default_factory=FitConfig)
    workers: int = 2
    progress: bool = True
    command: tuple[str, ...] = ()

    def hashed(self) -> dict:
        d = asdict(self)
        for k in ("out", "workers", "progress", "command"):
            d.pop(k)
        d["path"] = str(Path(self.path).resolve())
        return d


@dataclass
class AdtShardReport:
    """What a run did: ADT sequences found, shards written / kept, sequences and frames
    in the dataset, skipped ADT sequences ("name: reason"), wall seconds."""

    out: Path
    adt_sequences: int = 0
    shards_written: int = 0
    shards_kept: int = 0
    sequences: int = 0
    frames: int = 0
    skipped: list[str] = field(default_factory=list)
    seconds: float = 0.0


# ------------------------------------------------------------------ one ADT sequence
def _check_rig(rig: Rig, where: Path) -> None:
    """ADT is recorded with Aria glasses: the rig must name Aria SLAM cameras."""
    missing = [c for c in rig.labels if c not in SLAM_STREAMS]
    if missing:
        raise InputError(
            where,
            f"rig {rig.name!r}: camera {missing[0]!r} is not an Aria SLAM camera "
            f"({', '.join(SLAM_STREAMS)}); use --rig aria or an Aria rig file",
        )


def _output_rig(rig: Rig, output_size: tuple[int, int], where: Path) -> tuple[Rig, dict[str, int]]:
    """``rig``'s cameras turned upright and rescaled to ``output_size``."""
    rig, turns = upright_rig(rig)
    w, h = rig.cameras[0].camera.size
    if output_size[0] > w or output_size[1] > h:
        raise InputError(
            where,
            f"output size {output_size[0]}x{output_size[1]} is larger than the upright {w}x{h} images: "
            f"they would be stored upscaled; use at most {w}x{h}, e.g. {w // 4}x{h // 4}",
        )
    if abs(output_size[0] / w - output_size[1] / h) > 1e-9:
        raise InputError(
            where,
            f"output size {output_size[0]}x{output_size[1]} is not a uniform scale of the "
            f"upright {w}x{h} images; use e.g. {w // 4}x{h // 4}",
        )
    return rig.rescaled(tuple(output_size)), turns


def _output_size(cfg: AdtShardConfig, rig: Rig) -> tuple[int, int]:
    return cfg.output_size or (rig.render.output_size[1], rig.render.output_size[0])


def _frames_in_range(seq: AdtSequence, rec: SlamRecording) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """VRS frame indices whose capture time the skeleton and trajectory cover, their
    joints [T, 51, 3] and device poses [T, 4, 4]."""
    hold = int(np.median(np.diff(seq.skeleton_t_ns))) if len(seq.skeleton_t_ns) > 1 else 0
    joints = joints_at(seq, rec.t_ns, hold)
    T_wd, known = device_poses_at(seq, rec.t_ns, hold)
    keep = np.flatnonzero(known)
    return keep, joints[keep], T_wd[keep]


def _fps(t_ns: np.ndarray) -> float:
    """Nominal frame rate of capture times (30 Hz for ADT's SLAM cameras)."""
    if len(t_ns) < 2:
        return 30.0
    return float(round(1e9 / float(np.median(np.diff(t_ns))), 3))


def _mean_mount(T_world_head: np.ndarray, T_world_headset: np.ndarray) -> tuple[np.ndarray, float, float]:
    """The mean ``T_head_headset`` over frames and its spread (m, deg): how the real
    device sat on the fitted head."""
    rel = np.einsum("tji,tjk->tik", T_world_head[:, :3, :3], T_world_headset[:, :3, :3])
    pos = np.einsum("tji,tj->ti", T_world_head[:, :3, :3], T_world_headset[:, :3, 3] - T_world_head[:, :3, 3])
    rots = Rotation.from_matrix(rel)
    mean = rots.mean()
    T = np.eye(4)
    T[:3, :3], T[:3, 3] = mean.as_matrix(), pos.mean(axis=0)
    spread_m = float(np.linalg.norm(pos - pos.mean(axis=0), axis=1).max())
    spread_deg = float(np.degrees((mean.inv() * rots).magnitude().max()))
    return T, spread_m, spread_deg


@dataclass(frozen=True, eq=False)
class _Source:
    """One ADT sequence being written: its data, recording and output cameras."""

    seq: AdtSequence
    rec: SlamRecording
    split: str
    cfg: AdtShardConfig
    mount_rig: Rig  # the --rig: its mount and name
    rig_out: Rig  # the recording's cameras, upright, at the output size
    turns: dict[str, int]
    depth: DepthRecording | None  # ADT's rendered depth, where the folder has it
    timer: StageTimer = field(default_factory=StageTimer)

    @functools.cached_property
    def joint_depth(self) -> np.ndarray:
        """Depth of each joint under the skin [24] (m): the default body's (Anny)."""
        return load_body("anny", None, None).joint_depth

    def has_depth(self, t_ns: np.ndarray) -> bool:
        """Whether a depth image of every camera was rendered at each capture time."""
        return self.depth is not None and all(self.depth.covers(c, t_ns) for c in self.rig_out.labels)

    @functools.cached_property
    def calibrations(self) -> dict[str, dict]:
        return {c.label: calibration_fields(c.camera) for c in self.rig_out.cameras}

    def _stored(self, raw: np.ndarray, label: str, size: tuple[int, int]) -> np.ndarray:
        """A raw (sideways, full-size) image as stored: turned upright, area-resized."""
        return cv2.resize(turn_image(raw, self.turns[label]), size, interpolation=cv2.INTER_AREA)

    def camera_frame(
        self, label: str, vrs_frame: int, T_world_headset: np.ndarray, joints: np.ndarray, use_depth: bool
    ) -> CameraFrame:
        """One camera's stored image and joint labels; with ``use_depth`` the body mask and
        depth-tested visibility from ADT's rendered depth (else visible = in frame)."""
        cam = self.rig_out.camera(label)
        image = self._stored(self.rec.image(label, vrs_frame), label, cam.camera.size)
        T_wc = T_world_headset @ cam.T_headset_camera
        proj = project_joints(joints, T_wc, cam.camera, cam.camera)
        distance = np.linalg.norm(proj.points, axis=1)
        if not use_depth:
            labels = CameraLabels(proj.uv, proj.in_frame, proj.in_frame.copy(), distance)
            return CameraFrame(image, np.zeros_like(image), None, T_wc, labels)
        with_body, scene = self.depth.at(label, int(self.rec.t_ns[vrs_frame]))
        body = ((with_body != scene) & (with_body > 0)).astype(np.uint8) * 255
        mask = self._stored(body, label, cam.camera.size) >= 128
        surface = self._surface_range(label, T_world_headset, joints, with_body) * proj.in_frame
        labels = joint_labels(proj, surface, mask, self.joint_depth)
        return CameraFrame(image, mask.astype(np.uint8) * 255, None, T_wc, labels)

    def _surface_range(
        self, label: str, T_world_headset: np.ndarray, joints: np.ndarray, z_depth: np.ndarray
    ) -> np.ndarray:
        """Range (m) of the rendered surface along each joint's ray [24] (0 = none), read at
        the joint's pixel of the raw depth image (z-depth, converted along the ray)."""
        raw = self.rec.rig.camera(label)
        T_wc = T_world_headset @ raw.T_headset_camera
        p = (joints - T_wc[:3, 3]) @ T_wc[:3, :3]
        uv = np.rint(np.nan_to_num(raw.camera.project(p), nan=-1.0)).astype(int)
        h, w = z_depth.shape
        inside = (uv[:, 0] >= 0) & (uv[:, 0] < w) & (uv[:, 1] >= 0) & (uv[:, 1] < h) & (p[:, 2] > 0)
        z = np.where(inside, z_depth[uv[:, 1].clip(0, h - 1), uv[:, 0].clip(0, w - 1)], 0.0)
        return z * np.linalg.norm(p, axis=1) / np.where(p[:, 2] > 0, p[:, 2], 1.0)


@dataclass(frozen=True, eq=False)
class _Piece:
    """One sequence of the shard: a fitted clip and the recording frames it covers."""

    sequence_id: str
    index: int  # the sequence's number in the dataset (log times)
    clip: MotionClip
    residual: np.ndarray  # [T, 51] fit residual (m)
    vrs_frames: np.ndarray  # [T]
    T_world_headset: np.ndarray  # [T, 4, 4]


def shard_sequence(
    folder: Path, shard_path: Path, folder_index: int, split: str, cfg: AdtShardConfig, mount_rig: Rig
) -> ShardInfo:
    """Fit and write one ADT sequence folder as one shard (raises InputError on bad input)."""
    seq = read_sequence(folder)
    rec = open_slam_recording(folder, mount_rig.labels)
    rig_out, turns = _output_rig(rec.rig, _output_size(cfg, mount_rig), rec.path)
    frames, joints, T_world_device = _frames_in_range(seq, rec)
    runs = valid_runs(joints, cfg.min_frames)
    if not runs:
        raise InputError(
            folder,
            f"no run of {cfg.min_frames}+ SLAM frames inside the skeleton's time with all "
            f"joints tracked ({len(frames)} of {len(rec.t_ns)} frames overlap it)",
        )
    source = _Source(seq, rec, split, cfg, mount_rig, rig_out, turns, open_depth_recording(folder, mount_rig.labels))
    T_world_headset = T_world_device @ rec.T_device_cpf
    rows = []
    with ShardWriter(shard_path) as writer:
        for r, (a, b) in enumerate(runs):
            fit = fit_sequence(joints[a:b], cfg.fit)
            body = (
                {"model": "smpl24-fit", "shape": {}}
                if fit.betas is None
                else {"model": "smpl", "shape": {f"beta{i}": round(float(v), 5) for i, v in enumerate(fit.betas)}}
            )
            clip = MotionClip(
                _fps(rec.t_ns[frames[a:b]]),
                fit.root_translation,
                fit.local_quats,
                fit.skeleton,
                {"source_file": folder.name, "body": body},
            )
            for k, part in enumerate(clip.split_sequences(cfg.max_frames, cfg.min_frames)):
                lo = part.metadata["frame_offset"]
                hi = lo + part.num_frames
                piece = _Piece(
                    f"adt_{seq.name}_{r:02d}_{k:03d}",
                    folder_index * PIECES_PER_SEQUENCE + len(rows),
                    part,
                    fit.residual[lo:hi],
                    frames[a + lo : a + hi],
                    T_world_headset[a + lo : a + hi],
                )
                rows.append(_write_piece(writer, source, piece))
        return writer.commit(rows)


def _write_piece(writer: ShardWriter, src: _Source, piece: _Piece) -> dict:
    """The /sequence message and every frame of ``piece``; returns its index row."""
    clip, seq = piece.clip, src.seq
    positions, rotations = clip.global_transforms()
    T_world_head = np.tile(np.eye(4), (clip.num_frames, 1, 1))
    T_world_head[:, :3, :3], T_world_head[:, :3, 3] = rotations[:, HEAD], positions[:, HEAD]
    mount, spread_m, spread_deg = _mean_mount(T_world_head, piece.T_world_headset)
    first = writer.messages
    t0 = frame_time_ns(piece.index, 0, clip.fps)
    device_t = src.rec.t_ns[piece.vrs_frames]
    core = piece.residual[:, CORE]
    use_depth = src.has_depth(device_t)
    writer.write_project(
        "/sequence",
        {
            "sequence": piece.sequence_id,
            "index": piece.index,
            "motion_id": seq.name,
            "activity": "adt",
            "split": src.split,
            "seed": src.cfg.seed,
            "frame_start": int(piece.vrs_frames[0]),
            "frames": clip.num_frames,
            "fps": clip.fps,
            "skeleton_offsets": clip.skeleton.offsets,
            "joint_names": list(clip.skeleton.names),
            "body": clip.metadata["body"],
            "root_scale": 1.0,
            "T_head_headset": src.mount_rig.T_head_headset,
            "T_head_headset_measured": mount,
            "mount_spread": {"m": spread_m, "deg": spread_deg},
            "render_size": list(src.rec.rig.cameras[0].camera.size),
            "output_size": list(src.rig_out.cameras[0].camera.size),
            "cameras": sequence_cameras(src.rig_out),
            "image_quarter_turns": src.turns,
            "source": "adt",
            "adt_sequence": seq.name,
            "device_serial": seq.serial,
            "skeleton": seq.skeleton_name,
            "vrs_frames": piece.vrs_frames,
            "device_time_ns": device_t,
            "visibility": "depth" if use_depth else "in_frame",
            "fit_error_mm": {"mean": float(np.nanmean(core) * 1000), "max": float(np.nanmax(core) * 1000)},
        },
        t0,
    )
    T_headset_cams = {c.label: c.T_headset_camera for c in src.rig_out.cameras}
    for t in range(clip.num_frames):
        T_wh, vrs_frame = piece.T_world_headset[t], int(piece.vrs_frames[t])
        cams = {
            label: src.camera_frame(label, vrs_frame, T_wh, positions[t], use_depth) for label in src.rig_out.labels
        }
        body = BodyFrame(positions[t], rotations[t], clip.root_translation[t], clip.local_quats[t])
        origin = {"source": "adt", "device_time_ns": int(device_t[t]), "vrs_frame": vrs_frame}
        write_frame_messages(
            writer,
            frame_time_ns(piece.index, t, clip.fps),
            t,
            cams,
            T_wh,
            T_headset_cams,
            body,
            origin,
            src.calibrations,
            use_depth,
            False,
            src.timer,
        )
    return {
        "sequence": piece.sequence_id,
        "frame_start": int(piece.vrs_frames[0]),
        "frames": clip.num_frames,
        "split": src.split,
        "motion_id": seq.name,
        "activity": "adt",
        "seed": src.cfg.seed,
        "rig": src.mount_rig.name,
        "start_time_ns": t0,
        "end_time_ns": frame_time_ns(piece.index, clip.num_frames - 1, clip.fps),
        "messages": writer.messages - first,
        "body_shape": json.dumps(clip.metadata["body"]["shape"], sort_keys=True),
    }


# ------------------------------------------------------------------ the dataset
def _config_hash(cfg: AdtShardConfig) -> str:
    return config_hash(cfg.hashed())


def _description(
    cfg: AdtShardConfig, rig: Rig, complete: bool, sequences=0, frames=0, shards=0, planned: int = 0
) -> dict:
    upright, _ = upright_rig(rig)
    out = _output_size(cfg, rig)
    return describe_dataset(
        upright.rescaled(tuple(out)),
        upright.cameras[0].camera.size,
        out,
        False,
        False,
        cfg.command,
        cfg.hashed(),
        _config_hash(cfg),
        complete,
        sequences,
        frames,
        shards,
        planned_shards=planned,  # what verify reports of a run that stopped
        source="adt",
        calibration="per sequence, from each video.vrs (see the /sequence messages); "
        "'rig' is the shipped rig, turned upright",
    )


def _shard_job(job: tuple) -> ShardInfo | InputError:
    """One shard (in a worker or here): its ShardInfo, or the InputError of a bad folder."""
    try:
        return shard_sequence(*job)
    except InputError as err:
        return err


def _run_jobs(todo: list[tuple], workers: int) -> Iterator[tuple[tuple, ShardInfo | InputError]]:
    """(job, outcome) as each job finishes: in this process, or in ``workers`` processes
    (:func:`simxr_data.pool.run_jobs`)."""
    yield from run_jobs(_shard_job, todo, workers, describe=lambda job: f"writing {job[1].name} ({job[0].name})")


def write_adt_shards(cfg: AdtShardConfig, progress=None) -> AdtShardReport:
    """Write (or finish writing) the ADT dataset ``cfg`` describes; see the module doc.
    ``progress(name, total)`` is called once with name "" before the ``total`` ADT sequences
    to write start, then as each is done (or skipped)."""
    t_start = time.perf_counter()
    folders = find_sequences(cfg.path)
    single = len(folders) == 1 and Path(cfg.path) == folders[0]
    rig = load_rig(cfg.rig)
    _check_rig(rig, resolve_rig_path(cfg.rig))
    _output_rig(rig, _output_size(cfg, rig), resolve_rig_path(cfg.rig))  # refuse a bad size before writing
    with DatasetWriter(cfg.out, "simxr-data adt-shards", _config_hash(cfg)) as folder:
        return _write_locked(cfg, folder, folders, single, rig, progress, t_start)


def _write_locked(
    cfg: AdtShardConfig,
    folder_writer: DatasetWriter,
    folders: list[Path],
    single: bool,
    rig: Rig,
    progress,
    t_start: float,
) -> AdtShardReport:
    splits = assign_split([f.name for f in folders], cfg.seed, cfg.test_fraction)
    out = folder_writer.out
    report = AdtShardReport(out, adt_sequences=len(folders))
    done: dict[int, ShardInfo] = {}
    todo = []
    for i, folder in enumerate(folders):
        path = out / f"shard-{i:05d}.mcap"
        info = folder_writer.kept(path.name, None)
        if info is not None:
            done[i] = info
        else:
            todo.append((folder, path, i, splits[folder.name], cfg, rig))
    report.shards_kept = len(done)
    if todo:
        if progress:
            progress("", len(todo))
        jobs = _run_jobs(todo, cfg.workers)
        with folder_writer.writing(_description(cfg, rig, False, planned=len(folders))), contextlib.closing(jobs):
            for job, outcome in jobs:
                folder, i = job[0], job[2]
                if progress:
                    progress(folder.name, len(todo))
                if isinstance(outcome, InputError):
                    if single:
                        raise outcome
                    report.skipped.append(f"{folder.name}: {outcome.problem}")
                    continue
                done[i] = outcome
                report.shards_written += 1
    rows = index_rows(done)
    report.sequences, report.frames = len(rows), sum(int(r["frames"]) for r in rows)
    folder_writer.finish(
        rows, _description(cfg, rig, True, report.sequences, report.frames, len(done), planned=len(folders))
    )
    report.seconds = time.perf_counter() - t_start
    return report


__all__ = ["AdtShardConfig", "AdtShardReport", "shard_sequence", "write_adt_shards"]
