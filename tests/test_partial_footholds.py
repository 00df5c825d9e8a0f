"""Tests for controllers/partial_footholds.py: CoP calculator, contact estimator (closing delay, latching,
Fig. 10 CoP rules for every class and direction), V_f filter (eq. 20), control matrix (eq. 21), parameters.

The Fig. 10 boundary positions are written out by hand from the default layout (front pads x in [0.06, 0.11],
rear [-0.11, -0.06], left pads y in [0.025, 0.065], right [-0.065, -0.025]) and d = 0.01 m, not taken from the
module. Not tested here: the closed form (1A) itself (tests/test_contact_model.py).
"""
from __future__ import annotations

import numpy as np
import pytest

from controllers.contact_model import PadLayout, code_to_pads, contact_geometry, stiffness_matrix
from controllers.params import ParamSet
from controllers.partial_footholds import (
    PARAMS, ContactEstimator, ContactModelFilter, CopCalculator, PartialFootholdPipeline, boundaries,
    control_matrix, cop_foot_xy, enhance_by_cop,
)

LAYOUT = PadLayout.default()
D, E = 0.01, 1e-4  # margin d [m], small step across a boundary [m]
C_Z = 4.1e7
HEEL, ALL = [False, False, True, True], [True] * 4


def test_cop_of_integrated_pressure() -> None:
    """CoP from U w equals the pressure centroid, computed on a grid over the pads."""
    w = np.array([0.004, -0.006, -0.002])
    lam = stiffness_matrix(contact_geometry(ALL, LAYOUT), C_Z) @ w
    xs, ys, ps = [], [], []
    for (cx, cy), (hx, hy) in zip(LAYOUT.centres, LAYOUT.half_sizes):
        gx, gy = np.meshgrid(cx + hx * (np.arange(200) + 0.5) / 100 - hx, cy + hy * (np.arange(200) + 0.5) / 100 - hy)
        xs.append(gx.ravel()), ys.append(gy.ravel()), ps.append(-C_Z * (w[2] + gy * w[0] - gx * w[1]).ravel())
    x, y, p = map(np.concatenate, (xs, ys, ps))
    np.testing.assert_allclose(cop_foot_xy(lam), [x @ p / p.sum(), y @ p / p.sum()], rtol=1e-4)


def test_cop_calculator_threshold() -> None:
    cc = CopCalculator(body_weight_n=600.0)
    out = cc.step([1.0, -2.0, 179.0])  # below 30 % of 600 N
    assert not out.active and np.all(np.isnan(out.cop_foot_xy))
    out = cc.step([1.0, -2.0, 200.0])
    assert out.active and np.allclose(out.cop_foot_xy, [0.01, 0.005])
    assert cc.out is out and out.threshold_n == pytest.approx(180.0)


def _run(est: ContactEstimator, pads, n: int, cop=None) -> list[int]:
    return [est.step(pads, False, cop).enhanced_code for _ in range(n)]


def test_closing_delay_on_first_contact_then_immediate() -> None:
    est = ContactEstimator(LAYOUT, dt_c=0.02, margin_d=D, dt=0.001)
    est.step(ALL, True)
    codes = _run(est, HEEL, 25)
    assert codes[:20] == [0] * 20 and codes[20:] == [12] * 5  # persisted 20 ms at tick 20
    assert est.out.first_contact
    assert _run(est, [True, False, True, True], 1) == [13]  # new pad enters at once


def test_closing_delay_restarts_when_raw_opens() -> None:
    est = ContactEstimator(LAYOUT, dt_c=0.02, dt=0.001)
    _run(est, HEEL, 15)
    _run(est, [False] * 4, 1)
    codes = _run(est, HEEL, 21)
    assert codes[:20] == [0] * 20 and codes[20] == 12


def test_zero_delay_is_immediate() -> None:
    est = ContactEstimator(LAYOUT, dt_c=0.0)
    assert _run(est, HEEL, 1) == [12]


def test_latch_and_reset_in_swing() -> None:
    est = ContactEstimator(LAYOUT, dt_c=0.005)
    _run(est, HEEL, 10)
    assert _run(est, [False, False, True, False], 5) == [12] * 5  # pad 3 opens in raw: stays closed
    assert _run(est, [False] * 4, 5) == [12] * 5
    out = est.step(HEEL, True)  # swing
    assert out.enhanced_code == 0 and out.raw_code == 12 and not out.first_contact
    assert _run(est, HEEL, 3) == [0] * 3  # the delay applies again on the next first contact


# (closed code, CoP [m], expected code); each rule is crossed by E, and approached to within E without effect.
FIG10 = [
    # (a) one pad: x-line closes the pad at the other end, y-line the pad on the other side.
    (1, (0.05 - E, 0.045), 5), (1, (0.05 + E, 0.045), 1), (1, (0.085, 0.015 - E), 3), (1, (0.085, 0.015 + E), 1),
    (2, (0.05 - E, -0.045), 10), (2, (0.05 + E, -0.045), 2), (2, (0.085, -0.015 + E), 3), (2, (0.085, -0.015 - E), 2),
    (4, (-0.05 + E, 0.045), 5), (4, (-0.05 - E, 0.045), 4), (4, (-0.085, 0.015 - E), 12), (4, (-0.085, 0.015 + E), 4),
    (8, (-0.05 + E, -0.045), 10), (8, (-0.05 - E, -0.045), 8), (8, (-0.085, -0.015 + E), 12),
    (8, (-0.085, -0.015 - E), 8),
    (4, (0.0, -0.03), 15),  # both lines of (a), then the (c) corner toward pad 1
    # (b) edge pairs: only the dimension across the edge.
    (12, (-0.05 + E, 0.0), 15), (12, (-0.05 - E, 0.0), 12), (12, (-0.085, 0.064), 12),
    (3, (0.05 - E, 0.0), 15), (3, (0.05 + E, 0.0), 3), (3, (0.085, -0.064), 3),
    (5, (0.0, 0.015 - E), 15), (5, (0.0, 0.015 + E), 5), (5, (0.1, 0.045), 5),
    (10, (0.0, -0.015 + E), 15), (10, (0.0, -0.015 - E), 10), (10, (-0.1, -0.045), 10),
    # (c) three pads: the L-corner toward the open pad, both lines crossed.
    (14, (-0.05 + E, -0.015 + E), 15), (14, (-0.05 - E, 0.06), 14), (14, (0.1, -0.015 - E), 14),
    (13, (-0.05 + E, 0.015 - E), 15), (13, (-0.05 - E, -0.06), 13), (13, (0.1, 0.015 + E), 13),
    (11, (0.05 - E, -0.015 + E), 15), (11, (0.05 + E, 0.06), 11), (11, (-0.1, -0.015 - E), 11),
    (7, (0.05 - E, 0.015 - E), 15), (7, (0.05 + E, -0.06), 7), (7, (-0.1, 0.015 + E), 7),
]


@pytest.mark.parametrize("code, cop, expected", FIG10)
def test_fig10_rules(code: int, cop, expected: int) -> None:
    assert enhance_by_cop(code, np.array(cop), LAYOUT, D) == expected


# Diagonal pairs: the hull edge of the two pads runs through the two corners facing the open pad.
DIAGONAL = [(9, 1, (0.11, 0.025), (-0.06, -0.065)), (9, 2, (0.06, 0.065), (-0.11, -0.025)),
            (6, 0, (0.11, -0.025), (-0.06, 0.065)), (6, 3, (0.06, -0.065), (-0.11, 0.025))]


@pytest.mark.parametrize("code, open_pad, c1, c2", DIAGONAL)
def test_diagonal_pairs(code: int, open_pad: int, c1, c2) -> None:
    c1, c2 = np.array(c1), np.array(c2)
    t = (c2 - c1) / np.linalg.norm(c2 - c1)
    n = np.array([-t[1], t[0]])
    n = n if n @ (LAYOUT.centres[open_pad] - c1) > 0 else -n
    mid = (c1 + c2) / 2
    assert enhance_by_cop(code, mid + (D + E) * n, LAYOUT, D) == code | 1 << open_pad
    assert enhance_by_cop(code, mid + (D - E) * n, LAYOUT, D) == code


@pytest.mark.parametrize("code", range(1, 16))
def test_cop_on_a_closed_pad_changes_nothing(code: int) -> None:
    for i, closed in enumerate(code_to_pads(code)):
        if closed:
            assert enhance_by_cop(code, LAYOUT.centres[i], LAYOUT, D) == code


@pytest.mark.parametrize("code", range(0, 16))
def test_boundaries_for_every_state(code: int) -> None:
    n_pads = bin(code).count("1")
    bs = boundaries(code, LAYOUT, D)
    assert len(bs) == {0: 0, 1: 2, 2: 1 if code not in (6, 9) else 2, 3: 1, 4: 0}[n_pads]
    assert sum(b.closes for b in bs) == np.bitwise_or.reduce([b.closes for b in bs] or [0])  # disjoint
    x0, x1, y0, y1 = LAYOUT.foot_box()
    for b in bs:
        assert b.closes & code == 0 and b.closes != 0
        assert len(b.segments) == len(b.normals)
        for seg in b.segments:  # on one of the rule's lines, inside the foot box
            assert np.any(np.all(np.abs(seg @ b.normals.T - b.offsets) < 1e-12, axis=0))
            assert np.all((seg[:, 0] >= x0 - 1e-12) & (seg[:, 0] <= x1 + 1e-12))
            assert np.all((seg[:, 1] >= y0 - 1e-12) & (seg[:, 1] <= y1 + 1e-12))


def test_no_enhancement_without_closed_pad_or_cop() -> None:
    assert enhance_by_cop(0, np.array([0.1, 0.06]), LAYOUT, D) == 0
    assert enhance_by_cop(12, np.array([np.nan, np.nan]), LAYOUT, D) == 12
    est = ContactEstimator(LAYOUT, dt_c=0.02)
    assert _run(est, HEEL, 10, cop=np.array([0.1, 0.0])) == [0] * 10  # still in the closing delay
    assert _run(est, [False] * 4, 30, cop=np.array([0.1, 0.0])) == [0] * 30  # no pad ever closed


def test_heel_strike_then_toe_by_cop() -> None:
    """The Fig. 12 scenario: heel contact closes after the delay; the toe is found by the CoP alone."""
    est = ContactEstimator(LAYOUT, dt_c=0.02)
    rng = np.random.default_rng(3)
    for _ in range(60):  # noisy heel switches
        est.step([False, False, True, bool(rng.random() < 0.7)], False, np.array([-0.085, 0.0]))
    assert est.out.enhanced_code == 12 and len(est.out.boundary_segments) == 1
    out = est.step([False, False, True, False], False, np.array([-0.03, 0.0]))
    assert out.enhanced_code == 15 and out.cop_closed_code == 3 and out.raw_code == 4


def test_filter_converges_to_raw_matrix() -> None:
    f = ContactModelFilter(C_Z, LAYOUT, T=0.005, dt=0.001)
    v_heel = np.linalg.inv(stiffness_matrix(contact_geometry(HEEL, LAYOUT), C_Z))
    np.testing.assert_allclose(f.out.v_f, f.v_full)
    np.testing.assert_allclose(f.v_full, np.linalg.inv(stiffness_matrix(contact_geometry(ALL, LAYOUT), C_Z)))
    first = f.step(12)
    np.testing.assert_allclose(first.v_f_raw, v_heel, rtol=1e-9, atol=1e-9 * np.abs(v_heel).max())
    assert np.abs(first.v_f - f.v_full).max() < 0.05 * np.abs(v_heel - f.v_full).max()  # smooth start
    step = np.abs(v_heel - f.v_full).max()
    for _ in range(100):  # 20 T: residual (1 + 20) e^-20 ~ 4e-8 of the step
        out = f.step(12)
    np.testing.assert_allclose(out.v_f, v_heel, rtol=0.0, atol=1e-7 * step)
    assert out.geometry == contact_geometry(HEEL, LAYOUT)
    for _ in range(100):
        out = f.step(0)  # no pad closed: full contact
    np.testing.assert_allclose(out.v_f, f.v_full, rtol=0.0, atol=1e-7 * step)


def test_control_matrix() -> None:
    vf, vfull = np.full((3, 3), 2.0), np.eye(3)
    np.testing.assert_allclose(control_matrix(vf, vfull, 0.0), vfull)
    np.testing.assert_allclose(control_matrix(vf, vfull, 1.0), vf)
    np.testing.assert_allclose(control_matrix(vf, vfull, 0.1), 0.9 * vfull + 0.1 * vf)
    with pytest.raises(ValueError):
        control_matrix(vf, vfull, 1.5)


def test_params_declared_once_in_section() -> None:
    ps = ParamSet.from_decls(PARAMS)
    for name in ("partial.enabled", "partial.dt_c", "partial.margin_d", "partial.cop_load_frac",
                 "partial.T_V", "partial.g_p"):
        assert name in ps and ps.decl(name).section == "Unplanned partial footholds"
    assert ps["partial.g_p"] == 0.1 and ps["partial.T_V"] == 0.005 and ps["partial.cop_load_frac"] == 0.3
    assert ps.decl("partial.enabled").kind == "bool" and ps["partial.enabled"] == 1.0


@pytest.mark.parametrize("enabled", [0.0, 1.0])
def test_pipeline_switch(enabled: float) -> None:
    pipe = PartialFootholdPipeline(600.0, C_Z, LAYOUT, params={"partial.enabled": enabled})
    for _ in range(200):
        v = pipe.step([0.0, 0.085 * 400.0, 400.0], HEEL, in_swing=False)  # CoP at the heel
    assert pipe.estimator.out.enhanced_code == 12
    # independent of the pipeline: the numeric inverse of (13) for full contact (off) or the two heel pads (on,
    # after the lpf (20) has settled; the controller blends it by (21))
    u_full = stiffness_matrix(contact_geometry(ALL, LAYOUT), C_Z)
    u_heel = stiffness_matrix(contact_geometry(code_to_pads(12), LAYOUT), C_Z)
    v_full_num, v_heel_num = np.linalg.inv(u_full), np.linalg.inv(u_heel)
    target = v_full_num if enabled == 0.0 else v_heel_num
    np.testing.assert_allclose(v, target, rtol=1e-6, atol=1e-9 * np.abs(target).max())
    assert (enabled == 0.0) == bool(np.allclose(v, v_full_num))  # the switch makes a difference


def test_boundary_rules_follow_the_layout_values_not_its_id() -> None:
    """The Fig. 10 rules are cached per layout geometry: a layout built after another one was freed (Python may
    give it the same id) gets its own rules, and equal geometries share them."""
    from controllers.partial_footholds import boundaries

    seen = []
    for k in range(20):
        lay = PadLayout(centres=np.array([[0.085, 0.045], [0.085, -0.045], [-0.085, 0.045], [-0.085, -0.045]])
                        * (1.0 + 0.02 * k))
        fresh = boundaries(12, PadLayout(lay.centres.copy(), lay.half_sizes.copy()), 0.01)
        got = boundaries(12, lay, 0.01)
        assert [b.offsets.tolist() for b in got] == [b.offsets.tolist() for b in fresh]
        seen.append(got[0].offsets.tolist())
        del lay
    assert len({str(x) for x in seen}) == 20  # every layout its own rule


def test_a_live_edit_of_T_V_reaches_the_running_filter() -> None:
    """partial.T_V (20) edited while LOLA walks: the running pipelines' V_f filters take it from the next tick,
    keeping their output (no jump), as the other partial.* parameters do."""
    from controllers.lola import LolaController
    from models import LOLA_ROBOT

    from controllers.partial_footholds import ContactModelFilter

    c = LolaController(str(LOLA_ROBOT))
    pipe = c.partial[1]
    for _ in range(5):  # the running filter under way towards the heel model at the default T = 5 ms
        pipe.model.step(12)
    y0 = pipe.model.out.v_f.copy()
    c.params.set("partial.T_V", 0.02)
    c._sync_params()
    slow = [pipe.model.step(12).v_f for _ in range(30)]
    # the same 35 ticks of an independent filter: 5 at 5 ms, then 30 at 20 ms started from its output
    ref = ContactModelFilter(pipe.model.c_z, pipe.model.layout, 0.005)
    for _ in range(5):
        ref.step(12)
    np.testing.assert_array_equal(ref.out.v_f, y0)
    ref.set_time_constant(0.02)
    expect = [ref.step(12).v_f for _ in range(30)]
    np.testing.assert_allclose(slow, expect, rtol=1e-12, atol=0.0)
    fast = ContactModelFilter(pipe.model.c_z, pipe.model.layout, 0.005)
    fast_out = [fast.step(12).v_f for _ in range(35)][5:]
    target = fast.out.v_f_raw
    # slower than before the edit, and continuous across it: the first step after it is small
    assert np.abs(slow[-1] - target).max() > 10 * np.abs(fast_out[-1] - target).max()
    assert np.abs(slow[0] - y0).max() < 0.1 * np.abs(target - y0).max()


# ----- the CoP calculator against ground truth, and the margin d it implies (app/cop_calibration.py) -----------

def test_the_ground_truth_cop_agrees_with_the_ft_cop_on_a_standing_robot():
    """The calibration's reference: MuJoCo's contact CoP per foot equals the FT CoP when the foot does not move
    (the FT reading's static foot weight is compensated, `LolaController._wrench_rows`), so what the calibration
    reports in walking is the CoP calculator's own error."""
    from app.cop_calibration import _pad_geoms, true_cops
    from app.runner import LolaSession

    s = LolaSession("flat", "ref", {})
    while s.tick() and s.controller.signals["t"] < 0.6:
        pass
    m, d, sg = s.sim.model, s.sim.data, s.controller.signals
    truth = true_cops(m, d, _pad_geoms(m), (m.site("l_tcp").id, m.site("r_tcp").id))
    for f in range(2):
        assert truth[f][1] > 200.0  # both feet carry, so the CoP is defined
        assert np.allclose(np.asarray(sg["cop_foot"][f]), truth[f][0], atol=2e-4), (f, sg["cop_foot"][f], truth[f])


SOFT_AS_FOUND = {"contact.solimp_d": 0.9, "pattern.multibody_iters": 0, "hybrid.c_z": 4.1e7,
                 "hybrid.release_load": 0.0, "pattern.swing_x_frac": 1.0, "contact.noslip_iterations": 0}


@pytest.mark.parametrize("sets, margin_d, false_expected", [
    ({}, None, False), ({}, 0.01, False), (SOFT_AS_FOUND, None, False), (SOFT_AS_FOUND, 0.005, True)])
def test_the_cop_rule_closes_no_pad_before_that_pad_touches_in_the_heel_only_experiment(sets, margin_d,
                                                                                        false_expected):
    """Strategy (iii) with the default margin d: every pad it closes while the right heel lands on the board
    (heel_only/new, 7.8-8.4 s) carries force within 0.1 s, on the model's contact and on the soft d = 0.9 contact
    with the walking pattern's plain cart-table plan of then (the model up to f5e8807, `SOFT_AS_FOUND`). There,
    with margin d = 10 mm (the old default), the rule's first CoP sample after activation (FT x = -49.7 mm, true
    -59.8 mm, boundary -50 mm) closed both toe pads 140 ms before the toe touched, so the estimator reported full
    contact through the heel-only phase. Since the CoP is computed in the foot's axes (2026-12-15; it was the
    torso-axis wrench's) that takes d = 5 mm there: the last case, which shows that the check finds such
    closures. On the model's contact the rule closes two pads at d = 10 mm, both touching (the second case), and
    none at 20 mm, where the pad switches close first."""
    from app.cop_calibration import measure

    d = next(p.default for p in PARAMS if p.name == "partial.margin_d") if margin_d is None else margin_d
    r = measure("heel_only", "new", d, t_end=8.4, t_start=7.8, sets=sets)
    assert r["status"] == "walking"
    if false_expected:
        assert len(r["false_closures"]) == 2 and {f for _, f, _ in r["false_closures"]} == {"right"}, r
        assert all(8.1 <= t <= 8.15 for t, _, _ in r["false_closures"]), r  # 8.113 s, before the toe lands
        assert {pad for _, _, pad in r["false_closures"]} == {"front left", "front right"}
    elif margin_d == 0.01:
        assert r["rule_closures"] >= 1 and r["false_closures"] == [], r  # the rule acts, and rightly
    else:
        assert r["false_closures"] == [], r


def test_the_cop_calibration_refuses_bad_runs_and_margins_before_running():
    from app.cop_calibration import parse_jobs

    assert parse_jobs(["heel_only:new", "flat:ref"], [0.01, 0.02]) == [
        ("heel_only", "new", 0.01), ("flat", "ref", 0.01), ("heel_only", "new", 0.02), ("flat", "ref", 0.02)]
    for runs, d, msg in ((["nope:new"], [0.02], "unknown scenario"), (["flat"], [0.02], "SCENARIO:VARIANT"),
                         (["flat:bogus"], [0.02], "variant 'bogus'"), (["balance:new"], [0.02], "robot hume"),
                         (["flat:new"], [0.5], "outside partial.margin_d's range")):
        with pytest.raises(ValueError, match=msg):
            parse_jobs(runs, d)
