"""`footlab trace --robot hume`: Hume's signals around a fall (or the end of a run), as a tick table, and why lines.

The LOLA trace (app/trace.py) reads pads, foot wrenches and force-control modifications, none of which Hume has: a
point foot, series-elastic joints under whole-body operational space control (Kim et al. 2016). What makes Hume fall
is different, so this table and its detectors are Hume's own:

- the SEA motors at their torque limit (`sea.torque_limit` times `sea.efficiency`, app/hume_sim.py): the torque
  the WBOSC asks for cannot be delivered;
- a foot in contact that slides (ground truth: its lowest point's horizontal speed while its contact sensor is
  closed): the
  internal-force and reaction-force plan assumed it stuck;
- in the window before the fall, the estimator's orientation error (R_est against the truth) and how far the
  PIP planner's predicted CoM state is from the actual one, as figures.

Columns, every `every` ticks: t; ph, the state machine's phase; st, the stance foot (R, L, or - for both);
cR, cL, the contact sensors (x closed); FzR, FzL, the ground-truth foot normal forces [N]; sat, the largest
|motor torque| over the six SEAs as a share of its limit [%]; tau_e, the largest |tau_des - tau_spring| [N m];
fint, fintd: the internal force, measured and desired [N] (wedges scenarios; nan otherwise); incx, incy, the torso's
roll and pitch (ground truth) [deg]; est, the estimator's orientation error [deg]; pipx, pipy: the PIP prediction's
CoM position minus the actual [cm]; vR, vL: the horizontal speed of each foot sphere's lowest point
(ground truth; a foot rolling on the ground has none) [cm/s].
"""
from __future__ import annotations

import math
from collections import deque
from dataclasses import dataclass, field

import mujoco
import numpy as np

from app.trace import Column, window_rows
from controllers.hume import FOOT_RADIUS
from controllers.hume_types import LEFT, RIGHT, SERVO_DT

WINDOW_S = 1.0  # [s], the why lines look this far back from the fall
SLIP_SPEED_MPS = 0.05  # a foot in contact moving faster than this slides
MIN_EPISODE_S = 0.02  # shorter saturation and slip episodes are not reported
JOINTS = ("r_abduction", "r_hip", "r_knee", "l_abduction", "l_hip", "l_knee")
# The table's columns (app.trace.format_table / write_csv print them); HumeTraceObserver builds the rows in order.
COLUMNS = [Column(name, fmt) for name, fmt in (
    ("t", "{:7.3f}"), ("ph", "{:>5s}"), ("st", "{:>2s}"), ("cR", "{:>2s}"), ("cL", "{:>2s}"), ("FzR", "{:5.0f}"),
    ("FzL", "{:5.0f}"), ("sat", "{:4.0f}"), ("tau_e", "{:6.1f}"), ("fint", "{:6.1f}"), ("fintd", "{:6.1f}"),
    ("incx", "{:6.2f}"), ("incy", "{:6.2f}"), ("est", "{:5.2f}"), ("pipx", "{:6.1f}"), ("pipy", "{:6.1f}"),
    ("vR", "{:6.1f}"), ("vL", "{:6.1f}"))]


@dataclass
class Episode:
    """A stretch of ticks over which a condition held: what, which joint or foot, start, length, peak value."""

    what: str
    who: str
    t_start: float
    duration_s: float = 0.0
    peak: float = 0.0


class _Episodes:
    """Open/close episodes per key from one boolean per tick."""

    def __init__(self, what: str):
        self.what, self.open, self.done = what, {}, []

    def update(self, key: str, on: bool, t: float, dt: float, value: float) -> None:
        ep = self.open.get(key)
        if on:
            if ep is None:
                ep = self.open[key] = Episode(self.what, key, t)
            ep.duration_s += dt
            ep.peak = max(ep.peak, value)
        elif ep is not None:
            del self.open[key]
            if ep.duration_s >= MIN_EPISODE_S - 1e-9:
                self.done.append(ep)

    def all(self) -> list[Episode]:
        return [*self.done, *(e for e in self.open.values() if e.duration_s >= MIN_EPISODE_S - 1e-9)]


_PHASE_SHORT = {"INIT": "init", "DUAL": "dual", "LIFT_TRANS": "liftT", "LIFT": "lift", "LAND": "land",
                "LAND_TRANS": "landT", "HOLD": "hold"}
_BOTH_FEET = ("INIT", "DUAL", "HOLD")  # phases on both feet: no single stance foot


class HumeTraceObserver:
    """Session observer: the table rows (every `every` ticks) and the episodes, from the controller's signals and
    the simulator's ground truth (never fed back)."""

    def __init__(self, session, every: int | None = 15):
        """every: table row spacing in ticks; None: no table (the why lines only, as `footlab run` keeps them)."""
        self.s, self.every = session, (None if every is None else max(1, int(every)))
        self.dt = SERVO_DT  # one call a servo tick
        self.rows: list[list] = []
        self.saturated = _Episodes("motor torque at its limit")
        self.slips = _Episodes("foot in contact sliding")
        # Timed events for the recording (.rrd events/<kind>, MCAP /events) and the workbench: each episode the
        # tick it closes (kind at_limit or foot_slip), the why lines the tick of the fall (kind why).
        self.events = session.events
        self._n_closed = {"at_limit": 0, "foot_slip": 0}
        self._fell = False
        # t, est err [deg], |pip x err|, |pip y err| [m] over the last WINDOW_S (causes() looks no further back)
        self.history: deque[tuple[float, float, float, float]] = deque(maxlen=int(WINDOW_S / self.dt) + 2)
        self._vel = np.zeros(6)

    def __call__(self, s) -> None:
        sig = s.controller.signals
        if not sig:
            return
        sim, d, v = s.sim, s.sim.data, s.params.values
        t = float(s.t)
        lim = v["sea.torque_limit"] * v["sea.efficiency"]
        sat = np.abs(sim.tau_motor) / lim
        for j, name in enumerate(JOINTS):
            self.saturated.update(name, bool(sat[j] >= 1.0 - 1e-9), t, self.dt, float(abs(sim.tau_motor[j])))
        speed = self._contact_point_speeds(sim)
        contact = np.asarray(sig["contact"], bool)
        for f, name in ((RIGHT, "right"), (LEFT, "left")):
            self.slips.update(name, bool(contact[f] and speed[f] > SLIP_SPEED_MPS), t, self.dt, float(speed[f]))
        for kind, eps in (("at_limit", self.saturated), ("foot_slip", self.slips)):
            for e in eps.done[self._n_closed[kind]:]:
                self.events.append((t, kind, self._episode_text(e)))
            self._n_closed[kind] = len(eps.done)
        R = sim.torso_rotation()
        c = (float(np.vdot(sig["R_est"], R)) - 1.0) / 2.0
        est = math.degrees(math.acos(min(max(c, -1.0), 1.0)))
        px, py = sig["pip_pred_x"], sig["pip_pred_y"]
        ax, ay = sig["pip_act_x"], sig["pip_act_y"]
        ex, ey = float(px[0] - ax[0]), float(py[0] - ay[0])
        self.history.append((t, est, abs(ex), abs(ey)))
        if s.status == "fell" and not self._fell:
            self._fell = True
            for line in self.causes(t):
                self.events.append((t, "why", line))
        if self.every is None or s.ticks % self.every:
            return
        fz = sim.contact_forces()
        r20, r21, r22 = R[2].tolist()
        incx, incy = math.atan2(r21, r22), math.atan2(-r20, math.hypot(r21, r22))
        tau_e = float(np.max(np.abs(np.asarray(sig["tau_cmd"]) - np.asarray(sig["tau_meas"]))))
        name = sig["phase_name"]
        stance = "-" if name in _BOTH_FEET else {RIGHT: "R", LEFT: "L"}.get(sig["stance"], "-")
        self.rows.append([t, _PHASE_SHORT.get(name, name[:5].lower()), stance, "x" if contact[RIGHT] else ".",
                          "x" if contact[LEFT] else ".", float(fz[RIGHT]), float(fz[LEFT]), 100.0 * float(sat.max()),
                          tau_e, float(sig["f_int_act"]), float(sig["f_int_ref"]), math.degrees(incx),
                          math.degrees(incy), est, 100.0 * ex, 100.0 * ey, 100.0 * float(speed[RIGHT]),
                          100.0 * float(speed[LEFT])])

    def _contact_point_speeds(self, sim) -> np.ndarray:
        """(2,) horizontal speed [m/s] of each foot sphere's lowest point (right, left): the sphere centre's
        velocity plus omega x (-r z). A foot rolling on the ground has none; one sliding has its slip speed."""
        m, d = sim.model, sim.data
        out = np.zeros(2)
        for f, site in enumerate(sim.foot_sites.tolist()):
            mujoco.mj_objectVelocity(m, d, mujoco.mjtObj.mjOBJ_SITE, site, self._vel, 0)  # [omega, v], world
            w, v = self._vel[:3], self._vel[3:]
            out[f] = math.hypot(v[0] + w[1] * -FOOT_RADIUS, v[1] - w[0] * -FOOT_RADIUS)  # (omega x (0, 0, -r))_xy
        return out

    def _episode_text(self, e: Episode) -> str:
        if e.what == self.saturated.what:
            v = self.s.params.values
            detail = f"at {v['sea.torque_limit'] * v['sea.efficiency']:.0f} N m = sea.torque_limit x sea.efficiency"
        else:
            detail = f"speed up to {100.0 * e.peak:.0f} cm/s"
        return f"{e.what}: {e.who} from t={e.t_start:.3f} s for {1000 * e.duration_s:.0f} ms ({detail})"

    def summary(self, t_end: float, fell: bool, last: int | None = None) -> list[str]:
        """The workbench status line's call (as `app.trace.FallDiagnosis.summary`): the why lines after a fall."""
        return self.causes(t_end) if fell else []

    def causes(self, t_end: float) -> list[str]:
        """The why lines (named as `app.trace.FallDiagnosis.causes`, so `app.reproduce.why_lines` serves both
        robots): the saturation and slip episodes that reach into the last WINDOW_S before `t_end` [s] (the longest
        of each kind), and the window's largest estimator and PIP-prediction errors."""
        lo = t_end - WINDOW_S
        lines = []
        for eps in (self.saturated.all(), self.slips.all()):
            recent = [e for e in eps if e.t_start + e.duration_s >= lo]
            if recent:
                e = max(recent, key=lambda e: e.duration_s)
                lines.append(self._episode_text(e)
                             + (f"; {len(recent) - 1} more in the last {WINDOW_S:.1f} s" if len(recent) > 1 else ""))
        h = np.array([x for x in self.history if x[0] >= lo]).reshape(-1, 4)
        if len(h):
            text = f"in the last {WINDOW_S:.1f} s: estimator orientation error up to {np.nanmax(h[:, 1]):.2f} deg; "
            pip = h[:, 2:][np.isfinite(h[:, 2:]).all(axis=1)]
            text += (f"the PIP prediction's CoM position off the actual by up to {100 * pip[:, 0].max():.1f} cm (x) / "
                     f"{100 * pip[:, 1].max():.1f} cm (y)" if len(pip) else "no PIP prediction (no step planned)")
            lines.append(text)
        return lines


@dataclass
class HumeTraceResult:
    result: dict
    rows: list[list]
    window: tuple[float, float]
    why: list[str] = field(default_factory=list)
    episodes: list[Episode] = field(default_factory=list)


def trace_hume(session, start: float | None = None, end: float | None = None,
               every_ms: float = 10.0) -> HumeTraceResult:
    """Run the Hume `session` to its end (or just past `end`); the rows in [start, end] (default: the last second
    before the fall, or of the run) and the why lines."""
    if every_ms <= 0:
        raise ValueError(f"--every-ms must be > 0, got {every_ms}")
    obs = HumeTraceObserver(session, max(1, round(every_ms * 1e-3 / SERVO_DT)))
    session.observers.append(obs)
    res = session.run(until=end)
    t_end, window, rows = window_rows(res, obs.rows, start, end)
    return HumeTraceResult(res, rows, window, obs.causes(t_end), [*obs.saturated.all(), *obs.slips.all()])

