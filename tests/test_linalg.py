"""controllers/linalg.py: the unwrapped LAPACK calls give numpy.linalg's results bit for bit, and its errors."""
import warnings

import numpy as np
import pytest

from controllers import linalg as la


def _spd(rng: np.random.Generator, n: int) -> np.ndarray:
    X = rng.normal(size=(n, n))
    return X @ X.T + 0.1 * np.eye(n)


@pytest.mark.parametrize("n", [3, 4, 6, 12])
def test_inv_solve_eigh_match_numpy_bit_for_bit(n):
    rng = np.random.default_rng(n)
    for _ in range(20):
        A = _spd(rng, n)
        b = rng.normal(size=n)
        assert np.array_equal(la.inv(A), np.linalg.inv(A))
        assert np.array_equal(la.solve(A, b), np.linalg.solve(A, b))
        w, V = la.eigh(A)
        w0, V0 = np.linalg.eigh(A)
        assert np.array_equal(w, w0) and np.array_equal(V, V0)
        assert np.allclose(la.inv(A) @ A, np.eye(n), atol=1e-8 * np.linalg.cond(A))


def test_singular_matrix_raises_like_numpy():
    """LAPACK's NaN result sends the call to numpy.linalg, which raises (the gufunc may warn first: ignored here)."""
    S = np.zeros((3, 3))
    S[0, 0] = 1.0
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        with pytest.raises(np.linalg.LinAlgError):
            la.inv(S)
        with pytest.raises(np.linalg.LinAlgError):
            la.solve(S, np.ones(3))


def test_solve_matches_numpy_on_general_18x18_matrices():
    """LOLA's velocity IK solves a general (non-symmetric) 18x18 system every tick (lola_kinematics.ik_step)."""
    rng = np.random.default_rng(18)
    for _ in range(20):
        A = rng.normal(size=(18, 18)) + 3.0 * np.eye(18)
        b = rng.normal(size=18)
        assert np.array_equal(la.solve(A, b), np.linalg.solve(A, b))
