"""MuJoCo sim adapter: turns the simulator into the sensor frame LOLA's controller sees, and applies its commands.

The controller never sees ground truth: joint encoders, the two FT sensors (foot frame), the eight pad switches
(closing above `switch_threshold` = 30 N, paper "System overview") and the IMU inclination/rate. Commands are
joint position targets applied at the servo rate (one physics step of 1 ms per control tick).
"""
from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Callable, Generic, TypeVar

import mujoco
import numpy as np

from controllers.types import LOLA_JOINTS, SensorFrame
from models import LOLA_SCENE
from models.servos import CONTROL_DT


def _as_slice(idx: np.ndarray) -> slice | np.ndarray:
    """A slice for consecutive ascending addresses (a copy of a slice is cheaper than fancy indexing), else idx."""
    if len(idx) and np.array_equal(idx, np.arange(idx[0], idx[0] + len(idx))):
        return slice(int(idx[0]), int(idx[0]) + len(idx))
    return idx


# Measured ground stiffness per foot with all four pads closed (`python -m app.calibration`: 326.9 kN/m, the paper's
# 652 kN/m total; tests/test_lola_model.py checks the measurement). It sets the start pose's static sink.
FOOT_STIFFNESS_N_PER_M = 326.9e3


T = TypeVar("T")


class PerModel(Generic[T]):
    """A value derived from a MuJoCo model (ids, masses), built again when the model object changes: the
    workbench recompiles the model when a board is dropped, and ids may move with it.

    Usage: `ids = PerModel(lambda m: m.body("torso").id)`, then `ids.get(sim.model)` each tick."""

    def __init__(self, build: Callable[[mujoco.MjModel], T]):
        self._build = build
        self._model: mujoco.MjModel | None = None
        self._value: T | None = None

    def get(self, model: mujoco.MjModel) -> T:
        if model is not self._model:
            self._value, self._model = self._build(model), model
        return self._value


class SimDiverged(RuntimeError):
    """The physics state became non-finite (NaN/Inf)."""


def site_pose(data: mujoco.MjData, site: int) -> tuple[np.ndarray, float]:
    """World position (3,) [m] (a copy) and heading (yaw about z) [rad] of a site."""
    R = data.site_xmat[site]  # (9,) row-major
    return data.site_xpos[site].copy(), math.atan2(float(R[3]), float(R[0]))


def pad_geom_ids(model: mujoco.MjModel) -> list[list[int]]:
    """Geom ids of the pads, [left pads 0-3, right pads 0-3] (models/lola.xml: l_pad0 .. r_pad3)."""
    return [[model.geom(f"{side}_pad{k}").id for k in range(4)] for side in ("l", "r")]


def inclination_from_quat(quat_wxyz: np.ndarray) -> np.ndarray:
    """Torso inclination [φx, φy] in [rad] from its world orientation: the tilt of the torso z axis.

    φy > 0 leans forward (torso top toward +x), φx > 0 rotates about +x (top toward −y).
    """
    w, x, y, z = quat_wxyz.tolist() if isinstance(quat_wxyz, np.ndarray) else (float(v) for v in quat_wxyz)
    # Third column of the rotation matrix: the torso z axis in world coordinates.
    zx = 2.0 * (x * z + w * y)
    zy = 2.0 * (y * z - w * x)
    zz = 1.0 - 2.0 * (x * x + y * y)
    return np.array([math.atan2(-zy, zz), math.atan2(zx, zz)])


@dataclass
class SimConfig:
    """Adapter settings. switch_threshold: pad switch closing force in [N]. switch_max_tilt_deg: a pad's switch
    closes only if one of its contacts has its normal within this angle of the pad's normal (the foot's z axis),
    0 = any contact (`contact.switch_max_tilt_deg`, models/contact.py)."""

    switch_threshold: float = 30.0
    switch_max_tilt_deg: float = 0.0


class LolaSim:
    """Owns MjModel/MjData of the LOLA scene. `model`/`data` may be replaced when boards are added."""

    def __init__(self, model: mujoco.MjModel | None = None, config: SimConfig | None = None):
        self.model = model if model is not None else mujoco.MjModel.from_xml_path(str(LOLA_SCENE))
        self.config = config or SimConfig()
        self.data = mujoco.MjData(self.model)
        self._index()

    def _index(self) -> None:
        m = self.model
        self.qadr = np.array([m.jnt_qposadr[m.joint(n).id] for n in LOLA_JOINTS])
        self.vadr = np.array([m.jnt_dofadr[m.joint(n).id] for n in LOLA_JOINTS])
        self.act = np.array([m.actuator(n).id for n in LOLA_JOINTS])

        def sl(name: str) -> slice:
            s = m.sensor(name)
            return slice(int(s.adr[0]), int(s.adr[0] + s.dim[0]))

        self.s_force = [sl("l_ft_force"), sl("r_ft_force")]
        self.s_torque = [sl("l_ft_torque"), sl("r_ft_torque")]
        self.s_pads = [[sl(f"{f}_pad{i}").start for i in range(4)] for f in ("l", "r")]
        self.pad_idx = np.array(self.s_pads)  # (2, 4) sensordata addresses
        self.force_idx = np.array([range(s.start, s.stop) for s in self.s_force])  # (2, 3)
        self.torque_idx = np.array([range(s.start, s.stop) for s in self.s_torque])
        self.s_quat = sl("imu_quat")
        self.s_gyro = sl("imu_gyro")
        self.gyro_xy_idx = np.arange(self.s_gyro.start, self.s_gyro.start + 2)
        self.torso_id = m.body("torso").id
        ids = pad_geom_ids(m)
        self._pad_of_geom = {g: (f, k) for f, gs in enumerate(ids) for k, g in enumerate(gs)}  # geom -> (foot, pad)
        self.tcp_ids = (m.site("l_tcp").id, m.site("r_tcp").id)
        # read(): every controller sensor in one gather, in the order force (2, 3), torque (2, 3), pads (2, 4),
        # IMU quaternion (4), gyro x/y (2); the frame's arrays are views of that one copy.
        self._gather = np.concatenate([self.force_idx.ravel(), self.torque_idx.ravel(), self.pad_idx.ravel(),
                                       np.arange(self.s_quat.start, self.s_quat.stop), self.gyro_xy_idx])
        self._q_slice = _as_slice(self.qadr)
        self._qd_slice = _as_slice(self.vadr)
        self._act_slice = _as_slice(self.act)
        d = self.data  # views on the MjData buffers (valid for its lifetime), for read() and step()
        self._qacc, self._qpos, self._qvel, self._sd, self._ctrl = d.qacc, d.qpos, d.qvel, d.sensordata, d.ctrl
        # Physics steps per control tick: models/servos.py shortens the timestep for stiff servos
        # (physics_substeps); dt stays the control tick.
        self.substeps = max(1, round(CONTROL_DT / float(m.opt.timestep)))
        self.dt = float(m.opt.timestep) * self.substeps

    def replace_model(self, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        """Swap in a recompiled model (boards added) that kept the state."""
        self.model, self.data = model, data
        self._index()

    @property
    def time(self) -> float:
        return float(self.data.time)

    def set_configuration(self, base_pos: np.ndarray, base_quat_wxyz: np.ndarray, joints: np.ndarray) -> None:
        d = self.data
        d.qpos[:3] = base_pos
        d.qpos[3:7] = base_quat_wxyz
        d.qpos[self.qadr] = joints
        d.qvel[:] = 0.0
        d.ctrl[self.act] = joints
        mujoco.mj_forward(self.model, d)

    def static_sink(self) -> float:
        """How far [m] the pads sink under the robot's weight on both feet: M g / (2 k_foot).

        The start pose is lowered by it so that every pad begins in contact (0.9 mm deep), not at the surface: with
        the pads at distance ±1e-13 m each pad's contact was left to rounding, and a 1e-13 m change of the start
        pose (a different Riccati solver in the plan) turned the first FT reading by 37 N and every later tick
        with it. The robot then settles as before (~1 mm further in the first 50 ms)."""
        return float(mujoco.mj_getTotalmass(self.model)) * 9.81 / (2.0 * FOOT_STIFFNESS_N_PER_M)

    def pad_forces(self) -> np.ndarray:
        """(2, 4) summed normal force per pad [N] (touch sensors): ground truth, not for the controller."""
        return self.data.sensordata[self.pad_idx].copy()

    def read(self) -> SensorFrame:
        """The sensor frame at the current time. Every array is a copy (or a view of one gathered copy), so later
        physics steps do not change a frame already read."""
        g = self._sd[self._gather]
        return SensorFrame(
            t=float(self.data.time),
            q=self._qpos[self._q_slice].copy(),
            qd=self._qvel[self._qd_slice].copy(),
            ft_force_foot=g[0:6].reshape(2, 3),
            ft_torque_foot=g[6:12].reshape(2, 3),
            pads=self._switches(g[12:20].reshape(2, 4)),
            incl=inclination_from_quat(g[20:24]),
            incl_rate=g[24:26],
        )

    def _switches(self, touch: np.ndarray) -> np.ndarray:
        """(2, 4) pad switch states from the touch forces: closed above the closing force, and, with
        `switch_max_tilt_deg` > 0, only for a pad that meets the ground within that angle (paper, Fig. 12 text: at
        the heel-only foothold "the toe touches the ground, but the switches in the pads are unable to detect this
        contact because of the high inclination of the foot")."""
        closed = touch > self.config.switch_threshold
        max_tilt = self.config.switch_max_tilt_deg
        if max_tilt <= 0.0 or not closed.any():
            return closed
        return closed & self.pads_flat(max_tilt)

    def pads_flat(self, max_tilt_deg: float) -> np.ndarray:
        """(2, 4) bool: the pad has a contact whose normal lies within `max_tilt_deg` of the pad's normal."""
        d, pads = self.data, self._pad_of_geom
        flat = np.zeros((2, 4), dtype=bool)
        cos_max = math.cos(math.radians(max_tilt_deg))
        xmat = d.geom_xmat
        for i in range(d.ncon):
            c = d.contact[i]
            g1, g2 = int(c.geom1), int(c.geom2)
            g = g1 if g1 in pads else g2 if g2 in pads else -1
            if g < 0:
                continue
            n, z = c.frame[:3], xmat[g]  # contact normal (world); the pad's z axis is column 2 of its xmat
            if abs(n[0] * z[2] + n[1] * z[5] + n[2] * z[8]) >= cos_max:
                flat[pads[g]] = True
        return flat

    def apply(self, q_des: np.ndarray) -> None:
        self._ctrl[self._act_slice] = q_des

    physics_step = staticmethod(mujoco.mj_step)  # the bench times it in place (app/bench.py)

    def step(self) -> None:
        """One control tick of physics: `substeps` mj_step calls (one at the model's own servos)."""
        for _ in range(self.substeps):
            self.physics_step(self.model, self.data)
        qa, qp = self._qacc, self._qpos
        # NaN or Inf anywhere; np.vdot is the same BLAS ddot as qa @ qa at under half the call cost.
        if not (math.isfinite(np.vdot(qa, qa)) and math.isfinite(np.vdot(qp, qp))):
            raise SimDiverged(f"simulation state became non-finite at t={self.data.time:.3f} s")

    # ----- ground truth for metrics (never passed to the controller) --------------------------------
    def com_world(self) -> np.ndarray:
        return self.data.subtree_com[self.torso_id].copy()

    def torso_pos(self) -> np.ndarray:
        return self.data.xpos[self.torso_id].copy()

    def tcp_pose(self, f: int) -> tuple[np.ndarray, float]:
        """World position (3,) [m] and heading (yaw about z) [rad] of foot f's TCP (0 left, 1 right)."""
        return site_pose(self.data, self.tcp_ids[f])
