"""Balance control (1) and the force distribution: signs and that the distributed foot wrenches realise the
modified total wrench. Does not test the closed loop."""
import numpy as np
import pytest

from controllers.balance import PARAMS, balance_torque, desired_cop, distribute

P = {p.name: p.default for p in PARAMS}


def test_balance_torque_opposes_inclination():
    dT = balance_torque(P, np.array([0.01, 0.02]), np.zeros(2))
    assert dT[0] < 0 and dT[1] < 0 and dT[2] == 0.0
    assert dT[1] == pytest.approx(-P["balance.kp_y"] * 0.02)


def test_desired_cop_inverts_torque_about_com():
    rng = np.random.default_rng(3)
    for _ in range(20):
        c = np.array([*rng.uniform(-0.2, 0.2, 2), 0.92])
        p = np.array([*rng.uniform(-0.3, 0.3, 2), 0.0])
        F = np.array([*rng.uniform(-50, 50, 2), 600.0])
        T = np.cross(p - c, F)
        np.testing.assert_allclose(desired_cop(F, T, c), p[:2], atol=1e-12)


def test_distribution_realises_wrench_in_double_support():
    c = np.array([0.0, 0.0, 0.92])
    tcp = np.array([[0.0, 0.09], [0.2, -0.09]])
    F = np.array([0.0, 0.0, 589.0])
    p_d = np.array([0.12, -0.04])
    T = np.cross(np.array([*p_d, 0.0]) - c, F)
    out = distribute(P, F, T, c, tcp, np.array([0.5, 0.5]), np.array([True, True]), (0.11, 0.065))
    assert out.lambda_d_torso[:, 2].sum() == pytest.approx(589.0)
    # moments of the foot forces and torques about the desired CoP vanish
    M = np.zeros(2)
    for f in range(2):
        Tx, Ty, Fz = out.lambda_d_torso[f]
        r = tcp[f] - p_d
        M += [r[1] * Fz + Tx, -r[0] * Fz + Ty]
    np.testing.assert_allclose(M, 0.0, atol=1e-9)
    assert out.rho[1] > 0.5  # load moved toward the foot nearer the desired CoP


def test_the_double_support_shift_keeps_a_load_floor():
    """The double-support shift (step 2) makes ρ a function of the desired CoP alone: an input load (the
    early-contact modification) is erased. `rho_floor` holds a foot's load at the floor after the shift; a floor
    of 0 changes nothing, and a floor below the shifted load changes nothing either."""
    c = np.array([0.0, 0.0, 0.92])
    tcp = np.array([[0.0, 0.09], [0.4, -0.09]])
    F = np.array([0.0, 0.0, 589.0])
    T = np.cross(np.array([0.01, 0.09, 0.0]) - c, F)  # desired CoP near the left (trailing) foot
    both = np.array([True, True])
    outs = [distribute(P, F, T, c, tcp, np.array([1.0 - r, r]), both, (0.11, 0.065)) for r in (0.0, 0.05, 0.3)]
    assert outs[0].rho[1] == pytest.approx(outs[1].rho[1]) == pytest.approx(outs[2].rho[1])  # input erased
    r_free = outs[0].rho[1]
    assert r_free < 0.05
    held = distribute(P, F, T, c, tcp, np.array([0.95, 0.05]), both, (0.11, 0.065), rho_floor=(0.0, 0.05))
    assert held.rho[1] == pytest.approx(0.05) and held.lambda_d_torso[1, 2] == pytest.approx(0.05 * 589.0)
    assert held.rho.sum() == pytest.approx(1.0)
    low = distribute(P, F, T, c, tcp, np.array([0.95, 0.05]), both, (0.11, 0.065), rho_floor=(0.0, r_free / 2))
    np.testing.assert_array_equal(low.lambda_d_torso, outs[1].lambda_d_torso)
    left = distribute(P, F, -T, c, tcp, np.array([0.5, 0.5]), both, (0.11, 0.065), rho_floor=(0.2, 0.0))
    assert left.rho[0] >= 0.2 - 1e-12


def test_the_double_support_shift_scales_with_its_gain():
    """shift_gain (the controller's min(b_l, b_r)) scales step 2's load shift: 0 keeps the input loads, 1 is the
    full shift, and values between interpolate; so the shift fades out with the trailing foot's force control
    and nothing is left to switch off at the planned lift-off."""
    c = np.array([0.0, 0.0, 0.92])
    tcp = np.array([[0.0, 0.09], [0.4, -0.09]])
    F = np.array([0.0, 0.0, 589.0])
    T = np.cross(np.array([0.3, -0.05, 0.0]) - c, F)
    both = np.array([True, True])
    rho0 = np.array([0.6, 0.4])
    r = [distribute(P, F, T, c, tcp, rho0, both, (0.11, 0.065), shift_gain=g).rho[1] for g in (0.0, 0.5, 1.0)]
    assert r[0] == pytest.approx(0.4) and r[2] > 0.6
    assert r[1] == pytest.approx((r[0] + r[2]) / 2)


def test_the_controllers_online_feedforward_is_distribute_of_the_ideal_wrench():
    """LolaController._planned_share (λ_f,d of Λ_id with given loads, from the plan row's floats) and the plan's
    precomputed share `_lam_ff_plan` equal `distribute` on the pattern's arrays bit for bit."""
    from controllers.lola import LolaController
    from models import LOLA_ROBOT

    c = LolaController(str(LOLA_ROBOT))
    pat, p = c.pattern, c.params.values
    rng = np.random.default_rng(2)
    for k in rng.integers(0, pat.n, 40).tolist():
        r = float(rng.uniform())
        rho, floor = [r, 1.0 - r], [float(rng.choice([0.0, 0.05])), 0.0]
        F, T = pat.ideal_wrench(k)
        want = distribute(p, F, T, pat.com[k], pat.foot_pos[k, :, :2], rho, pat.contact[k], c.sole_half,
                          floor).lambda_d_torso
        assert np.array_equal(c._planned_share(p, c._plan_rows[k].tolist(), rho, floor), want)
    for k in rng.integers(0, pat.n, 40).tolist():  # the precomputed plan share: the planned loads, no floor
        F, T = pat.ideal_wrench(k)
        want = distribute(p, F, T, pat.com[k], pat.foot_pos[k, :, :2], pat.rho[k], pat.contact[k], c.sole_half)
        assert np.array_equal(c._lam_ff_plan[k], want.lambda_d_torso)


@pytest.mark.parametrize("x", [-2.0, -1.0, -0.0, 0.0, 0.5, 1.0, 3.0, float("nan"), float("inf"), -float("inf")])
def test_clip_is_min_of_max(x):
    """balance._clip spells out min(max(x, lo), hi): the same float, NaN and the sign of zero included."""
    from controllers.balance import _clip

    for lo, hi in ((-1.0, 1.0), (0.0, 1.0), (-0.0, 0.0)):
        a, b = _clip(x, lo, hi), min(max(x, lo), hi)
        assert (a != a and b != b) or (a == b and str(a) == str(b))
