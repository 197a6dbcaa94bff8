"""The humanoid's physics on MuJoCo Warp: many copies of one model stepped together.

:class:`WarpHumanoids` holds ``num_worlds`` humanoids in MuJoCo Warp
(``pip install 'simxr[warp]'``; https://github.com/google-deepmind/mujoco_warp)
on a Warp device: a CUDA GPU, or the CPU where there is none (Warp compiles
its kernels for either; the first step of a new model compiles them, tens of
seconds on a CPU, cached afterwards in ``~/.cache/warp``).

The model is the one :func:`~simxr_bench.sim.mjcf.humanoid_spec` builds, with
the solver MuJoCo Warp has: PGS (the CPU default, :mod:`.spec`) is not in MuJoCo
Warp, so :func:`warp_spec` switches to Newton with a sparse Jacobian (Warp's
dense path stops at 60 DoF; the humanoid has 75). Compare figures against
MuJoCo C with the same :func:`warp_spec` model, as ``benchmarks/bench_warp.py``
does.

A control step is the simulator's (:mod:`.env`): ``SUBSTEPS`` physics steps with
the actuators' PD targets (``ctrl``, hinge angles in rad) held, then the
kinematics and the bodies' velocities of the state reached (as the CPU
environment's closing ``mj_step1``: ``xpos``, ``xquat``, ``cvel``, ``subtree_com``
then describe ``qpos`` / ``qvel``). On a GPU the control step is captured once as a
CUDA graph and replayed. :meth:`WarpHumanoids.torch_views` gives torch tensors
sharing Warp's memory, so a policy on the same device reads states and writes
actions without copies.
"""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np

from simxr_data.errors import InputError
from simxr_data.skeleton import Skeleton

from .humanoid import Humanoid
from .spec import DEFAULT_SPEC, SUBSTEPS, HumanoidSpec

IMITATION_NCONMAX = 48  # contacts per world: enough for a humanoid lying on the floor
IMITATION_NJMAX = 256  # constraint rows per world (4 per pyramidal contact, plus joint limits)


def warp_spec(spec: HumanoidSpec = DEFAULT_SPEC) -> HumanoidSpec:
    """``spec`` with the solver settings MuJoCo Warp supports (Newton, sparse Jacobian)."""
    return replace(spec, solver="Newton", jacobian="sparse")


def _import_warp():
    try:
        import mujoco_warp
        import warp
    except ImportError:
        raise InputError(None, "the warp engine needs MuJoCo Warp: pip install 'simxr[warp]'") from None
    warp.config.log_level = warp.LOG_WARNING  # no banner or module-load lines on stdout (a command's output is its own)
    return warp, mujoco_warp


class WarpHumanoids:
    """``num_worlds`` humanoids on MuJoCo Warp (module doc). ``device``: a Warp device
    ("cuda:0", "cpu"; default: Warp's preferred one, a GPU where there is one).
    ``nconmax`` / ``njmax``: contacts and constraint rows allocated per world (default:
    MuJoCo Warp's, from the rest pose; a fallen humanoid needs more, see
    :data:`IMITATION_NCONMAX`)."""

    def __init__(
        self,
        num_worlds: int,
        skeleton: Skeleton | None = None,
        spec: HumanoidSpec = DEFAULT_SPEC,
        device: str | None = None,
        nconmax: int | None = None,
        njmax: int | None = None,
    ):
        if num_worlds < 1:
            raise ValueError("num_worlds must be at least 1")
        self.wp, self.mjw = _import_warp()
        self.num_worlds = num_worlds
        self.humanoid = Humanoid.build(skeleton, warp_spec(spec))
        self.device = self.wp.get_device(device)
        m = self.humanoid.model
        rest = mujoco.MjData(m)
        mujoco.mj_forward(m, rest)
        with self.wp.ScopedDevice(self.device):
            self.model = self.mjw.put_model(m)
            self.data = self.mjw.put_data(m, rest, nworld=num_worlds, nconmax=nconmax, njmax=njmax)
        # MuJoCo C stops at the iteration limit silently; overflows of contacts or constraints still warn
        self.model.opt.warn_overflow &= ~int(self.mjw.OverflowType.ITERATIONS)
        self._graph = None
        self._warm = False

    # ------------------------------------------------------------ state
    def reset(self, qpos: np.ndarray, qvel: np.ndarray) -> None:
        """Set every world's state: ``qpos`` [N, nq] and ``qvel`` [N, nv] (MuJoCo's order)."""
        n, m = self.num_worlds, self.humanoid.model
        qpos, qvel = np.asarray(qpos, np.float32), np.asarray(qvel, np.float32)
        if qpos.shape != (n, m.nq) or qvel.shape != (n, m.nv):
            raise ValueError(f"qpos must be [{n}, {m.nq}] and qvel [{n}, {m.nv}]; got {qpos.shape}, {qvel.shape}")
        with self.wp.ScopedDevice(self.device):
            self.data.qpos.assign(qpos)
            self.data.qvel.assign(qvel)
            self.mjw.forward(self.model, self.data)

    def state(self) -> tuple[np.ndarray, np.ndarray]:
        """(qpos [N, nq], qvel [N, nv]) as numpy arrays (a copy from the device)."""
        return self.data.qpos.numpy().copy(), self.data.qvel.numpy().copy()

    def torch_views(self, names: tuple[str, ...] = ("qpos", "qvel", "ctrl")) -> dict:
        """Fields of the data (default ``qpos``, ``qvel``, ``ctrl``) as torch tensors on the
        device sharing Warp's memory: [N, ...], a vector field with a last axis of its size
        (``xpos`` [N, nbody, 3], ``xquat`` [N, nbody, 4] w x y z, ``cvel`` [N, nbody, 6]
        angular then linear)."""
        return {k: self.wp.to_torch(getattr(self.data, k)) for k in names}

    def reset_worlds(self, mask) -> None:
        """Clear the worlds where ``mask`` [N] (a bool torch tensor on the device) is true to
        MuJoCo's defaults (``mj_resetData``: rest pose, zero velocities, warm starts and controls)."""
        with self.wp.ScopedDevice(self.device):
            self.mjw.reset_data(self.model, self.data, reset=self.wp.from_torch(mask))

    def forward(self) -> None:
        """Recompute every world's derived quantities from its ``qpos`` / ``qvel`` / ``ctrl``
        (after writing states through :meth:`torch_views`)."""
        with self.wp.ScopedDevice(self.device):
            self.mjw.forward(self.model, self.data)

    # ------------------------------------------------------------ stepping
    def _substeps(self) -> None:
        for _ in range(SUBSTEPS):
            self.mjw.step(self.model, self.data)
        # the readouts of the state reached (mj_step leaves those of the state it started from)
        self.mjw.kinematics(self.model, self.data)
        self.mjw.com_pos(self.model, self.data)
        self.mjw.com_vel(self.model, self.data)

    def control_step(self, ctrl: np.ndarray | None = None) -> None:
        """One control step: ``ctrl`` [N, 69] PD targets (rad; None: keep those set, e.g. through
        :meth:`torch_views`) held for ``SUBSTEPS`` physics steps."""
        with self.wp.ScopedDevice(self.device):
            if ctrl is not None:
                ctrl = np.asarray(ctrl, np.float32)
                if ctrl.shape != (self.num_worlds, self.humanoid.model.nu):
                    raise ValueError(f"ctrl must be [{self.num_worlds}, {self.humanoid.model.nu}], got {ctrl.shape}")
                self.data.ctrl.assign(ctrl)
            if not self.device.is_cuda or not self._warm:
                self._substeps()  # on a GPU the first one also loads the kernels, which a capture cannot
                self._warm = True
                return
            if self._graph is None:
                with self.wp.ScopedCapture() as capture:  # records the launches, runs none
                    self._substeps()
                self._graph = capture.graph
            self.wp.capture_launch(self._graph)

    def synchronize(self) -> None:
        """Wait for the device's queued work (before timing, or reading through torch)."""
        self.wp.synchronize_device(self.device)


def drift_from_mujoco_c(reference, starts: list[int], steps: int = 30, device: str | None = None) -> dict:
    """MuJoCo Warp against MuJoCo C with the same model (:func:`warp_spec`): worlds reset to
    frames ``starts`` of ``reference`` (a :class:`~.reference.ReferenceMotion` of the default
    body), ``steps`` control steps of the reference's next poses as PD targets on both. Returns
    the largest root position difference (``root_m``, m) and hinge angle difference
    (``hinge_rad``) over the steps, and the lowest root height MuJoCo C reached (``min_root_height``,
    m: above about 0.6 the humanoid stood, so the comparison was of a walk, not of a fall)."""
    worlds = WarpHumanoids(len(starts), device=device)
    m = worlds.humanoid.model
    qpos0 = np.stack([reference.qpos[f] for f in starts])
    qvel0 = np.stack([reference.qvel[f] for f in starts])
    worlds.reset(qpos0, qvel0)
    datas = []
    for k in range(len(starts)):
        d = mujoco.MjData(m)
        d.qpos[:], d.qvel[:] = qpos0[k], qvel0[k]
        mujoco.mj_forward(m, d)
        datas.append(d)
    root = hinge = 0.0
    lowest = np.inf
    for t in range(steps):
        ctrl = np.stack([reference.qpos[f + t + 1, 7:] for f in starts])
        worlds.control_step(ctrl)
        for k, d in enumerate(datas):
            d.ctrl[:] = ctrl[k]
            mujoco.mj_step(m, d, SUBSTEPS)
        qpos, _ = worlds.state()
        c = np.stack([d.qpos for d in datas])
        root = max(root, float(np.abs(qpos[:, :3] - c[:, :3]).max()))
        hinge = max(hinge, float(np.abs(qpos[:, 7:] - c[:, 7:]).max()))
        lowest = min(lowest, float(c[:, 2].min()))
    return {"root_m": root, "hinge_rad": hinge, "min_root_height": lowest}


__all__ = ["IMITATION_NCONMAX", "IMITATION_NJMAX", "WarpHumanoids", "drift_from_mujoco_c", "warp_spec"]
