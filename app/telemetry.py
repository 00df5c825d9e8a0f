"""Telemetry: the controller's named signals, batched into rerun (and MCAP) off the control path.

Capture: `Telemetry` is a session observer. Each servo tick it copies the signals that the robot's signal table
names from `session.controller.signals` into preallocated numpy buffers (one setitem per key, about 13 us a
tick for LOLA's 30 keys), plus the link poses (every 10th tick), boards and events. Every `flush_period_s` of
wall time (100 ms) it hands the batch to its sink. Writing: `StreamWriter` turns a batch into one rerun chunk
per entity (Arrow built directly, `ChunkSender`; flat runs of piecewise-constant series thinned,
`thin_flat_runs`) and into MCAP messages. app.recording runs the writer in a separate process, so the 1 kHz
loop never waits for rerun and never shares a GIL with it (with a writer thread, the loop time doubled on a
2-core machine).

The signal table is declared per robot (`SIGNAL_TABLES`): one `Signal` row per controller key (name, shape,
entity path, kind). Keys a table names but the controller does not expose are skipped; keys it exposes but no
table names are ignored; a value whose shape differs from the table's is not logged (one warning). Rows that
share an entity path become the series of one plot (e.g. F_z desired and measured).

Entities: torso/incl/{frontal,sagittal}, torso/..., feet/{left,right}/{F_z,T_x,T_y,a_ec,b,rho,code,pads,V/...,
sole/...}, com/..., gait/phase, timing/controller_step, world/robot/<link> (+ /mesh), world/boards/<name>,
events/<kind>, meta/... (app.recording). Time line "t": sim time (duration).

Also here: the robot's links as meshes (`RobotGeometry`, geoms by app.meshes), and `start_live_viewer` for
`footlab serve`.

See also: app.recording (files, metadata, the writer process, live viewer, reading back), app.mcap_writer,
layouts (blueprints).
"""
from __future__ import annotations

import queue
import sys
import threading
import time
from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np
import rerun as rr

Kind = Literal["series", "step", "tensor", "points2d", "lines2d", "pads2d"]
FEET = ("left", "right")
SCALAR_KINDS = ("series", "step")
TIMELINE = "t"


@dataclass(frozen=True)
class Signal:
    """One row of a robot's signal table.

    Attributes:
        key: name in `controller.signals`, or in `SESSION_SOURCES` (read from the session).
        shape: value shape per tick, () for a scalar; None for a variable-size object (kind "lines2d").
        path: entity path. "{foot}" splits axis 0 into left/right; "{comp}" splits the next axis by `comps`.
        kind: "series" (lines), "step" (step-shaped lines, for codes and switches), "tensor" (a heat map per
            foot), "points2d" (a point in the 2D foot view), "lines2d" (a list of (2, 2) segments), "pads2d"
            (the (4,) pad switches of a foot, drawn as filled pads).
        series: the series name inside the entity (str), or one name per remaining element (tuple).
        comps: names for the "{comp}" axis.
        every: log every n-th tick only (2D views and tensors: the plots keep the full rate).
        default: value used while the key is absent (None: the signal is skipped until it appears).
        unit: SI unit, for the reader.
        event: if set, each rising edge (0 -> nonzero) of a series also logs a TextLog "<event>: <series>" at
            events/<event> (e.g. early-contact detections), unless the session reports such events itself.
    """

    key: str
    shape: tuple[int, ...] | None
    path: str
    kind: Kind = "series"
    series: str | tuple[str, ...] = ""
    comps: tuple[str, ...] = ()
    every: int = 1
    default: float | None = None
    unit: str = ""
    event: str = ""


# Foot-frame 2D views are drawn toe up: view u = -y_foot, v = -x_foot (rerun's 2D y axis points down).
_COMP_TXY = ("T_x", "T_y", "F_z")
_PADS = ("pad0_FL", "pad1_FR", "pad2_RL", "pad3_RR")
_V = tuple(f"V{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
_PLANES = ("frontal", "sagittal")

COMMON_SIGNALS: tuple[Signal, ...] = (
    Signal("controller_step_us", (), "timing/controller_step", series="controller_step", unit="us"),
)

LOLA_SIGNALS: tuple[Signal, ...] = (
    # Torso inclination, measured and desired (eq. 1: φ_d = 0); Figs 7, 13, 16, 17.
    Signal("incl", (2,), "torso/incl/{comp}", comps=_PLANES, series="measured", unit="rad"),
    Signal("incl_desired", (2,), "torso/incl/{comp}", comps=_PLANES, series="desired", default=0.0, unit="rad"),
    Signal("incl_rate", (2,), "torso/incl_rate", series=_PLANES, unit="rad/s"),
    Signal("delta_T_com", (3,), "torso/delta_T_com", series=("T_x", "T_y", "T_z"), unit="N m"),
    # Per foot: desired and measured wrench λ = [T_x, T_y, F_z] (torso frame), loads, blending, early contact.
    Signal("lambda_d", (2, 3), "feet/{foot}/{comp}", comps=_COMP_TXY, series="desired"),
    Signal("lambda", (2, 3), "feet/{foot}/{comp}", comps=_COMP_TXY, series="measured"),
    Signal("force_error", (2, 3), "feet/{foot}/force_error", series=_COMP_TXY),
    Signal("rho", (2,), "feet/{foot}/rho", series="rho"),
    Signal("b", (2,), "feet/{foot}/b", series="b_f"),
    Signal("a_ec", (2,), "feet/{foot}/a_ec", series="a_ec"),
    Signal("ec_detected", (2,), "feet/{foot}/ec_detected", "step", series="ec_detected", event="early_contact"),
    Signal("dw", (2, 3), "feet/{foot}/dw", series=("sin_gamma_x", "sin_gamma_y", "z"), unit="1, 1, m"),
    Signal("dw_dot", (2, 3), "feet/{foot}/dw_dot", series=("gamma_x", "gamma_y", "z"), unit="1/s, 1/s, m/s"),
    # Contact states (Fig. 12): bit codes 0-15 and the raw pad switches.
    Signal("code_raw", (2,), "feet/{foot}/code", "step", series="raw"),
    Signal("code_enh", (2,), "feet/{foot}/code", "step", series="enhanced"),
    Signal("pads_raw", (2, 4), "feet/{foot}/pads", "step", series=_PADS),
    # V_f (13), (20): element series at full rate and a heat map.
    Signal("V", (2, 3, 3), "feet/{foot}/V/elements", series=_V),
    Signal("V", (2, 3, 3), "feet/{foot}/V/matrix", "tensor", every=20),
    Signal("V_raw", (2, 3, 3), "feet/{foot}/V/raw_matrix", "tensor", every=50),
    Signal("dw_ec", (2, 3), "feet/{foot}/dw_ec", series=("gamma_x_dot", "gamma_y_dot", "z_dot"), unit="1/s, 1/s, m/s"),
    Signal("a_contact", (2,), "feet/{foot}/a_contact", series="a_contact"),
    # CoP in the foot frame with the Fig. 10 boundaries and the closed pads (2D foot view).
    Signal("cop_foot", (2, 2), "feet/{foot}/cop", series=("x", "y"), unit="m"),
    Signal("cop_foot", (2, 2), "feet/{foot}/sole/cop", "points2d", every=10),
    Signal("boundaries", None, "feet/{foot}/sole/boundaries", "lines2d", every=10),
    Signal("pads_raw", (2, 4), "feet/{foot}/sole/pads", "pads2d", every=10),
    # CoM (Figs 16; eqs 23-26).
    Signal("ddz_c", (), "com/ddz_c", series="ddz_c", unit="m/s^2"),
    Signal("ddz_c_h", (), "com/ddz_c", series="ddz_c_h", unit="m/s^2"),
    Signal("com_height", (), "com/height", series="measured", unit="m"),
    Signal("com_height_ref", (), "com/height", series="reference", unit="m"),
    Signal("cop_desired", (2,), "com/cop_desired", series=("x", "y"), unit="m"),
    # Gait phase of the plan.
    Signal("step", (), "gait/phase", "step", series="step"),
    Signal("swing", (), "gait/phase", "step", series="swing"),
    Signal("ds", (), "gait/phase", "step", series="double_support"),
) + COMMON_SIGNALS

# Hume rows (keys per the Hume controller; shapes are checked on first sight and mismatches skipped with a
# warning, so rows can be added before the controller exposes them).
HUME_SIGNALS: tuple[Signal, ...] = (
    Signal("incl", (2,), "torso/incl/{comp}", comps=_PLANES, series="measured", unit="rad"),
    Signal("incl_desired", (2,), "torso/incl/{comp}", comps=_PLANES, series="desired", default=0.0, unit="rad"),
    Signal("f_int_ref", (), "hume/f_int", series="reference", unit="N"),
    Signal("f_int_act", (), "hume/f_int", series="actual", unit="N"),
    Signal("pip_pred_x", (2,), "hume/phase/x", series=("predicted_x", "predicted_xd")),
    Signal("pip_act_x", (2,), "hume/phase/x", series=("actual_x", "actual_xd")),
    Signal("pip_pred_y", (2,), "hume/phase/y", series=("predicted_y", "predicted_yd")),
    Signal("pip_act_y", (2,), "hume/phase/y", series=("actual_y", "actual_yd")),
    # Phase portraits (x vs x-dot, y vs y-dot): points with a trail (layouts/hume.py shows the last second).
    Signal("pip_pred_x", (2,), "hume/portrait/x/predicted", "points2d", every=10),
    Signal("pip_act_x", (2,), "hume/portrait/x/actual", "points2d", every=10),
    Signal("pip_pred_y", (2,), "hume/portrait/y/predicted", "points2d", every=10),
    Signal("pip_act_y", (2,), "hume/portrait/y/actual", "points2d", every=10),
    Signal("footstep", (3,), "hume/planner/footstep", series=("x", "y", "z"), unit="m"),
    Signal("phase", (), "hume/state_machine", "step", series="phase"),
    Signal("tau_cmd", (6,), "hume/torque/commanded", series=tuple(f"j{i}" for i in range(6)), unit="N m"),
    Signal("tau_meas", (6,), "hume/torque/measured", series=tuple(f"j{i}" for i in range(6)), unit="N m"),
) + COMMON_SIGNALS

SIGNAL_TABLES: dict[str, tuple[Signal, ...]] = {"lola": LOLA_SIGNALS, "hume": HUME_SIGNALS}


def _controller_step_us(session) -> float:
    tt = getattr(session, "times", None)
    if tt is None or tt.n == 0:
        return float("nan")
    return float(tt.buf[min(tt.n, len(tt.buf)) - 1])


# Signals the session (not the controller) provides: key -> f(session).
SESSION_SOURCES = {"controller_step_us": _controller_step_us}


class Column(NamedTuple):
    """One series of an entity: element `flat` of the flattened value of `key`."""

    key: str
    flat: int
    name: str


@dataclass
class Entity:
    """One rerun entity: a plot (scalar kinds: several columns) or a 2D/tensor item (one foot of one key)."""

    path: str
    kind: Kind
    every: int
    columns: list[Column]
    foot: int | None = None
    event: str = ""


def expand(table: tuple[Signal, ...]) -> tuple[list[Entity], dict[str, tuple[int, ...] | None]]:
    """Entities (rows with the same path merged) and the capture shape of every key. Raises ValueError."""
    ents: dict[str, Entity] = {}
    shapes: dict[str, tuple[int, ...] | None] = {}
    for s in table:
        if s.key in shapes and shapes[s.key] != s.shape:
            raise ValueError(f"signal {s.key}: declared with shapes {shapes[s.key]} and {s.shape}")
        shapes[s.key] = s.shape
        for path, cols, foot in _expand_row(s):
            e = ents.get(path)
            if e is None:
                ents[path] = Entity(path, s.kind, s.every, list(cols), foot, s.event)
            elif e.kind != s.kind or e.every != s.every or s.kind not in SCALAR_KINDS:
                raise ValueError(f"entity {path}: rows of different kinds or rates, or a non-scalar kind twice")
            else:
                e.columns += cols
    return list(ents.values()), shapes


def _expand_row(s: Signal) -> list[tuple[str, list[Column], int | None]]:
    shape = s.shape or ()
    per_foot = "{foot}" in s.path
    if per_foot and (not shape or shape[0] != 2) and s.shape is not None:
        raise ValueError(f"signal {s.key}: path has {{foot}} but shape {s.shape} does not start with 2")
    if s.kind not in SCALAR_KINDS:
        return [(s.path.format(foot=FEET[f]), [Column(s.key, f, "")], f if per_foot else None)
                for f in (range(2) if per_foot else [0])]
    axes = list(shape)
    feet = [(FEET[f], f) for f in range(2)] if per_foot else [("", 0)]
    if per_foot:
        axes.pop(0)
    comps = [("", 0)]
    if "{comp}" in s.path:
        if not axes or axes[0] != len(s.comps):
            raise ValueError(f"signal {s.key}: {len(s.comps)} comps for shape {s.shape}")
        comps = [(c, i) for i, c in enumerate(s.comps)]
        axes.pop(0)
    rest = int(np.prod(axes)) if axes else 1
    names = (s.series,) if isinstance(s.series, str) else tuple(s.series)
    if names == ("",):
        names = (s.key,) if rest == 1 else tuple(f"{s.key}{i}" for i in range(rest))
    if len(names) != rest:
        raise ValueError(f"signal {s.key}: {len(names)} series names for {rest} elements")
    n_comp = len(comps) if "{comp}" in s.path else 1
    out = []
    for fname, f in feet:
        for cname, c in comps:
            base = (f * n_comp + c) * rest
            cols = [Column(s.key, base + r, names[r]) for r in range(rest)]
            out.append((s.path.format(foot=fname, comp=cname), cols, f if per_foot else None))
    return out


def signal_table(robot: str) -> tuple[Signal, ...]:
    if robot not in SIGNAL_TABLES:
        raise ValueError(f"no signal table for robot {robot!r}; known: {', '.join(SIGNAL_TABLES)}")
    return SIGNAL_TABLES[robot]


# ----- capture (control thread) -------------------------------------------------------------------------------
class Batch:
    """Preallocated buffers for up to `cap` ticks: the numeric keys of one tick side by side in one row of a
    (cap, width) float64 array (one contiguous write stream per tick, kind to the sim's caches), the link poses
    every `every3d` ticks, object keys at their decimated ticks, events, parameter edits and board snapshots.

    `num[key]` is a (cap, *shape) view of the key's columns.
    """

    def __init__(self, cap: int, shapes: dict, n_bodies: int, every3d: int):
        self.cap = cap
        widths = {k: int(np.prod(s)) for k, s in shapes.items() if s is not None}
        self.rows = np.full((cap, 2 + sum(widths.values())), np.nan)  # [t, tick, key columns...]
        self.t, self.tick = self.rows[:, 0], self.rows[:, 1]  # [s], [1] (tick stored as float)
        self.num, off = {}, 2
        for k, w in widths.items():
            self.num[k] = self.rows[:, off:off + w].reshape(cap, *shapes[k])
            off += w
        n3 = cap // every3d + 2
        self.t3d = np.zeros(n3)
        self.xpos = np.zeros((n3, n_bodies, 3))  # world frame [m]
        self.xquat = np.zeros((n3, n_bodies, 4))  # w, x, y, z
        self.obj = {k: np.empty(cap, dtype=object) for k, s in shapes.items() if s is None}
        self.reset()

    def reset(self) -> None:
        self.n = self.n3d = 0
        self.events: list[tuple[float, str, str]] = []
        self.params: list[tuple[float, str, float, float]] = []
        self.boards: list[tuple[float, list[dict]]] = []
        for a in self.obj.values():
            a[:] = None

    @property
    def empty(self) -> bool:
        return not (self.n or self.n3d or self.events or self.params or self.boards)

    def message(self, seen: set[str]) -> dict:
        """Everything but the numeric arrays (small, picklable): counts, object rows, events, edits, boards."""
        return {"n": self.n, "n3d": self.n3d, "seen": sorted(seen),
                "obj": {k: [(r, a[r]) for r in range(self.n) if a[r] is not None]
                        for k, a in self.obj.items() if k in seen},
                "events": list(self.events), "params": list(self.params), "boards": list(self.boards)}

    def payload(self, seen: set[str]) -> dict:
        """The writer's input: `message()` plus copies of the filled part of the numeric arrays."""
        msg = self.message(seen)
        n, m = msg["n"], msg["n3d"]
        return {**msg, "t": self.t[:n].copy(), "tick": self.tick[:n].astype(np.int64),
                "num": {k: self.num[k][:n].copy() for k in msg["seen"] if k in self.num},
                "t3d": self.t3d[:m].copy(), "xpos": self.xpos[:m].copy(), "xquat": self.xquat[:m].copy()}


def _snapshot(v):
    """A deep copy of nested lists/arrays (object signals may be mutated by the controller)."""
    if isinstance(v, np.ndarray):
        return v.copy()
    if isinstance(v, (list, tuple)):
        return [_snapshot(x) for x in v]
    return v


def foot_view(xy: np.ndarray) -> np.ndarray:
    """Foot-frame (x forward, y left) -> 2D view coordinates, toe up: (u, v) = (-y, -x). (..., 2)"""
    xy = np.asarray(xy, dtype=float)
    return np.stack([-xy[..., 1], -xy[..., 0]], axis=-1)


class Telemetry:
    """Session observer: copies the signal table, link poses, boards and events of every tick into batches.

    Every `flush_period_s` of wall time (or when a batch is full) the batch goes to `sink.submit(batch,
    telemetry)`, which must return at once and hand the batch back later with `telemetry.release(batch)`.
    The sink of a recording is app.recording.Recorder: a writer process does the rerun/MCAP work
    (StreamWriter), so the control loop pays only for the copies here (about 13 us a tick).

    Args:
        session: a LolaSession/HumeSession (controller.signals, sim, terrain, events, params).
        sink: receives full batches (see above).
        table: signal table; default `SIGNAL_TABLES[session.robot]`.
        flush_period_s: wall time between batches in [s] (50-100 ms).
        capacity: ticks per batch (a full batch is sent at once).
        every3d: capture the link poses every n-th tick.
    """

    def __init__(self, session, sink, table: tuple[Signal, ...] | None = None, flush_period_s: float = 0.1,
                 capacity: int = 256, every3d: int = 10):
        self.sink = sink
        self.table = table if table is not None else signal_table(session.robot)
        entities, self.shapes = expand(self.table)
        self.defaults = {s.key: s.default for s in self.table if s.default is not None}
        self.obj_every = {k: min(e.every for e in entities if e.columns[0].key == k)
                          for k, s in self.shapes.items() if s is None}
        self.period, self.capacity, self.every3d = flush_period_s, capacity, every3d
        self.geometry = RobotGeometry(session.sim.model)
        self.seen: set[str] = set(self.defaults)
        self.warned: set[str] = set()
        self.pending = [k for k in self.shapes if k not in self.seen]
        self.capture_s = 0.0
        self._tick = 0
        self._n_events = len(session.events)
        self._n_hist = len(session.params.history)
        self._free: queue.SimpleQueue = queue.SimpleQueue()
        self._bind(self._new_batch())
        self._batch.boards.append((session.t, [b.as_dict() for b in session.terrain.boards]))
        self._boards_last = self._batch.boards[-1][1]
        self._last_flush = time.perf_counter()
        self._closed = False
        self._lock = threading.Lock()  # close() may come from another thread than the ticking one

    def _new_batch(self) -> Batch:
        return Batch(self.capacity, self.shapes, len(self.geometry.body_ids), self.every3d)

    def _bind(self, b: Batch) -> None:
        self._batch = b
        self._fast = [(k, b.num[k], self.defaults.get(k, np.nan)) for k in self.shapes
                      if k in self.seen and k in b.num and k not in SESSION_SOURCES]
        self._sess = [(k, b.num[k], SESSION_SOURCES[k]) for k in self.shapes if k in SESSION_SOURCES]
        self._obj = [(k, b.obj[k], self.obj_every[k]) for k in b.obj if k in self.seen]

    def _adopt(self, key: str, value, i: int) -> None:
        """First sight of a key: check its shape, then capture it from now on."""
        self.pending.remove(key)
        shape = self.shapes[key]
        if shape is not None:
            arr = np.asarray(value)
            if arr.shape != shape or arr.dtype.kind not in "biuf":
                self._warn(key, value)
                return
            self._batch.num[key][:i] = np.nan
        self.seen.add(key)
        self._bind(self._batch)

    def _warn(self, key: str, value) -> None:
        if key not in self.warned:
            self.warned.add(key)
            arr = np.asarray(value, dtype=object) if value is not None else None
            got = "absent" if arr is None else f"shape {arr.shape}"
            print(f"footlab: telemetry: signal {key!r} is {got}, the table declares {self.shapes[key]}; "
                  f"not logged while it differs", file=sys.stderr)

    def __call__(self, session) -> None:
        with self._lock:
            if not self._closed:
                self._capture(session)

    def _capture(self, session) -> None:
        t0 = time.perf_counter()
        sig = session.controller.signals
        b, i, tick = self._batch, self._batch.n, self._tick
        if self.pending:
            for key in list(self.pending):
                if key in sig or key in SESSION_SOURCES:
                    self._adopt(key, sig[key] if key in sig else 0.0, i)
        b.t[i] = sig.get("t", session.t)
        b.tick[i] = tick
        for key, buf, fill in self._fast:
            try:
                buf[i] = sig.get(key, fill)
            except (ValueError, TypeError):  # the value changed shape or type: a gap, and one warning
                buf[i] = np.nan
                self._warn(key, sig.get(key))
        for key, buf, fn in self._sess:
            buf[i] = fn(session)
        for key, arr, every in self._obj:
            if tick % every == 0:
                arr[i] = _snapshot(sig.get(key))
        if tick % self.every3d == 0:
            self._capture_3d(session, b)
        self._capture_events(session, b, tick)
        b.n = i + 1
        self._tick = tick + 1
        now = time.perf_counter()
        if b.n >= b.cap or now - self._last_flush >= self.period:
            self._submit(now)
        self.capture_s += time.perf_counter() - t0

    def _capture_3d(self, session, b: Batch) -> None:
        d, j = session.sim.data, b.n3d
        if j >= len(b.t3d):
            return
        np.take(d.xpos, self.geometry.body_ids, axis=0, out=b.xpos[j])
        np.take(d.xquat, self.geometry.body_ids, axis=0, out=b.xquat[j])
        b.t3d[j] = d.time
        b.n3d = j + 1

    def _capture_events(self, session, b: Batch, tick: int) -> None:
        ev = session.events
        board_t = None
        if len(ev) != self._n_events:
            new = ev[self._n_events:]
            b.events.extend(new)
            self._n_events = len(ev)
            board_t = min((t for t, k, _ in new if k == "board"), default=None)
        hist = session.params.history
        if len(hist) != self._n_hist:
            b.params.extend(hist[self._n_hist:])
            self._n_hist = len(hist)
        if board_t is not None or tick % 100 == 0:
            snap = [bd.as_dict() for bd in session.terrain.boards]
            if snap != self._boards_last:  # stamped with the time of the edit when an event names it
                b.boards.append((session.t if board_t is None else board_t, snap))
                self._boards_last = snap

    def _submit(self, now: float) -> None:
        self.sink.submit(self._batch, self)
        try:
            b = self._free.get_nowait()
        except queue.Empty:
            b = self._new_batch()
        b.reset()
        self._bind(b)
        self._last_flush = now

    def release(self, b: Batch) -> None:
        """The sink is done with `b` (any thread)."""
        self._free.put(b)

    def close(self) -> None:
        """Hand the last partial batch to the sink; later ticks are ignored (any thread)."""
        with self._lock:
            if self._closed:
                return
            self._closed = True
            if not self._batch.empty:
                self.sink.submit(self._batch, self)

    def static_info(self, session) -> dict:
        """What the writer needs once: the table, meshes, body paths, 2D foot geometry (picklable)."""
        ctrl = session.controller
        layout, sole = getattr(ctrl, "layout", None), getattr(ctrl, "sole_half", None)
        return {"table": self.table, "meshes": self.geometry.meshes, "body_paths": self.geometry.body_paths,
                "pads": None if layout is None else (np.asarray(layout.centres), np.asarray(layout.half_sizes)),
                "sole_half": None if sole is None else tuple(float(x) for x in sole)}


# ----- rerun side (writer process) ----------------------------------------------------------------------------
def thin_flat_runs(data: np.ndarray, prev: np.ndarray | None) -> np.ndarray:
    """Rows to keep of (n, k) `data`: all but the interior of runs of identical rows (NaN equals NaN).

    Dropping a row equal to both neighbours changes neither a line plot (linear or step) nor any latest-at
    value, so codes, switches, blending factors and other piecewise-constant series cost a few rows instead of
    1000 a second. `prev` is the last row of the previous batch (None at the start). The last row is kept.
    """
    n = len(data)
    same = (data[1:] == data[:-1]) | (np.isnan(data[1:]) & np.isnan(data[:-1]))
    eq_prev = np.empty(n, bool)
    eq_prev[1:] = same.all(axis=1)
    eq_prev[0] = prev is not None and bool(((data[0] == prev) | (np.isnan(data[0]) & np.isnan(prev))).all())
    eq_next = np.zeros(n, bool)
    eq_next[:-1] = eq_prev[1:]
    return ~(eq_prev & eq_next)


class StreamWriter:
    """Turns batch payloads into rerun chunks: one chunk per entity and batch (and MCAP messages).

    Args:
        rec: the recording stream (its sinks: file, gRPC server).
        static: `Telemetry.static_info()`.
        mcap: an app.mcap_writer.McapWriter or None.
    """

    def __init__(self, rec: rr.RecordingStream, static: dict, mcap=None):
        self.rec, self.mcap = rec, mcap
        self.entities, self.shapes = expand(static["table"])
        self.scalar_entities = [e for e in self.entities if e.kind in SCALAR_KINDS]
        self.other_entities = [e for e in self.entities if e.kind not in SCALAR_KINDS]
        self.body_paths = static["body_paths"]
        self.out = ChunkSender(rec)
        self._named: dict[str, tuple] = {}
        self._last: dict[str, np.ndarray] = {}
        self._session_events: dict[str, bool] = {}
        self._boards_logged: dict[str, dict] = {}
        self.log_static(static)

    def columns(self, e: Entity, p: dict) -> tuple[np.ndarray | None, tuple[str, ...]]:
        """(n, k) values of the entity's columns present in payload `p`, and their names (None if none)."""
        cols = [c for c in e.columns if c.key in p["num"]]
        if not cols:
            return None, ()
        n = p["n"]
        data = np.empty((n, len(cols)))
        for j, c in enumerate(cols):
            data[:, j] = p["num"][c.key].reshape(n, -1)[:, c.flat]
        return data, tuple(c.name for c in cols)

    def write(self, p: dict) -> None:
        n, rec, out = p["n"], self.rec, self.out
        if n:
            for e in self.scalar_entities:
                data, names = self.columns(e, p)
                if data is None:
                    continue
                if self._named.get(e.path) != names:
                    mode = "StepAfter" if e.kind == "step" else "Linear"
                    rec.log(e.path, rr.SeriesLines(names=list(names), interpolation_mode=mode), static=True)
                    self._named[e.path] = names
                    self._last.pop(e.path, None)
                prev = self._last.get(e.path)
                keep = thin_flat_runs(data, prev)
                if e.event and not self._session_events.get(e.event):
                    self._edge_events(e, p["t"], data, prev, names)
                self._last[e.path] = data[-1].copy()
                out.scalars(e.path, out.time(p["t"][keep]), data[keep])
            for e in self.other_entities:
                key = e.columns[0].key
                if key in p["num"] or key in p["obj"]:
                    self._write_other(e, p)
        if p["n3d"]:
            t3 = out.time(p["t3d"])
            for j, path in enumerate(self.body_paths):
                out.transforms(path, t3, p["xpos"][:, j], p["xquat"][:, j][:, [1, 2, 3, 0]])
        self._write_events(p)
        if self.mcap is not None:
            self.mcap.write_payload(self, p)

    def _edge_events(self, e: Entity, t: np.ndarray, data: np.ndarray, prev: np.ndarray | None, names) -> None:
        """TextLogs at the rising edges of the entity's series (Signal.event)."""
        before = np.vstack([np.zeros((1, data.shape[1])) if prev is None else prev[None], data[:-1]])
        on = (np.nan_to_num(data) != 0) & (np.nan_to_num(before) == 0)
        where = e.path.split("/")[1] if e.path.startswith("feet/") else ""
        for i, j in zip(*np.nonzero(on)):
            self.rec.set_time(TIMELINE, duration=float(t[i]))
            text = f"{e.event.replace('_', ' ')}: {where + ' foot ' if where else ''}{names[j]}"
            self.rec.log(f"events/{e.event}", rr.TextLog(text, level="INFO"))
            if self.mcap is not None:
                self.mcap.log(float(t[i]), e.event, text)

    def _write_other(self, e: Entity, p: dict) -> None:
        key, f = e.columns[0].key, e.columns[0].flat
        if e.kind == "lines2d":
            rows_vals = [(r, v) for r, v in p["obj"].get(key, []) if p["tick"][r] % e.every == 0]
            rows = np.array([r for r, _ in rows_vals], np.int64)
        else:
            rows = np.flatnonzero(p["tick"] % e.every == 0)
        if not len(rows):
            return
        out = self.out
        t = out.time(p["t"][rows])
        if e.kind == "tensor":
            out.send(e.path, t, dict([tensor_column(p["num"][key][rows, f]).pair()]))
        elif e.kind == "points2d":  # foot frame (toe up), or a phase portrait (x right, x-dot up)
            v = p["num"][key][rows, f] if e.foot is not None else p["num"][key][rows]
            ok = np.isfinite(v).all(axis=1)
            uv = foot_view(v[ok]) if e.foot is not None else v[ok] * [1.0, -1.0]
            out.points2d(e.path, t, uv.reshape(-1, 2), ok.astype(np.int64))
        elif e.kind == "pads2d":
            closed = p["num"][key][rows, f] > 0.5  # (m, 4)
            out.colors2d(e.path, t, np.where(closed, 0x2CA02CFF, 0xD9D9D9FF).astype(np.uint32).ravel(),
                         np.full(len(rows), closed.shape[1], np.int64))
        elif e.kind == "lines2d":
            strips, lengths = [], []
            for _, v in rows_vals:
                segs = [] if v is None or len(v) <= f or v[f] is None else list(v[f])
                strips += [foot_view(np.asarray(sg, float).reshape(-1, 2)) for sg in segs]
                lengths.append(len(segs))
            out.strips2d(e.path, t, strips, np.array(lengths, np.int64))

    def _write_events(self, p: dict) -> None:
        import json

        rec = self.rec
        for t, kind, text in p["events"]:
            if kind == "param":
                continue  # logged from the parameter history, with the old value
            self._session_events[kind] = True
            rec.set_time(TIMELINE, duration=float(t))
            level = "ERROR" if kind in ("fall", "sim_diverged") else "INFO"
            rec.log(f"events/{kind}", rr.TextLog(f"{kind}: {text}", level=level))
        for t, name, old, new in p["params"]:
            rec.set_time(TIMELINE, duration=float(t))
            rec.log("events/param", rr.TextLog(f"{name}: {old:g} -> {new:g}", level="INFO"))
            rec.log("meta/param_change", rr.TextDocument(json.dumps(
                {"t": t, "name": name, "old": old, "new": new})))
        for t, boards in p["boards"]:
            rec.set_time(TIMELINE, duration=float(t))
            names = {d["name"] for d in boards}
            for d in boards:
                if self._boards_logged.get(d["name"]) != d:
                    self._boards_logged[d["name"]] = d
                    self.log_board(d)
                    rec.log("meta/board", rr.TextDocument(json.dumps({"t": t, **d})))
            for gone in set(self._boards_logged) - names:
                rec.log(f"world/boards/{gone}", rr.Clear(recursive=True))
                del self._boards_logged[gone]

    def log_static(self, static: dict) -> None:
        """The robot meshes, the floor and the 2D foot outlines: once, static."""
        rec = self.rec
        rec.log("world", rr.ViewCoordinates.RIGHT_HAND_Z_UP, static=True)
        for m in static["meshes"]:
            rec.log(m.path, rr.Mesh3D(vertex_positions=m.vertices, triangle_indices=m.faces,
                                      vertex_normals=m.normals, vertex_colors=m.colors), static=True)
        # No floor mesh: the 3D view's own grid is the floor, and the camera frames the robot, not 40 m of floor.
        for foot in FEET:
            if static["sole_half"] is not None:
                hx, hy = static["sole_half"]
                corners = np.array([[hx, hy], [hx, -hy], [-hx, -hy], [-hx, hy], [hx, hy]])
                rec.log(f"feet/{foot}/sole/outline", rr.LineStrips2D([foot_view(corners)],
                                                                     colors=[0x606060FF]), static=True)
            if static["pads"] is not None:
                centres, half = static["pads"]
                # Static data would shadow the per-tick colours: only the geometry is static.
                rec.log(f"feet/{foot}/sole/pads", rr.Boxes2D(centers=foot_view(centres), half_sizes=half[:, ::-1]),
                        static=True)

    def log_board(self, d: dict) -> None:
        """A board's mesh and pose at the stream's current time."""
        v, f, nrm = box_mesh(np.array([d["length"], d["width"], d["height"]]) / 2)
        path = f"world/boards/{d['name']}"
        yaw = d.get("yaw", 0.0)
        self.rec.log(path, rr.Transform3D(translation=[d["x"], d["y"], d.get("z0", 0.0) + d["height"] / 2],
                                          quaternion=[0.0, 0.0, np.sin(yaw / 2), np.cos(yaw / 2)]))
        self.rec.log(path, rr.Mesh3D(vertex_positions=v, triangle_indices=f, vertex_normals=nrm,
                                     albedo_factor=[0.76, 0.6, 0.42, 1.0]))


class _TimeColumn:
    """A ready Arrow duration array posing as an `rr.TimeColumn`."""

    def __init__(self, array):
        self.array = array

    def timeline_name(self) -> str:
        return TIMELINE

    def as_arrow_array(self):
        return self.array


class ChunkSender:
    """Sends prebuilt Arrow columns, one chunk per entity and batch.

    `rr.send_columns` spends about 90 us of Python per call converting and checking its inputs; the flush
    thread builds the Arrow arrays itself (one time column per batch, shared by all entities) and hands them
    to rerun's native `send_arrow_chunk` (rerun-sdk 0.41.x), or to `rr.send_columns` if that is missing.
    """

    def __init__(self, rec: rr.RecordingStream):
        import pyarrow as pa

        self.pa, self.rec = pa, rec
        sc = next(iter(rr.Scalars.columns(scalars=np.zeros((1, 1)))))
        tr, qu = rr.Transform3D.columns(translation=np.zeros((1, 3)), quaternion=np.array([[0.0, 0, 0, 1]]))
        self.d_scalars, self.d_trans, self.d_quat = (c.component_descriptor() for c in (sc, tr, qu))
        self.t_trans, self.t_quat = tr.as_arrow_array().type, qu.as_arrow_array().type
        pos = next(iter(rr.Points2D.columns(positions=np.zeros((1, 2)))))
        col = next(iter(rr.Boxes2D.columns(colors=np.zeros(1, np.uint32))))
        strips = next(iter(rr.LineStrips2D.columns(strips=[np.zeros((2, 2))])))
        self.d_pos, self.t_pos = pos.component_descriptor(), pos.as_arrow_array().type
        self.d_col, self.t_col = col.component_descriptor(), col.as_arrow_array().type
        self.d_strips, self.t_strips = strips.component_descriptor(), strips.as_arrow_array().type
        try:
            from rerun import bindings

            self._native, self._send = rec.to_native(), bindings.send_arrow_chunk
        except (ImportError, AttributeError):
            self._native = self._send = None

    def time(self, t_s: np.ndarray):
        """Sim times in [s] as a duration[ns] array (rounded to the nearest ns), built from the raw buffer."""
        ns = np.ascontiguousarray(np.round(np.asarray(t_s) * 1e9).astype(np.int64))
        return self.pa.Array.from_buffers(self.pa.duration("ns"), len(ns), [None, self.pa.py_buffer(ns)])

    def send(self, path: str, t, components: dict) -> None:
        if self._send is not None:
            self._send(path, timelines={TIMELINE: t}, components=components, recording=self._native)
        else:
            self.rec.send_columns(path, indexes=[_TimeColumn(t)], columns=[  # lists: one per row
                rr.ComponentColumn(d, _ArrowBatch(a.flatten(), d), offsets=np.asarray(a.offsets, np.int32))
                for d, a in components.items()])

    def _lists(self, values, n: int, k: int, typ=None):
        """n lists of k items each from the flat Arrow array `values`."""
        pa = self.pa
        offsets = pa.array(np.arange(n + 1, dtype=np.int32) * k)
        return pa.ListArray.from_arrays(offsets, values) if typ is None else \
            pa.ListArray.from_arrays(offsets, values, type=typ)

    def scalars(self, path: str, t, data: np.ndarray) -> None:
        """(n, k) values: k series of one entity."""
        n, k = data.shape
        self.send(path, t, {self.d_scalars: self._lists(self.pa.array(data.reshape(-1)), n, k)})

    def _fsl(self, values: np.ndarray, typ):
        """A fixed-size-list array of float32 rows from (m, k) values."""
        return self.pa.FixedSizeListArray.from_arrays(self.pa.array(values.astype(np.float32).reshape(-1)), type=typ)

    def _offsets(self, lengths: np.ndarray):
        return self.pa.array(np.concatenate([[0], np.cumsum(lengths)]).astype(np.int32))

    def points2d(self, path: str, t, uv: np.ndarray, lengths: np.ndarray) -> None:
        """Positions (sum(lengths), 2), `lengths[i]` of them at time i (0 clears the entity there)."""
        fsl = self._fsl(uv, self.t_pos.value_type)
        self.send(path, t, {self.d_pos: self.pa.ListArray.from_arrays(self._offsets(lengths), fsl, type=self.t_pos)})

    def colors2d(self, path: str, t, rgba: np.ndarray, lengths: np.ndarray) -> None:
        arr = self.pa.array(rgba, self.pa.uint32())
        self.send(path, t, {self.d_col: self.pa.ListArray.from_arrays(self._offsets(lengths), arr, type=self.t_col)})

    def strips2d(self, path: str, t, strips: list[np.ndarray], lengths: np.ndarray) -> None:
        """`lengths[i]` line strips at time i, each (k, 2)."""
        pa = self.pa
        inner_t = self.t_strips.value_type
        pts = np.concatenate(strips) if strips else np.zeros((0, 2))
        inner = pa.ListArray.from_arrays(self._offsets(np.array([len(s) for s in strips], np.int64)),
                                         self._fsl(pts, inner_t.value_type), type=inner_t)
        self.send(path, t, {self.d_strips: pa.ListArray.from_arrays(self._offsets(lengths), inner,
                                                                    type=self.t_strips)})

    def transforms(self, path: str, t, xyz: np.ndarray, quat_xyzw: np.ndarray) -> None:
        pa = self.pa
        tr = pa.FixedSizeListArray.from_arrays(pa.array(xyz.astype(np.float32).reshape(-1)),
                                               type=self.t_trans.value_type)
        qu = pa.FixedSizeListArray.from_arrays(pa.array(quat_xyzw.astype(np.float32).reshape(-1)),
                                               type=self.t_quat.value_type)
        self.send(path, t, {self.d_trans: self._lists(tr, len(xyz), 1, self.t_trans),
                              self.d_quat: self._lists(qu, len(xyz), 1, self.t_quat)})


class _ArrowBatch:
    """A ready Arrow array posing as a component batch, for `rr.ComponentColumn`."""

    def __init__(self, array, descriptor):
        self.array, self.descriptor = array, descriptor

    def as_arrow_array(self):
        return self.array

    def component_descriptor(self):
        return self.descriptor

    def pair(self) -> tuple:
        return self.descriptor, self.array


_TENSOR: dict = {}


def _tensor_parts() -> dict:
    """Arrow type pieces of `Tensor:data`, built once (the empty union children are shared by all batches)."""
    import pyarrow as pa

    if not _TENSOR:
        proto = next(iter(rr.Tensor(np.zeros((1, 1)), dim_names=["a", "b"]).as_component_batches()))
        typ = proto.as_arrow_array().type
        ut = typ.field(2).type
        f64 = [i for i in range(ut.num_fields) if ut.field(i).name == "F64"][0]
        _TENSOR.update(desc=proto.component_descriptor(), typ=typ, ut=ut, f64=f64,
                       empty=[pa.array([], type=ut.field(i).type) for i in range(ut.num_fields)])
    return _TENSOR


def tensor_column(values: np.ndarray, dim_names: tuple[str, ...] = ("row", "col")) -> _ArrowBatch:
    """A `Tensor:data` column (one tensor per row) of n float64 tensors (n, *shape), built in Arrow directly.

    `rr.Tensor` does not batch (one `rr.log` per tensor costs about 1.3 ms); this builds the same Arrow type
    for a whole batch.
    """
    import pyarrow as pa

    tp = _tensor_parts()
    typ, ut, f64 = tp["typ"], tp["ut"], tp["f64"]
    n, shape = len(values), values.shape[1:]
    k, size = len(shape), int(np.prod(shape))
    f_shape, f_names, f_buf = typ.field(0), typ.field(1), typ.field(2)
    offs = lambda m: pa.array(np.arange(n + 1, dtype=np.int32) * m)  # noqa: E731
    shp = pa.ListArray.from_arrays(offs(k), pa.array(np.tile(np.array(shape, np.uint64), n)), type=f_shape.type)
    names = pa.ListArray.from_arrays(offs(k), pa.array(list(dim_names) * n, pa.string()), type=f_names.type)
    children = list(tp["empty"])
    children[f64] = pa.ListArray.from_arrays(offs(size), pa.array(values.reshape(-1), pa.float64()),
                                             type=ut.field(f64).type)
    buf = pa.UnionArray.from_buffers(ut, n, [None, pa.py_buffer(np.full(n, ut.type_codes[f64], np.int8).tobytes()),
                                             pa.py_buffer(np.arange(n, dtype=np.int32).tobytes())], children=children)
    data = pa.StructArray.from_arrays([shp, names, buf], fields=[f_shape, f_names, f_buf])
    return _ArrowBatch(pa.ListArray.from_arrays(pa.array(np.arange(n + 1, dtype=np.int32)), data), tp["desc"])


# ----- geometry: the robot's links as meshes (app.meshes does the geoms) --------------------------------------
class Mesh(NamedTuple):
    """One link's shown geoms merged into one mesh, in the link (body) frame.

    vertices/normals (n, 3) float32, faces (m, 3) uint32, colors (n, 4) uint8 RGBA.
    """

    path: str
    body: int
    vertices: np.ndarray
    faces: np.ndarray
    normals: np.ndarray
    colors: np.ndarray


def flat_shaded(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, faces, normals) with one vertex per face corner and the face normal: sharp edges (boxes)."""
    v = np.asarray(v, float)[np.asarray(f)].reshape(-1, 3)
    n = np.cross(v[1::3] - v[0::3], v[2::3] - v[0::3])
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return v.astype(np.float32), np.arange(len(v), dtype=np.uint32).reshape(-1, 3), \
        np.repeat(n, 3, axis=0).astype(np.float32)


def smooth_shaded(v: np.ndarray, f: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(vertices, faces, area-weighted vertex normals): round surfaces (capsules, spheres, meshes)."""
    v, f = np.asarray(v, float), np.asarray(f, np.int64)
    n = np.zeros_like(v)
    fn = np.cross(v[f[:, 1]] - v[f[:, 0]], v[f[:, 2]] - v[f[:, 0]])
    for k in range(3):
        np.add.at(n, f[:, k], fn)
    n /= np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-12)
    return v.astype(np.float32), f.astype(np.uint32), n.astype(np.float32)


def box_mesh(half: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A centred box with half sizes `half` (3,) [m], flat shaded: (vertices, faces, normals)."""
    import mujoco

    from app import meshes

    return flat_shaded(*meshes.primitive(mujoco.mjtGeom.mjGEOM_BOX, np.asarray(half, float)))


class RobotGeometry:
    """The robot's links that carry shown geoms (groups 0-2, not the world body), one merged mesh per link.

    Attributes:
        body_ids: (nb,) MuJoCo body ids whose world poses are logged.
        body_paths: entity path per link, "world/robot/<body name>".
        meshes: one `Mesh` per link, entity "world/robot/<body>/mesh".
    """

    def __init__(self, model):
        import mujoco

        from app import meshes

        by_body: dict[int, list[int]] = {}
        for g in meshes.shown_geoms(model):
            b = int(model.geom_bodyid[g])
            if b != 0:
                by_body.setdefault(b, []).append(g)
        self.body_ids = np.array(sorted(by_body), dtype=np.int64)
        self.body_paths = [f"world/robot/{model.body(b).name or f'body{b}'}" for b in self.body_ids]
        self.meshes: list[Mesh] = []
        for b, path in zip(self.body_ids, self.body_paths):
            vs, fs, ns, cs, n0 = [], [], [], [], 0
            for g in by_body[int(b)]:
                shade = flat_shaded if model.geom_type[g] == mujoco.mjtGeom.mjGEOM_BOX else smooth_shaded
                v, f, nrm = shade(*meshes.geom_in_body(model, g))
                vs.append(v)
                fs.append(f + n0)
                ns.append(nrm)
                cs.append(np.tile(np.round(meshes.geom_rgba(model, g) * 255).astype(np.uint8), (len(v), 1)))
                n0 += len(v)
            self.meshes.append(Mesh(f"{path}/mesh", int(b), np.concatenate(vs), np.concatenate(fs),
                                    np.concatenate(ns), np.concatenate(cs)))


# ----- live view (footlab serve) ------------------------------------------------------------------------------
def start_live_viewer(session=None, grpc_port: int = 9876, web_port: int = 9090, record: bool = True,
                      mcap: bool = False):
    """Serve the rerun web viewer on 127.0.0.1:web_port, fed from a loopback gRPC proxy on grpc_port, and
    stream `session` to it (and to recordings/ unless `record` is False), with the scenario's blueprint.

    Returns an app.recording.LiveViewer: `.url` is the page to open or embed; `.attach(new_session)` switches
    to a new session (use it as a workbench session hook); `.close()` ends the recording and the viewer.
    """
    from app.recording import LiveViewer

    lv = LiveViewer(grpc_port, web_port, record, mcap)
    if session is not None:
        try:
            lv.attach(session)
        except Exception:
            lv.close()
            raise
    return lv
