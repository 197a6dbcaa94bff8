"""simxr_data: motion libraries, camera rigs, rendering and shards for head-mounted-sensor avatars."""

from __future__ import annotations


def __getattr__(name: str):
    # Lazy: ``simxr_data.Dataset`` pulls in torch, mcap and cv2, which the
    # command line and the motion tools do not need.
    if name == "Dataset":
        from .dataset import Dataset

        return Dataset
    raise AttributeError(f"module 'simxr_data' has no attribute {name!r}")
