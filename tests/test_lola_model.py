"""LOLA model: MuJoCo (scene) and pinocchio (bare robot file) describe the same robot; the ground is sized to
the paper's stiffness. Does not test the controller."""
import mujoco
import numpy as np
import pinocchio as pin
import pytest

from app.calibration import measure_foot_stiffness
from controllers.hybrid_control import PARAMS as HYBRID_PARAMS
from models import LOLA_ROBOT, LOLA_SCENE

SITES = ("l_tcp", "r_tcp", "l_ft", "r_ft")


@pytest.fixture(scope="module")
def models():
    m = mujoco.MjModel.from_xml_path(str(LOLA_SCENE))
    pm = pin.buildModelFromMJCF(str(LOLA_ROBOT))
    return m, mujoco.MjData(m), pm, pm.createData()


def random_configs(m, n=6, seed=1):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q = np.zeros(m.nq)
        q[:3] = rng.uniform(-1, 1, 3)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(-0.6, 0.6, m.nq - 7)
        yield q


def to_pin(q_mj):
    w, x, y, z = q_mj[3:7]
    return np.concatenate([q_mj[:3], [x, y, z, w], q_mj[7:]])


def base_T(q_mj):
    """v_mj = T v_pin: MuJoCo's base linear velocity is world-frame, pinocchio's body-frame (STACK.md)."""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q_mj[3:7])
    T = np.eye(len(q_mj) - 1)
    T[:3, :3] = R.reshape(3, 3)
    return T


def test_total_mass(models):
    m, _, pm, _ = models
    mj = float(m.body_mass.sum())
    assert mj == pytest.approx(60.0, abs=3.0)  # paper: about 60 kg
    assert sum(i.mass for i in pm.inertias) == pytest.approx(mj, rel=1e-12)


def test_height_about_1_8_m(models):
    m, d, _, _ = models
    mujoco.mj_forward(m, d)
    top = max(d.geom_xpos[g][2] + (m.geom_size[g][0] if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_SPHERE else 0)
              for g in range(m.ngeom))
    assert top == pytest.approx(1.8, abs=0.08)


def test_mass_matrix_gravity_and_frames(models):
    m, d, pm, pd = models
    for q in random_configs(m):
        d.qpos[:] = q
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        M_mj = np.zeros((m.nv, m.nv))
        mujoco.mj_fullM(m, M_mj, d.qM) if hasattr(d, "qM") else _full_m(m, d, M_mj)
        qp = to_pin(q)
        M_pin = pin.crba(pm, pd, qp)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        T = base_T(q)
        Ti = np.linalg.inv(T)
        np.testing.assert_allclose(M_mj, Ti.T @ M_pin @ Ti, atol=1e-9)
        g_pin = pin.computeGeneralizedGravity(pm, pd, qp)
        np.testing.assert_allclose(d.qfrc_bias, Ti.T @ g_pin, atol=1e-9)
        pin.computeJointJacobians(pm, pd, qp)
        pin.updateFramePlacements(pm, pd)
        for s in SITES:
            fid = pm.getFrameId(s)
            np.testing.assert_allclose(d.site(s).xpos, pd.oMf[fid].translation, atol=1e-12)
            np.testing.assert_allclose(d.site(s).xmat.reshape(3, 3), pd.oMf[fid].rotation, atol=1e-12)
            jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
            mujoco.mj_jacSite(m, d, jp, jr, m.site(s).id)
            J = pin.getFrameJacobian(pm, pd, fid, pin.LOCAL_WORLD_ALIGNED)
            np.testing.assert_allclose(jp, J[:3] @ Ti, atol=1e-9)
            np.testing.assert_allclose(jr, J[3:] @ Ti, atol=1e-9)


def _full_m(m, d, out):
    e = np.zeros(m.nv)
    col = np.zeros(m.nv)
    for i in range(m.nv):
        e[:] = 0
        e[i] = 1
        mujoco.mj_mulM(m, d, col, e)
        out[:, i] = col


def test_foot_has_four_pads_with_touch_sensors(models):
    m, _, _, _ = models
    for f in "lr":
        for i in range(4):
            assert m.geom(f"{f}_pad{i}").contype == 1
            assert m.sensor(f"{f}_pad{i}").type == mujoco.mjtSensor.mjSENS_TOUCH
        assert m.sensor(f"{f}_ft_force").type == mujoco.mjtSensor.mjSENS_FORCE


def test_ground_stiffness_matches_paper_and_cz_default():
    """Paper: total nominal ground stiffness 652,000 N/m, i.e. 326 kN/m per foot; c_z default = measured."""
    r = measure_foot_stiffness()
    assert r["k_foot_n_per_m"] == pytest.approx(326e3, rel=0.1)
    cz_default = next(p.default for p in HYBRID_PARAMS if p.name == "hybrid.c_z")
    assert cz_default == pytest.approx(r["c_z"], rel=0.05)
