"""The fall diagnosis as timed events: what `app.trace.FallDiagnosis` finds, written to `session.events` the tick
it is known, so that every recording (.rrd `events/<kind>`, MCAP `/events`) and the workbench carry it on the
time line.

`footlab trace` and `reproduce` read the diagnosis after the run. A researcher scrubbing a recording needs the
same findings at the moment they happened, next to the robot and the plots. Kinds and when each is written:

- `early_contact`: the tick the controller's detector fires (with the obstacle or own-motion ground truth);
- `late_contact`: the tick the late foot first carries `LATE_CONTACT_FORCE_N`, if that is more than
  `LATE_CONTACT_MIN_S` after its planned touchdown (the same rule, exclusions included, as
  `FallDiagnosis.late_contacts`; tests/test_diagnosis_events.py checks that both give the same list);
- `foot_on_edge`: the tick a tip episode of at least `TIP_MIN_S` ends;
- `at_limit`: the tick a foot modification leaves its kinematic limit (`hybrid.max_tilt`, `hybrid.max_dz`);
- `why`: on the tick of a fall, `FallDiagnosis.causes`, one event a line.

Every event is stamped with the sim time it was written at; its text gives the episode's own times. Stamping at the
episode's start would write the time line out of order (a tip episode is known only when it ends).

See also: `app.trace` (the diagnosis itself), `app.telemetry.writer` and `app.mcap_writer` (where events go).
"""
from __future__ import annotations

from app.trace import (LATE_CONTACT_FORCE_N, LATE_CONTACT_MIN_S, FallDiagnosis, late_contact_record, limit_lines,
                       summary_lines, tip_lines)

KINDS = ("early_contact", "late_contact", "foot_on_edge", "at_limit", "why")


class DiagnosisEvents:
    """Session observer after `diag` in `session.observers`: turns its new findings into `session.events`.

    Attributes:
        diag: the run's FallDiagnosis (it must see each tick before this observer does).
        late: the late contacts written so far, as `FallDiagnosis.late_contacts` writes them.
    """

    def __init__(self, session, diag: FallDiagnosis):
        self.diag = diag
        self.events = session.events
        self.late: list[dict] = []
        self._n_early = self._n_tips = self._n_touchdowns = 0
        self._n_limits_closed = 0
        self._waiting: list[dict] = []  # planned touchdowns whose foot has not carried its load yet
        self._fell = False

    def __call__(self, s) -> None:
        d = self.diag
        if not d.fz_hist:
            return
        t = d.fz_hist[-1][0]
        self._early(t)
        self._touchdowns()
        self._loads(t)
        self._tips(t)
        self._limits(t)
        if s.status == "fell" and not self._fell:
            self._fell = True
            t_fall = getattr(s.controller, "fall_time", None)
            for line in d.causes(float(t if t_fall is None else t_fall)):
                self.events.append((t, "why", line))

    def _early(self, t: float) -> None:
        early = self.diag.early
        for e in early[self._n_early:]:
            self.events.append((t, "early_contact", summary_lines([], [e], {})[0]))
        self._n_early = len(early)

    def _touchdowns(self) -> None:
        """A planned touchdown reached: wait for its foot's load, unless the early-contact method already holds
        it (`FallDiagnosis.held_by_early_contact`, the rule of `FallDiagnosis.late_contacts`)."""
        d = self.diag
        for td in d.touchdowns[self._n_touchdowns:]:
            f, t_td = int(td["f"]), float(td["t"])
            name = "left" if f == 0 else "right"
            lifts = [lo["t"] for lo in d.all_liftoffs() if lo["f"] == f and lo["t"] < t_td]
            t_lo = max(lifts) if lifts else 0.0
            row = next(r for r in reversed(d.fz_hist) if r[0] <= t_td + 1e-12)
            if not d.held_by_early_contact(f, t_lo, t_td, bool(row[4 + f]), td):
                self._waiting.append({"f": f, "foot": name, "t_planned": t_td, "gt": td})
        self._n_touchdowns = len(d.touchdowns)

    def _loads(self, t: float) -> None:
        if not self._waiting:
            return
        row = self.diag.fz_hist[-1]
        still = []
        for w in self._waiting:
            if row[1 + w["f"]] <= LATE_CONTACT_FORCE_N:
                still.append(w)
                continue
            delay = t - w["t_planned"]
            if delay > LATE_CONTACT_MIN_S:
                c = late_contact_record(w["foot"], w["t_planned"], delay, True, w["gt"])
                self.late.append(c)
                self.events.append((t, "late_contact", summary_lines([c], [], {})[0]))
        self._waiting = still

    def _tips(self, t: float) -> None:
        tips = self.diag.tips  # closed episodes only, each at least TIP_MIN_S
        for e in tips[self._n_tips:]:
            self.events.append((t, "foot_on_edge", tip_lines([e])[0]))
        self._n_tips = len(tips)

    def _limits(self, t: float) -> None:
        """Limit episodes are listed when they open; write each once it has closed, in opening order."""
        d = self.diag
        if self._n_limits_closed == len(d.limits):  # nothing waiting (every tick but a few)
            return
        open_ = [id(e) for e in d.open_limits()]
        while self._n_limits_closed < len(d.limits) and id(d.limits[self._n_limits_closed]) not in open_:
            self.events.append((t, "at_limit", limit_lines([d.limits[self._n_limits_closed]])[0]))
            self._n_limits_closed += 1


def attach(session) -> FallDiagnosis:
    """Give a LOLA session its FallDiagnosis (`session.diagnosis`) and this event feed, in that order, at the end of
    `session.observers`; returns the diagnosis."""
    diag = FallDiagnosis(session)
    session.diagnosis = diag
    session.event_kinds = KINDS  # the telemetry writer then leaves out its own rising-edge early_contact events
    session.observers.append(diag)
    session.observers.append(DiagnosisEvents(session, diag))
    return diag


def attach_diagnosis(session):
    """The fall diagnosis of either robot, as `session.diagnosis` at the end of `session.observers`: LOLA's
    FallDiagnosis with this event feed (`attach`), Hume's `app.trace_hume.HumeTraceObserver` without its table
    (it writes its own events). Both answer `causes(t_fall)` (the why lines, `app.reproduce.why_lines`) and
    `summary(t, fell, last)` (the workbench status line). None for another robot."""
    robot = getattr(session, "robot", "")
    if robot == "lola":
        return attach(session)
    if robot == "hume":
        from app.trace_hume import HumeTraceObserver

        session.diagnosis = HumeTraceObserver(session, every=None)
        session.observers.append(session.diagnosis)
        return session.diagnosis
    return None
