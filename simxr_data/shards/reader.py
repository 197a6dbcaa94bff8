"""Random access into shards: the messages of one time range, via the chunk index.

A :class:`ShardReader` keeps one file open and MCAP's summary in memory;
``messages(start, end)`` decompresses only the chunks overlapping that range
(for one frame: usually one chunk). Open readers belong to one process:
:class:`ShardPool` reopens them after a fork or in a DataLoader worker.
:meth:`ShardReader.decode_project` turns a message of a project topic (/sequence,
/body/state, /visibility, /randomization) into plain values, protobuf or (shards of
older versions) JSON alike.
"""

from __future__ import annotations

import inspect
import json
import os
from collections.abc import Iterable, Iterator
from pathlib import Path

import cv2
import numpy as np
from foxglove_schemas_protobuf.CompressedImage_pb2 import CompressedImage
from foxglove_schemas_protobuf.PoseInFrame_pb2 import PoseInFrame
from foxglove_schemas_protobuf.RawImage_pb2 import RawImage
from mcap.reader import SeekingReader, make_reader
from scipy.spatial.transform import Rotation

from ..errors import InputError
from .integrity import summary_crc_ok
from .project_messages import decode_project_message

_NEW_RANGE_API = "starting_at" in inspect.signature(SeekingReader.iter_messages).parameters


class ShardReader:
    """One open shard."""

    def __init__(self, path: str | Path):
        self.path = Path(path)
        try:
            self._file = open(self.path, "rb")  # noqa: SIM115 - the reader holds it; closed by close()
            self._reader = make_reader(self._file, validate_crcs=True)
            self.summary = self._reader.get_summary()
        except FileNotFoundError:
            raise InputError(self.path, "shard file is missing") from None
        except Exception as exc:  # noqa: BLE001 - mcap raises various errors on damaged files
            raise InputError(self.path, f"cannot read shard: {exc}") from None
        if self.summary is None:
            raise InputError(self.path, "shard has no summary (truncated?)")
        if not summary_crc_ok(self._file):
            raise InputError(self.path, "shard is damaged (summary CRC mismatch); run simxr-data verify")
        self.schemas = {
            ch.topic: self.summary.schemas[ch.schema_id]
            for ch in self.summary.channels.values()
            if ch.schema_id in self.summary.schemas
        }

    def decode_project(self, topic: str, data: bytes) -> dict:
        """A message of a project topic as plain values (dicts and lists; see
        :func:`~.project_messages.decode_project_message`), by the topic's schema in this shard."""
        if topic not in self.schemas:
            raise InputError(self.path, f"no schema for topic {topic}")
        return decode_project_message(self.schemas[topic], data)

    def messages(
        self, start_ns: int, end_ns: int, topics: Iterable[str] | None = None, sequence: str = ""
    ) -> Iterator[tuple[str, int, bytes]]:
        """(topic, log time, raw data) of messages with start <= log time <= end, in time order.

        Every chunk read is checked against its CRC: a damaged chunk raises InputError
        naming the shard (and ``sequence``, the one being read), never returns wrong bytes."""
        topics = list(topics) if topics is not None else None
        try:
            if _NEW_RANGE_API:
                it = self._reader.iter_messages(topics=topics, starting_at=start_ns, ending_at=end_ns)
            else:  # mcap < 1.3: end_time is exclusive
                it = self._reader.iter_messages(topics=topics, start_time=start_ns, end_time=end_ns + 1)
            out = [(channel.topic, message.log_time, message.data) for _, channel, message in it]
        except Exception as exc:  # noqa: BLE001 - mcap raises several types on damaged chunks
            raise self.damaged(sequence, exc) from None
        yield from out

    def damaged(self, sequence: str, exc: BaseException) -> InputError:
        """The error for damaged data of ``sequence`` in this shard."""
        what = f"sequence {sequence}: " if sequence else ""
        return InputError(
            self.path,
            f"{what}damaged data ({type(exc).__name__}: {exc}); run simxr-data verify and re-render the shard",
        )

    def close(self) -> None:
        self._file.close()


class ShardPool:
    """Lazily opened readers of a dataset folder's shards, valid in the process that opened them."""

    def __init__(self, root: str | Path):
        self.root = Path(root)
        self._readers: dict[str, ShardReader] = {}
        self._pid = os.getpid()

    def get(self, shard: str) -> ShardReader:
        if self._pid != os.getpid():  # forked (e.g. a DataLoader worker): reopen
            self._readers, self._pid = {}, os.getpid()
        if shard not in self._readers:
            self._readers[shard] = ShardReader(self.root / shard)
        return self._readers[shard]

    def close(self) -> None:
        for r in self._readers.values():
            r.close()
        self._readers = {}

    def __getstate__(self) -> dict:
        return {"root": self.root}

    def __setstate__(self, state: dict) -> None:
        self.__init__(state["root"])


# ------------------------------------------------------------------ decoding
def decode_image(data: bytes) -> np.ndarray:
    """A CompressedImage (PNG) message -> uint8 image [h, w]."""
    msg = CompressedImage.FromString(data)
    return cv2.imdecode(np.frombuffer(msg.data, np.uint8), cv2.IMREAD_UNCHANGED)


def decode_depth(data: bytes) -> np.ndarray:
    """A 16UC1 RawImage message -> range [h, w] float32 (m)."""
    msg = RawImage.FromString(data)
    return np.frombuffer(msg.data, "<u2").reshape(msg.height, msg.width).astype(np.float32) / 1000.0


def decode_pose(data: bytes) -> np.ndarray:
    """A PoseInFrame message -> 4x4 transform."""
    p = PoseInFrame.FromString(data).pose
    T = np.eye(4)
    T[:3, :3] = Rotation.from_quat([p.orientation.x, p.orientation.y, p.orientation.z, p.orientation.w]).as_matrix()
    T[:3, 3] = [p.position.x, p.position.y, p.position.z]
    return T


def decode_json(data: bytes) -> dict:
    """A JSON message (the project topics of shards written before they were protobuf)."""
    return json.loads(data)
