"""Joint-level SEA torque controller of Fig. 2 (lower right) and its gain scheduling, Sec. IV-A.

Each of Hume's six DSPs closes a torque loop on the spring-deflection torque τ_s of its series-elastic actuator:

    τ_m = β τ_des + K_P (τ_des - τ_s) + K_I ∫(τ_des - τ_s) dt - B_m (θ̇_m - γ q̇)

(feed-forward β + proportional torque feedback + integral + motor-velocity feedback, the structure of the passive
SEA torque controllers of [38] and [2]). We calibrate the stance loop to Fig. 7, the only torque-tracking figure of
the paper: "around 20 N m of torque tracking error" on a stance knee commanded to -60 N m. A pure torque feedback
(β = 0) with K_P = 2 leaves exactly 60/(1 + 2) = 20 N m at steady state; with β = 1 the error would be friction
only, a few N m. With γ = 0 the damping is pure motor-velocity feedback; in our plant that
makes every swing-leg torque lag by B_m q̇ / (1 + K_P) (several N m at swing speeds, more than the swing torques
themselves), so the default γ = 1 damps the spring-deflection rate θ̇_m - q̇ instead (a torque-rate feedback). τ_m is the motor torque reflected to the joint side, θ̇_m the motor velocity
reflected to the joint side. Sec. IV-A schedules the gains by the joint's load: stance-leg hip and knee joints run
proportional + motor-velocity feedback only (integral OFF, the detuned loops that make feed-forward internal forces
miss); swing-leg joints switch the integral ON to overcome friction and stiction; the abduction joints keep a
small integral in stance too (Table I lists K_I,τ = 0.15 there).

Units: Table I prints K_P,τ in "N m rad s^-1" (2.84 ... 58.57) and K_I,τ (0 ... 6.85) in the DSPs' own units,
which depend on the unpublished motor, gear and spring constants of Hume's actuators. They cannot be transferred
to a model whose actuator constants differ, so this module keeps Table I's STRUCTURE (which joints, stance vs
swing, integral on/off, swing gains above stance gains, per-leg asymmetry not reproduced) with dimensionless K_P
and K_I in [1/s] chosen for the SEA plant of app/hume_sim.py, and records Table I's numbers in the docs.
Swing gains keep Table I's swing/stance ratios (hip x1.36, knee x2.26, abduction x1.09).

See also: app/hume_sim.py (the SEA plant this runs in, every physics substep).
"""
from __future__ import annotations

import numpy as np

from controllers.params import Param

SECTION = "Joint torque control (Sec. IV-A, Table I)"
JOINT_CLASSES = ("abduction", "hip", "knee")
CLASS_OF_JOINT = np.array([0, 1, 2, 0, 1, 2])  # HUME_JOINTS -> JOINT_CLASSES

# Table I (DSP units), kept for reference: stance K_P,τ abduction 2.84, hip 43, knee 22; K_I,τ 0.15, 0, 0.
# Swing K_P,τ abduction 3.09, hip 58.57 (R) / 32.70 (L), knee 49.75 (R) / 26.1 (L); K_I,τ 0.19, 5.86/3.48, 6.85/4.15.
PARAMS: list[Param] = [
    Param("joint.feedforward", 0.0, 0.0, 1.0, "1", "β", "Fig. 2", SECTION,
          "feed-forward share of τ_des in the motor command (0: pure torque feedback, which with K_P = 2 gives the "
          "~20 N m stance error at 60 N m of Fig. 7)"),
    Param("joint.kp_stance_abduction", 2.0, 0.0, 20.0, "1", "K_P,τ", "Fig. 2", SECTION,
          "stance abduction torque P gain (Table I: 2.84 DSP units)"),
    Param("joint.kp_stance_hip", 3.0, 0.0, 20.0, "1", "K_P,τ", "Fig. 2", SECTION,
          "stance hip torque P gain (Table I: 43 DSP units)"),
    Param("joint.kp_stance_knee", 2.0, 0.0, 20.0, "1", "K_P,τ", "Fig. 2", SECTION,
          "stance knee torque P gain (Table I: 22 DSP units; Fig. 7: ~20 N m error at 60 N m)"),
    Param("joint.ki_stance_abduction", 47.0, 0.0, 500.0, "1/s", "K_I,τ", "Fig. 2", SECTION,
          "stance abduction torque integral gain (Table I: 0.15, nonzero: 0.79 x the swing value)"),
    Param("joint.ki_stance_hip", 0.0, 0.0, 500.0, "1/s", "K_I,τ", "Sec. IV-A", SECTION,
          "stance hip torque integral gain: OFF in stance (Table I: 0)"),
    Param("joint.ki_stance_knee", 0.0, 0.0, 500.0, "1/s", "K_I,τ", "Sec. IV-A", SECTION,
          "stance knee torque integral gain: OFF in stance (Table I: 0)"),
    Param("joint.kp_swing_abduction", 2.2, 0.0, 20.0, "1", "K_P,τ", "Fig. 2", SECTION,
          "swing abduction torque P gain (Table I: 3.09, x1.09 of stance)"),
    Param("joint.kp_swing_hip", 4.0, 0.0, 20.0, "1", "K_P,τ", "Fig. 2", SECTION,
          "swing hip torque P gain (Table I: 58.57 R / 32.70 L, x1.36 of stance)"),
    Param("joint.kp_swing_knee", 4.5, 0.0, 20.0, "1", "K_P,τ", "Fig. 2", SECTION,
          "swing knee torque P gain (Table I: 49.75 R / 26.1 L, x2.26 of stance)"),
    Param("joint.ki_swing_abduction", 60.0, 0.0, 500.0, "1/s", "K_I,τ", "Sec. IV-A", SECTION,
          "swing abduction torque integral gain: ON in swing (Table I: 0.19)"),
    Param("joint.ki_swing_hip", 100.0, 0.0, 500.0, "1/s", "K_I,τ", "Sec. IV-A", SECTION,
          "swing hip torque integral gain: ON in swing (Table I: 5.86 R / 3.48 L)"),
    Param("joint.ki_swing_knee", 100.0, 0.0, 500.0, "1/s", "K_I,τ", "Sec. IV-A", SECTION,
          "swing knee torque integral gain: ON in swing (Table I: 6.85 R / 4.15 L)"),
    Param("joint.motor_damping", 12.0, 0.0, 100.0, "N m s/rad", "B_m", "Sec. IV-A", SECTION,
          "motor-velocity feedback gain (joint side): damps the SEA resonance (ζ ≈ 0.35 at K_P = 2)"),
    Param("joint.damping_joint_comp", 1.0, 0.0, 1.0, "1", "γ", "Sec. IV-A", SECTION,
          "motor-velocity feedback acts on θ̇_m - γ q̇: γ = 0 pure motor velocity, 1 spring-deflection rate (default)"),
    Param("joint.integral_limit", 20.0, 0.0, 200.0, "N m", "", "Fig. 2", SECTION,
          "anti-windup bound of K_I ∫e per joint"),
]


class SeaTorqueController:
    """The six joint torque loops. `motor_torque` is called at every physics substep (the DSP rate).

    Attributes:
        integral: (6,) ∫(τ_des - τ_s) dt in [N m s] (kept as Python floats between substeps, see `motor_torque`).
    """

    def __init__(self, values: dict[str, float]):
        self.values = values
        self._integral = [0.0] * 6
        # registry names of (K_P, K_I) per joint for stance and swing, formatted once rather than at every tick
        self._gain_names = [tuple(f"joint.{g}_{mode}_{JOINT_CLASSES[c]}" for mode in ("stance", "swing")
                                  for g in ("kp", "ki")) for c in CLASS_OF_JOINT]

    @property
    def integral(self) -> np.ndarray:
        return np.array(self._integral)

    def gains(self, stance: np.ndarray) -> tuple[list[float], list[float]]:
        """(K_P, K_I) of the six joints for the stance mask (6,) bool: the gain schedule of Sec. IV-A, as two lists
        of Python floats (the form `motor_torque` takes)."""
        p = self.values
        kp, ki = [], []
        for (kp_st, ki_st, kp_sw, ki_sw), st in zip(self._gain_names, stance.tolist()):
            kp.append(float(p[kp_st] if st else p[kp_sw]))
            ki.append(float(p[ki_st] if st else p[ki_sw]))
        return kp, ki

    def reset(self) -> None:
        self._integral = [0.0] * 6

    def motor_torque(self, tau_des: list[float], tau_spring: list[float], motor_vel: list[float],
                     joint_vel: list[float], kp: list[float], ki: list[float], dt: float) -> list[float]:
        """τ_m [N m] of the module docstring for one DSP sample of length dt [s]: six Python floats per argument
        (joint side), called at every physics substep by the sim adapter.

        Anti-windup: the integral is bounded so that |K_I ∫e| <= joint.integral_limit, and it is cleared on joints
        whose K_I is off (stance hip and knee).
        """
        p = self.values
        lim, comp = p["joint.integral_limit"], p["joint.damping_joint_comp"]
        ff, damping = p["joint.feedforward"], p["joint.motor_damping"]
        # Python floats per joint: numpy's per-call overhead dominates for 6-vectors, and this runs at every
        # physics substep. The same IEEE operations in the same order as the array form
        #   e = τ_des − τ_s;  I ← clip(I + e dt, ±lim / max(K_I, 1e-9)) · [K_I > 0];
        #   τ_m = ff τ_des + K_P e + K_I I − d (ω_m − comp q̇).
        tau, integral = [], []
        for td, ts, wm, wq, kpj, kij, ij in zip(tau_des, tau_spring, motor_vel, joint_vel, kp, ki, self._integral):
            e = td - ts
            # min(max(x, -bound), bound) and max(kij, 1e-9) written out as the builtins evaluate them (their calls
            # cost more than the comparisons)
            bound = lim / (1e-9 if 1e-9 > kij else kij)
            ij = ij + e * dt
            ij = -bound if -bound > ij else ij
            ij = (bound if bound < ij else ij) * (1.0 if kij > 0.0 else 0.0)
            integral.append(ij)
            tau.append(ff * td + kpj * e + kij * ij - damping * (wm - comp * wq))
        self._integral = integral
        return tau
