"""``simxr-data realism``'s library call: a dataset against real sources, into JSON, PNG and a table."""

from __future__ import annotations

import json
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from ..atomic import atomic_write_bytes
from ..dataset import Dataset
from ..errors import InputError
from .compare import RealismReport, compare_sides, format_table, side_stats
from .plot import realism_png
from .sources import dataset_source, real_source, stored_cameras

JSON_NAME, PNG_NAME = "realism.json", "realism.png"


@dataclass(frozen=True)
class RealismFiles:
    """What :func:`realism` wrote, and the report itself."""

    report: RealismReport
    table: str
    json: Path
    png: Path


def measure(dataset: str | Path, real: Sequence[str | Path], max_frames: int = 240, command=()) -> RealismReport:
    """The comparison of up to ``max_frames`` frames of ``dataset`` (every camera) with each real
    source (up to ``max_frames`` frames each), every side at the dataset's output scale."""
    root = Path(dataset)
    if not (root / "dataset.json").is_file():
        raise InputError(root, "not a dataset (no dataset.json): render one with simxr-data render")
    target = stored_cameras(Dataset(root))
    sources = [real_source(spec, target, max_frames) for spec in real]  # bad sources fail before the long part
    synthetic = side_stats(dataset_source(root, max_frames))
    return compare_sides(str(root), synthetic, [side_stats(s) for s in sources], command)


def realism(
    dataset: str | Path, real: Sequence[str | Path], out: str | Path, max_frames: int = 240, command=()
) -> RealismFiles:
    """:func:`measure`, written into folder ``out`` as ``realism.json`` and ``realism.png``."""
    report = measure(dataset, real, max_frames, command)
    text, png = (json.dumps(report.to_dict(), indent=1) + "\n").encode(), realism_png(report)  # both made first
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    atomic_write_bytes(out / JSON_NAME, text)
    atomic_write_bytes(out / PNG_NAME, png)
    return RealismFiles(report, format_table(report), out / JSON_NAME, out / PNG_NAME)
