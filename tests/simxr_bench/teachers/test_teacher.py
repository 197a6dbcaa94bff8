"""The default teacher (inverse dynamics + bounded residual force) in real MuJoCo."""

from __future__ import annotations

import copy
import math
from dataclasses import replace

import mujoco
import numpy as np
import pytest
from scipy.spatial.transform import Rotation

from simxr_bench.eval.imitation import ImitatorSpec, evaluate_imitator
from simxr_bench.rollout.imitator import rollout
from simxr_bench.sim.env import HumanoidEnv
from simxr_bench.sim.hinges import flip_rates, nearest_equivalent
from simxr_bench.teachers.base import Imitator
from simxr_bench.teachers.contact_wrench import clip_residual_norms, contact_forces
from simxr_bench.teachers.pd_inverse import PDInverse, pd_targets, step_maps
from simxr_bench.teachers.step_plan import (
    blend,
    nearest_hinges,
    root_rotation_error,
    step_acceleration,
)
from simxr_bench.teachers.tracking import ResidualLog, TrackingController, inverse_dynamics
from simxr_data.builtin.generator import generate_clip
from simxr_data.importers.bvh_retarget import import_bvh_clip

# Targets of the issue for the default teacher (residual bound 10 % of body weight).
GMPJPE_TARGET = 30.0  # mm
ACC_TARGET = 3.0  # mm / frame^2


@pytest.fixture(scope="module")
def env() -> HumanoidEnv:
    return HumanoidEnv()


@pytest.fixture(scope="module")
def teacher(env) -> TrackingController:
    return TrackingController(env.humanoid, residual_bound=0.1)


def test_is_an_imitator(teacher):
    assert isinstance(teacher, Imitator)
    with pytest.raises(ValueError):
        TrackingController(teacher.humanoid, residual_bound=-0.1)


def test_pd_targets_land_a_single_hinge():
    """The closed-form target puts a PD-driven unit inertia exactly where asked after 15 substeps."""
    I, kp, kv, dt = np.array([0.05]), np.array([300.0]), np.array([30.0 + 300 / 450]), 1 / 450
    q0, v0, bias = np.array([0.2]), np.array([-1.0]), np.array([3.0])
    target = pd_targets(q0, v0, np.array([0.35]), np.array([0.0]), bias, I, kp, kv, dt, 15)
    q, v = q0.copy(), v0.copy()
    for _ in range(15):  # implicit damping, semi-implicit position update (MuJoCo implicitfast)
        v = v + dt * (kp * (target - q) - kv * v - bias) / (I + dt * kv)
        q = q + dt * v
    assert q[0] == pytest.approx(0.35, abs=1e-9)
    An, SB = step_maps(I, kp, kv, dt, 15)
    assert An.shape == (1, 2, 2) and SB.shape == (1, 2)


def test_pd_inverse_keeps_the_numbers_of_pd_targets():
    rng = np.random.default_rng(4)
    kp, kv, I = rng.uniform(100, 800, 69), rng.uniform(10, 80, 69), rng.uniform(0.02, 2.0, 69)
    q0, v0, q1, v1, bias = (rng.normal(size=69) for _ in range(5))
    dt, w2 = 1 / 450, (0.5 / 30) ** 2
    pd = PDInverse(kp, kv, dt, 15, 0.5 / 30)
    for _ in range(3):  # the object's buffer is reused
        c = dt / (I + dt * kv)  # the plain formulas of the module doc
        M = np.zeros((69, 3, 3))
        M[:, 1, 0], M[:, 1, 1], M[:, 1, 2], M[:, 2, 2] = -c * kp, 1.0 - c * kv, c, 1.0
        M[:, 0, 0], M[:, 0, 1], M[:, 0, 2] = 1.0 + dt * M[:, 1, 0], dt * M[:, 1, 1], dt * c
        Mn = np.linalg.matrix_power(M, 15)
        eq = q1 - (Mn[:, 0, 0] * q0 + Mn[:, 0, 1] * v0)
        ev = v1 - (Mn[:, 1, 0] * q0 + Mn[:, 1, 1] * v0)
        u = (Mn[:, 0, 2] * eq + w2 * Mn[:, 1, 2] * ev) / (Mn[:, 0, 2] ** 2 + w2 * Mn[:, 1, 2] ** 2)
        np.testing.assert_array_equal(pd.targets(q0, v0, q1, v1, bias, I), (u + bias) / kp)
        np.testing.assert_array_equal(pd_targets(q0, v0, q1, v1, bias, I, kp, kv, dt, 15, 0.5 / 30), (u + bias) / kp)
        I = I * 1.1


def test_contact_forces_match_nonnegative_least_squares():
    """The dual Newton solution of the contact forces is the primal NNLS one, cold or warm-started."""
    from scipy.optimize import nnls

    rng = np.random.default_rng(3)
    for r in (4, 16, 64):
        A = rng.normal(size=(6, r))
        B = rng.normal(size=(6, 6))
        G = B @ B.T + 6 * np.eye(6)
        wrench = rng.normal(size=6) * 300
        reg = 0.03
        L = np.linalg.cholesky(np.linalg.inv(G))
        expected = nnls(np.vstack([L.T @ A, reg * np.eye(r)]), np.concatenate([L.T @ wrench, np.zeros(r)]))[0]
        f, u = contact_forces(A, wrench, G, reg)
        assert np.all(f >= 0) and np.allclose(f, expected, atol=1e-8 * (1 + expected.max()))
        f_warm, _ = contact_forces(A, wrench * 1.1, G, reg, u)
        f_cold, _ = contact_forces(A, wrench * 1.1, G, reg)
        assert np.allclose(f_warm, f_cold, atol=1e-8 * (1 + f_cold.max()))


def test_reusing_the_environments_contacts_changes_no_action(env):
    """A fresh state carries the environment's position stage (contacts, mass matrix);
    the teacher's actions from it equal those it computes itself, to the bit."""
    ref = env.reference_for(generate_clip("walk", seed=1, duration=4.0), "walk")
    reuse, own = TrackingController(env.humanoid), TrackingController(env.humanoid)
    state = env.reset(ref, 0)
    for t in range(60):
        assert state.positions() is not None
        stripped = copy.copy(state)  # copies and pickles drop the reference
        assert stripped.positions() is None
        a, b = reuse.act(state, ref.frame(t + 1)), own.act(stripped, ref.frame(t + 1))
        np.testing.assert_array_equal(a.pd_targets, b.pd_targets)
        np.testing.assert_array_equal(a.residual, b.residual)
        previous = state
        state = env.step(a.pd_targets, a.residual).state
        assert previous.positions() is None  # the environment stepped on


def test_fast_helpers_equal_the_plain_formulas_to_the_bit():
    """The teacher's helpers that were rewritten for speed (both hinge branches in one
    pass, the Pelvis's accelerations in floats, the residual's norms reused by the
    log) give the same numbers as the plain array formulas."""
    rng = np.random.default_rng(3)
    h, w = 1 / 30, 0.5
    for _ in range(200):
        near = rng.uniform(-7, 7, (23, 3))
        hinges = near + rng.normal(0, 2, (23, 3)) + 2 * np.pi * rng.integers(-2, 3, (23, 3))
        (q_fast, flip_fast), (q, flip) = nearest_hinges(hinges, near), nearest_equivalent(hinges, near)
        np.testing.assert_array_equal(q_fast, q)
        np.testing.assert_array_equal(flip_fast, flip)
        qpos, plan, qvel, plan_v = rng.normal(size=76), rng.normal(size=76), rng.normal(size=75), rng.normal(size=75)
        q1, flip = nearest_equivalent(plan[7:].reshape(23, 3), qpos[7:].reshape(23, 3))
        v1 = flip_rates(plan_v[6:].reshape(23, 3), flip).reshape(-1)
        for hinge_weight in (w, 0.7):
            a_pos = 2.0 * (q1.reshape(-1) - qpos[7:] - qvel[6:] * h) / (h * h)
            hinges = blend(a_pos, (v1 - qvel[6:]) / h, hinge_weight)
            a = step_acceleration(qpos, qvel, plan, plan_v, h, hinge_weight, 1.0, 0.7)
            np.testing.assert_array_equal(a[6:], hinges)
        expected = blend(2.0 * (plan[:3] - qpos[:3] - qvel[:3] * h) / (h * h), (plan_v[:3] - qvel[:3]) / h, 1.0)
        expected[:2] = blend(2.0 * (plan[:2] - qpos[:2] - qvel[:2] * h) / (h * h), (plan_v[:2] - qvel[:2]) / h, 0.7)
        np.testing.assert_array_equal(a[:3], expected)
        rotvec, w1 = root_rotation_error(qpos[3:7], plan[3:7], plan_v[3:6])
        np.testing.assert_array_equal(
            a[3:6], blend(2.0 * (rotvec - qvel[3:6] * h) / (h * h), (w1 - qvel[3:6]) / h, 1.0)
        )
        wanted = rng.normal(0, 100, 6)
        applied, norms = clip_residual_norms(wanted, 70.0, 60.0)
        fast, plain = ResidualLog(), ResidualLog()
        fast.add(wanted, applied, norms)
        plain.add(wanted, applied)
        assert fast == plain and fast.force_sum == math.sqrt(float(applied[:3] @ applied[:3]))


def test_staged_inverse_dynamics_is_mj_inverse(teacher):
    """The teacher's inverse dynamics runs only the stages mj_inverse reads on its
    contact-free model: the same forces and mass matrix, to the bit."""
    m = teacher._m_free
    fast, full = mujoco.MjData(m), mujoco.MjData(m)
    rng = np.random.default_rng(5)
    for _ in range(20):
        qpos = np.concatenate(
            [rng.normal(0, 1, 3), Rotation.random(random_state=rng).as_quat()[[3, 0, 1, 2]], rng.normal(0, 0.5, 69)]
        )
        qvel, qacc = rng.normal(0, 2, 75), rng.normal(0, 20, 75)
        for d in (fast, full):
            d.qpos[:], d.qvel[:], d.qacc[:] = qpos, qvel, qacc
        inverse_dynamics(m, fast)
        mujoco.mj_inverse(m, full)
        np.testing.assert_array_equal(fast.qfrc_inverse, full.qfrc_inverse)
        np.testing.assert_array_equal(fast.M, full.M)


def _plain_act(teacher, model, data, state, frame, dual):
    """The teacher's step written with the plain array formulas it was first written
    in (before the speed work): a reference for its actions to the bit."""
    from simxr_bench.teachers.contact_plan import _EDGE_TO_NORMAL, _EDGE_TO_TANGENT, PYRAMIDAL
    from simxr_bench.teachers.contact_wrench import spd_solve

    h, g, qpos, qvel = teacher.h, teacher.gains, state.qpos, state.qvel
    # 1. plan
    q1, flip = nearest_equivalent(frame.plan_qpos[7:].reshape(23, 3), qpos[7:].reshape(23, 3))
    v1 = flip_rates(frame.qvel[6:].reshape(23, 3), flip).reshape(-1)
    a = np.empty(75)
    a[6:] = blend(2.0 * (q1.reshape(-1) - qpos[7:] - qvel[6:] * h) / (h * h), (v1 - qvel[6:]) / h, g.velocity_weight)
    a[:3] = blend(
        2.0 * (frame.plan_qpos[:3] - qpos[:3] - qvel[:3] * h) / (h * h),
        (frame.qvel[:3] - qvel[:3]) / h,
        g.root_velocity_weight,
    )
    if g.root_xy_velocity_weight is not None:
        a[:2] = blend(
            2.0 * (frame.plan_qpos[:2] - qpos[:2] - qvel[:2] * h) / (h * h),
            (frame.qvel[:2] - qvel[:2]) / h,
            g.root_xy_velocity_weight,
        )
    rotvec, w1 = root_rotation_error(qpos[3:7], frame.plan_qpos[3:7], frame.qvel[3:6])
    a[3:6] = blend(2.0 * (rotvec - qvel[3:6] * h) / (h * h), (w1 - qvel[3:6]) / h, g.root_velocity_weight)
    # 2. ground contacts, planted feet
    nv, nefc = model.nv, data.nefc
    rows = np.flatnonzero(data.efc_type[:nefc] == PYRAMIDAL)
    geom = data.contact.geom
    cid = data.efc_id[rows]
    rows = rows[(geom[cid, 0] == 0) | (geom[cid, 1] == 0)]
    edges = data.efc_J[: nefc * nv].reshape(nefc, nv)[rows]
    cid = data.efc_id[rows[::4]]
    jac = (_EDGE_TO_NORMAL + _EDGE_TO_TANGENT / data.contact.friction[cid, 0][:, None, None]) @ edges.reshape(-1, 4, nv)
    jn = jac[:, 0, :]
    stance = data.contact.dist[cid] + (jn @ qvel) * h + 0.5 * (jn @ a) * h * h < g.stance_gap
    if stance.any():
        J = jac[stance].reshape(-1, nv)
        target = -(J @ qvel) / h
        Winv_Jt = J.T / (data.M[teacher._diag] * teacher._plant_scale)[:, None]
        G = J @ Winv_Jt
        G.flat[:: G.shape[0] + 1] += 1e-4
        a = a - Winv_Jt @ spd_solve(G, J @ a - target)
    # 3. inverse dynamics at the midpoint
    m, d = teacher._m_free, mujoco.MjData(teacher._m_free)
    d.qpos[:] = qpos
    mujoco.mj_integratePos(m, d.qpos, qvel + 0.25 * h * a, 0.5 * h)
    d.qvel[:], d.qacc[:] = qvel + 0.5 * h * a, a
    mujoco.mj_inverse(m, d)
    M = np.zeros((nv, nv))
    mujoco.mj_fullM(m, d, M)
    # 4. contacts, residual, motion
    diag, wrench = np.diag(M), d.qfrc_inverse[:6]
    Mr, winv = M[:6], 1.0 / (np.diag(M) * teacher._root_only)
    G = (Mr * winv) @ Mr.T
    A, c, u, contact = edges[:, :6].T, 1.0 / (g.contact_reg * g.contact_reg), None, np.zeros(nv)
    if edges.shape[0]:
        u = spd_solve(G, wrench) if dual is None else dual
        tol = 1e-10 * (1.0 + float(np.abs(wrench).max()))
        for _ in range(30):
            s_ = A.T @ u
            grad = G @ u - wrench + c * (A @ np.maximum(s_, 0.0))
            if float(np.abs(grad).max()) <= tol:
                break
            Aa = A[:, s_ > 0.0]
            u = u - spd_solve(G + c * (Aa @ Aa.T), grad)
        contact = edges.T @ (c * np.maximum(s_, 0.0))
    wanted = wrench - contact[:6]
    residual = wanted.copy()
    for part, bound in ((slice(0, 3), teacher.max_force), (slice(3, 6), teacher.max_torque)):
        norm = math.sqrt(float(residual[part] @ residual[part]))
        if norm > bound:
            residual[part] *= bound / norm
    dacc = -winv * (Mr.T @ spd_solve(G, wanted - residual))
    a = a + dacc
    tau = d.qfrc_inverse + M @ dacc - contact
    # 5. PD targets, M^15 by np.linalg.matrix_power
    hum, inertia, a_j, q0, v0 = teacher.humanoid, diag[6:], a[6:], qpos[7:], qvel[6:]
    dt, kp, kv = hum.spec.timestep, hum.kp, hum.kv
    cc = dt / (inertia + dt * kv)
    P = np.zeros((69, 3, 3))
    P[:, 1, 0], P[:, 1, 1], P[:, 1, 2], P[:, 2, 2] = -cc * kp, 1.0 - cc * kv, cc, 1.0
    P[:, 0, 0], P[:, 0, 1], P[:, 0, 2] = 1.0 + dt * P[:, 1, 0], dt * P[:, 1, 1], dt * cc
    Pn = np.linalg.matrix_power(P, 15)
    eq = q0 + v0 * h + 0.5 * a_j * h * h - (Pn[:, 0, 0] * q0 + Pn[:, 0, 1] * v0)
    ev = v0 + a_j * h - (Pn[:, 1, 0] * q0 + Pn[:, 1, 1] * v0)
    w2 = (g.velocity_weight * h) ** 2
    uu = (Pn[:, 0, 2] * eq + w2 * Pn[:, 1, 2] * ev) / (Pn[:, 0, 2] ** 2 + w2 * Pn[:, 1, 2] ** 2)
    return (uu + (tau[6:] - inertia * a_j)) / kp, residual, u


def test_actions_equal_the_plain_formulas_to_the_bit(env, cmu_dir):
    """Over a built-in walk and a CMU walk (feet on and off the floor, residual
    clipped and not), the teacher's actions are those of the plain formulas."""
    clips = [generate_clip("walk", seed=3, duration=3.0), import_bvh_clip(cmu_dir / "06_01.bvh")]
    for clip in clips:
        ref = env.reference_for(clip, "walk")
        teacher, dual = TrackingController(env.humanoid, residual_bound=0.1), None
        state = env.reset(ref, 0)
        for t in range(min(60, ref.num_frames - 1)):
            expected, residual, dual = _plain_act(teacher, env.model, env.data, state, ref.frame(t + 1), dual)
            action = teacher.act(state, ref.frame(t + 1))
            np.testing.assert_array_equal(action.pd_targets, expected)
            np.testing.assert_array_equal(action.residual, residual)
            state = env.step(action.pd_targets, action.residual).state


def test_stands_for_ten_seconds(env, teacher):
    still = generate_clip("walk", seed=0, duration=3.0).slice(0, 1)
    clip = replace(
        still,
        root_translation=np.repeat(still.root_translation, 301, 0),
        local_quats=np.repeat(still.local_quats, 301, 0),
    )
    _, res = rollout(env, teacher, env.reference_for(clip, "stand"))
    assert res.simulated == 301 and res.simxr_success and res.phc_success
    assert res.errors.g_mpjpe.max() < 20.0
    assert res.stats["residual_force"] <= 0.1 + 1e-9


def test_residual_force_respects_its_bound(env):
    clip = generate_clip("jog", seed=1, duration=2.0)
    ref = env.reference_for(clip, "jog")
    for bound in (0.0, 0.05):
        teacher = TrackingController(env.humanoid, residual_bound=bound)
        state = env.reset(ref, 0)
        for t in range(1, 25):
            act = teacher.act(state, ref.frame(t))
            if bound == 0.0:
                assert act.residual is None
            else:
                w = env.humanoid.weight
                assert np.linalg.norm(act.residual[:3]) <= bound * w + 1e-6
                assert np.linalg.norm(act.residual[3:]) <= bound * w + 1e-6
            state = env.step(act.pd_targets, act.residual).state


def test_tracks_a_cmu_walk(env, teacher, cmu_dir):
    ref = env.reference_for(import_bvh_clip(cmu_dir / "06_01.bvh"), "06_01 walk")
    _, res = rollout(env, teacher, ref)
    assert res.simxr_success and res.phc_success
    assert res.errors.g_mpjpe.mean() <= GMPJPE_TARGET
    # the plan's bodies are the clip smoothed: the clip's 30 fps jitter is not in them, so the
    # humanoid's accelerations are nearer the plan's than the clip's
    jitter = [np.abs(np.diff(x, 2, axis=0)).mean() for x in (ref.body_pos, ref.plan_body_pos)]
    assert jitter[1] < 0.8 * jitter[0] and np.abs(ref.plan_body_pos - ref.body_pos).mean() < 0.005
    assert res.errors_plan.acc.mean() < res.errors.acc.mean()


@pytest.mark.xfail(
    strict=True,
    reason="measured: 4.5 mm/frame^2 on this walk; the plan's low-pass alone costs 3.3 "
    "against the clip (see docs/simulation.md)",
)
def test_cmu_walk_acceleration_error(env, teacher, cmu_dir):
    ref = env.reference_for(import_bvh_clip(cmu_dir / "06_01.bvh"), "06_01 walk")
    _, res = rollout(env, teacher, ref)
    assert res.errors.acc.mean() <= ACC_TARGET


@pytest.mark.xfail(
    strict=True,
    reason="measured: 152 mm G-MPJPE on this run (it falls with the PGS solver; 90 mm with Newton), 41-207 mm on the others (see docs/simulation.md)",
)
def test_tracks_a_cmu_run(env, teacher, cmu_dir):
    ref = env.reference_for(import_bvh_clip(cmu_dir / "09_05.bvh"), "09_05 run")
    _, res = rollout(env, teacher, ref)
    assert res.simxr_success and res.errors.g_mpjpe.mean() <= GMPJPE_TARGET


def test_imitation_table(env, tmp_path):
    clips = [(f"walk{s}", generate_clip("walk", seed=s, duration=2.0)) for s in range(2)]
    table = evaluate_imitator(clips, ImitatorSpec("tracking", 0.1), workers=1, progress=False)
    row = table.rows[0]
    assert row.sequences == 2 and row.frames == 2 * 60
    assert 0.0 <= row.succ_simxr <= 1.0 and row.g_mpjpe > 0 and 0 < row.residual_force <= 0.1
    assert "G-MPJPE" in table.to_markdown() and len(table.episodes) == 2
    assert 0 < row.acc_plan and 0 < row.vel_plan  # against the smoothed reference
    # the same rows from two worker processes (simxr_data.pool.run_jobs)
    pooled = evaluate_imitator(clips, ImitatorSpec("tracking", 0.1), workers=2, progress=False)
    assert pooled.rows[0].g_mpjpe == row.g_mpjpe and pooled.rows[0].succ_simxr == row.succ_simxr


def test_gain_presets():
    """``track`` is the defaults; ``balance`` differs only in the Pelvis weights; names are checked."""
    from simxr_bench.eval.imitation import ImitatorSpec
    from simxr_bench.teachers.tracking import TrackingGains

    assert TrackingGains.preset("track") == TrackingGains()
    balance = TrackingGains.preset("balance")
    assert (balance.root_velocity_weight, balance.root_xy_velocity_weight) == (0.75, 2.0)
    assert balance.velocity_weight == TrackingGains().velocity_weight
    with pytest.raises(ValueError, match="unknown gains preset"):
        TrackingGains.preset("stiff")
    assert ImitatorSpec(gains=balance).describe().endswith("gains balance")
