"""Body orientation estimation from motion capture and a low-cost IMU, Appendix C (52)-(58), plus leg odometry.

Mocap (480 Hz, ~5 ms late, LEDs missing at times) is fused with the gyro: each delayed mocap frame measured at t_k
gets a prior from the last corrected estimate at t_{k-p} propagated with the stored gyro samples (58); the
regularised least-squares affine fit (52)-(57) trades the new marker data against that prior (weight λ on the 9
entries of A); the affine A^k is projected to the closest rotation with Bar-Itzhack's quaternion method [44];
the estimate is then re-propagated with the gyro samples from t_k to the present.

Slip in (58): it propagates the affine transform additively, θ̃ = θ̂ + Σ vec([ω̂ ×]) Δt, which is the
derivative of A only at A = I. The rigid-body kinematics are Ȧ = A [ω_body ×] for a body-frame gyro, so we
propagate A <- A exp([ω Δt ×]) (the same to first order at A = I). The translation x is held, as in (58).

The position and linear velocity of the floating base are not in Appendix C; the paper computes the CoM velocity
"from the IMU signal and the joint encoders" (Sec. VI-A). We do leg odometry for the velocity (stance feet at
rest: v_base = -R (ω × r_foot + J_foot(q) q̇)) and take the position from the same delayed mocap fit (its
translation x^k), bridged to the present with the odometry velocity (`BasePosition`).
"""
from __future__ import annotations

import math
from collections import deque

import numpy as np
import pinocchio as pin

from controllers import linalg as la
from controllers.hume_model import HumeModel
from controllers.hume_types import MocapFrame
from controllers.params import Param

SECTION = "Estimator (App. C)"

PARAMS: list[Param] = [
    Param("estimator.use_truth", 0.0, 0.0, 1.0, "1", "", "App. C", SECTION,
          "controller uses the simulator's base state instead of the estimate (comparison switch)", kind="bool"),
    Param("estimator.lambda", 0.02, 0.0, 10.0, "m^2", "λ", "(55)", SECTION,
          "weight of the IMU-propagated prior on the 9 entries of A (LED residuals are in m^2)"),
    Param("estimator.history_s", 0.05, 0.01, 1.0, "s", "", "(58)", SECTION,
          "length of the stored gyro history (must cover the mocap delay plus dropped frames)"),
]


def skew(w: np.ndarray) -> np.ndarray:
    return np.array([[0.0, -w[2], w[1]], [w[2], 0.0, -w[0]], [-w[1], w[0], 0.0]])


def closest_rotation_bar_itzhack(D: np.ndarray) -> np.ndarray:
    """Rotation matrix closest to a 3x3 matrix D (Bar-Itzhack 2000, [44]): the quaternion is the eigenvector of the
    largest eigenvalue of the symmetric 4x4 matrix K(D); returns the rotation of that quaternion."""
    # floats: numpy's per-element indexing dominates for a 3x3 (the arithmetic is the same IEEE operations)
    (d00, d01, d02), (d10, d11, d12), (d20, d21, d22) = D.tolist()
    K = np.array([
        [d00 - d11 - d22, d10 + d01, d20 + d02, d21 - d12],
        [d10 + d01, d11 - d00 - d22, d21 + d12, d02 - d20],
        [d20 + d02, d21 + d12, d22 - d00 - d11, d10 - d01],
        [d21 - d12, d02 - d20, d10 - d01, d00 + d11 + d22],
    ]) / 3.0
    w, V = la.eigh(K)
    x, y, z, s = V[:, -1].tolist()  # vector part first, scalar last (for R = world <- body, D the same)
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * s), 2 * (x * z + y * s)],
        [2 * (x * y + z * s), 1 - 2 * (x * x + z * z), 2 * (y * z - x * s)],
        [2 * (x * z - y * s), 2 * (y * z + x * s), 1 - 2 * (x * x + y * y)],
    ])


def regressor(pattern: np.ndarray) -> np.ndarray:
    """R of (53): (3n, 12) for θ = (x, vec(A)) with vec row-major, so that ỹ_i = x + A z_i."""
    n = len(pattern)
    Rg = np.zeros((3 * n, 12))
    for i, z in enumerate(pattern):
        for j in range(3):
            Rg[3 * i + j, j] = 1.0
            Rg[3 * i + j, 3 + 3 * j: 6 + 3 * j] = z
    return Rg


def affine_fit(pattern: np.ndarray, leds: np.ndarray, visible: np.ndarray, A_prior: np.ndarray,
               lam: float, Rg: np.ndarray | None = None,
               cache: dict[tuple[bytes, float], tuple[np.ndarray, np.ndarray]] | None = None
               ) -> tuple[np.ndarray, np.ndarray]:
    """(57): regularised least-squares affine transform (x (3,), A (3, 3)) from the visible LEDs.

    pattern: (7, 3) z_i, centred; leds: (7, 3) measured ŷ_i (world); visible: (7,) bool (the knock-out (54));
    A_prior: Ã(k|k-p) of (58); lam: λ of (55); Rg: the regressor (53) of `pattern`, if precomputed;
    cache: a dict kept by the caller (for one `pattern`) in which the visible rows of R and the regularised normal
    matrix are memoised per (visibility mask, λ): they depend on nothing else.
    Solved through the normal equations R_r^T W R_r θ = R_r^T W (ŷ; θ̃) of (56)-(57).
    """
    key = (visible.tobytes(), lam)
    hit = cache.get(key) if cache is not None else None
    if hit is None:
        Rg = regressor(pattern) if Rg is None else Rg
        rows = np.repeat(visible, 3)  # (K_o ⊗ I3) R
        Rv = Rg[rows]
        N = Rv.T @ Rv
        N[3:, 3:] += lam * np.eye(9)  # the λ I_9 block of (55)-(56)
        N += 1e-12 * np.eye(12)  # a 1e-12 ridge keeps N regular when λ = 0 and few LEDs are visible
        hit = (Rv, N)
        if cache is not None:
            if len(cache) > 512:  # 128 masks; λ changes only by live edits
                cache.clear()
            cache[key] = hit
    Rv, N = hit
    rhs = Rv.T @ leds[visible].reshape(-1)
    rhs[3:] += lam * A_prior.reshape(-1)
    theta = la.solve(N, rhs)  # (57)
    return theta[:3], theta[3:].reshape(3, 3)


def propagate(R: np.ndarray, gyro_samples, t0: float, t1: float, dt: float) -> np.ndarray:
    """R(t1) from R(t0) with body-frame gyro samples (t_i, ω_i[, exp(ω_i dt)]), each held for dt (the corrected
    (58)). gyro_samples is ordered by time; a cached full-sample increment exp(ω_i dt) is used when given."""
    start = len(gyro_samples)
    while start > 0 and gyro_samples[start - 1][0] + dt > t0:
        start -= 1
    for i in range(start, len(gyro_samples)):
        sample = gyro_samples[i]
        ti, wi = sample[0], sample[1]
        if ti >= t1:
            break
        a, b = max(ti, t0), min(ti + dt, t1)
        if b <= a:
            continue
        if len(sample) > 2 and a == ti and b == ti + dt:
            R = R @ sample[2]
        else:
            R = R @ _exp3(wi * (b - a))
    return R


def _exp3(phi: np.ndarray) -> np.ndarray:
    """Rodrigues' formula (pin.exp3 without the call overhead)."""
    x, y, z = phi.tolist()  # floats: numpy's per-call overhead dominates for 3-vectors
    th2 = x * x + y * y + z * z
    if th2 < 1e-16:
        return np.array([[1.0, -z, y], [z, 1.0, -x], [-y, x, 1.0]])
    th = math.sqrt(th2)
    a, b = math.sin(th) / th, (1.0 - math.cos(th)) / th2
    return np.array([[1.0 - b * (y * y + z * z), -a * z + b * x * y, a * y + b * x * z],
                     [a * z + b * x * y, 1.0 - b * (x * x + z * z), -a * x + b * y * z],
                     [-a * y + b * x * z, a * x + b * y * z, 1.0 - b * (x * x + y * y)]])


class MocapImuEstimator:
    """Appendix C orientation estimate R (world <- torso) at the servo rate."""

    def __init__(self, pattern_body: np.ndarray, values: dict[str, float], dt: float):
        self.centroid_body = pattern_body.mean(axis=0)
        self.pattern = pattern_body - self.centroid_body  # Σ z_i = 0 (App. C)
        self.Rg = regressor(self.pattern)
        self._fit_cache: dict[tuple[bytes, float], tuple[np.ndarray, np.ndarray]] = {}  # affine_fit's normal matrices
        self.values = values
        self.dt = dt
        self.gyro: deque[tuple[float, np.ndarray]] = deque()
        self.R = np.eye(3)
        self.x_centroid = np.zeros(3)
        self.R_past = np.eye(3)
        self.t_past = 0.0
        self.initialized = False
        self.updates = 0
        self.p_base_measured = np.zeros(3)
        self.fresh = False  # a mocap correction happened in the last step

    def step(self, t: float, gyro_body: np.ndarray, mocap: MocapFrame | None) -> np.ndarray:
        """Add this tick's gyro sample (and mocap frame, if one arrived); return the current R."""
        E = _exp3(gyro_body * self.dt)  # one increment per sample, reused by every propagation
        self.gyro.append((t, gyro_body.copy(), E))
        while self.gyro and self.gyro[0][0] < t - self.values["estimator.history_s"]:
            self.gyro.popleft()
        self.fresh = False
        if mocap is not None and np.count_nonzero(mocap.visible) >= 3:
            self._correct(mocap, t)
            self.fresh = True
        elif self.initialized:
            self.R = self.R @ E
        return self.R

    def _correct(self, f: MocapFrame, t: float) -> None:
        lam = self.values["estimator.lambda"]
        samples = self.gyro
        if not self.initialized:
            x, A = affine_fit(self.pattern, f.led_world, f.visible, np.eye(3), 0.0, self.Rg, self._fit_cache)
            A_hat = closest_rotation_bar_itzhack(A)
            self.initialized = True
        else:
            A_prior = propagate(self.R_past, samples, self.t_past, f.t_measured, self.dt)  # (58), corrected
            x, A = affine_fit(self.pattern, f.led_world, f.visible, A_prior, lam, self.Rg, self._fit_cache)  # (57)
            A_hat = closest_rotation_bar_itzhack(A)
        self.R_past, self.t_past, self.x_centroid = A_hat, f.t_measured, x
        self.p_base_measured = x - A_hat @ self.centroid_body  # torso origin at t_measured
        self.R = propagate(A_hat, samples, f.t_measured, t + self.dt, self.dt)
        self.updates += 1


class LegOdometry:
    """Base linear velocity from the stance feet, joint encoders and the gyro: v = -R (ω × r_f + J_f(q) q̇)."""

    def __init__(self, hm: HumeModel):
        self.model = hm.model
        self.data = hm.model.createData()
        self.feet = hm.foot_frames
        self._q = np.zeros(13)
        self._q[6] = 1.0

    def relative_feet(self, q_act: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """(r (2, 3), J (2, 3, 6)): feet relative to the torso and their joint Jacobians, torso frame."""
        m, d = self.model, self.data
        q = self._q
        q[7:] = q_act
        pin.computeJointJacobians(m, d, q)
        r = np.empty((2, 3))
        J = np.empty((2, 3, 6))
        for i, fid in enumerate(self.feet):
            # only the two foot frames: updateFramePlacements would place every frame (LEDs, IMU) too
            r[i] = pin.updateFramePlacement(m, d, fid).translation
            J[i] = pin.getFrameJacobian(m, d, fid, pin.LOCAL_WORLD_ALIGNED)[:3, 6:]
        return r, J

    @staticmethod
    def velocity(R: np.ndarray, omega_body: np.ndarray, qd_act: np.ndarray, r: np.ndarray, J: np.ndarray,
                 stance: tuple[int, ...]) -> np.ndarray:
        """v_base_world (3,) averaged over the stance feet (each assumed at rest)."""
        w = omega_body.tolist()  # floats: numpy's per-element indexing dominates for 3-vectors
        acc = np.zeros(3)
        for f in stance:
            rf = r[f].tolist()
            acc += np.array([w[1] * rf[2] - w[2] * rf[1], w[2] * rf[0] - w[0] * rf[2], w[0] * rf[1] - w[1] * rf[0]])  # ω × r
            acc += J[f] @ qd_act
        return -(R @ acc) / len(stance)


class BasePosition:
    """Base position: the last mocap fit (delayed) plus the leg-odometry velocity integrated over the delay.

    p(t) = p_mocap(t_k) + ∫_{t_k}^{t} v_odo dt, re-anchored at every mocap frame; between frames p += v_odo dt.
    This is the position counterpart of Appendix C's delayed-measurement handling (our addition: the paper gives
    the orientation only; its mocap reports the global LED positions, Sec. III-A).
    """

    def __init__(self, values: dict[str, float], dt: float):
        self.values = values
        self.dt = dt
        self.history: deque[tuple[float, np.ndarray]] = deque()
        self.p = np.zeros(3)
        self.initialized = False

    def step(self, t: float, v_world: np.ndarray, p_mocap: np.ndarray | None, t_mocap: float) -> np.ndarray:
        self.history.append((t, v_world.copy()))
        while self.history and self.history[0][0] < t - self.values["estimator.history_s"]:
            self.history.popleft()
        if p_mocap is not None:
            px, py, pz = p_mocap.tolist()  # floats: numpy's per-call overhead dominates for 3-vectors
            for ti, vi in reversed(self.history):
                if ti + self.dt <= t_mocap:
                    break
                h = min(ti + self.dt, t + self.dt) - max(ti, t_mocap)
                vx, vy, vz = vi.tolist()
                px, py, pz = px + vx * h, py + vy * h, pz + vz * h
            self.p, self.initialized = np.array([px, py, pz]), True
        elif self.initialized:
            self.p = self.p + v_world * self.dt
        return self.p
