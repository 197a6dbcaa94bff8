"""A frame's random draw resolved into what the renderer and the sensor take.

The draw (:class:`~simxr_data.randomize.sampler.Randomization`) is a record of
values; here it becomes a :class:`~simxr_data.scene.description.FrameScene` (the body's material,
the lights moved to the wearer, the background image) and the sensor's inputs
(parameters, one noise seed per camera), before anything is drawn.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..body.posing import PosedBody
from ..randomize.room import lights_inside, resolve_room
from ..randomize.sampler import DomainRandomizer, Randomization
from ..randomize.sensor import SensorParams
from ..scene.description import Background, FrameScene, SceneInFrame, Surface
from ..scene_mesh.model import ScenePlacement

#: the background of a closed room: never seen (every ray meets a wall, the floor or the ceiling),
#: so not made; mid grey should a ray slip through an edge
CLOSED_ROOM = Background(np.full((6, 3, 3), 0.5, np.float32))


@dataclass(frozen=True, eq=False)
class FrameInputs:
    """One frame, resolved: the scene to draw, the sensor's parameters and each camera's
    noise seed (camera label -> seed)."""

    scene: FrameScene
    sensor: SensorParams
    noise_seeds: dict[str, int]


def resolve_frame(
    posed: PosedBody,
    t: int,
    surface: Surface,
    draw: Randomization,
    randomizer: DomainRandomizer,
    T_world_headset: np.ndarray,
    cameras: dict[str, np.ndarray],
    sequence_id: str,
) -> FrameInputs:
    """Frame ``t`` of ``sequence_id`` resolved (``cameras``: label -> ``T_world_camera``, in
    the rig's order, which orders the noise seeds). Its :class:`FrameScene`: lights follow the
    pelvis, the eye is the headset; a drawn room stands around the floor point under the pelvis
    of the frame it was drawn for, with the point and spot lights moved inside it."""
    pelvis = posed.joints[t, 0].copy()
    pelvis[2] = 0.0
    lights = tuple(light.moved(pelvis) for light in draw.lighting.lights)
    room = None
    if draw.scene.room:
        anchor = posed.joints[min(draw.drawn_for, posed.num_frames - 1), 0]
        room = resolve_room(draw.scene.room[0], anchor, posed.joints[t, 0], randomizer.texture_files)
        body = posed.joints[t, 0].copy()
        body[2] = max(body[2] - 0.3, 0.0)  # the lights' aim: around the trunk (see randomize.lights)
        lights = lights_inside(lights, room, body)
    mesh = None
    if draw.scene.mesh:
        m = draw.scene.mesh[0]
        T = ScenePlacement(m.file, m.start, m.yaw, m.origin).T_world_scene()
        mesh = SceneInFrame(m.file, T, m.tint)
    scene = FrameScene(
        vertices=posed.vertices[t],
        normals=posed.normals[t],
        surface=surface,
        lights=lights,
        ambient=draw.lighting.ambient,
        background=randomizer.background(draw.background) if room is None or not room.closed else CLOSED_ROOM,
        T_world_cameras=cameras,
        eye=T_world_headset[:3, 3],
        room=room,
        mesh=mesh,
    )
    seeds = randomizer.noise_seeds(sequence_id, t, tuple(cameras))
    return FrameInputs(scene, draw.sensor, seeds)
