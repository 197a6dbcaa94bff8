"""The files beside the shards: ``index.parquet`` (one row per sequence) and ``dataset.json``.

index.parquet columns (:data:`INDEX_SCHEMA`): sequence id, shard file, the
frame range taken from the motion (start, count), split, motion id, activity,
render seed, rig name, first and last frame times in the shard (ns), the
sequence's message count, the body shape (JSON), and the shard's sha256 and
total message count (repeated on each of its rows).

dataset.json: format name and version, completion flag, the rig as used
(file schema), render and output sizes, topics, the command line, the run
configuration and its hash, package versions, counts, and (rendered datasets)
``joint_visibility``: per joint the share of frames in which it is in frame
and visible, per camera and over the rig (:func:`joint_visibility`).

Those shares are sums of per-sequence counts that the workers put in each
sequence's row under :data:`VISIBILITY_KEY`. The rows are stored in the
shard's own metadata record (``simxr.shard``), so a resumed run recounts
nothing and still totals every kept shard; the key is not an index.parquet
column.
"""

from __future__ import annotations

import importlib.metadata
import json
import platform as _platform
from dataclasses import asdict
from pathlib import Path
from typing import Any

import pyarrow as pa
import pyarrow.parquet as pq

from ..atomic import atomic_path, atomic_write_bytes
from ..errors import InputError
from ..rig import rig_to_dict
from ..skeleton import JOINT_NAMES
from .frames import messages_per_frame

INDEX_NAME = "index.parquet"
DATASET_NAME = "dataset.json"
FORMAT = "simxr-dataset"
FORMAT_VERSION = 1
PACKAGES = (
    "simxr",
    "numpy",
    "torch",
    "pyrender",
    "PyOpenGL",
    "anny",
    "mcap",
    "mcap-protobuf-support",
    "foxglove-schemas-protobuf",
    "opencv-python-headless",
    "pyarrow",
    "trimesh",
    "projectaria-tools",
)

#: the key of a sequence row's per-joint counts (``VisibilityCounts.as_dict`` of render/labels.py)
VISIBILITY_KEY = "visibility"

INDEX_SCHEMA = pa.schema(
    [
        ("sequence", pa.string()),
        ("shard", pa.string()),
        ("frame_start", pa.int64()),
        ("frames", pa.int64()),
        ("split", pa.string()),
        ("motion_id", pa.string()),
        ("activity", pa.string()),
        ("seed", pa.int64()),
        ("rig", pa.string()),
        ("start_time_ns", pa.int64()),
        ("end_time_ns", pa.int64()),
        ("messages", pa.int64()),
        ("body_shape", pa.string()),
        ("shard_sha256", pa.string()),
        ("shard_messages", pa.int64()),
    ]
)


def package_versions() -> dict[str, str]:
    out = {"python": _platform.python_version()}
    for name in PACKAGES:
        try:
            out[name] = importlib.metadata.version(name)
        except importlib.metadata.PackageNotFoundError:
            out[name] = "not installed"
    return out


def write_index(folder: Path, rows: list[dict]) -> None:
    """Write index.parquet atomically (rows in :data:`INDEX_SCHEMA` order of columns)."""
    table = pa.Table.from_pylist(rows, schema=INDEX_SCHEMA)
    with atomic_path(folder / INDEX_NAME) as tmp:
        pq.write_table(table, tmp)


def read_index(folder: Path) -> list[dict]:
    path = Path(folder) / INDEX_NAME
    if not path.exists():
        raise InputError(folder, f"not a rendered dataset (no {INDEX_NAME})")
    try:
        return pq.read_table(path).to_pylist()
    except Exception as exc:  # noqa: BLE001 - pyarrow raises several types for corrupt files
        raise InputError(path, f"cannot read the index: {exc}") from None


def topics(cameras: list[str], masks: bool, depth: bool) -> list[str]:
    """Every topic of a dataset with these cameras (see :mod:`.messages`)."""
    out = [f"/{c}/{k}" for c in cameras for k in ("image", "calibration", "joints")]
    out += [f"/{c}/mask" for c in cameras] if masks else []
    out += [f"/{c}/depth" for c in cameras] if depth else []
    return out + [
        "/headset/pose",
        "/tf",
        "/body/joints",
        "/body",
        "/body/state",
        "/visibility",
        "/randomization",
        "/sequence",
    ]


def describe_dataset(
    rig,
    render_size,
    output_size,
    masks: bool,
    depth: bool,
    command,
    config: dict,
    config_hash: str,
    complete: bool,
    sequences: int,
    frames: int,
    shards: int,
    **extra: Any,
) -> dict[str, Any]:
    """The dataset.json contents (see the module doc); ``extra`` adds source-specific keys."""
    labels = list(rig.labels)
    return {
        "format": FORMAT,
        "format_version": FORMAT_VERSION,
        "complete": complete,
        "rig": rig_to_dict(rig),
        "render_size": list(render_size),
        "output_size": list(output_size),
        "cameras": labels,
        "topics": topics(labels, masks, depth),
        "messages_per_frame": messages_per_frame(len(labels), masks, depth),
        "command": list(command),
        "config": config,
        "config_hash": config_hash,
        "packages": package_versions(),
        "sequences": sequences,
        "frames": frames,
        "shards": shards,
        **extra,
    }


def joint_visibility(rows: list[dict]) -> dict[str, Any] | None:
    """dataset.json's ``joint_visibility`` from sequence rows carrying per-joint counts
    (:data:`VISIBILITY_KEY`; rows without them, e.g. of shards an older version wrote,
    are left out; None if none has them)::

        {"frames": N,                       # frames counted
         "joints": [24 joint names],
         "cameras": {camera: {"in_frame": [24], "visible": [24], "visible_depth": [24]}},
         "rig": {"in_frame": [24], "visible": [24], "visible_depth": [24]}}

    each list the share of the N frames (0-1, rounded to 6 decimals) in which the joint
    was in frame / visible / visible by the depth test in that camera, or, under "rig",
    in at least one camera (docs/rendering.md)."""
    counted = [r[VISIBILITY_KEY] for r in rows if r.get(VISIBILITY_KEY)]
    if not counted:
        return None
    frames = sum(int(c["frames"]) for c in counted)

    def shares(groups: list[dict]) -> dict[str, list[float]]:
        flags = groups[0].keys()
        return {
            f: [round(sum(g[f][j] for g in groups) / frames, 6) if frames else 0.0 for j in range(len(JOINT_NAMES))]
            for f in flags
        }

    cameras = counted[0]["cameras"]
    return {
        "frames": frames,
        "joints": list(JOINT_NAMES),
        "cameras": {cam: shares([c["cameras"][cam] for c in counted]) for cam in cameras},
        "rig": shares([c["rig"] for c in counted]),
    }


def dataset_json(
    plan,
    complete: bool,
    sequences: int = 0,
    frames: int = 0,
    shards: int = 0,
    visibility: dict[str, Any] | None = None,
) -> dict[str, Any]:
    """The dataset.json contents for a :class:`~simxr_data.render.dataset_plan.DatasetPlan`;
    ``visibility``: the joint shares (:func:`joint_visibility`), left out if None."""
    cfg = plan.config
    config = {
        k: (str(v) if isinstance(v, Path) else v)
        for k, v in asdict(cfg).items()
        if k not in ("out", "progress", "command", "workers")
    }
    return describe_dataset(
        plan.rig,
        plan.render_size,
        plan.output_size,
        cfg.masks,
        cfg.depth,
        cfg.command,
        config,
        plan.config_hash,
        complete,
        sequences,
        frames,
        shards,
        planned_shards=len(plan.shards),  # what verify reports of a run that stopped
        **({} if visibility is None else {"joint_visibility": visibility}),
    )


def write_dataset_json(folder: Path, content: dict) -> None:
    atomic_write_bytes(folder / DATASET_NAME, (json.dumps(content, indent=2, sort_keys=True) + "\n").encode())


def read_dataset_json(folder: Path) -> dict:
    path = Path(folder) / DATASET_NAME
    if not path.exists():
        raise InputError(folder, f"not a rendered dataset (no {DATASET_NAME})")
    try:
        data = json.loads(path.read_text())
    except (OSError, ValueError) as exc:
        raise InputError(path, f"cannot read: {exc}") from None
    if data.get("format") != FORMAT:
        raise InputError(path, f"not a {FORMAT} file")
    if int(data.get("format_version", 0)) > FORMAT_VERSION:
        raise InputError(
            path,
            f"format version {data['format_version']} is newer than this toolkit's {FORMAT_VERSION}; upgrade simxr",
        )
    return data
