"""Velocity IK: the task Jacobian against finite differences of the task map, and one IK tick realising the
commanded task velocity. Does not test the walking behaviour."""
import numpy as np
import pinocchio as pin

from controllers.lola_kinematics import LolaKinematics
from models import LOLA_ROBOT


def task_vector(kin, q):
    com, R_t, tcp = kin.task_state(q)
    return com, R_t, [(t.translation.copy(), t.rotation.copy()) for t in tcp]


def test_task_jacobian_against_finite_differences():
    kin = LolaKinematics(str(LOLA_ROBOT))
    rng = np.random.default_rng(0)
    q = kin.full_q(np.array([0, 0, -0.5, 1.0, -0.5, 0] * 2) + rng.uniform(-0.2, 0.2, 12), (0.1, -0.05, 0.95),
                   pin.Quaternion(pin.rpy.rpyToMatrix(0.05, -0.03, 0.1)).coeffs())
    kin.ik_step(q, np.zeros(3), np.zeros(3), np.zeros((2, 3)), np.zeros((2, 3)),
                np.repeat(np.eye(3)[None], 2, 0), np.zeros((2, 3)), 0.0, 0.0)
    J = kin._J.copy()
    eps = 1e-6
    com0, R0, feet0 = task_vector(kin, q)
    for i in range(18):
        dv = np.zeros(18)
        dv[i] = eps
        com1, R1, feet1 = task_vector(kin, pin.integrate(kin.model, q, dv))
        col = np.zeros(18)
        col[0:3] = (com1 - com0) / eps
        col[3:6] = pin.log3(R1 @ R0.T) / eps  # world-frame angular velocity
        for f in range(2):
            col[6 + 6 * f:9 + 6 * f] = (feet1[f][0] - feet0[f][0]) / eps
            col[9 + 6 * f:12 + 6 * f] = pin.log3(feet1[f][1] @ feet0[f][1].T) / eps
        np.testing.assert_allclose(J[:, i], col, atol=2e-5)


def test_ik_step_realises_commanded_velocity():
    kin = LolaKinematics(str(LOLA_ROBOT))
    q0 = kin.full_q(np.array([0, 0, -0.5, 1.0, -0.5, 0] * 2), (0, 0, 0.98))
    feet = np.array([[0, 0.09, 0.0], [0, -0.09, 0.0]])
    q = kin.solve_pose(q0, np.array([0.0, 0.0, 0.92]), feet, iters=60)
    com, _, tcp = task_vector(kin, q)
    np.testing.assert_allclose(com, [0, 0, 0.92], atol=1e-9)
    np.testing.assert_allclose(tcp[0][0], feet[0], atol=1e-9)
    v_com = np.array([0.1, -0.05, 0.02])
    v_feet = np.array([[0.3, 0.0, 0.2], [0.0, 0.0, 0.0]])
    w_feet = np.array([[0.0, 0.4, 0.0], [0.2, 0.0, 0.0]])
    dt = 1e-4
    R = np.repeat(np.eye(3)[None], 2, 0)
    q1, _ = kin.ik_step(q, com + v_com * dt, v_com, feet + v_feet * dt, v_feet,
                        np.stack([pin.exp3(w_feet[f] * dt) for f in range(2)]), w_feet, dt, 0.0)
    com1, R1, tcp1 = task_vector(kin, q1)
    np.testing.assert_allclose((com1 - com) / dt, v_com, atol=1e-3)
    for f in range(2):
        np.testing.assert_allclose((tcp1[f][0] - tcp[f][0]) / dt, v_feet[f], atol=1e-3)
        np.testing.assert_allclose(pin.log3(tcp1[f][1] @ tcp[f][1].T) / dt, w_feet[f], atol=1e-3)
    np.testing.assert_allclose(pin.log3(R1), 0.0, atol=1e-7)  # torso stays upright


def test_ik_views_follow_the_ik_buffer():
    """ik_step reads Jcom, the CoM, the torso rotation and the TCP placements through views taken once
    (LolaKinematics._bind_ik_views): after every IK tick they equal fresh look-ups in data_ik."""
    kin = LolaKinematics(str(LOLA_ROBOT))
    rng = np.random.default_rng(3)
    R, zero = np.repeat(np.eye(3)[None], 2, 0), np.zeros((2, 3))
    for _ in range(3):
        quat = pin.Quaternion(pin.rpy.rpyToMatrix(*rng.uniform(-0.1, 0.1, 3))).coeffs()
        joints = np.array([0, 0, -0.5, 1.0, -0.5, 0] * 2) + rng.uniform(-0.2, 0.2, 12)
        q = kin.full_q(joints, rng.uniform(-0.1, 0.1, 3), quat)
        kin.ik_step(q, np.zeros(3), np.zeros(3), zero, zero, R, zero, 0.001, 100.0)
        d = kin.data_ik
        assert np.array_equal(kin._ik_Jcom, d.Jcom) and np.array_equal(kin._ik_com, d.com[0])
        assert np.array_equal(kin._ik_R_torso, d.oMi[1].rotation)
        for f, i in enumerate(kin.tcp_ids):
            assert np.array_equal(kin._ik_tcp_R[f], d.oMf[i].rotation)
            assert np.array_equal(kin._ik_tcp_p[f], d.oMf[i].translation)


def test_measured_points_equal_a_fresh_forward_kinematics():
    """measured_points (the controller's tick, read through views of its buffer) gives the placements and the CoM
    that a fresh pinocchio Data computes at the same configuration (torso at the origin, upright)."""
    kin = LolaKinematics(str(LOLA_ROBOT))
    rng = np.random.default_rng(5)
    for _ in range(3):
        joints = np.array([0, 0, -0.5, 1.0, -0.5, 0] * 2) + rng.uniform(-0.2, 0.2, 12)
        tcp_p, ft, com_z = kin.measured_points(joints)
        d = kin.model.createData()
        q = kin.full_q(joints)
        com = pin.centerOfMass(kin.model, d, q, False)
        pin.updateFramePlacements(kin.model, d)
        assert com_z == com[2]
        for f in range(2):
            assert tcp_p[f] == d.oMf[kin.tcp_ids[f]].translation.tolist()
            assert ft[f] == (d.oMf[kin.ft_ids[f]].rotation.tolist(), d.oMf[kin.ft_ids[f]].translation.tolist())


def test_the_ft_wrench_about_the_tcp_in_torso_and_in_foot_axes():
    """LolaController._wrench_rows (7): the ground's wrench on each foot about its TCP, in torso axes (for the
    force control) and in the foot's own axes (for the CoP "in the foot plane"), from an FT reading, against the
    same wrench built with pinocchio's SE3 action: the ground wrench at the FT site (sign and the foot's weight
    below the sensor compensated) moved to the TCP, then rotated into the torso frame."""
    from controllers.lola import _FOOT_COM_Z, _FOOT_WEIGHT, LolaController

    rng = np.random.default_rng(3)
    for _ in range(5):
        R = pin.utils.rpyToMatrix(*rng.uniform(-0.4, 0.4, 3))  # FT site axes -> torso axes
        p_site = rng.normal(size=3) * 0.3
        p_tcp = p_site + R @ np.array([0.0, 0.0, -0.065])  # the TCP 6.5 cm below the site, same axes
        F, Tq = rng.normal(size=3) * 300, rng.normal(size=3) * 20  # the sensor's reading (ankle on foot)
        mg = R.T @ np.array([0.0, 0.0, -_FOOT_WEIGHT])  # the foot's weight below the sensor, site axes
        f_site = -F - mg
        tau_site = -Tq - np.cross([0.0, 0.0, _FOOT_COM_Z], mg)
        # pinocchio: the site placement in the TCP's frame (foot axes) acting on the site wrench
        at_tcp_foot = pin.SE3(np.eye(3), R.T @ (p_site - p_tcp)).act(pin.Force(f_site, tau_site))
        at_tcp_torso = pin.SE3(R, np.zeros(3)).act(at_tcp_foot)
        ft = [(R.tolist(), p_site.tolist())] * 2
        rows, foot_rows = LolaController._wrench_rows([F.tolist()] * 2, [Tq.tolist()] * 2, [p_tcp.tolist()] * 2, ft)
        for got, want in ((rows[0], at_tcp_torso), (foot_rows[0], at_tcp_foot)):
            np.testing.assert_allclose(got, [want.angular[0], want.angular[1], want.linear[2]], rtol=1e-10,
                                       atol=1e-9)


def test_the_foot_tilt_rate_handed_to_the_ik_is_the_angular_velocity_of_its_rotation():
    """controllers.lola.foot_omega against a central finite difference of foot_rotation: ω with
    [ω]x = Ṙ Rᵀ, for tilt coordinates sin γ (4) moving at a given rate, up to the tilt limit."""
    from controllers.lola import foot_omega, foot_rotation

    rng = np.random.default_rng(5)
    h = 1e-6
    for _ in range(20):
        s0, ds = rng.uniform(-0.25, 0.25, 2), rng.normal(size=2)
        Rp, Rm = foot_rotation(*(s0 + h * ds)), foot_rotation(*(s0 - h * ds))
        W = (Rp - Rm) / (2 * h) @ foot_rotation(*s0).T
        np.testing.assert_allclose(foot_omega(*s0, *ds), [W[2, 1], W[0, 2], W[1, 0]], rtol=1e-6, atol=1e-8)
