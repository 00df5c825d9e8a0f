"""Hybrid position/force control, eqs (2)-(10), with the static full-contact model U, eq. (13).

Section "Hybrid position/force control" of Sygulla & Rixen (2020) (after Sygulla et al. 2017). Per foot f the
force-controlled coordinates are  w_f = S_f w_mod = [sin γx, sin γy, z_TCP − z_c]  (4), in the torso frame T, and
the wrench λ_f = [T_x, T_y, F_z] about the TCP (7). Per tick:

    ẇ_f,λ = V (λ̇_f,d + (λ_f,d − λ_f)/δ),  V = U^-1                                   (8), from (6)
    ẇ_f,x = K_x [S_f(w_id − w_mod) + diag(0,0,1) S_f̄(w_mod − w_id)]                  (10), extends (9)
    Δẇ_f  = b_f ẇ_f,λ + (1 − b_f) ẇ_f,x                                               (5)
    Δw_f  = ∫ Δẇ_f dt,  w_mod = w_id + Δw                                           (2), (3)

Extra velocity terms of the other methods (early-contact feed-forward (11), CoM acceleration (26)) are added by
the caller through `extra`. The partial-foothold method replaces V by V_full + g_p (V_f(t) − V_full) (21).
"""
from __future__ import annotations

import math

import numpy as np

from controllers.params import Param

SECTION = "Hybrid position/force control"
PARAMS = [
    Param("hybrid.delta", 0.032, 0.02, 0.06, "s", "δ", "(6), (8)", SECTION, "force error time constant"),
    Param("hybrid.K_x", 10.0, 2.0, 30.0, "1/s", "K_x", "(9), (10)", SECTION, "position-control gain in swing"),
    Param("hybrid.c_z", 1.65e7, 1.0e7, 5.0e7, "N/m^3", "c_z", "(13)", SECTION,
          "stiffness per contact area of the foot as the force control moves it: the ground (4.09e7 alone) in "
          "series with the leg's joint servos, measured 1.64e7 (python -m app.calibration)"),
    Param("hybrid.t_blend", 0.04, 0.02, 0.1, "s", "", "b_f in (5)", SECTION,
          "ramp time of b_f after the planned touchdown and around the planned lift-off"),
    Param("hybrid.blend_out_after_liftoff", 0.0, 0.0, 1.0, "1", "", "b_f in (5)", SECTION,
          "on: b_f falls to 0 over t_blend after the planned lift-off (position control (9)-(10) takes over "
          "once the foot is in the air); off: over t_blend before it, while the foot is still planned on the "
          "ground", kind="bool"),
    Param("hybrid.release_load", 100.0, 0.0, 300.0, "N", "", "b_f in (5)", SECTION,
          "a foot blending out of force control (around its planned lift-off) stays force-controlled while it "
          "carries more than this, and blends out over t_blend once it carries less (default: F_ec,th, the "
          "early-contact method's load of a foot in contact; 0: off, b_f by the plan's time alone)"),
    Param("hybrid.max_tilt", 0.25, 0.1, 0.4, "1", "", "(4)", SECTION,
          "limit on |sin γ| of the force-controlled foot tilt (kinematic safety)"),
    Param("hybrid.max_dz", 0.10, 0.04, 0.15, "m", "", "(4)", SECTION,
          "limit on |Δ(z_TCP − z_c)| of the force-controlled height (kinematic safety)"),
]


def at_limit(value: float, limit: float) -> bool:
    """A force-control modification held at its kinematic limit (`hybrid.max_tilt`, `hybrid.max_dz`): the clip in
    `HybridControl.step` sets it to ±limit exactly (1e-12 for the float compare)."""
    return abs(value) >= limit - 1e-12


def held_heights(dw: np.ndarray, lim_z: float) -> tuple[float, float]:
    """Per foot (left, right), the sign of the `hybrid.max_dz` limit its height modification Δz = dw[f, 2] sits at
    (`at_limit`: +1 or -1), 0.0 where it is free: what the CoM-acceleration integrator must not wind up against."""
    zl, zr = float(dw[0, 2]), float(dw[1, 2])
    return (math.copysign(1.0, zl) if at_limit(zl, lim_z) else 0.0,
            math.copysign(1.0, zr) if at_limit(zr, lim_z) else 0.0)


class HybridControl:
    """State: Δw (2, 3), the integrated modifications of both feet; λ_d of the previous tick for λ̇_d."""

    def __init__(self, dt: float):
        self.dt = dt
        self.dw = np.zeros((2, 3))
        self.dw_dot = np.zeros((2, 3))
        self.w_dot_lambda = np.zeros((2, 3))
        self.force_error = np.zeros((2, 3))
        self._lam_d_prev: np.ndarray | None = None
        self._dw_flat = self.dw.reshape(6)  # view
        self._rate, self._wdl = np.zeros((2, 3, 1)), np.zeros((2, 3, 1))  # matmul operand and result of (8)
        self._rate2, self._wdl2 = self._rate[:, :, 0], self._wdl[:, :, 0]  # their (2, 3) views

    def reset(self) -> None:
        self.dw[:] = 0.0
        self._lam_d_prev = None

    def step(self, p: dict, lam_d: np.ndarray, lam: np.ndarray, b: np.ndarray, V: np.ndarray,
             lam_d_ff: np.ndarray, extra: np.ndarray | None = None,
             extra_lambda: np.ndarray | None = None) -> np.ndarray:
        """Advance one tick. Returns Δw (2, 3).

        Args:
            lam_d, lam: (2, 3) desired and measured wrenches [T_x, T_y, F_z].
            b: (2,) blending factors; V: (2, 3, 3) inverse contact models.
            lam_d_ff: (2, 3) the planned (feed-forward) part of λ_f,d, whose finite difference is λ̇_f,d in (8).
                Our choice: differentiating the full λ_f,d would differentiate the balance feedback (1) too, a
                D-term on measured inclination rates, which shook the stiff position-controlled feet in
                simulation; the paper does not say how λ̇_f,d is obtained.
            extra: (2, 3) velocity terms added to Δẇ outside the blend: the early-contact feed-forward (11).
            extra_lambda: (2, 3) terms added to the force-control output ẇ_f,λ before the blend (5): the CoM
                acceleration term (26) ("added to the force-control output (8)").
        """
        prev = lam_d_ff if self._lam_d_prev is None else self._lam_d_prev
        self.lambda_d_dot = (lam_d_ff - prev) * (1.0 / self.dt)
        self._lam_d_prev = lam_d_ff.copy()
        self.force_error = lam_d - lam
        rate = self._rate2  # λ̇_f,d + (λ_f,d − λ_f)/δ, a view of the (2, 3, 1) matmul operand
        np.multiply(self.force_error, 1.0 / p["hybrid.delta"], out=rate)
        np.add(self.lambda_d_dot, rate, out=rate)
        np.matmul(V, self._rate, out=self._wdl)  # (8), or (21) with the blended V
        wdl = self._wdl2
        if extra_lambda is not None:
            wdl += extra_lambda  # (26)
        self.w_dot_lambda = wdl
        # The rest on the six entries as Python floats (numpy's per-call overhead dominates at this size).
        kx, dt = p["hybrid.K_x"], self.dt
        (a0, a1, a2), (c0, c1, c2) = self.dw.tolist()
        # (9): ẇ_x = K_x (w_id − w_mod) = −K_x Δw; (10): z also follows the other foot's height modification.
        wx = ((a0 * -kx, a1 * -kx, a2 * -kx + kx * c2), (c0 * -kx, c1 * -kx, c2 * -kx + kx * a2))
        x0, x1, x2, x3, x4, x5 = wx[0] + wx[1]
        (w0, w1, w2), (w3, w4, w5) = wdl.tolist()
        # No feed-forward: add −0.0, the exact additive identity (x + −0.0 == x bit for bit, also for x = −0.0).
        (e0, e1, e2), (e3, e4, e5) = ((-0.0,) * 3,) * 2 if extra is None else extra.tolist()
        b0, b1 = b.tolist()
        # (5): Δẇ = b ẇ_λ + (1 − b) ẇ_x, written ẇ_x + b (ẇ_λ − ẇ_x); plus the feed-forward (11).
        d0, d1, d2 = x0 + b0 * (w0 - x0) + e0, x1 + b0 * (w1 - x1) + e1, x2 + b0 * (w2 - x2) + e2
        d3, d4, d5 = x3 + b1 * (w3 - x3) + e3, x4 + b1 * (w4 - x4) + e4, x5 + b1 * (w5 - x5) + e5
        self.dw_dot = np.array([[d0, d1, d2], [d3, d4, d5]])  # a new array every tick (signals keep it)
        flat = [a0 + d0 * dt, a1 + d1 * dt, a2 + d2 * dt, c0 + d3 * dt, c1 + d4 * dt, c2 + d5 * dt]  # (2), (3)
        self._dw_flat[:] = flat
        lim_t, lim_z = p["hybrid.max_tilt"], p["hybrid.max_dz"]
        dw = self.dw
        if max(max(flat), -min(flat)) > min(lim_t, lim_z):  # cheap test first, then the exact limits
            np.clip(dw[:, :2], -lim_t, lim_t, out=dw[:, :2])
            np.clip(dw[:, 2], -lim_z, lim_z, out=dw[:, 2])
            # A coordinate held at its limit does not move on: its rate outward is 0, so the IK's velocity
            # target agrees with the clipped position (found in review: it had kept pushing past the limit,
            # which the IK's position feedback then pulled back).
            dd = self.dw_dot
            for f in range(2):
                for j in range(3):
                    v = float(dw[f, j])
                    if at_limit(v, lim_t if j < 2 else lim_z) and dd[f, j] * v > 0.0:
                        dd[f, j] = 0.0
        return self.dw
