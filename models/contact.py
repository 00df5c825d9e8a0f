"""LOLA's simulated pad-ground contact as a parameter: MuJoCo's contact impedance d of the pads (models/lola.xml).

MuJoCo's soft contact works in acceleration space, so a contact's force for a given penetration scales with the
contacting body's effective mass: with the model's d = 0.9 a light swing foot meets a ground ~20 times softer
than the standing robot does (on the early_contact impact the foot sinks 10 mm while carrying 96 N). A lower d
lets MuJoCo's regulariser (set by the constant invweight0) dominate the body's current inverse inertia, so the
contact approaches a spring in force units. Measured: the standing robot's stiffness stays 327 kN/m per foot
(the paper's 652 kN/m total, `python -m app.calibration`) for every d when the pads' direct-form stiffness is
k = 5880 (1 - d) [1/s^2] (d 0.9: 588, the model's; 0.8: 1177; 0.5: 2940; 0.1: 5290; within 0.1 %), with the
model's damping ratio b / k = 5.6 / 588. tests/test_lola_model.py checks both ends.

Why the default stays 0.9: from d 0.7 down, every flat touchdown of a variant with the early-contact method
raises an early contact (10 ms before the planned double support at 0.7, 36-49 ms at 0.5-0.3): (10) sets the
swing foot at the stance foot's compressed height, and a stiff swing contact carries more than F_ec,th = 100 N
within that interference. The paper's threshold exists so that ordinary touchdowns do not trigger the method
("otherwise every real-world contact would trigger this logic"). At 0.8 flat touchdowns do not trigger yet, but
the swing foot already carries 38-50 N in the 100 ms before its planned touchdown (median 38 N; at 0.9: 1 N), half
the threshold, so 0.9 keeps the margin. The parameter is here to measure how much of a
result is the simulator's contact: `footlab reproduce --set contact.solimp_d=0.1`.

Friction creep, `contact.noslip_iterations`. MuJoCo's soft friction lets a loaded contact creep under any
tangential load: the standing robot turns 3.4° in 0.5 s under a 10 N m yaw torque on its torso, 10.6° under
30 N m (tests/test_lola_model.py). MuJoCo's noslip solver (option noslip_iterations, a post-processing of the
friction forces) removes that: 0.05° under 10 N m, 0.97° under 30 N m, and it slips only past the friction limit
(44° under 60 N m, with or without it). It costs ~15 % of the run time (`footlab reproduce` 75 s against 65 s)
and did not change a claim: 3 of 15 pass with 5 iterations too (`footlab reproduce --vary
contact.noslip_iterations=0,5`). Default 0, the model file as written, so that every result so far stands.
Walking, the whole robot still turns about its stance foot with noslip on (flat ground, left single support:
1.7-5.3 deg/s mean for pyramidal or elliptic cones, impratio 1 or 10, noslip 0-20, all four pads loaded,
|T_z| < 15 N m); on step_down (4 cm, ref) it turns 16° in 0.5 s on the board without noslip, 6° with it. Probed
outside the model: the pads' solref damping (5.6 1/s) also sets the friction's, and with an elliptic cone and
pad-ground pairs of solreffriction damping 100 1/s the turning falls to 0.4 deg/s; the claims stay at 3 of 15,
and at 200 1/s the flat walk falls. The model is left as it is (every result would change).

Read when the scene is built (a run's start, the workbench's Reset); a live edit applies at the next Reset.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from controllers.params import Param

if TYPE_CHECKING:  # no mujoco import at run time: controllers/lola.py lists these parameters (numpy + pinocchio only)
    import mujoco

SECTION = "Simulated ground contact (models/lola.xml, not the controller)"
MODEL_D = 0.9  # the impedance models/lola.xml carries
K_TIMES_ONE_MINUS_D = 5880.0  # [1/s^2]: k (1 - d) measured constant at 327 kN/m standing
B_OVER_K = 5.6 / 588.0  # [s]: the model's damping over stiffness

PARAMS: list[Param] = [
    Param("contact.solimp_d", MODEL_D, 0.1, 0.9, "1", "d", "models/lola.xml", SECTION,
          "MuJoCo impedance of the pad contacts (stiffness recalibrated to keep 327 kN/m per foot standing); lower: "
          "a swing foot's contact nearly as stiff as the stance foot's; applies at the next Reset"),
    Param("contact.noslip_iterations", 0, 0, 20, "1", "", "MuJoCo option noslip_iterations", SECTION,
          "iterations of MuJoCo's noslip solver, which removes the soft friction's creep (0: off, the model file's "
          "setting); applies at the next Reset", kind="int"),
]


def pad_solref(d: float) -> tuple[float, float]:
    """Direct-form (stiffness, damping) [1/s^2, 1/s] of the pads for impedance d: 327 kN/m per foot standing."""
    if not 0.0 < d < 1.0:
        raise ValueError(f"contact impedance d must lie in (0, 1), got {d}")
    k = K_TIMES_ONE_MINUS_D * (1.0 - d)
    return k, B_OVER_K * k


def apply_pad_contact(spec: mujoco.MjSpec, d: float) -> int:
    """Set the pads' solref/solimp in `spec` for impedance d (before compile); returns the number of pads set.
    At the model's own d nothing is touched, so default runs compile the model file exactly as written."""
    if d == MODEL_D:
        return 0
    k, b = pad_solref(d)
    n = 0
    for g in spec.geoms:
        if "_pad" in g.name:
            g.solref = [-k, -b]
            g.solimp = [d, d, g.solimp[2], g.solimp[3], g.solimp[4]]
            n += 1
    if n == 0:
        raise ValueError("the scene has no pad geoms (*_pad*) to set the contact of")
    return n


def apply_noslip(spec: mujoco.MjSpec, iterations: int) -> bool:
    """Set MuJoCo's noslip solver iterations in `spec` (before compile); returns whether anything changed. 0, the
    model file's setting, touches nothing."""
    n = int(iterations)
    if n < 0:
        raise ValueError(f"noslip iterations must be >= 0, got {iterations}")
    if n == 0:
        return False
    spec.option.noslip_iterations = n
    return True
