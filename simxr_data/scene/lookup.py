"""Bilinear lookups of an image at any number of points, in any layout.

OpenCV's ``remap`` takes maps of at most 32767 pixels a side; the points are
laid out 256 a row for it and put back in their own shape afterwards.
"""

from __future__ import annotations

import cv2
import numpy as np

_ROW = 256


def lookup(image: np.ndarray, x: np.ndarray, y: np.ndarray, border: int = cv2.BORDER_CONSTANT) -> np.ndarray:
    """``image`` [H, W] float32 looked up bilinearly at pixel coordinates (x, y) (pixel
    centres at integers) of any one shape; outside the image as ``border`` says (constant:
    0). Returns float32 of that shape."""
    shape = np.shape(x)
    n = int(np.prod(shape))
    rows = max(-(-n // _ROW), 1)
    mx, my = np.full(rows * _ROW, -1e6, np.float32), np.full(rows * _ROW, -1e6, np.float32)
    mx[:n], my[:n] = np.ravel(x), np.ravel(y)
    out = cv2.remap(image, mx.reshape(rows, _ROW), my.reshape(rows, _ROW), cv2.INTER_LINEAR, borderMode=border)
    return out.ravel()[:n].reshape(shape)
