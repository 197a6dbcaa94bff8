"""The default teacher: inverse-dynamics tracking with a bounded residual force.

No training. Each control step (h = 1/30 s) from the simulated state towards
the next frame of the reference's plan (:mod:`simxr_bench.sim.tracking_plan`):

1. **Plan** (:mod:`.step_plan`): a constant acceleration for all 75 dofs that
   heads for the next frame's pose and velocity.
2. **Planted feet** (:mod:`.contact_plan`): the ground contacts of the current
   state that the plan keeps on the floor are held still; the plan is moved
   (mostly in the legs' hinges) to respect that.
3. **Inverse dynamics** at the step's predicted midpoint (``mj_inverse`` on a
   contact-free copy of the model) gives the generalized forces the plan
   needs, the free joint's root wrench W included.
4. **Contacts, residual, motion** (:mod:`.contact_wrench`; residual force
   control as UHC uses it): the ground contacts supply what they can of W;
   what remains is applied as a residual force on the Pelvis, bounded by
   ``residual_bound`` x body weight (force) and ``residual_bound`` x body
   weight x 1 m (torque); what the bound leaves over changes the plan's Pelvis
   acceleration, so the torques stay consistent with what can happen. The
   residual's use is logged (:meth:`TrackingController.stats`).
5. **PD targets** (:mod:`.pd_inverse`): each hinge's target is the one that,
   through its actuator (force kp (q* - q) - kv v) and MuJoCo's integrator,
   best ends the step where the plan does; the stiff actuators then act as
   feedback around the plan over the 15 substeps.
"""

from __future__ import annotations

import copy
import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..sim.humanoid import HINGE_DOF, HINGE_QPOS, Humanoid, humanoid_for
from ..sim.reference import TargetFrame
from ..sim.spec import SUBSTEPS
from ..sim.state import SimState
from .base import Action, Imitator
from .contact_plan import ground_contacts, keep_feet_planted, stance_mask
from .contact_wrench import ResidualNorms, split_root_wrench
from .pd_inverse import PDInverse
from .step_plan import step_acceleration

TORQUE_ARM = 1.0  # m: the residual torque bound is residual_bound x weight x this arm


@dataclass(frozen=True)
class TrackingGains:
    """Tuning of the controller (chosen on the CMU clips, docs/simulation.md)."""

    velocity_weight: float = 0.5  # hinges: w of step_plan (0.5 = deadbeat)
    root_velocity_weight: float = 1.0  # Pelvis: w of step_plan
    root_xy_velocity_weight: float | None = None  # Pelvis horizontal position apart (None: as above)
    plant_feet: bool = True  # step 2 on or off
    plant_root_weight: float = 100.0  # Pelvis weight (x its mass) in step 2: the legs give way
    stance_gap: float = 0.01  # m, step 2's stance test
    contact_reg: float = 0.03  # contact_wrench: spreads forces over equivalent contacts

    @classmethod
    def preset(cls, name: str) -> TrackingGains:
        """``"track"`` (the defaults: the Pelvis held to the plan's place) or ``"balance"``
        (stiffer height and orientation, a soft horizontal position that follows the plan's
        velocity more than its place): on the CMU clips at bound 0.1, balance falls less and
        drifts more (Succ 81.8 against 66.7 %, G-MPJPE 40.2 against 35.8 mm, acc 7.57 against
        7.42; docs/simulation.md)."""
        if name not in GAIN_PRESETS:
            raise ValueError(f"unknown gains preset {name!r}; choose one of {sorted(GAIN_PRESETS)}")
        return cls(**GAIN_PRESETS[name])


GAIN_PRESETS: dict[str, dict] = {
    "track": {},
    "balance": {"root_velocity_weight": 0.75, "root_xy_velocity_weight": 2.0},
}


@dataclass
class ResidualLog:
    """Residual force use over an episode (N, N m; fractions of body weight)."""

    steps: int = 0
    force_sum: float = 0.0  # applied |F| summed
    torque_sum: float = 0.0  # applied |tau| summed
    wanted_force_sum: float = 0.0  # unbounded |F| summed
    saturated_steps: int = 0  # steps where the bound clipped the residual

    def add(self, wanted: np.ndarray, applied: np.ndarray, norms: ResidualNorms | None = None) -> None:
        """One step's residual; ``norms`` (of these two, from ``clip_residual_norms``)
        saves computing them again."""
        if norms is None:
            f, tau, w = applied[:3], applied[3:], wanted[:3]
            norms = ResidualNorms(math.sqrt(float(w @ w)), math.sqrt(float(f @ f)), math.sqrt(float(tau @ tau)), True)
        self.steps += 1
        self.force_sum += norms.force
        self.torque_sum += norms.torque
        self.wanted_force_sum += norms.wanted_force
        # unclipped, applied == wanted exactly
        self.saturated_steps += int(norms.clipped and float(np.abs(wanted - applied).max()) > 1e-9)


_DENSE = int(mujoco.mjtJacobian.mjJAC_DENSE)
_VELOCITY_STAGE = int(mujoco.mjtStage.mjSTAGE_VEL)
_CONSTRAINTS_OFF = int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
_INVDISCRETE = int(mujoco.mjtEnableBit.mjENBL_INVDISCRETE)


def _plain_inverse(model: mujoco.MjModel) -> bool:
    """Whether :func:`inverse_dynamics` may run only the stages it lists (no
    constraints, tendons, sensors, flexes, gravity compensation; the last would
    read the skipped transmission)."""
    return bool(
        model.opt.disableflags & _CONSTRAINTS_OFF
        and not model.opt.enableflags & _INVDISCRETE
        and model.ntendon == 0
        and model.nsensor == 0
        and model.nflex == 0
        and not model.body_gravcomp.any()
        and not model.jnt_actgravcomp.any()
    )


def inverse_dynamics(model: mujoco.MjModel, data: mujoco.MjData, staged: bool | None = None) -> None:
    """``mj_inverse`` (``qfrc_inverse`` [nv] of ``qpos``, ``qvel``, ``qacc``, and the
    mass matrix ``M``) for a model without constraints, tendons and sensors: only the
    stages it reads are run (kinematics, mass matrix, velocities, passive forces),
    not the rest of ``mj_fwdPosition`` / ``mj_fwdVelocity`` (mass-matrix factor,
    transmission, bias forces). The same numbers, ~3 us less; other models get
    ``mj_inverse`` itself. ``staged``: whether the model allows it, if known."""
    if not (_plain_inverse(model) if staged is None else staged):
        mujoco.mj_inverse(model, data)
        return
    mujoco.mj_kinematics(model, data)
    mujoco.mj_comPos(model, data)
    mujoco.mj_makeM(model, data)
    mujoco.mj_comVel(model, data)
    mujoco.mj_passive(model, data)
    mujoco.mj_inverseSkip(model, data, _VELOCITY_STAGE, 1)


class TrackingController(Imitator):
    """Inverse dynamics + residual force control (module doc). ``residual_bound``
    is a fraction of body weight; 0 disables the residual force."""

    name = "tracking"

    def __init__(
        self, humanoid: Humanoid | None = None, residual_bound: float = 0.1, gains: TrackingGains = TrackingGains()
    ):
        if residual_bound < 0:
            raise ValueError(f"residual_bound must be >= 0, got {residual_bound}")
        self.humanoid = humanoid or humanoid_for()
        self.residual_bound = float(residual_bound)
        self.gains = gains
        self.h = self.humanoid.control_dt
        # contacts of the current state: full model, dense constraint Jacobian
        self._m_contact = copy.deepcopy(self.humanoid.model)
        self._m_contact.opt.jacobian = mujoco.mjtJacobian.mjJAC_DENSE
        # only efc_J is read: Newton makes mj_fwdPosition skip the dual (PGS) projection
        self._m_contact.opt.solver = mujoco.mjtSolver.mjSOL_NEWTON
        self._d_contact = mujoco.MjData(self._m_contact)
        # inverse dynamics of the plan: no constraints (contacts are handled apart)
        self._m_free = copy.deepcopy(self.humanoid.model)
        self._m_free.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONSTRAINT)
        self._d_free = mujoco.MjData(self._m_free)
        self._staged_inverse = _plain_inverse(self._m_free)
        nv = self._m_free.nv
        self._M = np.zeros((nv, nv))
        self._M_diag = self._M.diagonal()  # a view: follows each mj_fullM into _M
        self._diag = self._m_free.M_rowadr + self._m_free.M_rownnz - 1  # diagonal of M in MjData.M
        self._plant_scale = np.ones(nv)
        self._plant_scale[:6] = gains.plant_root_weight
        self._root_only = np.full(nv, 1e6)  # step 4 changes (almost) only the Pelvis
        self._root_only[:6] = 1.0
        weight = self.humanoid.weight
        self.max_force = self.residual_bound * weight
        self.max_torque = self.residual_bound * weight * TORQUE_ARM
        self.log = ResidualLog()
        self._dual: np.ndarray | None = None  # warm start of the contact forces (contact_wrench)
        hum = self.humanoid
        self._pd = PDInverse(hum.kp, hum.kv, hum.spec.timestep, SUBSTEPS, gains.velocity_weight * self.h)

    def reset(self) -> None:
        self.log = ResidualLog()
        self._dual = None

    def stats(self) -> dict[str, float]:
        """Mean residual force and torque as fractions of body weight (x 1 m for the
        torque), the mean force the plan wanted, and the fraction of steps clipped."""
        n = max(self.log.steps, 1)
        w = self.humanoid.weight
        return {
            "residual_force": self.log.force_sum / n / w,
            "residual_torque": self.log.torque_sum / n / w,
            "residual_wanted": self.log.wanted_force_sum / n / w,
            "residual_saturated": self.log.saturated_steps / n,
        }

    def act(self, state: SimState, reference_next: TargetFrame) -> Action:
        h, g = self.h, self.gains
        # 1. plan
        a = step_acceleration(
            state.qpos,
            state.qvel,
            reference_next.plan_qpos,
            reference_next.qvel,
            h,
            g.velocity_weight,
            g.root_velocity_weight,
            g.root_xy_velocity_weight,
        )
        # 2. ground contacts of the current state; stance feet stay planted
        mc, dc = self._position_stage(state)
        contacts = ground_contacts(mc, dc)
        if g.plant_feet and contacts.dist.size:
            stance = stance_mask(contacts, state.qvel, a, h, g.stance_gap)
            weights = dc.M[self._diag] * self._plant_scale
            a = keep_feet_planted(a, state.qvel, contacts.jac[stance], weights, h)
        # 3. inverse dynamics without contacts at the step's predicted midpoint
        m, d = self._m_free, self._d_free
        d.qpos[:] = state.qpos
        mujoco.mj_integratePos(m, d.qpos, state.qvel + 0.25 * h * a, 0.5 * h)
        d.qvel[:] = state.qvel + 0.5 * h * a
        d.qacc[:] = a
        inverse_dynamics(m, d, self._staged_inverse)
        mujoco.mj_fullM(m, d, self._M)
        # 4. contacts, then the bounded residual, then the Pelvis's motion supply the root wrench
        diag = self._M_diag
        split = split_root_wrench(
            contacts.edges,
            d.qfrc_inverse[:6],
            self._M,
            diag * self._root_only,
            self.max_force,
            self.max_torque,
            g.contact_reg,
            self._dual,
        )
        self._dual = split.dual
        self.log.add(split.wanted, split.residual, split.norms)
        a = a + split.dacc
        tau = d.qfrc_inverse + self._M @ split.dacc - split.contact
        # 5. hinge torques -> PD targets that best end the step where the plan does
        inertia, a_j = diag[HINGE_DOF], a[HINGE_DOF]
        q0, v0 = state.qpos[HINGE_QPOS], state.qvel[HINGE_DOF]
        dv = a_j * h  # 0.5 dv h = 0.5 a h^2 exactly (halving is exact)
        targets = self._pd.targets(q0, v0, q0 + v0 * h + 0.5 * dv * h, v0 + dv, tau[HINGE_DOF] - inertia * a_j, inertia)
        return Action(targets, split.residual if self.residual_bound > 0 else None)

    def _position_stage(self, state: SimState) -> tuple[mujoco.MjModel, mujoco.MjData]:
        """Model and data holding the position stage (contacts, dense constraint
        Jacobian, mass matrix) at ``state.qpos``: the environment's own while the state
        is fresh and its model fits (same arithmetic), else computed on a copy."""
        source = state.positions()
        if source is not None and source[0].opt.jacobian == _DENSE and source[0].nv == self._m_contact.nv:
            return source
        mc, dc = self._m_contact, self._d_contact
        dc.qpos[:] = state.qpos
        mujoco.mj_fwdPosition(mc, dc)
        return mc, dc
