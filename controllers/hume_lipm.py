"""Closed-form stability analysis of the velocity-reversal planner on the LIPM: Sec. V-B, eqs (11)-(25).

LIPM (11) ẍ = (g/h)(x - x_p), solution (12), step-to-step map (13)-(15) X_{k+1} = A X_k + B x_{p,k} with
X = [x, ẋ] at the instant the feet switch, the velocity-reversal footstep (16)-(17) and the goal-biased law (18).
The closed loop (19)-(21) is X_{k+1} = A' X_k with A' = A + B K.

Sign slip in (18) and (22)/(24): as printed, x_p = κ x_d + (1 - κ) x + ω^-1 coth(ω t') ẋ puts the foot BEHIND the
CoM when the CoM is ahead of the goal, which pushes it further away: with Table II's κ = 0.4 one eigenvalue of the
printed A' is about 1.3 (unstable) for every h in [0.8, 1.1] m and T in [0.3, 0.4] s. The stabilising bias is
x_p = x + κ (x - x_d) + ω^-1 coth(ω t') ẋ, i.e. (18) with κ -> -κ, which gives
    A'11 = 1 + κ - κ cosh(ωT),  A'21 = -κ ω sinh(ωT)   ((22), (24) with κ -> -κ; (23), (25) unchanged).
Independent check: with this sign, Table II's (κ, t') = (0.4, 0.185 s) reproduce its λ_x = (0.7, -0.88) exactly at
h = 0.962 m, T = 0.353 s (transition + lift + land + transition + dual support of Table II = 0.359 s), and
(0.4, 0.18 s) reproduce λ_y = (0.69, -0.81) at h = 0.864 m, T = 0.334 s (tests/test_hume_lipm.py). Footlab's κ is
therefore the magnitude of the bias, with the stabilising sign; `paper_sign=True` evaluates (22)-(25) as printed.
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

GRAVITY = 9.81


class LipmAnalysis(NamedTuple):
    """A' of (21) and its eigenvalues for the inputs it was computed from."""

    A_prime: np.ndarray  # (2, 2)
    eigvals: np.ndarray  # (2,) complex
    eig_abs: np.ndarray  # (2,) |eig|, sorted descending
    com_height_m: float
    step_period_s: float
    kappa: float
    t_prime: float


def step_matrices(h: float, T: float, g: float = GRAVITY) -> tuple[np.ndarray, np.ndarray]:
    """(A (2, 2), B (2,)) of (14)-(15) for CoM height h [m] and step period T [s]."""
    w = np.sqrt(g / h)
    c, s = np.cosh(w * T), np.sinh(w * T)
    return np.array([[c, s / w], [w * s, c]]), np.array([1.0 - c, -w * s])


def footstep_gain(h: float, t_prime: float, kappa: float, g: float = GRAVITY, paper_sign: bool = False) -> np.ndarray:
    """K of (20): x_p = K X + (bias) x_d. With the stabilising sign, K = [1 + κ, ω^-1 coth(ω t')]."""
    w = np.sqrt(g / h)
    k1 = (1.0 - kappa) if paper_sign else (1.0 + kappa)
    return np.array([k1, 1.0 / (w * np.tanh(w * t_prime))])


def footstep(x: float, xd: float, x_goal: float, h: float, t_prime: float, kappa: float,
             g: float = GRAVITY) -> float:
    """The LIPM footstep (17)/(18) (stabilising sign): x + κ (x - x_goal) + ω^-1 coth(ω t') ẋ."""
    w = np.sqrt(g / h)
    return x + kappa * (x - x_goal) + xd / (w * np.tanh(w * t_prime))


def analyse(h: float, T: float, t_prime: float, kappa: float, g: float = GRAVITY,
            paper_sign: bool = False) -> LipmAnalysis:
    """A' (21)-(25) and its eigenvalues for CoM height h [m], step period T [s], t' [s] and κ [1]."""
    if h <= 0 or T <= 0 or t_prime <= 0:
        raise ValueError(f"h, T and t' must be positive, got {h}, {T}, {t_prime}")
    w = np.sqrt(g / h)
    c, s = np.cosh(w * T), np.sinh(w * T)
    coth = 1.0 / np.tanh(w * t_prime)
    k = kappa if paper_sign else -kappa
    Ap = np.array([
        [1.0 - k + k * c, (s + (1.0 - c) * coth) / w],  # (22), (23)
        [k * w * s, c - s * coth],  # (24), (25)
    ])
    ev = np.linalg.eigvals(Ap)
    return LipmAnalysis(Ap, ev, np.sort(np.abs(ev))[::-1], float(h), float(T), float(kappa), float(t_prime))
