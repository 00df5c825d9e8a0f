"""rerun blueprints, as Python: one overview per robot and one per paper experiment.

`blueprint_for(robot, scenario)` picks the scenario's experiment layout when there is one, else the robot's
overview. Entity paths are those of app.telemetry's signal tables (feet/<foot>/F_z, torso/incl/sagittal, ...).
"""
from __future__ import annotations

import rerun.blueprint as rrb

from layouts import hume, lola

OVERVIEWS = {"lola": lola.overview, "hume": hume.overview}
EXPERIMENTS = {"lola": lola.EXPERIMENTS, "hume": hume.EXPERIMENTS}


def layout_name(robot: str, scenario: str, layout: str | None = None) -> str:
    """Name of the layout a run uses: the scenario's own `layout` if it names one of the robot's experiment
    layouts, else the experiment whose name the scenario carries (uneven_2 -> uneven), else "overview"."""
    exps = EXPERIMENTS.get(robot, {})
    if layout in exps:
        return layout
    for name in exps:
        if scenario == name or scenario.startswith(name + "_"):
            return name
    return "overview"


def blueprint_for(robot: str, scenario: str, layout: str | None = None) -> rrb.Blueprint:
    name = layout_name(robot, scenario, layout)
    if name == "overview":
        return OVERVIEWS.get(robot, lola.overview)()
    return EXPERIMENTS[robot][name]()
