"""Motion library: a folder of MotionClip sequences plus ``index.parquet``.

Layout::

    LIB/
      index.parquet        one row per sequence (see INDEX_SCHEMA)
      clips/<id>.npz       one MotionClip each (simxr_data.motion), <= 450 frames

Every entry is a *sequence*: importers resample clips to 30 fps and split them
into pieces of at most 450 frames before adding them. The train/test split is
8:2 by source clip: the pieces of one clip (one ``source_file``) are on one
side, so no test sequence shares a clip with a training sequence; the clips are
drawn from a seeded permutation of the sorted clip keys of the sequences one
import adds, whole clips going to test until a fifth of the sequences are
there; sequences already in the library keep their side when it is
extended (:meth:`MotionLibrary.resplit` draws the whole library anew). The same
imports with the same seed always give the same split.

Writes are atomic: clips are written under temporary names and renamed, then
the index is rewritten under a temporary name and renamed. A clip file that is
not in the index (left by a killed run) is ignored and overwritten later.
"""

from __future__ import annotations

import hashlib
import os
from collections.abc import Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pyarrow as pa
import pyarrow.parquet as pq

from .atomic import atomic_path, temporary_sibling
from .errors import InputError
from .feasibility import FeasibilityFlag, clip_feasibility, flags_from_json, flags_to_json
from .locking import LOCK_NAME
from .motion import MotionClip

INDEX_NAME = "index.parquet"
CLIPS_DIR = "clips"
DEFAULT_SPLIT_SEED = 0
TEST_FRACTION = 0.2

INDEX_SCHEMA = pa.schema(
    [
        ("id", pa.string()),  # unique sequence id, also the clip's file stem
        ("source", pa.string()),  # importer: bvh, amass, builtin, adt
        ("source_file", pa.string()),  # file the sequence came from ("" for builtin)
        ("source_checksum", pa.string()),  # sha256 of that file (or of the generator spec)
        ("frames", pa.int64()),
        ("fps", pa.float64()),
        ("duration", pa.float64()),  # seconds, (frames - 1) / fps
        ("split", pa.string()),  # train | test
        ("activity", pa.string()),
        ("subject", pa.string()),
        ("file", pa.string()),  # clip path relative to the library folder
        ("checksum", pa.string()),  # sha256 of the clip file's bytes
        ("feasible", pa.bool_()),  # no feasibility flag (simxr_data.feasibility); null: not computed
        ("feasibility", pa.string()),  # JSON list of the flags: code, reason, first, last, seconds
    ]
)
INDEX_VERSION = "2"  # 2 added feasible and feasibility; version-1 indexes are read with them computed


@dataclass(frozen=True)
class LibraryEntry:
    """A sequence to add: its id, the clip, and where it came from."""

    id: str
    clip: MotionClip
    source: str
    source_file: str = ""
    source_checksum: str = ""


def sha256_bytes(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def sha256_file(path: str | Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def assign_split(
    ids: Iterable[str],
    seed: int = DEFAULT_SPLIT_SEED,
    test_fraction: float = TEST_FRACTION,
    groups: dict[str, str] | None = None,
) -> dict[str, str]:
    """Seeded train/test assignment: ``round(test_fraction * n)`` of the ``n`` sequences go to
    test, by whole groups (``groups``: sequence id -> group key, e.g. its source clip; each
    sequence its own group where not given). Groups are taken in a seeded permutation of
    their sorted keys until the test side holds that many sequences, so with one sequence
    per group exactly that many go to test."""
    ordered = sorted(set(ids))
    key = {i: (groups or {}).get(i, i) for i in ordered}
    members: dict[str, list[str]] = {}
    for i in ordered:
        members.setdefault(key[i], []).append(i)
    keys = sorted(members)
    order = np.random.default_rng(seed).permutation(len(keys))
    n_test = round(test_fraction * len(ordered))
    test: set[str] = set()
    for g in order:
        if len(test) >= n_test:
            break
        test.update(members[keys[g]])
    return {i: ("test" if i in test else "train") for i in ordered}


def clip_groups(rows: Iterable[dict]) -> dict[str, str]:
    """Index rows' sequence id -> the clip it was cut from (its ``source_file``; the id where
    there is none, as for generated clips)."""
    return {r["id"]: (r.get("source_file") or r["id"]) for r in rows}


class MotionLibrary:
    """A motion library folder. Open an existing one or create an empty one."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self.index_path = self.root / INDEX_NAME
        _refuse_dataset(self.root)
        if not self.index_path.exists():
            raise InputError(self.root, f"not a motion library (no {INDEX_NAME}); create one with `simxr-data import`")
        try:
            self._table = pq.read_table(self.index_path)
        except Exception as exc:  # noqa: BLE001 - pyarrow raises several types for corrupt files
            raise InputError(self.index_path, f"cannot read the library index: {exc}") from None
        meta = self._table.schema.metadata or {}
        self.split_seed = int(meta.get(b"simxr.split_seed", DEFAULT_SPLIT_SEED))
        self._stored_flags: tuple[pa.Table, dict[str, str | None]] | None = None  # (index, id -> flags JSON)

    # ------------------------------------------------------------ creation
    @classmethod
    def open_or_create(cls, root: str | Path, split_seed: int = DEFAULT_SPLIT_SEED) -> MotionLibrary:
        """Open ``root`` if it is a library; create it if missing or empty.

        ``split_seed`` applies to a new library; an existing one keeps its own
        (change it with :meth:`resplit`).

        A folder that exists with other content is refused (nothing is written).
        """
        root = Path(root)
        cls.check_writable(root)
        if not (root / INDEX_NAME).exists():
            (root / CLIPS_DIR).mkdir(parents=True, exist_ok=True)
            _write_table(root / INDEX_NAME, INDEX_SCHEMA.empty_table(), split_seed)
        return cls(root)

    @staticmethod
    def check_writable(root: str | Path) -> None:
        """Raise unless ``root`` is missing, an empty folder, or a motion library."""
        root = Path(root)
        if root.exists() and not root.is_dir():
            raise InputError(root, "output exists and is not a folder")
        _refuse_dataset(root)
        if root.is_dir() and not (root / INDEX_NAME).exists():
            others = sorted(p.name for p in root.iterdir() if p.name != LOCK_NAME)
            if others:
                raise InputError(
                    root,
                    f"output folder exists with other content ({', '.join(others[:3])}"
                    f"{', ...' if len(others) > 3 else ''}) and is not a motion library; "
                    "choose an empty or new folder",
                )

    # ------------------------------------------------------------ reading
    def __len__(self) -> int:
        return self._table.num_rows

    @property
    def ids(self) -> list[str]:
        return self._table.column("id").to_pylist()

    def index(self) -> pa.Table:
        return self._table

    def rows(self) -> Iterator[dict]:
        yield from self._table.to_pylist()

    def load(self, clip_id: str) -> MotionClip:
        rows = self._table.filter(pa.compute.equal(self._table["id"], clip_id)).to_pylist()
        if not rows:
            raise KeyError(clip_id)
        return self._load_row(rows[0])

    def clips(self, split: str | None = None, feasible_only: bool = False) -> Iterator[tuple[str, MotionClip]]:
        """(id, clip) pairs in index order, optionally of one split and only the feasible ones."""
        for row in self.rows():
            if split is None or row["split"] == split:
                clip = self._load_row(row)
                if not feasible_only or not self.feasibility(row["id"], clip):
                    yield row["id"], clip

    def _load_row(self, row: dict) -> MotionClip:
        """The clip of an index row; one that does not read is named as damaged where its bytes
        differ from the index's checksum (not with the reader's own advice)."""
        path = self.root / row["file"]
        try:
            return MotionClip.load(path)
        except InputError:
            if path.is_file() and row.get("checksum") and sha256_file(path) != row["checksum"]:
                raise InputError(
                    path, f"clip of {row['id']} does not match the library index (damaged?); re-import it"
                ) from None
            raise

    def feasibility(self, clip_id: str, clip: MotionClip | None = None) -> list[FeasibilityFlag]:
        """The sequence's feasibility flags (empty: feasible), from the index; computed from
        the clip where the index predates the columns (version 1)."""
        table = self._table
        if self._stored_flags is None or self._stored_flags[0] is not table:  # built once per index
            texts = table.column("feasibility").to_pylist() if self.has_feasibility else [None] * len(table)
            self._stored_flags = (table, dict(zip(table.column("id").to_pylist(), texts)))
        if clip_id not in self._stored_flags[1]:
            raise KeyError(clip_id)
        text = self._stored_flags[1][clip_id]
        if text is None:
            return clip_feasibility(clip if clip is not None else self.load(clip_id))
        return flags_from_json(text)

    @property
    def has_feasibility(self) -> bool:
        """Whether the index stores the feasibility columns (version 2 and later)."""
        return "feasible" in self._table.column_names

    # ------------------------------------------------------------ writing
    def add(self, entries: Iterable[LibraryEntry]) -> tuple[int, int]:
        """Add sequences; returns (added, skipped).

        An id already in the index with the same source checksum is skipped,
        so re-running an import adds nothing twice; an id with a different
        source checksum is replaced (the source file changed).
        """
        existing = {r["id"]: r for r in self.rows()}
        new_rows: dict[str, dict] = {}
        staged: list[tuple[Path, Path]] = []
        skipped = 0
        try:
            for entry in entries:
                old = existing.get(entry.id)
                if (old is not None and old["source_checksum"] == entry.source_checksum) or entry.id in new_rows:
                    skipped += 1
                    continue
                data = entry.clip.to_npz_bytes()
                rel = f"{CLIPS_DIR}/{entry.id}.npz"
                final = self.root / rel
                tmp = temporary_sibling(final)
                staged.append((tmp, final))  # before writing: a write that fails (disk full) is removed too
                tmp.write_bytes(data)
                clip, meta = entry.clip, entry.clip.metadata
                new_rows[entry.id] = {
                    "id": entry.id,
                    "source": entry.source,
                    "source_file": entry.source_file,
                    "source_checksum": entry.source_checksum,
                    "frames": clip.num_frames,
                    "fps": clip.fps,
                    "duration": clip.duration,
                    "split": "",
                    "activity": str(meta.get("activity", "")),
                    "subject": str(meta.get("subject", "")),
                    "file": rel,
                    "checksum": sha256_bytes(data),
                    **feasibility_columns(clip_feasibility(entry.clip)),
                }
            for tmp, final in staged:
                os.replace(tmp, final)
        finally:
            for tmp, _ in staged:
                if tmp.exists():
                    tmp.unlink()
        if new_rows:
            # sequences already in the library keep their side (also when their source changed):
            # a model trained on the train split never finds its training data in the test split
            # of the extended library; the new ones are split 8:2 among themselves
            fresh = [i for i in new_rows if i not in existing]
            split = assign_split(fresh, self.split_seed, groups=clip_groups(new_rows[i] for i in fresh))
            for i, r in new_rows.items():
                r["split"] = existing[i]["split"] if i in existing else split[i]
            rows = [r for i, r in existing.items() if i not in new_rows] + list(new_rows.values())
            self._write_rows(rows)
        return len(new_rows), skipped

    def _write_rows(self, rows: list[dict], resplit: bool = False) -> None:
        """Write the index of ``rows``; with ``resplit`` the split of all of them drawn anew."""
        rows = sorted(rows, key=lambda r: r["id"])
        for r in rows:  # rows of a version-1 index gain the feasibility columns
            if r.get("feasible") is None:
                r.update(feasibility_columns(clip_feasibility(MotionClip.load(self.root / r["file"]))))
        if resplit:
            split = assign_split([r["id"] for r in rows], self.split_seed, groups=clip_groups(rows))
            for r in rows:
                r["split"] = split[r["id"]]
        table = pa.Table.from_pylist(rows, schema=INDEX_SCHEMA)
        self._table = _write_table(self.index_path, table, self.split_seed)

    def resplit(self, seed: int) -> None:
        """Recompute the train/test split with another seed."""
        self.split_seed = seed
        self._write_rows(list(self.rows()), resplit=True)


def feasibility_columns(flags: list[FeasibilityFlag]) -> dict:
    """The index's ``feasible`` and ``feasibility`` values for a sequence's flags."""
    return {"feasible": not flags, "feasibility": flags_to_json(flags)}


def _refuse_dataset(root: Path) -> None:
    """A rendered dataset (it has an index.parquet too) is not a motion library: say what it is."""
    if (root / "dataset.json").is_file():
        raise InputError(
            root,
            "this is a rendered dataset (simxr-data render / adt-shards), not a motion "
            "library; give a folder made by simxr-data import",
        )


def _write_table(path: Path, table: pa.Table, split_seed: int) -> pa.Table:
    """Write the index atomically, recording the split seed in the schema metadata."""
    table = table.replace_schema_metadata({"simxr.split_seed": str(split_seed), "simxr.index_version": INDEX_VERSION})
    with atomic_path(path) as tmp:
        pq.write_table(table, tmp)
    return table
