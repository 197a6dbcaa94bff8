"""MuJoCo's offscreen OpenGL backend, chosen before mujoco is imported.

MuJoCo reads ``MUJOCO_GL`` once, when ``mujoco`` is first imported, and picks
its offscreen context from it (``osmesa``: software, ``egl``: a GPU, ``glx``
/ ``glfw``: a display). The package's ``__init__`` calls
:func:`configure_mujoco_gl` before any of its modules imports mujoco, so that
:mod:`simxr_bench.video` can draw with ``mujoco.Renderer`` on a headless machine.

The choice follows the dataset renderer's (:mod:`simxr_data.render.platform`),
so one process uses one OpenGL platform: a ``MUJOCO_GL`` the user set is
kept; otherwise ``PYOPENGL_PLATFORM`` (the user's, or EGL where a GPU is present,
OSMesa elsewhere) is used for both. Only ``MUJOCO_GL`` (and, when unset,
``PYOPENGL_PLATFORM``) is set; nothing is imported that loads OpenGL.
"""

from __future__ import annotations

import os

from simxr_data.render.platform import configure_platform

#: PYOPENGL_PLATFORM values that name a MuJoCo backend of the same name
_MUJOCO_BACKENDS = ("osmesa", "egl", "glx")


def configure_mujoco_gl() -> str | None:
    """Set ``MUJOCO_GL`` if unset (module doc); returns its value (None: left unset,
    for a ``PYOPENGL_PLATFORM`` MuJoCo has no backend of)."""
    chosen = os.environ.get("MUJOCO_GL")
    if chosen:
        return chosen
    platform = configure_platform().lower()
    if platform not in _MUJOCO_BACKENDS:
        return None
    os.environ["MUJOCO_GL"] = platform
    return platform
