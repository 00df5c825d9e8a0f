"""Walking pattern: the planned CoM realises the planned ZMP (cart-table), the gait matches the paper's
parameters, and Λ_id is consistent. Does not test tracking on the robot."""
import numpy as np
import pytest

from controllers.walking_pattern import GRAVITY, PARAMS, plan_walk, preview_gains, solve_dare


@pytest.fixture(scope="module")
def pattern():
    p = {q.name: q.default for q in PARAMS}
    p["pattern.n_steps"] = 6
    return p, plan_walk(p, 60.0)


def test_cart_table_zmp_tracks_reference(pattern):
    p, w = pattern
    zmp_cart = w.com[:, :2] - w.com_acc[:, :2] * p["pattern.z_com"] / GRAVITY
    # Within 1 mm with the 2.5 s horizon (measured 0.22 / 0.08 mm in x / y on the default walk); the preview
    # applied one sample early and without its G_p(1) = -K_i term tracked to 4.9 mm (7.2 at 1.6 s).
    assert np.abs(zmp_cart - w.zmp).max() < 1e-3


def test_the_preview_gain_sequence_starts_with_minus_K_i() -> None:
    """Kajita 2003: G_p(1) = -K_i, then G_p(l) = B^T (A_c^T)^(l-2) X(1) / S, decaying to 0 over the horizon."""
    _, _, _, Ki, _, G = preview_gains(0.92, 0.001, 2.5)
    assert G[0] == -Ki and len(G) == 2500
    assert abs(G[-1]) < 1e-3 * abs(G[1])


def test_gait_parameters(pattern):
    p, w = pattern
    steps = w.footsteps
    assert len(steps) == 7  # 6 steps + closing step
    np.testing.assert_allclose(np.diff(steps[:6, 0]), 0.4)  # d_step
    assert w.foot_pos[:, :, 2].max() == pytest.approx(0.07, abs=1e-4)  # h_step
    # average CoM speed over the steady steps = d_step / T_step = 0.5 m/s
    k0, k1 = w.index(1.0 + 2 * 0.8), w.index(1.0 + 5 * 0.8)
    assert (w.com[k1, 0] - w.com[k0, 0]) / (3 * 0.8) == pytest.approx(0.5, rel=0.03)
    assert w.com[-1, 0] == pytest.approx(6 * 0.4, abs=0.01)  # stops over the last footsteps
    np.testing.assert_allclose(w.rho.sum(axis=1), 1.0)
    assert np.all(w.rho[~w.contact[:, 0], 0] == 0)


def test_ideal_wrench_is_consistent_with_zmp(pattern):
    _, w = pattern
    for k in range(0, w.n, 997):
        F, T = w.ideal_wrench(k)
        np.testing.assert_allclose(F, 60.0 * (w.com_acc[k] + [0, 0, GRAVITY]))
        # Torque about the CoM of F acting at the ZMP: recover the ZMP from it.
        c = w.com[k]
        p_x = c[0] + (-c[2] * F[0] - T[1]) / F[2]
        p_y = c[1] + (T[0] - c[2] * F[1]) / F[2]
        np.testing.assert_allclose([p_x, p_y], w.zmp[k], atol=1e-12)


def test_swing_descent_speed_near_paper_impact_speed(pattern):
    _, w = pattern
    sw = w.swing >= 0
    z = w.foot_pos[np.arange(w.n), np.maximum(w.swing, 0), 2]
    vz = w.foot_vel[np.arange(w.n), np.maximum(w.swing, 0), 2]
    descending = sw & (vz < 0) & (np.abs(z - 0.04) < 0.002)
    assert -vz[descending].mean() == pytest.approx(0.6, abs=0.1)  # Fig. 6: ~0.6 m/s at 4 cm


def test_contact_clocks_around_lift_off(pattern):
    """since_liftoff counts from the first planned air sample (0 there), is inf in planned contact and before
    a foot's first lift-off; since_touchdown and to_liftoff are inf in the air."""
    _, w = pattern
    dt = w.dt
    for f in range(2):
        c = w.contact[:, f]
        lifts = np.flatnonzero(c[:-1] & ~c[1:]) + 1  # first air sample of each swing
        assert len(lifts) >= 3
        k = lifts[1]
        assert w.since_liftoff[k, f] == 0.0
        assert w.since_liftoff[k + 25, f] == pytest.approx(25 * dt)
        assert w.to_liftoff[k - 1, f] == pytest.approx(dt)
        assert np.all(np.isinf(w.since_liftoff[c, f]))
        assert np.all(np.isinf(w.since_liftoff[: lifts[0], f]))
        assert np.all(np.isinf(w.since_touchdown[~c, f])) and np.all(np.isinf(w.to_liftoff[~c, f]))


def test_touchdowns_are_the_planned_steps_in_order(pattern):
    """Row j of `touchdowns()` is planned step j: its foot is `footstep_foot[j]`, the foot's planned contact
    switches on at that sample, and the steps follow each other at T_step."""
    p, pattern = pattern
    td = pattern.touchdowns()
    assert len(td) == len(pattern.footsteps)
    np.testing.assert_array_equal(td[:, 1], pattern.footstep_foot)
    for t, f in td.tolist():
        k = round(t / pattern.dt)
        assert pattern.contact[k, int(f)] and not pattern.contact[k - 1, int(f)]
    np.testing.assert_allclose(np.diff(td[:-1, 0]), p["pattern.T_step"], atol=1e-9)
    assert not td.flags.writeable and pattern.touchdowns() is td


def _cart_table_augmented(z_c: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """The preview controller's augmented system [Σe, c, ċ, c̈], built independently of preview_gains."""
    A = np.array([[1.0, dt, dt**2 / 2], [0.0, 1.0, dt], [0.0, 0.0, 1.0]])
    B = np.array([[dt**3 / 6], [dt**2 / 2], [dt]])
    C = np.array([[1.0, 0.0, -z_c / GRAVITY]])
    return np.block([[np.eye(1), C @ A], [np.zeros((3, 1)), A]]), np.vstack([C @ B, B])


@pytest.mark.parametrize("dt", [0.001, 0.005])
@pytest.mark.parametrize("z_c", [0.88, 0.95])
def test_dare_matches_scipy_on_the_preview_system(dt: float, z_c: float) -> None:
    scipy_linalg = pytest.importorskip("scipy.linalg")
    A, B = _cart_table_augmented(z_c, dt)
    Q, R = np.diag([1.0, 0.0, 0.0, 0.0]), np.array([[1e-6]])
    P = solve_dare(A, B, Q, R)
    P_ref = scipy_linalg.solve_discrete_are(A, B, Q, R)
    np.testing.assert_allclose(P, P_ref, rtol=1e-8, atol=1e-9 * np.abs(P_ref).max())
    # the gain it gives makes the closed loop stable
    K = np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    assert np.abs(np.linalg.eigvals(A - B @ K)).max() < 1.0


def test_dare_on_a_random_system_and_an_unstabilisable_one() -> None:
    scipy_linalg = pytest.importorskip("scipy.linalg")
    rng = np.random.default_rng(3)
    A, B = rng.normal(size=(5, 5)), rng.normal(size=(5, 2))
    M = rng.normal(size=(5, 5))
    Q, R = M @ M.T + np.eye(5), np.diag([0.5, 2.0])
    P = solve_dare(A, B, Q, R)
    np.testing.assert_allclose(P, scipy_linalg.solve_discrete_are(A, B, Q, R), rtol=1e-8)
    residual = A.T @ P @ A - P - A.T @ P @ B @ np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A) + Q
    assert np.abs(residual).max() < 1e-8 * np.abs(P).max()
    # an unstable mode the input cannot reach: no stabilising solution, a clear error
    A_bad = np.diag([2.0, 0.5])
    B_bad = np.array([[0.0], [1.0]])
    with pytest.raises(np.linalg.LinAlgError, match="did not converge"):
        solve_dare(A_bad, B_bad, np.eye(2), np.eye(1))


def test_preview_gains_unchanged_by_the_riccati_solver() -> None:
    """The gains from the numpy solver equal those from scipy's (the plan the tests and figures rely on)."""
    scipy_linalg = pytest.importorskip("scipy.linalg")
    z_c, dt, r = 0.92, 0.001, 1e-6
    _, _, _, Ki, Kx, G = preview_gains(z_c, dt, 1.6)
    A, B = _cart_table_augmented(z_c, dt)
    P = scipy_linalg.solve_discrete_are(A, B, np.diag([1.0, 0.0, 0.0, 0.0]), np.array([[r]]))
    K = (B.T @ P @ A) / (r + (B.T @ P @ B).item())
    np.testing.assert_allclose([Ki, *Kx], K[0], rtol=1e-7)


def test_zmp_shift_rolls_the_single_support_zmp_from_heel_to_toe():
    """pattern.zmp_shift = a: in every walking step's single support the ZMP runs from a behind the stance TCP to
    a ahead of it (linear in time), the double support joins toe to the next heel without a jump, the closing
    step keeps it at the TCP, and the cart-table CoM still realises it. a = 0 is the TCP-centred plan."""
    p = {q.name: q.default for q in PARAMS}
    p["pattern.n_steps"], a = 6, 0.04
    base = plan_walk(p, 60.0)
    w = plan_walk({**p, "pattern.zmp_shift": a}, 60.0)
    ss = ~w.ds & (w.swing >= 0)
    for i in range(6):  # walking steps: stance foot = the one not swinging
        k = np.flatnonzero(ss & (w.step == i))
        st = 1 - w.swing[k[0]]
        rel = w.zmp[k, 0] - w.foot_pos[k, st, 0]
        assert rel[0] == pytest.approx(-a, abs=1e-9) and rel[-1] == pytest.approx(a - 2 * a / len(k), abs=1e-9)
        np.testing.assert_allclose(w.zmp[k, 1], w.foot_pos[k, st, 1])
    k = np.flatnonzero(ss & (w.step == 6))  # the closing step
    np.testing.assert_allclose(w.zmp[k, 0], w.foot_pos[k, 1 - w.swing[k[0]], 0])
    # no jump anywhere: no 1 ms step larger than the TCP-centred plan's largest (its double-support transfer)
    assert np.abs(np.diff(w.zmp[:, 0])).max() <= np.abs(np.diff(base.zmp[:, 0])).max()
    zmp_cart = w.com[:, :2] - w.com_acc[:, :2] * p["pattern.z_com"] / GRAVITY
    assert np.abs(zmp_cart - w.zmp).max() < 1e-3
    assert np.array_equal(plan_walk({**p, "pattern.zmp_shift": 0.0}, 60.0).zmp, base.zmp)


def test_swing_foot_is_over_its_footprint_before_the_last_of_its_descent(pattern):
    """pattern.swing_x_frac: the horizontal travel completes at 0.8 of single support (the foot then 4.4 cm up),
    so an undetected step-up of up to ~6 cm meets a foot within 2 mm of its footprint; and foot_vel is the time
    derivative of foot_pos (finite differences)."""
    p, w = pattern
    xf, f = p["pattern.swing_x_frac"], p["pattern.fall_frac"]
    for i in range(1, 5):
        k = np.flatnonzero(w.step == i)
        k = k[w.swing[k] >= 0]
        sw = w.swing[k[0]]
        xy = w.foot_pos[k, sw, :2]
        target = w.footsteps[i, :2]
        done = w.swing_s[k] >= xf
        np.testing.assert_allclose(xy[done], np.broadcast_to(target, xy[done].shape), atol=1e-12)
        assert np.all(np.linalg.norm(xy[~done] - target, axis=1) > 0)
        z = w.foot_pos[k, sw, 2]
        at6 = np.flatnonzero((z < 0.06) & (w.swing_s[k] > 1 - f))[0]
        assert np.linalg.norm(xy[at6] - target) < 2e-3  # 1.3 mm at 6 cm
        assert z[done][0] == pytest.approx(0.044, abs=2e-3)
        v_fd = np.gradient(w.foot_pos[k, sw], w.dt, axis=0)
        np.testing.assert_allclose(w.foot_vel[k[1:-1], sw], v_fd[1:-1], atol=2e-3)


def test_swing_x_frac_one_spreads_the_travel_over_all_of_single_support():
    p = {q.name: q.default for q in PARAMS}
    p["pattern.n_steps"], p["pattern.swing_x_frac"] = 4, 1.0
    w = plan_walk(p, 60.0)
    k = np.flatnonzero((w.step == 2) & (w.swing >= 0))
    sw = w.swing[k[0]]
    z = w.foot_pos[k, sw, 2]
    at6 = np.flatnonzero((z < 0.06) & (w.swing_s[k] > 0.5))[0]
    short = np.linalg.norm(w.foot_pos[k[at6], sw, :2] - w.footsteps[2, :2])
    assert short == pytest.approx(0.08, abs=0.01)  # 10 % of the 0.8 m travel left at 6 cm
