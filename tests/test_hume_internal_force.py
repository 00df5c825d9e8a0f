"""Internal-force feedback (4)-(5) and the contact transition (1)-(2) against independent references: pinocchio's
constrained forward dynamics gives the contact forces that f_dual->single and F_int,act must reproduce, and the
transition weight and feedback command are checked by hand. Does not test the closed loop (test_hume_scenarios.py)."""
import numpy as np
import pinocchio as pin
import pytest

from controllers import hume_internal_force as hif
from controllers import hume_wbosc as wb
from controllers.hume_model import HumeModel
from models import MODELS_DIR


@pytest.fixture(scope="module")
def hm():
    return HumeModel(str(MODELS_DIR / "hume.xml"))


def stance(hm):
    q0 = np.concatenate([[0, 0, 0.93, 0, 0, 0, 1], [0, -0.45, 0.9, 0, -0.45, 0.9]])
    q = hm.solve_stance(np.array([[0.2, -0.02, 0.1], [-0.2, 0.02, 0.1]]), np.array([0.0, 0.0, 1.0]), q0)
    hm.update(q, np.zeros(12))
    return q


def pin_contact_forces(hm, q, tau):
    tg = np.zeros(12)
    tg[6:] = tau
    J = np.vstack(hm.J_foot)
    pin.forwardDynamics(hm.model, hm.data, q, np.zeros(12), tg, J, np.concatenate(hm.Jdqd_foot))
    f = -hm.data.lambda_c.copy()  # on the environment
    hm.update(q, np.zeros(12))
    return f


def test_dual_to_single_force_is_the_dual_contact_force_of_that_foot(hm):
    q = stance(hm)
    tau = np.array([3.0, -20.0, -30.0, -2.0, 15.0, -25.0])
    f = pin_contact_forces(hm, q, tau)
    cd = wb.constrained_dynamics(hm, (0, 1))
    np.testing.assert_allclose(hif.dual_to_single_force(cd, hm, tau, 0), f[:3], atol=1e-8)
    np.testing.assert_allclose(hif.dual_to_single_force(cd, hm, tau, 1), f[3:], atol=1e-8)


def test_measured_internal_force_from_spring_torques(hm):
    q = stance(hm)
    tau = np.array([3.0, -20.0, -30.0, -2.0, 15.0, -25.0])
    f = pin_contact_forces(hm, q, tau)
    cd = wb.constrained_dynamics(hm, (0, 1))
    W = wb.w_int(hm.p_foot[0], hm.p_foot[1])
    x_hat = (hm.p_foot[0] - hm.p_foot[1]) / np.linalg.norm(hm.p_foot[0] - hm.p_foot[1])
    assert hif.measured_internal_force(cd, hm, W, tau) == pytest.approx(0.5 * x_hat @ (f[:3] - f[3:]), abs=1e-8)


def test_feedback_command_and_closed_form_gain():
    assert hif.internal_force_command(100.0, 70.0, 2.0, True) == pytest.approx(160.0)
    assert hif.internal_force_command(100.0, 70.0, 2.0, False) == pytest.approx(100.0)
    # a plant that delivers a fraction s of the commanded internal force: the loop leaves (1-s)/(1+K_F s)
    s, k = 0.7, 1.2  # s k < 1: the sampled loop converges
    F = 0.0
    for _ in range(400):
        F = s * hif.internal_force_command(100.0, F, k, True)
    assert abs(100.0 - F) / 100.0 == pytest.approx((1 - s) / (1 + k * s), rel=1e-6)


def test_transition_weight_ramps():
    assert hif.transition_weight(0.0, 0.024, rising=True) == 0.0
    assert hif.transition_weight(0.012, 0.024, rising=True) == pytest.approx(0.5)
    assert hif.transition_weight(0.03, 0.024, rising=True) == 1.0
    assert hif.transition_weight(0.0, 0.024, rising=False) == 1.0
    assert hif.transition_weight(0.006, 0.024, rising=False) == pytest.approx(0.75)


def test_transition_force_reproduces_dual_support(hm):
    """(1)-(2): at the start of a lift transition (w = 1) the single-contact controller with f_trans =
    f_dual->single commands nearly the dual-support torques, so the foot keeps nearly its dual-support force;
    at w = 0 the foot is unloaded. Reference contact forces from pinocchio's constrained dynamics."""
    from controllers import hume_tasks
    q = stance(hm)
    cd2 = wb.constrained_dynamics(hm, (0, 1))
    ts2 = hume_tasks.dual_task(hm, (hm.com[2], 0.0, 0.0), hume_tasks.yaw_of(hm.R_body))
    t2 = wb.task_terms(cd2, hm, ts2.J, ts2.Jdqd)
    tau_dual = t2.J_star.T @ wb.task_force(t2, np.zeros(4))
    tau_dual = tau_dual + wb.internal_force_torque(
        wb.internal_force_terms(cd2, hm, wb.w_int(hm.p_foot[0], hm.p_foot[1]), tau_dual), 0.0)
    f_left = hif.dual_to_single_force(cd2, hm, tau_dual, 1)
    cd1 = wb.constrained_dynamics(hm, (0,))
    ts = hume_tasks.single_task(hm, 1, (hm.com[2], 0.0, 0.0), (hm.p_foot[1], np.zeros(3), np.zeros(3)))
    terms = wb.task_terms(cd1, hm, ts.J, ts.Jdqd)
    for w in (1.0, 0.0):
        ft = np.zeros(6)
        ft[3:] = w * f_left
        tau = terms.J_star.T @ wb.task_force(terms, np.zeros(6), ft)
        f = pin_contact_forces(hm, q, tau)
        if w == 1.0:
            assert np.linalg.norm(f[3:] - f_left) < 0.05 * np.linalg.norm(f_left)
            assert np.linalg.norm(tau - tau_dual) < 0.1 * np.linalg.norm(tau_dual)  # yaw is not a single-support task
        else:
            assert np.linalg.norm(f[3:]) < 0.05 * np.linalg.norm(f_left)
