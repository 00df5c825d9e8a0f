"""WBOSC of Appendix A against independent references: pinocchio's own constrained forward dynamics
(pin.forwardDynamics with the contact Jacobian) and hand computations of W_int (6)-(9).

Checks: L* (38) is an orthogonal projector of rank 1 in dual support (0 in single support), its torques produce no
joint or base acceleration under the contact constraint; the task law (35)-(36) produces exactly the commanded
task accelerations; the internal-force torques (43) produce exactly the commanded internal force (42) while leaving
the task accelerations untouched; the reaction forces of (30) equal pinocchio's contact forces. Does not test the
gains or the stepping behaviour (tests/test_hume_scenarios.py).
"""
import numpy as np
import pinocchio as pin
import pytest

from controllers import hume_wbosc as wb
from controllers.hume_model import HumeModel
from models import MODELS_DIR


@pytest.fixture(scope="module")
def hm():
    return HumeModel(str(MODELS_DIR / "hume.xml"))


def stance_states(hm, n=4, seed=11):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        q0 = pin.neutral(hm.model)
        q0[7:] = [0, -0.45, 0.9, 0, -0.45, 0.9]
        feet = np.array([[rng.uniform(-0.1, 0.1), -0.1 + rng.uniform(-0.03, 0.03), 0.012],
                         [rng.uniform(-0.1, 0.1), 0.1 + rng.uniform(-0.03, 0.03), 0.012 + rng.uniform(0, 0.05)]])
        q = hm.solve_stance(feet, np.array([rng.uniform(-0.05, 0.05), rng.uniform(-0.05, 0.05), 0.93]), q0)
        # a random velocity consistent with both feet fixed
        hm.update(q, np.zeros(12))
        Js = np.vstack(hm.J_foot)
        v = rng.normal(size=12) * 0.5
        v = v - np.linalg.pinv(Js) @ (Js @ v)
        yield q, v


def constrained_qdd(hm, q, v, tau, feet):
    """pinocchio's constrained forward dynamics for point contacts at `feet` (independent reference)."""
    m, d = hm.model, hm.data
    hm.update(q, v)
    J = np.vstack([hm.J_foot[f] for f in feet])
    gamma = np.concatenate([hm.Jdqd_foot[f] for f in feet])
    tau_gen = np.zeros(12)
    tau_gen[6:] = tau
    qdd = pin.forwardDynamics(m, d, q, v, tau_gen, J, gamma).copy()
    lam = d.lambda_c.copy()
    hm.update(q, v)
    return qdd, lam


def test_w_int_hand_computation():
    p_R, p_L = np.array([0.3, -0.1, 0.2]), np.array([-0.3, -0.1, 0.2])  # feet on two wedges, x̂ = +x
    W = wb.w_int(p_R, p_L)
    np.testing.assert_allclose(W, [[0.5, 0, 0, -0.5, 0, 0]])
    # each foot pushes the terrain outward with 100 N, plus any common force: F_int = 100 N
    f_common = np.array([3.0, -7.0, 98.0])
    F_r = np.concatenate([np.array([100.0, 0, 0]) + f_common, np.array([-100.0, 0, 0]) + f_common])
    assert float(W[0] @ F_r) == pytest.approx(100.0)
    # feet along a diagonal: only the component along the foot-to-foot line counts
    p_R2 = np.array([0.0, -0.2, 0.0])
    W2 = wb.w_int(p_R2, np.array([0.2, 0.0, 0.0]))
    x_hat = np.array([-1.0, -1.0, 0.0]) / np.sqrt(2)
    f = np.array([10.0, 20.0, 30.0])
    assert float(W2[0] @ np.concatenate([f, -f])) == pytest.approx(float(x_hat @ f))


def test_l_star_projector_and_no_acceleration(hm):
    rng = np.random.default_rng(2)
    for q, v in stance_states(hm):
        hm.update(q, v)
        cd = wb.constrained_dynamics(hm, (0, 1))
        L = cd.L_star
        np.testing.assert_allclose(L @ L, L, atol=1e-10)
        np.testing.assert_allclose(L, L.T, atol=1e-12)
        assert np.linalg.matrix_rank(L, tol=1e-6) == 1  # one internal-force dimension (Fig. 3)
        tau0 = rng.normal(size=6) * 20
        tau_int = L.T @ (rng.normal(size=6) * 50)
        qdd0, lam0 = constrained_qdd(hm, q, v, tau0, (0, 1))
        qdd1, lam1 = constrained_qdd(hm, q, v, tau0 + tau_int, (0, 1))
        np.testing.assert_allclose(qdd1, qdd0, atol=1e-8)  # (37): no joint or base acceleration
        assert np.linalg.norm(lam1 - lam0) > 1.0  # but the contact forces change
        cs = wb.constrained_dynamics(hm, (0,))
        np.testing.assert_allclose(cs.L_star, 0, atol=1e-12)  # single support: no internal forces


def test_reaction_forces_match_pinocchio(hm):
    for q, v in stance_states(hm, n=2):
        tau = np.array([5.0, -20.0, 30.0, -4.0, -15.0, 25.0])
        _, lam = constrained_qdd(hm, q, v, tau, (0, 1))
        cd = wb.constrained_dynamics(hm, (0, 1))
        # pinocchio's λ acts on the robot; F_r of (28) acts on the environment
        np.testing.assert_allclose(wb.reaction_forces(cd, hm, tau), -lam, atol=1e-8)


@pytest.mark.parametrize("feet", [(0,), (0, 1)])
def test_task_law_gives_commanded_task_acceleration(hm, feet):
    rng = np.random.default_rng(4)
    for q, v in stance_states(hm, n=3):
        hm.update(q, v)
        cd = wb.constrained_dynamics(hm, feet)
        R = hm.R_body
        if feet == (0,):  # single support: CoM_z, pitch, roll, swing foot xyz (Sec. VI-A)
            J = np.vstack([hm.J_com[2:3], (R.T @ hm.J_ang)[:2][::-1], hm.J_foot[1]])
            Jd = np.concatenate([hm.Jdqd_com[2:3], (R.T @ hm.Jdqd_ang)[:2][::-1], hm.Jdqd_foot[1]])
        else:  # dual support: CoM_z, yaw, pitch, roll
            J = np.vstack([hm.J_com[2:3], hm.J_ang[::-1]])
            Jd = np.concatenate([hm.Jdqd_com[2:3], hm.Jdqd_ang[::-1]])
        terms = wb.task_terms(cd, hm, J, Jd)
        u = rng.normal(size=len(J))
        tau = terms.J_star.T @ wb.task_force(terms, u)
        qdd, _ = constrained_qdd(hm, q, v, tau, feet)
        np.testing.assert_allclose(J @ qdd + Jd, u, atol=1e-7)
        if len(feet) == 2:
            # the internal force (43) on top: F_int equals the command, task accelerations unchanged
            W = wb.w_int(hm.p_foot[0], hm.p_foot[1])
            it = wb.internal_force_terms(cd, hm, W, tau)
            tau_int = wb.internal_force_torque(it, 80.0)
            qdd2, lam2 = constrained_qdd(hm, q, v, tau + tau_int, feet)
            np.testing.assert_allclose(J @ qdd2 + Jd, u, atol=1e-7)
            assert float(W[0] @ -lam2) == pytest.approx(80.0, abs=1e-6)
