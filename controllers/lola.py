"""The LOLA control core: `LolaController.step(sensors) -> JointCommand` at 1 kHz.

Signal flow of Fig. 3 in Sygulla & Rixen (2020): ideal walking pattern (walking_pattern.py) → balance control and
force distribution (balance.py, eq. 1) → hybrid position/force control per foot (hybrid_control.py, eqs 2-10,
with the methods of the paper plugged in: early contacts (11)-(12), partial footholds (21), CoM acceleration
(26)) → velocity-level inverse kinematics (lola_kinematics.py) → joint position targets. Fall detection shuts
the joints down like LOLA's safety stop. Imports numpy and pinocchio only: it could run on the robot.
"""
from __future__ import annotations

from typing import Iterable

import numpy as np

from controllers import balance, hybrid_control, walking_pattern
from controllers.balance import balance_torque, distribute, height_force
from controllers.com_acceleration import ComAcceleration
from controllers.contact_model import PadLayout, v_full
from controllers.early_contact import EarlyContact
from controllers.partial_footholds import PartialFootholdPipeline, control_matrix
from controllers.hybrid_control import HybridControl
from controllers.lola_kinematics import LolaKinematics
from controllers.lowpass import LowPass2
from controllers.params import Param, ParamSet
from controllers.types import JointCommand, SensorFrame

# Part of the foot below the FT sensor (models/lola.xml, body *_foot): compensated statically.
FOOT_MASS_BELOW_FT = 1.2  # [kg]
FOOT_COM_BELOW_FT = np.array([0.0, 0.0, -0.045])  # [m], FT site frame
GRAVITY = 9.81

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
    """Every LOLA parameter, in slider order."""
    from controllers import com_acceleration, early_contact, partial_footholds

    decls: list[Param] = []
    for mod in (walking_pattern, balance, hybrid_control, early_contact, partial_footholds, com_acceleration):
        decls += mod.PARAMS
    return decls + CORE_PARAMS


def cross3(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """a × b for 3-vectors (np.cross costs ~40 us a call, this ~1 us)."""
    return np.array([a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]])


def foot_rotation(sin_gx: float, sin_gy: float) -> np.ndarray:
    """Foot orientation for tilt coordinates [sin γx, sin γy] (4): rotations about the torso x and y axes."""
    gx, gy = np.arcsin(sin_gx), np.arcsin(sin_gy)
    cx, sx, cy, sy = np.cos(gx), np.sin(gx), np.cos(gy), np.sin(gy)
    Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
    Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
    return Rx @ Ry


class LolaController:
    """LOLA's walking controller. Construct, then call `step` once per servo tick (dt = 1 ms)."""

    def __init__(self, robot_path: str, params: ParamSet | None = None, dt: float = 0.001):
        self.dt = dt
        self.params = params if params is not None else ParamSet.from_decls(lola_param_decls())
        self.kin = LolaKinematics(robot_path)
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
        self.pattern = walking_pattern.plan_walk(p, self.kin.mass, self.dt)
        j0 = np.array([0, 0, -0.5, 1.0, -0.5, 0] * 2, float)
        q0 = self.kin.full_q(j0, (0.0, 0.0, 1.0))
        self.q_ik = self.kin.solve_pose(q0, self.pattern.com[0], self.pattern.foot_pos[0], iters=60)
        self.hybrid.reset()
        self.early = [EarlyContact(p, self.dt) for _ in range(2)]
        self.partial = [PartialFootholdPipeline(self.kin.mass * walking_pattern.GRAVITY, p["hybrid.c_z"],
                                                self.layout, self.dt, p) for _ in range(2)]
        self.com_accel = ComAcceleration(p, self.dt)
        self._params_seen = len(self.params.history)
        self.status, self.fall_time, self.fall_reason = "walking", None, ""
        self._z_prev: float | None = None
        self._zd_filter = LowPass2(0.02, self.dt)
        self.com_height = float(self.pattern.com[0, 2])


    def initial_configuration(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(base position, base quaternion w-x-y-z, joints) of the planned start pose, for the simulator."""
        q = self.q_ik
        x, y, z, w = q[3:7]
        return q[:3].copy(), np.array([w, x, y, z]), q[7:].copy()

    # ----- sensing ----------------------------------------------------------------------------------
    def measured_wrenches(self, s: SensorFrame, tcp_T, ft_T) -> np.ndarray:
        """λ_f = A_TF λ_f,m (7): [T_x, T_y, F_z] of the ground on each foot about its TCP, torso frame. (2, 3)"""
        lam = np.zeros((2, 3))
        g_T = np.array([0.0, 0.0, -GRAVITY])
        for f in range(2):
            R = ft_T[f].rotation
            f_grf = -(R @ s.ft_force_foot[f]) - FOOT_MASS_BELOW_FT * g_T
            r_c = R @ FOOT_COM_BELOW_FT
            tau_site = -(R @ s.ft_torque_foot[f]) - cross3(r_c, FOOT_MASS_BELOW_FT * g_T)
            tau_tcp = tau_site + cross3(ft_T[f].translation - tcp_T[f].translation, f_grf)
            lam[f] = [tau_tcp[0], tau_tcp[1], f_grf[2]]
        return lam

    def planned_blend(self, k: int) -> np.ndarray:
        """Planned b_f: 1 in planned contact, ramped over hybrid.t_blend after touchdown and before lift-off."""
        pat, tb = self.pattern, self.params["hybrid.t_blend"]
        b = np.minimum(pat.since_touchdown[k] / tb, pat.to_liftoff[k] / tb)
        return np.where(pat.contact[k], np.clip(b, 0.0, 1.0), 0.0)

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
            if pipe.model.c_z != p["hybrid.c_z"]:
                pipe.model.c_z = p["hybrid.c_z"]
                pipe.model.v_full = v_full(self.layout, p["hybrid.c_z"])

    def step(self, s: SensorFrame) -> JointCommand:
        """One control tick (1 ms): sensors in, joint position targets out."""
        self._sync_params()
        p = self.params.values
        pat = self.pattern
        k = pat.index(s.t)
        tcp_T, ft_T, com_T = self.kin.measured_frames(s.q)
        lam = self.measured_wrenches(s, tcp_T, ft_T)
        pads_any = s.pads.any(axis=1)

        # Early contacts (section "Early contacts"): detection, a_ec, b_f and load modification, (12).
        b_plan = self.planned_blend(k)
        F_id, T_id = pat.ideal_wrench(k)
        b, rho, contact_plan, dw_ec = b_plan.copy(), pat.rho[k].copy(), pat.contact[k].copy(), np.zeros((2, 3))
        for f in range(2):
            in_window = pat.swing[k] == f and pat.swing_s[k] > 0.1  # swing foot in the air, DS not begun
            w_dot_id = np.array([0.0, 0.0, pat.foot_vel[k, f, 2] - pat.com_vel[k, 2]])
            out = self.early[f].step(s.t, in_window, bool(pat.contact[k, f]), s.pads[f], lam[f, 2], w_dot_id,
                                     b_plan[f], pat.rho[k, f], F_id[2])
            if self.early[f].detected and not pat.contact[k, f]:
                b[f] = out.b_f
                rho[f], rho[1 - f] = out.rho_f, 1.0 - out.rho_f
            dw_ec[f] = out.dw_ec

        # Balance control (1) and force distribution.
        dT = balance_torque(p, s.incl, s.incl_rate)
        z_err, zd_err = self._com_height_error(s, tcp_T, com_T, rho, pat.com[k, 2])
        F_mod = F_id.copy()
        if not p["com_accel.enabled"]:
            F_mod[2] += height_force(p, z_err, zd_err)
        tcp_xy = pat.foot_pos[k, :, :2]
        dist = distribute(p, F_mod, T_id + dT, pat.com[k], tcp_xy, rho, contact_plan, self.sole_half)
        lam_d = dist.lambda_d_torso
        # The plan's own share of λ_f,d (no feedback), differentiated for λ̇_f,d in (8).
        lam_ff = distribute(p, F_id, T_id, pat.com[k], tcp_xy, rho, contact_plan, self.sole_half).lambda_d_torso

        # Contact model: static V_full (13), or V_f(t) of the partial-foothold pipeline (Fig. 9) in (21).
        V_full = self._v_full_both(p["hybrid.c_z"])
        V = V_full.copy()
        for f in range(2):
            in_swing = bool(pat.swing[k] == f) and not self.early[f].detected
            V_f = self.partial[f].step(lam[f], s.pads[f], in_swing)
            if self.partial[f].enabled:
                V[f] = control_matrix(V_f, V_full[f], p["partial.g_p"])

        # Contact forces through CoM acceleration (23)-(26), added to ẇ_f,λ of (8).
        e = lam_d[:, 2] - lam[:, 2]
        ca = self.com_accel.step(e[0], e[1], bool(pads_any[0]), bool(pads_any[1]), z_err, zd_err)
        extra_lambda = np.zeros((2, 3))
        extra_lambda[:, 2] = [ca.dw_l3, ca.dw_r3]

        # Hybrid position/force control (2)-(10); early-contact feed-forward (11) outside the blend.
        dw = self.hybrid.step(p, lam_d, lam, b, V, lam_ff, extra=dw_ec, extra_lambda=extra_lambda)
        dw_dot = self.hybrid.dw_dot

        # w_mod -> task-space targets -> velocity IK.
        foot_pos = pat.foot_pos[k].copy()
        foot_vel = pat.foot_vel[k].copy()
        foot_pos[:, 2] += dw[:, 2]
        foot_vel[:, 2] += dw_dot[:, 2]
        foot_R = np.stack([foot_rotation(dw[f, 0], dw[f, 1]) for f in range(2)])
        omega = np.zeros((2, 3))
        omega[:, :2] = dw_dot[:, :2]
        self.q_ik, qd = self.kin.ik_step(self.q_ik, pat.com[k], pat.com_vel[k], foot_pos, foot_vel, foot_R, omega,
                                         self.dt, p["ik.gain"])

        stop = self._fall_check(s, tcp_T, com_T, pat.contact[k])
        est = [pp.estimator.out for pp in self.partial]
        self.signals = {
            "t": s.t, "k": k, "incl": s.incl, "incl_rate": s.incl_rate, "incl_desired": np.zeros(2),
            "lambda_d": lam_d, "lambda": lam, "force_error": self.hybrid.force_error, "rho": dist.rho, "b": b,
            "dw": dw.copy(), "dw_dot": dw_dot.copy(), "dw_ec": dw_ec, "delta_T_com": dT,
            "cop_desired": dist.cop_desired, "V": V, "V_raw": np.stack([pp.model.out.v_f_raw for pp in self.partial]),
            "pads_raw": s.pads, "code_raw": np.array([e_.raw_code for e_ in est]),
            "code_enh": np.array([e_.enhanced_code for e_ in est]),
            "cop_foot": np.stack([pp.cop.out.cop_foot_xy for pp in self.partial]),
            "boundaries": [e_.boundary_segments for e_ in est],
            "a_ec": np.array([ec.a_ec for ec in self.early]),
            "ec_detected": np.array([ec.detected for ec in self.early]),
            "a_contact": np.array([self.com_accel.a_l, self.com_accel.a_r]),
            "ddz_c": self.com_accel.ddz_c, "ddz_c_h": self.com_accel.ddz_c_h,
            "com_height": self.com_height, "com_height_ref": float(pat.com[k, 2]),
            "step": int(pat.step[k]), "swing": int(pat.swing[k]), "ds": bool(pat.ds[k]), "status": self.status,
        }
        return JointCommand(self.q_ik[7:].copy(), qd[6:].copy(), stop)

    def _com_height_error(self, s: SensorFrame, tcp_T, com_T: np.ndarray, rho: np.ndarray,
                          z_ref: float) -> tuple[float, float]:
        """z_c,ref − z_c and its rate, z_c the CoM height over the loaded feet (kinematics + IMU tilt)."""
        cx, cy = np.cos(s.incl[0]), np.cos(s.incl[1])
        z = sum(rho[f] * -(tcp_T[f].translation[2] - com_T[2]) for f in range(2)) * cx * cy
        zd_raw = 0.0 if self._z_prev is None else (z - self._z_prev) / self.dt
        self._z_prev = z
        zd = float(self._zd_filter(zd_raw))
        self.com_height = z
        return z_ref - z, -zd

    def _fall_check(self, s: SensorFrame, tcp_T, com_T: np.ndarray, contact_planned: np.ndarray) -> bool:
        if self.status == "fell":
            return True
        p = self.params.values
        incl_deg = np.degrees(np.abs(s.incl)).max()
        cx, cy = np.cos(s.incl[0]), np.cos(s.incl[1])
        # CoM height above the lowest TCP, with the torso frame tilted by the IMU inclination (small angles).
        heights = [-(tcp_T[f].translation - com_T)[2] * cx * cy for f in range(2)]
        height = max(heights)
        reason = ""
        if incl_deg > p["safety.max_incl_deg"]:
            reason = f"torso inclination {incl_deg:.1f} deg > {p['safety.max_incl_deg']:g} deg"
        elif height < p["safety.min_com_height"]:
            reason = f"CoM height {height:.3f} m < {p['safety.min_com_height']:g} m"
        if reason:
            self.status, self.fall_time, self.fall_reason = "fell", s.t, reason
            return True
        return False
