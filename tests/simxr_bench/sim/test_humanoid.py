"""The generated MuJoCo humanoid: structure, gains, collisions, hinge conversions."""

from __future__ import annotations

from dataclasses import replace

import mujoco
import numpy as np
import pytest
from click.testing import CliRunner
from scipy.spatial.transform import Rotation

from simxr_bench.cli import main
from simxr_bench.sim.hinges import (
    continuous_hinges,
    hinges_to_rotmats,
    nearest_equivalent,
    other_branch,
    rotmats_to_hinges,
)
from simxr_bench.sim.humanoid import Humanoid, humanoid_for
from simxr_bench.sim.mjcf import excluded_pairs, humanoid_xml, tree_distance, write_humanoid
from simxr_bench.sim.spec import DEFAULT_SPEC, SUBSTEPS
from simxr_data.skeleton import JOINT_INDEX, JOINT_NAMES, Skeleton


@pytest.fixture(scope="module")
def hum() -> Humanoid:
    return humanoid_for()


def test_model_compiles_with_phc_structure(hum):
    m = hum.model
    assert (m.nbody, m.nq, m.nv, m.nu) == (25, 76, 75, 69)
    assert [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_BODY, i + 1) for i in range(24)] == list(JOINT_NAMES)
    assert m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert all(m.jnt_type[1:] == mujoco.mjtJoint.mjJNT_HINGE)
    assert abs(hum.mass - 70.0) < 0.5
    assert m.opt.timestep == pytest.approx(1 / 450) and SUBSTEPS * m.opt.timestep == pytest.approx(1 / 30)
    assert m.opt.integrator == mujoco.mjtIntegrator.mjINT_IMPLICITFAST


def test_geoms_by_body_kind(hum):
    m = hum.model
    kind = {JOINT_NAMES[m.geom_bodyid[g] - 1]: m.geom_type[g] for g in range(m.ngeom) if m.geom_bodyid[g] > 0}
    assert kind["Pelvis"] == kind["Head"] == mujoco.mjtGeom.mjGEOM_SPHERE
    for name in ("L_Ankle", "R_Ankle", "L_Toe", "R_Toe"):
        assert kind[name] == mujoco.mjtGeom.mjGEOM_BOX
    for name in ("L_Hip", "R_Knee", "Spine", "L_Shoulder", "R_Elbow"):
        assert kind[name] == mujoco.mjtGeom.mjGEOM_CAPSULE
    floor = m.geom("floor")
    assert floor.type == mujoco.mjtGeom.mjGEOM_PLANE and floor.friction[0] == pytest.approx(1.0)


def test_phc_gains_and_limits(hum):
    m = hum.model
    dt = m.opt.timestep

    def act(name):
        return m.actuator(name)

    for name, kp, kd, limit in [
        ("L_Hip_x", 800, 80, 500),
        ("R_Toe_y", 500, 50, 500),
        ("Chest_z", 1000, 100, 500),
        ("Neck_x", 500, 50, 250),
        ("L_Elbow_y", 500, 50, 150),
        ("R_Wrist_z", 300, 30, 150),
    ]:
        a = act(name)
        assert a.gainprm[0] == pytest.approx(kp)
        assert -a.biasprm[2] == pytest.approx(kd + kp * dt)  # stable PD: kd + kp dt, integrated implicitly
        assert a.forcerange[1] == pytest.approx(limit)
    assert np.all(m.dof_armature[6:] > 0)


def test_feet_soles_sit_at_ankle_height(hum):
    m = hum.model
    d = mujoco.MjData(m)
    mujoco.mj_forward(m, d)
    for name in ("L_Ankle", "R_Ankle", "L_Toe", "R_Toe"):
        g = m.geom(f"{name}_geom").id
        bottom = d.geom_xpos[g, 2] - m.geom_size[g, 2]
        assert abs(bottom) < 1e-6  # standing_pelvis_height puts the soles on z = 0


def test_self_collision_exclusions():
    pairs = set(excluded_pairs(2, left_right_limbs=True))
    assert ("L_Hip", "R_Hip") in pairs and ("Pelvis", "L_Knee") in pairs  # siblings, grandparent
    assert ("L_Knee", "R_Knee") in pairs and ("L_Hand", "R_Hand") in pairs  # crossed limbs
    assert ("Chest", "L_Elbow") not in pairs and ("Head", "L_Hand") not in pairs
    assert tree_distance(JOINT_INDEX["L_Hand"], JOINT_INDEX["R_Hand"]) == 10
    m_self = Humanoid.build(spec=DEFAULT_SPEC).model
    m_none = Humanoid.build(spec=replace(DEFAULT_SPEC, self_collision=False)).model
    assert m_self.nexclude > 0 and np.all(m_none.geom_contype[1:] == 2)


def test_write_and_cli(tmp_path):
    path = write_humanoid(tmp_path / "h.xml")
    assert mujoco.MjModel.from_xml_path(str(path)).nu == 69
    res = CliRunner().invoke(main, ["humanoid", "--out", str(tmp_path / "cli.xml")])
    assert res.exit_code == 0, res.output
    assert "24 bodies" in res.output and (tmp_path / "cli.xml").exists()


def test_other_skeleton_builds():
    off = Skeleton().offsets * 1.1
    m = Humanoid.build(Skeleton(off)).model
    assert m.nu == 69 and "simxr humanoid" in humanoid_xml(Skeleton(off))


def test_hinge_round_trip_and_branches():
    rng = np.random.default_rng(0)
    R = Rotation.random(23 * 50, random_state=1).as_matrix().reshape(50, 23, 3, 3)
    h = rotmats_to_hinges(R, DEFAULT_SPEC)
    assert np.allclose(hinges_to_rotmats(h, DEFAULT_SPEC), R, atol=1e-9)
    assert np.allclose(hinges_to_rotmats(other_branch(h), DEFAULT_SPEC), R, atol=1e-9)
    near = h + rng.normal(scale=0.1, size=h.shape) + 2 * np.pi
    eq, _ = nearest_equivalent(h, near)
    assert np.allclose(hinges_to_rotmats(eq, DEFAULT_SPEC), R, atol=1e-9)
    assert np.abs(eq - near).max() < 1.0


def test_continuous_hinges_have_no_jumps():
    t = np.linspace(0, 2 * np.pi, 200)
    # a knee-like rotation sweeping through 170 deg about y plus a slow twist
    rots = Rotation.from_euler("YZ", np.stack([np.radians(170) * np.sin(t / 2), 0.3 * np.sin(t)], -1)).as_matrix()
    R = np.repeat(rots[:, None], 23, axis=1)
    h = continuous_hinges(R, DEFAULT_SPEC)
    assert np.abs(np.diff(h, axis=0)).max() < 0.2
    assert np.allclose(hinges_to_rotmats(h, DEFAULT_SPEC), R, atol=1e-9)


# sha256 of the compiled models' MJB bytes under MuJoCo 4.2.0 (constraints.txt), as the MJCF string
# template this builder replaced gave them: the move to MjSpec kept the model to the bit
MODEL_FINGERPRINTS = {
    "default": "cdafe449742db5adc19d74507d53f9954d0fbc6c068af904fe0fda4e91234bcc",
    "1.1x skeleton, Newton, islands, no self-collision": "119c8ca4c2ea15dc59bf2910d8fb38cdf054866dcf49fab9eb362d4381d4d483",
}


def _mjb(model) -> bytes:
    buf = np.zeros(mujoco.mj_sizeModel(model), np.uint8)
    mujoco.mj_saveModel(model, None, buf)
    return buf.tobytes()


@pytest.mark.skipif(mujoco.__version__ != "4.2.0", reason="MJB bytes are MuJoCo-version specific")
def test_the_model_is_the_one_the_mjcf_template_gave():
    import hashlib

    from simxr_bench.sim.mjcf import humanoid_spec

    other = replace(DEFAULT_SPEC, solver="Newton", islands=True, self_collision=False)
    built = {
        "default": humanoid_spec().compile(),
        "1.1x skeleton, Newton, islands, no self-collision": humanoid_spec(
            Skeleton(Skeleton().offsets * 1.1), other
        ).compile(),
    }
    assert {k: hashlib.sha256(_mjb(m)).hexdigest() for k, m in built.items()} == MODEL_FINGERPRINTS


def test_the_mjcf_export_is_the_model_to_six_digits(tmp_path):
    model = Humanoid.build().model
    exported = mujoco.MjModel.from_xml_path(str(write_humanoid(tmp_path / "h.xml")))
    assert (exported.nbody, exported.njnt, exported.nu, exported.ngeom) == (
        model.nbody,
        model.njnt,
        model.nu,
        model.ngeom,
    )
    for field in ("body_mass", "body_pos", "geom_size", "actuator_gainprm", "actuator_biasprm", "dof_armature"):
        a, b = getattr(model, field), getattr(exported, field)
        assert np.allclose(a, b, rtol=1e-5, atol=1e-7), field
    assert exported.opt.timestep == pytest.approx(model.opt.timestep, rel=1e-5)
