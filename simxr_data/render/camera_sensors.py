"""The sensor stage of a rig: rendered luminance in, each camera's 8-bit image out.

:class:`CameraSensors` holds, per camera of a rig at its stored size, what the
sensor model (:func:`~simxr_data.randomize.sensor.apply_sensor`) needs besides
the frame's draw: the vignetting fall-off over the image and the valid-pixel
mask. The fall-off's *shape* is the rig's measured profile where it ships one
(:meth:`~simxr_data.rig.Rig.vignetting`: the light lost, ``1 - gain``,
scaled to 1 at the darkest valid pixel), else the parametric ``(ray angle /
max ray angle)^2``; its *strength* (the light lost at that darkest point) is
the frame's drawn ``vignetting``. ``sensor_scale`` sensor pixels per stored pixel each
way: 1 draws the noise at the stored size, more at the sensor size
(:func:`~simxr_data.randomize.sensor.apply_sensor`). The renderer produces luminance only;
the worker exposes it here with the frame's drawn sensor parameters and noise
seeds.
"""

from __future__ import annotations

import numpy as np

from ..cameras.fov import image_rays
from ..frame_records import CameraFrame
from ..randomize.sensor import SensorParams, apply_sensor
from ..rig import Rig
from .frame_renderer import CameraRender


def measured_falloff(gain: np.ndarray, valid: np.ndarray) -> np.ndarray:
    """The fall-off shape of a measured gain image [h, w] (1 - gain, scaled to 1 at the
    darkest valid pixel) float32."""
    loss = np.clip(1.0 - gain, 0.0, 1.0)
    worst = float(loss[valid].max()) if valid.any() else 0.0
    return (loss / worst if worst > 0 else loss).astype(np.float32)


def radial_falloff(camera) -> np.ndarray:
    """``(ray angle / max ray angle)^2`` [h, w] float32, clipped to [0, 1]: where the
    parametric vignetting takes its light."""
    rays, _ = image_rays(camera)
    angle = np.arctan2(np.linalg.norm(rays[..., :2], axis=-1), rays[..., 2])
    return np.clip((angle / camera.max_ray_angle) ** 2, 0.0, 1.0).astype(np.float32)


class CameraSensors:
    """Per camera of ``rig_out`` (a rig at the stored size): vignetting fall-off and valid mask;
    ``sensor_scale``: sensor pixels per stored pixel where the noise is drawn (module doc)."""

    falloff: dict[str, np.ndarray]

    def __init__(self, rig_out: Rig, sensor_scale: int = 1):
        self.labels = rig_out.labels
        self.sensor_scale = int(sensor_scale)
        self.falloff: dict[str, np.ndarray] = {}
        self._valid: dict[str, np.ndarray] = {}
        for c in rig_out.cameras:
            _, valid = image_rays(c.camera)
            self._valid[c.label] = valid.astype(np.float32)
            gain = rig_out.vignetting(c.label, c.camera.size)
            self.falloff[c.label] = radial_falloff(c.camera) if gain is None else measured_falloff(gain, valid)

    def expose(
        self, renders: dict[str, CameraRender], params: SensorParams, noise_seeds: dict[str, int]
    ) -> dict[str, CameraFrame]:
        """Each camera's stored frame: its rendered luminance through the sensor model with
        the frame's ``params`` and that camera's noise seed."""
        return {
            label: CameraFrame(
                apply_sensor(
                    r.luma, params, self.falloff[label], self._valid[label], noise_seeds[label], self.sensor_scale
                ),
                r.mask.astype(np.uint8) * 255,
                r.range,
                r.T_world_camera,
                r.labels,
            )
            for label, r in renders.items()
        }
