"""LOLA kinematics on pinocchio: velocity-level inverse kinematics and measured foot frames.

Section "Control structure" of Sygulla & Rixen (2020): the modified task-space trajectories w_mod, ẇ_mod are
"passed to a velocity-level inverse kinematics". Our IK tracks 18 task coordinates with the 18 DoF of the
floating-base model (6 virtual base + 12 joints): CoM position (3, world), torso orientation (3, upright),
and both TCP poses (6 each, world). The square system is solved exactly, with a feedback term on the task
error to stop numerical drift:  J(q) q̇ = ẇ_mod + K_ik (w_mod − w(q)),  q ← q ⊕ q̇ dt.
Only the 12 joint angles of q are sent to the robot; the base of q is the planned ("virtual") torso pose.
"""
from __future__ import annotations

import numpy as np
import pinocchio as pin

from controllers import linalg as la
from controllers.types import LOLA_JOINTS
from controllers.walking_pattern import GRAVITY

TCP_FRAMES = ("l_tcp", "r_tcp")
FT_FRAMES = ("l_ft", "r_ft")


def _rows(x):
    """Nested Python floats of an array (one tolist); lists pass through."""
    return x.tolist() if isinstance(x, np.ndarray) else x


_ZERO3, _NEG_ZERO3 = [0.0, 0.0, 0.0], [-0.0, -0.0, -0.0]


class LolaKinematics:
    """Pinocchio model of LOLA plus two data buffers: one for the IK, one for the measured configuration."""

    def __init__(self, robot_path: str):
        self.model = pin.buildModelFromMJCF(str(robot_path))
        self.data_ik = self.model.createData()
        self.data_meas = self.model.createData()
        names = [self.model.names[i] for i in range(2, self.model.njoints)]
        if tuple(names) != LOLA_JOINTS:
            raise ValueError(f"joint order {names} differs from {LOLA_JOINTS}")
        self.tcp_ids = [self.model.getFrameId(n) for n in TCP_FRAMES]
        self.ft_ids = [self.model.getFrameId(n) for n in FT_FRAMES]
        self.torso_id = self.model.getFrameId("torso")
        self.mass = float(sum(i.mass for i in self.model.inertias))
        self._J = np.zeros((18, 18))
        # The torso frame is the free-flyer root joint's own frame: its LOCAL_WORLD_ALIGNED angular Jacobian is
        # [0 R_torso 0] (checked bit for bit against getFrameJacobian), so ik_step writes only R_torso into J[3:6].
        torso = self.model.frames[self.torso_id]
        self._torso_is_root = (torso.parentJoint == 1 and torso.placement.isIdentity()
                               and self.model.joints[1].shortname() == "JointModelFreeFlyer")
        self._v = np.zeros(18)
        self._bind_ik_views()
        self._q_meas = np.concatenate([np.zeros(3), [0.0, 0.0, 0.0, 1.0], np.zeros(12)])  # torso at the origin
        d = self.data_meas  # views of the measured buffer's results, for measured_points (see _bind_ik_views)
        self._meas_com = d.com[0]
        self._meas_tcp_p = [d.oMf[i].translation for i in self.tcp_ids]
        self._meas_ft = [(d.oMf[i].rotation, d.oMf[i].translation) for i in self.ft_ids]

    def _bind_ik_views(self) -> None:
        """numpy views of the IK buffer's results that ik_step reads every tick, taken once: pinocchio (through
        eigenpy) hands out `data.Jcom`, `data.com[0]`, `data.oMi[1]`, `data.oMf[i]` and an SE3's `rotation` and
        `translation` as views of data_ik's own storage, which its algorithms overwrite in place and never
        reallocate (fixed sizes), so the views always show the latest values; looking them up again costs some
        0.3-0.5 us each, a dozen times a tick. tests/test_lola_kinematics.py checks them against fresh look-ups."""
        d = self.data_ik
        tcp = [d.oMf[i] for i in self.tcp_ids]
        self._ik_Jcom, self._ik_com = d.Jcom, d.com[0]
        self._ik_R_torso = d.oMi[1].rotation if self._torso_is_root else None
        self._ik_tcp_R = [tcp[0].rotation, tcp[1].rotation]
        self._ik_tcp_p = [tcp[0].translation, tcp[1].translation]

    def full_q(self, joints: np.ndarray, base_pos=(0.0, 0.0, 0.0), base_quat_xyzw=(0.0, 0.0, 0.0, 1.0)) -> np.ndarray:
        return np.concatenate([np.asarray(base_pos, float), np.asarray(base_quat_xyzw, float), joints])

    # ----- inverse kinematics -------------------------------------------------------------------------
    def task_state(self, q: np.ndarray) -> tuple[np.ndarray, np.ndarray, list[pin.SE3]]:
        """FK for the IK buffer: returns (com_world (3,), R_torso (3,3), [SE3 of l_tcp, r_tcp])."""
        m, d = self.model, self.data_ik
        pin.jacobianCenterOfMass(m, d, q, False)  # also runs FK and fills the joint Jacobians data.J
        pin.updateFramePlacements(m, d)
        return d.com[0].copy(), d.oMf[self.torso_id].rotation.copy(), [d.oMf[i] for i in self.tcp_ids]

    def ik_step(self, q: np.ndarray, com_d: np.ndarray, com_vel_d: np.ndarray, foot_pos_d: np.ndarray,
                foot_vel_d: np.ndarray, foot_R_d: np.ndarray, foot_omega_d: np.ndarray, dt: float,
                gain: float) -> tuple[np.ndarray, np.ndarray]:
        """One IK tick. Shapes: com (3,), foot_pos/vel/omega (2,3), foot_R (2,3,3); torso held upright.

        Returns (q_next (19,), q̇ (18,)). The targets other than foot_R may be arrays or nested lists of floats.
        """
        m, d = self.model, self.data_ik
        pin.jacobianCenterOfMass(m, d, q, False)  # FK, CoM, Jcom and the joint Jacobians data.J (as task_state)
        # getFrameJacobian first stores the frame's placement data.oMf[i] = oMi[parent] * placement, the product
        # updateFramePlacements would compute: only the frames used here, of the model's 44, are updated.
        J = self._J
        J[0:3] = self._ik_Jcom
        if self._torso_is_root:
            R_torso = self._ik_R_torso
            J[3:6, 3:6] = R_torso  # the rest of J[3:6] stays zero
        else:
            J[3:6] = pin.getFrameJacobian(m, d, self.torso_id, pin.LOCAL_WORLD_ALIGNED)[3:]
            R_torso = d.oMf[self.torso_id].rotation
        J[6:12] = pin.getFrameJacobian(m, d, self.tcp_ids[0], pin.LOCAL_WORLD_ALIGNED)
        J[12:18] = pin.getFrameJacobian(m, d, self.tcp_ids[1], pin.LOCAL_WORLD_ALIGNED)
        (R0, R1), (p0, p1) = self._ik_tcp_R, self._ik_tcp_p  # views of d.oMf[tcp], updated by getFrameJacobian
        # Task velocities v = ẇ_mod + K_ik (w_mod − w(q)), in Python floats (3-vectors), rows [CoM, torso ω,
        # ṗ and ω of each TCP]. Upright torso, R_d = I: the world-frame error R log3(R^T) equals −log3(R) (R maps
        # its own axis to itself). Feet: the world-frame orientation error R log3(R^T R_d) = log3(R_d R^T)
        # (conjugation by R), one product less.
        (pl, pr), (vl, vr), (wl, wr) = _rows(foot_pos_d), _rows(foot_vel_d), _rows(foot_omega_d)
        e_torso = pin.log3(R_torso).tolist()
        e_l = pin.log3(foot_R_d[0] @ R0.T).tolist()
        e_r = pin.log3(foot_R_d[1] @ R1.T).tolist()
        # All 18 rows as v_i = ẇ_d,i + K (w_d,i − w_i): a foot orientation row enters as (e − 0) = e, the torso's
        # as −0 + K (−0 − e) = −K e, bit for bit (−0.0 is the exact additive identity, −0.0 − e the exact −e).
        vel_d = _rows(com_vel_d) + _NEG_ZERO3 + vl + wl + vr + wr
        pos_d = _rows(com_d) + _NEG_ZERO3 + pl + e_l + pr + e_r
        pos = self._ik_com.tolist() + e_torso + p0.tolist() + _ZERO3 + p1.tolist() + _ZERO3
        self._v[:] = [vd + gain * (wd - w) for vd, wd, w in zip(vel_d, pos_d, pos)]
        # LAPACK gesv through numpy's gufunc without the numpy.linalg.solve wrapper (controllers/linalg.py,
        # shared with Hume): bit-identical to np.linalg.solve, a singular J still raises its LinAlgError.
        try:
            qd = la.solve(J, self._v)
        except np.linalg.LinAlgError as exc:
            raise np.linalg.LinAlgError(f"IK Jacobian singular: {exc}") from None
        return pin.integrate(m, q, qd * dt), qd

    def solve_pose(self, q0: np.ndarray, com_d: np.ndarray, foot_pos_d: np.ndarray, iters: int = 200) -> np.ndarray:
        """Static IK by Newton iterations (for the initial standing pose)."""
        q = q0.copy()
        R = np.repeat(np.eye(3)[None], 2, axis=0)
        zero = np.zeros((2, 3))
        for _ in range(iters):
            q, _ = self.ik_step(q, com_d, np.zeros(3), foot_pos_d, zero, R, zero, 1.0, 1.0)
        return q

    # ----- measured kinematics (torso frame) ---------------------------------------------------------
    def measured_points(self, joints: np.ndarray) -> tuple[list[list[float]], list[tuple[list, list[float]]], float]:
        """Foot frames from the encoder angles with the torso at the origin, upright (torso frame T), as Python
        floats: ([TCP position (3)] of both feet, [(rotation rows (3 x 3), position (3))] of both FT sites, the
        CoM's z). Read through views of data_meas (no SE3 objects, no 4x4 homogeneous matrices per tick)."""
        m, d = self.model, self.data_meas
        q = self._q_meas
        q[7:] = joints
        pin.centerOfMass(m, d, q, False)
        upd, (t0, t1), (f0, f1) = pin.updateFramePlacement, self.tcp_ids, self.ft_ids
        upd(m, d, t0), upd(m, d, t1), upd(m, d, f0), upd(m, d, f1)
        (p0, p1), ((R0, s0), (R1, s1)) = self._meas_tcp_p, self._meas_ft
        return ([p0.tolist(), p1.tolist()], [(R0.tolist(), s0.tolist()), (R1.tolist(), s1.tolist())],
                float(self._meas_com[2]))

    # ----- multi-body ZMP of a planned motion ---------------------------------------------------------
    def planned_zmp(self, q0: np.ndarray, com: np.ndarray, com_vel: np.ndarray, foot_pos: np.ndarray,
                    foot_vel: np.ndarray, dt: float, gain: float) -> np.ndarray:
        """The multi-body ZMP (n, 2) [m] of a planned motion on flat ground (z = 0), as this IK executes it
        without modifications (flat feet, upright torso), from q0.

        Per sample the IK step gives q, q̇; pinocchio's centroidal momentum gives the CoM c, ċ and the angular
        momentum L about the CoM. With c̈ and L̇ by central differences (np.gradient) and F = m (c̈ + g), the
        ground's torque about the CoM must be L̇, so the point p (p_z = 0) where it acts satisfies
        (p − c) × F = L̇ in x and y:  p_x = c_x − (L̇_y + c_z F_x) / F_z,  p_y = c_y + (L̇_x − c_z F_y) / F_z.
        For a point mass (L = 0) this is the cart-table ZMP c − c_z c̈ / (c̈_z + g)."""
        m, d = self.model, self.model.createData()
        n = len(com)
        R = np.repeat(np.eye(3)[None], 2, axis=0)
        zero = np.zeros((2, 3))
        c, cd, L = np.empty((n, 3)), np.empty((n, 3)), np.empty((n, 3))
        q = q0.copy()
        for k in range(n):
            q, qd = self.ik_step(q, com[k], com_vel[k], foot_pos[k], foot_vel[k], R, zero, dt, gain)
            pin.computeCentroidalMomentum(m, d, q, qd)
            c[k], cd[k], L[k] = d.com[0], d.vcom[0], d.hg.angular
        cdd, Ld = np.gradient(cd, dt, axis=0), np.gradient(L, dt, axis=0)
        F = self.mass * (cdd + np.array([0.0, 0.0, GRAVITY]))
        px = c[:, 0] - (Ld[:, 1] + c[:, 2] * F[:, 0]) / F[:, 2]
        py = c[:, 1] + (Ld[:, 0] - c[:, 2] * F[:, 1]) / F[:, 2]
        return np.column_stack([px, py])
