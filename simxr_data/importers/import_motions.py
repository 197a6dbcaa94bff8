"""Import motion into a motion library: parse everything, then write atomically.

The library folder is locked for the run (a second import into it is refused
at once, naming the holder's pid; :mod:`simxr_data.locking`) and temporary
clip and index files a killed import left are removed. All inputs are read, retargeted,
resampled and split in memory first; any bad file raises
:class:`~simxr_data.errors.InputError` before the library is touched. Only then are the sequences written (temporary names, renames, then
the index); a full or size-limited disk is one line and leaves the library as it was.
Sequence ids are stable (``<source>_<stem>_<k>``), so re-running an
import over the same files adds nothing twice.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import time
from collections.abc import Callable, Iterable
from dataclasses import dataclass, field
from pathlib import Path

from tqdm import tqdm

from ..builtin.generator import generate_clip
from ..errors import InputError
from ..library import CLIPS_DIR, DEFAULT_SPLIT_SEED, INDEX_NAME, LibraryEntry, MotionLibrary, sha256_file
from ..locking import DISK_ERRNOS, folder_lock, os_problem
from ..motion import CANONICAL_FPS, MAX_SEQUENCE_FRAMES, MIN_SEQUENCE_FRAMES, MotionClip
from .amass import import_amass_clip
from .bvh_retarget import import_bvh_clip

SOURCES = ("builtin", "bvh", "amass")
_SUFFIX = {"bvh": ".bvh", "amass": ".npz"}


@dataclass(frozen=True)
class BuiltinSpec:
    """What the built-in generator should produce."""

    activities: tuple[str, ...]
    clips_per_activity: int = 2
    seed: int = 0
    duration: float = 15.0  # seconds per clip


@dataclass
class ImportReport:
    clips: int = 0  # source clips read
    sequences: int = 0  # sequences produced
    added: int = 0
    skipped: int = 0  # already in the library
    dropped: list[str] = field(default_factory=list)  # clips too short to keep
    frames: int = 0  # frames in the produced sequences
    seconds: float = 0.0  # wall time


def collect_files(source: str, inputs: Iterable[str | Path]) -> list[Path]:
    """Expand files and folders (searched recursively) into a sorted file list."""
    suffix = _SUFFIX[source]
    files: list[Path] = []
    for item in inputs:
        path = Path(item)
        if path.is_dir():
            files += sorted(p for p in path.rglob(f"*{suffix}") if p.is_file())
        elif path.is_file():
            files.append(path)
        else:
            raise InputError(path, "no such file or folder")
    if not files:
        raise InputError(None, f"no {suffix} files found in {', '.join(map(str, inputs)) or 'the inputs'}")
    return sorted(set(files))


def _sequence_entries(
    clip: MotionClip, stem: str, source: str, source_file: str, checksum: str, max_frames: int, min_frames: int
) -> list[LibraryEntry]:
    return [
        LibraryEntry(id=f"{stem}_{k:03d}", clip=seq, source=source, source_file=source_file, source_checksum=checksum)
        for k, seq in enumerate(clip.split_sequences(max_frames, min_frames))
    ]


def import_motions(
    source: str,
    out: str | Path,
    inputs: Iterable[str | Path] = (),
    builtin: BuiltinSpec | None = None,
    fps: float = CANONICAL_FPS,
    max_frames: int = MAX_SEQUENCE_FRAMES,
    min_frames: int = MIN_SEQUENCE_FRAMES,
    split_seed: int = DEFAULT_SPLIT_SEED,
    progress: bool = True,
) -> ImportReport:
    """Import ``inputs`` (or generate, for ``builtin``) into the library at ``out``."""
    start = time.perf_counter()
    if source not in SOURCES:
        raise InputError(None, f"unknown source {source!r}; choose from {', '.join(SOURCES)}")
    MotionLibrary.check_writable(out)
    with folder_lock(out, "simxr-data import"):
        remove_temporaries(Path(out) / CLIPS_DIR)
        remove_temporaries(Path(out), f".{INDEX_NAME}.")
        return _import_locked(source, out, inputs, builtin, fps, max_frames, min_frames, split_seed, progress, start)


def remove_temporaries(folder: Path, prefix: str = ".") -> None:
    """Remove the hidden ``<prefix>*.tmp`` files (clips, or the index) an import killed while
    writing left behind."""
    for tmp in folder.glob(f"{prefix}*.tmp") if folder.is_dir() else ():
        tmp.unlink(missing_ok=True)


def _write_library(out: Path, entries: list[LibraryEntry], split_seed: int) -> tuple[int, int]:
    """Add ``entries`` to the library at ``out`` (created if new): (added, skipped). A full,
    size-limited or read-only disk is one line; a library this import created is then
    removed again (no empty index left), an existing one keeps its index as it was."""
    new = not (out / INDEX_NAME).exists()
    try:
        return MotionLibrary.open_or_create(out, split_seed).add(entries)
    except OSError as exc:
        if exc.errno not in DISK_ERRNOS:
            raise
        if new:
            (out / INDEX_NAME).unlink(missing_ok=True)
            shutil.rmtree(out / CLIPS_DIR, ignore_errors=True)
        kept = "nothing was written" if new else "the library index is as it was"
        raise InputError(out, f"{os_problem(exc)} ({kept}; free space and re-run the import)") from None


def _import_locked(
    source, out, inputs, builtin, fps, max_frames, min_frames, split_seed, progress, start: float
) -> ImportReport:
    """The import, with the library folder locked (:mod:`simxr_data.locking`)."""
    report = ImportReport()
    entries: list[LibraryEntry] = []
    for clip, stem, source_file, checksum in _read_all(source, inputs, builtin, fps, progress):
        report.clips += 1
        seqs = _sequence_entries(clip, stem, source, source_file, checksum, max_frames, min_frames)
        if not seqs:
            report.dropped.append(f"{source_file or stem} ({clip.num_frames} frames < {min_frames})")
        entries += seqs
    report.sequences = len(entries)
    report.frames = sum(e.clip.num_frames for e in entries)
    report.added, report.skipped = _write_library(Path(out), entries, split_seed)
    report.seconds = time.perf_counter() - start
    return report


def _read_all(source, inputs, builtin, fps, progress):
    if source == "builtin":
        spec = builtin or BuiltinSpec(activities=())
        jobs = [(a, spec.seed + i) for a in spec.activities for i in range(spec.clips_per_activity)]
        for activity, seed in tqdm(jobs, desc="generating", unit="clip", disable=not progress):
            recipe = {"activity": activity, "seed": seed, "duration": spec.duration, "fps": fps, "version": 1}
            checksum = hashlib.sha256(json.dumps(recipe, sort_keys=True).encode()).hexdigest()
            clip = generate_clip(activity, seed=seed, duration=spec.duration, fps=fps)
            yield clip, f"builtin_{activity}_{seed:04d}", "", checksum
        return
    reader: Callable[[Path], MotionClip] = {"bvh": import_bvh_clip, "amass": import_amass_clip}[source]
    files = collect_files(source, inputs)
    for path in tqdm(files, desc=f"importing {source}", unit="file", disable=not progress):
        clip = reader(path, fps=fps)
        stem = f"{source}_{path.stem}" if source == "bvh" else f"{source}_{path.parent.name}_{path.stem}"
        yield clip, stem, path.name, sha256_file(path)
