"""Rendering: rig-aware exact fisheye images of a posed, randomised body, into MCAP shards.

* :func:`render_dataset` / :class:`RenderConfig` - the ``simxr-data render`` command as a function;
* :mod:`simxr_data.scene` - what a frame shows, as plain data; :mod:`.backend` - pyrender behind it;
* :mod:`.tiles` - pinhole tiles and the lookup tables remapping them into each camera exactly;
* :mod:`.frame_renderer` - one frame end to end; :mod:`.labels` - joint visibility;
* :mod:`.dataset_plan`, :mod:`.worker`, :mod:`.run` - planning, worker processes, resuming.

The OpenGL platform is chosen in :mod:`.platform` before pyrender is imported
(EGL with a GPU, OSMesa otherwise; ``PYOPENGL_PLATFORM`` overrides).
"""

from __future__ import annotations

__all__ = ["RenderConfig", "RenderReport", "make_plan", "render_dataset"]


def __getattr__(name: str):
    """Lazy exports: importing a submodule (e.g. .tiles) must not import the whole pipeline."""
    if name in ("RenderConfig", "make_plan"):
        from . import dataset_plan

        return getattr(dataset_plan, name)
    if name in ("RenderReport", "render_dataset"):
        from . import run

        return getattr(run, name)
    raise AttributeError(name)
