"""Hume's rigid-body model on pinocchio: the quantities of Appendix A, evaluated once per servo tick.

The floating base is the torso (q_b in R^6 of Appendix A); pinocchio's generalized velocity is
v = [v_base (torso frame), ω_base (torso frame), q̇_act] (nv = 12), configuration q = [p, quat (x, y, z, w), q_act]
(nq = 13). U = [0_{6x6} I_6] selects the actuated joints (26). Everything returned is in the world frame unless
the name says otherwise; Jacobians are LOCAL_WORLD_ALIGNED (world axes, point of the frame).

See also: controllers/hume_wbosc.py (uses these terms), tests/test_hume_model.py (parity with MuJoCo).
"""
from __future__ import annotations

import math

import numpy as np
import pinocchio as pin

from controllers.hume_types import FEET, N_JOINTS

NV = 12
NQ = 13
LWA = pin.LOCAL_WORLD_ALIGNED


def quat_wxyz_to_xyzw(qw: np.ndarray) -> np.ndarray:
    return np.array([qw[1], qw[2], qw[3], qw[0]])


def rotation_to_quat_xyzw(R: np.ndarray) -> np.ndarray:
    """Unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method, largest pivot)."""
    # floats: numpy's per-element indexing dominates for a 3x3 (math.sqrt rounds exactly like np.sqrt)
    (r00, r01, r02), (r10, r11, r12), (r20, r21, r22) = R.tolist()
    tr = r00 + r11 + r22
    if tr > 0.0:
        s = 2.0 * math.sqrt(tr + 1.0)
        q = [(r21 - r12) / s, (r02 - r20) / s, (r10 - r01) / s, 0.25 * s]
    elif r00 > r11 and r00 > r22:
        s = 2.0 * math.sqrt(1.0 + r00 - r11 - r22)
        q = [0.25 * s, (r01 + r10) / s, (r02 + r20) / s, (r21 - r12) / s]
    elif r11 > r22:
        s = 2.0 * math.sqrt(1.0 + r11 - r00 - r22)
        q = [(r01 + r10) / s, 0.25 * s, (r12 + r21) / s, (r02 - r20) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + r22 - r00 - r11)
        q = [(r02 + r20) / s, (r12 + r21) / s, 0.25 * s, (r10 - r01) / s]
    q = np.array(q)
    return q / math.sqrt(q.dot(q))  # = np.linalg.norm(q), which is sqrt(q.dot(q)) for a real vector


def full_configuration(pos_world: np.ndarray, R_world_body: np.ndarray, q_act: np.ndarray) -> np.ndarray:
    """Pinocchio configuration (13,) from base position, base rotation matrix and joint angles."""
    out = np.empty(13)
    out[:3] = pos_world
    out[3:7] = rotation_to_quat_xyzw(R_world_body)
    out[7:] = q_act
    return out


def full_velocity(R_world_body: np.ndarray, linvel_world: np.ndarray, angvel_body: np.ndarray,
                  qd_act: np.ndarray) -> np.ndarray:
    """Pinocchio velocity (12,): the base linear velocity is expressed in the torso frame (STACK.md)."""
    return np.concatenate([R_world_body.T @ linvel_world, angvel_body, qd_act])


class HumeModel:
    """pinocchio model of models/hume.xml plus the per-tick terms. Call `update(q, v)` first.

    Attributes after update (n = NV = 12):
        A: (n, n) inertia matrix (27); Ainv its inverse.
        nle: (n,) b + g, Coriolis/centrifugal plus gravity (27).
        g: (n,) gravity only (kept separately for p*, μ* in the signals).
        J_foot: (2, 3, n) point-foot Jacobians; Jdqd_foot: (2, 3) J̇ q̇ of the feet (classical acceleration).
        p_foot: (2, 3) foot (sphere-centre) positions.
        J_com, Jdqd_com, com, com_vel: CoM Jacobian (3, n), drift (3,), position and velocity.
        J_ang, Jdqd_ang: torso angular-velocity Jacobian (3, n) in world axes and its drift (3,).
        R_body: (3, 3) torso rotation, world <- body.
    """

    def __init__(self, robot_path: str):
        self.model = pin.buildModelFromMJCF(str(robot_path))
        self.data = self.model.createData()
        if self.model.nv != NV or self.model.nq != NQ:
            raise ValueError(f"{robot_path}: expected nq={NQ}, nv={NV}, got {self.model.nq}, {self.model.nv}")
        self.mass = float(sum(i.mass for i in self.model.inertias))
        self.foot_frames = [self.model.getFrameId(f"{f}_foot") for f in FEET]
        self.torso_frame = self.model.getFrameId("imu")
        self.led_frames = [self.model.getFrameId(f"led{i}") for i in range(7)]
        self.zero_v = np.zeros(NV)
        self.J_foot = np.zeros((2, 3, NV))
        self.Jdqd_foot = np.zeros((2, 3))
        self.p_foot = np.zeros((2, 3))
        self.q = pin.neutral(self.model)
        self.v = np.zeros(NV)

    def update(self, q: np.ndarray, v: np.ndarray) -> None:
        """Evaluate all terms at configuration q (13,) and velocity v (12,).

        Only the foot and torso frames are placed (data.oMf of the other frames is not updated here).
        """
        m, d = self.model, self.data
        self.q, self.v = q, v
        pin.computeAllTerms(m, d, q, v)
        self.A = d.M.copy()
        # pinocchio 3+ fills both triangles and returns a new array (a copy of data.Minv): no .copy() needed
        self.Ainv = pin.computeMinverse(m, d, q)
        self.nle = d.nle.copy()
        self.J_com = d.Jcom.copy()
        self.com = d.com[0].copy()
        self.com_vel = d.vcom[0].copy()
        J_foot, Jdqd, p_foot = self.J_foot, self.Jdqd_foot, self.p_foot
        for i, fid in enumerate(self.foot_frames):
            p_foot[i] = pin.updateFramePlacement(m, d, fid).translation  # this frame only (see the docstring)
            J_foot[i] = pin.getFrameJacobian(m, d, fid, LWA)[:3]
            Jdqd[i] = pin.getFrameJacobianTimeVariation(m, d, fid, LWA)[:3] @ v
        tf = self.torso_frame
        self.R_body = pin.updateFramePlacement(m, d, tf).rotation.copy()
        self.J_ang = pin.getFrameJacobian(m, d, tf, LWA)[3:]
        self.Jdqd_ang = pin.getFrameJacobianTimeVariation(m, d, tf, LWA)[3:] @ v
        # CoM drift J̇_com q̇: the CoM acceleration at zero joint acceleration (classical, world frame).
        pin.centerOfMass(m, d, q, v, self.zero_v)
        self.Jdqd_com = d.acom[0].copy()

    def gravity(self, q: np.ndarray) -> np.ndarray:
        return pin.computeGeneralizedGravity(self.model, self.data, q).copy()

    def foot_positions(self, q: np.ndarray) -> np.ndarray:
        """(2, 3) foot positions at q (kinematics only)."""
        pin.framesForwardKinematics(self.model, self.data, q)
        return np.array([self.data.oMf[f].translation for f in self.foot_frames])

    def com_position(self, q: np.ndarray) -> np.ndarray:
        return pin.centerOfMass(self.model, self.data, q).copy()

    def led_positions_body(self) -> np.ndarray:
        """(7, 3) LED marker positions in the torso frame, from the robot description (the default pattern)."""
        q = pin.neutral(self.model)
        pin.framesForwardKinematics(self.model, self.data, q)
        base = self.data.oMi[1]
        return np.array([base.actInv(self.data.oMf[f]).translation for f in self.led_frames])

    def solve_stance(self, foot_targets: np.ndarray, com_target: np.ndarray, q0: np.ndarray,
                     iters: int = 100) -> np.ndarray:
        """Damped least-squares IK: feet at `foot_targets` (2, 3), CoM at `com_target` (3,), torso upright.

        Used only to build initial poses. Returns the configuration (13,).
        """
        m, d = self.model, self.data
        q = q0.copy()
        for _ in range(iters):
            pin.computeJointJacobians(m, d, q)
            pin.updateFramePlacements(m, d)
            com = pin.centerOfMass(m, d, q)
            Jc = pin.jacobianCenterOfMass(m, d, q)
            rows, errs = [], []
            for i, fid in enumerate(self.foot_frames):
                rows.append(pin.getFrameJacobian(m, d, fid, LWA)[:3])
                errs.append(foot_targets[i] - d.oMf[fid].translation)
            rows.append(Jc)
            errs.append(com_target - com)
            R = d.oMi[1].rotation
            rows.append(pin.getFrameJacobian(m, d, self.torso_frame, LWA)[3:])
            errs.append(-pin.log3(R))
            J = np.vstack(rows)
            e = np.concatenate(errs)
            dq = J.T @ np.linalg.solve(J @ J.T + 1e-8 * np.eye(len(e)), e)
            q = pin.integrate(m, q, dq)
            if np.linalg.norm(e) < 1e-10:
                break
        return q

    @staticmethod
    def n_act() -> int:
        return N_JOINTS
