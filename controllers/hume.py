"""The Hume control core: `HumeController.step(sensors) -> HumeCommand` at the 0.667 ms servo period.

Signal flow of Fig. 2 in Kim et al. (2016): state estimation (hume_estimator.py, Appendix C, or ground truth by
switch) -> the stepping state machine of Fig. 6a (hume_state_machine.py) with the PIP foot-placement planner at 70 %
of every lift (hume_pip.py, Sec. V) -> the compound tasks of Sec. VI-A/B (hume_tasks.py) and their PID laws (36)
-> WBOSC (hume_wbosc.py, Appendix A) with the contact-switching transitions (1)-(2) and the internal force (42)-(43)
with sensor-based feedback (4)-(5) (hume_internal_force.py) -> desired joint torques and the stance/swing gain
schedule of the joint torque controllers (hume_joint_control.py, run by the actuators' DSPs, i.e. the sim adapter).

Two modes: stepping (`balance`, `platform`) and hold (`wedges45`, `wedges20`: dual support on a disjointed terrain
with an internal force, Sec. VI-B). Imports numpy and pinocchio only: it could run on the robot.
"""
from __future__ import annotations

import math
from typing import Callable

import numpy as np

from controllers import (hume_estimator, hume_internal_force, hume_joint_control, hume_pip, hume_state_machine,
                         hume_tasks, hume_wbosc)
from controllers import hume_internal_force as hif
from controllers import hume_wbosc as wb
from controllers.hume_estimator import BasePosition, LegOdometry, MocapImuEstimator
from controllers.hume_lipm import analyse
from controllers.hume_model import HumeModel, full_configuration, full_velocity
from controllers.hume_pip import FlatSurface, HeightSurface, PipPlanner
from controllers.hume_state_machine import Phase, StepStateMachine
from controllers.hume_tasks import SwingTrajectory, TaskStack, yaw_of
from controllers.hume_types import LEFT, RIGHT, SERVO_DT, HumeCommand, HumeSensorFrame
from controllers.params import Param, ParamSet

SECTION = "Hume core"
FOOT_RADIUS = 0.012  # [m], models/hume.xml point_foot

CORE_PARAMS: list[Param] = [
    Param("controller.hold", 0.0, 0.0, 1.0, "1", "", "Sec. VI-B", SECTION,
          "hold mode: dual support on disjointed terrain (wedges) instead of stepping", kind="bool"),
    Param("com.height", 0.95, 0.7, 1.05, "m", "h", "(11), (44)", SECTION, "CoM height surface base level, world frame"),
    Param("goal.x", 0.0, -5.0, 5.0, "m", "x_d", "(18)", SECTION, "goal x at t = 0, relative to the initial CoM"),
    Param("goal.y", 0.0, -5.0, 5.0, "m", "y_d", "(18)", SECTION, "goal y, relative to the initial CoM"),
    Param("goal.speed", 0.0, -1.0, 1.0, "m/s", "", "Fig. 5", SECTION, "speed of the moving goal along x"),
    Param("goal.x_end", 0.0, -5.0, 10.0, "m", "", "Fig. 5", SECTION, "moving goal stops here (relative; 0 = no limit)"),
    Param("planner.switch_delay", 0.032, 0.0, 0.1, "s", "", "Fig. 4", SECTION,
          "PIP foot switch after nominal touchdown: land transition + half the dual support (Table II)"),
    Param("internal.f_ref", 0.0, -300.0, 300.0, "N", "F_int,ref", "(4), (10)", SECTION,
          "internal force reference in hold mode (Sec. VI-B: 100 N on 45° wedges); 0 in stepping"),
    Param("hold.ellipse_ax", 0.03, 0.0, 0.1, "m", "", "Fig. 8b", SECTION, "CoM ellipse semi-axis along x"),
    Param("hold.ellipse_az", 0.02, 0.0, 0.1, "m", "", "Fig. 8b", SECTION, "CoM ellipse semi-axis along z"),
    Param("hold.period", 4.0, 0.5, 30.0, "s", "", "Fig. 8b", SECTION, "time per ellipse lap"),
    Param("hold.settle", 1.0, 0.0, 10.0, "s", "", "Fig. 8", SECTION, "hold still before the ellipse starts"),
    Param("hold.track_end", 1e9, 0.0, 1e9, "s", "", "Fig. 8c", SECTION,
          "end of ellipse tracking; after it the CoM holds an impedance task (Fig. 8c)"),
    Param("hold.impedance_kx", 30.0, 0.0, 1000.0, "1/s^2", "", "Fig. 8c", SECTION,
          "CoM_x stiffness of the impedance phase (low horizontally; CoM_z keeps its gains)"),
    Param("hold.control_yaw", 0.0, 0.0, 1.0, "1", "", "Sec. VI-B", SECTION,
          "also control body yaw in the wedge hold (off = the paper's [CoM_x, CoM_z, q_Ry, q_Rx]; the planarizer "
          "holds yaw, and with it on the torques differ by < 0.1 N m in our runs)", kind="bool"),
    Param("swing.edge_margin", 0.05, 0.0, 0.2, "m", "", "Sec. V", SECTION,
          "closest-step rule extended to the terrain: footsteps keep this distance from platform edges"),
    Param("safety.max_tilt_deg", 35.0, 5.0, 80.0, "deg", "", "", SECTION, "torso tilt that stops the run (fell)"),
    Param("safety.min_com_height", 0.55, 0.2, 0.9, "m", "", "", SECTION, "CoM height above the stance foot that stops the run"),
]


def hume_param_decls() -> list[Param]:
    """Every Hume controller parameter, in slider order."""
    decls: list[Param] = []
    for mod in (hume_state_machine, hume_pip, hume_tasks, hume_wbosc, hume_internal_force, hume_joint_control,
                hume_estimator):
        decls += mod.PARAMS
    return decls + CORE_PARAMS


class HumeController:
    """Hume's central controller. Construct, place the robot at `initial_configuration()`, then `step()` per tick."""

    def __init__(self, robot_path: str, params: ParamSet, surface: HeightSurface | None = None,
                 ground_height: Callable[[float, float], float] | None = None, dt: float = SERVO_DT,
                 edges_x: tuple[float, ...] = ()):
        self.dt = dt
        self.params = params
        self.p = params.values
        self.hm = HumeModel(robot_path)
        self.surface = surface or FlatSurface(self.p["com.height"])
        self.ground_height = ground_height or (lambda x, y: 0.0)
        self.edges_x = tuple(edges_x)  # x of terrain steps (the platform's edges), known like the height surface
        self.sm = StepStateMachine(self.p)
        self.planner = PipPlanner(self.p)
        self.swing_traj = SwingTrajectory(self.p)
        self.estimator = MocapImuEstimator(self.hm.led_positions_body(), self.p, dt)
        self.odometry = LegOdometry(self.hm)
        self.base_pos = BasePosition(self.p, dt)
        self.f_int_filter = hif.FirstOrderLowPass(self.p["internal.filter_hz"], dt)
        self.pid: dict[str, wb.TaskPid] = {}
        self._pid_specs: dict[tuple[str, tuple[str, ...]], tuple[str, list[str], list[str], list[str]]] = {}
        self.signals: dict[str, object] = {}
        self.tau_last = np.zeros(6)
        self.tau_dual_last = np.zeros(6)
        self.f_d2s = np.zeros(3)
        self.foot_hold = np.zeros(3)
        self.plan: hume_pip.PlanResult | None = None
        self.t_plan = 0.0
        self._pip_path = np.zeros((0, 3))
        self._com_ref = (0.0, 0.0, 0.0)  # com_height_ref() at the last hm.update (once per tick; the stacks read it)
        self.fall_time: float | None = None
        self.fall_reason = ""
        self.t0: float | None = None
        self.com0 = np.zeros(3)
        self.yaw_des = 0.0
        self.hold = self.p["controller.hold"] > 0.5
        if self.hold:
            self.sm.hold(0.0)

    # ----- setup --------------------------------------------------------------------------------------
    def initial_configuration(self, feet_world: np.ndarray, com_world: np.ndarray) -> np.ndarray:
        """Pinocchio configuration (13,) with the feet (sphere centres) at feet_world (2, 3) and the CoM at com_world."""
        q0 = np.zeros(13)
        q0[6] = 1.0
        q0[:3] = [com_world[0], com_world[1], com_world[2]]
        q0[7:] = [0.0, -0.45, 0.9, 0.0, -0.45, 0.9]
        return self.hm.solve_stance(feet_world, com_world, q0)

    def static_torque(self, q: np.ndarray) -> np.ndarray:
        """Joint torques (6,) that hold the robot still at q in dual support (the SEA preload of the start)."""
        self.hm.update(q, np.zeros(12))
        self._com_ref = self.com_height_ref()
        cd = wb.constrained_dynamics(self.hm, (RIGHT, LEFT))
        ts = self._hold_stack(0.0) if self.hold else self._dual_stack()
        terms = wb.task_terms(cd, self.hm, ts.J, ts.Jdqd)
        tau = terms.J_star.T @ wb.task_force(terms, np.zeros(len(ts.J)))
        f_ref = self.p["internal.f_ref"] if self.hold else 0.0
        self.tau_last = tau + self._internal_torque(cd, tau, None, f_ref)[0]
        self.tau_dual_last = self.tau_last.copy()
        return self.tau_last.copy()

    def analysis(self):
        """|eig(A')| of the planner's LIPM analysis (11)-(25) for this run's h, T, t'_x, κ_x."""
        p = self.p
        T = 2 * p["sm.transition"] + p["sm.lift"] + p["sm.land"] + p["sm.dual"]
        return analyse(p["com.height"], T, p["planner.t_prime_x"], p["planner.kappa_x"])

    # ----- state estimation ---------------------------------------------------------------------------
    def _estimate(self, s: HumeSensorFrame) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """(q (13,), v (12,), R) from the estimator or, by switch, the simulator's truth."""
        R_est = self.estimator.step(s.t, s.gyro_body, s.mocap)
        self.R_est = R_est
        if self.p["estimator.use_truth"] > 0.5 and s.truth_quat_wxyz is not None:
            w, x, y, z = s.truth_quat_wxyz
            R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                          [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                          [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
            p_base, v_base, omega = s.truth_pos_world, s.truth_linvel_world, s.truth_angvel_body
        else:
            if not self.estimator.initialized:
                return None, None, None
            R, omega = R_est, s.gyro_body
            r_rel, J_rel = self.odometry.relative_feet(s.q)
            v_base = LegOdometry.velocity(R, omega, s.qd, r_rel, J_rel, self.contact_feet())
            est = self.estimator
            p_base = self.base_pos.step(s.t, v_base, est.p_base_measured if est.fresh else None, est.t_past)
        q = full_configuration(p_base, R, s.q)
        v = full_velocity(R, v_base, omega, s.qd)
        return q, v, R

    def contact_feet(self) -> tuple[int, ...]:
        """Feet the state machine has on the ground (for leg odometry)."""
        if self.sm.phase in (Phase.LIFT, Phase.LAND):
            return (self.sm.stance,)
        return (RIGHT, LEFT)

    # ----- references ---------------------------------------------------------------------------------
    def goal(self, t: float) -> np.ndarray:
        p = self.p
        dx = p["goal.x"] + p["goal.speed"] * t
        if p["goal.x_end"] != 0.0:
            dx = min(dx, p["goal.x_end"]) if p["goal.speed"] >= 0 else max(dx, p["goal.x_end"])
        return self.com0[:2] + np.array([dx, p["goal.y"]])

    def com_height_ref(self) -> tuple[float, float, float]:
        """(z_d, ż_d, z̈_d) on the height surface at the current CoM (world)."""
        hm = self.hm
        x, y = hm.com[0], hm.com[1]
        hx, hy, hxx, hxy, hyy = self.surface.derivatives(x, y)
        vx, vy = hm.com_vel[0], hm.com_vel[1]
        return self.surface.value(x, y), hx * vx + hy * vy, hxx * vx * vx + 2 * hxy * vx * vy + hyy * vy * vy

    def hold_com_ref(self, t: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """Sec. VI-B: constant-speed ellipse in the x-z plane around the initial CoM (Fig. 8b)."""
        p = self.p
        c = self.com0.copy()
        tt = t - p["hold.settle"]
        if tt <= 0.0 or t >= p["hold.track_end"]:
            return c, np.zeros(3), np.zeros(3)
        w = 2 * math.pi / p["hold.period"]
        ax, az = p["hold.ellipse_ax"], p["hold.ellipse_az"]
        ramp = min(1.0, tt / p["hold.period"] * 4)  # ease in over a quarter lap
        pos = c + ramp * np.array([ax * math.sin(w * tt), 0.0, az * (math.cos(w * tt) - 1.0)])
        vel = ramp * np.array([ax * w * math.cos(w * tt), 0.0, -az * w * math.sin(w * tt)])
        acc = ramp * np.array([-ax * w * w * math.sin(w * tt), 0.0, -az * w * w * math.cos(w * tt)])
        return pos, vel, acc

    # ----- tasks --------------------------------------------------------------------------------------
    def _pid(self, group: str, names: tuple[str, ...]) -> wb.TaskPid:
        spec = self._pid_specs.get((group, names))
        if spec is None:  # the PID's key and its gains' registry names, formatted once per task rather than per tick
            pref = {"init": "dual", "dual": "dual", "single": "single", "hold": "hold"}[group]
            spec = (group + ":" + ",".join(names), *([f"wbosc.{pref}.{n}.{g}" for n in names] for g in ("kp", "ki", "kd")))
            self._pid_specs[(group, names)] = spec
        key, k_names, i_names, d_names = spec
        p = self.p
        K = [p[k] for k in k_names]
        I = [p[k] for k in i_names]
        D = [p[k] for k in d_names]
        if group == "hold" and self._t_now >= p["hold.track_end"]:
            K[0] = p["hold.impedance_kx"]
            I[0] = 0.0
        if key not in self.pid:
            self.pid[key] = wb.TaskPid(names, K, I, D)
        pid = self.pid[key]
        pid.i_limit = p["wbosc.integral_limit"]
        pid.K[:], pid.I[:], pid.D[:] = K, I, D  # live edits apply at once
        return pid

    def _dual_stack(self) -> TaskStack:
        """Sec. VI-A dual support [CoM_z, yaw, pitch, roll]; yaw is corrected towards the start yaw."""
        return hume_tasks.dual_task(self.hm, self._com_ref, self.yaw_des)

    def _hold_stack(self, t: float) -> TaskStack:
        yaw = self.yaw_des if self.p["hold.control_yaw"] > 0.5 else None
        return hume_tasks.hold_task(self.hm, self.hold_com_ref(t), yaw)

    def _single_stack(self, t: float) -> TaskStack:
        sm, ph = self.sm, self.sm.phase
        e = sm.elapsed(t)
        if ph == Phase.LIFT:
            foot = self.swing_traj.lift(e, self.p["sm.lift"])
        elif ph == Phase.LAND:
            foot = self.swing_traj.land(e, sm.land_duration)
        else:  # transitions: hold the foot where it touches the ground
            foot = (self.foot_hold, np.zeros(3), np.zeros(3))
        return hume_tasks.single_task(self.hm, sm.swing, self._com_ref, foot)

    def _wbosc(self, feet: tuple[int, ...], ts: TaskStack, group: str, t: float,
               f_trans: np.ndarray | None = None, integrate: bool = True) -> tuple[np.ndarray, wb.ConstrainedDynamics]:
        """τ = J*^T F_task (35)-(36) (+ f_trans on the foot rows, (1)) for the contact set `feet`."""
        cd = wb.constrained_dynamics(self.hm, feet)
        pid = self._pid(group, ts.names)
        if integrate:
            u = pid(ts.e, ts.e_dot, ts.acc_des, self.dt)
        else:
            u = ts.acc_des + pid.K * ts.e + pid.I * pid.integral + pid.D * ts.e_dot
        terms = wb.task_terms(cd, self.hm, ts.J, ts.Jdqd)
        ft = None
        if f_trans is not None:
            ft = np.zeros(len(ts.names))
            ft[-3:] = f_trans
        F = wb.task_force(terms, u, ft)
        self._task_sig = (ts, u, F)
        return terms.J_star.T @ F, cd

    def _internal_torque(self, cd: wb.ConstrainedDynamics, tau_task: np.ndarray, s: HumeSensorFrame | None,
                         f_ref: float) -> tuple[np.ndarray, float, float]:
        """(τ_int (6,), F_int,act, F_int,ref) of (4)/(43) in dual support."""
        W = wb.w_int(self.hm.p_foot[RIGHT], self.hm.p_foot[LEFT])
        it = wb.internal_force_terms(cd, self.hm, W, tau_task)
        F_act = float("nan")
        if s is not None:
            F_act = self.f_int_filter(hif.measured_internal_force(cd, self.hm, W, s.tau_spring))  # (5)
        fb = self.hold and self.p["internal.feedback"] > 0.5 and s is not None
        F_cmd = hif.internal_force_command(f_ref, F_act if fb else f_ref, self.p["internal.k_f"], fb)  # (4)
        return wb.internal_force_torque(it, F_cmd), F_act, f_ref

    # ----- phase events -------------------------------------------------------------------------------
    def _on_enter(self, ph: Phase, t: float, s: HumeSensorFrame) -> None:
        sm, hm = self.sm, self.hm
        if ph == Phase.LIFT_TRANS:
            # (2) with the last dual-support torques: the force the lifting foot carried
            cd = wb.constrained_dynamics(hm, (RIGHT, LEFT))
            self.f_d2s = hif.dual_to_single_force(cd, hm, self.tau_dual_last, sm.swing)
            self.foot_hold = hm.p_foot[sm.swing].copy()
            self.plan = None
            for pid in self.pid.values():  # the swing-foot integrals belong to the previous swing foot
                for i, n in enumerate(pid.names):
                    if n.startswith("foot_"):
                        pid.integral[i] = 0.0
        elif ph == Phase.LIFT:
            # lift above the highest terrain within reach (the platform ahead or behind), not just the lift-off point
            pf = hm.p_foot[sm.swing]
            reach = self.p["planner.max_reach_x"]
            top = max(self.ground_height(x, pf[1]) for x in np.linspace(pf[0] - reach, pf[0] + reach, 17))
            self.swing_traj.start_lift(pf, max(0.0, top + FOOT_RADIUS - pf[2]))
        elif ph == Phase.LAND:
            p_d, v_d, _ = self.swing_traj.lift(self.p["sm.lift"], self.p["sm.lift"])
            self.swing_traj.start_land(p_d, v_d)
            if self.plan is None:  # trigger after the lift end (trigger = 1): plan now
                self._run_planner(t)
        elif ph == Phase.LAND_TRANS:
            self.foot_hold = hm.p_foot[sm.swing].copy()
            # (2): run the dual-support controller once for f_dual->single of the landed foot
            ts = self._dual_stack()
            tau_dual, cd = self._wbosc((RIGHT, LEFT), ts, "dual", t, integrate=False)
            tau_dual = tau_dual + self._internal_torque(cd, tau_dual, None, 0.0)[0]
            self.f_d2s = hif.dual_to_single_force(cd, hm, tau_dual, sm.swing)

    def _run_planner(self, t: float) -> None:
        sm, hm, p = self.sm, self.hm, self.p
        rem_lift = max(0.0, p["sm.lift"] - sm.elapsed(t)) if sm.phase == Phase.LIFT else 0.0
        rem_land = p["sm.land"] if sm.phase == Phase.LIFT else max(0.0, sm.land_duration - sm.elapsed(t))
        t_sw = rem_lift + rem_land + p["planner.switch_delay"]
        stance = hm.p_foot[sm.stance]
        side = 1.0 if sm.swing == LEFT else -1.0
        goal = self.goal(t - (self.t0 or 0.0))
        plan = self.planner.plan(hm.com[:2], hm.com_vel[:2], stance, t_sw, goal, side, self.surface)
        plan = plan._replace(footstep=self.avoid_edges(plan.footstep))
        ground = self.ground_height(plan.footstep[0], plan.footstep[1])
        if abs(ground + FOOT_RADIUS - stance[2]) > 1e-3:  # landing on another level: replan with that pivot height
            plan = self.planner.plan(hm.com[:2], hm.com_vel[:2], stance, t_sw, goal, side, self.surface,
                                     landing_z=ground + FOOT_RADIUS)
            plan = plan._replace(footstep=self.avoid_edges(plan.footstep))
            ground = self.ground_height(plan.footstep[0], plan.footstep[1])
        self.plan = plan
        self.t_plan = t
        xy = np.vstack([plan.path_before[:, 1:3], plan.path_after[:, 1:3]])
        self._pip_path = np.column_stack([xy, [self.surface.value(x, y) for x, y in xy]])
        sm.planned = True
        if sm.phase == Phase.LIFT:
            sm.extend_landing(plan.extension)
        self.swing_traj.p_target = np.array([plan.footstep[0], plan.footstep[1], ground + FOOT_RADIUS])

    def avoid_edges(self, xy: np.ndarray) -> np.ndarray:
        """Closest step at least `swing.edge_margin` from every terrain edge (a point foot on an edge slips)."""
        m = self.p["swing.edge_margin"]
        out = xy.copy()
        for e in self.edges_x:
            if abs(out[0] - e) < m:
                out[0] = e - m if out[0] < e else e + m
        return out

    # ----- the servo tick -----------------------------------------------------------------------------
    def step(self, s: HumeSensorFrame) -> HumeCommand:
        t = s.t
        self._t_now = t
        if self.t0 is None:
            self.t0 = t
        q, v, R = self._estimate(s)
        hm, sm, p = self.hm, self.sm, self.p
        if q is None:  # waiting for the first mocap frame: hold the supported start's torques
            self.t0 = None
            return HumeCommand(self.tau_last.copy(), np.ones(6, bool))
        hm.update(q, v)
        self._com_ref = self.com_height_ref()  # a pure function of hm's CoM state: once per tick
        if t == self.t0:
            self.com0 = hm.com.copy()
            self.yaw_des = yaw_of(R)
        if self.fall_time is not None:
            return HumeCommand(np.zeros(6), np.ones(6, bool), stop=True)
        new = sm.update(t, bool(s.contact[sm.swing]))
        if new is not None:
            self._on_enter(new, t, s)
        ph = sm.phase
        if ph == Phase.LIFT and not sm.planned and sm.progress(t) >= p["planner.trigger"]:
            self._run_planner(t)
        f_act = f_ref = float("nan")
        if ph in (Phase.INIT, Phase.DUAL):
            ts = self._dual_stack()
            tau, cd = self._wbosc((RIGHT, LEFT), ts, "init" if ph == Phase.INIT else "dual", t)
            ti, f_act, f_ref = self._internal_torque(cd, tau, s, 0.0)
            tau = tau + ti
            self.tau_dual_last = tau
            stance_mask = np.ones(6, bool)
        elif ph == Phase.HOLD:
            ts = self._hold_stack(t)
            tau, cd = self._wbosc((RIGHT, LEFT), ts, "hold", t)
            ti, f_act, f_ref = self._internal_torque(cd, tau, s, p["internal.f_ref"])
            tau = tau + ti
            stance_mask = np.ones(6, bool)
        else:
            ts = self._single_stack(t)
            f_trans = None
            if ph == Phase.LIFT_TRANS:
                f_trans = hif.transition_weight(sm.elapsed(t), p["sm.transition"], rising=False) * self.f_d2s
            elif ph == Phase.LAND_TRANS:
                f_trans = hif.transition_weight(sm.elapsed(t), p["sm.transition"], rising=True) * self.f_d2s
            tau, cd = self._wbosc((sm.stance,), ts, "single", t, f_trans)
            stance_mask = np.ones(6, bool)
            if ph in (Phase.LIFT, Phase.LAND):
                sw = sm.swing
                stance_mask[3 * sw: 3 * sw + 3] = False
        self.tau_last = tau
        self._check_fall(t, R, s)
        self._signals(t, s, ts, tau, f_act, f_ref, R)
        return HumeCommand(tau, stance_mask, stop=self.fall_time is not None)

    def _check_fall(self, t: float, R: np.ndarray, s: HumeSensorFrame) -> None:
        p = self.p
        tilt = math.degrees(math.acos(max(-1.0, min(1.0, R[2, 2]))))
        lowest = min(self.hm.p_foot[0][2], self.hm.p_foot[1][2])
        reason = ""
        if tilt > p["safety.max_tilt_deg"]:
            reason = f"torso tilt {tilt:.0f} deg"
        elif self.hm.com[2] - lowest < p["safety.min_com_height"]:
            reason = f"CoM {self.hm.com[2] - lowest:.2f} m above the lowest foot"
        elif self.sm.failed:
            reason = "no touchdown after the landing phase"
        if reason:
            self.fall_time, self.fall_reason = t, reason

    def _pip_prediction(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        """The plan's predicted CoM state (x, ẋ), (y, ẏ) at time t (path before the switch, then after)."""
        plan = self.plan
        if plan is None:
            nan = math.nan  # np.array of a list: the same arrays as np.full(2, np.nan), at a third of its cost
            return np.array([nan, nan]), np.array([nan, nan])
        tau = t - self.t_plan
        path = plan.path_before
        if tau > path[-1, 0]:
            tau -= path[-1, 0]
            path = plan.path_after
        i = min(int(round(tau / self.p["planner.integration_dt"])), len(path) - 1)
        row = path[max(i, 0)]
        return np.array([row[1], row[3]]), np.array([row[2], row[4]])

    def _signals(self, t: float, s: HumeSensorFrame, ts: TaskStack, tau: np.ndarray, f_act: float, f_ref: float,
                 R: np.ndarray) -> None:
        """Named signals of this tick for telemetry (app/telemetry/signals.py HUME_SIGNALS) and the workbench overlays."""
        hm, sm, plan = self.hm, self.sm, self.plan
        r20, r21, r22 = R[2].tolist()  # floats: numpy's per-element indexing dominates here
        incl = np.array([math.atan2(r21, r22), math.atan2(-r20, math.hypot(r21, r22))])
        px, py = self._pip_prediction(t)
        sig = {
            "t": t, "phase": int(sm.phase), "phase_name": sm.phase.name, "stance": sm.stance, "steps": sm.steps,
            # hm.com and hm.com_vel are new arrays at every update and never written to: no copies needed
            "com": hm.com, "com_xy": hm.com[:2], "com_vel_xy": hm.com_vel[:2],
            "com_z_des": self._com_ref[0], "task_names": ts.names, "task_err": ts.e,
            "tau_cmd": tau, "tau_meas": s.tau_spring, "incl": incl, "R_est": self.R_est, "R_used": R,
            "f_int_ref": f_ref, "f_int_act": f_act, "contact": s.contact, "feet": hm.p_foot.copy(),
            "pip_pred_x": px, "pip_pred_y": py,
            "pip_act_x": np.array([hm.com[0], hm.com_vel[0]]), "pip_act_y": np.array([hm.com[1], hm.com_vel[1]]),
            "footstep_next": None if plan is None else plan.footstep,
            "footstep": self.swing_traj.p_target if plan is not None else np.array([math.nan] * 3),
            "next_footstep": self.swing_traj.p_target if plan is not None else None,
            "pip_pred": None if plan is None else {"before": plan.path_before, "after": plan.path_after,
                                                   "switch": plan.switch_state, "extension": plan.extension},
            "pip_com_path": self._pip_path if plan is not None else np.zeros((0, 3)),
        }
        if self.hold:
            sig["com_ref"] = self.hold_com_ref(t)[0]
        self.signals = sig
