"""Small dense linear algebra for the servo tick: numpy.linalg's inv, solve and eigh without their Python wrappers.

numpy.linalg.inv/solve/eigh each check and convert their arguments and enter an `errstate` context before calling
a LAPACK gufunc; for the 3x3 ... 18x18 float64 matrices of the servo ticks that wrapper costs about twice the
LAPACK call itself (some 3 us per call). Users: the Hume controller (several inverses per 0.667 ms tick) and LOLA's
velocity IK (the 18x18 solve of every 1 ms tick, lola_kinematics.py). The functions here call the same gufuncs
with the same signature, so their results are bit-identical to numpy.linalg's for float64 input. On a singular
matrix LAPACK fills the result with NaN: then the numpy.linalg function is called instead, which raises its usual
LinAlgError (the callers' fallbacks stay as they are). Arguments must be float64 arrays (what pinocchio and the
controller's own arithmetic produce).

See also: tests/test_linalg.py (bit-identity against numpy.linalg).
"""
from __future__ import annotations

import numpy as np

try:  # the gufuncs behind numpy.linalg (numpy 1.x and 2.x); without them, numpy.linalg itself
    from numpy.linalg import _umath_linalg as _gufuncs
except ImportError:  # pragma: no cover - a numpy without the module
    _gufuncs = None


def inv(a: np.ndarray) -> np.ndarray:
    """a^-1 of a square float64 matrix, as numpy.linalg.inv (which raises LinAlgError if a is singular)."""
    if _gufuncs is None:
        return np.linalg.inv(a)
    out = _gufuncs.inv(a, signature="d->d")
    if out[0, 0] != out[0, 0]:  # NaN: LAPACK found a singular matrix; numpy.linalg.inv raises for it
        return np.linalg.inv(a)
    return out


def solve(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """x with a x = b for a square float64 matrix a and a vector b (1-D), as numpy.linalg.solve."""
    if _gufuncs is None:
        return np.linalg.solve(a, b)
    x = _gufuncs.solve1(a, b, signature="dd->d")
    if x[0] != x[0]:  # NaN: singular a; numpy.linalg.solve raises LinAlgError for it
        return np.linalg.solve(a, b)
    return x


def eigh(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(w, V) of a symmetric float64 matrix from its lower triangle, eigenvalues ascending, as numpy.linalg.eigh."""
    if _gufuncs is None:
        return tuple(np.linalg.eigh(a))
    w, V = _gufuncs.eigh_lo(a, signature="d->dd")
    if w[0] != w[0]:  # NaN: LAPACK did not converge; numpy.linalg.eigh raises LinAlgError for it
        return tuple(np.linalg.eigh(a))
    return w, V
