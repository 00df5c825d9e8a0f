"""Hume layouts: the overview (internal forces, PIP phase portraits, planner, torques)."""
from __future__ import annotations

import rerun.blueprint as rrb

from layouts.common import blueprint, events, robot3d, series


def overview() -> rrb.Blueprint:
    main = rrb.Horizontal(rrb.Vertical(robot3d(), events(), row_shares=[3, 1]), rrb.Vertical(
        series("sagittal inclination [rad]", "torso/incl/sagittal"),
        series("internal force: reference vs actual [N]", "hume/f_int"),
        series("state machine phase", "hume/state_machine")), name="overview")
    trail = rrb.VisibleTimeRange("t", start=rrb.TimeRangeBoundary.cursor_relative(seconds=-1.0),
                                 end=rrb.TimeRangeBoundary.cursor_relative())
    portraits = [rrb.Spatial2DView(name=f"{a} (right) vs {a}-dot (up): predicted, actual",
                                   origin=f"/hume/portrait/{a}", time_ranges=trail) for a in ("x", "y")]
    phase = rrb.Vertical(rrb.Horizontal(*portraits), rrb.Horizontal(
        series("x, x-dot: predicted vs actual", "hume/phase/x"),
        series("y, y-dot: predicted vs actual", "hume/phase/y")), name="phase portraits")
    torques = rrb.Vertical(series("commanded torque [N m]", "hume/torque/commanded"),
                           series("measured torque [N m]", "hume/torque/measured"),
                           series("chosen footstep [m]", "hume/planner/footstep"), name="torques, planner")
    timing = rrb.Vertical(series("controller step [us]", "timing/controller_step"), name="timing")
    return blueprint(main, phase, torques, timing)


EXPERIMENTS: dict = {}
