"""``simxr-data verify DIR``: check every shard of a dataset folder and name the bad ones.

For each shard in index.parquet: the file exists, its sha256 matches the
index, MCAP reads it to the end with every chunk's CRC checked (a truncated
file has no footer or summary and fails), its message count matches the index
and its own statistics, and each sequence has its indexed number of messages
and one image per camera per frame. Shard files on disk that the index does
not list are reported too; leftover temporary files only warn.
"""

from __future__ import annotations

from collections import Counter
from dataclasses import dataclass, field
from pathlib import Path

from mcap.reader import make_reader

from ..errors import InputError
from .index import read_dataset_json, read_index
from ..library import sha256_file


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
    except Exception as exc:  # any mcap decoding error means a damaged file
        return problems + [f"unreadable: {type(exc).__name__}: {exc}"]
    if total != rows[0]["shard_messages"]:
        problems.append(f"{total} messages, the index says {rows[0]['shard_messages']}")
    if stats is not None and stats != total:
        problems.append(f"{total} messages, its own statistics say {stats}")
    for r in rows:
        if per_seq[r["sequence"]] != r["messages"]:
            problems.append(f"sequence {r['sequence']}: {per_seq[r['sequence']]} messages, index says {r['messages']}")
        if images[r["sequence"]] != r["frames"] * len(cameras):
            problems.append(f"sequence {r['sequence']}: {images[r['sequence']]} images for {r['frames']} frames x {len(cameras)} cameras")
    return problems


def verify_dataset(root: str | Path) -> VerifyReport:
    """Check a dataset folder (see module doc); raises InputError if it is not one."""
    root = Path(root)
    meta = read_dataset_json(root)
    rows = read_index(root)
    report = VerifyReport(sequences=len(rows))
    if not meta.get("complete"):
        report.problems.append(("dataset.json", "the run that wrote this folder did not finish"))
    by_shard: dict[str, list[dict]] = {}
    for r in rows:
        by_shard.setdefault(r["shard"], []).append(r)
    for shard, shard_rows in sorted(by_shard.items()):
        report.shards += 1
        path = root / shard
        if not path.exists():
            report.problems.append((shard, "listed in the index but missing"))
            continue
        for problem in _check_shard(path, shard_rows, meta["cameras"]):
            report.problems.append((shard, problem))
        report.messages += shard_rows[0]["shard_messages"]
    for path in sorted(root.glob("*.mcap")):
        if path.name not in by_shard:
            report.problems.append((path.name, "shard file not in the index"))
    for tmp in sorted(root.glob(".*.tmp")):
        report.warnings.append(f"{tmp.name}: temporary file of an unfinished run (removed by the next run)")
    return report


__all__ = ["InputError", "VerifyReport", "verify_dataset"]
