"""The one sampler of domain randomisation, seeded by (seed, sequence id, frame index).

``DomainRandomizer(seed, mode).draw(sequence_id, frame)`` returns every value
that shapes a frame's look: outfit (garments, patterns, skin, hair), lighting,
background, the scene around the body (a room, :mod:`.room`, or none) and
sensor. The scene is drawn from a generator of its own, so choosing
``--scene sphere`` or ``room`` leaves every other value as it was. In ``"frame"`` mode (the default, as the paper) each
frame draws its own; in ``"sequence"`` mode every frame of a sequence uses the
draw of its frame 0. Sensor *noise* is always new per frame and camera
(:meth:`noise_seeds`); its parameters are part of the draw. ``to_dict`` is what
the shards record for each frame.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..frame_records import plain_fields
from ..randomness import rng_for
from ..scene.description import Background
from ..scene_mesh.model import ScenePlacement
from .background import load_photo, procedural_background
from .clothing import Outfit, sample_outfit
from .lights import Lighting, sample_lighting
from .room import RoomDraw, sample_room
from .sensor import SENSOR_MODELS, SensorParams, sample_sensor

RANDOMIZE_MODES = ("frame", "sequence")
SCENES = ("room", "sphere")
#: the scene kind of ``--scene-mesh`` (a user's mesh; not a choice of ``--scene``)
MESH_SCENE = "mesh"
#: a scene mesh's albedo tint: overall gain (log-uniform) and each channel's jitter
TINT_GAIN, TINT_JITTER = (0.75, 1.33), 0.08


@dataclass(frozen=True)
class BackgroundDraw:
    """Which background: a procedural one from ``seed`` or the photo ``photo`` (file name),
    turned by ``yaw`` (rad), mirrored if ``flip``, brightness times ``gain``."""

    source: str
    seed: int
    photo: str
    yaw: float
    gain: float
    flip: bool


@dataclass(frozen=True)
class MeshDraw:
    """A user's scene mesh around the body: the file (``file``, its name), where the wearer
    stands in it (the motion's world turned by ``yaw`` rad about z around ``origin``, its first
    pelvis point on the floor, world x, y m, and moved to ``start``, scene x, y m; drawn per
    sequence when the plan is made, see :mod:`simxr_data.scene_mesh.placement`) and the
    albedo ``tint`` (linear RGB factors, drawn like the other values)."""

    file: str
    start: tuple[float, float]
    yaw: float
    origin: tuple[float, float]
    tint: tuple[float, float, float]


@dataclass(frozen=True)
class SceneDraw:
    """What surrounds the body: ``kind`` "room" (then ``room`` holds its one room), "sphere"
    (the background alone; ``room`` empty) or "mesh" (a user's scene, ``mesh`` holds it)."""

    kind: str
    room: tuple[RoomDraw, ...]
    mesh: tuple[MeshDraw, ...] = ()


@dataclass(frozen=True)
class Randomization:
    """Every drawn value of one frame; ``drawn_for`` is the frame index they were drawn for."""

    drawn_for: int
    outfit: Outfit
    lighting: Lighting
    background: BackgroundDraw
    sensor: SensorParams
    scene: SceneDraw

    def to_dict(self) -> dict[str, Any]:
        """Plain values, as ``dataclasses.asdict`` gives them (nested dataclasses become dicts;
        their fields are scalars and tuples, kept as they are), several times faster."""
        return plain_fields(self)


class DomainRandomizer:
    """Draws :class:`Randomization` values; ``photos`` switches backgrounds to user images,
    ``scene`` picks a room around the body or none (:data:`SCENES`) or a user's scene mesh
    (:data:`MESH_SCENE`, placed per sequence by ``placements``: sequence id ->
    :class:`~simxr_data.scene_mesh.ScenePlacement`), ``textures`` adds user images to the
    rooms' floor and wall textures, ``sensor_model`` names the sensor's ranges
    (:data:`~simxr_data.randomize.sensor.SENSOR_MODELS`)."""

    def __init__(
        self,
        seed: int,
        mode: str = "frame",
        photos: Sequence[Path] = (),
        scene: str = "room",
        textures: Sequence[Path] = (),
        placements: Mapping[str, ScenePlacement] | None = None,
        sensor_model: str = "generic",
    ):
        if mode not in RANDOMIZE_MODES:
            raise ValueError(f"randomize mode must be one of {RANDOMIZE_MODES}, got {mode!r}")
        if scene not in (*SCENES, MESH_SCENE):
            raise ValueError(f"scene must be one of {SCENES}, got {scene!r}")
        if sensor_model not in SENSOR_MODELS:
            raise ValueError(f"sensor model must be one of {tuple(SENSOR_MODELS)}, got {sensor_model!r}")
        self.sensor_model = sensor_model
        self.seed, self.mode, self.photos = int(seed), mode, tuple(Path(p) for p in photos)
        self.scene = scene
        self.texture_files = {Path(p).name: Path(p) for p in textures}
        self._last_image: tuple[BackgroundDraw, np.ndarray] | None = None
        self.placements = dict(placements or {})

    def draw(self, sequence_id: str, frame: int) -> Randomization:
        """The values for ``frame`` of ``sequence_id`` (same arguments, same values)."""
        key = int(frame) if self.mode == "frame" else 0
        rng = rng_for(self.seed, "appearance", sequence_id, key)
        outfit: Outfit = sample_outfit(rng)
        lighting: Lighting = sample_lighting(rng)
        if self.photos:
            photo = self.photos[int(rng.integers(len(self.photos)))].name
            bg = BackgroundDraw(
                "photo",
                0,
                photo,
                float(rng.uniform(0, 2 * np.pi)),
                float(rng.uniform(0.6, 1.4)),
                bool(rng.uniform() < 0.5),
            )
        else:
            bg = BackgroundDraw(
                "procedural",
                int(rng.integers(0, 2**31 - 1)),
                "",
                float(rng.uniform(0, 2 * np.pi)),
                float(rng.uniform(0.6, 1.4)),
                False,
            )
        sensor: SensorParams = sample_sensor(rng, self.sensor_model)
        if self.scene == "room":
            room = sample_room(rng_for(self.seed, "room", sequence_id, key), tuple(self.texture_files))
            scene = SceneDraw("room", (room,))
        elif self.scene == MESH_SCENE:
            scene = SceneDraw(MESH_SCENE, (), (self._mesh_draw(sequence_id, key),))
        else:
            scene = SceneDraw("sphere", ())
        return Randomization(key, outfit, lighting, bg, sensor, scene)

    def _mesh_draw(self, sequence_id: str, key: int) -> MeshDraw:
        """The sequence's placement and a tint from a generator of its own (so every other value
        is what the same sequence draws around a room)."""
        placement = self.placements[sequence_id]
        rng = rng_for(self.seed, "scene-mesh", sequence_id, key)
        gain = float(np.exp(rng.uniform(*np.log(TINT_GAIN))))
        tint = tuple(float(gain * (1.0 + v)) for v in rng.uniform(-TINT_JITTER, TINT_JITTER, 3))
        return MeshDraw(placement.scene, placement.start, placement.yaw, placement.origin, tint)

    def noise_seeds(self, sequence_id: str, frame: int, cameras: Sequence[str]) -> dict[str, int]:
        """Camera label -> seed (1 .. 2^31 - 1) of that camera's sensor noise in one frame
        (:func:`~simxr_data.randomize.sensor.gaussian_noise`): one generator per frame, one
        seed per camera in the order given (the rig's order)."""
        rng = rng_for(self.seed, "sensor-noise", sequence_id, int(frame))
        return dict(zip(cameras, (int(v) for v in rng.integers(1, 2**31, size=len(cameras)))))

    def background(self, draw: BackgroundDraw) -> Background:
        """The background cube map of a draw (the last one is kept, for sequence mode)."""
        if self._last_image is None or self._last_image[0] != draw:
            if draw.source == "photo":
                path = next(p for p in self.photos if p.name == draw.photo)
                faces = load_photo(path, draw.flip)
            else:
                faces = procedural_background(draw.seed)
            self._last_image = (draw, faces)
        return Background(self._last_image[1], draw.yaw, draw.gain)
