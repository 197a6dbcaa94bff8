"""Quarter turns of a camera image, and the exact camera model of the turned image.

Turning an image by 90 degrees clockwise (``cv2.ROTATE_90_CLOCKWISE``) sends
pixel (u, v) of a W x H image to (u', v') = (H - 1 - v, u) of an H x W image.
The turned image is what a camera whose frame is turned about its optical
axis sees: with ``R = R_turned_camera = [[0, -1, 0], [1, 0, 0], [0, 0, 1]]``
(x' = -y, y' = x, z' = z), a point p seen by the original camera is seen by
the turned one at ``R p``. Every model of this package stays in its family:

* radial terms (KB4, Fisheye624's k0..k5) depend on the ray angle only and
  do not change; fx and fy swap; (cx', cy') = (H - 1 - cy, cx);
* Fisheye624/62's tangential and thin-prism terms turn with the coordinates:
  (p0', p1') = (-p1, p0), (s0', s1', s2', s3') = (-s2, -s3, s0, s1).

So a turned camera is exact, not a refit (tested against projecting with the
original model and moving the pixel).
"""

from __future__ import annotations

from dataclasses import replace

import cv2
import numpy as np

from .base import CameraModel

#: R_turned_camera of one clockwise quarter turn (points: p_turned = R @ p_camera)
R_QUARTER_CLOCKWISE = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])

_CV2_TURNS = {1: cv2.ROTATE_90_CLOCKWISE, 2: cv2.ROTATE_180, 3: cv2.ROTATE_90_COUNTERCLOCKWISE}


def _turn_once(camera: CameraModel) -> CameraModel:
    p = list(camera.params)
    n = 3 if camera.single_focal else 4
    if n == 4:
        p[0], p[1] = p[1], p[0]
    cx, cy = p[n - 2], p[n - 1]
    p[n - 2], p[n - 1] = camera.height - 1 - cy, cx
    if camera.name in ("fisheye624", "fisheye62"):
        k = n + 6  # p0, p1 follow the six radial terms
        p[k], p[k + 1] = -p[k + 1], p[k]
        if camera.name == "fisheye624":
            s0, s1, s2, s3 = p[k + 2 : k + 6]
            p[k + 2 : k + 6] = [-s2, -s3, s0, s1]
    return replace(camera, params=tuple(p), width=camera.height, height=camera.width)


def turn_rotation(quarter_turns: int) -> np.ndarray:
    """``R_turned_camera`` [3, 3] of ``quarter_turns`` clockwise image turns (p_turned = R @ p)."""
    return np.linalg.matrix_power(R_QUARTER_CLOCKWISE, quarter_turns % 4)


def turn_camera(camera: CameraModel, quarter_turns: int) -> tuple[CameraModel, np.ndarray]:
    """The model of the image turned ``quarter_turns`` x 90 degrees clockwise (any integer;
    negative = anticlockwise) and ``R_turned_camera`` [3, 3] (see :func:`turn_rotation`)."""
    for _ in range(quarter_turns % 4):
        camera = _turn_once(camera)
    return camera, turn_rotation(quarter_turns)


def turn_image(image: np.ndarray, quarter_turns: int) -> np.ndarray:
    """``image`` [H, W, ...] turned ``quarter_turns`` x 90 degrees clockwise (a new array)."""
    k = quarter_turns % 4
    return image.copy() if k == 0 else cv2.rotate(image, _CV2_TURNS[k])


def turn_pixels(uv: np.ndarray, size: tuple[int, int], quarter_turns: int) -> np.ndarray:
    """Pixels [..., 2] of a (width, height) image -> the same points in the turned image."""
    uv = np.asarray(uv, dtype=np.float64)
    w, h = size
    for _ in range(quarter_turns % 4):
        uv = np.stack([h - 1 - uv[..., 1], uv[..., 0]], axis=-1)
        w, h = h, w
    return uv
