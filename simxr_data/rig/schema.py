"""The rig file schema (``simxr-rig/1``) and the vignetting profile schema, validated key by key.

Every problem is one :class:`~simxr_data.errors.InputError` line naming the file, the
camera (by label) and the key path, e.g. ``aria.yaml: camera 'camera-slam-right': field
'T_headset_camera.quaternion_xyzw': not a unit quaternion (norm 1.02)``. The schema is
documented in docs/cameras.md. A hand-written walker rather than a schema library: with
pydantic the same checks and messages took more lines (the structure is a few lines of
models, but turning its errors back into these messages, and the checks a schema cannot
express, outweigh what it saves).
"""

from __future__ import annotations

import json
import math
from itertools import pairwise
from pathlib import Path
from typing import Any

import numpy as np

from ..cameras import CameraParameterError, make_camera
from ..errors import InputError
from .model import (
    RenderSettings,
    Rig,
    RigCamera,
    check_camera_sees_body,
    make_transform,
    packaged_file,
    transform_parts,
)
from .vignetting import PROFILE_SCHEMA, VignettingProfile

SCHEMA = "simxr-rig/1"
QUATERNION_TOLERANCE = 1e-6  # | |q| - 1 | allowed in a file
MAX_HEADSET_OFFSET_M = 0.3  # the headset must sit on the head
MAX_CAMERA_OFFSET_M = 0.5  # cameras must sit on the headset


# ------------------------------------------------------------------ rig files
_RIG_FIELDS = {"schema", "name", "description", "source", "T_head_headset", "render", "vignetting", "cameras"}
_CAMERA_FIELDS = {
    "label",
    "model",
    "params",
    "image_size",
    "max_ray_angle_rad",
    "valid_radius_px",
    "T_headset_camera",
}
_RENDER_FIELDS = {"size", "output_size", "monochrome"}
_TRANSFORM_FIELDS = {"translation_m", "quaternion_xyzw"}
_PROFILE_FIELDS = {"schema", "description", "source", "derivation", "radius", "gain"}


class _Where:
    """A place in a rig file (path, camera, field prefix), for one-line errors."""

    def __init__(self, path: str | Path | None, camera: str | None = None, prefix: str = ""):
        self.path, self.camera, self.prefix = path, camera, prefix

    def sub(self, fieldname: str) -> _Where:
        return _Where(self.path, self.camera, f"{self.prefix}{fieldname}.")

    def error(self, fieldname: str, problem: str) -> InputError:
        name = (self.prefix + fieldname).rstrip(".")
        where = f"camera {self.camera!r}: " if self.camera is not None else ""
        return InputError(self.path, f"{where}{f'field {name!r}: ' if name else ''}{problem}")

    def mapping(self, value: Any, allowed: set[str]) -> dict:
        if not isinstance(value, dict):
            raise self.error("", f"must be a mapping, got {type(value).__name__}")
        unknown = sorted(set(map(str, value)) - allowed)
        if unknown:
            raise self.error(unknown[0], f"unknown field (known: {', '.join(sorted(allowed))})")
        return value

    def get(self, d: dict, key: str) -> Any:
        if d.get(key) is None:
            raise self.error(key, "missing")
        return d[key]

    def numbers(self, d: dict, key: str, count: int | None = None) -> list[float]:
        v = self.get(d, key)
        if not isinstance(v, list) or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v):
            raise self.error(key, "must be a list of numbers")
        if count is not None and len(v) != count:
            raise self.error(key, f"must have {count} values, got {len(v)}")
        if not all(math.isfinite(x) for x in v):
            raise self.error(key, "values must be finite")
        return [float(x) for x in v]

    def size(self, d: dict, key: str) -> tuple[int, int]:
        v = self.numbers(d, key, 2)
        if not all(x == int(x) and x > 0 for x in v):
            raise self.error(key, "must be [width, height], positive integers")
        return int(v[0]), int(v[1])

    def transform(self, d: dict, key: str, max_offset: float) -> np.ndarray:
        at = self.sub(key)
        d = at.mapping(self.get(d, key), _TRANSFORM_FIELDS)
        t, q = at.numbers(d, "translation_m", 3), at.numbers(d, "quaternion_xyzw", 4)
        norm = math.sqrt(sum(v * v for v in q))
        if abs(norm - 1.0) > QUATERNION_TOLERANCE:
            raise at.error("quaternion_xyzw", f"not a unit quaternion (norm {norm:.9g})")
        if np.linalg.norm(t) > max_offset:
            raise at.error("translation_m", f"{np.linalg.norm(t):.3f} m, more than {max_offset} m")
        return make_transform(t, q)


def _camera_from_dict(value: Any, index: int, path: str | Path | None) -> RigCamera:
    label = value.get("label") if isinstance(value, dict) else None
    where = _Where(path, label if isinstance(label, str) else f"cameras[{index}]")
    d = where.mapping(value, _CAMERA_FIELDS)
    if not isinstance(where.get(d, "label"), str) or not label.strip():
        raise where.error("label", "must be a non-empty string")
    params, size = where.numbers(d, "params"), where.size(d, "image_size")
    limits = [d.get("max_ray_angle_rad"), d.get("valid_radius_px")]
    for key, v in zip(("max_ray_angle_rad", "valid_radius_px"), limits):
        if v is not None and (isinstance(v, bool) or not isinstance(v, (int, float))):
            raise where.error(key, "must be a number or null")
    try:
        camera = make_camera(str(where.get(d, "model")), params, size, *limits)
    except CameraParameterError as err:
        raise where.error(err.field, err.problem) from None
    cx, cy = camera.principal_point
    if not (0.0 <= cx <= camera.width and 0.0 <= cy <= camera.height):
        # the renderer's tiles are planned around the optical axis, which such a camera does not image
        raise where.error(
            "params",
            f"principal point ({cx:.1f}, {cy:.1f}) px lies outside the "
            f"{camera.width}x{camera.height} image; check the order of the values "
            f"({camera.name}: fx, fy, cx, cy, ...) and that they are in pixels",
        )
    T = where.transform(d, "T_headset_camera", MAX_CAMERA_OFFSET_M)
    return RigCamera(label, camera, T)


def _render_from_dict(value: Any, where: _Where) -> RenderSettings:
    default = RenderSettings()
    if value is None:
        return default
    at = where.sub("render")
    d = at.mapping(value, _RENDER_FIELDS)
    size = at.size(d, "size") if "size" in d else default.size
    out = at.size(d, "output_size") if "output_size" in d else default.output_size
    mono = d.get("monochrome", default.monochrome)
    if not isinstance(mono, bool):
        raise at.error("monochrome", "must be true or false")
    if out[0] * size[1] != out[1] * size[0]:
        raise at.error("output_size", f"{out} is not a uniform scale of render.size {size}")
    return RenderSettings(size, out, mono)


def rig_from_dict(data: Any, path: str | Path | None = None) -> Rig:
    """Validate a parsed rig file and build the :class:`Rig` (errors name ``path``; a
    ``vignetting`` profile is looked up beside ``path``, then among the shipped ones)."""
    where = _Where(path)
    d = where.mapping(data, _RIG_FIELDS)
    schema = d.get("schema", SCHEMA)
    if schema != SCHEMA:
        raise where.error("schema", f"unsupported {schema!r}; this version reads {SCHEMA!r}")
    name = where.get(d, "name")
    if not isinstance(name, str) or not name.strip():
        raise where.error("name", "must be a non-empty string")
    T_head_headset = where.transform(d, "T_head_headset", MAX_HEADSET_OFFSET_M)
    items = where.get(d, "cameras")
    if not isinstance(items, list) or not items:
        raise where.error("cameras", "must be a non-empty list")
    cameras = tuple(_camera_from_dict(c, i, path) for i, c in enumerate(items))
    labels = [c.label for c in cameras]
    for label in labels:
        if labels.count(label) > 1:
            raise _Where(path, label).error("label", "used by more than one camera")
    render = _render_from_dict(d.get("render"), where)
    vignetting = d.get("vignetting")
    if vignetting is not None and (not isinstance(vignetting, str) or not vignetting.strip()):
        raise where.error("vignetting", "must be the name or path of a vignetting profile (JSON)")
    for c in cameras:
        w, h = c.camera.size
        if render.size[0] * h != render.size[1] * w:
            raise _Where(path, c.label).error(
                "image_size", f"{(w, h)} is not a uniform scale of render.size {render.size}"
            )
    rig = Rig(
        name=name,
        cameras=cameras,
        T_head_headset=T_head_headset,
        render=render,
        description=str(d.get("description") or "").strip(),
        source=str(d.get("source") or "").strip(),
        vignetting_profile=None if vignetting is None else load_profile(vignetting, path),
    )
    check_camera_sees_body(rig, path)
    return rig


# ------------------------------------------------------------------ vignetting profiles
def profile_from_dict(data: Any, name: str, path: str | Path | None = None) -> VignettingProfile:
    """Validate a parsed vignetting profile (radius from 0, increasing; gain in [0, 1])."""
    where = _Where(path)
    d = where.mapping(data, _PROFILE_FIELDS)
    schema = d.get("schema", PROFILE_SCHEMA)
    if schema != PROFILE_SCHEMA:
        raise where.error("schema", f"unsupported {schema!r}; this version reads {PROFILE_SCHEMA!r}")
    radius, gain = where.numbers(d, "radius"), where.numbers(d, "gain")
    if len(radius) < 2 or len(gain) != len(radius):
        raise where.error("gain", f"{len(gain)} values for {len(radius)} radii (at least 2 of each)")
    if radius[0] != 0.0 or not all(b > a for a, b in pairwise(radius)):
        raise where.error("radius", "must start at 0 and increase")
    if not all(0.0 <= g <= 1.0 for g in gain):
        raise where.error("gain", "values must lie in [0, 1]")
    text = {k: str(d.get(k) or "").strip() for k in ("description", "source")}
    return VignettingProfile(name, tuple(radius), tuple(gain), **text)


def load_profile(spec: str, rig_path: str | Path | None = None) -> VignettingProfile:
    """The profile a rig file names: a JSON path (relative to the rig file) or a shipped profile's name."""
    beside = (Path(rig_path).parent if rig_path is not None else Path()) / spec
    path = beside if beside.is_file() or Path(spec).name != spec else packaged_file(spec)  # a bare name: shipped
    if not path.is_file():
        raise _Where(rig_path).error("vignetting", f"no profile {spec!r} beside the rig file, nor shipped")
    try:
        data = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as err:
        raise InputError(path, f"cannot read the vignetting profile: {err}") from None
    return profile_from_dict(data, spec, path)


# ------------------------------------------------------------------ back to a file's form
def _transform_dict(T: np.ndarray) -> dict:
    t, q = transform_parts(T)
    return {"translation_m": t, "quaternion_xyzw": q}


def rig_to_dict(rig: Rig) -> dict:
    """The rig as plain data in the file schema (inverse of :func:`rig_from_dict`)."""
    out: dict[str, Any] = {"schema": SCHEMA, "name": rig.name}
    if rig.description:
        out["description"] = rig.description
    if rig.source:
        out["source"] = rig.source
    out["T_head_headset"] = _transform_dict(rig.T_head_headset)
    out["render"] = {
        "size": list(rig.render.size),
        "output_size": list(rig.render.output_size),
        "monochrome": rig.render.monochrome,
    }
    if rig.vignetting_profile is not None:  # absent, not null: rigs without one keep their dataset hashes
        out["vignetting"] = rig.vignetting_profile.name
    out["cameras"] = [
        {
            "label": c.label,
            "model": c.camera.name,
            "params": list(c.camera.params),
            "image_size": list(c.camera.size),
            "max_ray_angle_rad": c.camera.max_ray_angle,
            "valid_radius_px": c.camera.valid_radius,
            "T_headset_camera": _transform_dict(c.T_headset_camera),
        }
        for c in rig.cameras
    ]
    return out
