"""Appendix C estimator against known ground truth: the affine fit (52)-(57) with the closest-rotation projection
recovers a known rotation from noisy, partially occluded markers; Bar-Itzhack's quaternion method equals the SVD
(polar) projection; the full mocap + IMU estimator with 5 ms delay, 480 Hz, dropouts, gyro bias and noise tracks a
rotating body; leg odometry gives the base velocity of a robot whose feet are at rest. Seeded, deterministic."""
import numpy as np
import pinocchio as pin
import pytest
from scipy.spatial.transform import Rotation

from controllers.hume_estimator import (PARAMS, LegOdometry, MocapImuEstimator, affine_fit,
                                        closest_rotation_bar_itzhack)
from controllers.hume_model import HumeModel
from controllers.hume_types import MocapFrame
from models import MODELS_DIR

VALUES = {p.name: p.default for p in PARAMS}


@pytest.fixture(scope="module")
def hm():
    return HumeModel(str(MODELS_DIR / "hume.xml"))


def angle(Ra, Rb):
    return float(np.arccos(np.clip((np.trace(Ra.T @ Rb) - 1) / 2, -1, 1)))


def test_bar_itzhack_equals_svd_projection():
    rng = np.random.default_rng(1)
    for _ in range(10):
        R = Rotation.random(random_state=int(rng.integers(1 << 30))).as_matrix()
        D = R + 0.1 * rng.normal(size=(3, 3))
        U, _, Vt = np.linalg.svd(D)
        R_svd = U @ np.diag([1, 1, np.linalg.det(U @ Vt)]) @ Vt
        np.testing.assert_allclose(closest_rotation_bar_itzhack(D), R_svd, atol=1e-12)


def test_affine_fit_recovers_rotation_from_noisy_occluded_markers(hm):
    rng = np.random.default_rng(2)
    pattern_body = hm.led_positions_body()
    z = pattern_body - pattern_body.mean(axis=0)
    lam = VALUES["estimator.lambda"]
    errs_reg, errs_plain, errs_prior = [], [], []
    for trial in range(50):
        R = Rotation.random(random_state=trial).as_matrix()
        x = rng.uniform(-1, 1, 3)
        leds = x + z @ R.T + 0.0003 * rng.normal(size=(7, 3))  # 0.3 mm noise
        # all seven LEDs, no prior: the plain least-squares affine fit of (52)-(53)
        xf, A = affine_fit(z, leds, np.ones(7, bool), np.eye(3), 0.0)
        assert angle(closest_rotation_bar_itzhack(A), R) < 0.005
        np.testing.assert_allclose(xf, x, atol=1e-3)
        # three of seven LEDs occluded, an IMU prior about 0.01 rad off
        visible = np.ones(7, bool)
        visible[rng.choice(7, 3, replace=False)] = False
        leds_o = leds.copy()
        leds_o[~visible] = np.nan
        prior = R @ pin.exp3(0.01 * rng.normal(size=3) / np.sqrt(3))
        _, A = affine_fit(z, leds_o, visible, prior, lam)  # (57)
        errs_reg.append(angle(closest_rotation_bar_itzhack(A), R))
        _, A0 = affine_fit(z, leds_o, visible, prior, 0.0)
        errs_plain.append(angle(closest_rotation_bar_itzhack(A0), R))
        errs_prior.append(angle(prior, R))
    assert max(errs_reg) < 0.015 and np.mean(errs_reg) < 0.7 * np.mean(errs_prior)
    # without the regularisation of (55)-(57) four markers can leave the affine fit badly conditioned
    assert max(errs_plain) > 3 * max(errs_reg)


def test_delayed_mocap_and_biased_gyro_track_a_rotating_body(hm):
    rng = np.random.default_rng(3)
    dt, T = 0.000667, 1.5
    pattern_body = hm.led_positions_body()
    est = MocapImuEstimator(pattern_body, dict(VALUES), dt)
    omega = np.array([0.3, -0.5, 0.8])  # rad/s, body frame
    bias = np.radians(0.25) * np.array([1.0, -1.0, 1.0])
    R0 = Rotation.from_rotvec([0.2, -0.1, 0.3]).as_matrix()
    Rt = lambda t: R0 @ pin.exp3(omega * t)
    p = lambda t: np.array([0.1 * t, 0.0, 1.0])
    queue, next_cap, errs = [], 0.0, []
    for k in range(int(T / dt)):
        t = k * dt
        while t >= next_cap:  # capture at 480 Hz, random dropouts
            vis = rng.random(7) > 0.3
            leds = p(next_cap) + pattern_body @ Rt(next_cap).T + 0.0003 * rng.normal(size=(7, 3))
            leds[~vis] = np.nan
            queue.append(MocapFrame(next_cap, vis, leds))
            next_cap += 1 / 480
        frame = None
        while queue and queue[0].t_measured + 0.005 <= t:
            frame = queue.pop(0)
        gyro = omega + bias + np.radians(0.25) * rng.normal(size=3)
        R_hat = est.step(t, gyro, frame)
        if est.initialized and t > 0.05:
            errs.append(angle(R_hat, Rt(t + dt)))
    assert est.updates > 600
    assert max(errs) < 0.01
    # without mocap, the same gyro drifts: 1.5 s x 0.25 deg/s bias x sqrt(3) = 0.011 rad, plus the noise
    R = R0.copy()
    for k in range(int(T / dt)):
        R = R @ pin.exp3((omega + bias) * dt)
    assert angle(R, Rt(T)) > 0.005


def test_leg_odometry_velocity(hm):
    rng = np.random.default_rng(4)
    q = hm.solve_stance(np.array([[0.05, -0.1, 0.012], [-0.05, 0.1, 0.012]]), np.array([0.0, 0.0, 0.93]),
                        np.concatenate([[0, 0, 0.93, 0, 0, 0, 1], [0, -0.45, 0.9, 0, -0.45, 0.9]]))
    hm.update(q, np.zeros(12))
    Js = np.vstack(hm.J_foot)
    v = rng.normal(size=12)
    v -= np.linalg.pinv(Js) @ (Js @ v)  # both feet at rest
    odo = LegOdometry(hm)
    r, J = odo.relative_feet(q[7:])
    R = hm.R_body
    v_world = odo.velocity(R, v[3:6], v[6:], r, J, (0, 1))
    np.testing.assert_allclose(v_world, R @ v[:3], atol=1e-9)
