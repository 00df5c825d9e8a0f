"""The time-scripted stepping state machine of Sec. VI-A / Fig. 6a, with Table II's timings as registry defaults.

One step: dual support (both feet, dual-contact WBOSC) -> lift transition (single-contact WBOSC with the
transition force of (1) ramped down, Sec. III-D) -> lifting (the swing foot rises to a set height, x and y held;
the planner runs at `planner.trigger` = 70 % of it) -> landing (cubic to the planned footstep, ends when the
contact switch closes, Sec. V) -> land transition (transition force ramped up) -> dual support with the roles of
the feet swapped. A supported start (`INIT`, dual support) precedes the first step, as in the experiment where
Hume "is briefly supported while it rises to the desired height".
"""
from __future__ import annotations

from dataclasses import dataclass
from enum import IntEnum

from controllers.hume_types import LEFT, RIGHT
from controllers.params import Param

SECTION = "State machine (Fig. 6a, Table II)"

PARAMS: list[Param] = [
    Param("sm.transition", 0.024, 0.002, 0.2, "s", "", "Fig. 6a", SECTION, "contact transition time (Table II)"),
    Param("sm.lift", 0.145, 0.05, 0.5, "s", "", "Fig. 6a", SECTION, "lifting phase (Table II)"),
    Param("sm.land", 0.15, 0.05, 0.5, "s", "", "Fig. 6a", SECTION, "landing phase, nominal (Table II)"),
    Param("sm.dual", 0.016, 0.0, 0.5, "s", "", "Fig. 6a", SECTION, "dual support (Table II)"),
    Param("sm.init", 0.8, 0.0, 5.0, "s", "", "Sec. VI-A", SECTION, "supported dual support before the first step"),
    Param("sm.min_land_fraction", 0.4, 0.0, 1.0, "1", "", "Sec. V", SECTION,
          "landing ends at contact only after this fraction of the nominal landing time"),
    Param("sm.max_land_overrun", 0.3, 0.0, 2.0, "s", "", "Sec. V", SECTION,
          "time past the (extended) landing end without contact before the step is declared failed"),
    Param("balance.init_shift", 0.3, 0.0, 0.9, "1", "", "Sec. VI-A", SECTION,
          "start pose: lateral CoM offset towards the first stance foot, fraction of the half stance width"),
    Param("sm.first_stance", 0, 0, 1, "1", "", "Sec. VI-A", SECTION, "first stance foot (0 right, 1 left)", kind="int"),
]


class Phase(IntEnum):
    INIT = 0
    DUAL = 1
    LIFT_TRANS = 2
    LIFT = 3
    LAND = 4
    LAND_TRANS = 5
    HOLD = 6  # dual support without stepping (wedges, Sec. VI-B)


# The registry parameter holding each fixed-length phase's duration (LAND and HOLD: see `duration`).
_DURATION_PARAM = {Phase.INIT: "sm.init", Phase.DUAL: "sm.dual", Phase.LIFT_TRANS: "sm.transition",
                   Phase.LIFT: "sm.lift", Phase.LAND_TRANS: "sm.transition"}


@dataclass
class StepStateMachine:
    """Phase, stance foot and phase timing. Call `update(t, swing_contact)` once per tick."""

    values: dict[str, float]
    phase: Phase = Phase.INIT
    t_start: float = 0.0  # start of the current phase [s]
    stance: int = RIGHT
    steps: int = 0  # completed touchdowns
    land_duration: float = 0.0  # nominal + extension [s]
    planned: bool = False  # planner has run in this swing
    failed: bool = False
    events: list | None = None

    def __post_init__(self) -> None:
        self.stance = int(self.values["sm.first_stance"])
        self.events = []

    @property
    def swing(self) -> int:
        return LEFT if self.stance == RIGHT else RIGHT

    @property
    def single(self) -> bool:
        return self.phase in (Phase.LIFT_TRANS, Phase.LIFT, Phase.LAND, Phase.LAND_TRANS)

    def elapsed(self, t: float) -> float:
        return t - self.t_start

    def duration(self, phase: Phase) -> float:
        if phase == Phase.LAND:
            return self.land_duration or self.values["sm.land"]
        if phase == Phase.HOLD:
            return float("inf")
        return self.values[_DURATION_PARAM[phase]]  # a lookup, not a dict of every phase built per call

    def progress(self, t: float) -> float:
        d = self.duration(self.phase)
        return min(1.0, self.elapsed(t) / d) if d > 0 else 1.0

    def _enter(self, phase: Phase, t: float) -> None:
        self.events.append((t, phase.name, self.stance))
        self.phase, self.t_start = phase, t
        if phase == Phase.LAND:
            self.land_duration = self.land_duration or self.values["sm.land"]
        if phase == Phase.LIFT_TRANS:
            self.planned = False
            self.land_duration = 0.0

    def hold(self, t: float) -> None:
        self._enter(Phase.HOLD, t)

    def extend_landing(self, extension: float) -> None:
        """Swing-time extension of Sec. V-B: lengthen the coming landing phase."""
        self.land_duration = self.values["sm.land"] + max(0.0, extension)

    def update(self, t: float, swing_contact: bool) -> Phase | None:
        """Advance the phase; returns the new phase when it changed."""
        p, e = self.values, self.elapsed(t)
        ph = self.phase
        if ph == Phase.HOLD:
            return None
        if ph in (Phase.INIT, Phase.DUAL) and e >= self.duration(ph) - 1e-9:
            self._enter(Phase.LIFT_TRANS, t)
        elif ph == Phase.LIFT_TRANS and e >= p["sm.transition"] - 1e-9:
            self._enter(Phase.LIFT, t)
        elif ph == Phase.LIFT and e >= p["sm.lift"] - 1e-9:
            self._enter(Phase.LAND, t)
        elif ph == Phase.LAND:
            if swing_contact and e >= p["sm.min_land_fraction"] * self.land_duration:
                self.steps += 1
                self._enter(Phase.LAND_TRANS, t)
            else:
                if e > self.land_duration + p["sm.max_land_overrun"]:
                    self.failed = True
                return None
        elif ph == Phase.LAND_TRANS and e >= p["sm.transition"] - 1e-9:
            self.stance = self.swing  # the landed foot becomes the stance foot of the next step
            self._enter(Phase.DUAL, t)
        else:
            return None
        return self.phase
