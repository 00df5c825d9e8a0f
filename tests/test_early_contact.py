"""Tests of controllers/early_contact.py against closed-form timings and an independent filter reference.

The feed-forward is checked against scipy's bilinear discretisation of F(s) = 1/(T^2 s^2 + 2 T s + 1)
and against the continuous step response 1 - (1 + t/T) e^(-t/T). Not tested here: LowPass2 itself
(its own tests), the force controller (8) that consumes b_f, ρ_f and Δẇ_ec.
"""
from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from controllers.early_contact import PARAMS, EarlyContact
from controllers.params import InvalidParam, ParamSet

DT = 0.001
W_ID = np.array([0.1, -0.2, -0.6])  # planned [γ̇x, γ̇y, ż] of the swing foot, ż = -0.6 m/s (downwards)
F_TOTAL = 600.0  # [N]


def run(ec: EarlyContact, n: int, k0: int = 0, *, window=True, ds=False, pads=(True, False, False, False),
        F_z=150.0, b=0.0, rho=0.0, w=W_ID):
    """Step `n` ticks from tick k0 with constant inputs; return the outputs and the next tick."""
    outs = [ec.step((k0 + k) * DT, window, ds, pads, F_z, w, b, rho, F_TOTAL) for k in range(n)]
    return outs, k0 + n


def lifted(params=None) -> EarlyContact:
    """An EarlyContact whose planned swing began at t = -dt with the foot in the air (no pad closed): its window
    is open from tick 0 on."""
    ec = EarlyContact(params)
    ec.step(-DT, True, False, (False,) * 4, 0.0, W_ID, 0.0, 0.0, F_TOTAL)
    assert ec.airborne and not ec.detected
    return ec


def test_params_declared_once_with_ranges():
    ps = ParamSet.from_decls(PARAMS)
    assert ps["early_contact.F_th"] == 100.0 and ps["early_contact.dt_a"] == 0.1
    assert ps["early_contact.T_ff"] == 0.003 and ps["early_contact.dt_b"] == 0.05
    assert ps["early_contact.F_z_ec"] == 30.0 and ps["early_contact.enabled"] == 1.0
    assert all(p.unit and p.section and p.equation for p in PARAMS)
    with pytest.raises(InvalidParam):
        EarlyContact({"early_contact.F_th": 1e4})
    EarlyContact(ps)  # a ParamSet is a valid mapping


@pytest.mark.parametrize("window,pads,F_z,expected", [
    (True, (False, False, True, False), 101.0, True),
    (True, (False, False, False, False), 500.0, False),  # force alone (foot accelerated in the air)
    (True, (True, True, True, True), 99.0, False),  # pads alone (minor timing imperfection)
    (True, (True, False, False, False), 100.0, False),  # strictly above the threshold
    (False, (True, True, True, True), 500.0, False),  # outside the window (stance or double support)
])
def test_detection_needs_pad_force_and_window(window, pads, F_z, expected):
    ec = lifted()
    run(ec, 3, window=window, pads=pads, F_z=F_z)
    assert ec.detected is expected
    assert ec.a_ec == (1.0 if expected else 0.0)


def test_the_window_opens_once_the_swing_foot_is_in_the_air():
    """"Early contacts occur only in the early-contact window, which starts once the swing foot is in the air":
    a foot still loaded into its planned swing (a late lift-off) is no early contact, however long; the first
    tick with no pad closed and F_z < F_air opens the window, and a loaded pad after it is one, however early."""
    ec = EarlyContact()
    run(ec, 120, pads=(True, True, False, False), F_z=400.0)  # planned swing, the foot still carrying 400 N
    assert not ec.airborne and not ec.detected and ec.a_ec == 0.0
    run(ec, 5, 120, pads=(False,) * 4, F_z=55.0)  # every switch open, but 55 N on the foot: not in the air
    assert not ec.airborne
    run(ec, 1, 125, pads=(True, True, False, False), F_z=101.0)  # pressed again before it lifted: no event
    assert not ec.detected
    assert not ec.window_open
    run(ec, 1, 126, pads=(False,) * 4, F_z=20.0)  # lifts: all switches open, F_z < F_air
    assert ec.airborne and ec.window_open and not ec.detected
    run(ec, 1, 127, pads=(True, False, False, False), F_z=150.0)  # meets an obstacle 1 ms later
    assert ec.detected and ec.t_ec == pytest.approx(127 * DT)
    run(ec, 5, 128, window=False, ds=True)  # planned double support
    run(ec, 1, 133, pads=(True,) * 4, F_z=300.0)  # the next planned swing begins on the ground: reset, shut
    assert not ec.airborne and not ec.detected
    run(ec, 1, 134, pads=(False,) * 4, F_z=0.0)
    assert ec.airborne  # latched for the rest of the swing ...
    run(ec, 1, 135, pads=(True,) * 4, F_z=0.0)
    assert ec.airborne and not ec.detected  # ... and a closed pad alone is still no early contact


def test_in_the_air_before_the_windows_planned_part_counts():
    """The controller passes the planned swing (`in_swing`, from the planned lift-off) and the window's planned part
    (`in_window`, past 10 % of it) apart: a foot sensed in the air early in its swing has its window open from the
    planned part on, and a loaded pad before that is no early contact."""
    ec = EarlyContact()
    step = lambda k, win, pads, fz: ec.step(k * DT, win, False, pads, fz, W_ID, 0.0, 0.0, F_TOTAL, in_swing=True)
    step(0, False, (True,) * 4, 300.0)  # planned lift-off, still loaded
    step(1, False, (False,) * 4, 5.0)  # in the air
    assert ec.airborne and not ec.window_open
    step(2, False, (True, False, False, False), 150.0)  # a pad at 150 N before the planned part: ignored
    assert not ec.detected
    step(3, True, (False,) * 4, 0.0)  # the planned part begins: open, the rising edge of in_swing long past
    assert ec.window_open and not ec.detected
    step(4, True, (True, False, False, False), 150.0)
    assert ec.detected and ec.t_ec == pytest.approx(4 * DT)


def test_t_ec_recorded_and_one_contact_per_swing():
    ec = EarlyContact()
    run(ec, 10, pads=(False,) * 4, F_z=0.0)
    _, k = run(ec, 5, 10)
    assert ec.t_ec == pytest.approx(10 * DT)
    _, k = run(ec, 5, k, pads=(False,) * 4, F_z=0.0)  # the foot bounces off ...
    run(ec, 5, k, pads=(True,) * 4, F_z=400.0)  # ... and lands again in the same window: no second event
    assert ec.t_ec == pytest.approx(10 * DT) and ec.detected
    run(ec, 5, k + 5, window=False, ds=True)
    run(ec, 1, k + 10, window=True, pads=(False,) * 4, F_z=0.0)  # next swing starts: reset
    assert not ec.detected and math.isnan(ec.t_ec) and ec.a_ec == 0.0


def test_a_ec_fades_out_exactly_dt_a_after_ds_start():
    ec = lifted()
    _, k = run(ec, 50)  # contact at tick 0, a_ec stays 1 while the window is open
    assert ec.a_ec == 1.0
    k_ds = k
    a = []
    for j in range(k_ds, k_ds + 150):  # planned double support begins at tick k_ds
        ec.step(j * DT, False, True, (True,) * 4, 300.0, W_ID, 1.0, 0.3, F_TOTAL)
        a.append(ec.a_ec)
    a = np.array(a)
    expected = np.clip(1.0 - np.arange(150) * DT / 0.1, 0.0, 1.0)
    np.testing.assert_allclose(a, expected, atol=1e-9)
    assert a[99] > 0.0 and a[100] == 0.0 and np.all(a[100:] == 0.0)


def test_b_f_and_rho_fade_in_over_dt_b():
    ec = EarlyContact()
    run(ec, 5, pads=(False,) * 4, F_z=0.0)
    outs, _ = run(ec, 80, 5)
    b = np.array([o.b_f for o in outs])
    rho = np.array([o.rho_f for o in outs])
    ramp = np.clip(np.arange(80) * DT / 0.05, 0.0, 1.0)
    np.testing.assert_allclose(b, ramp, atol=1e-9)
    np.testing.assert_allclose(rho, ramp * 30.0 / F_TOTAL, atol=1e-12)
    assert b[50] == 1.0 and b[49] < 1.0
    assert rho[-1] * F_TOTAL == pytest.approx(30.0)  # F_z,ec on the impacting foot


def test_planned_stance_takes_over_without_jump():
    ec = lifted()
    _, k = run(ec, 100)  # modified: b = 1, rho = 0.05
    rho_plan = np.concatenate([np.linspace(0.0, 0.5, 100), np.linspace(0.5, 0.0, 100)])  # load, unload
    outs = [ec.step((k + j) * DT, False, j < 100, (True,) * 4, 300.0, np.zeros(3), 1.0 if j < 150 else 0.0,
                    r, F_TOTAL) for j, r in enumerate(rho_plan)]
    rho = np.array([o.rho_f for o in outs])
    b = np.array([o.b_f for o in outs])
    assert np.max(np.abs(np.diff(rho))) <= 0.5 / 99 + 1e-12  # no step larger than the plan's own
    np.testing.assert_allclose(rho[20:], rho_plan[20:])  # planned values win after the handover
    assert rho[-1] == 0.0 and b[-1] == 0.0  # the foot can be unloaded and lifted as planned


def test_feedforward_matches_bilinear_filter_and_buildup():
    ec = EarlyContact()
    run(ec, 5, pads=(False,) * 4, F_z=0.0)
    outs, _ = run(ec, 40, 5, ds=False)
    y = np.array([o.dw_ec for o in outs])  # (40, 3)
    T = 0.003
    num, den, _ = signal.cont2discrete(([1.0], [T * T, 2 * T, 1.0]), DT, method="bilinear")
    ref = signal.lfilter(np.ravel(num), den, np.ones(40))  # unit step response, sample k at t = k dt
    np.testing.assert_allclose(y, -np.outer(ref, W_ID), rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(ec.dw_ec_raw, -W_ID)
    frac = y[:, 2] / -W_ID[2]
    t = (np.arange(40) + 0.5) * DT  # Tustin sample k matches the continuous response half a tick later
    analytic = 1.0 - (1.0 + t / T) * np.exp(-t / T)
    np.testing.assert_allclose(frac, analytic, atol=0.01)
    # Paper: "99 % in 5T". The second-order lpf gives 1 - 6 e^-5 = 96.0 % at 5T and 99 % at 6.64T.
    assert frac[15] == pytest.approx(1.0 - 6.0 * math.exp(-5.0), abs=0.01) and frac[15] < 0.99
    assert frac[20] >= 0.99  # 99 % reached within 20 ms (6.64T = 19.9 ms)
    assert np.all(np.diff(frac) > 0) and np.all(frac < 1.0)  # critically damped: no overshoot


def test_feedforward_returns_to_zero_after_fade():
    ec = lifted()
    _, k = run(ec, 30)
    _, k = run(ec, 200, k, window=False, ds=True)
    np.testing.assert_allclose(ec.dw_ec, 0.0, atol=1e-12)


def test_switch_off_equals_reference():
    ec = EarlyContact({"early_contact.enabled": 0})
    rng = np.random.default_rng(0)
    for k in range(300):
        b, rho = rng.uniform(), rng.uniform()
        o = ec.step(k * DT, k < 150, k >= 150, (True,) * 4, 400.0, W_ID, b, rho, F_TOTAL)
        assert (o.b_f, o.rho_f) == (b, rho)
        assert np.all(o.dw_ec == 0.0)
    assert not ec.detected


def test_the_window_is_reported_with_the_method_off():
    """The reference has no early-contact method, but its window (`window_open`, telemetry `ec_window`) is a
    property of the plan and the sensors: reported alike, so ref and new line up in a recording."""
    on, off = lifted(), lifted({"early_contact.enabled": 0})
    seq = [(True, (True,) * 4, 300.0), (True, (False,) * 4, 0.0), (False, (False,) * 4, 0.0),  # loaded, lifted, DS
           (True, (True,) * 4, 300.0), (True, (True,) * 4, 300.0), (True, (False,) * 4, 10.0)]  # next swing
    for k, (win, pads, fz) in enumerate(seq):
        for ec in (on, off):
            ec.step(k * DT, win, not win, pads, fz, np.zeros(3), 0.0, 0.0, F_TOTAL)
        assert on.window_open == off.window_open, k
    assert off.window_open and not off.detected


def test_switching_off_mid_contact_resets_once_and_on_again_detects():
    """Off in the middle of an early contact: the next tick is the reference (detection and feed-forward gone),
    and stays so while off (the reset is done once, not every tick); on again, a new window detects again."""
    ec = lifted()
    _, k = run(ec, 30)
    assert ec.detected and np.any(ec.dw_ec != 0.0)
    ec.update_params({"early_contact.enabled": 0})
    resets, reset = [], ec._lpf.reset
    ec._lpf.reset = lambda *a: (resets.append(1), reset(*a))
    for _ in range(50):
        o = ec.step(k * DT, True, False, (True,) * 4, 400.0, W_ID, 0.3, 0.2, F_TOTAL)
        k += 1
        assert (o.b_f, o.rho_f) == (0.3, 0.2) and np.all(o.dw_ec == 0.0) and not ec.detected
    assert len(resets) == 1
    ec.update_params({"early_contact.enabled": 1})
    ec.step(k * DT, False, False, (False,) * 4, 0.0, W_ID, 0.0, 0.0, F_TOTAL)  # the window closes
    run(ec, 1, k + 1, pads=(False,) * 4, F_z=0.0)  # the next swing, the foot in the air
    run(ec, 3, k + 2)  # and a loaded pad
    assert ec.detected


def test_live_param_edit_applies_next_tick():
    ec = lifted()
    run(ec, 3, F_z=150.0, pads=(False,) * 4)
    ec.update_params({"early_contact.F_th": 160.0, "early_contact.T_ff": 0.005})
    run(ec, 1, 3, F_z=150.0)
    assert not ec.detected
    run(ec, 1, 4, F_z=161.0)
    assert ec.detected and ec.t_ec == pytest.approx(4 * DT)


def test_the_load_floor_is_handed_back_only_once_the_distribution_carries_the_foot_above_it():
    """`rho_floor` holds the modified load ρ_ec through the distribution's double-support shift; `distributed`
    hands it back once, in the planned double support, the shifted load lies above it. Handed back with ρ_f (by
    the plan's own ρ) it dropped F_z,d 30 N -> 0 where the shift still lay below (found in review)."""
    ec = lifted()
    _, k = run(ec, 100)  # detected at tick 0, fully modified: ρ_ec = 30 / 600
    floor = ec.rho_floor
    assert floor == pytest.approx(30.0 / F_TOTAL)
    ec.distributed(0.5, floor)  # before the planned double support: kept, whatever the load
    assert ec.rho_floor == floor
    # planned double support, the plan's ρ above ρ_ec (so ρ_f is handed back), the shifted load below it
    ec.step(k * DT, False, True, (True,) * 4, 300.0, W_ID, 1.0, 0.2, F_TOTAL)
    assert ec.rho_f == 0.2  # the planned load input is the plan's again
    ec.distributed(floor, floor)  # the floor binds: kept
    assert ec.rho_floor == floor
    ec.distributed(floor + 1e-6, floor)  # the shift carries the foot above it: handed back for good
    assert ec.rho_floor == 0.0
    ec.step((k + 1) * DT, False, True, (True,) * 4, 300.0, W_ID, 1.0, 0.2, F_TOTAL)
    ec.distributed(0.0, 0.0)
    assert ec.rho_floor == 0.0
    ec.new_swing()
    _, k = run(ec, 1, k + 2, pads=(False,) * 4, F_z=0.0)  # the next swing, the foot in the air
    _, _ = run(ec, 60, k)  # the next swing's early contact has its own floor
    assert ec.rho_floor == pytest.approx(30.0 / F_TOTAL)
