"""Sensor-based internal-force feedback, Sec. IV-B (4)-(5), and the contact-switching transition, Sec. III-D (1)-(2).

(5) F_int,act = W_int [J̄_s^T (U^T τ_sensor - b - g) + Λ_s J̇_s q̇]: the reaction forces that the MEASURED SEA
spring torques imply under the dual-contact hypothesis (second row of (30)), projected by W_int (6)-(9).
(4) adds K_F (F_int,ref - F_int,act) to the internal-force command of (43). K_F = 0 is feed-forward internal-force
control (the paper's "ref", Fig. 9); K_F > 0 closes the loop (Fig. 8).

(1)-(2): during a transition the single-contact controller adds f_trans = w f_dual->single to the transitioning
foot's task force, where f_dual->single = S_dual->single F_r(τ_dual) is the force that foot would carry under the
dual-contact controller's torques τ_dual, and w ramps linearly 1 -> 0 after a lift-off decision and 0 -> 1 before
dual support, over the transition time. As in the paper, τ_dual and f_dual->single are computed once per transition
(at its start) and reused. S_dual->single selects the transitioning foot's 3 rows of F_r: a force the foot exerts on
the environment is exactly the task force of that foot's position task in (35) (same point, same axes).
"""
from __future__ import annotations

import numpy as np

from controllers import hume_wbosc as wb
from controllers.hume_model import HumeModel
from controllers.params import Param

SECTION = "Internal force (Sec. IV-B, Sec. VI-B)"

PARAMS: list[Param] = [
    Param("internal.feedback", 1.0, 0.0, 1.0, "1", "", "(4)", SECTION,
          "sensor-based internal-force feedback on (1) or feed-forward only (0; Fig. 9)", kind="bool"),
    Param("internal.k_f", 2.0, 0.0, 20.0, "1", "K_F", "(4)", SECTION, "proportional internal-force feedback gain"),
    Param("internal.filter_hz", 40.0, 1.0, 500.0, "Hz", "", "(5)", SECTION,
          "first-order low-pass on F_int,act (the spring-torque signals are noisy)"),
]


def measured_internal_force(cd: wb.ConstrainedDynamics, hm: HumeModel, W: np.ndarray,
                            tau_sensor: np.ndarray) -> float:
    """F_int,act of (5) from the SEA spring torques tau_sensor (6,) [N m]."""
    return float(W[0] @ wb.reaction_forces(cd, hm, tau_sensor))


def internal_force_command(F_ref: float, F_act: float, k_f: float, feedback: bool) -> float:
    """The bracket of (4) without the model terms: F_ref + K_F (F_ref - F_act) (feedback) or F_ref."""
    return F_ref + (k_f * (F_ref - F_act) if feedback else 0.0)


def dual_to_single_force(cd_dual: wb.ConstrainedDynamics, hm: HumeModel, tau_dual: np.ndarray, foot: int) -> np.ndarray:
    """f_dual->single of (2): the dual-support reaction force of the transitioning `foot` (0 R, 1 L). (3,)"""
    Fr = wb.reaction_forces(cd_dual, hm, tau_dual)
    i = cd_dual.feet.index(foot)
    return Fr[3 * i: 3 * i + 3].copy()


def transition_weight(elapsed: float, duration: float, rising: bool) -> float:
    """w of Sec. III-D: linear in time, 0 -> 1 (rising, before dual support) or 1 -> 0 (after lift-off)."""
    s = 1.0 if duration <= 0 else min(max(elapsed / duration, 0.0), 1.0)
    return s if rising else 1.0 - s


class FirstOrderLowPass:
    """y' = 2π f_c (u - y), exact discretisation; scalar."""

    def __init__(self, f_c: float, dt: float, y0: float = 0.0):
        self.a = 1.0 - np.exp(-2.0 * np.pi * f_c * dt)
        self.y = y0
        self.primed = False

    def __call__(self, u: float) -> float:
        if not self.primed:
            self.y, self.primed = u, True
        else:
            self.y += self.a * (u - self.y)
        return self.y
