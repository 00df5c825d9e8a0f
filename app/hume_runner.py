"""The headless Hume loop: sim adapter + controller + metrics, one 0.667 ms servo tick at a time.

`HumeSession` mirrors `app.runner.LolaSession` (tick, run, result, set_param, add_board, params, controller.signals,
sim.model/data, terrain, events, observers, t, done, status), so the CLI, benchmark, workbench and telemetry drive
both robots alike. Metrics use the simulator's ground truth; the controller never sees it unless the
`estimator.use_truth` switch says so.
"""
from __future__ import annotations

import math
from typing import Callable

import mujoco
import numpy as np

from app import scenarios
from app.session_base import SessionEdits, TickTimes, build_param_set
from app.hume_sim import HUME_PLANAR_SCENE, HUME_ROBOT, HUME_SCENE, PARAMS as SIM_PARAMS, HumeSim, SimDiverged, add_wedges
from controllers import hume_wbosc as wb
from controllers.hume import FOOT_RADIUS, HumeController, hume_param_decls
from controllers.hume_pip import FlatSurface, PlatformSurface
from controllers.hume_state_machine import Phase
from controllers.hume_types import LEFT, RIGHT, SERVO_DT
from controllers.params import ParamSet
from models import model_hash
from models.terrain import Terrain, build_spec

HIP_Y = 0.09  # [m], models/hume.xml
SUPPORT_K, SUPPORT_D = 3000.0, 300.0  # [N/m], [N s/m]: the experimenter's hands during the supported start
SUPPORT_KR, SUPPORT_DR = 300.0, 30.0  # [N m/rad], [N m s/rad]


def build_params(scenario: scenarios.Scenario, variant: str, sets: dict[str, object]) -> ParamSet:
    """Registry for a run: robot + sim + scenario declarations, scenario overrides, variant switches, then --set."""
    return build_param_set(hume_param_decls() + SIM_PARAMS + list(scenario.params), scenario, variant, sets)


def rotation_angle_between(A: np.ndarray, B: np.ndarray) -> float:
    """Angle [rad] of the rotation Aᵀ B, both (3, 3): acos((trace(Aᵀ B) − 1) / 2), with trace(Aᵀ B) the sum of
    A ∘ B (no product formed)."""
    c = (float(np.vdot(A, B)) - 1.0) / 2.0
    return math.acos(min(max(c, -1.0), 1.0))


class HumeSession(SessionEdits):
    """One run of Hume in one scenario. Call `tick()` until it returns False, or `run()`."""

    robot = "hume"
    sim_error = SimDiverged
    progress_every = 1500  # ticks between progress callbacks (0.667 ms servo)

    def __init__(self, scenario: str | scenarios.Scenario = "balance", variant: str | None = None,
                 sets: dict[str, object] | None = None, seed: int = 0, duration: float | None = None,
                 params: ParamSet | None = None):
        self._bind_run(scenario, variant, sets, seed, params, build_params)
        v = self.params.values
        self.hold = v["controller.hold"] > 0.5
        self.terrain = self.scenario.build_terrain(v, None) if self.scenario.terrain else Terrain()
        scene = HUME_PLANAR_SCENE if self.hold else HUME_SCENE
        self.scene_path = scene
        self.spec = build_spec(str(scene), self.terrain)
        feet, com = self._initial_stance(v)
        if self.hold:
            contacts = feet - FOOT_RADIUS * self._wedge_normals(v)
            add_wedges(self.spec, np.radians(v["wedge.angle_deg"]), contacts, v["wedge.friction"])
        self.sim = HumeSim(self.spec.compile(), v, seed)
        edges = (v["platform.x"], v["platform.x"] + v["platform.length"]) if "platform.x" in v else ()
        self.controller = HumeController(str(HUME_ROBOT), self.params, self._surface(v), self._ground_height(v),
                                         edges_x=edges)
        q = self.controller.initial_configuration(feet, com)
        tau0 = self.controller.static_torque(q)
        self.sim.set_configuration(q[:3], np.array([q[6], q[3], q[4], q[5]]), q[7:], tau0)
        if self.hold:
            self._place_planarizer(q)
        self.duration = duration if duration is not None else (self.scenario.duration or 10.0)
        self.model_hash = model_hash(HUME_SCENE)
        self.observers: list[Callable[[HumeSession], None]] = []
        self.events: list[tuple[float, str, str]] = []
        self.status = "walking"
        self.error = ""
        self.times = TickTimes(int(self.duration / SERVO_DT) + 10)
        self.com0 = self.sim.com_world()
        self.ticks = 0
        self.wall = 0.0
        self.sensors = None
        self.command = None
        self._init_metrics()

    # ----- setup ------------------------------------------------------------------------------------
    def _initial_stance(self, v: dict) -> tuple[np.ndarray, np.ndarray]:
        """Foot-sphere centres (2, 3) and CoM (3,) of the start pose."""
        if self.hold:
            a = np.radians(v["wedge.angle_deg"])
            hs, fy, cz = v["wedge.half_span"], v["wedge.foot_y"], v["wedge.contact_z"]
            contacts = np.array([[hs, -fy, cz], [-hs, fy, cz]])  # right foot front, left foot rear
            n = np.array([[-np.sin(a), 0, np.cos(a)], [np.sin(a), 0, np.cos(a)]])
            return contacts + FOOT_RADIUS * n, np.array([0.0, 0.0, v["com.height"] + cz - 0.05])
        side = -1.0 if int(v["sm.first_stance"]) == RIGHT else 1.0
        return (np.array([[0.0, -HIP_Y, FOOT_RADIUS], [0.0, HIP_Y, FOOT_RADIUS]]),
                np.array([0.0, side * v["balance.init_shift"] * HIP_Y, v["com.height"]]))

    @staticmethod
    def _wedge_normals(v: dict) -> np.ndarray:
        a = np.radians(v["wedge.angle_deg"])
        return np.array([[-np.sin(a), 0, np.cos(a)], [np.sin(a), 0, np.cos(a)]])

    def _surface(self, v: dict):
        if "platform.x" in v:
            x0, L, r = v["platform.x"], v["platform.length"], v["platform.ramp"]
            return PlatformSurface(v["com.height"], v["platform.height"], x0 - r / 2, x0 + r / 2,
                                   x0 + L - r / 2, x0 + L + r / 2)
        if self.hold:
            return FlatSurface(v["com.height"] + v["wedge.contact_z"] - 0.05)
        return FlatSurface(v["com.height"])

    def _ground_height(self, v: dict):
        if "platform.x" in v:
            x0, L, hgt = v["platform.x"], v["platform.length"], v["platform.height"]
            return lambda x, y: hgt if x0 <= x <= x0 + L else 0.0
        return lambda x, y: 0.0

    def _place_planarizer(self, q: np.ndarray) -> None:
        """Carriage joints consistent with the torso pose (the weld's reference is the torso at qpos0)."""
        m = self.sim.model
        z0 = float(m.body("planarizer_carriage").pos[2])
        R = self.sim.torso_rotation()
        self.sim.set_extra_joint("planarizer_x", q[0])
        self.sim.set_extra_joint("planarizer_z", q[2] - z0)
        self.sim.set_extra_joint("planarizer_pitch", float(np.arctan2(R[0, 2], R[2, 2])))
        self.sim.set_extra_joint("planarizer_roll", 0.0)
        mujoco.mj_forward(m, self.sim.data)

    # ----- metrics ----------------------------------------------------------------------------------
    def _init_metrics(self) -> None:
        self.max_abs_incl = np.zeros(2)
        self.com_err_max = 0.0
        self.orient_err_max = 0.0
        self.est_err_max = 0.0
        self.fint_err_sum = 0.0
        self.fint_err_sensor_sum = 0.0
        self.fint_n = 0
        self.push_dev_max = 0.0
        self.f_int_true = float("nan")

    def _metrics(self) -> None:
        """Ground-truth metrics of this tick (they never feed back into the run). Scalars in Python floats:
        numpy's per-call overhead dominates below ~10 elements."""
        sim, ctl, v = self.sim, self.controller, self.params.values
        t = self.t
        R = sim.torso_rotation()
        r20, r21, r22 = R[2].tolist()
        ix, iy = abs(math.atan2(r21, r22)), abs(math.atan2(-r20, math.hypot(r21, r22)))
        mx, my = self.max_abs_incl.tolist()
        if not (ix <= mx and iy <= my):  # a new maximum (or NaN): as np.maximum
            np.maximum(self.max_abs_incl, [ix, iy], out=self.max_abs_incl)
        settled = t >= v.get("metrics.settle", 0.0)
        phase = ctl.sm.phase
        if phase != Phase.INIT and settled:
            self.orient_err_max = max(self.orient_err_max, math.acos(min(max(r22, -1.0), 1.0)))
            if ctl.estimator.initialized:
                self.est_err_max = max(self.est_err_max, rotation_angle_between(ctl.R_est, R))
            com = sim.data.subtree_com[sim.torso_id].tolist()
            if self.hold:
                ref = ctl.hold_com_ref(t)[0]
                err = float(np.hypot(com[0] - ref[0], com[2] - ref[2]))
                if t < v["hold.track_end"]:
                    self.com_err_max = max(self.com_err_max, err)
                else:
                    self.push_dev_max = max(self.push_dev_max, err)
            else:
                self.com_err_max = max(self.com_err_max, abs(com[2] - ctl.surface.value(com[0], com[1])))
        if self.hold:
            F = sim.foot_contact_wrenches_world()
            feet = sim.data.site_xpos[sim.foot_sites]
            W = wb.w_int(feet[RIGHT], feet[LEFT])
            self.f_int_true = float(W[0] @ F.reshape(-1))
            ref = ctl.signals.get("f_int_ref", float("nan"))
            if settled and abs(ref) > 1e-9:
                self.fint_err_sum += abs(ref - self.f_int_true) / abs(ref)
                self.fint_err_sensor_sum += abs(ref - ctl.signals["f_int_act"]) / abs(ref)
                self.fint_n += 1

    def _external_wrench(self) -> np.ndarray:
        """Supported start (the experimenter's hands) and the scenario's pushes, on the torso CoM."""
        w = np.zeros(6)
        ctl, v, d, sim = self.controller, self.params.values, self.sim.data, self.sim
        if ctl.sm.phase == Phase.INIT:
            p = d.xipos[sim.torso_id]
            if not hasattr(self, "_support_p0"):
                self._support_p0 = p.copy()
            vel = d.qvel[:3]
            w[:2] = -SUPPORT_K * (p[:2] - self._support_p0[:2]) - SUPPORT_D * vel[:2]
            R = sim.torso_rotation()
            rv = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], 0.0]) / 2
            w[3:5] = (-SUPPORT_KR * rv - SUPPORT_DR * (R @ d.qvel[3:6]))[:2]
        ps = v.get("push.start", 1e9)
        if self.t >= ps:
            pushes = [np.array([-v["push.force"], 0, 0]), np.array([0, 0, -v["push.down_force"]]),
                      np.array([v["push.force"], 0, 0])]  # backward, downward, forward (Fig. 8c)
            for k, f in enumerate(pushes):
                t0 = ps + 2.5 * k
                if t0 <= self.t < t0 + v["push.duration"]:
                    w[:3] += f
        return w

    # ----- the loop ---------------------------------------------------------------------------------
    def tick(self) -> bool:
        """One servo tick: read sensors, step the controller, apply, step physics. False when done."""
        if self.done:
            return False
        s, cmd = self._control()
        if cmd.stop:
            self._stop(s.t)
        else:
            self.sim.apply(cmd)
            self.sim.torso_wrench = self._external_wrench()
            self._step_physics(s.t)
            if self.status == "walking" and self.sim.non_foot_contact():
                self.status, self.error = "fell", "a body part other than a foot touched the terrain"
                self.controller.fall_time = self.t
                self.events.append((self.t, "fall", self.error))
        self._metrics()
        self.ticks += 1
        for obs in self.observers:
            obs(self)
        return not self.done

    # ----- results ----------------------------------------------------------------------------------
    def result(self) -> dict:
        ctl = self.controller
        an = ctl.analysis()
        n = max(self.fint_n, 1)
        return {
            **self._result_head(int(ctl.sm.steps)),
            "com_track_err_max_m": self.com_err_max,
            "push_deviation_max_m": self.push_dev_max if self.hold else None,
            "internal_force_err_ratio": self.fint_err_sum / n if self.fint_n else None,
            "internal_force_err_ratio_sensor": self.fint_err_sensor_sum / n if self.fint_n else None,
            "orientation_err_max_rad": self.orient_err_max,
            "estimator_err_max_rad": self.est_err_max,
            "estimator": "truth" if self.params["estimator.use_truth"] > 0.5 else "mocap+imu",
            "planner_eigs_abs": [float(x) for x in an.eig_abs], "com_height_m": an.com_height_m,
            "step_period_s": an.step_period_s, "kappa": an.kappa, "t_prime": an.t_prime,
            **self._result_tail(),
        }
