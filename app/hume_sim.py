"""MuJoCo sim adapter for Hume: the series-elastic actuators, the sensors Hume's controller sees, and the terrain.

Per servo tick (0.667 ms) `step()` runs `substeps` physics steps. At every substep it integrates each SEA
(Sec. III-A, Fig. 2): a motor of reflected rotor inertia J_m driven by the joint torque controller
(controllers/hume_joint_control.py, the DSP), with viscous, Coulomb and stiction friction and a drive efficiency
η (torque-constant / transmission mismatch), coupled to the joint by a spring of stiffness k_s. The spring torque
k_s (θ_m - q) is what the joint receives (MuJoCo `motor` actuators) and what the deflection sensor reports.
`sea.ideal = 1` bypasses all of it (perfect torque tracking, as the paper's own simulation of Sec. V-A).

Sensors (`read()` -> HumeSensorFrame): encoders, SEA torques (+ noise), motor velocities, contact switches (touch
sensors above a threshold), IMU gyro with a constant bias and white noise (0.25 deg/s, Sec. VII), accelerometer,
and the PhaseSpace stream: 7 LEDs sampled at 480 Hz, delivered 5 ms later, each LED missing at random
(Sec. III-A, Appendix C). Ground truth rides along only for the estimator switch and the metrics.
"""
from __future__ import annotations

from collections import deque

import mujoco
import numpy as np

from controllers.hume_joint_control import CLASS_OF_JOINT, JOINT_CLASSES, SeaTorqueController
from controllers.hume_types import HUME_JOINTS, N_LEDS, SERVO_DT, HumeCommand, HumeSensorFrame, MocapFrame
from controllers.params import Param
from models import MODELS_DIR

HUME_ROBOT = MODELS_DIR / "hume.xml"
HUME_SCENE = MODELS_DIR / "hume_scene.xml"
HUME_PLANAR_SCENE = MODELS_DIR / "hume_planar_scene.xml"

SEC_SEA = "SEA plant (sim)"
SEC_SENS = "Sensors (sim)"
PARAMS: list[Param] = [
    Param("sea.ideal", 0.0, 0.0, 1.0, "1", "", "Sec. V-A", SEC_SEA,
          "perfect torque tracking (the paper's simulation); 0 = series-elastic actuators", kind="bool"),
    Param("sea.stiffness_abduction", 1000.0, 200.0, 10000.0, "N m/rad", "k_s", "Fig. 2", SEC_SEA,
          "abduction SEA spring stiffness, joint side"),
    Param("sea.stiffness_hip", 1500.0, 200.0, 10000.0, "N m/rad", "k_s", "Fig. 2", SEC_SEA,
          "hip SEA spring stiffness, joint side"),
    Param("sea.stiffness_knee", 1500.0, 200.0, 10000.0, "N m/rad", "k_s", "Fig. 2", SEC_SEA,
          "knee SEA spring stiffness, joint side"),
    Param("sea.rotor_inertia", 0.05, 0.005, 0.5, "kg m^2", "J_m", "Fig. 2", SEC_SEA,
          "reflected rotor inertia, joint side"),
    Param("sea.viscous", 0.5, 0.0, 10.0, "N m s/rad", "b_m", "Sec. IV-A", SEC_SEA, "motor viscous friction"),
    Param("sea.coulomb", 1.0, 0.0, 20.0, "N m", "τ_c", "Sec. IV-A", SEC_SEA, "motor Coulomb friction"),
    Param("sea.stiction", 1.5, 0.0, 30.0, "N m", "τ_st", "Sec. IV-A", SEC_SEA,
          "motor break-away (stiction) torque: the motor sticks while |τ_m - τ_s| stays below it"),
    Param("sea.efficiency", 1.0, 0.5, 1.0, "1", "η", "Sec. IV-B", SEC_SEA,
          "drive efficiency: delivered / commanded motor torque (torque-constant and transmission mismatch)"),
    Param("sea.torque_limit", 150.0, 20.0, 400.0, "N m", "", "", SEC_SEA, "motor torque saturation"),
    Param("sim.substeps", 2, 1, 8, "1", "", "", SEC_SEA, "physics steps per 0.667 ms servo tick", kind="int"),
    Param("sensors.tau_noise", 0.1, 0.0, 5.0, "N m", "", "(5)", SEC_SENS, "spring-torque sensor noise (std)"),
    Param("sensors.contact_threshold", 5.0, 0.5, 200.0, "N", "", "Sec. III-A", SEC_SENS,
          "normal force that closes a foot's contact switch"),
    Param("imu.gyro_bias_deg_s", 0.25, 0.0, 5.0, "deg/s", "", "Sec. VII", SEC_SENS,
          "std of the constant gyro bias per axis (Microstrain 3DM-GX3-25: 0.25 deg/s)"),
    Param("imu.gyro_noise_deg_s", 0.25, 0.0, 5.0, "deg/s", "", "Sec. VII", SEC_SENS,
          "gyro white noise per sample (std)"),
    Param("mocap.rate_hz", 480.0, 60.0, 1000.0, "Hz", "", "Sec. III-A", SEC_SENS, "PhaseSpace update rate"),
    Param("mocap.delay_s", 0.005, 0.0, 0.05, "s", "", "Sec. III-A", SEC_SENS, "PhaseSpace delivery delay"),
    Param("mocap.dropout", 0.15, 0.0, 0.8, "1", "", "App. C", SEC_SENS, "probability that an LED is missing"),
    Param("mocap.burst", 0.02, 0.0, 0.5, "1", "", "App. C", SEC_SENS,
          "probability that a frame loses 4 LEDs at once (occlusion by a leg)"),
    Param("mocap.noise_m", 0.0003, 0.0, 0.005, "m", "", "App. C", SEC_SENS, "LED position noise (std)"),
]


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """slice(idx[0], idx[-1] + 1) if the indices are consecutive and increasing, else idx itself."""
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


class SimDiverged(RuntimeError):
    """The physics state became non-finite (NaN/Inf)."""


def quat_to_mat(q_wxyz: np.ndarray) -> np.ndarray:
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q_wxyz)
    return R.reshape(3, 3)


def add_wedges(spec: mujoco.MjSpec, angle_rad: float, contacts: np.ndarray, friction: float,
               width: float = 0.6, length: float = 0.5) -> None:
    """Two wedges whose inclined faces pass through `contacts` (2, 3) and face each other (Sec. VI-B, Fig. 8a).

    The wedge under contact i rises away from the midpoint of the two contacts: its face normal, tilted by
    `angle_rad` from vertical, points back towards the robot. Each wedge is a box rotated about y, sunk into the floor.
    """
    d = spec.find_default("terrain")
    mid_x = 0.5 * (contacts[0, 0] + contacts[1, 0])
    thick = 0.4
    for i, c in enumerate(contacts):
        s = 1.0 if c[0] > mid_x else -1.0  # front wedge: face normal (-sin a, 0, cos a)
        a = -s * angle_rad
        n = np.array([np.sin(a), 0.0, np.cos(a)])
        centre = c - n * (thick / 2)
        quat = [np.cos(a / 2), 0.0, np.sin(a / 2), 0.0]
        spec.worldbody.add_geom(d, name=f"wedge{i}", type=mujoco.mjtGeom.mjGEOM_BOX,
                                size=[length / 2, width / 2, thick / 2], pos=centre.tolist(), quat=quat,
                                friction=[friction, 0.005, 0.0001], rgba=[0.7, 0.55, 0.35, 1.0])


class HumeSim:
    """Owns MjModel/MjData of a Hume scene, the SEA states and the sensor models. One `step()` = one servo tick."""

    def __init__(self, model: mujoco.MjModel, values: dict[str, float], seed: int = 0):
        self.model = model
        self.data = mujoco.MjData(model)
        self.values = values
        self.rng = np.random.default_rng(seed)
        self.torque_ctrl = SeaTorqueController(values)
        self._index()
        self.theta_m = np.zeros(6)  # motor positions, joint side [rad]
        self.omega_m = np.zeros(6)  # motor velocities, joint side [rad/s]
        self.tau_des = np.zeros(6)
        self.stance = np.ones(6, bool)
        self.tau_spring = np.zeros(6)
        self.tau_motor = np.zeros(6)
        self.gyro_bias = np.radians(values["imu.gyro_bias_deg_s"]) * self.rng.normal(size=3)
        self.mocap_queue: deque[MocapFrame] = deque()
        self.mocap_period = 1.0 / values["mocap.rate_hz"]
        self.next_mocap = 0.0
        self.torso_wrench = np.zeros(6)  # external (force, torque) on the torso CoM, world frame: pushes, support
        self.ticks = 0

    def _index(self) -> None:
        m = self.model
        self.qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in HUME_JOINTS])
        self.vadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in HUME_JOINTS])
        self.act = np.array([m.actuator(n).id for n in HUME_JOINTS])
        # the same indices as slices where they are consecutive (basic indexing: a view, no index array to read)
        self._q_act, self._v_act, self._act = (_as_slice(i) for i in (self.qadr, self.vadr, self.act))
        self.torso_id = m.body("torso").id
        self.led_sites = np.array([m.site(f"led{i}").id for i in range(N_LEDS)])
        self.foot_sites = np.array([m.site("r_foot").id, m.site("l_foot").id])
        self.foot_geom_ids = (m.geom("r_foot").id, m.geom("l_foot").id)

        def adr(name: str) -> slice:
            s = m.sensor(name)
            return slice(int(s.adr[0]), int(s.adr[0] + s.dim[0]))

        self.s_touch = np.array([adr("r_foot_touch").start, adr("l_foot_touch").start])  # sensordata indices
        self.s_gyro = adr("imu_gyro")
        self.s_acc = adr("imu_acc")
        self.foot_geoms = {m.geom("r_foot").id, m.geom("l_foot").id}
        self.body_geoms = {m.geom(n).id for n in ("torso_collision", "r_thigh_collision", "l_thigh_collision",
                                                  "r_knee_collision", "l_knee_collision")}
        self._is_body_geom = np.zeros(m.ngeom, dtype=bool)  # geom id -> a non-foot collision geom (fall check)
        self._is_body_geom[sorted(self.body_geoms)] = True
        self.dt_phys = float(m.opt.timestep)
        self.substeps = int(self.values["sim.substeps"])
        self.model.opt.timestep = SERVO_DT / self.substeps
        self.dt_phys = SERVO_DT / self.substeps
        p = self.values
        self.k_s = np.array([p[f"sea.stiffness_{JOINT_CLASSES[c]}"] for c in CLASS_OF_JOINT])
        self._k_s = self.k_s.tolist()

    def replace_model(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        self.model, self.data = model, data
        self._index()

    @property
    def time(self) -> float:
        return float(self.data.time)

    # ----- state ------------------------------------------------------------------------------------
    def set_configuration(self, base_pos: np.ndarray, base_quat_wxyz: np.ndarray, joints: np.ndarray,
                          tau_init: np.ndarray | None = None) -> None:
        """Place the robot; pre-load the SEA springs with `tau_init` (6,) [N m] (the supported start)."""
        d = self.data
        d.qpos[:3] = base_pos
        d.qpos[3:7] = base_quat_wxyz
        d.qpos[self.qadr] = joints
        d.qvel[:] = 0.0
        tau0 = np.zeros(6) if tau_init is None else np.asarray(tau_init, float)
        self.theta_m = joints + tau0 / self.k_s
        self.omega_m[:] = 0.0
        self.tau_des = tau0.copy()
        self.tau_spring = tau0.copy()
        mujoco.mj_forward(self.model, d)

    def set_extra_joint(self, name: str, value: float) -> None:
        self.data.qpos[self.model.jnt_qposadr[self.model.joint(name).id]] = value

    # ----- sensors ----------------------------------------------------------------------------------
    def contact_forces(self) -> np.ndarray:
        """(2,) foot normal forces [N] from the touch sensors (ground truth)."""
        return self.data.sensordata[self.s_touch]  # fancy indexing: a copy

    def foot_contact_wrenches_world(self) -> np.ndarray:
        """(2, 3) total contact force ON THE ENVIRONMENT at each foot, world frame (ground truth F_r)."""
        m, d = self.model, self.data
        out = np.zeros((2, 3))
        f6 = np.zeros(6)
        rf, lf = self.foot_geom_ids
        for i in range(d.ncon):
            c = d.contact[i]
            if c.geom1 in (rf, lf) or c.geom2 in (rf, lf):
                mujoco.mj_contactForce(m, d, i, f6)
                fw = c.frame.reshape(3, 3).T @ f6[:3]  # force on geom2 from geom1, world frame
                foot = c.geom2 if c.geom2 in (rf, lf) else c.geom1
                sign = 1.0 if foot == c.geom1 else -1.0  # force exerted BY the foot on the other geom
                out[0 if foot == rf else 1] += sign * fw
        return out

    def non_foot_contact(self) -> bool:
        """A collision geom other than a foot touches the terrain (fall detection)."""
        d = self.data
        if d.ncon == 0:
            return False
        return bool(self._is_body_geom[d.contact.geom[: d.ncon]].any())  # (ncon, 2) geom ids, one lookup

    def _mocap(self, t: float) -> MocapFrame | None:
        """Sample the LEDs at 480 Hz; deliver each frame `delay` later (FIFO)."""
        p = self.values
        d = self.data
        while t + 1e-12 >= self.next_mocap:
            vis = self.rng.random(N_LEDS) >= p["mocap.dropout"]
            if self.rng.random() < p["mocap.burst"]:
                vis[self.rng.choice(N_LEDS, 4, replace=False)] = False
            led = d.site_xpos[self.led_sites].copy() + p["mocap.noise_m"] * self.rng.normal(size=(N_LEDS, 3))
            led[~vis] = np.nan
            self.mocap_queue.append(MocapFrame(self.next_mocap, vis, led))
            self.next_mocap += self.mocap_period
        out = None
        while self.mocap_queue and self.mocap_queue[0].t_measured + p["mocap.delay_s"] <= t + 1e-12:
            out = self.mocap_queue.popleft()  # the newest delivered frame wins
        return out

    def read(self) -> HumeSensorFrame:
        d = self.data
        p = self.values
        sd, qpos, qvel = d.sensordata, d.qpos, d.qvel
        t = float(d.time)
        # one draw for the gyro (3) and the SEA torque (6) noise: the same stream as two draws of 3 and 6
        noise = self.rng.normal(size=9)
        gyro = sd[self.s_gyro] + self.gyro_bias + np.radians(p["imu.gyro_noise_deg_s"]) * noise[:3]
        contact = sd[self.s_touch] > p["sensors.contact_threshold"]
        tau_meas = self.tau_spring + p["sensors.tau_noise"] * noise[3:]
        base_q, base_v = qpos[:7].copy(), qvel[:6].copy()  # the truth fields below are views of these copies
        return HumeSensorFrame(
            t=t, q=qpos[self._q_act].copy(), qd=qvel[self._v_act].copy(), tau_spring=tau_meas,
            motor_vel=self.omega_m.copy(), contact=contact, gyro_body=gyro, accel_body=sd[self.s_acc].copy(),
            mocap=self._mocap(t),
            truth_pos_world=base_q[:3], truth_quat_wxyz=base_q[3:7],
            truth_linvel_world=base_v[:3], truth_angvel_body=base_v[3:6])

    # ----- actuation --------------------------------------------------------------------------------
    def apply(self, cmd: HumeCommand) -> None:
        self.tau_des = np.asarray(cmd.tau_des, float).copy()
        self.stance = np.asarray(cmd.stance, bool).copy()

    def _sea_substep(self, tau_des: list[float], kp: list[float], ki: list[float], theta: list[float],
                     omega: list[float]) -> tuple[list[float], list[float], list[float], list[float]]:
        """One substep of the six SEAs: spring torque, DSP torque loop, motor dynamics with stick-slip friction.

        Works on the motor positions θ_m and velocities ω_m as lists of six floats and returns
        (τ_s, τ_m, ω_m, θ_m) after the substep, in [N m], [N m], [rad/s], [rad]; `step()` keeps them as floats
        between substeps and stores them as arrays once per tick.
        """
        p, d = self.values, self.data
        h = self.dt_phys
        # The six motors in Python floats (numpy's per-call overhead dominates for 6-vectors; the same IEEE
        # operations in the same order as the former array code, so the trajectories are bit-identical).
        q, qd = d.qpos[self._q_act].tolist(), d.qvel[self._v_act].tolist()
        tau_s = [k * (th - qj) for k, th, qj in zip(self._k_s, theta, q)]  # k_s (θ_m - q)
        tau_m = self.torque_ctrl.motor_torque(tau_des, tau_s, omega, qd, kp, ki, h)
        lim, eff = p["sea.torque_limit"], p["sea.efficiency"]
        visc, coulomb, stiction = p["sea.viscous"], p["sea.coulomb"], p["sea.stiction"]
        h_inertia = h / p["sea.rotor_inertia"]
        neg_lim = -lim
        tau_out, w_out, th_out = [], [], []
        for tm, ts, w, th in zip(tau_m, tau_s, omega, theta):
            # min(max(tm, -lim), lim) as the builtins evaluate it (their calls cost more than the comparisons)
            tm = neg_lim if neg_lim > tm else tm
            tm = (lim if lim < tm else tm) * eff
            net = tm - ts - visc * w
            moving = abs(w) > 1e-4
            # Coulomb friction opposes the motion (or, at rest, the net torque); at rest the motor sticks while
            # |net| <= stiction, and a moving motor whose speed would cross zero stops there.
            ref = w if moving else net
            sign = 1.0 if ref > 0.0 else (-1.0 if ref < 0.0 else 0.0)
            w_new = w + h_inertia * (net - coulomb * sign)
            if abs(net) <= stiction and (not moving or w_new * w < 0.0):
                w_new = 0.0
            tau_out.append(tm)
            w_out.append(w_new)
            th_out.append(th + h * w_new)
        return tau_s, tau_out, w_out, th_out

    physics_step = staticmethod(mujoco.mj_step)  # the bench times it in place (app/hume_bench.py)

    def step(self) -> None:
        """One servo tick: `substeps` physics steps with the SEA integrated at each."""
        d = self.data
        ideal = self.values["sea.ideal"] > 0.5
        kp, ki = self.torque_ctrl.gains(self.stance)  # the SEA substeps work on floats
        tau_des = self.tau_des.tolist()
        d.xfrc_applied[self.torso_id] = self.torso_wrench
        if ideal:
            for _ in range(self.substeps):
                self.tau_spring = self.tau_des.copy()
                self.theta_m = d.qpos[self.qadr] + self.tau_spring / self.k_s
                self.omega_m = d.qvel[self.vadr].copy()
                d.ctrl[self._act] = self.tau_spring
                self.physics_step(self.model, d)
        elif self.substeps > 0:
            # the SEA states stay Python floats across the substeps; arrays once per tick
            theta, omega = self.theta_m.tolist(), self.omega_m.tolist()
            for _ in range(self.substeps):
                tau_s, tau_m, omega, theta = self._sea_substep(tau_des, kp, ki, theta, omega)
                d.ctrl[self._act] = tau_s  # float64 from the floats: the same values as from an array of them
                self.physics_step(self.model, d)
            self.tau_spring = np.array(tau_s)
            self.tau_motor = np.array(tau_m)
            self.omega_m = np.array(omega)
            self.theta_m = np.array(theta)
        self.ticks += 1
        if not np.isfinite(d.qacc).all() or not np.isfinite(d.qpos).all():
            raise SimDiverged(f"simulation state became non-finite at t={d.time:.3f} s")

    # ----- ground truth for metrics (never passed to the controller) --------------------------------
    def com_world(self) -> np.ndarray:
        return self.data.subtree_com[self.torso_id].copy()

    def com_vel_world(self) -> np.ndarray:
        m, d = self.model, self.data
        # total momentum / mass over the robot subtree
        mujoco.mj_subtreeVel(m, d)
        return d.subtree_linvel[self.torso_id].copy()

    def torso_rotation(self) -> np.ndarray:
        return quat_to_mat(self.data.qpos[3:7])
