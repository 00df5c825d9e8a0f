"""Tests for controllers/lowpass.py: lpf(T, u) of Appendix 1 against scipy's bilinear transform and
lfilter, and against the analytic step response of F(s) = 1 / (T^2 s^2 + 2 T s + 1).

Not tested here: the uses of the filter in eqs. (12) and (20) (their own test files).
"""
from __future__ import annotations

import numpy as np
import pytest
from scipy import signal

from controllers.lowpass import LowPass2, bilinear_coefficients

DT = 0.001  # [s]


@pytest.mark.parametrize("T", [0.003, 0.005, 0.05])
def test_coefficients_match_scipy_bilinear(T: float) -> None:
    b_ref, a_ref = signal.bilinear([1.0], [T * T, 2.0 * T, 1.0], fs=1.0 / DT)
    b, a = bilinear_coefficients(T, DT)
    np.testing.assert_allclose(b, b_ref / a_ref[0], rtol=1e-12)
    np.testing.assert_allclose(a, a_ref / a_ref[0], rtol=1e-12)


def test_random_input_matches_lfilter() -> None:
    T = 0.005
    u = np.random.default_rng(0).normal(size=500)
    b_ref, a_ref = signal.bilinear([1.0], [T * T, 2.0 * T, 1.0], fs=1.0 / DT)
    f = LowPass2(T, DT)
    y = np.array([float(f(x)) for x in u])
    np.testing.assert_allclose(y, signal.lfilter(b_ref, a_ref, u), rtol=1e-10, atol=1e-12)


def test_step_response_close_to_analytic() -> None:
    """Step 0 -> 1 at t = 0 against y(t) = 1 - (1 + t/T) exp(-t/T).

    Tustin sees the sampled step as a ramp over the sample before t = 0, so the discrete response leads
    the continuous one by dt/2: the error is < 4 % directly and < 0.4 % after that half-sample shift.
    """
    T = 0.005
    f = LowPass2(T, DT)
    t = np.arange(400) * DT
    y = np.array([float(f(1.0)) for _ in t])
    analytic = lambda s: 1.0 - (1.0 + s / T) * np.exp(-s / T)  # noqa: E731
    assert np.max(np.abs(y - analytic(t))) < 0.04
    assert np.max(np.abs(y - analytic(t + DT / 2))) < 0.004
    assert y[-1] == pytest.approx(1.0, abs=1e-12)
    assert np.all(np.diff(y) >= -1e-15)  # critically damped: no overshoot
    assert y[int(round(5 * T / DT))] > 0.95  # 5T: the paper's "99 % in 5T" is ~96 % for this double pole


def test_reset_is_steady_state() -> None:
    f = LowPass2(0.005, DT, initial=2.5)
    assert float(f.y) == 2.5
    for _ in range(50):
        assert float(f(2.5)) == pytest.approx(2.5, rel=1e-14)
    f.reset(-1.0)
    for _ in range(50):
        assert float(f(-1.0)) == pytest.approx(-1.0, rel=1e-14)


def test_elementwise_on_3x3() -> None:
    T = 0.005
    rng = np.random.default_rng(1)
    x0 = rng.normal(size=(3, 3))
    u = rng.normal(size=(60, 3, 3))
    f = LowPass2(T, DT, shape=(3, 3), initial=x0)
    y = np.array([f(x).copy() for x in u])
    for i in range(3):
        for j in range(3):
            g = LowPass2(T, DT, initial=x0[i, j])
            np.testing.assert_allclose(y[:, i, j], [float(g(x)) for x in u[:, i, j]], rtol=1e-13, atol=1e-14)


def test_invalid_time_constant() -> None:
    with pytest.raises(ValueError):
        LowPass2(0.0, DT)
    with pytest.raises(ValueError):
        LowPass2(0.005, -DT)


def test_scalar_filter_is_identical_to_0d_filter() -> None:
    """ScalarLowPass2 runs the 0-d LowPass2 recursion in Python floats: bit-identical outputs."""
    from controllers.lowpass import ScalarLowPass2

    rng = np.random.default_rng(7)
    f, g = LowPass2(0.02, DT, initial=0.3), ScalarLowPass2(0.02, DT, initial=0.3)
    for u in rng.normal(size=500):
        assert float(f(u)) == g(u)
    f.reset(-1.5)
    g.reset(-1.5)
    assert float(f(2.0)) == g(2.0)


def _array_recursion(T: float, x0: np.ndarray, u: np.ndarray) -> list[np.ndarray]:
    """The DF-II transposed recursion of LowPass2 as numpy array operations (its form before the float rewrite)."""
    (b0, b1, b2), (_, a1, a2) = bilinear_coefficients(T, DT)
    z2 = (b2 - a2) * x0
    z1 = (b1 - a1) * x0 + z2
    out = []
    for x in u:
        y = b0 * x + z1
        z1 = b1 * x - a1 * y + z2
        z2 = b2 * x - a2 * y
        out.append(y)
    return out


@pytest.mark.parametrize("shape", [(), (3,), (3, 3)])
def test_float_recursion_is_identical_to_the_array_recursion(shape) -> None:
    """LowPass2 runs its recursion on Python floats: bit-identical to the same recursion on arrays, also after a
    reset, and every output is a new array."""
    rng = np.random.default_rng(11)
    x0, u = rng.normal(size=shape), rng.normal(size=(200, *shape))
    f = LowPass2(0.003, DT, shape=shape, initial=x0)
    outs = [f(x) for x in u]
    for y, r in zip(outs, _array_recursion(0.003, x0, u)):
        assert np.shape(y) == shape and np.array_equal(y, r)
    if shape:
        assert len({id(y) for y in outs}) == len(outs)
    f.reset(0.5)
    for y, r in zip([f(x) for x in u[:20]], _array_recursion(0.003, np.full(shape, 0.5), u[:20])):
        assert np.array_equal(y, r)
