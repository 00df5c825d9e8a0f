"""Hume model: MuJoCo (scene) and pinocchio (bare robot file) describe the same rigid robot of Appendix A.

Checks total mass and height (Sec. III-A), mass matrix, gravity torques, foot positions and Jacobians on random
configurations, the LED/IMU sites and the contact switches. Does not test the SEA dynamics (tests/test_hume_sim.py)
or the controller.
"""
import mujoco
import numpy as np
import pinocchio as pin
import pytest

from controllers.hume_model import HumeModel
from controllers.hume_types import HUME_JOINTS
from models import MODELS_DIR

from _parity import assert_rigid_body_parity, base_T, load_models, to_pin

HUME_ROBOT = MODELS_DIR / "hume.xml"
HUME_SCENE = MODELS_DIR / "hume_scene.xml"
SITES = ("r_foot", "l_foot", "imu", "led0", "led6")


@pytest.fixture(scope="module")
def models():
    return load_models(HUME_SCENE, HUME_ROBOT)


def random_configs(m, n=8, seed=3):
    """Random base poses well above the floor and joint angles inside their limits (no constraint forces)."""
    rng = np.random.default_rng(seed)
    lo, hi = m.jnt_range[1:, 0], m.jnt_range[1:, 1]
    for _ in range(n):
        q = np.zeros(m.nq)
        q[:2] = rng.uniform(-1, 1, 2)
        q[2] = rng.uniform(3.0, 4.0)
        quat = rng.normal(size=4)
        q[3:7] = quat / np.linalg.norm(quat)
        q[7:] = rng.uniform(lo + 0.05, hi - 0.05)
        yield q


def test_mass_about_20_kg_and_joint_order(models):
    m, _, pm, _ = models
    assert float(m.body_mass.sum()) == pytest.approx(20.0, abs=0.5)  # Sec. III-A: 20 kg
    assert sum(i.mass for i in pm.inertias) == pytest.approx(float(m.body_mass.sum()), rel=1e-12)
    assert tuple(pm.names[2:]) == HUME_JOINTS
    assert tuple(m.joint(j).name for j in range(1, m.njnt)) == HUME_JOINTS
    assert [pm.idx_vs[pm.getJointId(n)] for n in HUME_JOINTS] == [m.jnt_dofadr[m.joint(n).id] for n in HUME_JOINTS]


def test_height_about_1_5_m_standing(models):
    m, d, pm, _ = models
    hm = HumeModel(str(HUME_ROBOT))
    q0 = pin.neutral(pm)
    q0[7:] = [0, -0.45, 0.9, 0, -0.45, 0.9]
    q = hm.solve_stance(np.array([[0, -0.09, 0.012], [0, 0.09, 0.012]]), np.array([0, 0, 0.95]), q0)
    d.qpos[:3] = q[:3]
    d.qpos[3:7] = [q[6], q[3], q[4], q[5]]
    d.qpos[7:] = q[7:]
    mujoco.mj_forward(m, d)
    top = max(d.geom_xpos[g][2] + m.geom_size[g][2] for g in range(m.ngeom) if m.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX)
    assert top == pytest.approx(1.5, abs=0.06)
    np.testing.assert_allclose(d.subtree_com[1], [0, 0, 0.95], atol=1e-6)


def test_mass_matrix_gravity_and_frames(models):
    assert_rigid_body_parity(models, random_configs(models[0]), SITES)


def test_bias_forces_with_velocity(models):
    """b + g with a random velocity: MuJoCo qfrc_bias vs pinocchio nle, through the base-velocity map."""
    m, d, pm, pd = models
    rng = np.random.default_rng(5)
    for q in random_configs(m, n=4):
        vp = rng.normal(size=m.nv)
        T = base_T(q)
        d.qpos[:] = q
        d.qvel[:] = T @ vp
        # MuJoCo's world-frame base velocity has a different time derivative: compare through the
        # dynamics instead (accelerations under zero torque) on the coordinates both share: the joints and
        # the body-frame angular velocity.
        mujoco.mj_forward(m, d)
        assert d.ncon == 0 and d.nefc == 0
        qp = to_pin(q)
        a_mj = d.qacc.copy()
        # joint damping is the only passive force in MuJoCo; remove it from pinocchio's side by adding it
        tau_damp = np.zeros(m.nv)
        tau_damp[6:] = -m.dof_damping[6:] * vp[6:]
        a_pin = pin.aba(pm, pd, qp, vp, tau_damp)
        np.testing.assert_allclose(a_mj[6:], a_pin[6:], atol=1e-8)
        np.testing.assert_allclose(a_mj[3:6], a_pin[3:6], atol=1e-8)


def test_humemodel_terms_match_pinocchio_definitions(models):
    _, _, pm, pd = models
    hm = HumeModel(str(HUME_ROBOT))
    rng = np.random.default_rng(7)
    for q_mj in random_configs(mujoco.MjModel.from_xml_path(str(HUME_SCENE)), n=3):
        q = to_pin(q_mj)
        v = rng.normal(size=12)
        hm.update(q, v)
        np.testing.assert_allclose(hm.Ainv @ hm.A, np.eye(12), atol=1e-9)
        np.testing.assert_allclose(hm.nle, pin.rnea(pm, pd, q, v, np.zeros(12)), atol=1e-9)
        # J̇ q̇ of the foot against a finite difference of the foot velocity along the motion
        h = 1e-6
        for i in range(2):
            vel = lambda qq: HumeModel_foot_vel(hm, qq, v, i)
            dv = (vel(pin.integrate(pm, q, v * h)) - vel(pin.integrate(pm, q, -v * h))) / (2 * h)
            np.testing.assert_allclose(hm.Jdqd_foot[i], dv, atol=1e-5)
        hm.update(q, v)
        dvc = (HumeModel_com_vel(hm, pin.integrate(pm, q, v * h), v) - HumeModel_com_vel(hm, pin.integrate(pm, q, -v * h), v)) / (2 * h)
        np.testing.assert_allclose(hm.Jdqd_com, dvc, atol=1e-5)


def HumeModel_foot_vel(hm, q, v, i):
    pin.computeJointJacobians(hm.model, hm.data, q)
    pin.updateFramePlacements(hm.model, hm.data)
    return pin.getFrameJacobian(hm.model, hm.data, hm.foot_frames[i], pin.LOCAL_WORLD_ALIGNED)[:3] @ v


def HumeModel_com_vel(hm, q, v):
    return pin.jacobianCenterOfMass(hm.model, hm.data, q) @ v


def test_feet_and_switches(models):
    m, _, _, _ = models
    for f in ("r", "l"):
        g = m.geom(f"{f}_foot")
        assert g.type == mujoco.mjtGeom.mjGEOM_SPHERE and g.size[0] < 0.02  # a point foot
        assert m.sensor(f"{f}_foot_touch").type == mujoco.mjtSensor.mjSENS_TOUCH
    assert m.nu == 6 and all(m.actuator(j).trntype == mujoco.mjtTrn.mjTRN_JOINT for j in HUME_JOINTS)
    assert all(m.site(f"led{i}").id >= 0 for i in range(7))


def test_configuration_from_rotation_matches_pinocchio():
    """full_configuration's rotation -> quaternion (Shepperd) against pinocchio's quaternion, all branches."""
    from scipy.spatial.transform import Rotation

    from controllers.hume_model import full_configuration

    for i in range(200):
        R = Rotation.random(random_state=i).as_matrix()
        q = full_configuration(np.zeros(3), R, np.zeros(6))
        x, y, z, w = q[3:7]
        np.testing.assert_allclose(pin.Quaternion(w, x, y, z).toRotationMatrix(), R, atol=1e-12)
    for R in (np.diag([1.0, -1.0, -1.0]), np.diag([-1.0, 1.0, -1.0]), np.diag([-1.0, -1.0, 1.0])):
        x, y, z, w = full_configuration(np.zeros(3), R, np.zeros(6))[3:7]
        np.testing.assert_allclose(pin.Quaternion(w, x, y, z).toRotationMatrix(), R, atol=1e-12)
