"""Shared helpers of the MuJoCo-vs-pinocchio parity tests (tests/test_lola_model.py, tests/test_hume_model.py).

One robot description serves both engines; these helpers load the pair and compare their rigid-body terms on
the same configuration: mass matrix, gravity torques, site placements and site Jacobians. The base-velocity
conventions differ (MuJoCo: world-frame linear velocity; pinocchio: body-frame), so every comparison goes
through the map `base_T`. Not a test module itself (no `test_` prefix).
"""
from __future__ import annotations

from pathlib import Path
from typing import Iterable

import mujoco
import numpy as np
import pinocchio as pin


def load_models(scene: Path, robot: Path) -> tuple[mujoco.MjModel, mujoco.MjData, pin.Model, pin.Data]:
    """MuJoCo model + data of the scene file, pinocchio model + data of the bare robot file."""
    m = mujoco.MjModel.from_xml_path(str(scene))
    pm = pin.buildModelFromMJCF(str(robot))
    return m, mujoco.MjData(m), pm, pm.createData()


def to_pin(q_mj: np.ndarray) -> np.ndarray:
    """MuJoCo free-joint configuration (quaternion w, x, y, z) -> pinocchio's (x, y, z, w)."""
    w, x, y, z = q_mj[3:7]
    return np.concatenate([q_mj[:3], [x, y, z, w], q_mj[7:]])


def base_T(q_mj: np.ndarray) -> np.ndarray:
    """v_mj = T v_pin: MuJoCo's base linear velocity is world-frame, pinocchio's body-frame (STACK.md). (nv, nv)"""
    R = np.zeros(9)
    mujoco.mju_quat2Mat(R, q_mj[3:7])
    T = np.eye(len(q_mj) - 1)
    T[:3, :3] = R.reshape(3, 3)
    return T


def full_mass_matrix(m: mujoco.MjModel, d: mujoco.MjData) -> np.ndarray:
    """Dense MuJoCo mass matrix (nv, nv), column by column through mj_mulM (independent of qM's layout)."""
    out = np.zeros((m.nv, m.nv))
    e = np.zeros(m.nv)
    col = np.zeros(m.nv)
    for i in range(m.nv):
        e[:] = 0
        e[i] = 1
        mujoco.mj_mulM(m, d, col, e)
        out[:, i] = col
    return out


def assert_rigid_body_parity(models: tuple, configs: Iterable[np.ndarray], sites: tuple[str, ...]) -> None:
    """At rest on every configuration: M, gravity torques, and each site's pose and Jacobian agree.

    Args:
        models: (MjModel, MjData, pin.Model, pin.Data) as from `load_models`.
        configs: MuJoCo configurations (nq,) with no contact (the bias force must be gravity alone).
        sites: names that are MuJoCo sites and pinocchio frames alike.
    """
    m, d, pm, pd = models
    for q in configs:
        d.qpos[:] = q
        d.qvel[:] = 0
        mujoco.mj_forward(m, d)
        qp = to_pin(q)
        M_pin = pin.crba(pm, pd, qp)
        M_pin = np.triu(M_pin) + np.triu(M_pin, 1).T
        Ti = np.linalg.inv(base_T(q))
        np.testing.assert_allclose(full_mass_matrix(m, d), Ti.T @ M_pin @ Ti, atol=1e-9)
        g_pin = pin.computeGeneralizedGravity(pm, pd, qp)
        np.testing.assert_allclose(d.qfrc_bias, Ti.T @ g_pin, atol=1e-9)
        pin.computeJointJacobians(pm, pd, qp)
        pin.updateFramePlacements(pm, pd)
        for s in sites:
            _assert_site_parity(m, d, pm, pd, s, Ti)


def _assert_site_parity(m: mujoco.MjModel, d: mujoco.MjData, pm: pin.Model, pd: pin.Data, site: str,
                        Ti: np.ndarray) -> None:
    """Site position, rotation and (3, nv) Jacobians, after mj_forward and pinocchio's frame update."""
    fid = pm.getFrameId(site)
    np.testing.assert_allclose(d.site(site).xpos, pd.oMf[fid].translation, atol=1e-12)
    np.testing.assert_allclose(d.site(site).xmat.reshape(3, 3), pd.oMf[fid].rotation, atol=1e-12)
    jp, jr = np.zeros((3, m.nv)), np.zeros((3, m.nv))
    mujoco.mj_jacSite(m, d, jp, jr, m.site(site).id)
    J = pin.getFrameJacobian(pm, pd, fid, pin.LOCAL_WORLD_ALIGNED)
    np.testing.assert_allclose(jp, J[:3] @ Ti, atol=1e-9)
    np.testing.assert_allclose(jr, J[3:] @ Ti, atol=1e-9)
