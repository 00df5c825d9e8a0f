"""Closed-form LIPM analysis (11)-(25) of controllers/hume_lipm.py against a direct numerical simulation of (11)
with the footstep law (18), and against Table II's published eigenvalues. Does not test the PIP (test_hume_pip.py)."""
import numpy as np
import pytest
from scipy.integrate import solve_ivp

from controllers.hume_lipm import analyse, footstep, footstep_gain, step_matrices

G = 9.81


def simulate_step(X, h, T, t_prime, kappa, x_goal=0.0):
    """One step of (11) from the switch state X = (x, ẋ): foot from the law (18), then integrate T seconds."""
    xp = footstep(X[0], X[1], x_goal, h, t_prime, kappa)
    sol = solve_ivp(lambda t, s: [s[1], G / h * (s[0] - xp)], (0, T), X, rtol=1e-12, atol=1e-13)
    return sol.y[:, -1]


@pytest.mark.parametrize("h,T,tp,k", [(0.95, 0.359, 0.185, 0.4), (0.86, 0.334, 0.18, 0.4), (1.0, 0.3, 0.25, 0.1)])
def test_closed_form_matches_simulation(h, T, tp, k):
    an = analyse(h, T, tp, k)
    # the step-to-step map of the simulation, column by column
    M = np.column_stack([simulate_step(np.array(e, float), h, T, tp, k) for e in ([1, 0], [0, 1])])
    np.testing.assert_allclose(M, an.A_prime, rtol=1e-8, atol=1e-9)
    # and it is A + B K of (19)-(21)
    A, B = step_matrices(h, T)
    np.testing.assert_allclose(A + np.outer(B, footstep_gain(h, tp, k)), an.A_prime, atol=1e-12)
    # many steps: the state follows A'^n
    X = np.array([0.05, 0.2])
    for _ in range(5):
        X_next = simulate_step(X, h, T, tp, k)
        np.testing.assert_allclose(X_next, an.A_prime @ X, atol=1e-9)
        X = X_next


def test_velocity_reversal_at_t_prime():
    """(16): with κ = 0 the CoM velocity is zero t' after the switch."""
    h, tp = 0.95, 0.185
    x, xd = 0.02, 0.3
    xp = footstep(x, xd, 0.0, h, tp, 0.0)
    sol = solve_ivp(lambda t, s: [s[1], G / h * (s[0] - xp)], (0, tp), [x, xd], rtol=1e-12, atol=1e-13)
    assert sol.y[1, -1] == pytest.approx(0.0, abs=1e-9)


def test_table_ii_eigenvalues_with_the_stabilising_sign():
    """Table II: κ = 0.4 with t' = 0.185 s gives λ = (0.7, -0.88); t' = 0.18 s gives (0.69, -0.81)."""
    ev = np.sort(analyse(0.9617, 0.3528, 0.185, 0.4).eigvals.real)
    np.testing.assert_allclose(ev, [-0.88, 0.70], atol=2e-3)
    ev = np.sort(analyse(0.8637, 0.3336, 0.18, 0.4).eigvals.real)
    np.testing.assert_allclose(ev, [-0.81, 0.69], atol=2e-3)
    # as printed, (22) and (24) give an unstable eigenvalue for the same values (the sign slip)
    assert max(analyse(0.9617, 0.3528, 0.185, 0.4, paper_sign=True).eig_abs) > 1.2


def test_bad_arguments():
    with pytest.raises(ValueError):
        analyse(0.0, 0.3, 0.2, 0.4)
