"""Level a clip's floor before simulating it on the flat ground plane.

Motion capture floors are not always level with the capture's "up": in the
CMU BVH clips (mocap.cs.cmu.edu) the stance feet of a walk rise by 5-12 cm over a
few metres (about 1 deg of tilt; it is in the BVH files themselves). A
kinematic viewer does not mind; a simulated humanoid on the plane z = 0 cannot
follow a reference that walks up an invisible ramp.

:func:`level_floor` finds the floor the clip stands on and moves the clip so
that floor becomes z = 0: per frame the lowest sole point of the humanoid's
feet (:func:`~simxr_bench.sim.feet.sole_positions`) is taken where it is
nearly still (stance), a plane z = a x + b y + c is fitted to those points
(least squares; points more than 2 cm above the plane are dropped and the fit
repeated, so the floor is the lowest surface stood on, not a step or a
bench; slope regularised so a clip that stays in place gets a flat plane), and the clip is rotated rigidly about
a horizontal axis so the plane becomes horizontal, then shifted so it is
z = 0. Poses and velocities are unchanged apart from that rotation (< 3 deg).
"""

from __future__ import annotations

from dataclasses import dataclass, replace

import mujoco
import numpy as np
from scipy.ndimage import gaussian_filter1d, maximum_filter1d
from scipy.spatial.transform import Rotation

from simxr_data.motion import MotionClip

from .feet import sole_positions

STANCE_SPEED = 0.3  # m/s: a lowest sole point slower than this stands on the floor
OUTLIER = 0.02  # m
MAX_TILT_DEG = 3.0
SLOPE_PRIOR = 0.2  # m: stance points spread less than this get their slope pulled to 0


@dataclass(frozen=True)
class FloorFit:
    """The floor found under a clip: z = slope_x x + slope_y y + height (m)."""

    slope_x: float
    slope_y: float
    height: float
    stance_frames: int

    @property
    def tilt_deg(self) -> float:
        return float(np.degrees(np.arctan(np.hypot(self.slope_x, self.slope_y))))


def fit_floor(clip: MotionClip) -> FloorFit:
    """The plane the clip's stance feet stand on (module doc)."""
    pos, rot = clip.global_transforms()
    soles = sole_positions(clip.skeleton, pos, rot)  # [T, 4, 3]
    lowest = soles[np.arange(soles.shape[0]), np.argmin(soles[..., 2], axis=1)]  # [T, 3]
    speed = np.zeros(len(lowest))
    if len(lowest) > 1:
        speed = np.linalg.norm(np.gradient(lowest, 1.0 / clip.fps, axis=0), axis=-1)
    pts = lowest[speed < STANCE_SPEED]
    if len(pts) < 3:
        pts = lowest
    keep = np.ones(len(pts), dtype=bool)
    coef = np.array([0.0, 0.0, float(np.min(pts[:, 2]))])
    for _ in range(4):
        p = pts[keep]
        centre = p[:, :2].mean(axis=0)
        X = np.column_stack([p[:, 0] - centre[0], p[:, 1] - centre[1], np.ones(len(p))])
        reg = np.diag([SLOPE_PRIOR**2 * len(p)] * 2 + [0.0])  # shrinks slopes by s^2 / (s^2 + prior^2)
        sol = np.linalg.solve(X.T @ X + reg, X.T @ p[:, 2])
        coef = np.array([sol[0], sol[1], sol[2] - sol[0] * centre[0] - sol[1] * centre[1]])
        resid = pts[:, 2] - (pts[:, 0] * coef[0] + pts[:, 1] * coef[1] + coef[2])
        new_keep = resid < OUTLIER  # keep everything below: the floor is the lowest support
        if new_keep.sum() < 3 or np.array_equal(new_keep, keep):
            break
        keep = new_keep
    slope = coef[:2]
    limit = np.tan(np.radians(MAX_TILT_DEG))
    norm = float(np.linalg.norm(slope))
    if norm > limit:
        slope = slope * (limit / norm)
    return FloorFit(float(slope[0]), float(slope[1]), float(coef[2]), int(keep.sum()))


def level_floor(clip: MotionClip) -> tuple[MotionClip, FloorFit]:
    """The clip rotated and shifted so its floor is z = 0, and the floor it had."""
    fit = fit_floor(clip)
    normal = np.array([-fit.slope_x, -fit.slope_y, 1.0])
    normal /= np.linalg.norm(normal)
    axis = np.cross(normal, [0.0, 0.0, 1.0])
    angle = np.arcsin(min(1.0, float(np.linalg.norm(axis))))
    R = Rotation.from_rotvec(axis / np.linalg.norm(axis) * angle) if angle > 1e-12 else Rotation.identity()
    # rotate about the point of the floor under the origin, then drop the floor to z = 0
    anchor = np.array([0.0, 0.0, fit.height])
    root = R.apply(clip.root_translation - anchor)
    quats = clip.local_quats.copy()
    quats[:, 0] = (R * Rotation.from_quat(quats[:, 0])).as_quat()
    meta = dict(clip.metadata)
    meta["floor_fit"] = {"slope_x": fit.slope_x, "slope_y": fit.slope_y, "height": fit.height}
    return replace(clip, root_translation=root, local_quats=quats, metadata=meta), fit


def lowest_geom_heights(model, qpos: np.ndarray) -> np.ndarray:
    """Height (m) of the lowest point of the humanoid's collision geoms per frame,
    for qpos [T, nq]: spheres and capsules by their radius, boxes by their corners."""
    data = mujoco.MjData(model)
    body = np.flatnonzero(model.geom_bodyid > 0)
    kinds = model.geom_type[body]
    size = model.geom_size[body]
    out = np.empty(qpos.shape[0])
    for t in range(qpos.shape[0]):
        data.qpos[:] = qpos[t]
        mujoco.mj_kinematics(model, data)
        centre = data.geom_xpos[body, 2]
        mat = data.geom_xmat[body].reshape(-1, 3, 3)
        low = np.where(
            kinds == int(mujoco.mjtGeom.mjGEOM_BOX),
            centre - np.sum(np.abs(mat[:, 2, :]) * size, axis=1),
            np.where(
                kinds == int(mujoco.mjtGeom.mjGEOM_CAPSULE),
                centre - np.abs(mat[:, 2, 2]) * size[:, 1] - size[:, 0],
                centre - size[:, 0],
            ),
        )
        out[t] = low.min()
    return out


def floor_clearance_lift(lowest: np.ndarray, window: int = 2, sigma: float = 1.5) -> np.ndarray:
    """Per-frame upward shift (m) that takes geoms out of the floor: the penetration
    max(0, -lowest), spread by a moving maximum over +-``window`` frames and
    smoothed (Gaussian, ``sigma`` frames) so the shifted reference stays smooth."""
    depth = np.maximum(0.0, -lowest)
    if not depth.any():
        return depth
    spread = maximum_filter1d(depth, size=2 * window + 1, mode="nearest")
    return np.maximum(gaussian_filter1d(spread, sigma, mode="nearest"), depth)
