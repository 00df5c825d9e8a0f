"""The LOLA control core: `LolaController.step(sensors) -> JointCommand` at 1 kHz.

Signal flow of Fig. 3 in Sygulla & Rixen (2020): ideal walking pattern (walking_pattern.py) → balance control and
force distribution (balance.py, eq. 1) → hybrid position/force control per foot (hybrid_control.py, eqs 2-10,
with the methods of the paper plugged in: early contacts (11)-(12), partial footholds (21), CoM acceleration
(26)) → velocity-level inverse kinematics (lola_kinematics.py) → joint position targets. Fall detection shuts
the joints down like LOLA's safety stop. Imports numpy and pinocchio only: it could run on the robot.
"""
from __future__ import annotations

import math
from typing import Iterable

import numpy as np

from controllers import balance, hybrid_control, walking_pattern
from controllers.balance import (balance_torque_scalars, distribute_scalars, foot_torques, foot_wrenches,
                                 height_force)
from controllers.com_acceleration import ComAcceleration
from controllers.contact_model import PadLayout, v_full
from controllers.early_contact import EarlyContact
from controllers.partial_footholds import PartialFootholdPipeline, control_matrix
from controllers.hybrid_control import HybridControl, held_heights
from controllers.lola_kinematics import LolaKinematics
from controllers.lowpass import ScalarLowPass2
from controllers.params import Param, ParamSet
from controllers.types import JointCommand, SensorFrame

# Part of the foot below the FT sensor (models/lola.xml, body *_foot): compensated statically.
FOOT_MASS_BELOW_FT = 1.2  # [kg]
FOOT_COM_BELOW_FT = np.array([0.0, 0.0, -0.045])  # [m], FT site frame
GRAVITY = 9.81
_FOOT_WEIGHT, _FOOT_COM_Z = FOOT_MASS_BELOW_FT * GRAVITY, float(FOOT_COM_BELOW_FT[2])  # as Python floats

# Planned patterns by robot, dt, IK gain and pattern parameters (LolaController._plan_pattern).
_PLAN_CACHE: dict[tuple, tuple] = {}

SECTION_SAFETY = "Safety"
SECTION_IK = "Inverse kinematics"
CORE_PARAMS = [
    Param("ik.gain", 100.0, 20.0, 300.0, "1/s", "", "velocity IK", SECTION_IK, "task-error feedback gain"),
    Param("safety.max_incl_deg", 20.0, 5.0, 45.0, "deg", "φ_max", "fall detection", SECTION_SAFETY,
          "torso inclination that stops the run (status fell)"),
    Param("safety.min_com_height", 0.6, 0.3, 0.85, "m", "", "fall detection", SECTION_SAFETY,
          "CoM height above the lowest foot, from kinematics and IMU, that stops the run"),
]


def lola_param_decls() -> list[Param]:
    """Every LOLA parameter, in slider order; last the simulated contact's and servos' (models/contact.py,
    models/servos.py), which the session applies to the scene and the controller never reads."""
    from controllers import com_acceleration, early_contact, partial_footholds
    from models import contact, servos

    decls: list[Param] = []
    for mod in (walking_pattern, balance, hybrid_control, early_contact, partial_footholds, com_acceleration):
        decls += mod.PARAMS
    return decls + CORE_PARAMS + contact.PARAMS + servos.PARAMS


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (np.cross costs ~40 us a call, this ~1 us)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def foot_rotation(sin_gx: float, sin_gy: float) -> np.ndarray:
    """Foot orientation for tilt coordinates [sin γx, sin γy] (4): R = R_x(γx) R_y(γy), torso axes."""
    return np.array(_foot_rotation_flat(float(sin_gx), float(sin_gy))).reshape(3, 3)


def foot_rotations(dw: np.ndarray | list) -> np.ndarray:
    """(2, 3, 3) `foot_rotation` of both feet from Δw (2, 3) (its first two columns), in one array build
    (from a flat list: a third of the time of a nested one)."""
    (gx0, gy0, _), (gx1, gy1, _) = dw.tolist() if isinstance(dw, np.ndarray) else dw
    return np.array(_foot_rotation_flat(gx0, gy0) + _foot_rotation_flat(gx1, gy1)).reshape(2, 3, 3)


def foot_omega(sx: float, sy: float, dsx: float, dsy: float) -> list[float]:
    """Angular velocity [rad/s] (torso axes) of R_x(γx) R_y(γy) for tilt coordinates sin γ = (sx, sy) (4) moving
    at d(sin γ)/dt = (dsx, dsy): γ̇ = d(sin γ)/dt / cos γ, and ω = γ̇x e_x + R_x(γx) γ̇y e_y
    = (γ̇x, γ̇y cos γx, γ̇y sin γx). Up to 2026-12-15 the IK was given (dsx, dsy, 0) (found in review: ~3 %
    off at sin γ = 0.25, and without the coupling of the two axes); its position feedback had corrected the rest."""
    cx, cy = math.sqrt(1.0 - sx * sx), math.sqrt(1.0 - sy * sy)
    gx, gy = dsx / cx, dsy / cy
    return [gx, gy * cx, gy * sx]


def _foot_rotation_flat(sx: float, sy: float) -> list[float]:
    """R_x(γx) R_y(γy) for sin γx = sx, sin γy = sy, row-major in one list of 9 (|γ| < 90°, so
    cos γ = sqrt(1 − sin² γ))."""
    cx, cy = math.sqrt(1.0 - sx * sx), math.sqrt(1.0 - sy * sy)
    return [cy, 0.0, sy, sx * sy, cx, -sx * cy, -cx * sy, sx, cx * cy]


class LolaController:
    """LOLA's walking controller. Construct, then call `step` once per servo tick (dt = 1 ms)."""

    def __init__(self, robot_path: str, params: ParamSet | None = None, dt: float = 0.001):
        self.dt = dt
        self.params = params if params is not None else ParamSet.from_decls(lola_param_decls())
        self.kin = LolaKinematics(robot_path)
        self.robot_path = str(robot_path)
        self.layout = PadLayout.default()
        self.sole_half = (0.11, 0.065)
        self.hybrid = HybridControl(dt)
        self.status = "walking"
        self.fall_time: float | None = None
        self.fall_reason = ""
        self.signals: dict[str, object] = {}
        self.plan()

    # ----- planning ---------------------------------------------------------------------------------
    def plan(self) -> None:
        """(Re)plan the whole walk from the current parameters and compute the initial standing pose."""
        p = self.params.values
        self.pattern, self.q_ik, self.plan_zmp_error = self._plan_pattern(p)
        self.hybrid.reset()
        self.early = [EarlyContact(p, self.dt) for _ in range(2)]
        self._contact_prev = [True, True]  # planned contact of each foot at the last tick (lift-off edges)
        self._loaded_at: list[float | None] = [None, None]  # last loaded tick of a foot blending out [s]
        self.partial = [PartialFootholdPipeline(self.kin.mass * walking_pattern.GRAVITY, p["hybrid.c_z"],
                                                self.layout, self.dt, p) for _ in range(2)]
        self.com_accel = ComAcceleration(p, self.dt)
        self._params_seen = len(self.params.history)
        self._dw_ec, self._extra_lambda = np.zeros((2, 3)), np.zeros((2, 3))
        self._w_dot_id, self._zero2 = np.zeros(3), np.zeros(2)
        self._plan_rows = self._pack_plan()
        self._lam_ff_plan = self._planned_feedforward()
        self.status, self.fall_time, self.fall_reason = "walking", None, ""
        self.plan_hold = 0.0  # [s] the plan's clock lags the sensor clock by this (pattern.hold_for_contact)
        self._held_this_ds = 0.0
        self._h_prev: list[float] | None = None  # CoM height over each TCP at the last tick [m]
        self._zd_filter = ScalarLowPass2(0.02, self.dt)
        self.com_height = float(self.pattern.com[0, 2])
        self.max_abs_dz = 0.0  # largest |Δz| (4) of either foot so far [m]; its limit is hybrid.max_dz


    def _plan_pattern(self, p: dict) -> tuple[walking_pattern.WalkingPattern, np.ndarray, list[float]]:
        """The ideal pattern, its start pose q_ik and the max |p_ref − p_mb| [m] before each multi-body
        correction pass (walking_pattern.correct_multibody; `pattern.multibody_iters`): the first is the plain
        cart-table plan's error.

        Each pass runs the IK over the whole plan (~0.7 s for a 20-step walk), so the result is cached per
        robot file, dt, IK gain and pattern.* values (a sweep over other gains does not replan)."""
        key = (self.robot_path, self.dt, p["ik.gain"],
               tuple(sorted((k, v) for k, v in p.items() if k.startswith("pattern."))))
        hit = _PLAN_CACHE.get(key)
        if hit is not None:
            return hit[0], hit[1].copy(), list(hit[2])
        pat = walking_pattern.plan_walk(p, self.kin.mass, self.dt)
        j0 = np.array([0, 0, -0.5, 1.0, -0.5, 0] * 2, float)
        q_start = self.kin.full_q(j0, (0.0, 0.0, 1.0))
        q_ik = self.kin.solve_pose(q_start, pat.com[0], pat.foot_pos[0], iters=60)
        errors: list[float] = []
        for _ in range(int(p["pattern.multibody_iters"])):
            zmp_mb = self.kin.planned_zmp(q_ik, pat.com, pat.com_vel, pat.foot_pos, pat.foot_vel, self.dt,
                                          p["ik.gain"])
            errors.append(float(np.abs(pat.zmp - zmp_mb).max()))
            pat = walking_pattern.correct_multibody(pat, zmp_mb, p["pattern.z_com"])
            q_ik = self.kin.solve_pose(q_start, pat.com[0], pat.foot_pos[0], iters=60)
        for v in vars(pat).values():  # shared by every controller with these parameters: read-only
            if isinstance(v, np.ndarray):
                v.flags.writeable = False
        if len(_PLAN_CACHE) >= 8:
            _PLAN_CACHE.pop(next(iter(_PLAN_CACHE)))
        _PLAN_CACHE[key] = (pat, q_ik.copy(), list(errors))
        return pat, q_ik, errors

    def _planned_feedforward(self) -> np.ndarray:
        """λ_f,d of the ideal wrench with the planned loads, for every sample of the plan: (n, 2, 3); `distribute`
        of Λ_id per sample, computed by `_planned_share` on the packed plan rows (`_plan_rows`, packed first)."""
        p, r = self.params.values, self._ROW_RHO
        rows = self._plan_rows.tolist()
        out = np.empty((len(rows), 2, 3))
        for k, row in enumerate(rows):
            out[k] = self._planned_share(p, row, row[r:r + 2], [0.0, 0.0])
        return out

    # Columns of `_plan_rows`: what a tick reads from the plan, as one (n, 40) float array (one tolist a tick).
    _ROW_CONTACT, _ROW_SWING, _ROW_WINDOW, _ROW_WDOT, _ROW_RHO, _ROW_COM, _ROW_TCP, _ROW_F, _ROW_T = (
        0, 2, 3, 4, 6, 8, 11, 15, 18)
    _ROW_COM_VEL, _ROW_FOOT_POS, _ROW_FOOT_VEL, _ROW_STEP, _ROW_DS, _ROW_TO_LIFTOFF = 21, 24, 30, 36, 37, 38

    def _pack_plan(self) -> np.ndarray:
        """The plan samples a tick needs, packed per sample k (n, 40), in the column order of the `_ROW_*` indices:
        contact (2), swing foot, past the first 10 % of the planned swing (swing_s > 0.1: the early-contact
        window's planned part and `_gate_release`),
        ż_id of each foot relative to the CoM (2), ρ (2), CoM (3), TCP xy (4), F_id (3), T_id (3), CoM velocity (3),
        TCP positions (2 x 3) and velocities (2 x 3), step index, double support, time to each foot's lift-off (2)."""
        pat = self.pattern
        F, T = pat.ideal_wrench(slice(None))  # a slice indexes every sample
        n = pat.n
        rows = np.column_stack([pat.contact, pat.swing, pat.swing_s > 0.1,
                                pat.foot_vel[:, :, 2] - pat.com_vel[:, 2:3], pat.rho, pat.com,
                                pat.foot_pos[:, :, :2].reshape(n, 4), F, T, pat.com_vel,
                                pat.foot_pos.reshape(n, 6), pat.foot_vel.reshape(n, 6), pat.step, pat.ds,
                                pat.to_liftoff]).astype(float)
        assert rows.shape == (n, self._ROW_TO_LIFTOFF + 2), rows.shape  # the _ROW_* indices match the columns
        return rows

    def _planned_share(self, p: dict, row: list[float], rho: list[float], floor: list[float]) -> np.ndarray:
        """λ_f,d (2, 3) of the ideal wrench (no balance feedback) with the loads ρ and load floors: balance.distribute
        of Λ_id, on the plan row's floats (row: one `_plan_rows` row, which holds pat.ideal_wrench, the CoM, the TCPs
        and the contacts of sample k; the same values and operations, tests/test_balance.py checks it bit for bit)."""
        F, T, C, P, c = self._ROW_F, self._ROW_T, self._ROW_COM, self._ROW_TCP, self._ROW_CONTACT
        Fz = row[F + 2]
        r0, r1, _, _, rx, ry = distribute_scalars(p, row[F], row[F + 1], Fz, row[T], row[T + 1], row[C], row[C + 1],
                                                  row[C + 2], row[P], row[P + 1], row[P + 2], row[P + 3],
                                                  float(rho[0]), float(rho[1]), row[c] != 0.0 and row[c + 1] != 0.0,
                                                  self.sole_half, floor)
        return foot_wrenches(Fz, r0, r1, rx, ry)

    def initial_configuration(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(base position, base quaternion w-x-y-z, joints) of the planned start pose, for the simulator."""
        q = self.q_ik
        x, y, z, w = q[3:7]
        return q[:3].copy(), np.array([w, x, y, z]), q[7:].copy()

    # ----- sensing ----------------------------------------------------------------------------------
    @staticmethod
    def _wrench_rows(F: list, Tq: list, tcp_p: list, ft: list
                     ) -> tuple[list[tuple[float, float, float]], list[tuple[float, float, float]]]:
        """λ_f = A_TF λ_f,m (7): [T_x, T_y, F_z] of the ground on each foot about its TCP, torso frame, as two rows
        of Python floats. F, Tq: the FT readings (2, 3) in the site frames; tcp_p: the TCP positions (2, 3); ft: the
        FT site placements (rotation rows (3, 3), position (3)) of both feet (LolaKinematics.measured_points).

        The FT sensor measures the ankle's wrench on the foot; the ground's wrench on the foot is its negative
        minus the static weight of the foot below the sensor. The wrench is then moved to the TCP and rotated
        into the torso frame by the measured kinematics: the SE3 action on a force, f_T = R f_site,
        τ_T = R τ_site + p × f_T with (R, p) the FT site placement relative to the TCP (what pinocchio's
        SE3.act on a Force computes), written out in scalars since only [τ_x, τ_y, f_z] are needed.

        Returns (torso rows, foot rows): the second is the same wrench about the TCP in the foot's own axes (the FT
        site's, which the TCP shares: models/lola.xml), for the CoP calculator, which the paper computes "in the
        foot plane" where the pads and the boundaries of Fig. 10 lie. Up to 2026-12-15 the CoP was computed from
        the torso rows: off by the factor cos γ of the foot's tilt against the torso and by the tangential force
        mixed into T_x, T_y (found in review; ~3 % at the tilt limit).
        """
        w, rc = _FOOT_WEIGHT, _FOOT_COM_Z
        rows, foot_rows = [], []
        for f in range(2):
            ((r00, r01, r02), (r10, r11, r12), (r20, r21, r22)), (px, py, pz) = ft[f]
            tx, ty, tz = tcp_p[f]
            px, py, pz = px - tx, py - ty, pz - tz
            mg0, mg1, mg2 = -w * r20, -w * r21, -w * r22  # m g_T in the site frame (g_T = (0, 0, -g), torso)
            fx, fy, fz = -F[f][0] - mg0, -F[f][1] - mg1, -F[f][2] - mg2  # f_site
            ux = -Tq[f][0] + rc * mg1  # τ_site = −τ_m − r_c × m g with r_c = (0, 0, rc)
            uy = -Tq[f][1] - rc * mg0
            uz = -Tq[f][2]
            gx = r00 * fx + r01 * fy + r02 * fz  # f_T = R f_site
            gy = r10 * fx + r11 * fy + r12 * fz
            gz = r20 * fx + r21 * fy + r22 * fz
            rows.append((r00 * ux + r01 * uy + r02 * uz + (py * gz - pz * gy),  # τ_T = R τ_site + p × f_T
                         r10 * ux + r11 * uy + r12 * uz + (pz * gx - px * gz), gz))
            qx = r00 * px + r10 * py + r20 * pz  # p in the foot's axes: Rᵀ p
            qy = r01 * px + r11 * py + r21 * pz
            qz = r02 * px + r12 * py + r22 * pz
            foot_rows.append((ux + (qy * fz - qz * fy), uy + (qz * fx - qx * fz), fz))  # τ_F = τ_site + q × f_site
        return rows, foot_rows

    def planned_blend(self, k: int) -> np.ndarray:
        """Planned b_f of (5): 0 -> 1 over hybrid.t_blend after the planned touchdown, 1 -> 0 over t_blend after
        the planned lift-off (hybrid.blend_out_after_liftoff on) or before it (off, the default).

        The paper gives b_f's purpose ("smoothly switch from position to force control and vice versa") and
        says the position-control part (9)/(10) drives the modifications back "once the respective foot is in
        the air", not the timing. Default (off): b_f falls in the last t_blend of planned contact. That order
        has a known weakness in a late contact: the trailing foot still carries the robot while (10) drives its
        height modification to the other foot's, so the loaded leg extends by the leading foot's search depth
        (`footlab trace --scenario step_off --set platform.height=0.02`: the trailing foot's load rises from
        ~500 to ~1000 N in that ramp). Ramping after the lift-off removes that push, but over a grid of step_off
        heights and edge gaps it kept the robot up no more often (`footlab sweep --scenario step_off --grid
        platform.height=0.005:0.03:6 --grid platform.gap=0.15:0.3:4`: ref 7/24 before vs 5/24 after, new 8/24
        vs 6/24), so it is an option, not the default. `hybrid.release_load` (default 100 N) removes the push in
        either order: a foot still loaded in its blend-out phase stays force-controlled (`_gate_release`).

        A copy of row k of the whole plan's b_f, cached per (pattern, t_blend, order)."""
        pat, p = self.pattern, self.params.values
        tb, after = p["hybrid.t_blend"], bool(p["hybrid.blend_out_after_liftoff"])
        cache = getattr(self, "_blend_cache", None)
        if cache is None or cache[0] is not pat or cache[1] != (tb, after):
            b_in = np.minimum(1.0, pat.since_touchdown / tb)
            if after:
                b = np.where(pat.contact, b_in, np.maximum(0.0, 1.0 - pat.since_liftoff / tb))
            else:
                b = np.where(pat.contact, np.minimum(b_in, pat.to_liftoff / tb), 0.0)
            cache = self._blend_cache = (pat, (tb, after), b)
        return cache[2][k].copy()

    def _v_full_both(self, c_z: float) -> np.ndarray:
        """(2, 3, 3) static full-contact V = U^-1 (13) for both feet, cached per c_z."""
        if getattr(self, "_v_full_cz", None) != c_z:
            Vf = v_full(self.layout, c_z)
            self._v_full_cache, self._v_full_cz = np.stack([Vf, Vf]), c_z
        return self._v_full_cache

    # ----- the control tick -------------------------------------------------------------------------
    def _sync_params(self) -> None:
        """Live edits reach the method modules at the next tick (the ParamSet history grows on every edit)."""
        if len(self.params.history) == self._params_seen:
            return
        self._params_seen = len(self.params.history)
        p = self.params.values
        for ec in self.early:
            ec.update_params(p)
        self.com_accel.update_params(p)
        for pipe in self.partial:
            pipe.enabled = bool(p["partial.enabled"])
            pipe.cop.load_frac = p["partial.cop_load_frac"]
            pipe.estimator.dt_c, pipe.estimator.margin_d = p["partial.dt_c"], p["partial.margin_d"]
            pipe.model.set_time_constant(p["partial.T_V"])
            if pipe.model.c_z != p["hybrid.c_z"]:
                pipe.model.c_z = p["hybrid.c_z"]
                pipe.model.v_full = v_full(self.layout, p["hybrid.c_z"])

    def step(self, s: SensorFrame) -> JointCommand:
        """One control tick (1 ms): sensors in, joint position targets out.

        Two- and three-vectors are handled as Python floats (numpy's per-call overhead dominates below ~10
        elements); the plan row of this tick comes from `_plan_rows` in one tolist."""
        self._sync_params()
        p = self.params.values
        k = self.plan_index(s.t)
        if p["pattern.hold_for_contact"]:
            k = self._hold_for_contact(p, s, k)
        row = self._plan_rows[k].tolist()
        tcp_p, ft, com_z = self.kin.measured_points(s.q)
        lam_rows, foot_rows = self._wrench_rows(s.ft_force_foot.tolist(), s.ft_torque_foot.tolist(), tcp_p,
                                                ft)  # (7); foot_rows: the same in the foot's axes, for the CoP
        lam = np.array(lam_rows)
        incl_x, incl_y = s.incl.tolist()
        # The CoM over each TCP along the torso's z axis [m]: z_c − z_TCP = −w_f,3 of (4) as measured, in the torso
        # frame T, in which section "Contact forces through CoM acceleration" describes all quantities of (23)-(26)
        # (and the plan's reference −w_id,3 is). Up to 2026-12-15 this was multiplied by cos φx cos φy, neither the
        # torso-frame value nor the world vertical (that needs the terms −sin φy dx + ..., dropped): found in
        # review; 0.6 mm at 2° of tilt. The safety check below keeps the tilted height.
        heights = [com_z - tcp_p[0][2], com_z - tcp_p[1][2]]
        c = self._ROW_CONTACT
        contact_plan = (row[c] != 0.0, row[c + 1] != 0.0)
        swing = int(row[self._ROW_SWING])
        in_window = row[self._ROW_WINDOW] != 0.0  # the swing foot past 10 % of its planned swing (1 cm up)
        Fx, Fy, Fz = row[self._ROW_F:self._ROW_F + 3]
        Tx, Ty, _ = row[self._ROW_T:self._ROW_T + 3]

        # Early contacts (section "Early contacts"): detection, a_ec, b_f and load modification, (12).
        b = self.planned_blend(k).tolist()  # b_f of both feet as Python floats; as an array for (5) below
        to_liftoff = row[self._ROW_TO_LIFTOFF:self._ROW_TO_LIFTOFF + 2]
        self._gate_release(p, to_liftoff, s.t, b, swing, in_window, lam_rows)
        rho = row[self._ROW_RHO:self._ROW_RHO + 2]
        pads = s.pads.tolist()  # [[4 x bool], [4 x bool]]
        dw_ec, w_dot_id = self._dw_ec, self._w_dot_id
        floor = [0.0, 0.0]  # the early-contact load modification, held through the double-support shift
        for f in range(2):
            ec = self.early[f]
            if self._contact_prev[f] and not contact_plan[f]:
                ec.new_swing()  # planned lift-off: the last step's early contact is over
            self._contact_prev[f] = contact_plan[f]
            w_dot_id[2] = row[self._ROW_WDOT + f]  # ż_f,id − ż_c,id
            # Its window: planned in the air (past 10 % of the swing, DS not begun) and sensed in the air at some
            # tick since the planned lift-off (pads open, F_z < F_air), which ec decides (controllers.early_contact).
            out = ec.step(s.t, swing == f and in_window, contact_plan[f], pads[f], lam_rows[f][2], w_dot_id,
                          b[f], rho[f], Fz, in_swing=swing == f)
            if ec.detected:  # the module hands back to the plan once the plan catches up
                b[f] = out.b_f
                rho[f], rho[1 - f] = out.rho_f, 1.0 - out.rho_f
                floor[f] = ec.rho_floor
            dw_ec[f] = out.dw_ec

        # Balance control (1) and force distribution.
        dTx, dTy = balance_torque_scalars(p, incl_x, incl_y, *s.incl_rate.tolist())  # (1)
        dT = np.array([dTx, dTy, 0.0])
        z_err, zd_err = self._com_height_error(heights, rho, row[self._ROW_COM + 2])
        Fz_mod = Fz
        if not p["com_accel.enabled"]:
            Fz_mod = Fz + height_force(p, z_err, zd_err)
            if Fz_mod > 0.0:
                for f in range(2):  # the modified load is F_z,ec in newtons of the total actually distributed
                    if floor[f] > 0.0:
                        binding = rho[f] == floor[f]
                        floor[f] *= Fz / Fz_mod
                        if binding:
                            rho[f], rho[1 - f] = floor[f], 1.0 - floor[f]
        cx, cy, cz = row[self._ROW_COM:self._ROW_COM + 3]
        x0, y0, x1, y1 = row[self._ROW_TCP:self._ROW_TCP + 4]
        r0, r1, pdx, pdy, rx, ry = distribute_scalars(p, Fx, Fy, Fz_mod, Tx + dTx, Ty + dTy, cx, cy, cz, x0, y0,
                                                      x1, y1, rho[0], rho[1], contact_plan[0] and contact_plan[1],
                                                      self.sole_half, floor, b[1] if b[1] < b[0] else b[0])
        for f, r_f in ((0, r0), (1, r1)):
            if floor[f] > 0.0:
                self.early[f].distributed(r_f, floor[f])  # the floor is handed back once it stops binding
        Fz0, Fz1 = r0 * Fz_mod, r1 * Fz_mod
        sole = self.sole_half
        tx0, ty0 = foot_torques(p, rx, ry, lam_rows[0][2], Fz0, sole)
        tx1, ty1 = foot_torques(p, rx, ry, lam_rows[1][2], Fz1, sole)
        lam_d = np.array([[tx0, ty0, Fz0], [tx1, ty1, Fz1]])
        rho_d, cop_desired = np.array([r0, r1]), np.array([pdx, pdy])
        # The plan's own share of λ_f,d (no feedback), differentiated for λ̇_f,d in (8): precomputed, or
        # online while an early contact modifies the loads.
        if rho[0] == row[self._ROW_RHO]:
            lam_ff = self._lam_ff_plan[k]
        else:
            lam_ff = self._planned_share(p, row, rho, floor)

        # Contact model: static V_full (13), or V_f(t) of the partial-foothold pipeline (Fig. 9) in (21).
        V_full = self._v_full_both(p["hybrid.c_z"])
        V = V_full
        for f in range(2):
            pipe = self.partial[f]
            V_f = pipe.step(foot_rows[f], pads[f], swing == f and not self.early[f].detected)
            if pipe.enabled and V_f is not pipe.model.v_full:
                if V is V_full:
                    V = V_full.copy()
                V[f] = control_matrix(V_f, V_full[f], p["partial.g_p"])

        # Contact forces through CoM acceleration (23)-(26), added to ẇ_f,λ of (8).
        # z_c of (25): the measured height over the loaded feet, or the method's own offset Δz_c (27)
        zh = self.com_accel.own_height_error() if p["com_accel.own_offset"] else (z_err, zd_err)
        # (26)'s anti-windup: the feet whose Δz sits at hybrid.max_dz (last tick's), only while the method is on
        held = held_heights(self.hybrid.dw, p["hybrid.max_dz"]) if self.com_accel.enabled else (0.0, 0.0)
        ca = self.com_accel.step(Fz0 - lam_rows[0][2], Fz1 - lam_rows[1][2], any(pads[0]), any(pads[1]), *zh,
                                 held=held)
        extra_lambda = self._extra_lambda
        extra_lambda[0, 2], extra_lambda[1, 2] = ca.dw_l3, ca.dw_r3

        # Hybrid position/force control (2)-(10); early-contact feed-forward (11) outside the blend.
        b = np.array(b)
        dw = self.hybrid.step(p, lam_d, lam, b, V, lam_ff, extra=dw_ec, extra_lambda=extra_lambda)
        dw_dot = self.hybrid.dw_dot

        # w_mod = w_id + Δw (2) -> task-space targets -> velocity IK: z and ż of each TCP, the tilt (4) as R and ω.
        dwl, ddl = dw.tolist(), dw_dot.tolist()
        self.max_abs_dz = max(self.max_abs_dz, abs(dwl[0][2]), abs(dwl[1][2]))  # for result(): drift, limits
        fp, fv = self._ROW_FOOT_POS, self._ROW_FOOT_VEL
        foot_pos = [[row[fp], row[fp + 1], row[fp + 2] + dwl[0][2]],
                    [row[fp + 3], row[fp + 4], row[fp + 5] + dwl[1][2]]]
        foot_vel = [[row[fv], row[fv + 1], row[fv + 2] + ddl[0][2]],
                    [row[fv + 3], row[fv + 4], row[fv + 5] + ddl[1][2]]]
        omega = [foot_omega(dwl[0][0], dwl[0][1], ddl[0][0], ddl[0][1]),
                 foot_omega(dwl[1][0], dwl[1][1], ddl[1][0], ddl[1][1])]
        foot_R = foot_rotations(dwl)
        cv = self._ROW_COM_VEL
        self.q_ik, qd = self.kin.ik_step(self.q_ik, [cx, cy, cz], row[cv:cv + 3], foot_pos, foot_vel, foot_R, omega,
                                         self.dt, p["ik.gain"])

        stop = self._fall_check(s, (heights[1] if heights[1] > heights[0] else heights[0])  # max(heights)
                                * math.cos(incl_x) * math.cos(incl_y))
        self._record(s, k, row, lam_d, lam, rho_d, cop_desired, b, dw, dw_dot, dw_ec, dT, V, swing)
        return JointCommand(self.q_ik[7:].copy(), qd[6:].copy(), stop)

    def _gate_release(self, p, to_liftoff: list, t: float, b: np.ndarray | list[float], swing: int, in_window: bool,
                      lam_rows) -> None:
        """hybrid.release_load: a foot in its blend-out phase (the last t_blend of planned contact, or its swing
        before 10 % of it, the window's planned part) keeps b_f = 1 while its measured F_z exceeds the threshold, then
        ramps out over t_blend from the last loaded tick: b_f = max(planned, 1 − (t − t_loaded) / t_blend).

        Why: in a late contact the trailing foot still carries the robot at its planned lift-off. With b_f
        planned by time alone, position control (10) then drives its height modification to the leading foot's
        (searching downward), so the loaded leg extends by the search depth: step_down 4 cm ref, the trailing
        foot pushed 1165 N in the 60 ms after its lift-off (CoM 0.85 m/s forward, plan 0.57). Held in force
        control, its desired load (ρ = 0) retracts it instead and it leaves the ground when unloaded. On flat
        ground it acts at every step as well (the trailing foot carries ~140-180 N when its blend-out begins;
        held 77-97 ms more). to_liftoff: the plan's time to each foot's lift-off at this tick [s]."""
        thr = p["hybrid.release_load"]
        if thr <= 0.0:
            return
        tb = p["hybrid.t_blend"]
        for f in range(2):
            releasing = to_liftoff[f] < tb or (swing == f and not in_window)
            if releasing and lam_rows[f][2] > thr:
                self._loaded_at[f] = t
            t0 = self._loaded_at[f]
            if t0 is None:
                continue
            if not releasing and t - t0 >= tb:
                self._loaded_at[f] = None
                continue
            b[f] = max(b[f], 1.0 - (t - t0) / tb)

    def plan_index(self, t: float) -> int:
        """The plan sample at sensor time t: t − plan_hold on the plan's clock (pat.index, inlined)."""
        k = int(round((t - self.plan_hold) / self.dt))
        last = len(self._plan_rows) - 1
        return 0 if k < 0 else (last if k > last else k)

    def _hold_for_contact(self, p, s: SensorFrame, k: int) -> int:
        """pattern.hold_for_contact (our choice, not in the paper): in planned double support, while the
        leading foot (the later planned touchdown) has no pad switch closed, the plan's clock stops, for at most
        pattern.hold_max per double support; the sample k is then held.

        Why: on this model a purely time-based plan shifts the load and the ZMP onto a leading foot that is not
        yet down after an unplanned step-down. The trailing foot then carries the robot on its toe, behind the
        CoM, and its ground force pitches the robot forward (step_off 1 cm: +18 to +45 N m about the CoM for
        ~120 ms, +11 deg/s at lift-off), which a push of the same CoM speed does not do. The paper keeps the
        original step timing for early contacts ("Early contacts") and says nothing of late ones.

        Limit: the held sample is the touchdown's, where the leading foot's b_f (ramping up after the planned
        touchdown) is still ~0, so that foot waits position-controlled and does not search for lower ground;
        it helps for a few cm (ref walks step_off 1-2 cm and step_down 2-4 cm), not 6 cm (new: 133 ms held,
        b_f = 0 throughout, loaded only after the hold)."""
        pat = self.pattern
        c = pat.contact[k]
        if not (c[0] and c[1]):
            self._held_this_ds = 0.0
            return k
        since = pat.since_touchdown[k]
        lead = 0 if since[0] < since[1] else 1
        if not math.isfinite(since[lead]) or any(s.pads[lead]) or self._held_this_ds >= p["pattern.hold_max"]:
            return k
        self.plan_hold += self.dt  # from the next tick on, plan_index lands on this k again
        self._held_this_ds += self.dt
        return k

    def _record(self, s, k, row, lam_d, lam, rho, cop_desired, b, dw, dw_dot, dw_ec, dT, V, swing) -> None:
        """Expose this tick's intermediate values as named signals (references, no copies of big data).

        Arrays that a later tick writes into (Δw, Δẇ_ec) are copied; the others are new every tick (dw_dot too:
        HybridControl.step builds a new Δẇ each tick)."""
        (p0, p1), (e0, e1), ca = self.partial, self.early, self.com_accel
        est = (p0.estimator.out, p1.estimator.out)
        self.signals = {
            "t": s.t, "k": k, "plan_hold": self.plan_hold, "incl": s.incl, "incl_rate": s.incl_rate,
            "incl_desired": self._zero2,
            "lambda_d": lam_d, "lambda": lam, "force_error": self.hybrid.force_error, "rho": rho, "b": b,
            "dw": dw.copy(), "dw_dot": dw_dot, "dw_ec": dw_ec.copy(), "delta_T_com": dT,
            "cop_desired": cop_desired, "V": V,
            "V_raw": (p0.model.out.v_f_raw, p1.model.out.v_f_raw),
            "pads_raw": s.pads, "code_raw": (est[0].raw_code, est[1].raw_code),
            "code_enh": (est[0].enhanced_code, est[1].enhanced_code),
            "cop_foot": (p0.cop.out.cop_foot_xy, p1.cop.out.cop_foot_xy),
            "boundaries": (est[0].boundary_segments, est[1].boundary_segments),
            "a_ec": (e0.a_ec, e1.a_ec), "ec_detected": (e0.detected, e1.detected),
            "ec_window": (e0.window_open, e1.window_open), "a_contact": (ca.a_l, ca.a_r),
            "ddz_c": ca.ddz_c, "ddz_c_h": ca.ddz_c_h, "com_accel_integral": ca.integral, "com_accel_offset": ca.offset,
            "com_height": self.com_height, "com_height_ref": row[self._ROW_COM + 2],
            "step": int(row[self._ROW_STEP]), "swing": swing, "ds": row[self._ROW_DS] != 0.0, "status": self.status,
        }

    def _com_height_error(self, heights: list[float], rho: np.ndarray | list[float], z_ref: float
                          ) -> tuple[float, float]:
        """z_c,ref − z_c and its rate, z_c = Σ ρ_f h_f the CoM height over the loaded feet (kinematics, torso frame:
        h_f over foot f along the torso's z axis, weighted by the relative loads). ρ: (2,) array or two floats;
        computed on Python floats, z_c handed on as a numpy float (as the array arithmetic gave it: `com_height`,
        the signal and result()).

        The rate is Σ ρ_f ḣ_f, each foot's own height rate, not d/dt Σ ρ_f h_f: with the feet at different heights
        (a board) a change of the loads alone moved the differenced mix by up to 0.74 m/s while the CoM moved at
        0.10 m/s (step_down 6 cm at 8.117 s; found in review), a false CoM speed in the D term of (25)."""
        r0, r1 = rho.tolist() if isinstance(rho, np.ndarray) else (float(rho[0]), float(rho[1]))
        h0, h1 = heights
        z = np.float64(r0 * h0 + r1 * h1)
        prev = self._h_prev
        zd_raw = 0.0 if prev is None else (r0 * (h0 - prev[0]) + r1 * (h1 - prev[1])) / self.dt
        self._h_prev = [h0, h1]
        zd = float(self._zd_filter(zd_raw))
        self.com_height = z
        return z_ref - z, -zd

    def _fall_check(self, s: SensorFrame, height: float) -> bool:
        """Stop like LOLA's safety shutdown: torso inclination, or CoM height over the lowest foot, past a limit."""
        if self.status == "fell":
            return True
        p = self.params.values
        incl_x, incl_y = s.incl.tolist()
        incl_deg = math.degrees(max(abs(incl_x), abs(incl_y)))
        reason = ""
        if incl_deg > p["safety.max_incl_deg"]:
            reason = f"torso inclination {incl_deg:.1f} deg > {p['safety.max_incl_deg']:g} deg"
        elif height < p["safety.min_com_height"]:
            reason = f"CoM height {height:.3f} m < {p['safety.min_com_height']:g} m"
        if reason:
            self.status, self.fall_time, self.fall_reason = "fell", s.t, reason
            return True
        return False
