"""The paper's LOLA experiments as scenarios (Sygulla & Rixen 2020), each with `ref` and `new` variants.

Boards are undetected: the pattern generator plans for flat ground. A board is placed relative to a planned
footstep, so `--set board.dx=...` moves it where a user expects. Variants differ only in method switches:

| scenario      | paper           | ref                                   | new                      |
|---------------|-----------------|---------------------------------------|--------------------------|
| early_contact | Figs 6-8        | early contact off                     | on                       |
| heel_only     | Figs 11-14      | static contact model (V_f = V_full)   | dynamic V_f(t)           |
| toe_only      | Fig. 17         | dynamic contact model (+ early contact)| combined: + CoM dynamics |
| step_down     | Fig. 16         | CoM dynamics off                      | on                       |
| uneven        | Fig. 1          | all three methods off                 | combined scheme          |
| impact_sweep  | "up to 1.08 m/s"| early contact off                     | on                       |

The early-contact method is on in every variant of heel_only, toe_only and step_down: the paper says "All
other methods described in the remainder of this article rely on this feed-forward approach. The method is
active in all subsequent experiments." The CoM-acceleration method is off in heel_only (validated separately,
then combined in toe_only). Where CoM dynamics are off, the original balance controller's CoM-height law is
used instead (controllers/balance.py::height_force), as in the paper's previous work.
"""
from __future__ import annotations

import math

import numpy as np
from scipy.signal import find_peaks

from app.scenarios import ALL_METHODS_OFF, ALL_METHODS_ON, Scenario, board_under_step, register
from app.sim import PerModel, pad_geom_ids
from app.trace import LATE_CONTACT_FORCE_N
from controllers.params import Param
from controllers.walking_pattern import GRAVITY
from models.terrain import Board, Terrain

SEC = "Scenario"


def board_params(height: float, dx: float, length: float, step: int = 8, width: float = 0.4,
                 dy: float = 0.0) -> tuple[Param, ...]:
    return (
        Param("board.height", height, 0.005, 0.08, "m", "", "", SEC, "board height (undetected)"),
        Param("board.dx", dx, -0.3, 1.5, "m", "", "", SEC, "board centre ahead of the planned touchdown"),
        Param("board.dy", dy, -0.5, 0.5, "m", "", "", SEC, "board centre left of the planned touchdown"),
        Param("board.length", length, 0.1, 3.0, "m", "", "", SEC, "board extent along x"),
        Param("board.width", width, 0.1, 1.0, "m", "", "", SEC, "board extent along y"),
        Param("board.step", step, 2, 30, "1", "", "", SEC, "planned step (0-based) the board is under",
              kind="int"),
    )


def single_board(values: dict, pattern) -> Terrain:
    t = Terrain()
    b = board_under_step(pattern, int(values["board.step"]), values["board.dx"], values["board.length"],
                         values["board.width"], values["board.height"], "board0")
    b.y += values["board.dy"]
    t.add(b)
    return t


FLOOR_AFTER_BOARD_S = 1.0  # [s] how long after its board contact the board foot's floor contact is looked for


def board_missed(result: dict | None) -> bool:
    """Did a board run's board foot never touch its board (`ImpactTracker` keys; False for runs without one)?"""
    return bool(result and result.get("board_foot")
                and result["board_foot"] not in (result.get("board_touched_by") or []))


SIDE_OVERHANG_LOAD_N = 100.0  # the board foot counts as standing on its board above this F_z
PEAK_PROMINENCE_BODY_WEIGHT = 0.1  # a force peak counts if it stands out by 10 % of body weight (~59 N)
PEAK_LEAD_S = 0.005  # the force-peak window opens this long before the foot's first touch (F_z still ~0)


def count_force_peaks(fz: np.ndarray, weight_n: float) -> int:
    """Distinct peaks of a foot's F_z series [N] (Fig. 8: a bouncing foot shows a second peak): local maxima
    whose prominence is at least PEAK_PROMINENCE_BODY_WEIGHT x the robot's weight `weight_n` [N].

    The threshold is absolute. It was 25 % of the window's own maximum, which made the count depend on what else
    the window held: a ref impact spike of 960 N hid a 360 N re-contact after a 200 ms flight (1 peak), while
    the planned load build-up at the end of new's window let 200 N bursts count (2)."""
    peaks, _ = find_peaks(np.asarray(fz, dtype=float), prominence=PEAK_PROMINENCE_BODY_WEIGHT * float(weight_n))
    return int(len(peaks))


class ImpactTracker:
    """Per-tick time series and the paper's metrics around the impact of the foot that meets the board.

    The impact instant is method-independent: the first tick at which a pad switch of the board foot closes
    while that foot is in its planned swing (the early-contact window). `ec_delta_*` are the changes in torso
    inclination from that instant to their extreme within 0.5 s (Fig. 7). The foot's first touch of its board
    (a MuJoCo contact, checked every tick until it happens) comes ~5 ms earlier, since a switch needs ~30 N:
    `impact_velocity_mps` is the foot's downward speed at that touch, and `force_peaks_after_impact` counts
    distinct F_z peaks of that foot from 5 ms before it to 0.3 s after it (Fig. 8: bouncing shows as a second
    peak). Started at the switch instead, the window cut the impact peak's rise (F_z already 78 N of its 116 N
    in early_contact/new), so that peak lost its prominence and went uncounted (found in review). Sagittal
    φy > 0 is forward; φx > 0 leans toward −y (right), so "left" inclination is −φx.
    """

    def __init__(self, session):
        self.s = session
        pat = session.pattern
        step = int(session.params["board.step"]) if "board.step" in session.params else None
        self.foot = int(pat.footstep_foot[step]) if step is not None else 1
        self.step = step
        n = int(session.duration / session.sim.dt) + 2
        self.t = np.zeros(n)
        self.incl = np.zeros((n, 2))
        self.fz = np.zeros((n, 2))
        self.fz_d = np.zeros((n, 2))
        self.code = np.zeros((n, 2, 2), dtype=np.int8)
        self.dw = np.zeros((n, 2, 3))
        self.a_ec = np.zeros((n, 2))
        self.b = np.zeros((n, 2))
        self.rho = np.zeros((n, 2))
        self.ddz = np.zeros(n)
        self.foot_z = np.zeros((n, 2))
        # the CoM height over the loaded feet, the plan's, and the CoM offset the CoM method commanded (Δz_c):
        # (25)'s inputs with com_accel.own_offset 0 (the first two) and 1 (the third)
        self.zc = np.zeros((n, 3))
        self.k = np.zeros(n, dtype=np.int64)  # the controller's plan sample (behind t when the plan's clock held)
        self.n = 0
        self.t_impact: float | None = None
        self.v_impact: float | None = None  # at the first touch of the board
        self.v_switch: float | None = None  # at the pad switch (t_impact)
        self._site = [session.sim.model.site("l_tcp").id, session.sim.model.site("r_tcp").id]
        self._z_prev = None
        self.board_touch: dict[int, float] = {}  # foot -> first time one of its pads touched a board
        # ({geom id: foot} of the pads, board geom ids, their set, the board foot's pad ids), per model
        self._geoms = PerModel(self._board_geoms)
        self._floor = PerModel(lambda m: m.geom("floor").id)
        # Time the board foot stood loaded on a board with a pad centre beyond the board's side edges (across the
        # walking direction): a partial foothold the experiment did not ask for (step_down's board is under the
        # whole foot in the paper); `board_side_overhang_s` and the pads' side at its largest.
        self.side_overhang_s = 0.0
        self.side_overhang_max_m = 0.0  # how far the farthest pad centre lay beyond the edge [m]
        self.side_overhang_edge = ""  # "inner" | "outer": towards the other foot or away from it
        # The first time the board foot also touched the floor after it met the board (a heel-only foothold
        # tipping its toes down: the paper's Fig. 12, toe on the ground 0.56 s after the heel), within
        # FLOOR_AFTER_BOARD_S; None where the board is under the whole foot.
        self.floor_touch: float | None = None

    def update(self, s) -> None:
        sig = s.controller.signals
        i = self.n
        if i >= len(self.t):
            return
        d = s.sim.data
        z = np.array([d.site_xpos[self._site[0]][2], d.site_xpos[self._site[1]][2]])
        self.t[i] = sig["t"]
        self.incl[i] = sig["incl"]
        self.fz[i] = sig["lambda"][:, 2]
        self.fz_d[i] = sig["lambda_d"][:, 2]
        self.code[i, :, 0] = sig["code_raw"]
        self.code[i, :, 1] = sig["code_enh"]
        self.dw[i] = sig["dw"]
        self.a_ec[i] = sig["a_ec"]
        self.b[i] = sig["b"]
        self.rho[i] = sig["rho"]
        self.ddz[i] = sig["ddz_c"]
        self.foot_z[i] = z
        self.zc[i] = sig["com_height"], sig["com_height_ref"], sig["com_accel_offset"]
        f = self.foot
        k = self.k[i] = sig["k"]
        pat = s.pattern
        if (self.t_impact is None and pat.swing[k] == f and pat.swing_s[k] > 0.1 and bool(np.any(sig["pads_raw"][f]))
                and (self.step is None or pat.step[k] == self.step)):
            self.t_impact = sig["t"]
            self.v_switch = float(-(z[f] - self._z_prev[f]) / s.sim.dt) if self._z_prev is not None else None
        if self.foot not in self.board_touch:  # every tick until the board foot touched: its impact speed
            self._board_contacts(s.sim.model, d, float(sig["t"]))
            if self.foot in self.board_touch and self._z_prev is not None:
                self.v_impact = float(-(z[f] - self._z_prev[f]) / s.sim.dt)
        else:
            if self.floor_touch is None and sig["t"] - self.board_touch[self.foot] <= FLOOR_AFTER_BOARD_S:
                self._floor_contact(s.sim.model, d, float(sig["t"]))
            if self.fz[i, f] > SIDE_OVERHANG_LOAD_N:
                self._side_overhang(s.sim.model, d)
        self._z_prev = z
        self.n += 1

    def _board_geoms(self, m) -> tuple[dict[int, int], np.ndarray, set[int], list[int]]:
        ids = pad_geom_ids(m)
        boards = np.array([m.geom(b.name).id for b in self.s.terrain.boards], dtype=int)
        return ({g: f for f, gs in enumerate(ids) for g in gs}, boards, set(boards.tolist()), ids[self.foot])

    def _board_contacts(self, m, d, t: float) -> None:
        """Record the first time each foot's pads touch one of the scenario's boards (MuJoCo contacts, checked
        every tick until the board foot has touched).

        A board run only tests its method if the board foot met the board: a robot that drifts sideways can
        walk past it and report a walk that proves nothing (see `board_missed` and `app.reproduce`)."""
        pads, boards, board_ids, _ = self._geoms.get(m)
        if not d.ncon or not len(boards):
            return
        # the contacts with a board geom, in contact order (a set test per pair: np.isin cost ~40 us a tick)
        for g1, g2 in d.contact.geom[: d.ncon].tolist():
            if g1 in board_ids or g2 in board_ids:
                f = pads.get(g1, pads.get(g2))
                if f is not None and f not in self.board_touch:
                    self.board_touch[f] = t

    def _floor_contact(self, m, d, t: float) -> None:
        """One tick of `floor_touch`: a pad of the board foot in contact with the floor plane."""
        _, _, _, mine = self._geoms.get(m)
        floor = self._floor.get(m)
        for g1, g2 in d.contact.geom[: d.ncon].tolist():
            if (g1 == floor and g2 in mine) or (g2 == floor and g1 in mine):
                self.floor_touch = t
                return

    def _side_overhang(self, m, d) -> None:
        """One tick of `side_overhang_s`: the board foot, loaded, with a pad touching a board and a pad centre
        beyond that board's side edge (the board's frame: its width along y)."""
        _, boards, board_ids, mine = self._geoms.get(m)
        if not d.ncon or not len(boards):
            return
        touching = {b for g1, g2 in d.contact.geom[: d.ncon].tolist() if g1 in mine or g2 in mine
                    for b in (g1, g2) if b in board_ids}
        if not touching:
            return
        worst, edge = 0.0, ""
        other_side = 1.0 if self.foot == 1 else -1.0  # the other foot lies at +y of the right foot
        for bid in touching:
            bx, by = d.geom_xpos[bid][:2]
            R = d.geom_xmat[bid]
            half_w = float(m.geom_size[bid][1])
            for gid in mine:
                px, py = d.geom_xpos[gid][:2]
                ly = -R[1] * (px - bx) + R[4] * (py - by)  # the pad centre across the board (board's y axis)
                out = abs(ly) - half_w
                if out > worst:
                    worst, edge = out, "inner" if ly * other_side * R[4] > 0 else "outer"
        if worst > 0.0:
            self.side_overhang_s += self.s.sim.dt
            if worst > self.side_overhang_max_m:
                self.side_overhang_max_m, self.side_overhang_edge = worst, edge

    def window(self, t0: float, dt: float) -> slice:
        i0 = int(np.searchsorted(self.t[: self.n], t0))
        i1 = int(np.searchsorted(self.t[: self.n], t0 + dt))
        return slice(i0, max(i1, i0 + 1))

    def result(self) -> dict:
        n = self.n
        incl = np.degrees(self.incl[:n])
        out = {
            "max_forward_incl_deg": float(incl[:, 1].max()) if n else None,
            "max_left_incl_deg": float((-incl[:, 0]).max()) if n else None,
            "impact_time_s": self.t_impact,
            "board_touched_by": [("left", "right")[f] for f in sorted(self.board_touch)],
            "board_foot": ("left", "right")[self.foot],
            "board_touch_s": min(self.board_touch.values()) if self.board_touch else None,
            "impact_velocity_mps": self.v_impact if self.v_impact is not None else self.v_switch,
            "ec_delta_sagittal_deg": None, "ec_delta_frontal_deg": None, "force_peaks_after_impact": None,
            "board_side_overhang_s": self.side_overhang_s,
            "board_side_overhang_max_m": self.side_overhang_max_m,
            "board_side_overhang_edge": self.side_overhang_edge or None,
            "floor_after_board_s": (self.floor_touch - self.board_touch[self.foot]
                                    if self.floor_touch is not None else None),
        }
        out["board_missed"] = board_missed(out)
        out.update(self._board_phase_maxima(incl))
        if self.t_impact is not None:
            w = self.window(self.t_impact, 0.5)
            i0 = w.start
            for key, a in (("ec_delta_sagittal_deg", 1), ("ec_delta_frontal_deg", 0)):
                dev = incl[w, a] - incl[i0, a]
                out[key] = float(np.abs(dev).max())
            t0 = self.board_touch.get(self.foot, self.t_impact)
            t0 = min(t0, self.t_impact) - PEAK_LEAD_S
            fz = self.fz[self.window(t0, 0.3 + PEAK_LEAD_S), self.foot]
            out["force_peaks_after_impact"] = count_force_peaks(fz, self.s.controller.kin.mass * GRAVITY)
        return out

    def _board_phase_maxima(self, incl: np.ndarray) -> dict:
        """Where the largest sagittal inclination came: while the board foot stood on its board, or after.

        The phases split at the board foot's first planned lift-off after it touched its board (on the sensor
        clock, from the plan samples k). A board under part of a foot (heel_only, toe_only) and a step_down board
        are stepped off at that lift-off, so a maximum after it belongs to the step off the board, not to the
        foothold; toe_only's is (fig. 17's ref and new peak after it). `incl`: (n, 2) degrees, recorded ticks.
        Keys are None where the foot never touched its board or never lifted from it."""
        n, f = self.n, self.foot
        out = {"board_liftoff_planned_s": None, "max_abs_sagittal_t_s": None,
               "max_abs_sagittal_on_board_deg": None, "max_abs_sagittal_after_board_deg": None}
        if not n:
            return out
        sag = np.abs(incl[:n, 1])
        i_max = int(np.argmax(sag))
        out["max_abs_sagittal_t_s"] = float(self.t[i_max])
        t_touch = self.board_touch.get(f)
        if t_touch is None:
            return out
        i0 = int(np.searchsorted(self.t[:n], t_touch))
        in_swing = self.s.pattern.swing[self.k[i0:n]] == f
        # the board touch is early (still in the planned swing): first its planned stance, then the lift-off
        i_st = int(np.argmax(~in_swing)) if (~in_swing).any() else len(in_swing)
        if not in_swing[i_st:].any():
            return out
        i_lo = i0 + i_st + int(np.argmax(in_swing[i_st:]))
        out["board_liftoff_planned_s"] = float(self.t[i_lo])
        out["max_abs_sagittal_on_board_deg"] = float(sag[i0:i_lo].max()) if i_lo > i0 else None
        out["max_abs_sagittal_after_board_deg"] = float(sag[i_lo:].max())
        return out

    def series(self) -> dict[str, np.ndarray]:
        """The recorded time series, for figures; `touchdowns` (m, 2) [t, foot] are the planned touchdowns on
        the sensor clock (see `planned_on_sensor_clock`)."""
        n = self.n
        return {"t": self.t[:n], "incl": self.incl[:n], "fz": self.fz[:n], "fz_d": self.fz_d[:n],
                "code": self.code[:n], "dw": self.dw[:n], "a_ec": self.a_ec[:n], "b": self.b[:n],
                "rho": self.rho[:n], "ddz": self.ddz[:n], "foot_z": self.foot_z[:n], "zc": self.zc[:n],
                "foot": self.foot,
                "touchdowns": planned_on_sensor_clock(self.s.pattern.touchdowns(), self.t[:n], self.k[:n],
                                                      self.s.sim.dt)}


def planned_on_sensor_clock(events: np.ndarray, t: np.ndarray, k: np.ndarray, dt: float) -> np.ndarray:
    """Planned events (m, 2) [t_plan, foot] moved to the sensor time at which the controller's plan reached them.

    With `pattern.hold_for_contact` the plan's clock stops in double support, so plan time t_plan = k dt runs
    behind sensor time. An event is placed at the first recorded tick whose plan sample k reaches it; one the
    run never reached keeps its plan time plus the hold accumulated by the last tick. Without a hold the events
    are unchanged. t, k: (n,) sensor times [s] and plan samples, in tick order (k non-decreasing)."""
    out = np.array(events, dtype=float).reshape(-1, 2)
    if len(t) == 0:
        return out
    k_ev = np.rint(out[:, 0] / dt).astype(np.int64)
    i = np.searchsorted(k, k_ev, side="left")
    reached = i < len(k)
    out[reached, 0] = t[i[reached]] - (k[i[reached]] - k_ev[reached]) * dt
    out[~reached, 0] += t[-1] - k[-1] * dt
    return out


EC_ON_ONLY = {**ALL_METHODS_OFF, "early_contact.enabled": 1.0}

# Fig. 6-8: a 4 cm board from step 8 (right foot, planned touchdown at t = 8.04 s: impact near the paper's
# 7.85 s) to the end of the walk, so that only the step up is measured (stepping off is `step_down`).
register(Scenario(
    "early_contact", "lola", "undetected 4 cm board hit by the descending swing foot (~0.6 m/s)", "Figs 6-8",
    params=board_params(0.04, 0.85, 2.0, width=1.0, dy=0.09), overrides={"pattern.n_steps": 12},
    variants={"ref": ALL_METHODS_OFF, "new": EC_ON_ONLY}, terrain=single_board, metrics=ImpactTracker,
    layout="early_contact"))

# The boards of heel_only, toe_only and step_down lie in the right foot's lane only: y from -0.31 to -0.01 m
# (width 0.3 m, centre 7 cm right of the planned touchdown at y = -0.09). Planned, the board covers the 0.13 m
# wide right sole with 1.5 cm to spare on the inner side and stays 2.2 cm clear of the left one. The robot drifts:
# on flat ground its right foot lands 4-6 cm left of the plan at step 8 (all methods off +5.9 cm, all on +3.9 cm,
# the friction creep of models/contact.py), so a board foot can stand over the inner edge; ImpactTracker's
# board_side_overhang_s reports it per run (on the defaults: the 1-2 cm step_down boards only). Moving the boards
# to the robot's flat-ground footfall was tried on the soft contact (d 0.9): no overhang left, every run still fell.
# Our first boards (0.4 m wide, centred on the right foot) reached y = +0.11, under the inner 10 cm of the left
# foot's lane: in heel_only the left swing foot struck the board's edge in early swing (an early contact of the
# wrong foot at t = 8.3 s), which is not the paper's experiment ("positioned to induce a heel-only contact of the
# right foot").
RIGHT_LANE = {"width": 0.3, "dy": -0.07}

# Figs 11-14: heel-only contact of the right foot: the board's front edge 2 cm behind the sole centre.
register(Scenario(
    "heel_only", "lola", "board under the heel of the right foot only (partial foothold)", "Figs 11-14",
    params=board_params(0.04, -0.17, 0.3, **RIGHT_LANE), overrides={"pattern.n_steps": 12},
    variants={"ref": EC_ON_ONLY, "new": {**EC_ON_ONLY, "partial.enabled": 1.0}}, terrain=single_board,
    metrics=ImpactTracker, layout="heel_only"))

# Fig. 17: toe-only contact: the board's rear edge 2 cm ahead of the sole centre.
register(Scenario(
    "toe_only", "lola", "board under the toes of the right foot only", "Fig. 17",
    params=board_params(0.04, 0.17, 0.3, **RIGHT_LANE), overrides={"pattern.n_steps": 12},
    variants={"ref": {**EC_ON_ONLY, "partial.enabled": 1.0}, "new": ALL_METHODS_ON}, terrain=single_board,
    metrics=ImpactTracker, layout="toe_only"))

# Fig. 16: step onto an undetected board with the right foot and off it with the next (left) step.
register(Scenario(
    "step_down", "lola", "walk onto an undetected 4 cm (or 6 cm) board and off it again", "Fig. 16",
    params=board_params(0.06, 0.0, 0.3, **RIGHT_LANE), overrides={"pattern.n_steps": 12},
    variants={"ref": {**ALL_METHODS_ON, "com_accel.enabled": 0.0}, "new": ALL_METHODS_ON},
    terrain=single_board, metrics=ImpactTracker, layout="step_down"))


def platform(values: dict, pattern) -> Terrain:
    """A platform under the start and the first steps, ending `platform.gap` behind planned step
    `platform.step`, which lands on the floor: a step-down (late contact) with no step-up before it."""
    step, h = int(values["platform.step"]), values["platform.height"]
    if not 1 <= step < len(pattern.footsteps):
        raise ValueError(f"platform.step {step} is not a planned step (1..{len(pattern.footsteps) - 1})")
    x_end = float(pattern.footsteps[step, 0]) - values["platform.gap"]
    x_start = float(pattern.footsteps[:, 0].min()) - 0.5
    t = Terrain(start_height=h)
    t.add(Board(x=(x_start + x_end) / 2, y=0.0, length=x_end - x_start, width=1.0, height=h, name="platform"))
    return t


# Diagnostic, not in the paper: the late contact of step_down without the early contact and the CoM-height
# transient of stepping up first. The walk starts settled on an undetected platform and steps off it.
register(Scenario(
    "step_off", "lola", "start on an undetected platform and step off it (late contact only)", "Fig. 16 (diagnostic)",
    params=(Param("platform.height", 0.02, 0.005, 0.08, "m", "", "", SEC, "platform height (undetected)"),
            Param("platform.step", 8, 1, 30, "1", "", "", SEC, "first planned step (0-based) on the floor",
                  kind="int"),
            Param("platform.gap", 0.2, 0.12, 0.4, "m", "", "", SEC,
                  "platform edge behind that step's planned touchdown (> half a sole: the foot lands clear)")),
    overrides={"pattern.n_steps": 12},
    variants={"ref": {**ALL_METHODS_ON, "com_accel.enabled": 0.0}, "new": ALL_METHODS_ON},
    terrain=platform, layout="step_down"))


def uneven_plate(values: dict, pattern) -> Terrain:
    """Fig. 1: an irregular plate, tiles of random height in [0, height variation], seeded."""
    rng = np.random.default_rng(int(values["plate.seed"]))
    t = Terrain()
    x0 = float(pattern.footsteps[int(values["plate.first_step"]), 0]) - 0.2
    tile = values["plate.tile"]
    nx = int(math.ceil(values["plate.length"] / tile))
    for i in range(nx):
        for j, y in enumerate((0.5 * tile, -0.5 * tile)):
            h = float(rng.uniform(0.005, values["plate.variation"]))
            t.add(Board(x0 + (i + 0.5) * tile, y, tile, tile, h, name=f"tile{i}_{j}"))
    return t


class PlateTracker(ImpactTracker):
    """Did the robot cross the whole plate? Adds `plate_crossed`, the plate's extent and `plate_off_ticks`.

    Crossed: the run did not fall, both feet end past the plate's far edge, and every tick a foot stood loaded
    (F_z > LATE_CONTACT_FORCE_N, 100 N: the load at which trace counts a foot as down) within the plate's x extent it stood within its y extent too. The first rule looked at x
    alone, so a robot drifting sideways past the 0.5 m wide plate would have "crossed" it (found in review)."""

    def __init__(self, session):
        super().__init__(session)
        b = session.terrain.boards
        self._x = (min(q.x - q.length / 2 for q in b), max(q.x + q.length / 2 for q in b)) if b else (0.0, 0.0)
        self._y = (min(q.y - q.width / 2 for q in b), max(q.y + q.width / 2 for q in b)) if b else (0.0, 0.0)
        self.on_plate = [0, 0]  # loaded ticks of each foot over the plate
        self.off_plate = 0  # loaded ticks of a foot within the plate's x extent but beside it

    def update(self, s) -> None:
        super().update(s)
        d, fz = s.sim.data, s.controller.signals["lambda"]
        for f, site in enumerate(self._site):
            x, y = float(d.site_xpos[site][0]), float(d.site_xpos[site][1])
            if float(fz[f][2]) > LATE_CONTACT_FORCE_N and self._x[0] <= x <= self._x[1]:
                if self._y[0] <= y <= self._y[1]:
                    self.on_plate[f] += 1
                else:
                    self.off_plate += 1

    def result(self) -> dict:
        out = super().result()
        feet_x = [self.s.sim.data.site_xpos[i][0] for i in self._site]
        out["plate_end_x_m"] = self._x[1]
        out["plate_off_ticks"] = self.off_plate
        out["plate_crossed"] = bool(self.s.status != "fell" and min(feet_x) > self._x[1] and self.off_plate == 0
                                    and min(self.on_plate) > 0)
        return out


register(Scenario(
    "uneven", "lola", "an irregular plate, 6 cm height variation, at 0.5 m/s", "Fig. 1",
    params=(
        Param("plate.variation", 0.06, 0.01, 0.08, "m", "", "", SEC, "maximum tile height"),
        Param("plate.tile", 0.25, 0.15, 0.5, "m", "", "", SEC, "tile edge length"),
        Param("plate.length", 2.5, 0.5, 5.0, "m", "", "", SEC, "plate length along x"),
        Param("plate.first_step", 4, 2, 20, "1", "", "", SEC, "first planned step on the plate", kind="int"),
        Param("plate.seed", 1, 0, 10_000, "1", "", "", SEC, "tile-height seed", kind="int"),
    ),
    overrides={"pattern.n_steps": 14},
    variants={"ref": ALL_METHODS_OFF, "new": ALL_METHODS_ON}, terrain=uneven_plate, metrics=PlateTracker,
    layout="uneven"))


# "In simulation, foot impact velocities of up to 1.08 m/s can be compensated with this approach."
SWEEP_SPEEDS = (0.4, 0.6, 0.8, 0.9, 1.0, 1.1, 1.2, 1.3, 1.4)
# Above the grid the sweep goes on while the variant keeps walking and stops at its first fall, so that the
# largest compensated speed is measured, not capped by the grid (up to 2026-12-15 new walked at every point and
# the row read "1.44 m/s", the grid's top). 2.8 m/s is the fastest descent the pattern's ranges allow (h_step
# 0.10 m, fall_frac 0.1: peak 1.875 h / (f T_ss) = 2.9 m/s).
SWEEP_BEYOND = (1.6, 1.8, 2.0, 2.2, 2.4, 2.6, 2.8)


SWEEP_KEYS = ("pattern.h_step", "pattern.fall_frac", "board.height")  # what `sweep_point` sets


def sweep_point(v_target: float, T_ss: float) -> dict[str, float]:
    """Gait and board for an impact at about `v_target` [m/s]: the board top at half the step height, where the
    quintic descent is fastest (peak speed 1.875 h / (f T_ss)); fall_frac f kept inside its registry range."""
    from controllers.walking_pattern import PARAMS as PATTERN

    fall = next(p for p in PATTERN if p.name == "pattern.fall_frac")
    h = 0.07 if v_target <= 1.0 else 0.10
    f = min(max(1.875 * h / (v_target * T_ss), fall.lo), fall.hi)
    return {"pattern.h_step": h, "pattern.fall_frac": f, "board.height": h / 2}


def sweep_sets(variant_sets: dict, speeds: tuple[float, ...] = SWEEP_SPEEDS) -> list[tuple[float, dict]]:
    """(target speed, the --set values of its run) for every sweep point: the point's gait and board, then the
    caller's sets (which win). `footlab trace --scenario impact_sweep --set ...` with these values reruns one."""
    from controllers.walking_pattern import PARAMS as PATTERN

    d = {p.name: p.default for p in PATTERN}
    T_step = float(variant_sets.get("pattern.T_step", d["pattern.T_step"]))
    T_ss = T_step * (1 - float(variant_sets.get("pattern.ds_frac", d["pattern.ds_frac"])))
    return [(v, {**sweep_point(v, T_ss), **variant_sets}) for v in speeds]


def contiguous_survival(points: list[dict]) -> float | None:
    """The largest measured impact speed [m/s] up to which every tested point walked (points in order of target
    speed; None if the slowest fell). The paper's "up to 1.08 m/s can be compensated" is this kind of bound;
    `max_compensated_impact_velocity_mps` (the fastest point that walked) can sit above a point that fell."""
    best = None
    for p in sorted(points, key=lambda q: q["target_mps"]):
        if p["status"] != "ok" or p["impact_velocity_mps"] is None:
            break
        best = p["impact_velocity_mps"]
    return best


def run_impact_sweep(variant: str, sets: dict, seed: int = 0, duration: float | None = None,
                     speeds: tuple[float, ...] = SWEEP_SPEEDS, beyond: tuple[float, ...] = SWEEP_BEYOND) -> dict:
    """One early_contact-style run per impact speed: every point of `speeds`, then the points of `beyond` in
    order while the last point run walked (stopping at the first fall). Reports the largest measured impact
    speed without a fall, the largest up to which no point fell, whether a fall bounds it from above
    (`limit_found`: False when the fastest point run walked, so the figure is a lower bound), and for every point
    that fell the trace's short diagnosis (`why`)."""
    from app.reproduce import why_lines
    from app.runner import LolaSession
    from app.trace import FallDiagnosis

    sc = SCENARIOS_BY_NAME["impact_sweep"]
    points = []

    def run_point(v: float, point_sets: dict, extension: bool) -> dict:
        s = LolaSession(sc, variant, point_sets, seed=seed, duration=duration)
        diag = FallDiagnosis(s)
        s.observers.append(diag)
        r = s.run()
        pt = {"target_mps": v, "impact_velocity_mps": r["impact_velocity_mps"], "status": r["status"],
              "fall_time_s": r["fall_time_s"], "ec_delta_sagittal_deg": r["ec_delta_sagittal_deg"],
              "sets": {k: point_sets[k] for k in SWEEP_KEYS}, "beyond_grid": extension,
              "why": why_lines(diag, r)}
        points.append(pt)
        return pt

    for v, point_sets in sweep_sets(sets, speeds):
        run_point(v, point_sets, False)
    top = max(speeds, default=0.0)
    for v, point_sets in sweep_sets(sets, tuple(b for b in beyond if b > top)):
        if not points or points[-1]["status"] != "ok":
            break
        run_point(v, point_sets, True)
    ok = [p["impact_velocity_mps"] for p in points if p["status"] == "ok" and p["impact_velocity_mps"] is not None]
    best = max(ok) if ok else None
    cont = contiguous_survival(points)
    limit_found = bool(points) and points[-1]["status"] != "ok"
    fmt = lambda x: f"{x:.2f} m/s" if x is not None else "none"  # noqa: E731
    return {"robot": "lola", "scenario": "impact_sweep", "variant": variant, "seed": seed,
            "status": "ok", "points": points, "max_compensated_impact_velocity_mps": best,
            "max_contiguous_compensated_impact_velocity_mps": cont, "limit_found": limit_found,
            "summary": f"lola impact_sweep [{variant}]: largest impact speed without a fall: {fmt(best)}; "
                       f"every point walked up to: {fmt(cont)}"
                       + ("" if limit_found else " (no point fell: a lower bound)") + " ("
                       + ", ".join(f"{p['impact_velocity_mps'] or 0:.2f}:{p['status']}" for p in points) + ")"}


SCENARIOS_BY_NAME = {}
SCENARIOS_BY_NAME["impact_sweep"] = register(Scenario(
    "impact_sweep", "lola", "impact speeds from 0.4 m/s up to the first fall above 1.4 m/s (at most 2.8) onto an "
    "undetected board (early_contact layout)",
    "Early contacts, Validation: 'up to 1.08 m/s'",
    params=board_params(0.035, 0.85, 2.0, width=1.0, dy=0.09), overrides={"pattern.n_steps": 11},
    variants={"ref": ALL_METHODS_OFF, "new": EC_ON_ONLY}, terrain=single_board, metrics=ImpactTracker,
    custom_run=run_impact_sweep, layout="early_contact"))


# ----- push: an external impulse on the torso while walking flat (not in the paper) -------------------------
# The push is the reference disturbance for the late contact: step_off's 1 cm step-down leaves the CoM
# 0.17 m/s faster than planned at lift-off; a push of the same size (or twice it) at the same phase shows
# whether the speed itself is what topples the robot (`footlab trace` gives the capture point of both).
def planned_touchdown_time(pattern, step: int) -> float:
    """Planned touchdown time [s] of planned step `step` (0-based, as `board.step`)."""
    td = pattern.touchdowns()
    if not 0 <= step < len(td):
        raise ValueError(f"push.step {step} is not a planned step (0..{len(td) - 1})")
    return float(td[step, 0])


class Push:
    """Applies a force F = M Δv / duration at the torso's centre of mass (M: the robot's total mass), from
    `push.dt` after the planned touchdown of step `push.step` for `push.duration`: an impulse of M Δv, i.e. a
    change Δv = (push.dvx, push.dvy) of the CoM velocity (world x forward, y left). The controller is not told.
    The parameters are read at every tick, so a live edit in the workbench moves the next push."""

    def __init__(self, session):
        self.s = session
        self._torso = PerModel(lambda m: (m.body("torso").id, float(m.body_subtreemass[m.body("torso").id])))
        self.t0 = self._t0()  # validates push.step at construction: a clear error before the run
        self.impulse = np.zeros(2)

    def _t0(self) -> float:
        p = self.s.params
        return planned_touchdown_time(self.s.pattern, int(p["push.step"])) + float(p["push.dt"])

    def apply(self, session) -> None:
        sim = session.sim
        body, mass = self._torso.get(sim.model)
        p = session.params
        self.t0 = self._t0()
        t, dur = session.t, float(p["push.duration"])
        f = sim.data.xfrc_applied[body]
        if self.t0 - 1e-9 <= t < self.t0 + dur - 1e-9:
            F = mass / dur * np.array([float(p["push.dvx"]), float(p["push.dvy"])])
            f[:2] = F
            self.impulse += F * sim.dt
        else:
            f[:2] = 0.0

    def result(self) -> dict:
        return {"push_t_s": self.t0, "push_impulse_Ns": self.impulse.tolist(),
                "push_dv_mps": [float(self.s.params["push.dvx"]), float(self.s.params["push.dvy"])]}


register(Scenario(
    "push", "lola", "flat walk with a push on the torso (an impulse M dv), the reference disturbance for the "
    "late contact", "not in the paper",
    params=(
        Param("push.step", 8, 1, 30, "1", "", "", SEC, "planned step (0-based) whose touchdown the push follows",
              kind="int"),
        Param("push.dt", 0.0, -0.4, 0.8, "s", "", "", SEC, "push start after that planned touchdown"),
        Param("push.dvx", 0.2, -1.0, 1.0, "m/s", "", "", SEC, "CoM velocity change forward (impulse / mass)"),
        Param("push.dvy", 0.0, -1.0, 1.0, "m/s", "", "", SEC, "CoM velocity change to the left"),
        Param("push.duration", 0.05, 0.01, 0.2, "s", "", "", SEC, "push duration (constant force)"),
    ),
    overrides={"pattern.n_steps": 12}, variants={"ref": ALL_METHODS_OFF, "new": ALL_METHODS_ON},
    disturbance=Push, layout="overview"))
