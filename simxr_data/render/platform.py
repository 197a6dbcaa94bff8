"""Pick the headless OpenGL platform before anything imports OpenGL.

``PYOPENGL_PLATFORM`` wins when set. Otherwise EGL where a GPU is present
(an NVIDIA device node or a DRM render node with libEGL loadable), OSMesa
(software, Debian package libosmesa6) everywhere else.

OSMesa (llvmpipe) threads: each render worker is one process; unless
``LP_NUM_THREADS`` is set, llvmpipe is told to rasterise in the calling
thread (``LP_NUM_THREADS=0``), which is fastest when there is one worker per
core.
"""

from __future__ import annotations

import ctypes.util
import glob
import os

import numpy as np


def _gpu_present() -> bool:
    if glob.glob("/dev/nvidia[0-9]*") or glob.glob("/dev/dri/renderD*"):
        return ctypes.util.find_library("EGL") is not None
    return False


def configure_platform() -> str:
    """Set ``PYOPENGL_PLATFORM`` (and llvmpipe threads) if unset; return the platform name."""
    platform = os.environ.get("PYOPENGL_PLATFORM")
    if not platform:
        platform = "egl" if _gpu_present() else "osmesa"
        os.environ["PYOPENGL_PLATFORM"] = platform
    if platform == "osmesa":
        os.environ.setdefault("LP_NUM_THREADS", "0")
    if not hasattr(np, "infty"):  # removed in numpy 2; pyrender 0.1.45 still uses it
        np.infty = np.inf  # type: ignore[attr-defined]
    return platform
