"""Early contacts: detection, feed-forward (11)-(12) and contact transition (Sygulla & Rixen 2020).

One `EarlyContact` per foot f in {l, r}, stepped once per control tick (dt = 0.001 s):

1. Detection: inside the early-contact window, an early contact is detected once any pad switch of the foot
   is closed AND the measured vertical force F_z > F_ec,th. The window "starts once the swing foot is in the
   air and ends with the planned beginning of the double-support phase": it is open while its planned part
   holds (`in_window`: past 10 % of the planned swing, the foot planned 1 cm up, DS not begun) and the foot has
   been sensed in the air at some tick since its planned lift-off (`in_swing`): no pad switch closed and
   F_z < F_air (`airborne`, latched until the next planned swing). The activation factor a_ec is set to 1 and
   faded out linearly over Δt_a once the planned double support begins.
2. Feed-forward (12): Δẇ_ec = lpf(T, -a_ec S_i ẇ_id), in the selected directions [γ̇x, γ̇y, ż].
3. Contact transition: right after t_ec, b_f and the relative load ρ_f (towards ρ_ec = F_z,ec / F_z,total)
   are faded in linearly over Δt_b.

Notes on the PDF text (checked against the stated purpose):
- The window's start (2026-12-15). It had opened by the plan's clock alone, 10 % into the planned swing (64 ms
  at T_step = 0.8 s): a foot still on the ground then (a late lift-off; a trailing foot is held in force control
  while loaded, `hybrid.release_load`) with a closed pad and F_z > F_ec,th was an early contact the tick the
  window opened (uneven seed 5/new at 9.065 s, the right foot not yet lifted off a sole edge: tilted 18.7°
  against the ground, F_z 148 N at 9.059 s and 103 N at 9.069 s, unloading). Now the foot must also have been
  sensed in the air since its planned lift-off. Tried, not kept:
  - the sensors alone (no clock): lift-off transients opened the window. A foot's switches stay open under up to
    four times their ~30 N each (step_off 2 cm/new: a trailing foot at 36-74 N with every switch open, then
    pressed to 101 N, an early contact 7 ms into its swing, and the run fell), and F_z dips under 30 N as a
    tilted foot rolls off a tile edge (uneven seed 7/new: 24 N at 7.405 s, 101 N at 7.430 s with the toe still on
    the tile; a_ec = 1 then holds the planned swing velocity off for the rest of the swing: it fell 3 s sooner).
  - sensing only from the 10 % mark on: a foot in the air at 7.439-7.449 s (uneven seed 5/new) whose pad then
    scuffed up a tile's side (closed from 7.459 s, F_z -144 to -362 N, friction pulling it down) was never
    sensed in the air, and its tile contact at 7.527 s, which the clock had detected, was missed.
  `footlab reproduce` (51 runs): every row as with the clock alone; one run moves, uneven seed 5/new, which falls
  either way (9.388 -> 9.476 s), its false early contact at 9.065 s gone (`footlab trace` now names that contact
  as one outside the window).
- (12) reads "S_i^I lpf(...)"; the selection matrix is binary and maps back to the task space, so it is
  the transpose S_i^T. This module works in the selected coordinates, i.e. returns lpf(T, -a_ec S_i ẇ_id).
- "99 % build-up in 5T" does not hold for the paper's own filter F(s) = 1/(T^2 s^2 + 2 T s + 1): its step
  response 1 - (1 + t/T) e^(-t/T) is 96.0 % at 5T and reaches 99 % at 6.64T (about 20 ms for T = 3 ms).
  99 % in 5T is the first-order figure (1 - e^-5). tests/test_early_contact.py checks the true values.

- The load modification must survive the distribution: its double-support shift recomputes the loads from the
  desired CoP alone (controllers.balance), which erased ρ_ec the tick the planned double support began (F_z,d of
  the early-contact foot 29 N -> 0 in one tick, early_contact/new at 8.040 s, found in review). `rho_floor` is the
  modified load while it is in force; the controller passes it to the distribution as that foot's lowest load
  and reports the result back (`distributed`), which hands the floor back once the shift carries the foot
  above it (it had been handed back with ρ_f, by the plan's ρ: a second drop, 30 N -> 0 at 8.071 s).

See also: controllers.lowpass.LowPass2 (lpf), controllers.com_acceleration (the other feed into (5)).
"""
from __future__ import annotations

import math
from typing import Mapping, NamedTuple, Sequence

import numpy as np

from controllers.lowpass import LowPass2
from controllers.params import Param

SECTION = "Early contacts"

PARAMS: list[Param] = [
    Param("early_contact.enabled", 1.0, 0.0, 1.0, "1", "", "(11)", SECTION,
          "Early-contact method on; off = reference (outputs equal the planned inputs)", kind="bool"),
    Param("early_contact.F_th", 100.0, 50.0, 200.0, "N", "F_ec,th", "Early-contact detection", SECTION,
          "Vertical force above which a closed pad switch counts as an early contact"),
    Param("early_contact.dt_a", 0.1, 0.05, 0.2, "s", "Δt_a", "(12)", SECTION,
          "Linear fade-out time of a_ec after the planned double support begins"),
    Param("early_contact.T_ff", 0.003, 0.002, 0.01, "s", "T", "(12)", SECTION,
          "Time constant of the feed-forward jerk filter lpf"),
    Param("early_contact.dt_b", 0.05, 0.02, 0.1, "s", "Δt_b", "Fig. 5", SECTION,
          "Linear fade-in time of b_f and of the modified load after t_ec"),
    Param("early_contact.F_air", 30.0, 5.0, 100.0, "N", "", "Early-contact detection", SECTION,
          "The swing foot counts as in the air (its window open from 10 % of the swing on) once, at some tick "
          "since its planned lift-off, no pad switch is closed and its F_z is below this; our choice: the paper's "
          "switch activation force (≈ 30 N, section Contact geometry estimation), as switches alone stay open "
          "under a foot still carrying up to four times that"),
    Param("early_contact.F_z_ec", 30.0, 15.0, 60.0, "N", "F_z,ec", "Fig. 5", SECTION,
          "Low normal force kept on the early-contact foot (instead of a zero-force reference)"),
]

_EPS = 1e-9  # [s] / [1] snap tolerance so ramps end exactly on their last tick despite float time


def resolve_params(params: Mapping[str, float] | None, decls: Sequence[Param]) -> dict[str, float]:
    """Values for `decls` from `params` (missing keys: defaults), range-checked (raises InvalidParam)."""
    params = {} if params is None else params
    return {p.name: p.coerce(params[p.name]) if p.name in params else p.default for p in decls}


def linear_ramp(elapsed: float, duration: float) -> float:
    """Linear fade-in clip(elapsed / duration, 0, 1); 1 exactly once elapsed >= duration - 1e-9 s."""
    if elapsed >= duration - _EPS:
        return 1.0
    r = elapsed / duration
    return r if r > 0.0 else 0.0  # max(0.0, r) without the builtin call


class EarlyContactOutput(NamedTuple):
    """Result of one tick.

    Attributes:
        b_f: blending factor position (0) / force (1) control of this foot for (5), in [0, 1].
        rho_f: relative load of this foot, in [0, 1]; the other foot gets 1 − rho_f (the loads sum to 1,
            Fig. 5 text; the controller sets it).
        dw_ec: feed-forward Δẇ_ec of (12) in [γ̇x, γ̇y, ż] = [1/s, 1/s, m/s] (torso frame), shape (3,).
    """

    b_f: float
    rho_f: float
    dw_ec: np.ndarray


class EarlyContact:
    """Early-contact state machine of one foot.

    Attributes:
        a_ec: activation factor a_ec in [0, 1].
        detected: an early contact was detected in the current swing.
        airborne: at some tick of the current planned swing no pad switch of the foot was closed and F_z was
            below F_air: the window is open from then on while its planned part (`in_window`) holds.
        t_ec: time of the early-contact event in [s] (nan if none this swing).
        t_ds: time the planned double support was first seen after t_ec in [s] (nan if not yet).
        b_f: blending factor output, [1].
        rho_f: relative load output, [1].
        rho_ec: current target load F_z,ec / F_z,total, [1].
        dw_ec_raw: unfiltered feed-forward -a_ec S_i ẇ_id, shape (3,).
        dw_ec: filtered feed-forward Δẇ_ec (12), shape (3,).
    """

    a_ec: float
    detected: bool
    airborne: bool
    t_ec: float
    t_ds: float
    b_f: float
    rho_f: float
    rho_ec: float
    dw_ec_raw: np.ndarray
    dw_ec: np.ndarray

    def __init__(self, params: Mapping[str, float] | None = None, dt: float = 0.001):
        """Args:
            params: name -> value for the keys of `PARAMS` (missing keys: defaults); a ParamSet works.
            dt: control sample time in [s].
        """
        self.dt = float(dt)
        self._p = resolve_params(params, PARAMS)
        self._enabled = self._p["early_contact.enabled"] >= 0.5  # derived once per parameter update
        self._off_at_rest = False  # switched off, and the filter and the detection already reset for it
        self._lpf = LowPass2(self._p["early_contact.T_ff"], self.dt, shape=(3,))
        self._prev_swing = False  # the planned swing (`in_swing` of step) at the last tick
        self._in_window = False  # the window's planned part (`in_window` of step) at the last tick
        self._idle = True
        self._new_swing()
        self.b_f = 0.0
        self.rho_f = 0.0

    def update_params(self, params: Mapping[str, float]) -> None:
        """Re-read the parameters; they apply from the next `step`. A new T keeps the filter output."""
        new = resolve_params(params, PARAMS)
        if new["early_contact.T_ff"] != self._p["early_contact.T_ff"]:
            self._lpf = LowPass2(new["early_contact.T_ff"], self.dt, shape=(3,), initial=self._lpf.y)
        self._p = new
        self._enabled = new["early_contact.enabled"] >= 0.5
        self._off_at_rest = False  # a new filter (new T) or a new switch: reset again once if off

    @property
    def enabled(self) -> bool:
        return self._enabled

    def new_swing(self) -> None:
        """The foot's planned swing begins (its planned lift-off): forget the last early contact. Called by the
        controller on the lift-off tick; the window's rising edge (`step`) forgets it too. Without the call,
        `detected` stayed set for the first 65 ms of the next swing (until the window opened), so the other
        modules saw an early contact that belonged to the previous step (found in review)."""
        self._new_swing()

    def _new_swing(self) -> None:
        """Forget the last early contact: one early contact per swing."""
        self.a_ec = 0.0
        self.detected = False
        self.airborne = False
        self.t_ec = float("nan")
        self.t_ds = float("nan")
        self.rho_ec = 0.0
        self._rho_mod = 0.0  # s ρ_ec of the last tick
        self._released_b = False
        self._released_rho = False
        self._released_floor = False
        self.dw_ec_raw = np.zeros(3)
        self.dw_ec = np.asarray(self._lpf.y, dtype=float).copy()

    def step(self, t: float, in_window: bool, ds_started: bool, pads_closed: Sequence[bool], F_z: float,
             w_dot_id_sel: np.ndarray, b_planned: float, rho_planned: float, F_z_total: float,
             in_swing: bool | None = None) -> EarlyContactOutput:
        """Advance one tick.

        Args:
            t: time in [s].
            in_window: the plan's part of the early-contact window: the foot is in its planned swing (the
                controller passes: past 10 % of it) and the planned double support has not begun. The window
                itself is open while this holds and the foot has been sensed in the air (`airborne`).
            ds_started: the planned double-support phase that ends this swing has begun (level signal;
                only its first True after t_ec matters).
            pads_closed: the pad contact switches of this foot (any closed = pad contact).
            F_z: measured vertical force of this foot in [N], torso frame, > 0 pushing the foot up.
            w_dot_id_sel: planned ideal velocity S_i ẇ_id = [γ̇x, γ̇y, ż] of this foot, shape (3,).
            b_planned: planned blending factor b_f, [1].
            rho_planned: planned relative load ρ_f of this foot, [1].
            F_z_total: total desired normal force of both feet in [N] (> 0).
            in_swing: the foot is in its planned swing (from its planned lift-off to the planned double
                support; default: `in_window`). Its rising edge resets the detection; from it on, a tick with no
                pad closed and F_z < F_air sets `airborne`.

        Returns:
            b_f, rho_f and Δẇ_ec (see `EarlyContactOutput`).
        """
        swing = bool(in_window) if in_swing is None else bool(in_swing)
        rising = swing and not self._prev_swing
        self._prev_swing, self._in_window = swing, bool(in_window)
        w_id = w_dot_id_sel if isinstance(w_dot_id_sel, np.ndarray) and w_dot_id_sel.shape == (3,) and \
            w_dot_id_sel.dtype == float else np.asarray(w_dot_id_sel, dtype=float).reshape(3)
        if not self._enabled:  # reference behaviour
            if not self._off_at_rest:  # once: later ticks change nothing (the filter's reset cost 16 us a tick)
                self._lpf.reset(0.0)
                self._new_swing()
                self._off_at_rest = True
            if rising:
                self.airborne = False
            self._sense_air(swing, pads_closed, F_z)  # the window is reported with the method off too
            self.b_f, self.rho_f = float(b_planned), float(rho_planned)
            return EarlyContactOutput(self.b_f, self.rho_f, self.dw_ec.copy())
        self._off_at_rest = False
        if rising:
            self._new_swing()
        self._sense_air(swing, pads_closed, F_z)
        self._detect(t, in_window and self.airborne, pads_closed, F_z)
        if not self.detected and self._idle:
            # Fast path, behaviour-preserving: nothing detected (a_ec = 0) and the filter at rest at 0, so
            # the feed-forward stays 0 and the planned values pass through.
            self.b_f, self.rho_f = float(b_planned), float(rho_planned)
            return EarlyContactOutput(self.b_f, self.rho_f, self.dw_ec)
        self._activation(t, ds_started)
        # (12): unfiltered -a_ec S_i ẇ_id, filtered with lpf(T, .) every tick (decays to 0 when a_ec = 0).
        self.dw_ec_raw = -self.a_ec * w_id
        self.dw_ec = self._lpf(self.dw_ec_raw)  # a new float array every call (LowPass2)
        if not self.detected and float(np.abs(self.dw_ec).max()) < 1e-12:
            self._lpf.reset(0.0)  # decayed: put the filter exactly at rest
            self.dw_ec = np.zeros(3)
            self._idle = True
        else:
            self._idle = False
        self._transition(t, float(b_planned), float(rho_planned), float(F_z_total))
        return EarlyContactOutput(self.b_f, self.rho_f, self.dw_ec.copy())

    def _sense_air(self, swing: bool, pads_closed: Sequence[bool], F_z: float) -> None:
        """Latch `airborne` at the first tick of the planned swing with no pad closed and F_z < F_air: "once the
        swing foot is in the air"."""
        if swing and not self.airborne and F_z < self._p["early_contact.F_air"] and \
                not any(bool(c) for c in pads_closed):
            self.airborne = True

    def _detect(self, t: float, in_window: bool, pads_closed: Sequence[bool], F_z: float) -> None:
        if self.detected or not in_window:
            return
        # Force test first (a float compare; both tests are side-effect free, so the order does not matter).
        if F_z > self._p["early_contact.F_th"] and any(bool(c) for c in pads_closed):
            self.detected = True
            self.t_ec = float(t)
            self.a_ec = 1.0

    def _activation(self, t: float, ds_started: bool) -> None:
        """a_ec = 1 from t_ec; linear fade-out to 0 over Δt_a from the planned double-support start."""
        if not self.detected:
            return
        if ds_started and math.isnan(self.t_ds):
            self.t_ds = float(t)
        if not math.isnan(self.t_ds):
            self.a_ec = 1.0 - linear_ramp(t - self.t_ds, self._p["early_contact.dt_a"])

    def _transition(self, t: float, b_planned: float, rho_planned: float, F_z_total: float) -> None:
        """Fade in b_f -> 1 and ρ_f -> ρ_ec over Δt_b after t_ec; hand over to the plan without a jump.

        Combination: out = max(planned, modified) until the planned double support has begun AND the
        planned value has reached the modified one; from then on (latched) out = planned. Plain max would
        keep b_f = 1 and ρ_f = ρ_ec (30 N) on this foot until its next swing starts, i.e. also while the
        plan unloads it before lift-off, and then jump; the latch hands over at a tick where both agree.
        """
        self.b_f, self.rho_f = b_planned, rho_planned
        if not self.detected:
            return
        s = linear_ramp(t - self.t_ec, self._p["early_contact.dt_b"])
        F_ec = self._p["early_contact.F_z_ec"]
        share = F_ec / F_z_total if F_z_total > 0.0 else 0.0
        self.rho_ec = share if share < 1.0 else 1.0  # min(1.0, share)
        b_mod, rho_mod = s, s * self.rho_ec
        self._rho_mod = rho_mod
        handover = not math.isnan(self.t_ds)
        self._released_b = self._released_b or (handover and b_planned >= b_mod)
        self._released_rho = self._released_rho or (handover and rho_planned >= rho_mod)
        if not self._released_b:
            self.b_f = b_mod if b_mod > b_planned else b_planned  # max(b_planned, b_mod), no builtin call
        if not self._released_rho:
            self.rho_f = rho_mod if rho_mod > rho_planned else rho_planned  # max(rho_planned, rho_mod)

    @property
    def window_open(self) -> bool:
        """The early-contact window is open this tick: its planned part (`in_window` of the last `step`) and the
        foot sensed in the air since (`airborne`)."""
        return self._in_window and self.airborne

    @property
    def rho_floor(self) -> float:
        """The modified load s ρ_ec while it is in force, else 0: the distribution holds this foot's load at
        least there after its double-support shift (controllers.balance.distribute_scalars), which would
        otherwise erase the modification. In force from the detection until `distributed` reports, in the
        planned double support, a distributed load above it (or the next swing)."""
        if not self.detected or self._released_floor:
            return 0.0
        return self._rho_mod

    def distributed(self, rho_dist: float, floor_used: float) -> None:
        """The distribution's result for this foot this tick: `rho_dist` its load, `floor_used` the floor it was
        given (`rho_floor`, possibly rescaled by the caller). Once the planned double support has begun and the
        shift carries the foot above the floor, the floor no longer binds and is handed back for good: from
        then on the distribution alone sets the load, continuing from a value above the floor (no jump).

        The floor's release used to follow `rho_f`'s, which compares the plan's own ρ with ρ_ec; but the
        double-support shift recomputes the load from the desired CoP, balance feedback included, and can
        lie below the plan's ρ. At that release F_z,d of the early-contact foot dropped from 30 N to 0 in one
        tick and came back ~10 ms later (early_contact/new at 8.071 s, found in review: the plan's ρ_r 0.053
        ≥ ρ_ec 0.051, the distributed load 0.0507 -> 0)."""
        if (self.detected and not self._released_floor and floor_used > 0.0 and not math.isnan(self.t_ds)
                and rho_dist > floor_used):
            self._released_floor = True

    def signals(self) -> dict[str, float | bool | np.ndarray]:
        """The named signals of the last tick, for telemetry."""
        return {"a_ec": self.a_ec, "detected": self.detected, "airborne": self.airborne,
                "window_open": self.window_open, "t_ec": self.t_ec, "t_ds": self.t_ds,
                "b_f": self.b_f, "rho_f": self.rho_f, "rho_ec": self.rho_ec,
                "dw_ec_raw": self.dw_ec_raw.copy(), "dw_ec": self.dw_ec.copy()}
