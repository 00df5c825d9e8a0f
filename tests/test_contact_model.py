"""Tests for controllers/contact_model.py: eq. (13) against numeric integration of the pressure field,
eqs. (18)-(19) against scipy's dblquad, eq. (1A) against numpy's inverse for all 15 pad combinations.

Not tested here: the estimation pipeline (tests/test_partial_footholds.py).
"""
from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.integrate import dblquad

from controllers.contact_model import (
    ContactGeometry, PadLayout, code_to_pads, contact_geometry, full_contact, inverse_stiffness_closed_form,
    pads_to_code, stiffness_matrix, v_full,
)

C_Z = 4.1e7  # [N/m^3]
LAYOUT = PadLayout.default()
CODES = range(1, 16)


def _assert_close(actual: np.ndarray, desired: np.ndarray, rtol: float = 1e-9) -> None:
    """Element-wise closeness relative to the matrix scale (exact zeros come out as round-off)."""
    np.testing.assert_allclose(actual, desired, rtol=rtol, atol=rtol * np.abs(desired).max())


def _pad_integral(f, layout: PadLayout, closed) -> float:
    """Integral of f(x, y) over the closed pad rectangles, by scipy dblquad."""
    total = 0.0
    for i in np.flatnonzero(closed):
        (cx, cy), (hx, hy) = layout.centres[i], layout.half_sizes[i]
        total += dblquad(lambda y, x: f(x, y), cx - hx, cx + hx, cy - hy, cy + hy)[0]
    return total


@pytest.mark.parametrize("code", CODES)
def test_stiffness_matrix_matches_integrated_pressure(code: int) -> None:
    """lambda = U w equals the integral of p = -c_z (w3 + y sgx - x sgy) for small random poses."""
    closed = code_to_pads(code)
    U = stiffness_matrix(contact_geometry(closed, LAYOUT), C_Z)
    rng = np.random.default_rng(code)
    for _ in range(2):
        w = rng.normal(size=3) * np.array([0.01, 0.01, 0.001])
        p = lambda x, y: -C_Z * (w[2] + y * w[0] - x * w[1])  # noqa: E731  [N/m^2]
        lam = [_pad_integral(lambda x, y: y * p(x, y), LAYOUT, closed),
               _pad_integral(lambda x, y: -x * p(x, y), LAYOUT, closed),
               _pad_integral(p, LAYOUT, closed)]
        np.testing.assert_allclose(U @ w, lam, rtol=1e-9, atol=1e-6)


@pytest.mark.parametrize("code", CODES)
def test_geometry_matches_dblquad(code: int) -> None:
    closed = code_to_pads(code)
    g = contact_geometry(closed, LAYOUT)
    A = _pad_integral(lambda x, y: 1.0, LAYOUT, closed)
    ref = ContactGeometry(A, _pad_integral(lambda x, y: x, LAYOUT, closed) / A,
                          _pad_integral(lambda x, y: y, LAYOUT, closed) / A,
                          _pad_integral(lambda x, y: y * y, LAYOUT, closed),
                          _pad_integral(lambda x, y: x * x, LAYOUT, closed),
                          _pad_integral(lambda x, y: x * y, LAYOUT, closed))
    np.testing.assert_allclose(g, ref, rtol=1e-10, atol=1e-15)


def test_no_pad_closed_means_full_contact() -> None:
    assert contact_geometry([False] * 4, LAYOUT) == full_contact(LAYOUT)
    g = full_contact(LAYOUT)
    assert g.A == pytest.approx(4 * 0.05 * 0.04)
    assert g.rcx == pytest.approx(0.0, abs=1e-15) and g.rcy == pytest.approx(0.0, abs=1e-15)
    assert g.Ixy == pytest.approx(0.0, abs=1e-15)  # symmetric layout


def test_single_pad_includes_its_own_second_moment() -> None:
    g = contact_geometry([False, False, True, False], LAYOUT)  # rear-left pad, centre (-0.085, 0.045)
    a = 0.05 * 0.04
    assert g.Ixx == pytest.approx(a * (0.045**2 + 0.04**2 / 12))
    assert g.Iyy == pytest.approx(a * (0.085**2 + 0.05**2 / 12))
    assert g.Ixy == pytest.approx(a * (-0.085 * 0.045))


@pytest.mark.parametrize("code", [0, *CODES])
def test_closed_form_inverse_matches_numpy(code: int) -> None:
    g = contact_geometry(code_to_pads(code), LAYOUT)
    U = stiffness_matrix(g, C_Z)
    V = inverse_stiffness_closed_form(g, C_Z)
    _assert_close(V, np.linalg.inv(U))
    np.testing.assert_allclose(U @ V, np.eye(3), atol=1e-9)


@pytest.mark.parametrize("code", CODES)
def test_printed_determinant_is_det_over_a_cz2(code: int) -> None:
    """Paper discrepancy: the scalar printed as det(U_f,r) in (1A) equals det(U) / (A c_z^2)."""
    A, rcx, rcy, Ixx, Iyy, Ixy = g = contact_geometry(code_to_pads(code), LAYOUT)
    printed = C_Z * (Ixy**2 - 2 * A * Ixy * rcx * rcy + A * Ixx * rcx**2 + A * Iyy * rcy**2 - Ixx * Iyy)
    det = np.linalg.det(stiffness_matrix(g, C_Z))
    assert det == pytest.approx(A * C_Z**2 * printed, rel=1e-9)
    assert det != pytest.approx(printed, rel=1e-3)


@pytest.mark.parametrize("code", CODES)
def test_u_and_v_symmetric_negative_definite(code: int) -> None:
    g = contact_geometry(code_to_pads(code), LAYOUT)
    for M in (stiffness_matrix(g, C_Z), inverse_stiffness_closed_form(g, C_Z)):
        _assert_close(M, M.T, rtol=1e-12)
        assert np.all(np.linalg.eigvalsh(M) < 0.0)


def test_units_scale_with_length() -> None:
    """Scaling every length by s: U -> S U S with S = diag(s^2, s^2, s) ([N m] rows/cols vs [N] and [m])."""
    s = 1.7
    big = PadLayout(LAYOUT.centres * s, LAYOUT.half_sizes * s)
    S = np.diag([s**2, s**2, s])
    for code in CODES:
        closed = code_to_pads(code)
        U = stiffness_matrix(contact_geometry(closed, LAYOUT), C_Z)
        _assert_close(stiffness_matrix(contact_geometry(closed, big), C_Z), S @ U @ S, rtol=1e-12)
    np.testing.assert_allclose(stiffness_matrix(full_contact(LAYOUT), 2 * C_Z),
                               2 * stiffness_matrix(full_contact(LAYOUT), C_Z))


def test_full_contact_vertical_stiffness_value() -> None:
    """V_full[2, 2] = -1 / (c_z A) in [m/N] for a centred symmetric foot."""
    assert v_full(LAYOUT, C_Z)[2, 2] == pytest.approx(-1.0 / (C_Z * 0.008))


def test_closing_a_pad_increases_v() -> None:
    """V(more pads) - V(fewer pads) is positive definite (the paper's text says V_f-dot < 0 on closing)."""
    for code in CODES:
        for extra in range(4):
            if code >> extra & 1:
                continue
            v_old = inverse_stiffness_closed_form(contact_geometry(code_to_pads(code), LAYOUT), C_Z)
            v_new = inverse_stiffness_closed_form(contact_geometry(code_to_pads(code | 1 << extra), LAYOUT), C_Z)
            assert np.all(np.linalg.eigvalsh(v_new - v_old) > 0.0)


def test_codes_round_trip() -> None:
    for bits in itertools.product([False, True], repeat=4):
        assert code_to_pads(pads_to_code(bits)) == bits
    assert pads_to_code([False, False, True, True]) == 12  # heel only
    assert pads_to_code([True, True, False, False]) == 3  # toe only


def test_invalid_arguments() -> None:
    with pytest.raises(ValueError):
        stiffness_matrix(full_contact(LAYOUT), 0.0)
    with pytest.raises(ValueError):
        PadLayout(np.zeros((3, 2)), np.ones((3, 2)))
    with pytest.raises(ValueError):
        PadLayout(LAYOUT.centres, -LAYOUT.half_sizes)
    with pytest.raises(ValueError):
        contact_geometry([True] * 3, LAYOUT)
    with pytest.raises(ValueError):
        code_to_pads(16)
