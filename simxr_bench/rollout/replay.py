"""DAgger's aggregated data set, kept as a ring buffer of the most recent samples.

Ross et al.'s DAgger trains on every state the learner has visited so far;
SimXR's code trains on the latest rollout only. ``capacity`` samples are kept
(0: the latest epoch's alone, as SimXR). Images are not copied: a sample keeps
the (sequence, frame) its images come from, and the trainer reads them from
the sensor stream, so the buffer is small enough to go into the checkpoint
(a resumed run continues with the same data).
"""

from __future__ import annotations

import numpy as np

FIELDS = ("proprio", "headset", "label", "image_sequence", "image_frame")


class ReplayBuffer:
    def __init__(self, capacity: int):
        self.capacity = int(capacity)
        self.data: dict[str, np.ndarray] = {}
        self.size = 0
        self.cursor = 0

    def add(self, batch: dict[str, np.ndarray]) -> None:
        """Append samples ([n, ...] per field of :data:`FIELDS`), oldest overwritten."""
        n = batch["label"].shape[0]
        if self.capacity <= 0:  # on-policy: the buffer is the latest batch
            self.data = {k: batch[k].copy() for k in FIELDS}
            self.size, self.cursor = n, 0
            return
        if not self.data:
            self.data = {k: np.zeros((self.capacity, *batch[k].shape[1:]), batch[k].dtype) for k in FIELDS}
        idx = (self.cursor + np.arange(n)) % self.capacity
        for k in FIELDS:
            self.data[k][idx] = batch[k]
        self.cursor = int((self.cursor + n) % self.capacity)
        self.size = int(min(self.size + n, self.capacity))

    def get(self, idx: np.ndarray) -> dict[str, np.ndarray]:
        return {k: v[idx] for k, v in self.data.items()}

    def state_dict(self) -> dict:
        return {
            "capacity": self.capacity,
            "size": self.size,
            "cursor": self.cursor,
            "data": {k: v[: self.size if self.capacity <= 0 else self.capacity] for k, v in self.data.items()},
        }

    def load_state_dict(self, state: dict) -> None:
        self.capacity, self.size, self.cursor = int(state["capacity"]), int(state["size"]), int(state["cursor"])
        self.data = {k: np.asarray(v) for k, v in state["data"].items()}
