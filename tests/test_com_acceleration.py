"""Tests of controllers/com_acceleration.py: rate limiter, integrator, sign of (26), closed loop (27).

The closed loop is checked against scipy's solution of m z̈ + g_c D ż + g_c K z = g_c e_z (eq. (27)
with the gain g_c of (26)) for feet that stand still on rigid ground. Not tested here: the force
controller (8) the outputs are added to, the estimation of z_c and its reference.
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers.com_acceleration import PARAMS, ComAcceleration
from controllers.params import InvalidParam, ParamSet

DT = 0.001
M, K, D, G_C = 62.0, 4500.0, 300.0, 0.26


def test_params_declared_with_paper_defaults():
    ps = ParamSet.from_decls(PARAMS)
    assert (ps["com_accel.K"], ps["com_accel.D"], ps["com_accel.m"], ps["com_accel.g_c"]) == (K, D, M, G_C)
    assert ps.decl("com_accel.g_c").lo == 0.0 and ps.decl("com_accel.g_c").hi == 1.0  # g_c ∈ [0, 1], text after (26)
    assert all(p.unit and p.section and p.equation for p in PARAMS)
    with pytest.raises(InvalidParam):
        ComAcceleration({"com_accel.g_c": 1.5})


def test_rate_limiter_slope():
    c = ComAcceleration()
    a = [c.step(0.0, 0.0, True, k >= 30, 0.0, 0.0) and (c.a_l, c.a_r) for k in range(60)]
    a = np.array(a)
    np.testing.assert_allclose(a[:20, 0], np.arange(1, 21) * DT / 0.02, atol=1e-12)  # 50 1/s
    assert a[19, 0] == 1.0 and np.all(a[19:, 0] == 1.0)
    np.testing.assert_allclose(np.diff(a[29:50, 1]), 0.05, atol=1e-12)
    for k in range(60):  # falling: same slope, exactly 0 at the end
        c.step(0.0, 0.0, k < 10, True, 0.0, 0.0)
    assert c.a_l == 0.0 and c.a_r == 1.0


def test_integrator_resets_when_no_foot_in_contact():
    c = ComAcceleration()
    for _ in range(100):
        c.step(50.0, 50.0, True, True, 0.0, 0.0)
    assert c.integral != 0.0
    for k in range(19):
        c.step(50.0, 50.0, False, False, 0.0, 0.0)
        assert c.integral != 0.0  # a_l, a_r still ramping down
    c.step(50.0, 50.0, False, False, 0.0, 0.0)
    assert c.a_l == c.a_r == 0.0 and c.integral == 0.0 and c.dw_l3 == c.dw_r3 == 0.0


def test_sign_too_high_force_lowers_com():
    """Late contact: F_z on the contacting foot too high (e < 0) -> downward CoM acceleration.

    Feet still in space and w3 = z_TCP - z_c, so ż_c = -ẇ3: the foot must move UP relative to the CoM
    (Δẇ3 > 0), which lowers the CoM.
    """
    c = ComAcceleration()
    z_c = 0.0
    for _ in range(200):
        out = c.step(-100.0, 0.0, True, False, 0.0, 0.0)
        z_c += -out.dw_l3 * DT  # the stance foot is fixed on the ground
    assert c.e_z == -100.0 and c.ddz_c < 0.0
    assert out.dw_l3 > 0.0 and out.dw_r3 == 0.0  # the loose foot is not moved
    assert z_c < 0.0


def test_constant_error_ramps_with_slope():
    c = ComAcceleration()
    e = 80.0
    for _ in range(20):  # a_l reaches 1 after 20 ticks
        c.step(e, 0.0, True, False, 0.0, 0.0)
    v0 = c.dw_l3
    outs = np.array([c.step(e, 0.0, True, False, 0.0, 0.0).dw_l3 for _ in range(500)])
    slope = np.diff(np.concatenate([[v0], outs])) / DT
    np.testing.assert_allclose(slope, -G_C * 1.0 * e / M, rtol=1e-9)


def test_the_integral_does_not_wind_up_against_a_held_foot():
    """Anti-windup (our choice, module notes): while every foot the integral moves sits at its max_dz limit in
    the direction it would push, the integral holds; growth away from the limit, or with one foot free, goes on."""
    c = ComAcceleration()
    for _ in range(50):
        c.step(-100.0, 0.0, True, False, 0.0, 0.0)  # too much force: Δẇ_l,3 > 0, the foot moves up (Δz grows)
    v = c.integral
    assert v < 0.0 and c.dw_l3 > 0.0
    for _ in range(30):
        c.step(-100.0, 0.0, True, False, 0.0, 0.0, held=(1.0, 0.0))  # the left foot at +max_dz: frozen
    assert c.integral == v and c.dw_l3 == -v
    c.step(-100.0, 0.0, True, False, 0.0, 0.0, held=(-1.0, 0.0))  # held at the other limit: this growth is free
    assert c.integral < v
    v = c.integral
    c.step(100.0, 0.0, True, False, 0.0, 0.0, held=(1.0, 0.0))  # an error back out of the limit unwinds at once
    assert c.integral > v
    v = c.integral
    c.step(-100.0, -100.0, True, True, 0.0, 0.0, held=(1.0, 0.0))  # the right foot in contact and free: grows
    assert c.integral < v


def test_both_feet_share_the_integral():
    c = ComAcceleration()
    for _ in range(100):
        out = c.step(30.0, -10.0, True, True, 0.0, 0.0)
    assert c.e_z == pytest.approx(20.0)
    assert out.dw_l3 == out.dw_r3 < 0.0  # net force too low -> CoM accelerates up -> w3 decreases


@pytest.mark.parametrize("g_c", [0.26, 0.5])
def test_closed_loop_matches_admittance_27(g_c):
    """Exogenous e_z; CoM moved only by the feet in contact: the CoM obeys (27) with gain g_c."""
    c = ComAcceleration({"com_accel.g_c": g_c})
    c.a_l = c.a_r = 1.0  # already in double support
    e = -120.0  # constant force excess
    n = 12000  # lightly damped (zeta = 0.145 at g_c = 0.26): 12 s to settle
    z, zd, zs = 0.0, 0.0, []
    for _ in range(n):
        out = c.step(e / 2, e / 2, True, True, 0.0 - z, 0.0 - zd)
        zd = -out.dw_l3  # ż_c = -ẇ3 for feet fixed on the ground
        z += zd * DT
        zs.append(z)
    t = np.arange(1, n + 1) * DT
    ode = solve_ivp(lambda _t, x: [x[1], g_c * (e - K * x[0] - D * x[1]) / M], (0.0, t[-1]), [0.0, 0.0],
                    t_eval=t, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(zs, ode.y[0], atol=5e-3 * abs(e) / K)  # semi-implicit Euler, O(dt)
    assert zs[-1] == pytest.approx(e / K, rel=2e-2)  # static compliance 1/K: the CoM is lowered 2.7 cm


def test_the_own_offset_reading_of_25_is_27_itself():
    """com_accel.own_offset: z_c of (25) is the CoM displacement the method commanded (offset = ∫ integral dτ, with
    z_c,ref = 0), so feeding own_height_error back each tick is the same closed loop (27) as the test above, with
    no outside estimate of the CoM at all; the offset is the feet-fixed CoM displacement, and resets with the
    integrator."""
    c = ComAcceleration()
    c.a_l = c.a_r = 1.0
    e, n = -120.0, 12000
    offs, z = [], 0.0
    for _ in range(n):
        out = c.step(e / 2, e / 2, True, True, *c.own_height_error())
        z += -out.dw_l3 * DT  # the CoM moves opposite to the feet in contact
        offs.append(c.offset)
    assert c.offset == pytest.approx(z, abs=1e-12)  # the offset is the integral of the commanded foot velocity
    t = np.arange(1, n + 1) * DT
    ode = solve_ivp(lambda _t, x: [x[1], G_C * (e - K * x[0] - D * x[1]) / M], (0.0, t[-1]), [0.0, 0.0],
                    t_eval=t, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(offs, ode.y[0], atol=5e-3 * abs(e) / K)
    assert c.offset == pytest.approx(e / K, rel=2e-2)
    c.step(0.0, 0.0, False, False, 0.0, 0.0)
    for _ in range(40):  # a_l, a_r ramp to 0 within 20 ms: no contact resets both
        c.step(0.0, 0.0, False, False, *c.own_height_error())
    assert c.integral == 0.0 and c.offset == 0.0


def test_the_inertia_in_the_force_error_lowers_the_damping_to_0_13():
    """With the contact force of a point mass on the stance foot in the loop (e_z = m g - m (g + z̈_c) = -m z̈_c),
    a 2 cm height error rings as m (1 + g_c)/g_c z̈ + D ż + K z = 0 (module notes): ζ = 0.129, overshoot 66 %,
    where the exogenous-e_z loop has ζ = 0.145 (63 %). Both overshoots are measured on the discrete loop."""
    def overshoot(inertia_in_error: bool) -> float:
        c = ComAcceleration()
        c.a_l = 1.0
        z, zd, zdd, lo = -0.02, 0.0, 0.0, 0.0
        for _ in range(3000):
            e = -M * zdd if inertia_in_error else 0.0
            out = c.step(e, 0.0, True, False, 0.0 - z, 0.0 - zd)
            zd_new = -out.dw_l3
            zdd, zd = (zd_new - zd) / DT, zd_new
            z += zd * DT
            lo = max(lo, z)
        return lo / 0.02

    for inertia, zeta in ((False, np.sqrt(G_C) * D / (2 * np.sqrt(K * M))),
                          (True, np.sqrt(G_C / (1 + G_C)) * D / (2 * np.sqrt(K * M)))):
        assert overshoot(inertia) == pytest.approx(np.exp(-np.pi * zeta / np.sqrt(1 - zeta ** 2)), abs=0.01)
    assert np.sqrt(G_C / (1 + G_C)) * D / (2 * np.sqrt(K * M)) == pytest.approx(0.129, abs=1e-3)


def test_height_tracking_returns_to_reference():
    c = ComAcceleration()
    c.a_l = 1.0
    z, zd = -0.02, 0.0  # CoM 2 cm too low, no force error
    # zeta = sqrt(g_c) D / (2 sqrt(K m)) = 0.145, decay rate 0.63 1/s: 10 s leave 2e-3 of the offset
    for _ in range(10000):
        out = c.step(0.0, 0.0, True, False, 0.0 - z, 0.0 - zd)
        zd = -out.dw_l3
        z += zd * DT
    assert abs(z) < 1e-4


def test_switch_off_and_live_edit():
    c = ComAcceleration({"com_accel.enabled": False})
    out = [c.step(100.0, 100.0, True, True, 0.1, 0.1) for _ in range(50)]
    assert all(o == (0.0, 0.0) for o in out) and c.integral == 0.0
    c.update_params({"com_accel.enabled": True, "com_accel.g_c": 0.0})
    c.step(100.0, 100.0, True, True, 0.1, 0.1)
    assert c.integral == 0.0 and c.a_l > 0.0
    c.update_params({"com_accel.g_c": 0.5})
    c.step(100.0, 100.0, True, True, 0.0, 0.0)
    assert c.integral == pytest.approx(0.5 * c.e_z / M * DT)


def test_the_com_height_rate_of_25_is_not_moved_by_a_load_shift():
    """z_c of (25) is the CoM height over the loaded feet, Σ ρ_f h_f. With the feet at different heights (a 6 cm
    board under one) a load shift alone must not read as CoM speed; a CoM moving over both feet must."""
    from controllers.lola import LolaController
    from models import LOLA_ROBOT

    c = LolaController(str(LOLA_ROBOT))
    rates = []
    for k in range(200):  # loads shift from the left to the right foot in 0.2 s; the CoM stands still
        r = k / 199
        err, derr = c._com_height_error([0.90, 0.96], np.array([1.0 - r, r]), 0.92)
        rates.append(derr)
    assert err == pytest.approx(0.92 - 0.96) and max(abs(x) for x in rates) == 0.0
    for k in range(400):  # the CoM rises at 0.1 m/s over both feet, loads still shifting
        r = 0.5 + 0.5 * np.sin(k / 40)
        err, derr = c._com_height_error([0.90 + 1e-4 * k, 0.96 + 1e-4 * k], np.array([1.0 - r, r]), 0.92)
    assert derr == pytest.approx(-0.1, rel=1e-6)  # ż_c,ref − ż_c with ż_c,ref = 0
