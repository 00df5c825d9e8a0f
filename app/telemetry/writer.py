"""The rerun side (writer process): `StreamWriter` turns batch payloads into rerun chunks and MCAP messages.

One chunk per entity and batch (Arrow built directly by `app.telemetry.chunks.ChunkSender`); flat runs of
piecewise-constant series are thinned (`thin_flat_runs`). Entities: torso/incl/{frontal,sagittal}, torso/...,
feet/{left,right}/..., com/..., gait/phase, timing/controller_step, world/robot/<link> (+ /mesh),
world/boards/<name>, events/<kind>. Time line "t": sim time (duration).
"""
from __future__ import annotations

import numpy as np
import rerun as rr

from app.telemetry.chunks import ChunkSender, tensor_column
from app.telemetry.geometry import box_mesh
from app.telemetry.signals import FEET, SCALAR_KINDS, TIMELINE, Entity, expand


ERROR_KINDS = ("fall", "sim_diverged", "why")  # event kinds logged at level ERROR (rerun) / 4 (foxglove.Log)
WARN_KINDS = ("late_contact", "foot_on_edge", "at_limit", "foot_slip")  # at WARN / 3; every other kind at INFO / 2


def event_text(kind: str, text: str) -> str:
    """'kind: text', unless the text already opens with the kind's words ('late contact: right foot, ...')."""
    return text if text.startswith(kind.replace("_", " ")) else f"{kind}: {text}"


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


def foot_view(xy: np.ndarray) -> np.ndarray:
    """Foot-frame (x forward, y left) -> 2D view coordinates, toe up: (u, v) = (-y, -x). (..., 2)"""
    xy = np.asarray(xy, dtype=float)
    return np.stack([-xy[..., 1], -xy[..., 0]], axis=-1)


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
        self._session_events: dict[str, bool] = dict.fromkeys(static.get("session_event_kinds", ()), True)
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
            level = "ERROR" if kind in ERROR_KINDS else "WARN" if kind in WARN_KINDS else "INFO"
            rec.log(f"events/{kind}", rr.TextLog(event_text(kind, text), level=level))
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
