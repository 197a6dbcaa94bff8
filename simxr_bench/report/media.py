"""The report's per-sequence media: error over time, contact sheet, video.

From the evaluations' trajectories sidecars (:mod:`.episodes`) and the
dataset they name (:mod:`.sequence`), for one sequence (``sequence``, default:
the first sequence present in every sidecar):

* ``error_over_time`` (:mod:`.error_plot`) and ``contact_sheet``
  (:mod:`.contact_sheet`), PNG bytes;
* a video (:mod:`simxr_bench.video`) of the simulated humanoid of one physics
  method (``video_run``, default: the first) beside the reference motion, the
  first ``video_seconds`` of the sequence: ``video.mp4`` and ``video.gif`` in
  the report folder.

The plots take the methods evaluated on the same dataset as the first one that
has the sequence (a sequence name means a motion only within its dataset).
Whatever cannot be made here (no sidecar, the dataset not on this machine or
changed since) becomes a one-line note, never an error; a ``sequence`` or
``video_run`` that names nothing evaluated is an :class:`InputError`.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from pathlib import Path

from simxr_data.errors import InputError

from ..video import render_humanoid_frames, write_video
from .contact_sheet import contact_sheet_png
from .episodes import MethodTrack, choose_sequence, load_trajectories, tracks
from .error_plot import error_over_time_png
from .sequence import SequenceTruth, load_truth
from .tables import Result


@dataclass(frozen=True)
class MediaOptions:
    sequence: str | None = None  # None: the first sequence in every sidecar
    video_run: str | None = None  # a run (the tables' run column) or evaluation file; None: the first physics one
    video: bool = True
    video_seconds: float = 10.0  # s of the sequence in the video, from its start
    video_size: tuple[int, int] = (320, 240)  # px per panel (W, H)
    sheet_frames: int = 4


@dataclass
class Media:
    sequence: str | None = None
    dataset: Path | None = None
    images: dict[str, bytes] = field(default_factory=dict)  # name -> PNG
    video: list[Path] = field(default_factory=list)  # written files, MP4 first
    video_caption: str = ""
    notes: list[str] = field(default_factory=list)


def _video_result(sources: list[Result], run: str) -> Result:
    given = Path(run).resolve()
    for r in sources:
        if r.kind == "method" and (r.run == run or given in (r.path.resolve(), r.path.parent.resolve())):
            return r
    runs = ", ".join(sorted({r.run for r in sources if r.kind == "method"}))
    raise InputError(None, f"--video-run {run}: no evaluation of that run among the inputs (runs: {runs or 'none'})")


def build_media(sources: list[Result], out: Path, options: MediaOptions = MediaOptions()) -> Media:
    """The media of the module doc; the video files are written into ``out``."""
    media = Media()
    video_result = _video_result(sources, options.video_run) if options.video_run else None
    if video_result is not None and not video_result.data.get("model", {}).get("physics", True):
        raise InputError(
            video_result.path,
            f"--video-run {options.video_run}: {video_result.data['method']} has no simulation to show",
        )
    traj = load_trajectories(sources)
    media.notes += traj.notes
    if video_result is not None and not any(r is video_result for r, _ in traj.by_result):
        raise InputError(
            video_result.path,
            f"--video-run {options.video_run}: its evaluation has no trajectories sidecar (evaluate again with --out)",
        )
    name = choose_sequence(traj, options.sequence)
    if name is None:
        if traj.by_result:
            media.notes.append(
                "no sequence is in every trajectories sidecar: no error-over-time, contact sheet "
                "or video (name one with --sequence)"
            )
        return media
    media.sequence = name
    truth, chosen = _truth_and_tracks(tracks(traj, name), name, media.notes)
    if truth is None:
        return media
    media.dataset = truth.root
    media.images["error_over_time"] = _error_png(truth, chosen)
    media.images["contact_sheet"] = _sheet_png(truth, chosen, options.sheet_frames)
    if options.video:
        _video(truth, chosen, video_result, out, options, media)
    return media


def _truth_and_tracks(
    found: list[MethodTrack], name: str, notes: list[str]
) -> tuple[SequenceTruth | None, list[MethodTrack]]:
    """The truth of the first track's dataset that can be read here, and the tracks on it."""
    truth, missing = None, set()
    for tr in found:
        root = str(tr.result.data.get("source", {}).get("dataset", {}).get("root"))
        if root in missing:
            continue
        truth, note = load_truth(tr.result, name)
        if truth is not None:
            break
        missing.add(root)
        notes.append(f"{note}: its error-over-time, contact sheet and video are skipped")
    if truth is None:
        return None, []
    chosen = []
    for tr in found:
        root = tr.result.data.get("source", {}).get("dataset", {}).get("root")
        if root is None or Path(root).resolve() != truth.root.resolve():
            if str(root) not in missing:
                notes.append(
                    f"{tr.result.path}: evaluated on another dataset ({root}) than {truth.root}: "
                    "not in the sequence plots"
                )
        elif tr.episode.frames != truth.num_frames:
            notes.append(
                f"{tr.result.path}: its {name} has {tr.episode.frames} frames, the dataset's "
                f"{truth.num_frames}: not in the sequence plots"
            )
        else:
            chosen.append(tr)
    return (truth, chosen) if chosen else (None, [])


def _error_png(truth: SequenceTruth, chosen: list[MethodTrack]) -> bytes:
    return error_over_time_png(truth, chosen)


def _sheet_png(truth: SequenceTruth, chosen: list[MethodTrack], frames: int) -> bytes:
    return contact_sheet_png(truth, chosen, frames)


def _video(
    truth: SequenceTruth,
    chosen: list[MethodTrack],
    video_result: Result | None,
    out: Path,
    options: MediaOptions,
    media: Media,
) -> None:
    if video_result is not None:
        track = next((t for t in chosen if t.result is video_result), None)
        if track is None:
            raise InputError(
                video_result.path, f"--video-run {options.video_run}: has no {truth.name} on {truth.root} to show"
            )
    else:
        track = next((t for t in chosen if t.physics), None)
        if track is None:
            media.notes.append(f"no physics method has {truth.name}: no video")
            return
    n = max(1, min(len(track.episode.qpos), round(options.video_seconds * truth.fps)))
    frames = render_humanoid_frames(
        track.episode.qpos[:n], beside=truth.reference_qpos[:n], size=options.video_size, skeleton=truth.skeleton
    )
    media.video = write_video(frames, out / "video", truth.fps)
    fall = track.episode.fall_frame
    media.video_caption = (
        f"{track.label} on {truth.name}, frames 0-{n - 1} of {truth.num_frames} at "
        f"{truth.fps:g} fps: simulated (left) beside the reference (right)"
        + (f"; fall at frame {fall}, then reset to the reference" if fall is not None else "")
    )
