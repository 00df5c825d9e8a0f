"""Building blocks shared by the robot layouts."""
from __future__ import annotations

import rerun.blueprint as rrb

FEET = ("left", "right")


def series(name: str, *paths: str) -> rrb.TimeSeriesView:
    """A time-series plot of the given entities (each entity's series: e.g. desired and measured)."""
    return rrb.TimeSeriesView(name=name, origin="/", contents=[f"/{p}" for p in paths])


def per_foot(quantity: str, title: str) -> rrb.Horizontal:
    return rrb.Horizontal(*[series(f"{title} {f}", f"feet/{f}/{quantity}") for f in FEET])


def robot3d() -> rrb.Spatial3DView:
    """The robot and boards; the camera follows the torso, from the front left."""
    return rrb.Spatial3DView(name="robot", origin="/world", eye_controls=rrb.EyeControls3D(
        position=(2.0, 2.5, 1.6), look_target=(0.0, 0.0, 0.7), eye_up=(0.0, 0.0, 1.0),
        tracking_entity="/world/robot/torso"))


def foot2d(foot: str) -> rrb.Spatial2DView:
    return rrb.Spatial2DView(name=f"{foot} foot: CoP, boundaries, pads", origin=f"/feet/{foot}/sole")


def feet2d() -> rrb.Horizontal:
    return rrb.Horizontal(*[foot2d(f) for f in FEET])


def events() -> rrb.TextLogView:
    return rrb.TextLogView(name="events", origin="/events")


def blueprint(*tabs: rrb.Container | rrb.View, active: int = 0) -> rrb.Blueprint:
    return rrb.Blueprint(rrb.Tabs(*tabs, active_tab=active), rrb.TimePanel(timeline="t"), collapse_panels=False)
