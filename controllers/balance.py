"""Balance control, eq. (1), and force distribution with planned relative load factors.

Section "Balance control and force distribution" of Sygulla & Rixen (2020), after Buschmann (2010):

    ΔT^CoM = K [φ_d − φ_m, φ̇_d − φ̇_m]^T,  φ_d = φ̇_d = 0                                   (1)

is a torque about the CoM (x and y only) added to the ideal wrench Λ_id, giving Λ_mod. Λ_mod is distributed to
the feet with the relative load factors planned from the gait phase. In double support "a subsequent heuristic
then modifies this initial distribution to realize the torques preferably via modification of the relative
normal forces". The paper cites that heuristic (ref. 21) without stating it; ours:
  1. the desired total CoP p_d follows from Λ_mod (torque about the CoM of a ground force at z = 0);
  2. in double support, ρ_r += the shift of p_d along the left→right foot line / its length, clipped to [0, 1];
  3. what remains of p_d is realised by the same CoP offset on every loaded foot, clipped to its sole minus a
     margin, i.e. by foot torques T_x = r_y F_z, T_y = −r_x F_z about each TCP.
Between 2 and 3 a foot's load can be held at a floor: the early-contact method's modified load (section "Early
contacts": the desired load of the early-contact foot "is modified to match a low normal force F_z,ec = 30 N").
Step 2's shift is scaled by min(b_l, b_r), the blend factors of (5): it fades in with the leading foot's force
control after the planned touchdown and out with the trailing foot's before the planned lift-off. Unscaled, it was
switched off in one tick at every lift-off, and the stance foot's F_z,d jumped by what the balance feedback had
shifted: 40-57 N per step on flat ground, 443 -> 665 N in early_contact/new at 8.200 s (found in review).
Step 2 makes ρ a function of p_d alone (ρ_r = (p_d − x_l)·s / |s|², whatever ρ came in), so without the floor the
modification was erased the tick the planned double support began: F_z,d of the early-contact foot fell from
29 N to 0 in one tick (and λ̇_f,d spiked to −3e4 N/s), leaving that foot to track the zero-force reference the
paper warns of. Found in review (early_contact/new at t = 8.040 s).
The result λ_f,d = [T_x, T_y, F_z] per foot is in the torso frame T (the ideal pattern plans an upright torso,
so T coincides with the world axes of the plan).
"""
from __future__ import annotations

from typing import NamedTuple

import numpy as np

from controllers.params import Param

SECTION = "Balance control and force distribution"
PARAMS = [
    Param("balance.kp_x", 1500.0, 500.0, 3000.0, "N m/rad", "K (φx)", "(1)", SECTION, "frontal inclination gain"),
    Param("balance.kd_x", 150.0, 75.0, 300.0, "N m s/rad", "K (φ̇x)", "(1)", SECTION,
          "frontal rate gain (at 50 a flat walk falls on the stiff d = 0.1 contact; 60 and 75 walk 20 steps)"),
    Param("balance.kp_y", 1500.0, 800.0, 2000.0, "N m/rad", "K (φy)", "(1)", SECTION,
          "sagittal inclination gain (below ~700 a 20-step flat walk falls: 500 and 600 fell after 5-11 steps)"),
    Param("balance.kd_y", 150.0, 50.0, 300.0, "N m s/rad", "K (φ̇y)", "(1)", SECTION, "sagittal rate gain"),
    Param("balance.k_height", 3000.0, 1000.0, 6000.0, "N/m", "", "Balance control (original design)", SECTION,
          "CoM height feedback on the desired normal force; used only while the CoM-acceleration method is off"),
    Param("balance.d_height", 300.0, 100.0, 600.0, "N s/m", "", "Balance control (original design)", SECTION,
          "CoM height rate feedback on the desired normal force (same condition)"),
    Param("balance.torque_load_cap", 1.0, 0.0, 1.0, "1", "", "distribution", SECTION,
          "foot torques = desired CoP offset x measured normal force, clipped to the sole x desired normal force; "
          "off: offset x desired normal force (the paper's distribution)", kind="bool"),
    Param("balance.cop_margin", 0.02, 0.0, 0.04, "m", "", "distribution", SECTION,
          "distance kept between a foot's desired CoP and the sole edge"),
]


class Distribution(NamedTuple):
    """Output of one tick. lambda_d_torso: (2, 3) [T_x, T_y, F_z] per foot about its TCP; rho: (2,) loads;
    cop_offset: (2,) the desired CoP of each loaded foot relative to its TCP [m] (the same for both feet)."""

    lambda_d_torso: np.ndarray
    rho: np.ndarray
    delta_T_com: np.ndarray
    cop_desired: np.ndarray
    cop_offset: np.ndarray


def balance_torque(p: dict, incl: np.ndarray, incl_rate: np.ndarray) -> np.ndarray:
    """Eq. (1) with φ_d = φ̇_d = 0: ΔT^CoM = [ΔT_x, ΔT_y, 0] in [N m]."""
    (phx, phy), (rx, ry) = _floats(incl), _floats(incl_rate)
    return np.array([*balance_torque_scalars(p, phx, phy, rx, ry), 0.0])


def balance_torque_scalars(p: dict, phx: float, phy: float, rx: float, ry: float) -> tuple[float, float]:
    """Eq. (1) on Python floats: (ΔT_x, ΔT_y) in [N m] from φ = (phx, phy), φ̇ = (rx, ry)."""
    return (-p["balance.kp_x"] * phx - p["balance.kd_x"] * rx,
            -p["balance.kp_y"] * phy - p["balance.kd_y"] * ry)


def _clip(x: float, lo: float, hi: float) -> float:
    """min(max(x, lo), hi) on floats: the same result (NaN and signed zeros too), at a fifth of the two builtin
    calls' cost (~40 against ~210 ns; a tick clips some ten times)."""
    m = lo if lo > x else x
    return hi if hi < m else m


def _floats(v) -> list:
    """Python floats of a small array (one tolist) or sequence: scalar arithmetic beats numpy below ~10 elements."""
    return v.tolist() if isinstance(v, np.ndarray) else [float(x) for x in v]


def height_force(p: dict, z_err: float, zd_err: float) -> float:
    """The original balance controller's CoM height law ("Balance control and force distribution": an extra
    feedback "to indirectly control the CoM height by modifying the desired normal forces F_z", needed
    against drift of the force-controlled feet). The paper gives no form or gains; ours is a PD law:
    ΔF_z = k (z_c,ref − z_c) + d (ż_c,ref − ż_c) in [N]. The CoM-acceleration method (25)-(26) replaces it."""
    return p["balance.k_height"] * z_err + p["balance.d_height"] * zd_err


def desired_cop(F: np.ndarray, T_com: np.ndarray, com: np.ndarray) -> np.ndarray:
    """Ground point p (z = 0) at which force F produces torque T_com about the CoM: T = (p − c) × F."""
    r_z = -com[2]
    r_y = (T_com[0] + r_z * F[1]) / F[2]
    r_x = (r_z * F[0] - T_com[1]) / F[2]
    return com[:2] + np.array([r_x, r_y])


def distribute(p: dict, F: np.ndarray, T_com: np.ndarray, com: np.ndarray, tcp_xy: np.ndarray,
               rho_planned: np.ndarray, contact_planned: np.ndarray, sole_half: tuple[float, float],
               rho_floor: tuple[float, float] = (0.0, 0.0), shift_gain: float = 1.0) -> Distribution:
    """Distribute Λ_mod = (F, T_com) to the feet (see module docstring).

    Args:
        F, T_com: total force [N] and torque about the CoM [N m], world/torso axes.
        com: (3,) planned CoM [m]; tcp_xy: (2, 2) TCP positions [m]; rho_planned: (2,) planned loads.
        contact_planned: (2,) bool; sole_half: (half length, half width) of the sole [m].
        rho_floor: (2,) lowest relative load of each foot after the double-support shift (the early-contact
            load modification; 0 = none).

    Computed in Python scalars by `distribute_scalars` (2-vectors: numpy's per-call overhead dominated).
    """
    Fx, Fy, Fz = _floats(F)
    Tx, Ty = _floats(T_com)[:2]
    cx, cy, cz = _floats(com)
    (x0, y0), (x1, y1) = _floats(tcp_xy)
    r0, r1 = (float(r) for r in _floats(rho_planned))
    r0, r1, pdx, pdy, rx, ry = distribute_scalars(p, Fx, Fy, Fz, Tx, Ty, cx, cy, cz, x0, y0, x1, y1, r0, r1,
                                                  bool(contact_planned[0] and contact_planned[1]), sole_half,
                                                  rho_floor, shift_gain)
    lam = foot_wrenches(Fz, r0, r1, rx, ry)
    return Distribution(lam, np.array([r0, r1]), np.zeros(3), np.array([pdx, pdy]), np.array([rx, ry]))


def foot_wrenches(Fz: float, r0: float, r1: float, rx: float, ry: float) -> np.ndarray:
    """λ_f,d (2, 3) of `distribute`: per foot [T_x, T_y, F_z] = [r_y F_z,f, −r_x F_z,f, F_z,f], F_z,f = ρ_f F_z, from
    the results of `distribute_scalars` (loads ρ, CoP offset r) and the total normal force F_z [N]."""
    Fz0, Fz1 = r0 * Fz, r1 * Fz
    return np.array([[ry * Fz0, -rx * Fz0, Fz0], [ry * Fz1, -rx * Fz1, Fz1]])


def distribute_scalars(p: dict, Fx: float, Fy: float, Fz: float, Tx: float, Ty: float, cx: float, cy: float,
                       cz: float, x0: float, y0: float, x1: float, y1: float, r0: float, r1: float,
                       double_support: bool, sole_half: tuple[float, float],
                       rho_floor: tuple[float, float] = (0.0, 0.0), shift_gain: float = 1.0
                       ) -> tuple[float, float, float, float, float, float]:
    """The three steps of `distribute` on Python floats: returns (ρ_l, ρ_r, p_d,x, p_d,y, r_x, r_y).

    (F, T_com) total force and torque about the CoM, c the planned CoM, (x_f, y_f) the TCPs, (r0, r1) the planned
    loads; p_d the desired total CoP, (r_x, r_y) the CoP offset of every loaded foot (F_z,f = ρ_f F_z,
    T_x,f = r_y F_z,f, T_y,f = −r_x F_z,f); rho_floor: each foot's lowest load after step 2 (module docstring);
    shift_gain in [0, 1] scales step 2's shift (the controller passes min(b_l, b_r), module docstring)."""
    # Step 1, desired_cop: T = (p − c) × F with p_z = 0.
    r_z = -cz
    pdx, pdy = cx + (r_z * Fx - Ty) / Fz, cy + (Tx + r_z * Fy) / Fz
    # Step 2: shift ρ_r along the left→right foot line (double support).
    if double_support:
        sx, sy = x1 - x0, y1 - y0
        L2 = sx * sx + sy * sy
        ppx, ppy = r0 * x0 + r1 * x1, r0 * y0 + r1 * y1
        if L2 > 1e-6:
            r1 = _clip(r1 + shift_gain * ((pdx - ppx) * sx + (pdy - ppy) * sy) / L2, 0.0, 1.0)
            r0 = 1.0 - r1
    f0, f1 = rho_floor
    if r1 < f1:  # the early-contact load modification holds (module docstring)
        r1, r0 = f1, 1.0 - f1
    elif r0 < f0:
        r0, r1 = f0, 1.0 - f0
    # Step 3: the remaining CoP offset on every loaded foot, clipped to the sole minus the margin.
    ox, oy = pdx - (r0 * x0 + r1 * x1), pdy - (r0 * y0 + r1 * y1)
    m = p["balance.cop_margin"]
    lx, ly = sole_half[0] - m, sole_half[1] - m
    return r0, r1, pdx, pdy, _clip(ox, -lx, lx), _clip(oy, -ly, ly)


def foot_torques(p: dict, rx: float, ry: float, fz_meas: float, fz_d: float, sole_half: tuple[float, float]
                 ) -> tuple[float, float]:
    """One foot's torques of λ_f,d about its TCP, (T_x, T_y) in [N m], for the desired CoP offset (rx, ry) [m] of
    `distribute_scalars`, its measured and desired normal forces [N] and the sole's half sizes [m].

    Off (balance.torque_load_cap = 0): T = (r_y F_z,d, −r_x F_z,d), the paper's distribution (torques follow
    the relative loads). On (our choice, default): the same CoP offset times the *measured* F_z (floored at 0),
    so the force loop (8) puts the measured CoP at r whatever the load, then clipped to |T_x| <= a_y F_z,d,
    |T_y| <= a_x F_z,d (a: sole half sizes): the desired wrench [T, F_z,d] keeps its CoP T / F_z,d on the sole.
    - A foot still in the air (a late contact: measured ≈ 0) gets no torque demand, so the tilt loop does not
      wind up the foot angle before it lands.
    - A stance foot carrying more than planned keeps its full CoP authority (a 0.4 m/s push is walked off with
      the CoM-acceleration method off; with min(measured, desired) F_z it was not).
    - An early-contact foot, whose desired load is F_z,ec = 30 N, is asked for at most 30 N times the sole: with
      the measured load alone the demand put the CoP metres off the sole, and on a one-pad contact the coupling
      terms of V_f (1A) turned that into tilt rates of ~10 rad/s (step_off 1 cm, ref: the left foot's tilt hit
      its 0.25 limit on both axes 30 ms after its early contact, the pad load rose to 2.8 kN and both feet left
      the ground). tests/test_lola_scenarios.py::test_an_early_contact_on_one_pad_does_not_wind_the_foot_tilt_up.
    """
    if not p["balance.torque_load_cap"]:
        return ry * fz_d, -rx * fz_d
    f = fz_meas if fz_meas > 0.0 else 0.0
    cx, cy = sole_half[1] * abs(fz_d), sole_half[0] * abs(fz_d)
    tx, ty = ry * f, -rx * f
    return _clip(tx, -cx, cx), _clip(ty, -cy, cy)
