"""The foot-placement planner of Sec. V: prismatic inverted pendulum (Appendix B, (44)-(51)) and the phase-space
constant-time-to-velocity-reversal footstep found by Newton's method with numerical derivatives (Fig. 4).

PIP (44): ẍ = (g + z̈)/(z - z_p) (x - x_p), ÿ = (g + z̈)/(z - z_p) (y - y_p), with the CoM on a height surface
z = h(x, y) (world frame) and the stance foot at (x_p, y_p, z_p). The paper writes z for the pendulum length; on the
7 cm platform the stance foot is not at zero height, so we use z - z_p. Differentiating z = h twice, (45)-(47):
z̈ = h_xx ẋ² + 2 h_xy ẋ ẏ + h_yy ẏ² + h_x ẍ + h_y ÿ ((47) omits the cross term, exact for surfaces of x only).
Substituting (44), with L = z - z_p and S = h_x (x - x_p) + h_y (y - y_p):

    z̈ = (h_xx ẋ² + 2 h_xy ẋ ẏ + h_yy ẏ² + g S / L) / (1 - S / L).

Slip in (49)-(51): their denominator reads 1 - (g/z) S, which is not dimensionless (g S / z has units of 1/s²);
collecting the z̈ terms of (48) gives 1 - S/z. We implement the derived form (tests check it against a finite-
difference second derivative of h along an integrated path).

Planner (Sec. V-A): at 70 % of the lift phase, integrate the current CoM state to the foot switch (end of the
nominal swing, plus any swing-time extension of Sec. V-B), then find the footstep (x_p, y_p) for which the CoM
velocity is zero t'_x and t'_y after the switch (Newton's method, forward-difference Jacobian), add the goal bias
of (18) (with the stabilising sign, see controllers/hume_lipm.py) and clip to the closest reachable step.
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from controllers.params import Param

GRAVITY = 9.81
SECTION = "PIP planner (Sec. V, Table II)"

PARAMS: list[Param] = [
    Param("planner.t_prime_x", 0.185, 0.05, 1.0, "s", "t'_x", "(16)", SECTION, "time to sagittal velocity reversal after the switch (Table II)"),
    Param("planner.t_prime_y", 0.18, 0.05, 1.0, "s", "t'_y", "(16)", SECTION, "time to lateral velocity reversal after the switch (Table II)"),
    Param("planner.kappa_x", 0.4, 0.0, 1.5, "1", "κ_x", "(18)", SECTION, "sagittal goal bias (Table II; stabilising sign)"),
    Param("planner.kappa_y", 0.4, 0.0, 1.5, "1", "κ_y", "(18)", SECTION, "lateral goal bias (Table II; stabilising sign)"),
    Param("planner.trigger", 0.7, 0.1, 1.0, "1", "", "Sec. V", SECTION, "fraction of the lift phase at which the planner runs"),
    Param("planner.integration_dt", 0.005, 0.0005, 0.02, "s", "", "Fig. 4c", SECTION, "PIP integration step (RK4)"),
    Param("planner.newton_iters", 8, 1, 30, "1", "", "Sec. V-A", SECTION, "Newton iterations (max)", kind="int"),
    Param("planner.newton_tol", 1e-4, 1e-8, 1e-2, "m/s", "", "Sec. V-A", SECTION, "Newton tolerance on the reversal velocity"),
    Param("planner.fd_step", 1e-3, 1e-6, 1e-2, "m", "", "Sec. V-A", SECTION, "footstep step of the numerical derivative"),
    Param("planner.min_lateral_speed", 0.12, 0.0, 1.0, "m/s", "", "Sec. V-B", SECTION,
          "swing-time extension: extend while the predicted lateral switch speed (towards the swing side) is below this"),
    Param("planner.max_extension", 0.15, 0.0, 0.5, "s", "", "Sec. V-B", SECTION, "swing-time extension limit"),
    Param("planner.extension_step", 0.01, 0.001, 0.05, "s", "", "Sec. V-B", SECTION, "swing-time extension increment"),
    Param("planner.min_width", 0.12, 0.0, 0.4, "m", "", "Sec. V", SECTION, "reachable set: minimum lateral distance from the stance foot"),
    Param("planner.max_width", 0.5, 0.1, 1.0, "m", "", "Sec. V", SECTION, "reachable set: maximum lateral distance from the stance foot"),
    Param("planner.max_reach_x", 0.4, 0.05, 1.0, "m", "", "Sec. V", SECTION, "reachable set: maximum |x_p - x_CoM| at the switch"),
]


class HeightSurface(Protocol):
    """CoM height surface z = h(x, y) in the world frame [m]."""

    def value(self, x: float, y: float) -> float: ...

    def derivatives(self, x: float, y: float) -> tuple[float, float, float, float, float]:
        """(h_x, h_y, h_xx, h_xy, h_yy)."""
        ...


@dataclass(frozen=True)
class FlatSurface:
    """Constant CoM height h [m]."""

    h: float

    def value(self, x: float, y: float) -> float:
        return self.h

    def derivatives(self, x: float, y: float) -> tuple[float, float, float, float, float]:
        return 0.0, 0.0, 0.0, 0.0, 0.0


@dataclass(frozen=True)
class PlatformSurface:
    """Sec. V-A / Fig. 5: three constant pieces in x joined by two half-cosine ramps (C1), middle raised by dh.

    Attributes:
        h: base CoM height [m]; dh: rise of the middle piece [m];
        x_up0, x_up1: start and end of the rising ramp [m]; x_dn0, x_dn1: of the falling ramp [m].
    """

    h: float
    dh: float
    x_up0: float
    x_up1: float
    x_dn0: float
    x_dn1: float

    def _ramp(self, x: float, a: float, b: float) -> tuple[float, float, float]:
        """s, s', s'' of s(x) = (1 - cos(pi (x - a)/(b - a)))/2 clipped to [0, 1]."""
        if x <= a:
            return 0.0, 0.0, 0.0
        if x >= b:
            return 1.0, 0.0, 0.0
        k = math.pi / (b - a)
        u = k * (x - a)
        return 0.5 * (1.0 - math.cos(u)), 0.5 * k * math.sin(u), 0.5 * k * k * math.cos(u)

    def value(self, x: float, y: float) -> float:
        return self.h + self.dh * (self._ramp(x, self.x_up0, self.x_up1)[0] - self._ramp(x, self.x_dn0, self.x_dn1)[0])

    def derivatives(self, x: float, y: float) -> tuple[float, float, float, float, float]:
        _, u1, u2 = self._ramp(x, self.x_up0, self.x_up1)
        _, d1, d2 = self._ramp(x, self.x_dn0, self.x_dn1)
        return self.dh * (u1 - d1), 0.0, self.dh * (u2 - d2), 0.0, 0.0


def pip_acceleration(x: float, y: float, xd: float, yd: float, xp: float, yp: float, zp: float,
                     surface: HeightSurface, g: float = GRAVITY) -> tuple[float, float, float]:
    """(ẍ, ÿ, z̈) of (44) with z̈ from the corrected (51); see the module docstring."""
    hx, hy, hxx, hxy, hyy = surface.derivatives(x, y)
    L = surface.value(x, y) - zp
    dx, dy = x - xp, y - yp
    S = hx * dx + hy * dy
    zdd = (hxx * xd * xd + 2.0 * hxy * xd * yd + hyy * yd * yd + g * S / L) / (1.0 - S / L)
    k = (g + zdd) / L
    return k * dx, k * dy, zdd


def integrate(state: np.ndarray, foot: np.ndarray, duration: float, surface: HeightSurface, dt: float,
              g: float = GRAVITY, keep_path: bool = False) -> tuple[np.ndarray, np.ndarray | None]:
    """RK4 of the PIP from state (x, y, ẋ, ẏ) over `duration` [s] with the stance foot (x_p, y_p, z_p).

    Returns the final state (4,) and, if keep_path, the path (n + 1, 5): t, x, y, ẋ, ẏ.
    """
    n = max(1, int(math.ceil(duration / dt - 1e-9)))
    h = duration / n
    x, y, xd, yd = (float(v) for v in state)
    xp, yp, zp = (float(v) for v in foot)
    path = [(0.0, x, y, xd, yd)] if keep_path else None

    def f(x, y, xd, yd):
        ax, ay, _ = pip_acceleration(x, y, xd, yd, xp, yp, zp, surface, g)
        return xd, yd, ax, ay

    for i in range(n):
        k1 = f(x, y, xd, yd)
        k2 = f(x + 0.5 * h * k1[0], y + 0.5 * h * k1[1], xd + 0.5 * h * k1[2], yd + 0.5 * h * k1[3])
        k3 = f(x + 0.5 * h * k2[0], y + 0.5 * h * k2[1], xd + 0.5 * h * k2[2], yd + 0.5 * h * k2[3])
        k4 = f(x + h * k3[0], y + h * k3[1], xd + h * k3[2], yd + h * k3[3])
        x += h / 6.0 * (k1[0] + 2 * k2[0] + 2 * k3[0] + k4[0])
        y += h / 6.0 * (k1[1] + 2 * k2[1] + 2 * k3[1] + k4[1])
        xd += h / 6.0 * (k1[2] + 2 * k2[2] + 2 * k3[2] + k4[2])
        yd += h / 6.0 * (k1[3] + 2 * k2[3] + 2 * k3[3] + k4[3])
        if keep_path:
            path.append(((i + 1) * h, x, y, xd, yd))
    return np.array([x, y, xd, yd]), (np.array(path) if keep_path else None)


class PlanResult(NamedTuple):
    """One footstep plan."""

    footstep: np.ndarray  # (2,) planned (x_p, y_p) after bias and clipping
    footstep_unclipped: np.ndarray  # (2,)
    switch_state: np.ndarray  # (4,) predicted (x, y, ẋ, ẏ) at the switch
    t_to_switch: float  # [s], including the extension
    extension: float  # [s] swing-time extension of Sec. V-B
    iterations: int
    residual: float  # |(ẋ(t'_x), ẏ(t'_y))| of the Newton solution [m/s]
    path_before: np.ndarray  # (n, 5) t, x, y, ẋ, ẏ: predicted path to the switch (stance foot)
    path_after: np.ndarray  # (n, 5): predicted path after the switch (planned foot), t from the switch


class PipPlanner:
    """Constant-time-to-velocity-reversal planner on the PIP. `plan()` once per step."""

    def __init__(self, values: dict[str, float], g: float = GRAVITY):
        self.values = values
        self.g = g

    def reversal_velocity(self, s_switch: np.ndarray, foot_xy: np.ndarray, z_foot: float,
                          surface: HeightSurface) -> np.ndarray:
        """(ẋ(t'_x | x_p), ẏ(t'_y | y_p)): the CoM velocity t' after the switch for the footstep foot_xy."""
        p = self.values
        dt = p["planner.integration_dt"]
        tx, ty = p["planner.t_prime_x"], p["planner.t_prime_y"]
        foot = np.array([foot_xy[0], foot_xy[1], z_foot])
        t1, t2 = min(tx, ty), max(tx, ty)
        s1, _ = integrate(s_switch, foot, t1, surface, dt, self.g)
        s2, _ = integrate(s1, foot, t2 - t1, surface, dt, self.g) if t2 > t1 + 1e-12 else (s1, None)
        vx = s1[2] if tx <= ty else s2[2]
        vy = s2[3] if tx <= ty else s1[3]
        return np.array([vx, vy])

    def newton(self, s_switch: np.ndarray, z_foot: float, surface: HeightSurface) -> tuple[np.ndarray, int, float]:
        """Footstep (2,) with zero CoM velocity t' after the switch; starts from the LIPM answer (17)."""
        p = self.values
        L = surface.value(s_switch[0], s_switch[1]) - z_foot
        w = math.sqrt(self.g / L)
        tx, ty = p["planner.t_prime_x"], p["planner.t_prime_y"]
        xy = np.array([s_switch[0] + s_switch[2] / (w * math.tanh(w * tx)),
                       s_switch[1] + s_switch[3] / (w * math.tanh(w * ty))])
        eps = p["planner.fd_step"]
        r = self.reversal_velocity(s_switch, xy, z_foot, surface)
        it = 0
        for it in range(1, int(p["planner.newton_iters"]) + 1):
            if float(np.max(np.abs(r))) < p["planner.newton_tol"]:
                it -= 1
                break
            J = np.empty((2, 2))
            for j in range(2):
                d = np.zeros(2)
                d[j] = eps
                J[:, j] = (self.reversal_velocity(s_switch, xy + d, z_foot, surface) - r) / eps
            xy = xy - np.linalg.solve(J, r)
            r = self.reversal_velocity(s_switch, xy, z_foot, surface)
        return xy, it, float(np.linalg.norm(r))

    def clip_reachable(self, xy: np.ndarray, stance_foot: np.ndarray, s_switch: np.ndarray,
                       swing_side: float) -> np.ndarray:
        """Closest reachable step: lateral distance from the stance foot in [min_width, max_width] on the swing
        side (swing_side = +1 for the left foot, -1 for the right), |x_p - x_CoM| <= max_reach_x."""
        p = self.values
        out = xy.copy()
        lat = swing_side * (out[1] - stance_foot[1])
        lat = min(max(lat, p["planner.min_width"]), p["planner.max_width"])
        out[1] = stance_foot[1] + swing_side * lat
        r = p["planner.max_reach_x"]
        out[0] = min(max(out[0], s_switch[0] - r), s_switch[0] + r)
        return out

    def plan(self, com_xy: np.ndarray, com_vel_xy: np.ndarray, stance_foot: np.ndarray, t_to_switch: float,
             goal_xy: np.ndarray, swing_side: float, surface: HeightSurface,
             landing_z: float | None = None) -> PlanResult:
        """Plan the next footstep from the current CoM state (world frame) and stance foot (3,)."""
        p = self.values
        dt = p["planner.integration_dt"]
        s0 = np.array([com_xy[0], com_xy[1], com_vel_xy[0], com_vel_xy[1]])
        s_sw, path_b = integrate(s0, stance_foot, t_to_switch, surface, dt, self.g, keep_path=True)
        ext = 0.0
        while (swing_side * s_sw[3] < p["planner.min_lateral_speed"] and ext + 1e-12 < p["planner.max_extension"]
               and swing_side * (s_sw[1] - stance_foot[1]) > 0.0):
            step = p["planner.extension_step"]
            s_sw, more = integrate(s_sw, stance_foot, step, surface, dt, self.g, keep_path=True)
            more[:, 0] += path_b[-1, 0]
            path_b = np.vstack([path_b, more[1:]])
            ext += step
        z_new = stance_foot[2] if landing_z is None else landing_z
        xy, it, res = self.newton(s_sw, z_new, surface)
        bias = np.array([p["planner.kappa_x"] * (s_sw[0] - goal_xy[0]), p["planner.kappa_y"] * (s_sw[1] - goal_xy[1])])
        xy_b = xy + bias  # (18), stabilising sign
        xy_c = self.clip_reachable(xy_b, stance_foot, s_sw, swing_side)
        t_after = max(p["planner.t_prime_x"], p["planner.t_prime_y"])
        _, path_a = integrate(s_sw, np.array([xy_c[0], xy_c[1], z_new]), t_after, surface, dt, self.g, keep_path=True)
        return PlanResult(xy_c, xy_b, s_sw, t_to_switch + ext, ext, it, res, path_b, path_a)
