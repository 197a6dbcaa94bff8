"""The one writer of a dataset folder, which ``render`` and ``adt-shards`` both use.

:class:`DatasetWriter` holds a folder for one run: it takes the folder's lock
(:func:`~simxr_data.locking.folder_lock`), checks that the folder is empty or
holds a dataset of the same configuration (:func:`config_hash`), removes what a
killed run left, tells which finished shards can be kept, writes dataset.json
while shards are written, and writes the index (:func:`index_rows`) and the
complete dataset.json last. Producers hand it finished shards
(:class:`~.writer.ShardInfo`) and descriptions (:func:`~.index.describe_dataset`),
never their own files.

Why each step is where it is:

* :func:`check_dataset_folder` only reads: a run that then fails on its inputs
  has written nothing, so the fixed command is not refused as "written with
  other arguments";
* :func:`kept_shard` keeps a finished shard only if it is intact: equal to the
  sha256 the index recorded for it, or, where no index was written yet (a
  killed first run), with every chunk CRC and the summary CRC correct; a
  damaged shard is rendered again, never blessed into a new index;
* :func:`started_dataset` writes dataset.json (``"complete": false``) once the
  inputs have been checked, and removes it again if the run fails before any
  shard is finished in a folder that held no dataset;
* :func:`finish_dataset` writes index.parquet and dataset.json last, and not at
  all when a re-run found the finished dataset as it would write it (a no-op
  re-run leaves every file untouched).
"""

from __future__ import annotations

import contextlib
import hashlib
import json
from collections.abc import Iterator
from pathlib import Path
from typing import Any, Self

from ..errors import InputError
from ..locking import LOCK_NAME, folder_lock
from .index import (
    DATASET_NAME,
    INDEX_NAME,
    read_dataset_json,
    read_index,
    write_dataset_json,
    write_index,
)
from .integrity import crc_problem
from .writer import ShardInfo, read_shard_info


def config_hash(values: dict[str, Any]) -> str:
    """The hash (sha256, hex) of a run's configuration: every value that decides the bytes it
    writes (JSON, keys sorted; paths and other objects as their ``str``)."""
    return hashlib.sha256(json.dumps(values, sort_keys=True, default=str).encode()).hexdigest()


def check_dataset_folder(out: Path, config_hash: str) -> dict | None:
    """The folder's dataset.json if it holds a dataset of ``config_hash``, None if it is
    empty; raises InputError for anything else. Writes nothing."""
    entries = [p for p in out.iterdir() if p.name != LOCK_NAME] if out.is_dir() else []
    if not entries:
        return None
    if not (out / DATASET_NAME).exists():
        raise InputError(out, "output folder is not empty and holds no dataset; choose an empty or new folder")
    meta = read_dataset_json(out)
    if meta.get("config_hash") != config_hash:
        raise InputError(
            out / DATASET_NAME,
            "this folder holds a dataset written with other arguments; "
            "re-run with the same arguments to resume, or choose another --out",
        )
    return meta


def remove_temporaries(out: Path) -> None:
    """Remove the hidden ``.*.tmp`` files a killed or interrupted run left."""
    for tmp in out.glob(".*.tmp"):
        with contextlib.suppress(FileNotFoundError):
            tmp.unlink()


def recorded_sha256(out: Path) -> dict[str, str]:
    """shard file -> sha256 as the folder's index.parquet records it ({} without a readable index)."""
    if not (out / INDEX_NAME).exists():
        return {}
    try:
        return {r["shard"]: r["shard_sha256"] for r in read_index(out)}
    except InputError:
        return {}


def kept_shard(path: Path, sequences: list[str] | None, recorded: str | None) -> ShardInfo | None:
    """The shard at ``path`` if it can be kept: finished, intact (its ``recorded`` sha256,
    else its CRCs) and listing exactly ``sequences`` (None: any, but at least one)."""
    if not path.is_file():
        return None
    try:
        info = read_shard_info(path)
    except Exception:  # noqa: BLE001 - unreadable: written again
        return None
    if recorded is not None:
        if info.sha256 != recorded:
            return None
    elif crc_problem(path) is not None:
        return None
    listed = [r["sequence"] for r in info.sequences]
    if (sequences is None and not listed) or (sequences is not None and listed != sequences):
        return None
    return info


def index_rows(done: dict[int, ShardInfo]) -> list[dict]:
    """The index rows of finished shards, in shard order."""
    rows = []
    for i in sorted(done):
        info = done[i]
        rows += [
            {**r, "shard": info.file, "shard_sha256": info.sha256, "shard_messages": info.messages}
            for r in info.sequences
        ]
    return rows


@contextlib.contextmanager
def started_dataset(out: Path, description: dict, existing: dict | None) -> Iterator[None]:
    """dataset.json (``complete: false``) for the ``with`` block, which writes shards.

    If the block fails while no finished shard is in a folder that held no dataset
    (``existing`` None), dataset.json and the temporary files are removed again.
    """
    write_dataset_json(out, description)
    try:
        yield
    except BaseException:
        if existing is None and not any(out.glob("shard-*.mcap")):
            remove_temporaries(out)
            with contextlib.suppress(FileNotFoundError):
                (out / DATASET_NAME).unlink()
        raise


def finish_dataset(out: Path, rows: list[dict], description: dict) -> bool:
    """Write index.parquet then dataset.json (complete); skipped, returning False, when the
    folder already holds a complete dataset with exactly these rows."""
    existing = read_dataset_json(out) if (out / DATASET_NAME).exists() else None
    if existing is not None and existing.get("complete") and (out / INDEX_NAME).exists():
        try:
            same = read_index(out) == rows
        except InputError:
            same = False
        if same and existing.get("sequences") == description.get("sequences"):
            return False
    write_index(out, rows)
    write_dataset_json(out, description)
    return True


class DatasetWriter:
    """One run's hold on a dataset folder (see the module doc). Use as a context manager::

        with DatasetWriter(out, "simxr-data render", plan.config_hash) as folder:
            done = {i: info for i, shard in ... if (info := folder.kept(shard.file, ids))}
            with folder.writing(description(complete=False)):
                ...  # write the other shards (temporary name, renamed when complete)
            folder.finish(index_rows(done), description(complete=True))

    Entering takes the lock and checks the folder (InputError if it is locked, not empty
    and not a dataset, or a dataset of another configuration; nothing is written);
    leaving by an exception removes the temporary files the run left.
    """

    def __init__(self, out: str | Path, command: str, config_hash: str):
        self._lock = folder_lock(out, command)
        self.config_hash = config_hash
        self.out = Path(out)
        self.existing: dict | None = None
        self._recorded: dict[str, str] = {}

    def __enter__(self) -> Self:
        self.out = self._lock.__enter__()
        try:
            self.existing = check_dataset_folder(self.out, self.config_hash)
            remove_temporaries(self.out)
            self._recorded = recorded_sha256(self.out)
        except BaseException as exc:
            self._lock.__exit__(type(exc), exc, exc.__traceback__)
            raise
        return self

    def __exit__(self, kind, exc, tb) -> bool | None:
        if exc is not None:
            remove_temporaries(self.out)
        return self._lock.__exit__(kind, exc, tb)

    def kept(self, file: str, sequences: list[str] | None) -> ShardInfo | None:
        """The finished shard ``file`` if it can be kept (see :func:`kept_shard`)."""
        return kept_shard(self.out / file, sequences, self._recorded.get(file))

    def writing(self, description: dict):
        """The ``with`` block that writes shards, dataset.json (incomplete) in place meanwhile
        (see :func:`started_dataset`)."""
        return started_dataset(self.out, description, self.existing)

    def finish(self, rows: list[dict], description: dict) -> bool:
        """Write the index and the complete dataset.json (see :func:`finish_dataset`)."""
        return finish_dataset(self.out, rows, description)


__all__ = [
    "DatasetWriter",
    "check_dataset_folder",
    "config_hash",
    "finish_dataset",
    "index_rows",
    "kept_shard",
    "recorded_sha256",
    "remove_temporaries",
    "started_dataset",
]
