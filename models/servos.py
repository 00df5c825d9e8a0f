"""LOLA's simulated joint servos as a parameter: the stiffness kp of the position servos (models/lola.xml).

The paper's robot has position-controlled joints far stiffer than its ground; the model's servos (kp = 2e4 N m/rad,
kv = 110 N m s/rad, armature 0.1) are not: the force control (8) moves a foot through the joint targets, and the
legs give way in series with the 327 kN/m ground, so the stiffness the controller works against, read at the
torso, is 133 kN/m per foot (c_z 1.67e7; `python -m app.calibration`). This parameter measures how much of a
result is that compliance. kv follows kp at the model's damping ratio, kv = 110 sqrt(kp / 2e4).

Measured, standing (`python -m app.calibration servo.kp=K`): the commanded stiffness per foot is 133 / 198 / 241 /
270 kN/m at kp 2e4 / 5e4 / 1e5 / 2e5 (c_z_commanded 1.67e7 / 2.47e7 / 3.01e7 / 3.38e7), the contact's own
327 kN/m at every kp. A run on other servos should set hybrid.c_z to its c_z_commanded, as the model's default
does for its own servos (controllers/hybrid_control.py).

Stiffer servos are stepped finer: `physics_substeps` gives the physics steps per 1 ms control tick (2 at 5e4 and 1e5),
`apply_servos` sets the timestep and `app.sim.LolaSim` steps that many times a tick. Up to this change every kp was
stepped at 1 ms, and at kp >= 1e5 the robot yawed and walked ~37 cm off its plan (a board placed on the plan was
missed): every servo study before it at 1e5 and above measured that artefact.

The range ends at 1e5, where flat ref and new walk 21 steps (with the default c_z and with 3.01e7). At 2e5, finely
stepped (3 or 4 steps a tick), flat/ref walks but flat/new falls at 4.1-4.6 s (right foot tilted 13 deg onto its toe
in its single support), also with c_z 3.38e7; it walks with either the CoM-acceleration method or the early-contact
method off: the loss of stability the paper's Discussion warns of for the double integrator of (26), "depending on
the model uncertainties like the contact stiffness and the joint controllers".

Why the model keeps 2e4: with kp = 5e5 each 1 ms target step rang the servo and shook the feet (models/lola.xml).
Stiffer servos are closer to LOLA, but they do not bring the paper's results closer: `footlab reproduce --vary
servo.kp=2e4,5e4,1e5 --vary-with hybrid.c_z=1.65e7,2.47e7,3.01e7` passes 6 / 5 / 5 of 16 (finely stepped; heel_only/new
falls on the stiffer two, uneven/new too; README, "How robust").

Read when the scene is built (a run's start, the workbench's Reset); a live edit applies at the next Reset.
"""
from __future__ import annotations

import math
from typing import TYPE_CHECKING

from controllers.params import Param

if TYPE_CHECKING:  # no mujoco import at run time: controllers/lola.py lists these parameters (numpy + pinocchio only)
    import mujoco

SECTION = "Simulated joint servos (models/lola.xml, not the controller)"
MODEL_KP = 2.0e4  # [N m/rad], the stiffness models/lola.xml gives every leg servo
MODEL_KV = 110.0  # [N m s/rad], its damping

PARAMS: list[Param] = [
    Param("servo.kp", MODEL_KP, 1.0e4, 1.0e5, "N m/rad", "k_p", "models/lola.xml", SECTION,
          "stiffness of every joint's position servo (kv follows at the model's damping ratio); stiffer: closer "
          "to LOLA, set hybrid.c_z to `python -m app.calibration servo.kp=...`'s c_z_commanded; applies at the "
          "next Reset"),
]


CONTROL_DT = 1e-3  # [s], LOLA's servo tick (the controller's dt, models/lola.xml's timestep)
ARMATURE = 0.1  # [kg m^2], models/lola.xml's joint armature: it dominates the lightest joints' inertia
MAX_OMEGA_H = 0.5  # largest servo-mode omega * h the physics step may take (see physics_substeps)


def physics_substeps(kp: float, dt: float = CONTROL_DT) -> int:
    """Physics steps per control tick for servos of stiffness kp [N m/rad]: the smallest n with omega h <= 0.5,
    h = dt / n, omega = sqrt(kp / armature) the servo mode of the lightest joints.

    Why: MuJoCo's implicitfast integrator takes kv implicitly but kp explicitly, so a stiff servo stepped at 1 ms is
    resolved badly. Measured on flat/ref (12 s, `footlab sweep --scenario flat --grid servo.kp=...`): at kp 1e5
    (omega h = 1.0) the whole robot yawed +-4-7 deg at every step, its stance foot turning on the ground, and
    drifted 37 cm sideways and 30 cm behind the plan (2e5: 39 cm), so a board placed on the plan was missed; at
    5e4 (0.71) and 2e4 (0.45) the torso yaws < 0.1 deg and the feet land within 2 cm of the plan. In 2 steps per
    tick (0.5) kp 1e5 walks as straight as 2e4 does (drift 2.8 cm in 12 s, 2e4: 2.6); kp 2e5 drifted 7.5 cm in 2
    steps (0.71) and 2.8 cm in 3 (0.47), hence the bound 0.5. 1 at the model's own kp: default runs are unchanged."""
    _check_kp(kp)
    return max(1, math.ceil(math.sqrt(kp / ARMATURE) * dt / MAX_OMEGA_H - 1e-9))


def _check_kp(kp: float) -> None:
    if not (math.isfinite(kp) and kp > 0.0):
        raise ValueError(f"servo stiffness kp must be a positive number, got {kp}")


def servo_gains(kp: float) -> tuple[float, float]:
    """(kp, kv) of a servo of stiffness kp [N m/rad] at the model's damping ratio: kv = 110 sqrt(kp / 2e4)."""
    _check_kp(kp)
    return float(kp), MODEL_KV * math.sqrt(kp / MODEL_KP)


def apply_servos(spec: "mujoco.MjSpec", kp: float) -> int:
    """Set every position actuator of `spec` to stiffness kp (before compile); returns the number set. At the
    model's own kp nothing is touched, so default runs compile the model file exactly as written."""
    kp, kv = servo_gains(float(kp))
    if kp == MODEL_KP:
        return 0
    spec.option.timestep = CONTROL_DT / physics_substeps(kp)  # LolaSim steps the physics that many times a tick
    n = 0
    for a in spec.actuators:
        # a position actuator: force = kp (ctrl - q) - kv qdot, i.e. gainprm[0] = kp, biasprm[1:3] = (-kp, -kv)
        a.gainprm[0] = kp
        a.biasprm[1] = -kp
        a.biasprm[2] = -kv
        n += 1
    if n == 0:
        raise ValueError("the scene has no actuators to set the servo gains of")
    return n
