"""What a producer hands storage for one camera of one frame (:class:`CameraFrame`), and a
frame's drawn values as plain fields (:func:`plain_fields`).

Plain data, imported by producers (``render/``, ``adt/``) and by storage
(``shards/``) alike, so storage never imports a producer (docs/ARCHITECTURE.md).
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np

if TYPE_CHECKING:
    from .render.labels import CameraLabels


@dataclass(frozen=True, eq=False)
class CameraFrame:
    """One camera's stored output (output size): ``image`` [h, w] uint8 (the sensor's
    8-bit image), ``mask`` [h, w] uint8 (255 = body), ``range`` [h, w] float32 (m along
    the ray, 0 = no body; None unless asked for), ``T_world_camera`` 4x4 (OpenCV camera
    frame in the world, m) and the joint labels."""

    image: np.ndarray
    mask: np.ndarray
    range: np.ndarray | None
    T_world_camera: np.ndarray
    labels: CameraLabels


def plain_fields(value: Any) -> Any:
    """A dataclass instance's fields as nested dicts, tuples kept as tuples and other values as
    they are: what ``dataclasses.asdict`` gives for dataclasses of scalars and tuples, several
    times faster (no copies)."""
    if dataclasses.is_dataclass(value):
        return {f.name: plain_fields(getattr(value, f.name)) for f in dataclasses.fields(value)}
    if isinstance(value, tuple):
        return tuple(plain_fields(v) for v in value)
    return value
