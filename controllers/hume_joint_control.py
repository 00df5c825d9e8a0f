"""Joint-level SEA torque controller of Fig. 2 (lower right) and its gain scheduling, Sec. IV-A.

Each of Hume's six DSPs closes a torque loop on the spring-deflection torque τ_s of its series-elastic actuator:

    τ_m = τ_des + K_P (τ_des - τ_s) + K_I ∫(τ_des - τ_s) dt - B_m θ̇_m

(feed-forward + proportional torque feedback + integral + motor-velocity feedback, the structure of the passive SEA
torque controllers of [38] and [2]). τ_m is the motor torque reflected to the joint side, θ̇_m the motor velocity
reflected to the joint side. Sec. IV-A schedules the gains by the joint's load: stance-leg hip and knee joints run
proportional + motor-velocity feedback only (integral OFF, the detuned loops that make feed-forward internal forces
miss); swing-leg joints switch the integral ON to overcome friction and stiction; the abduction joints keep a
small integral in stance too (Table I lists K_I,τ = 0.15 there).

Units: Table I prints K_P,τ in "N m rad s^-1" (2.84 ... 58.57) and K_I,τ (0 ... 6.85) in the DSPs' own units,
which depend on the unpublished motor, gear and spring constants of Hume's actuators. They cannot be transferred
to a model whose actuator constants differ, so this module keeps Table I's STRUCTURE (which joints, stance vs
swing, integral on/off, swing gains above stance gains, per-leg asymmetry not reproduced) with dimensionless K_P
and K_I in [1/s] chosen for the SEA plant of app/hume_sim.py, and records Table I's numbers in the docs.
The defaults detune the stance loops to a torque bandwidth of about 10 Hz, as in Fig. 7's ~20 N m stance errors.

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
    Param("joint.kp_stance_abduction", 1.0, 0.0, 20.0, "1", "K_P,τ", "Fig. 2", SECTION,
          "stance abduction torque P gain (Table I: 2.84 DSP units)"),
    Param("joint.kp_stance_hip", 1.0, 0.0, 20.0, "1", "K_P,τ", "Fig. 2", SECTION,
          "stance hip torque P gain (Table I: 43 DSP units)"),
    Param("joint.kp_stance_knee", 1.0, 0.0, 20.0, "1", "K_P,τ", "Fig. 2", SECTION,
          "stance knee torque P gain (Table I: 22 DSP units)"),
    Param("joint.ki_stance_abduction", 10.0, 0.0, 200.0, "1/s", "K_I,τ", "Fig. 2", SECTION,
          "stance abduction torque integral gain (Table I: 0.15, nonzero)"),
    Param("joint.ki_stance_hip", 0.0, 0.0, 200.0, "1/s", "K_I,τ", "Sec. IV-A", SECTION,
          "stance hip torque integral gain: OFF in stance (Table I: 0)"),
    Param("joint.ki_stance_knee", 0.0, 0.0, 200.0, "1/s", "K_I,τ", "Sec. IV-A", SECTION,
          "stance knee torque integral gain: OFF in stance (Table I: 0)"),
    Param("joint.kp_swing_abduction", 2.0, 0.0, 20.0, "1", "K_P,τ", "Fig. 2", SECTION,
          "swing abduction torque P gain (Table I: 3.09)"),
    Param("joint.kp_swing_hip", 2.0, 0.0, 20.0, "1", "K_P,τ", "Fig. 2", SECTION,
          "swing hip torque P gain (Table I: 58.57 R / 32.70 L)"),
    Param("joint.kp_swing_knee", 2.0, 0.0, 20.0, "1", "K_P,τ", "Fig. 2", SECTION,
          "swing knee torque P gain (Table I: 49.75 R / 26.1 L)"),
    Param("joint.ki_swing_abduction", 30.0, 0.0, 200.0, "1/s", "K_I,τ", "Sec. IV-A", SECTION,
          "swing abduction torque integral gain: ON in swing (Table I: 0.19)"),
    Param("joint.ki_swing_hip", 30.0, 0.0, 200.0, "1/s", "K_I,τ", "Sec. IV-A", SECTION,
          "swing hip torque integral gain: ON in swing (Table I: 5.86 R / 3.48 L)"),
    Param("joint.ki_swing_knee", 30.0, 0.0, 200.0, "1/s", "K_I,τ", "Sec. IV-A", SECTION,
          "swing knee torque integral gain: ON in swing (Table I: 6.85 R / 4.15 L)"),
    Param("joint.motor_damping", 5.0, 0.0, 50.0, "N m s/rad", "B_m", "Sec. IV-A", SECTION,
          "motor-velocity feedback gain (joint side): damps the SEA resonance"),
    Param("joint.integral_limit", 20.0, 0.0, 200.0, "N m", "", "Fig. 2", SECTION,
          "anti-windup bound of K_I ∫e per joint"),
]


class SeaTorqueController:
    """The six joint torque loops. `motor_torque` is called at every physics substep (the DSP rate).

    Attributes:
        integral: (6,) ∫(τ_des - τ_s) dt in [N m s].
    """

    def __init__(self, values: dict[str, float]):
        self.values = values
        self.integral = np.zeros(6)
        self._stance_prev = np.ones(6, bool)

    def gains(self, stance: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(K_P (6,), K_I (6,)) for the stance mask (6,) bool: the gain schedule of Sec. IV-A."""
        p = self.values
        kp = np.empty(6)
        ki = np.empty(6)
        for j in range(6):
            c = JOINT_CLASSES[CLASS_OF_JOINT[j]]
            mode = "stance" if stance[j] else "swing"
            kp[j] = p[f"joint.kp_{mode}_{c}"]
            ki[j] = p[f"joint.ki_{mode}_{c}"]
        return kp, ki

    def reset(self) -> None:
        self.integral[:] = 0.0

    def motor_torque(self, tau_des: np.ndarray, tau_spring: np.ndarray, motor_vel: np.ndarray,
                     stance: np.ndarray, kp: np.ndarray, ki: np.ndarray, dt: float) -> np.ndarray:
        """τ_m of the module docstring for one DSP sample of length dt [s]. All (6,), joint side."""
        e = tau_des - tau_spring
        self.integral += np.where(ki > 0.0, e * dt, 0.0)
        lim = self.values["joint.integral_limit"]
        i_term = np.clip(ki * self.integral, -lim, lim)
        # anti-windup: hold the integrator where its term saturates, and forget it where K_I is off
        self.integral = np.where(ki > 0.0, i_term / np.maximum(ki, 1e-12), 0.0)
        return tau_des + kp * e + i_term - self.values["joint.motor_damping"] * motor_vel
