"""Write one MCAP shard under a temporary name; rename it into place only when complete.

A file named ``shard-NNNNN.mcap`` therefore always holds a finished shard: a
run killed at any moment leaves at most a hidden ``.shard-NNNNN.mcap.*.tmp``,
which the next run ignores and removes. Chunks are LZ4-compressed (random
reads about twice as fast as zstd) and indexed; the summary carries message
and chunk indexes and statistics, so readers seek straight to a frame's
chunk. A metadata record ``simxr.shard`` lists the shard's sequences. Every
channel is protobuf, its schema the message type's FileDescriptorSet (Foxglove's
types and the project's, :mod:`.project_messages`).
"""

from __future__ import annotations

import json
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from mcap.reader import make_reader
from mcap.writer import CompressionType, Writer
from mcap_protobuf.schema import register_schema

from ..atomic import temporary_sibling
from ..library import sha256_file
from .project_messages import PROJECT_ENCODERS, randomization_message

SHARD_METADATA = "simxr.shard"
CHUNK_SIZE = 1 << 20


@dataclass(frozen=True)
class ShardInfo:
    """A finished shard: file name, sha256 of its bytes, message count, sequences (rows)."""

    file: str
    sha256: str
    messages: int
    sequences: tuple[dict, ...]


class ShardWriter:
    """Messages in, one MCAP file out (see module doc). Use as a context manager:
    leaving the block normally requires :meth:`commit` to have been called; an
    exception removes the temporary file."""

    def __init__(self, path: str | Path, chunk_size: int = CHUNK_SIZE):
        self.path = Path(path)
        self._tmp = temporary_sibling(self.path)
        self._file = open(self._tmp, "wb")  # noqa: SIM115 - the writer holds it; closed by commit() or abort()
        self._writer = Writer(self._file, chunk_size=chunk_size, compression=CompressionType.LZ4)
        self._writer.start(profile="", library="simxr-data")
        self._schemas: dict[str, int] = {}
        self._channels: dict[str, int] = {}
        self._sequence_numbers: dict[int, int] = {}
        self.messages = 0

    # ------------------------------------------------------------ channels
    def _channel(self, topic: str, message_class: Any) -> int:
        if topic in self._channels:
            return self._channels[topic]
        name = message_class.DESCRIPTOR.full_name
        if name not in self._schemas:
            self._schemas[name] = register_schema(self._writer, message_class)
        cid = self._writer.register_channel(topic=topic, message_encoding="protobuf", schema_id=self._schemas[name])
        self._channels[topic] = cid
        return cid

    def _write(self, cid: int, data: bytes, t_ns: int) -> None:
        seq = self._sequence_numbers.get(cid, 0)
        self._sequence_numbers[cid] = seq + 1
        self._writer.add_message(channel_id=cid, log_time=t_ns, publish_time=t_ns, data=data, sequence=seq)
        self.messages += 1

    def write_proto(self, topic: str, message: Any, t_ns: int) -> None:
        """A protobuf message (a Foxglove or project message) on ``topic``; a topic keeps the
        type of its first message."""
        self._write(self._channel(topic, type(message)), message.SerializeToString(deterministic=True), t_ns)

    def write_project(self, topic: str, payload: dict, t_ns: int) -> None:
        """The plain values of /sequence, /body/state or /visibility (as
        :func:`~.project_messages.decode_project_message` gives them back) as that topic's message."""
        self.write_proto(topic, PROJECT_ENCODERS[topic](payload), t_ns)

    def write_randomization(self, frame: int, values: Any, t_ns: int) -> None:
        """/randomization of ``frame``: the draw (a dataclass instance) or a real recording's
        frame source (see :func:`~.project_messages.randomization_message`)."""
        self.write_proto("/randomization", randomization_message(frame, values), t_ns)

    # ------------------------------------------------------------ finishing
    def commit(self, sequences: list[dict]) -> ShardInfo:
        """Finish the file (summary, indexes), flush it to disk and rename it into place."""
        self._writer.add_metadata(SHARD_METADATA, {"sequences": json.dumps(sequences, sort_keys=True)})
        self._writer.finish()
        self._file.flush()
        os.fsync(self._file.fileno())
        self._file.close()
        os.replace(self._tmp, self.path)
        return ShardInfo(self.path.name, sha256_file(self.path), self.messages, tuple(sequences))

    def abort(self) -> None:
        """Drop the unfinished file."""
        if not self._file.closed:
            self._file.close()
        if self._tmp.exists():
            self._tmp.unlink()

    def __enter__(self) -> ShardWriter:  # noqa: PYI034 - Python 3.10 has no typing.Self
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        if exc_type is not None or not self._file.closed:
            self.abort()


def read_shard_info(path: str | Path) -> ShardInfo:
    """The :class:`ShardInfo` of a finished shard (from its metadata record and summary)."""
    path = Path(path)
    with open(path, "rb") as f:
        reader = make_reader(f)
        summary = reader.get_summary()
        rows: list[dict] = []
        for meta in reader.iter_metadata():
            if meta.name == SHARD_METADATA:
                rows = json.loads(meta.metadata["sequences"])
    messages = summary.statistics.message_count if summary and summary.statistics else 0
    return ShardInfo(path.name, sha256_file(path), messages, tuple(rows))
