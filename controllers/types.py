"""Typed inputs and outputs of the control cores: what a real robot's controller would see and send.

Frames: `_foot` is the FT-sensor site frame of that foot, `_world` the inertial frame, `_torso` the torso
frame T of Sygulla & Rixen (2020). Feet are indexed 0 = left, 1 = right throughout.
"""
from __future__ import annotations

from dataclasses import dataclass

import numpy as np

LEFT, RIGHT = 0, 1
FEET = ("l", "r")


@dataclass
class SensorFrame:
    """One servo tick of LOLA's sensor data. No ground truth, no terrain knowledge.

    Attributes:
        t: time in [s].
        q: (12,) joint positions in [rad] (encoders), order of `LOLA_JOINTS`.
        qd: (12,) joint velocities in [rad/s].
        ft_force_foot: (2, 3) force the ankle exerts on the foot, in the FT site frame, [N].
        ft_torque_foot: (2, 3) torque the ankle exerts on the foot about the FT site, site frame, [N m].
        pads: (2, 4) bool, pad contact switches (pad i: 0 front-left, 1 front-right, 2 rear-left, 3 rear-right).
        incl: (2,) torso inclination [φx, φy] in [rad] from the IMU (φy > 0: forward).
        incl_rate: (2,) inclination rate in [rad/s] from the IMU gyro.
    """

    t: float
    q: np.ndarray
    qd: np.ndarray
    ft_force_foot: np.ndarray
    ft_torque_foot: np.ndarray
    pads: np.ndarray
    incl: np.ndarray
    incl_rate: np.ndarray


@dataclass
class JointCommand:
    """Position-controlled joint targets sent at the servo rate.

    Attributes:
        q_des: (12,) joint position targets in [rad].
        qd_des: (12,) joint velocity targets in [rad/s] (feed-forward; the sim's servos may ignore it).
        stop: True when the controller shut the joints down (fall detected).
    """

    q_des: np.ndarray
    qd_des: np.ndarray
    stop: bool = False


LOLA_JOINTS = tuple(
    f"{s}_{j}" for s in FEET for j in ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
)
PAD_CODES_ALL = 15


def pad_code(bits: np.ndarray) -> int:
    """Bit code 0-15 of four pad states (pad i -> bit i); 15 = all pads closed (Fig. 12)."""
    return int(bits[0]) | (int(bits[1]) << 1) | (int(bits[2]) << 2) | (int(bits[3]) << 3)
