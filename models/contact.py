"""LOLA's simulated pad-ground contact as a parameter: MuJoCo's contact impedance d of the pads (models/lola.xml).

MuJoCo's soft contact works in acceleration space, so at a high d a contact's force for a given penetration scales
with the contacting body's effective mass: at d = 0.9 a light swing foot met a ground ~20 times softer than the
standing robot did (on the early_contact impact the foot sank 10 mm while carrying 96 N). A lower d lets MuJoCo's
regulariser (set by the constant invweight0) dominate the body's current inverse inertia, so the contact approaches
a spring in force units. Measured: the standing robot's stiffness stays 327 kN/m per foot (the paper's 652 kN/m
total, `python -m app.calibration`) for every d when the pads' direct-form stiffness is k = 5880 (1 - d) [1/s^2]
(d 0.9: 588; 0.8: 1177; 0.5: 2940; 0.1: 5292, the model's; within 0.1 %), with the damping ratio b / k = 5.6 / 588.
tests/test_lola_model.py checks both ends.

The model's d is 0.1 (it was 0.9 up to commit f5e8807): a board does not soften for a light foot, and the paper's
first experiment is an impact. The consequence, from d 0.7 down: every flat touchdown of a variant with the
early-contact method raises an early contact (10 ms before the planned double support at 0.7, ~51 ms at 0.1): the
swing foot arrives 4-5 mm lower than planned, which at d 0.9 it did inside the floor carrying ~0 N (models/lola.xml
has the figures). The parameter is here to measure how much of a result is the simulator's contact: `footlab
reproduce --set contact.solimp_d=0.9` reruns the old one.

Friction creep, `contact.noslip_iterations`. MuJoCo's soft friction lets a loaded contact creep under any
tangential load: the standing robot turns 4.9° in 0.5 s under a 10 N m yaw torque on its torso, 15.2° under
30 N m (at d 0.9: 3.4° and 10.6°; tests/test_lola_model.py). MuJoCo's noslip solver (option noslip_iterations, a
post-processing of the friction forces) removes most of it: 0.05° under 10 N m, 0.47° under 30 N m (at d 0.9 it
slipped only past the friction limit, 44° under 60 N m, with or without it).
The model's setting is 5 iterations (after b008e5b; it was 0, off). Walking flat ground with the creep, by step 8
both feet landed 4 cm left of the plan and by step 16 8 cm (flat/new), so the boards of the partial-foothold
experiments, planned 1.5 cm clear of the right sole's inner edge, stood under a foot hanging over that edge
(heel_only/new 0.83 s up to 3.6 cm; step_down 6 cm/new 0.75 s up to 7.1 cm): a partial foothold no experiment
asked for. With 5 iterations the feet land within 3 mm of the plan sideways over 16 s, and no board run
overhangs. Cost: the real-time factor of a flat walk falls from 5.0 to 4.1 (one core). `footlab reproduce`: 5
pass / 5 miss / 5 n/a either way, with other rows (model choices in the README).
Measured at d 0.9 (before the model's d became 0.1): it cost ~15 % of the run time and changed no claim (3 of 15
with 5 iterations too, `footlab reproduce --vary contact.noslip_iterations=0,5`). Walking, the stance foot
itself turns and slides on the floor: flat ground, the right foot's single support from 1.9 to 2.3 s, 2.6° and
16 mm at d 0.1 (2.4° and 12 mm at 0.9; 1.0° and 3 mm at 0.9 with 20 noslip iterations) while its contact points
carry a few N of friction against 40-90 N normal each: the pads' solref damping also sets the friction's.
Probed at d 0.9, outside the model: with an elliptic cone and pad-ground pairs of solreffriction damping
100 1/s the turning fell to 0.4 deg/s, the claims stayed at 3 of 15, and at 200 1/s the flat walk fell.

Read when the scene is built (a run's start, the workbench's Reset); a live edit applies at the next Reset.
"""
from __future__ import annotations

from typing import TYPE_CHECKING

from controllers.params import Param

if TYPE_CHECKING:  # no mujoco import at run time: controllers/lola.py lists these parameters (numpy + pinocchio only)
    import mujoco

SECTION = "Simulated ground contact (models/lola.xml, not the controller)"
MODEL_D = 0.1  # the impedance models/lola.xml carries
MODEL_NOSLIP = 5  # the noslip solver iterations models/lola.xml carries
K_TIMES_ONE_MINUS_D = 5880.0  # [1/s^2]: k (1 - d) measured constant at 327 kN/m standing
B_OVER_K = 5.6 / 588.0  # [s]: the model's damping over stiffness

PARAMS: list[Param] = [
    Param("contact.solimp_d", MODEL_D, 0.1, 0.9, "1", "d", "models/lola.xml", SECTION,
          "MuJoCo impedance of the pad contacts (stiffness recalibrated to keep 327 kN/m per foot standing); lower: "
          "a swing foot's contact nearly as stiff as the stance foot's; applies at the next Reset"),
    Param("contact.noslip_iterations", MODEL_NOSLIP, 0, 20, "1", "", "MuJoCo option noslip_iterations", SECTION,
          "iterations of MuJoCo's noslip solver, which removes the soft friction's creep (5: the model file's "
          "setting; 0: off, the soft friction creeps); applies at the next Reset", kind="int"),
    Param("contact.switch_max_tilt_deg", 0.0, 0.0, 30.0, "deg", "", "Fig. 12 text", SECTION,
          "a pad switch closes only for a pad meeting the ground within this angle (LOLA's switches miss a contact "
          "'because of the high inclination of the foot'); 0: off, every pad contact above the closing force "
          "(the model's); applies at the next Reset"),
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
    """Set MuJoCo's noslip solver iterations in `spec` (before compile); returns whether anything changed. The
    model file's own setting (MODEL_NOSLIP) touches nothing."""
    n = int(iterations)
    if n < 0:
        raise ValueError(f"noslip iterations must be >= 0, got {iterations}")
    if n == spec.option.noslip_iterations:
        return False
    spec.option.noslip_iterations = n
    return True
