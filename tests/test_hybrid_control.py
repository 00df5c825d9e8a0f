"""controllers/hybrid_control.py against the paper's equations written out directly: (8) force control through V,
(9)-(10) position control with the other foot's height, the blend (5) and the integration (2)-(3); the kinematic
limits. Not tested here: V itself (tests/test_contact_model.py, test_partial_footholds.py) and the wiring in
LolaController (tests/test_lola_scenarios.py)."""
from __future__ import annotations

import numpy as np
import pytest

from controllers.contact_model import PadLayout, v_full
from controllers.hybrid_control import PARAMS, HybridControl, at_limit, held_heights

DT = 0.001
P = {q.name: q.default for q in PARAMS}


def paper_rates(p, dw, lam_d, lam, lam_ff, lam_ff_prev, b, V, extra, extra_lambda):
    """Δẇ_f of (5) per foot from the paper's (8), (9)-(10), one foot at a time."""
    out = np.zeros((2, 3))
    for f in range(2):
        w_lam = V[f] @ ((lam_ff[f] - lam_ff_prev[f]) / DT + (lam_d[f] - lam[f]) / p["hybrid.delta"])  # (8)
        w_lam = w_lam + extra_lambda[f]  # (26) is added to the force-control output
        # (10): S_f (w_id - w_mod) = -Δw_f, plus diag(0, 0, 1) S_f̄ (w_mod - w_id) = the other foot's Δw_z
        w_x = p["hybrid.K_x"] * (-dw[f] + np.diag([0.0, 0.0, 1.0]) @ dw[1 - f])
        out[f] = b[f] * w_lam + (1.0 - b[f]) * w_x + extra[f]  # (5), the feed-forward (11) outside the blend
    return out


@pytest.mark.parametrize("seed", range(5))
def test_one_tick_is_the_paper_s_5_8_10_and_2(seed):
    rng = np.random.default_rng(seed)
    h = HybridControl(DT)
    dw0 = rng.normal(size=(2, 3)) * 0.01
    h.dw[:] = dw0
    lam_d, lam = rng.normal(size=(2, 3)) * 50, rng.normal(size=(2, 3)) * 50
    ff0, ff1 = rng.normal(size=(2, 3)) * 50, rng.normal(size=(2, 3)) * 50
    b = rng.uniform(size=2)
    V = np.stack([v_full(PadLayout.default(), 1.65e7), v_full(PadLayout.default(), 4.1e7)])
    extra, extra_lambda = rng.normal(size=(2, 3)) * 0.01, rng.normal(size=(2, 3)) * 0.01
    h._lam_d_prev = ff0.copy()
    out = h.step(P, lam_d, lam, b, V, ff1, extra=extra, extra_lambda=extra_lambda).copy()
    expect = paper_rates(P, dw0, lam_d, lam, ff1, ff0, b, V, extra, extra_lambda)
    np.testing.assert_allclose(h.dw_dot, expect, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(out, dw0 + expect * DT, rtol=1e-12, atol=1e-18)  # (2), (3): explicit Euler


def test_the_first_tick_has_no_force_rate_and_b_0_is_pure_position_control():
    h = HybridControl(DT)
    h.dw[:] = [[0.01, -0.02, 0.03], [0.0, 0.0, -0.01]]
    dw0 = h.dw.copy()
    lam_ff = np.full((2, 3), 100.0)
    V = np.stack([v_full(PadLayout.default(), 1.65e7)] * 2)
    h.step(P, lam_ff, lam_ff, np.zeros(2), V, lam_ff)  # no previous λ_d: λ̇_d = 0, no force error
    np.testing.assert_array_equal(h.lambda_d_dot, 0.0)
    kx = P["hybrid.K_x"]
    # (9) drives the tilt back to 0; (10) makes each foot's height follow the other's modification
    np.testing.assert_allclose(h.dw_dot[0], kx * np.array([-0.01, 0.02, -0.03 + -0.01]))
    np.testing.assert_allclose(h.dw_dot[1], kx * np.array([0.0, 0.0, 0.01 + 0.03]))
    np.testing.assert_allclose(h.dw, dw0 + h.dw_dot * DT)


def test_a_coordinate_at_its_limit_is_held_and_does_not_move_on():
    """hybrid.max_tilt / hybrid.max_dz clip Δw; the rate handed to the IK is 0 outward at the limit, so the
    velocity target agrees with the clipped position; inward it is kept (the foot can leave the limit)."""
    h = HybridControl(DT)
    lim_t, lim_z = P["hybrid.max_tilt"], P["hybrid.max_dz"]
    h.dw[:] = [[lim_t, -lim_t + 1e-6, 0.0], [0.0, 0.0, -lim_z]]
    V = np.zeros((2, 3, 3))
    b = np.ones(2)
    # force-control output pushing foot 0's tilts and foot 1's height outward: extra_lambda is ẇ_λ directly
    push = np.array([[1.0, -1.0, 0.0], [0.0, 0.0, -1.0]])
    zero = np.zeros((2, 3))
    dw = h.step(P, zero, zero, b, V, zero, extra_lambda=push)
    assert dw[0, 0] == lim_t and dw[0, 1] == -lim_t and dw[1, 2] == -lim_z
    assert all(at_limit(v, lim) for v, lim in ((dw[0, 0], lim_t), (dw[0, 1], lim_t), (dw[1, 2], lim_z)))
    np.testing.assert_array_equal(h.dw_dot, zero)  # held: no rate outward
    dw = h.step(P, zero, zero, b, V, zero, extra_lambda=-push)  # pulled back inward: free to leave
    np.testing.assert_allclose(h.dw_dot, -push)
    assert dw[0, 0] == pytest.approx(lim_t - DT) and dw[1, 2] == pytest.approx(-lim_z + DT)


def test_held_heights_are_the_signs_of_the_height_limits_at_limit_says():
    lim = 0.1
    dw = np.array([[0.2, -0.1, lim], [0.0, 0.0, -lim]])
    assert held_heights(dw, lim) == (1.0, -1.0)
    dw[0, 2], dw[1, 2] = lim - 1e-6, -(lim - 1e-13)  # just inside; within at_limit's 1e-12 of the limit
    assert held_heights(dw, lim) == (0.0, -1.0)
    dw[:, :2] = 0.25  # a tilt at its limit is not a held height
    dw[1, 2] = 0.0
    assert held_heights(dw, lim) == (0.0, 0.0)
