"""Measure the simulated ground contact: vertical stiffness per foot and c_z of the contact model U (13).

The paper gives a total nominal ground stiffness of 652,000 N/m (section "Implementation and validation" of the
CoM-acceleration method), i.e. ~326 kN/m per foot. Our MuJoCo contact is sized to that (models/lola.xml: pad
solref/solimp, joint armature). c_z is stiffness per contact area: c_z = k_foot / A_foot. We measure k_foot on
the standing robot: push the torso down with ±F (xfrc_applied), settle, and take ΔF_z / Δz of each foot's TCP.

The force control (8) does not move the TCP, though: it moves the joint targets (through the IK), and the
simulated leg servos (kp = 2e4 N m/rad) give way in series with the ground. The same push read at the torso,
whose height the joint targets fix, gives the stiffness the controller works against: 132 kN/m per foot,
c_z 1.64e7 N/m^3, against the contact's 327 kN/m (4.09e7). The default of hybrid.c_z is that series value:
with the contact's alone, U overstated the stiffness 2.5 times, so (8) tracked with a time constant of ~2.5 δ
(the leading foot's load lagged its plan by 55-70 ms in every double support of a flat walk, and a late
contact was searched for at 2.5 times less speed). LOLA's joints are far stiffer than its ground, so there the
two values are one.
"""
from __future__ import annotations

import numpy as np

from app.runner import LolaSession
from controllers.contact_model import PadLayout, full_contact


def measure_foot_stiffness(push_n: float = 200.0, settle_s: float = 1.5, average_s: float = 0.5,
                           sets: dict | None = None) -> dict:
    """Returns {"k_foot_n_per_m", "c_z", "area_m2", "settled_force_n"} for the standing robot; `sets`: parameter
    overrides of the run (e.g. {"contact.solimp_d": 0.1}, models/contact.py).

    The joints hold the initial standing pose (no controller). The torso is pushed down with +F and pulled
    with -F; k = ΔF_total / Σ_f Δz_f (robust to load moving between the feet), each reading averaged over
    `average_s` after `settle_s`.
    """
    sess = LolaSession("flat", "ref", dict(sets or {}))
    m, d = sess.sim.model, sess.sim.data
    torso = m.body("torso").id
    tcp = [m.site("l_tcp").id, m.site("r_tcp").id]
    readings = []
    for f in (+push_n, -push_n):
        d.xfrc_applied[torso, 2] = -f
        for _ in range(int(settle_s / sess.sim.dt)):
            sess.sim.step()
        acc_f, acc_z, acc_t, n = 0.0, 0.0, 0.0, int(average_s / sess.sim.dt)
        for _ in range(n):
            sess.sim.step()
            acc_f += sess.sim.pad_forces().sum()
            acc_z += sum(d.site_xpos[i][2] for i in tcp)
            acc_t += d.xpos[torso][2]
        readings.append((acc_f / n, acc_z / n, acc_t / n))
    d.xfrc_applied[torso, 2] = 0.0
    (f1, z1, t1), (f2, z2, t2) = readings
    k = (f1 - f2) / -(z1 - z2)
    k_cmd = 0.5 * (f1 - f2) / -(t1 - t2)  # two legs in parallel under the torso
    area = full_contact(PadLayout.default()).A
    return {"k_foot_n_per_m": float(k), "c_z": float(k / area), "k_commanded_n_per_m": float(k_cmd),
            "c_z_commanded": float(k_cmd / area), "area_m2": area, "settled_force_n": [float(f1), float(f2)]}


if __name__ == "__main__":
    import sys

    from app.cli import parse_sets

    # python -m app.calibration [KEY=VALUE ...], e.g. contact.solimp_d=0.1
    print(measure_foot_stiffness(sets=parse_sets(sys.argv[1:])))
