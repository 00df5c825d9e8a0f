"""PIP planner (Sec. V, Appendix B) against independent references: the analytic LIPM footstep (17)/(18) on a
flat height surface, a finite-difference second derivative of the height along an integrated path (the corrected
(51)), and the reachable-set clipping. Does not test the state machine or the swing trajectory."""
import math

import numpy as np
import pytest

from controllers.hume_lipm import footstep
from controllers.hume_pip import PARAMS, FlatSurface, PipPlanner, PlatformSurface, integrate, pip_acceleration

VALUES = {p.name: p.default for p in PARAMS}
G = 9.81


@pytest.fixture
def planner():
    return PipPlanner(dict(VALUES))


def test_integrator_matches_lipm_closed_form():
    h, xp = 0.95, 0.03
    w = math.sqrt(G / h)
    s, _ = integrate(np.array([0.0, 0.1, 0.2, -0.3]), np.array([xp, 0.05, 0.0]), 0.3, FlatSurface(h), 0.005)
    x = xp + (0.0 - xp) * math.cosh(w * 0.3) + 0.2 / w * math.sinh(w * 0.3)  # (12)
    assert s[0] == pytest.approx(x, abs=1e-9)


def test_newton_matches_analytic_footstep_on_flat_ground(planner):
    h = 0.95
    rng = np.random.default_rng(0)
    for _ in range(5):
        s_sw = np.array([rng.uniform(-0.1, 0.1), rng.uniform(-0.1, 0.1), rng.uniform(-0.4, 0.4), rng.uniform(-0.4, 0.4)])
        xy, it, res = planner.newton(s_sw, 0.0, FlatSurface(h))
        assert res < 1e-6 and it <= 3
        assert xy[0] == pytest.approx(footstep(s_sw[0], s_sw[2], 0.0, h, VALUES["planner.t_prime_x"], 0.0), abs=1e-6)
        assert xy[1] == pytest.approx(footstep(s_sw[1], s_sw[3], 0.0, h, VALUES["planner.t_prime_y"], 0.0), abs=1e-6)


def test_full_plan_with_goal_bias_matches_18(planner):
    """plan(): predicted switch state, Newton, then (18)'s bias; compared with (12) and the LIPM law."""
    h = 0.95
    surf = FlatSurface(h)
    com, vel, stance = np.array([0.01, -0.02]), np.array([0.05, 0.25]), np.array([0.0, -0.1, 0.0])
    t_sw = 0.19
    plan = planner.plan(com, vel, stance, t_sw, np.array([0.05, 0.0]), +1.0, surf)
    w = math.sqrt(G / h)
    c, s = math.cosh(w * t_sw), math.sinh(w * t_sw)
    x_sw = stance[:2] + (com - stance[:2]) * c + vel / w * s
    v_sw = (com - stance[:2]) * w * s + vel * c
    np.testing.assert_allclose(plan.switch_state, np.concatenate([x_sw, v_sw]), atol=1e-8)
    k = VALUES["planner.kappa_x"]
    assert plan.footstep_unclipped[0] == pytest.approx(
        footstep(x_sw[0], v_sw[0], 0.05, h, VALUES["planner.t_prime_x"], k), abs=1e-6)
    assert plan.footstep_unclipped[1] == pytest.approx(
        footstep(x_sw[1], v_sw[1], 0.0, h, VALUES["planner.t_prime_y"], VALUES["planner.kappa_y"]), abs=1e-6)


def test_corrected_51_against_finite_differences():
    """z̈ of the corrected (51) equals d²/dt² h(x(t), y(t)) along an integrated PIP path on the platform ramp."""
    surf = PlatformSurface(0.95, 0.07, 0.0, 0.3, 1.0, 1.3)
    foot = np.array([0.05, 0.02, 0.0])
    _, path = integrate(np.array([0.10, 0.0, 0.4, 0.05]), foot, 0.2, surf, 0.0005, keep_path=True)
    dt = path[1, 0] - path[0, 0]
    z = np.array([surf.value(r[1], r[2]) for r in path])
    zdd_fd = (z[2:] - 2 * z[1:-1] + z[:-2]) / dt**2
    zdd = np.array([pip_acceleration(r[1], r[2], r[3], r[4], *foot, surf)[2] for r in path[1:-1]])
    inside = (path[1:-1, 1] > 0.01) & (path[1:-1, 1] < 0.29)  # away from the C1 (not C2) ramp ends
    assert inside.sum() > 100
    np.testing.assert_allclose(zdd[inside], zdd_fd[inside], atol=2e-3)
    # the printed denominator (1 - (g/z) S) would differ by far more than that here
    hx = np.array([surf.derivatives(r[1], r[2])[0] for r in path[1:-1]])
    L = z[1:-1] - foot[2]
    S = hx * (path[1:-1, 1] - foot[0])
    num = zdd * (1 - S / L)
    zdd_printed = num / (1 - G / L * S)
    assert np.max(np.abs(zdd_printed - zdd_fd)[inside]) > 0.05


def test_reachable_clipping(planner):
    stance = np.array([0.0, -0.1, 0.0])
    s_sw = np.array([0.0, 0.0, 0.0, 0.0])
    # a left footstep planned to the right of the stance foot (crossing) is moved to min_width on the left
    out = planner.clip_reachable(np.array([0.1, -0.2]), stance, s_sw, +1.0)
    assert out[1] == pytest.approx(-0.1 + VALUES["planner.min_width"])
    out = planner.clip_reachable(np.array([2.0, 0.0]), stance, s_sw, +1.0)
    assert out[0] == pytest.approx(VALUES["planner.max_reach_x"])


def test_swing_time_extension(planner):
    """A lateral switch speed below the threshold extends the swing until it is reached (or the limit)."""
    h = 0.95
    stance = np.array([0.0, -0.1, 0.0])
    plan = planner.plan(np.array([0.0, -0.08]), np.array([0.0, 0.0]), stance, 0.19, np.zeros(2), +1.0, FlatSurface(h))
    assert plan.extension > 0
    assert plan.switch_state[3] >= VALUES["planner.min_lateral_speed"] - 1e-9 or \
        plan.extension == pytest.approx(VALUES["planner.max_extension"])
    fast = planner.plan(np.array([0.0, 0.0]), np.array([0.0, 0.5]), stance, 0.19, np.zeros(2), +1.0, FlatSurface(h))
    assert fast.extension == 0.0
