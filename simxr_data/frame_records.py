"""What a producer hands storage for one camera of one frame: :class:`CameraFrame`.

Plain data, imported by producers (``render/``, ``adt/``) and by storage
(``shards/``) alike, so storage never imports a producer (docs/ARCHITECTURE.md).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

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
