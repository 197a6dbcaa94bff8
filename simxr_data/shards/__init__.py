"""MCAP shards with Foxglove protobuf schemas, the parquet index and dataset.json.

* :mod:`.messages` - topics and message builders; :mod:`.frames` - a rendered frame as messages;
* :mod:`.writer` - one shard, written under a temporary name and renamed when complete;
* :mod:`.index` - index.parquet and dataset.json; :mod:`.verify` - checking a dataset folder;
* :mod:`.reader` - random access to frames (used by :class:`simxr_data.dataset.Dataset`).
"""

from __future__ import annotations
