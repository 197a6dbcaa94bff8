"""The plan's part for ``--scene-mesh``: the scenes read and checked, each sequence given a scene
and a place in it (or skipped), before anything is written.

Each sequence's scene is drawn from the files (seeded by the sequence id), its wearer placed
by :func:`~simxr_data.scene_mesh.placement.place_wearer` from the motion's joints (the
clip's own skeleton; the rendered body differs by centimetres, inside the checks' margins).
A sequence no placement fits is skipped; the counts go into the line ``render`` prints.
"""

from __future__ import annotations

import hashlib
from dataclasses import dataclass, field
from pathlib import Path

from ..errors import InputError
from ..randomness import rng_for
from ..scene_mesh.loading import list_scene_files, load_scene_mesh
from ..scene_mesh.model import SceneMesh, ScenePlacement
from ..scene_mesh.placement import place_wearer, scene_grid
from .sequence_motion import sequence_clip


@dataclass(frozen=True)
class ScenePlan:
    """The scenes of a run: ``files`` (name -> path), each kept sequence's ``placements``
    (sequence id -> placement), the ids of the ``skipped`` sequences, how many were
    ``moved`` (their first drawn place did not fit) and what the plan's hash takes."""

    files: dict[str, Path] = field(default_factory=dict)
    placements: dict[str, ScenePlacement] = field(default_factory=dict)
    skipped: tuple[str, ...] = ()
    moved: int = 0
    hashed: dict = field(default_factory=dict)

    def describe(self) -> str:
        """The plan line's part: scenes, placed, moved, skipped."""
        return (
            f"; scene meshes: {len(self.files)} file(s), {len(self.placements)} sequences placed "
            f"({self.moved} moved to fit), {len(self.skipped)} skipped (no place fits)"
        )


def load_scenes(path: Path, units: str | None, up: str | None, floor: float | None) -> dict[str, SceneMesh]:
    """Every scene ``path`` names, read and checked (InputError on the first bad one)."""
    scenes = {}
    for f in list_scene_files(path):
        if f.name in scenes:
            raise InputError(f, "two scene files of the same name")
        scenes[f.name] = load_scene_mesh(f, units, up, floor)
    return scenes


def plan_scenes(cfg, sequences: list) -> ScenePlan:
    """The :class:`ScenePlan` of ``cfg`` (a RenderConfig with ``scene_mesh``) for its planned
    sequences (SequenceJob), each placed in its drawn scene."""
    files = {p.name: p for p in list_scene_files(cfg.scene_mesh)}
    scenes = load_scenes(cfg.scene_mesh, cfg.scene_units, cfg.scene_up, cfg.scene_floor)
    names = sorted(scenes)
    grids = {}
    placements, skipped, moved = {}, [], 0
    for seq in sequences:
        name = names[int(rng_for(cfg.seed, "scene-mesh-file", seq.sequence_id).integers(len(names)))]
        if name not in grids:
            grids[name] = scene_grid(scenes[name])
        joints = sequence_clip(seq).joint_positions()
        placement = place_wearer(scenes[name], grids[name], joints, rng_for(cfg.seed, "scene-place", seq.sequence_id))
        if placement is None:
            skipped.append(seq.sequence_id)
            continue
        placements[seq.sequence_id] = placement
        moved += placement.attempt > 0
    if not placements:
        raise InputError(cfg.scene_mesh, f"no sequence fits in the scene(s): all {len(sequences)} skipped")
    hashed = {
        "scene_mesh": [(n, hashlib.sha256(files[n].read_bytes()).hexdigest()) for n in names],
        "scene_units": cfg.scene_units,
        "scene_up": cfg.scene_up,
        "scene_floor": cfg.scene_floor,
        "scene_max_triangles": cfg.scene_max_triangles,
    }
    return ScenePlan(files, placements, tuple(skipped), moved, hashed)
