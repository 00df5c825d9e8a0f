"""The compound tasks of Sec. VI-A/B and the swing-foot trajectory.

Dual support (Sec. VI-A): x_task = [CoM_z, q_Rz, q_Ry, q_Rx] (height, body yaw, pitch, roll).
Single support: x_task = [CoM_z, q_Ry, q_Rx, foot_x, foot_y, foot_z]: a point foot cannot hold yaw, so yaw is
corrected only in dual support. Disjointed terrain (Sec. VI-B): x_task = [CoM_x, CoM_z, q_Ry, q_Rx].
Body angles are taken in the yaw-aligned frame (roll about its x, pitch about its y), their rates are the world
angular velocity rotated into that frame; the orientation error is the rotation vector log(R_d R^T).

Swing foot (Sec. VI-A): lifting raises the foot to `swing.lift_height` keeping x and y; landing follows a cubic
(3rd-order) polynomial in x, y, z to the planned footstep, arriving with a small downward speed, and continues down at
that speed until the contact switch closes.
"""
from __future__ import annotations

import math
from typing import NamedTuple

import numpy as np
import pinocchio as pin

from controllers.hume_model import HumeModel
from controllers.params import Param

SECTION = "Tasks (Sec. VI-A/B)"

PARAMS: list[Param] = [
    Param("swing.lift_height", 0.07, 0.01, 0.3, "m", "", "Sec. VI-A", SECTION, "swing foot lift above its lift-off point"),
    Param("swing.landing_speed", 0.15, 0.0, 1.0, "m/s", "", "Sec. VI-A", SECTION,
          "downward foot speed at the end of the landing cubic (and after it, until contact)"),
    Param("swing.xy_fraction", 0.7, 0.3, 1.0, "1", "", "Sec. VI-A", SECTION,
          "x and y reach the footstep at this fraction of the landing time, z at its end (clears platform edges)"),
]


class TaskStack(NamedTuple):
    """A compound task: Jacobian (m, n), drift J̇ q̇ (m,), error e (m,), error rate ė (m,), feed-forward ẍ_d (m,)."""

    names: tuple[str, ...]
    J: np.ndarray
    Jdqd: np.ndarray
    e: np.ndarray
    e_dot: np.ndarray
    acc_des: np.ndarray


def yaw_of(R: np.ndarray) -> float:
    return float(np.arctan2(R[1, 0], R[0, 0]))  # np.arctan2, not math.atan2: they differ in the last bit


def rot_z(psi: float) -> np.ndarray:
    c, s = math.cos(psi), math.sin(psi)  # floats: the same values as np.cos/np.sin, without the ufunc overhead
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def orientation_rows(hm: HumeModel, yaw_des: float | None) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """(J (3, n), J̇q̇ (3,), e (3,), ė (3,)) for [roll, pitch, yaw] in the yaw-aligned frame, upright desired.

    yaw_des None: the desired yaw is the current yaw (single support, yaw not controlled).
    """
    R = hm.R_body
    psi = yaw_of(R)
    Rz = rot_z(psi)
    R_des = Rz if yaw_des is None else rot_z(yaw_des)
    e_world = pin.log3(R_des @ R.T)
    RzT = Rz.T
    Jw = RzT @ hm.J_ang
    return Jw, RzT @ hm.Jdqd_ang, RzT @ e_world, -(Jw @ hm.v)


# The stacks below are filled row by row into fresh arrays: np.vstack/np.concatenate of many small pieces cost
# more than the arithmetic. Fresh (not reused) arrays, because the telemetry keeps each tick's task error.

def dual_task(hm: HumeModel, com_z_des: tuple[float, float, float], yaw_des: float,
              com_y_des: tuple[float, float, float] | None = None) -> TaskStack:
    """[CoM_z, yaw, pitch, roll] (+ CoM_y first when given: the supported start)."""
    Jo, Jdo, eo, edo = orientation_rows(hm, yaw_des)
    k = 0 if com_y_des is None else 1  # first row of CoM_z
    m = 4 + k
    J, Jd, e, ed, a = np.empty((m, hm.J_com.shape[1])), np.empty(m), np.empty(m), np.empty(m), np.zeros(m)
    if com_y_des is not None:
        J[0] = hm.J_com[1]
        Jd[0] = hm.Jdqd_com[1]
        e[0] = com_y_des[0] - hm.com[1]
        ed[0] = com_y_des[1] - hm.com_vel[1]
        a[0] = com_y_des[2]
    J[k] = hm.J_com[2]
    Jd[k] = hm.Jdqd_com[2]
    e[k] = com_z_des[0] - hm.com[2]
    ed[k] = com_z_des[1] - hm.com_vel[2]
    a[k] = com_z_des[2]
    # yaw, pitch, roll: rows 2, 1, 0 of the orientation rows
    J[k + 1:] = Jo[::-1]
    Jd[k + 1:] = Jdo[::-1]
    e[k + 1:] = eo[::-1]
    ed[k + 1:] = edo[::-1]
    names = ("com_z", "yaw", "pitch", "roll") if com_y_des is None else ("com_y", "com_z", "yaw", "pitch", "roll")
    return TaskStack(names, J, Jd, e, ed, a)


def single_task(hm: HumeModel, swing: int, com_z_des: tuple[float, float, float],
                foot_des: tuple[np.ndarray, np.ndarray, np.ndarray]) -> TaskStack:
    """[CoM_z, pitch, roll, foot_x, foot_y, foot_z] with the swing foot's desired (p, v, a) in the world frame."""
    Jo, Jdo, eo, edo = orientation_rows(hm, None)
    Jf = hm.J_foot[swing]
    p, v, a = foot_des
    J, Jd, e, ed, acc = np.empty((6, Jf.shape[1])), np.empty(6), np.empty(6), np.empty(6), np.empty(6)
    J[0] = hm.J_com[2]
    Jd[0] = hm.Jdqd_com[2]
    e[0] = com_z_des[0] - hm.com[2]
    ed[0] = com_z_des[1] - hm.com_vel[2]
    acc[0] = com_z_des[2]
    # pitch, roll: rows 1, 0 of the orientation rows
    J[1:3] = Jo[1::-1]
    Jd[1:3] = Jdo[1::-1]
    e[1:3] = eo[1::-1]
    ed[1:3] = edo[1::-1]
    acc[1:3] = 0.0
    J[3:] = Jf
    Jd[3:] = hm.Jdqd_foot[swing]
    e[3:] = p - hm.p_foot[swing]
    ed[3:] = v - Jf @ hm.v
    acc[3:] = a
    return TaskStack(("com_z", "pitch", "roll", "foot_x", "foot_y", "foot_z"), J, Jd, e, ed, acc)


def hold_task(hm: HumeModel, com_des: tuple[np.ndarray, np.ndarray, np.ndarray], yaw_des: float | None = None) -> TaskStack:
    """[CoM_x, CoM_z, pitch, roll] (Sec. VI-B) with the CoM's desired (p, v, a) (3,) each, world frame.

    yaw_des given: append a yaw row (an option, off by default as in the paper: `hold.control_yaw`).
    """
    Jo, Jdo, eo, edo = orientation_rows(hm, yaw_des)
    p, v, a = com_des
    m = 4 if yaw_des is None else 5
    J, Jd, e, ed, acc = np.empty((m, hm.J_com.shape[1])), np.empty(m), np.empty(m), np.empty(m), np.zeros(m)
    for i, r in enumerate((0, 2)):  # CoM x, z
        J[i] = hm.J_com[r]
        Jd[i] = hm.Jdqd_com[r]
        e[i] = p[r] - hm.com[r]
        ed[i] = v[r] - hm.com_vel[r]
        acc[i] = a[r]
    for i, r in enumerate((1, 0) if yaw_des is None else (1, 0, 2), start=2):  # pitch, roll (, yaw)
        J[i] = Jo[r]
        Jd[i] = Jdo[r]
        e[i] = eo[r]
        ed[i] = edo[r]
    names = ("com_x", "com_z", "pitch", "roll") + (() if yaw_des is None else ("yaw",))
    return TaskStack(names, J, Jd, e, ed, acc)


def cubic(p0: np.ndarray, v0: np.ndarray, p1: np.ndarray, v1: np.ndarray, T: float,
          t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Cubic Hermite segment from (p0, v0) to (p1, v1) over T [s], evaluated at t (clamped): (p, v, a).

    Past T it continues at the end velocity v1 (the landing continues down until contact).
    """
    if t > T:
        return p1 + v1 * (t - T), v1.copy(), np.zeros(3)
    s = max(t / T, 0.0)
    s2, s3 = s * s, s * s * s
    basis = np.array([
        [2 * s3 - 3 * s2 + 1, (s3 - 2 * s2 + s) * T, -2 * s3 + 3 * s2, (s3 - s2) * T],  # position
        [(6 * s2 - 6 * s) / T, 3 * s2 - 4 * s + 1, (-6 * s2 + 6 * s) / T, 3 * s2 - 2 * s],  # velocity
        [(12 * s - 6) / T**2, (6 * s - 4) / T, (-12 * s + 6) / T**2, (6 * s - 2) / T],  # acceleration
    ])
    out = basis @ np.array([p0, v0, p1, v1])
    return out[0], out[1], out[2]


class SwingTrajectory:
    """Lift (x, y held, z up) then land (cubic to the footstep). Positions world frame [m]."""

    def __init__(self, values: dict[str, float]):
        self.values = values
        self.p_liftoff = np.zeros(3)
        self.p_apex = np.zeros(3)
        self.p_target = np.zeros(3)
        self.p_land_start = np.zeros(3)
        self.v_land_start = np.zeros(3)

    def start_lift(self, p_foot: np.ndarray, extra_height: float = 0.0) -> None:
        """Start lifting from p_foot; the apex is lift_height (+ extra_height, for terrain within reach) above it."""
        self.p_liftoff = p_foot.copy()
        self.p_apex = p_foot + np.array([0.0, 0.0, self.values["swing.lift_height"] + extra_height])
        self.p_target = self.p_liftoff.copy()

    def lift(self, t: float, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        return cubic(self.p_liftoff, np.zeros(3), self.p_apex, np.zeros(3), T, t)

    def start_land(self, p_start: np.ndarray, v_start: np.ndarray) -> None:
        self.p_land_start, self.v_land_start = p_start.copy(), v_start.copy()

    def land(self, t: float, T: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Cubic in z over T; cubic in x, y over xy_fraction T (then held), so the foot descends last."""
        v1 = np.array([0.0, 0.0, -self.values["swing.landing_speed"]])
        p, v, a = cubic(self.p_land_start, self.v_land_start, self.p_target, v1, T, t)
        Txy = self.values["swing.xy_fraction"] * T
        pxy, vxy, axy = cubic(self.p_land_start, self.v_land_start, self.p_target, np.zeros(3), Txy, min(t, Txy))
        if t >= Txy:
            vxy, axy = np.zeros(3), np.zeros(3)
        p[:2], v[:2], a[:2] = pxy[:2], vxy[:2], axy[:2]
        return p, v, a
