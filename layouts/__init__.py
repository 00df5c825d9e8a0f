"""rerun blueprints, as Python: one overview per robot and one per paper experiment.

`blueprint_for(robot, scenario)` picks the scenario's experiment layout when there is one, else the robot's
overview. Entity paths are those of app.telemetry's signal tables (feet/<foot>/F_z, torso/incl/sagittal, ...).
"""
from __future__ import annotations

import rerun.blueprint as rrb

from layouts import hume, lola

OVERVIEWS = {"lola": lola.overview, "hume": hume.overview}
EXPERIMENTS = {"lola": lola.EXPERIMENTS, "hume": hume.EXPERIMENTS}


def layout_name(robot: str, scenario: str) -> str:
    """Name of the layout a run uses: the experiment's when it has one, else "overview"."""
    for name in EXPERIMENTS.get(robot, {}):
        if scenario == name or scenario.startswith(name + "_"):
            return name
    return "overview"


def blueprint_for(robot: str, scenario: str) -> rrb.Blueprint:
    name = layout_name(robot, scenario)
    if name == "overview":
        return OVERVIEWS.get(robot, lola.overview)()
    return EXPERIMENTS[robot][name]()
