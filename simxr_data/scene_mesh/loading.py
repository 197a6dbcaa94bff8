"""A scene file into a :class:`~.model.SceneMesh`: trimesh reads it, this module puts it in z-up
metres with its floor at z = 0.

Formats: glTF 2.0 (``.gltf`` with its buffers and images, ``.glb``), OBJ (with its ``.mtl``
and texture images), PLY (vertex or face colours). Every mesh of the file is kept, its node
transforms applied; each material becomes one :class:`~.model.ScenePart`.

Axes and units: where the file says, as it says - glTF is +Y up and in metres (its
specification), and a unit trimesh reads from the file (e.g. COLLADA's) is used; otherwise
OBJ is taken as +Y up (what Blender, Maya and most exporters write) and PLY as +Z up (what
scanners write: ScanNet, Replica, Matterport), both in metres. ``up`` and ``units`` given
by the caller (``--scene-up``, ``--scene-units``) override all of that.

Colours: texture images and PLY/OBJ vertex colours are sRGB and turned linear here; material
colour factors (glTF's ``baseColorFactor``, OBJ's ``Kd``) and glTF vertex colours are
linear already (glTF's specification).

Bad files give one :class:`~simxr_data.errors.InputError` line naming the file: unreadable,
no triangles, an absurd size (a wrong unit, most likely), or no floor found.
"""

from __future__ import annotations

import logging
from pathlib import Path

import numpy as np

from ..errors import InputError
from .floor import find_floor
from .model import SceneMesh, ScenePart

SCENE_SUFFIXES = (".glb", ".gltf", ".obj", ".ply")
#: metres per unit
UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001, "in": 0.0254, "ft": 0.3048}
UP_AXES = ("x", "y", "z", "-x", "-y", "-z")
#: the file's axes -> z up (rows: the new x, y, z in the file's coordinates); proper rotations
_TO_Z_UP = {
    "z": ((1, 0, 0), (0, 1, 0), (0, 0, 1)),
    "y": ((1, 0, 0), (0, 0, -1), (0, 1, 0)),
    "x": ((0, 1, 0), (0, 0, 1), (1, 0, 0)),
    "-z": ((1, 0, 0), (0, -1, 0), (0, 0, -1)),
    "-y": ((1, 0, 0), (0, 0, 1), (0, -1, 0)),
    "-x": ((0, -1, 0), (0, 0, 1), (-1, 0, 0)),
}
#: plausible scenes (m): at least this wide, at most this wide and this tall
MIN_WIDTH_M, MAX_WIDTH_M, MAX_HEIGHT_M = 0.5, 1000.0, 200.0
_DEFAULT_ALBEDO = 0.5  # linear grey, for meshes with no colour at all


def _srgb_to_linear(values: np.ndarray) -> np.ndarray:
    c = np.asarray(values, np.float32) / np.float32(255.0)
    return np.where(c <= 0.04045, c / 12.92, ((c + 0.055) / 1.055) ** 2.4).astype(np.float32)


_LINEAR_LUT = np.clip(np.rint(_srgb_to_linear(np.arange(256)) * 255.0), 0, 255).astype(np.uint8)


def list_scene_files(path: str | Path) -> tuple[Path, ...]:
    """The scene files ``path`` names: itself, or a folder's ``.glb``/``.gltf``/``.obj``/``.ply``
    files (sorted by name; one scene each)."""
    path = Path(path)
    if path.is_dir():
        files = tuple(sorted(p for p in path.iterdir() if p.is_file() and p.suffix.lower() in SCENE_SUFFIXES))
        if not files:
            raise InputError(path, f"no scene files ({', '.join(SCENE_SUFFIXES)}) in this folder")
        return files
    if not path.is_file():
        raise InputError(path, "no such scene file or folder")
    if path.suffix.lower() not in SCENE_SUFFIXES:
        raise InputError(path, f"not a scene file: expected one of {', '.join(SCENE_SUFFIXES)}")
    return (path,)


def _file_conventions(path: Path, scene) -> tuple[str, str]:
    """(units, up) the file states or its format implies (see the module doc)."""
    suffix = path.suffix.lower()
    if suffix in (".glb", ".gltf"):
        return "m", "y"
    units = "m"
    if scene.units:
        try:
            scale = scene_units_scale(scene.units)
        except ValueError:
            scale = 1.0
        units = next((k for k, v in UNITS.items() if abs(v - scale) < 1e-9), f"{scale:g}m")
    return units, ("y" if suffix == ".obj" else "z")


def scene_units_scale(name: str) -> float:
    """Metres per unit of a unit name (ours, or one trimesh knows: "meters", "inches", ...)."""
    if name in UNITS:
        return UNITS[name]
    if name.endswith("m") and name[:-1].replace(".", "", 1).isdigit():
        return float(name[:-1])
    import trimesh

    try:
        return float(trimesh.units.unit_conversion(name, "meters"))
    except Exception as exc:  # trimesh names unknown units in various ways
        raise ValueError(f"unknown unit {name!r}") from exc


def _read(path: Path):
    import trimesh

    logging.getLogger("trimesh").setLevel(logging.ERROR)  # its warnings about files are not ours to print
    try:
        return trimesh.load_scene(str(path))
    except Exception as exc:  # noqa: BLE001 - whatever the format's parser raises
        problem = " ".join(str(exc).split())[:200] or type(exc).__name__
        raise InputError(path, f"cannot read this scene file ({problem})") from None


def _part(mesh, rotation: np.ndarray, scale: float, gltf: bool) -> ScenePart | None:
    """One trimesh mesh as a part in z-up metres (floor not yet moved), None if it has no faces."""
    import trimesh

    faces = np.asarray(mesh.faces, np.int64)
    if not len(faces):
        return None
    vertices = (np.asarray(mesh.vertices, np.float64) @ rotation.T) * scale
    normals = np.asarray(mesh.vertex_normals, np.float64) @ rotation.T
    V = len(vertices)
    colours = np.full((V, 3), _DEFAULT_ALBEDO, np.float32)
    uv = texture = None
    visual = mesh.visual
    if isinstance(visual, trimesh.visual.texture.TextureVisuals):
        material = visual.material
        if isinstance(material, trimesh.visual.material.PBRMaterial):
            image, factor = material.baseColorTexture, material.baseColorFactor
        else:
            image, factor = getattr(material, "image", None), getattr(material, "diffuse", None)
        if factor is not None:
            colours[:] = np.asarray(factor, np.float32)[:3] / 255.0
        if image is not None and visual.uv is not None and len(visual.uv) == V:
            uv = np.asarray(visual.uv, np.float32)
            texture = _LINEAR_LUT[np.asarray(image.convert("RGB"), np.uint8)]
    elif visual is not None and visual.kind in ("vertex", "face"):
        rgb = np.asarray(visual.vertex_colors, np.float32)[:, :3]
        colours = rgb / 255.0 if gltf else _srgb_to_linear(rgb)
    return ScenePart(
        vertices=vertices.astype(np.float32),
        faces=faces.astype(np.int32),
        normals=normals.astype(np.float32),
        colours=np.ascontiguousarray(colours, np.float32),
        uv=uv,
        texture=texture,
    )


def load_scene_mesh(
    path: str | Path, units: str | None = None, up: str | None = None, floor: float | None = None
) -> SceneMesh:
    """Read a scene file into z-up metres with its floor at z = 0.

    Args:
        path: a ``.glb``, ``.gltf``, ``.obj`` or ``.ply`` file.
        units: the file's units (a key of :data:`UNITS`), None: as the file says (module doc).
        up: the file's up axis (one of :data:`UP_AXES`), None: as the file says.
        floor: the floor's height along ``up`` in the file's coordinates and units; None:
            found (:func:`~.floor.find_floor`).

    Raises:
        InputError: unreadable, no triangles, absurd size, no floor found (one line each).
    """
    path = Path(path)
    if units is not None and units not in UNITS:
        raise InputError(None, f"--scene-units must be one of {', '.join(UNITS)}")
    if up is not None and up not in UP_AXES:
        raise InputError(None, f"--scene-up must be one of {', '.join(UP_AXES)}")
    scene = _read(path)
    file_units, file_up = _file_conventions(path, scene)
    units, up = units or file_units, up or file_up
    scale = scene_units_scale(units)
    rotation = np.asarray(_TO_Z_UP[up], np.float64)
    gltf = path.suffix.lower() in (".glb", ".gltf")
    meshes = [g for g in scene.dump() if hasattr(g, "faces")]
    parts = [p for p in (_part(m, rotation, scale, gltf) for m in meshes) if p is not None]
    if not parts:
        raise InputError(path, "the scene has no triangles (empty, or points only)")
    vertices = np.concatenate([p.vertices for p in parts]).astype(np.float64)
    if not np.isfinite(vertices).all():
        raise InputError(path, "the scene has vertices that are not finite numbers")
    extent = vertices.max(axis=0) - vertices.min(axis=0)
    width = float(max(extent[0], extent[1]))
    if width < MIN_WIDTH_M or width > MAX_WIDTH_M or extent[2] > MAX_HEIGHT_M:
        raise InputError(
            path,
            f"absurd size for a scene: {extent[0]:.3g} x {extent[1]:.3g} x {extent[2]:.3g} m read in {units} "
            f"with {up} up (expected {MIN_WIDTH_M:g}-{MAX_WIDTH_M:g} m across); give --scene-units or --scene-up",
        )
    triangles = np.concatenate([p.vertices[p.faces].astype(np.float64) for p in parts])
    if floor is None:
        height, area = find_floor(triangles)
        if height is None:
            raise InputError(
                path,
                f"no floor found: no upward-facing horizontal area of {area:.2g} m^2 or more near the scene's "
                "lowest level (check --scene-up, or give --scene-floor HEIGHT)",
            )
    else:
        height = float(floor) * scale
        low, high = vertices[:, 2].min(), vertices[:, 2].max()
        if not low - 1.0 <= height <= high:
            raise InputError(
                path,
                f"--scene-floor {floor:g} lies outside the scene's height range ({low / scale:.3g} to "
                f"{high / scale:.3g} {units} along {up})",
            )
        area = float("nan")
    shift = np.array([0.0, 0.0, height], np.float32)
    parts = [ScenePart(p.vertices - shift, p.faces, p.normals, p.colours, p.uv, p.texture) for p in parts]
    return SceneMesh(path.name, tuple(parts), units, scale, up, height / scale, float(area))
