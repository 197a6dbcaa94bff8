"""A user's own 3-D scene around the wearer: loaded with trimesh, floor found, the wearer placed.

* :mod:`.model` - the plain data (:class:`SceneMesh`, :class:`ScenePart`, :class:`ScenePlacement`);
* :mod:`.loading` - a glTF/GLB, OBJ or PLY file (or a folder of them) into z-up metres with the
  floor at z = 0, bad files as one-line :class:`~simxr_data.errors.InputError`;
* :mod:`.floor` - the floor: the largest horizontal face area near the scene's lowest level;
* :mod:`.placement` - the wearer's start position and heading, the path checked against the scene;
* :mod:`.body_export` - the other way round: a rendered frame's body, headset and camera frusta as a mesh file.

Nothing here draws; :mod:`simxr_data.render.scene_gl` does (docs/rendering.md, "Your own scenes").
"""

from .loading import SCENE_SUFFIXES, UNITS, UP_AXES, list_scene_files, load_scene_mesh
from .model import SceneMesh, ScenePart, ScenePlacement

__all__ = [
    "SCENE_SUFFIXES",
    "UNITS",
    "UP_AXES",
    "SceneMesh",
    "ScenePart",
    "ScenePlacement",
    "list_scene_files",
    "load_scene_mesh",
]
