"""Capture, in the control thread: the `Telemetry` session observer and the preallocated `Batch` it fills.

Each servo tick `Telemetry` copies the signals that the robot's signal table names from
`session.controller.signals` into numpy buffers (one setitem per key, about 13 us a tick for LOLA's 30 keys),
plus the link poses (every 10th tick), boards and events. Every `flush_period_s` of wall time (100 ms) it hands
the batch to its sink. Keys a table names but the controller does not expose are skipped; keys it exposes but
no table names are ignored; a value whose shape differs from the table's is not logged (one warning).

See also: `app.telemetry.writer` (what the writer process makes of a batch), `app.recording` (the sink).
"""
from __future__ import annotations

import queue
import sys
import threading
import time

import numpy as np

from app.telemetry.geometry import RobotGeometry
from app.telemetry.signals import SESSION_SOURCES, Signal, expand, signal_table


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
        self._session = session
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
            if self._session is not None:  # events written after this observer's last tick (a fall's `why`)
                self._capture_events(self._session, self._batch, self._tick)
            if not self._batch.empty:
                self.sink.submit(self._batch, self)

    def static_info(self, session) -> dict:
        """What the writer needs once: the table, meshes, body paths, 2D foot geometry (picklable)."""
        ctrl = session.controller
        layout, sole = getattr(ctrl, "layout", None), getattr(ctrl, "sole_half", None)
        return {"table": self.table, "meshes": self.geometry.meshes, "body_paths": self.geometry.body_paths,
                "pads": None if layout is None else (np.asarray(layout.centres), np.asarray(layout.half_sizes)),
                "sole_half": None if sole is None else tuple(float(x) for x in sole),
                # event kinds the session writes itself (app.diagnosis_events): the writer then logs no rising-edge
                # event of the same kind from the signals, which would say the same thing twice
                "session_event_kinds": tuple(getattr(session, "event_kinds", ()))}
