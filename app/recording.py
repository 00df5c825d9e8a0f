"""Recordings: `recordings/<time>-<robot>-<scenario>-<variant>.rrd`, their metadata, and reading them back.

A recording holds, besides the telemetry (app.telemetry), everything needed to rerun it:
- `meta/run` (static, JSON): robot, scenario, variant, seed, duration, model hash, the full parameter set at
  start, the boards at start, format version, command line;
- `meta/param_change` (at each change's sim time, JSON): name, old, new;
- `meta/board` (at each board added or moved, JSON): the board;
- `meta/result` (static, JSON, when the run ended cleanly or was interrupted): the run's own result.

`footlab run --from-recording FILE` rebuilds the session from `meta/run` and replays the parameter changes and
the added boards at their recorded times (`session_from_recording`).

See also: app.telemetry (the signals), app.mcap_writer (the MCAP twin), app.replay (scrubbing).
"""
from __future__ import annotations

import json
import sys
import time
import uuid
import warnings
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np
import rerun as rr

from app.telemetry import Telemetry

RECORDINGS_DIR = Path(__file__).resolve().parents[1] / "recordings"
APP_ID = "footlab"
FORMAT_VERSION = 1


class RecordingError(ValueError):
    """A recording file is missing, truncated, corrupt or not a Footlab recording (one-line message)."""


@dataclass
class RunMeta:
    """What `meta/run` holds. params: every parameter value at start; boards: Board.as_dict() at start."""

    robot: str
    scenario: str
    variant: str
    seed: int
    duration: float
    model_hash: str
    params: dict[str, float]
    boards: list[dict] = field(default_factory=list)
    created: str = ""
    argv: list[str] = field(default_factory=list)
    format: int = FORMAT_VERSION

    @classmethod
    def of(cls, session) -> "RunMeta":
        return cls(session.robot, session.scenario.name, session.variant, int(session.seed), float(session.duration),
                   str(session.model_hash), dict(session.params.values), [b.as_dict() for b in session.terrain.boards],
                   time.strftime("%Y-%m-%dT%H:%M:%S%z"), list(sys.argv))

    def to_json(self) -> str:
        return json.dumps(asdict(self))


def recording_path(session, root: Path | None = None, suffix: str = ".rrd", when: float | None = None) -> Path:
    """A new file `<root>/<YYYYmmdd-HHMMSS>-<robot>-<scenario>-<variant>.rrd` (a -2, -3 ... suffix if taken)."""
    root = Path(root) if root is not None else RECORDINGS_DIR
    root.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(when))
    base = f"{stamp}-{session.robot}-{session.scenario.name}-{session.variant}"
    p, k = root / f"{base}{suffix}", 2
    while p.exists() or p.with_suffix(".mcap").exists():
        p, k = root / f"{base}-{k}{suffix}", k + 1
    return p


class Recorder:
    """One session's rerun stream: file sink (and a loopback gRPC server for live view), metadata, telemetry.

    Args:
        session: the session to record; the telemetry observer is appended to `session.observers`.
        path: the .rrd file, or None (live only).
        mcap: also write `path` with suffix .mcap.
        grpc_port: also serve the stream on rerun+http://127.0.0.1:<port>/proxy.
        blueprint: default: layouts.blueprint_for(robot, scenario).
        telemetry: keyword arguments for `Telemetry` (flush period, capacity, every3d).
    """

    def __init__(self, session, path: Path | None, mcap: bool = False, grpc_port: int | None = None,
                 blueprint=None, **telemetry):
        from layouts import blueprint_for

        self.session, self.path = session, Path(path) if path is not None else None
        self.mcap_path = self.path.with_suffix(".mcap") if mcap and self.path is not None else None
        self.meta = RunMeta.of(session)
        self.rec = rr.RecordingStream(APP_ID, recording_id=str(uuid.uuid4()))
        sinks: list = []
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            sinks.append(rr.FileSink(str(self.path)))
        self.grpc_uri = ""
        if grpc_port is not None:
            server = rr.GrpcServerSink(bind_ip="127.0.0.1", port=int(grpc_port))
            self.grpc_uri = f"rerun+http://127.0.0.1:{int(grpc_port)}/proxy"
            sinks.append(server)
        bp = blueprint if blueprint is not None else blueprint_for(session.robot, session.scenario.name,
                                                                   getattr(session.scenario, "layout", None))
        self.rec.set_sinks(*sinks, default_blueprint=bp)
        self.rec.set_log_tick_enabled(False)
        self.rec.set_log_time_enabled(False)
        self.rec.send_recording_name(f"{session.robot} {session.scenario.name} [{session.variant}]")
        self.rec.log("meta/run", rr.TextDocument(self.meta.to_json()), static=True)
        writer = None
        if self.mcap_path is not None:
            from app.mcap_writer import McapWriter

            writer = McapWriter(self.mcap_path, self.meta)
        self.telemetry = Telemetry(session, self.rec, mcap=writer, **telemetry)
        session.observers.append(self.telemetry)
        self.closed = False

    def close(self, result: dict | None = None) -> None:
        """Flush everything, store the result, write the file footer. Safe to call twice."""
        if self.closed:
            return
        self.closed = True
        if self.telemetry in self.session.observers:
            self.session.observers.remove(self.telemetry)
        self.telemetry.close()
        if result is not None:
            self.rec.log("meta/result", rr.TextDocument(json.dumps(result, default=float)), static=True)
        self.rec.flush(timeout_sec=30.0)
        self.rec.disconnect()


# ----- reading back ------------------------------------------------------------------------------------------
@dataclass
class RecordingContents:
    """The metadata of a recording and the extent of its data. t_end: last sim time with data in [s]."""

    path: Path
    meta: RunMeta
    param_changes: list[tuple[float, str, float, float]]
    boards: list[tuple[float, dict]]
    result: dict | None
    t_end: float
    complete: bool


def read_chunks(path: str | Path) -> tuple[list, bool]:
    """All chunks of an .rrd and whether its footer is present. Raises RecordingError (one line)."""
    from rerun.chunk import RrdReader

    p = Path(path)
    if not p.is_file():
        raise RecordingError(f"recording {p}: no such file")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        try:
            chunks = list(RrdReader(str(p)).stream().to_chunks())
        except Exception as e:  # the reader's own message names the byte offset
            reason = str(e).splitlines()[0] if str(e) else type(e).__name__
            reason = reason.replace(f"Failed to read RRD file at {p}: ", "")
            raise RecordingError(f"recording {p} is truncated or corrupt: {reason}") from None
    complete = not any("no footer" in str(w.message) for w in caught)
    return chunks, complete


def time_seconds(batch, timeline: str = "t") -> np.ndarray:
    """The timeline column of a record batch in [s] (empty if the chunk has no such timeline)."""
    import pyarrow as pa

    if timeline not in batch.schema.names:
        return np.zeros(0)
    return batch.column(timeline).cast(pa.int64()).to_numpy(zero_copy_only=False) / 1e9


def _texts(chunk) -> list[tuple[float, str]]:
    rb = chunk.to_record_batch()
    ts = time_seconds(rb) if not chunk.is_static else np.zeros(rb.num_rows)
    col = rb.column("TextDocument:text").to_pylist()
    return [(float(t), v[0] if isinstance(v, list) else v) for t, v in zip(ts, col) if v]


def read_recording(path: str | Path) -> RecordingContents:
    """Metadata, parameter changes, boards, result and data extent of a recording. Raises RecordingError."""
    chunks, complete = read_chunks(path)
    meta_json, result, changes, boards, t_end = None, None, [], [], 0.0
    for ch in chunks:
        ep = ch.entity_path
        if ep == "/meta/run":
            meta_json = _texts(ch)[-1][1]
        elif ep == "/meta/result":
            result = json.loads(_texts(ch)[-1][1])
        elif ep == "/meta/param_change":
            changes += [(d["t"], d["name"], d["old"], d["new"]) for d in (json.loads(s) for _, s in _texts(ch))]
        elif ep == "/meta/board":
            boards += [(d.pop("t"), d) for d in (json.loads(s) for _, s in _texts(ch))]
        if not ch.is_static:
            ts = time_seconds(ch.to_record_batch())
            if len(ts):
                t_end = max(t_end, float(ts.max()))
    if meta_json is None:
        raise RecordingError(f"recording {path} has no Footlab metadata (meta/run); not made by footlab run/serve?")
    meta = RunMeta(**json.loads(meta_json))
    return RecordingContents(Path(path), meta, sorted(changes), sorted(boards, key=lambda x: x[0]), result,
                             t_end, complete)


class ScheduledEdits:
    """Session observer that applies recorded edits (parameter changes, added boards) at their sim times."""

    def __init__(self, session, edits: list[tuple[float, str, object]]):
        self.edits = sorted(edits, key=lambda e: e[0])
        self.i = 0
        self(session)

    def __call__(self, session) -> None:
        while self.i < len(self.edits) and self.edits[self.i][0] <= session.t + 1e-9:
            _, kind, what = self.edits[self.i]
            if kind == "param":
                session.set_param(*what)
            else:
                from models.terrain import Board

                session.add_board(Board(**what))
            self.i += 1


def session_from_recording(path: str | Path, duration: float | None = None, sets: dict | None = None):
    """A new session with the robot, scenario, variant, seed and parameters stored in `path`, replaying the
    recorded parameter changes and added boards at their times. Returns (session, contents)."""
    from app.sessions import make_session

    c = read_recording(path)
    m = c.meta
    session = make_session(m.robot, m.scenario, m.variant, {**m.params, **(sets or {})}, seed=m.seed,
                           duration=duration if duration is not None else m.duration)
    if session.model_hash != m.model_hash:
        print(f"footlab: warning: recording {path} was made with model {m.model_hash}, this checkout has "
              f"{session.model_hash}; the rerun may differ", file=sys.stderr)
    start = {b["name"] for b in m.boards}
    edits: list[tuple[float, str, object]] = [(t, "param", (name, new)) for t, name, _, new in c.param_changes]
    seen = set(start)
    for t, d in c.boards:
        if d["name"] not in seen:
            seen.add(d["name"])
            edits.append((t, "board", d))
    if edits:
        session.observers.append(ScheduledEdits(session, edits))
    return session, c
