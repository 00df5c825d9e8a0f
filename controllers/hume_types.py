"""Typed inputs and outputs of the Hume control core: what Hume's central controller would see and send.

Kim et al. (2016), Sec. III-A/B and Fig. 2: six joint encoders, six SEA spring-deflection torque sensors, two
contact switches at the shank tips, a torso IMU (gyro + accelerometer) and a PhaseSpace motion-capture stream of
seven LED markers (480 Hz, about 5 ms late, some markers missing). The central controller sends desired joint
torques to the six joint-level torque controllers.

Frames: `_world` the inertial frame (z up), `_body` the torso (floating-base) frame. Joint order is the paper's,
right leg first: `HUME_JOINTS`. Feet are indexed 0 = right, 1 = left (as f_R, f_L in (6)-(9)).
"""
from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

RIGHT, LEFT = 0, 1
FEET = ("r", "l")
HUME_JOINTS = ("r_abduction", "r_hip", "r_knee", "l_abduction", "l_hip", "l_knee")
N_JOINTS = 6
N_LEDS = 7
SERVO_DT = 0.000667  # [s], the 0.667 ms servo round trip of Sec. III-C


@dataclass
class MocapFrame:
    """One PhaseSpace update as it reaches the controller.

    Attributes:
        t_measured: time in [s] at which the markers were where they are reported (t_arrival - delay).
        visible: (7,) bool, which LEDs were found.
        led_world: (7, 3) marker positions in [m], world frame; rows of missing LEDs are NaN.
    """

    t_measured: float
    visible: np.ndarray
    led_world: np.ndarray


@dataclass
class HumeSensorFrame:
    """One servo tick of Hume's sensor data.

    Attributes:
        t: time in [s].
        q: (6,) joint positions in [rad] (encoders), order `HUME_JOINTS`.
        qd: (6,) joint velocities in [rad/s].
        tau_spring: (6,) SEA spring torques in [N m] (deflection sensors, Fig. 2 τ_sensor).
        motor_vel: (6,) motor velocities reflected to the joint side in [rad/s].
        contact: (2,) bool, foot contact switches (0 = right, 1 = left).
        gyro_body: (3,) IMU angular velocity in [rad/s], torso frame (with bias and noise).
        accel_body: (3,) IMU specific force in [m/s^2], torso frame.
        mocap: the mocap frame that arrived during this tick, or None.
        truth_pos_world, truth_quat_wxyz, truth_linvel_world, truth_angvel_body: the simulator's floating-base
            state. Used ONLY when the controller's `estimator.use_truth` switch is on (the paper's comparison);
            a real robot leaves them None.
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    tau_spring: np.ndarray
    motor_vel: np.ndarray
    contact: np.ndarray
    gyro_body: np.ndarray
    accel_body: np.ndarray
    mocap: MocapFrame | None = None
    truth_pos_world: np.ndarray | None = None
    truth_quat_wxyz: np.ndarray | None = None
    truth_linvel_world: np.ndarray | None = None
    truth_angvel_body: np.ndarray | None = None


@dataclass
class HumeCommand:
    """Desired joint torques for the six joint-level SEA torque controllers, with their gain schedule.

    Attributes:
        tau_des: (6,) desired joint torques in [N m], order `HUME_JOINTS`.
        stance: (6,) bool, True for joints of a stance leg: the torque controller uses its stance gains
            (integral off, Sec. IV-A), else its swing gains.
        stop: True when the controller shut the robot down (fall detected).
    """

    tau_des: np.ndarray
    stance: np.ndarray = field(default_factory=lambda: np.ones(N_JOINTS, bool))
    stop: bool = False
