"""``simxr-data verify DIR``: check every shard of a dataset folder and name the bad ones.

For each shard in index.parquet: the file exists, its sha256 matches the
index, MCAP reads it to the end with every chunk's CRC checked (a truncated
file has no footer or summary and fails), its message count matches the index
and its own statistics, and each sequence has its indexed number of messages
and one image per camera per frame; every sequence a shard holds is in the
index, no sequence is listed twice, and the index's counts of sequences,
shards and frames are dataset.json's. Shard files on disk that the index does
not list and index entries that are folders are reported too; leftover
temporary files and stray files or folders only warn. A folder whose run
stopped before writing its index is reported as such, with the number of shards
it planned (re-run the command); a finished one whose index is gone, with the
command that rebuilds it.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader

from ..errors import InputError
from ..library import sha256_file
from ..locking import LOCK_NAME
from .index import DATASET_NAME, INDEX_NAME, read_dataset_json, read_index
from .integrity import summary_crc_ok
from .writer import read_shard_info


@dataclass
class VerifyReport:
    """Outcome of :func:`verify_dataset`: counts, problems as (shard, problem), warnings."""

    shards: int = 0
    sequences: int = 0
    messages: int = 0
    problems: list[tuple[str, str]] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        return not self.problems

    @property
    def bad_shards(self) -> list[str]:
        return sorted({s for s, _ in self.problems})


def _check_shard(path: Path, rows: list[dict], cameras: list[str]) -> list[str]:
    """Problems of one shard (empty if good)."""
    problems = []
    if sha256_file(path) != rows[0]["shard_sha256"]:
        problems.append("checksum differs from the index")
    with open(path, "rb") as f:
        if not summary_crc_ok(f):
            problems.append("summary CRC mismatch")
    per_seq: Counter = Counter()
    images: Counter = Counter()
    ranges = [(r["start_time_ns"], r["end_time_ns"], r["sequence"]) for r in rows]
    total = 0
    try:
        with open(path, "rb") as f:
            reader = make_reader(f, validate_crcs=True)
            summary = reader.get_summary()
            if summary is None:
                return problems + ["no summary section (truncated or unfinished)"]
            for _, channel, message in reader.iter_messages(log_time_order=False):
                total += 1
                for lo, hi, seq in ranges:
                    if lo <= message.log_time <= hi:
                        per_seq[seq] += 1
                        if channel.topic.endswith("/image"):
                            images[seq] += 1
                        break
            stats = summary.statistics.message_count if summary.statistics else None
    except Exception as exc:  # noqa: BLE001 - any mcap decoding error means a damaged file
        return problems + [f"unreadable: {type(exc).__name__}: {exc}"]
    if total != rows[0]["shard_messages"]:
        problems.append(f"{total} messages, the index says {rows[0]['shard_messages']}")
    if stats is not None and stats != total:
        problems.append(f"{total} messages, its own statistics say {stats}")
    for r in rows:
        if per_seq[r["sequence"]] != r["messages"]:
            problems.append(f"sequence {r['sequence']}: {per_seq[r['sequence']]} messages, index says {r['messages']}")
        if images[r["sequence"]] != r["frames"] * len(cameras):
            problems.append(
                f"sequence {r['sequence']}: {images[r['sequence']]} images for {r['frames']} frames x {len(cameras)} cameras"
            )
    return problems


KNOWN_FILES = (DATASET_NAME, INDEX_NAME, LOCK_NAME, "preview.png")


def _unfinished(root: Path, meta: dict) -> VerifyReport:
    """The report of a folder whose run wrote dataset.json but no index yet."""
    report = VerifyReport()
    finished = len(list(root.glob("shard-*.mcap")))
    planned = meta.get("planned_shards") or meta.get("shards") or "?"  # (folders of older versions: "?")
    if finished:
        problem = (
            f"the run stopped after {finished} of {planned} shards, before writing "
            "the index; re-run the command to finish it"
        )
    else:
        problem = f"the run stopped before its first of {planned} shards finished; re-run the command"
    report.problems.append((DATASET_NAME, problem))
    return report


def _index_missing(root: Path, meta: dict) -> VerifyReport:
    """The report of a finished dataset whose index.parquet is gone."""
    command = " ".join(meta.get("command") or []) or "the command that wrote it"
    problem = (
        f"missing, though dataset.json says the run finished ({meta.get('shards', '?')} shards); rebuild it "
        f"by re-running the same command ({command}): the intact shards are kept and the index written again"
    )
    return VerifyReport(problems=[(INDEX_NAME, problem)])


def _shard_sequences(path: Path) -> list[str] | None:
    """The sequences a shard's metadata lists (None if unreadable)."""
    try:
        return [r["sequence"] for r in read_shard_info(path).sequences]
    except Exception:  # noqa: BLE001 - a damaged shard is reported by _check_shard
        return None


def verify_dataset(root: str | Path) -> VerifyReport:
    """Check a dataset folder (see module doc); raises InputError if it is not one."""
    root = Path(root)
    meta = read_dataset_json(root)
    if not (root / INDEX_NAME).exists():
        return _index_missing(root, meta) if meta.get("complete") else _unfinished(root, meta)
    rows = read_index(root)
    report = VerifyReport(sequences=len(rows))
    if not meta.get("complete"):
        report.problems.append((DATASET_NAME, "the run that wrote this folder did not finish"))
    for seq, n in sorted(Counter(r["sequence"] for r in rows).items()):
        if n > 1:
            report.problems.append((INDEX_NAME, f"sequence {seq} is listed {n} times"))
    by_shard: dict[str, list[dict]] = {}
    for r in rows:
        by_shard.setdefault(r["shard"], []).append(r)
    if meta.get("complete"):
        counts = {"sequences": len(rows), "shards": len(by_shard), "frames": sum(int(r["frames"]) for r in rows)}
        for key, n in counts.items():
            if key in meta and int(meta[key]) != n:
                report.problems.append((INDEX_NAME, f"{n} {key} in the index, dataset.json says {meta[key]}"))
    for shard, shard_rows in sorted(by_shard.items()):
        report.shards += 1
        path = root / shard
        if path.is_dir():
            report.problems.append((shard, "is a folder, not a shard file"))
            continue
        if not path.exists():
            report.problems.append((shard, "listed in the index but missing"))
            continue
        for problem in _check_shard(path, shard_rows, meta["cameras"]):
            report.problems.append((shard, problem))
        listed = _shard_sequences(path)
        indexed = {r["sequence"] for r in shard_rows}
        for seq in listed or ():
            if seq not in indexed:
                report.problems.append((shard, f"sequence {seq} is in the shard but not in the index"))
        report.messages += shard_rows[0]["shard_messages"]
    for path in sorted(root.glob("*.mcap")):
        if path.name not in by_shard:
            report.problems.append((path.name, "shard file not in the index"))
    for tmp in sorted(root.glob(".*.tmp")):
        report.warnings.append(f"{tmp.name}: temporary file of an unfinished run (removed by the next run)")
    for path in sorted(root.iterdir()):
        name = path.name
        if (
            name in KNOWN_FILES
            or name in by_shard
            or name.endswith(".mcap")
            or (name.startswith(".") and name.endswith(".tmp"))
        ):
            continue
        kind = "folder" if path.is_dir() else "file"
        report.warnings.append(f"{name}: stray {kind}, not part of the dataset")
    return report


__all__ = ["InputError", "VerifyReport", "verify_dataset"]
