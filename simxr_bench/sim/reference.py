"""Reference motions prepared for the simulator: joint-space trajectories plus body readouts.

A :class:`ReferenceMotion` is computed once per clip (frames at the clip's
rate, which must be the control rate, 30 fps):

* ``qpos`` [T, 76] in MuJoCo's layout (:mod:`simxr_bench.sim.humanoid`), hinge
  angles continuous in time: the pose a humanoid is reset to;
* ``plan_qpos`` [T, 76], ``qvel`` [T, 75], ``qacc`` [T, 75]: the trajectory a
  controller plans with (:mod:`simxr_bench.sim.tracking_plan`: feet put on the floor,
  low-passed); ``qacc[t]`` is the constant acceleration that takes frame t-1
  to frame t in one step;
* body (= joint) positions [T, 24, 3] (m) and rotations [T, 24, 3, 3] from the
  clip's forward kinematics, what metrics compare with; linear [T, 24, 3]
  (m/s) and angular velocities [T, 24, 3] (rad/s) from MuJoCo's kinematics of
  (qpos, qvel), so a humanoid reset to a frame reads out exactly that frame;
  all in the world frame;
* ``plan_body_pos`` [T, 24, 3] (m): the body positions of ``plan_qpos`` (MuJoCo's
  kinematics), the reference as the plan smooths it; metrics compare velocities
  and accelerations with it too, since the clips' own 30 fps jitter sets a floor
  under those against the raw reference;
* the headset pose [T, 4, 4] (``T_world_headset = T_world_head @ T_head_headset``)
  when a rig mount is given.

:meth:`ReferenceMotion.from_clip` first makes the clip simulable: its floor
levelled (:mod:`.floor`), standing feet laid flat (:mod:`.feet`, which moves
no joint but the toes) and frames whose collision geoms would be inside the
floor lifted just out of it (:func:`~simxr_bench.sim.floor.floor_clearance_lift`).

Bad input (NaN or infinite values, fewer than two frames, a rate other than
the control rate) raises :class:`~simxr_data.errors.InputError` with one line.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np
from scipy.spatial.transform import Rotation

from simxr_data.errors import InputError
from simxr_data.motion import MotionClip
from simxr_data.rotations import make_quats_continuous
from simxr_data.skeleton import JOINT_INDEX, NUM_JOINTS, Skeleton

from .feet import flatten_stance_feet
from .floor import floor_clearance_lift, level_floor, lowest_geom_heights
from .hinges import NUM_HINGES, continuous_hinges
from .humanoid import Humanoid, humanoid_for, quat_xyzw_to_wxyz
from .spec import CONTROL_HZ
from .state import read_state
from .tracking_plan import plan_trajectory

HEAD = JOINT_INDEX["Head"]
DEFAULT_SMOOTH_SIGMA = 1.0  # frames


@dataclass(frozen=True)
class TargetFrame:
    """One frame for an imitator to reach (see :class:`ReferenceMotion` for units and frames).

    Teachers get them from a reference motion (:meth:`ReferenceMotion.frame`: privileged,
    the motion itself). A method that tracks its own estimate builds them from what it
    predicted from the headset (KinPoly-v, :mod:`simxr_bench.policies.kinpoly_v.policy`;
    ``index`` -1 there): the type says what an imitator needs, not where it came from.
    """

    index: int
    qpos: np.ndarray  # [76]
    qvel: np.ndarray  # [75]
    qacc: np.ndarray  # [75]
    plan_qpos: np.ndarray  # [76] the plan's pose, which qvel and qacc belong to
    body_pos: np.ndarray  # [24, 3]
    body_rot: np.ndarray  # [24, 3, 3]
    body_linvel: np.ndarray  # [24, 3]
    body_angvel: np.ndarray  # [24, 3]
    headset: np.ndarray | None = None  # [4, 4] T_world_headset


@dataclass(frozen=True, eq=False)
class ReferenceMotion:
    """A clip in simulator terms (module doc). ``name`` identifies it in logs and errors."""

    name: str
    fps: float
    skeleton: Skeleton
    qpos: np.ndarray
    qvel: np.ndarray
    qacc: np.ndarray
    plan_qpos: np.ndarray
    body_pos: np.ndarray
    body_rot: np.ndarray
    body_linvel: np.ndarray
    body_angvel: np.ndarray
    headset: np.ndarray | None = None
    T_head_headset: np.ndarray | None = None  # [4, 4] the mount the headset poses were made with
    plan_body_pos: np.ndarray | None = None  # [T, 24, 3] body positions of plan_qpos (module doc)

    @property
    def num_frames(self) -> int:
        return self.qpos.shape[0]

    def frame(self, t: int) -> TargetFrame:
        """Frame ``t`` (0 <= t < num_frames): views of the arrays, made once per frame
        and kept (a control loop asks for every frame)."""
        if not 0 <= t < self.num_frames:
            raise IndexError(f"reference {self.name!r} has {self.num_frames} frames, asked for {t}")
        frames = self.__dict__.get("_frames")
        if frames is None:
            frames = [None] * self.num_frames
            object.__setattr__(self, "_frames", frames)
        frame = frames[t]
        if frame is None:
            frame = frames[t] = TargetFrame(
                t,
                self.qpos[t],
                self.qvel[t],
                self.qacc[t],
                self.plan_qpos[t],
                self.body_pos[t],
                self.body_rot[t],
                self.body_linvel[t],
                self.body_angvel[t],
                None if self.headset is None else self.headset[t],
            )
        return frame

    def __getstate__(self) -> dict:  # the frame cache is rebuilt where needed
        return {k: v for k, v in self.__dict__.items() if k != "_frames"}

    # ------------------------------------------------------------ construction
    @classmethod
    def from_arrays(
        cls,
        root_translation: np.ndarray,
        local_quats: np.ndarray,
        fps: float = CONTROL_HZ,
        skeleton: Skeleton | None = None,
        name: str = "reference",
        T_head_headset: np.ndarray | None = None,
        humanoid: Humanoid | None = None,
        clear_floor: bool = True,
        smooth_sigma: float | None = None,
        ground_plan: bool = True,
    ) -> ReferenceMotion:
        """From root positions [T, 3] (m) and local quaternions [T, 24, 4] (x, y, z, w).

        ``clear_floor`` lifts frames whose collision geoms would be inside the floor
        just out of it; ``smooth_sigma`` (frames, default ``DEFAULT_SMOOTH_SIGMA``)
        and ``ground_plan`` shape the plan
        (:func:`~simxr_bench.sim.tracking_plan.plan_trajectory`)."""
        trans = np.asarray(root_translation, dtype=np.float64)
        quats = np.asarray(local_quats, dtype=np.float64)
        _check(name, trans, quats, fps)
        skeleton = skeleton or Skeleton()
        humanoid = humanoid or humanoid_for(skeleton)
        if not np.allclose(humanoid.skeleton.offsets, skeleton.offsets, atol=1e-9):
            raise InputError(
                None,
                f"reference {name!r}: its skeleton differs from the humanoid's; "
                "build the humanoid with humanoid_for(clip.skeleton)",
            )
        quats = quats / np.linalg.norm(quats, axis=-1, keepdims=True)
        local = Rotation.from_quat(quats.reshape(-1, 4)).as_matrix().reshape(-1, NUM_JOINTS, 3, 3)
        hinges = continuous_hinges(local, humanoid.spec).reshape(-1, NUM_HINGES)
        root_quat = quat_xyzw_to_wxyz(make_quats_continuous(Rotation.from_matrix(local[:, 0]).as_quat()))
        qpos = np.concatenate([trans, root_quat, hinges], axis=-1)
        if clear_floor:
            qpos[:, 2] += floor_clearance_lift(lowest_geom_heights(humanoid.model, qpos))
        sigma = DEFAULT_SMOOTH_SIGMA if smooth_sigma is None else smooth_sigma
        plan_qpos, qvel, qacc = plan_trajectory(humanoid, qpos, fps, sigma, ground_plan)
        pos, rot = skeleton.forward_kinematics_rotmat(qpos[:, :3], local)
        linvel, angvel, plan_pos = _body_readouts(humanoid, qpos, qvel, plan_qpos)
        headset = None
        if T_head_headset is not None:
            T_world_head = np.tile(np.eye(4), (qpos.shape[0], 1, 1))
            T_world_head[:, :3, :3] = rot[:, HEAD]
            T_world_head[:, :3, 3] = pos[:, HEAD]
            headset = T_world_head @ np.asarray(T_head_headset)
        return cls(
            name=name,
            fps=float(fps),
            skeleton=skeleton,
            qpos=qpos,
            qvel=qvel,
            qacc=qacc,
            plan_qpos=plan_qpos,
            body_pos=pos,
            body_rot=rot,
            body_linvel=linvel,
            body_angvel=angvel,
            headset=headset,
            T_head_headset=None if T_head_headset is None else np.asarray(T_head_headset, dtype=np.float64),
            plan_body_pos=plan_pos,
        )

    @classmethod
    def from_clip(
        cls,
        clip: MotionClip,
        name: str | None = None,
        T_head_headset: np.ndarray | None = None,
        humanoid: Humanoid | None = None,
        level: bool = True,
        flatten_feet: bool = True,
        **kwargs,
    ) -> ReferenceMotion:
        """From a :class:`~simxr_data.motion.MotionClip` at the control rate (30 fps);
        ``level`` and ``flatten_feet`` prepare it (module doc); ``kwargs`` go to
        :meth:`from_arrays`."""
        name = name or str(clip.metadata.get("id") or clip.metadata.get("source_file") or "clip")
        if level:
            clip, _ = level_floor(clip)
        if flatten_feet:
            clip = flatten_stance_feet(clip)
        return cls.from_arrays(
            clip.root_translation, clip.local_quats, clip.fps, clip.skeleton, name, T_head_headset, humanoid, **kwargs
        )


def _body_readouts(
    humanoid: Humanoid, qpos: np.ndarray, qvel: np.ndarray, plan_qpos: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Body linear and angular velocities [T, 24, 3] (world) that MuJoCo's kinematics give
    for (qpos, qvel), what the simulation reads out in that state, and the body positions
    [T, 24, 3] of ``plan_qpos``."""
    model = humanoid.model
    data = mujoco.MjData(model)
    lin = np.empty((qpos.shape[0], NUM_JOINTS, 3))
    ang, plan_pos = np.empty_like(lin), np.empty_like(lin)
    for t in range(qpos.shape[0]):
        data.qpos[:] = qpos[t]
        data.qvel[:] = qvel[t]
        mujoco.mj_kinematics(model, data)
        mujoco.mj_comPos(model, data)
        mujoco.mj_comVel(model, data)
        state = read_state(model, data)
        lin[t], ang[t] = state.body_linvel, state.body_angvel
        data.qpos[:] = plan_qpos[t]
        mujoco.mj_kinematics(model, data)
        plan_pos[t] = read_state(model, data).body_pos
    return lin, ang, plan_pos


def _check(name: str, trans: np.ndarray, quats: np.ndarray, fps: float) -> None:
    if trans.ndim != 2 or trans.shape[1] != 3 or quats.shape != (trans.shape[0], NUM_JOINTS, 4):
        raise InputError(
            None,
            f"reference {name!r}: expected root [T, 3] and quaternions [T, 24, 4], got {trans.shape} and {quats.shape}",
        )
    if trans.shape[0] < 2:
        raise InputError(
            None,
            f"reference {name!r} has {trans.shape[0]} frame(s); "
            "the simulator needs at least two (a start and a target)",
        )
    bad = ~(np.isfinite(trans).all(axis=1) & np.isfinite(quats).all(axis=(1, 2)))
    if bad.any():
        frames = np.flatnonzero(bad)
        shown = ", ".join(map(str, frames[:5])) + (", ..." if len(frames) > 5 else "")
        raise InputError(None, f"reference {name!r} has NaN or infinite values at {len(frames)} frame(s): {shown}")
    if np.any(np.linalg.norm(quats, axis=-1) < 1e-6):
        raise InputError(None, f"reference {name!r} has zero quaternions")
    if not abs(fps - CONTROL_HZ) < 1e-6:
        raise InputError(
            None,
            f"reference {name!r} is at {fps:g} fps; the simulator runs at "
            f"{CONTROL_HZ:g} Hz: resample it first (MotionClip.resample({CONTROL_HZ:g}))",
        )
