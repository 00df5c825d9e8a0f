"""Hume scenarios (Kim et al. 2016, Sec. V-A and VI): imported by app/scenarios.py, registered for robot "hume".

| scenario | paper | variants |
|---|---|---|
| balance  | Fig. 6: unsupported dynamic balancing, continuous stepping in place (18 steps on the robot) | new |
| platform | Fig. 5: walking over a 7 cm platform after a moving goal (a simulation in the paper) | new |
| wedges45 | Fig. 8: planarized, between two 45° wedges, 100 N internal force, CoM ellipse, then pushes | ref, new |
| wedges20 | Fig. 9: 20° wedges, internal force feed-forward only (ref) vs with feedback (new) | ref, new |

Variants `ref` and `new` differ only in `internal.feedback`. Terrain: the platform is a Board (models/terrain.py);
the wedges are built by app/hume_sim.py::add_wedges from the `wedge.*` values.
"""
from __future__ import annotations

import math

from app.scenarios import Scenario, register
from controllers.params import Param
from models.terrain import Board, Terrain

FEEDBACK = {"ref": {"internal.feedback": 0.0}, "new": {"internal.feedback": 1.0}}
NO_VARIANTS = {"new": {}}
SEC = "Scenario"
MASS = 20.0  # [kg], models/hume.xml
G = 9.81


def _wedge_params(angle_deg: float, f_ref: float) -> tuple[Param, ...]:
    return (
        Param("wedge.angle_deg", angle_deg, 5.0, 60.0, "deg", "", "Sec. VI-B", SEC, "wedge face inclination"),
        Param("wedge.half_span", 0.22, 0.1, 0.4, "m", "", "Fig. 8a", SEC, "half the fore-aft distance between the feet"),
        Param("wedge.foot_y", 0.0, 0.0, 0.15, "m", "", "Fig. 8a", SEC, "lateral offset of each foot from the plane"),
        Param("wedge.contact_z", 0.12, 0.0, 0.3, "m", "", "Fig. 8a", SEC, "height of the foot contacts on the faces"),
        Param("wedge.friction", 0.6, 0.1, 2.0, "1", "μ", "Sec. VI-B", SEC, "foot-wedge friction coefficient"),
        Param("push.start", 1e9, 0.0, 1e9, "s", "", "Fig. 8c", SEC, "first push (then +2.5 s, +5 s); 1e9 = none"),
        Param("push.force", 20.0, 0.0, 300.0, "N", "", "Fig. 8c", SEC,
              "horizontal push magnitude (backward, then forward); at torso height it shifts about 45 N of load "
              "between the feet"),
        Param("push.down_force", 40.0, 0.0, 300.0, "N", "", "Fig. 8c", SEC, "downward push magnitude"),
        Param("push.duration", 0.4, 0.05, 2.0, "s", "", "Fig. 8c", SEC, "duration of each push"),
        Param("metrics.settle", 2.0, 0.0, 20.0, "s", "", "Fig. 8-9", SEC, "start of the hold phase used by the metrics"),
    )


def platform_terrain(values: dict, _pattern=None) -> Terrain:
    t = Terrain()
    t.add(Board(values["platform.x"] + values["platform.length"] / 2, 0.0, values["platform.length"], 2.0,
                values["platform.height"], name="platform"))
    return t


def _normal_force_ref(angle_deg: float) -> float:
    """Sec. VI-B's sizing: each foot's reaction normal to its face when the weight is shared equally."""
    return MASS * G / 2 * math.tan(math.radians(angle_deg))


register(Scenario(
    "balance", "hume", "unsupported dynamic balancing: continuous stepping in place on flat ground",
    "Fig. 6, Sec. VI-A", params=(
        Param("metrics.settle", 0.0, 0.0, 20.0, "s", "", "", SEC, "start of the phase used by the metrics"),),
    overrides={}, variants=NO_VARIANTS, duration=60.0))

register(Scenario(
    "platform", "hume", "walk after a moving goal over a 7 cm platform, CoM height surface conforming to it",
    "Fig. 5, Sec. V-A", params=(
        Param("platform.x", 0.6, 0.2, 3.0, "m", "", "Fig. 5", SEC, "near edge of the platform, from the start"),
        Param("platform.length", 1.0, 0.3, 3.0, "m", "", "Fig. 5", SEC, "platform length along x"),
        Param("platform.height", 0.07, 0.01, 0.15, "m", "", "Fig. 5", SEC, "platform height (7 cm in the paper)"),
        Param("platform.ramp", 0.5, 0.05, 1.0, "m", "", "Fig. 5", SEC,
              "length of each sinusoidal CoM-height segment, centred on the platform edge"),
        Param("metrics.settle", 0.0, 0.0, 20.0, "s", "", "", SEC, "start of the phase used by the metrics"),
    ), overrides={"goal.speed": 0.12, "goal.x_end": 2.2}, variants=NO_VARIANTS, terrain=platform_terrain,
    duration=25.0))

register(Scenario(
    "wedges45", "hume", "planarized, between two 45° wedges: 100 N internal force, CoM ellipse, then pushes",
    "Fig. 8, Sec. VI-B", params=_wedge_params(45.0, 100.0),
    overrides={"controller.hold": 1.0, "internal.f_ref": 100.0, "hold.track_end": 13.0, "push.start": 14.0},
    variants=FEEDBACK, duration=20.0))

register(Scenario(
    "wedges20", "hume", "planarized, 20° wedges, CoM ellipse: internal force feed-forward only (ref) vs feedback (new)",
    "Fig. 9, Sec. VI-B", params=_wedge_params(20.0, _normal_force_ref(20.0)),
    overrides={"controller.hold": 1.0, "internal.f_ref": round(_normal_force_ref(20.0), 1)},
    variants=FEEDBACK, duration=12.0))
