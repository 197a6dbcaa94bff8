"""``export-body``: one rendered frame's body as a mesh file, with the headset and its cameras' frusta.

The body is posed again from what the shard recorded (the body model and shape of
``/sequence``, the local rotations and root of ``/body/state``, already on the body's own
skeleton, so nothing is rescaled), and its joints are checked against the recorded ones
(within :data:`JOINT_TOLERANCE_M`; more means another body model than the one rendered,
e.g. another Anny version). The headset is a small box at ``/headset/pose`` (x right, y
down, z forward, as the rig's headset frame) and each camera a pyramid from its centre along
its optical axis, :data:`FRUSTUM_DEPTH_M` deep, as wide as its field of view up to 60 degrees
off the axis (a fisheye's 75-85 degrees would make a flat pyramid).

The file is glTF binary (``.glb``): y up, metres (glTF's convention), so the world's
(x, y, z) are the file's (x, z, -y), and any glTF viewer shows the wearer upright. Nodes:
``body``, ``headset``, ``camera_<label>``; the node transforms are identity (everything is
in world coordinates). Written atomically.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..atomic import atomic_write_bytes
from ..body import Skinner, load_body
from ..dataset import Dataset
from ..errors import InputError
from ..motion import MotionClip

JOINT_TOLERANCE_M = 1e-3
FRUSTUM_DEPTH_M = 0.08
FRUSTUM_MAX_HALF_ANGLE_DEG = 60.0
HEADSET_SIZE_M = (0.18, 0.10, 0.09)
#: world (z up) -> glTF (y up)
Z_UP_TO_Y_UP = np.array([[1.0, 0, 0, 0], [0, 0, 1.0, 0], [0, -1.0, 0, 0], [0, 0, 0, 1.0]])


@dataclass(frozen=True)
class BodyExport:
    """What :func:`export_body` wrote: the file, the body's vertex and face counts, the
    cameras drawn, and the largest distance (m) of the re-posed joints from the recorded ones."""

    path: Path
    vertices: int
    faces: int
    cameras: tuple[str, ...]
    joint_error_m: float


def frustum(T_world_camera: np.ndarray, half_angle: float, depth: float = FRUSTUM_DEPTH_M):
    """A pyramid (trimesh) from the camera centre along +z (OpenCV camera frame), ``depth`` m
    long, its square base ``half_angle`` rad off the axis at the sides."""
    import trimesh

    h = depth * math.tan(half_angle)
    corners = np.array([[0, 0, 0], [-h, -h, depth], [h, -h, depth], [h, h, depth], [-h, h, depth]])
    faces = np.array([[0, 1, 2], [0, 2, 3], [0, 3, 4], [0, 4, 1], [1, 3, 2], [1, 4, 3]])
    world = corners @ T_world_camera[:3, :3].T + T_world_camera[:3, 3]
    return trimesh.Trimesh(world, faces, process=False)


def _half_angle(camera: dict) -> float:
    limit = camera.get("max_ray_angle")
    limit = math.pi / 2 if limit is None else float(limit)
    return min(limit, math.radians(FRUSTUM_MAX_HALF_ANGLE_DEG))


def _coloured(mesh, rgba):
    mesh.visual.face_colors = np.tile(np.asarray(rgba, np.uint8), (len(mesh.faces), 1))
    return mesh


def export_body(dataset: str | Path, sequence: str, frame: int, out: str | Path) -> BodyExport:
    """Write frame ``frame`` of ``sequence`` of a rendered ``dataset`` as a ``.glb`` (module doc).

    Raises:
        InputError: not a dataset, no such sequence or frame, ``out`` not ``.glb``, or the body
            model gives other joints than the recorded ones.
    """
    import trimesh

    out = Path(out)
    if out.suffix.lower() != ".glb":
        raise InputError(out, "export-body writes glTF binary: give a .glb file name")
    ds = Dataset(dataset)
    if sequence not in ds.sequence_ids:
        raise InputError(dataset, f"no sequence {sequence!r} (first: {ds.sequence_ids[0]})")
    frames = ds.frames(sequence)
    if not 0 <= frame < frames:
        raise InputError(dataset, f"{sequence} has frames 0-{frames - 1}, not {frame}")
    info, f = ds.info(sequence), ds.frame(sequence, frame)
    body_info = info["body"]
    shape = body_info.get("shape") or {}
    if isinstance(shape, list):
        shape = {s["name"]: float(s["value"]) for s in shape}
    if body_info["model"] != "anny":
        raise InputError(dataset, f"export-body poses Anny bodies; {sequence} was rendered with {body_info['model']!r}")
    body = load_body("anny", shape or None)
    # the recorded rotations and root are on the body's skeleton already: FK and skinning, no retarget
    clip = MotionClip(30.0, f.root_translation[None], f.local_quats[None], skeleton=body.skeleton)
    joints, rotations = clip.global_transforms()
    vertices = Skinner(body).skin(rotations, joints)[0]
    error = float(np.linalg.norm(joints[0] - f.joints, axis=1).max())
    if error > JOINT_TOLERANCE_M:
        raise InputError(
            dataset,
            f"the body model poses {sequence}'s joints {1000 * error:.1f} mm from the recorded ones "
            "(another body model version than the one rendered?)",
        )
    scene = trimesh.Scene()
    mesh = trimesh.Trimesh(vertices, body.faces, process=False)
    scene.add_geometry(_coloured(mesh, (200, 160, 140, 255)), node_name="body", geom_name="body")
    headset = trimesh.creation.box(HEADSET_SIZE_M, f.headset_pose)
    scene.add_geometry(_coloured(headset, (40, 40, 40, 255)), node_name="headset", geom_name="headset")
    labels = tuple(info["cameras"]) if isinstance(info["cameras"], dict) else tuple(c["label"] for c in info["cameras"])
    cameras = info["cameras"] if isinstance(info["cameras"], dict) else {c["label"]: c for c in info["cameras"]}
    for label, T in zip(labels, f.camera_poses):
        pyramid = frustum(T, _half_angle(cameras[label]))
        scene.add_geometry(_coloured(pyramid, (250, 200, 40, 255)), node_name=f"camera_{label}", geom_name=label)
    scene.apply_transform(Z_UP_TO_Y_UP)
    atomic_write_bytes(out, scene.export(file_type="glb"))
    return BodyExport(out, len(vertices), len(body.faces), labels, error)
