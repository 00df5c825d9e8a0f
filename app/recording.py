"""Recordings: `recordings/<time>-<robot>-<scenario>-<variant>.rrd`, their metadata, the writer process, the
live viewer's loopback servers, and reading recordings back.

A recording holds, besides the telemetry (app.telemetry), everything needed to rerun it:
- `meta/run` (static, JSON): robot, scenario, variant, seed, duration, model hash, the full parameter set at
  start, the boards at start, format version, command line;
- `meta/param_change` (at each change's sim time, JSON): name, old, new;
- `meta/board` (at each board added or moved, JSON): the board;
- `meta/result` (static, JSON, when the run ended cleanly or was interrupted): the run's own result;
- the scenario's blueprint (layouts/) as the default blueprint.

`footlab run --from-recording FILE` rebuilds the session from `meta/run` and replays the parameter changes and
the added boards at their recorded times (`session_from_recording`). Finished files are compacted with
`rerun rrd optimize` (about 40 % smaller); the LOLA signal set costs about 0.9 MB per simulated second.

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
    """A new file `<root>/<YYYYmmdd-HHMMSS>-<robot>-<scenario>-<variant>.rrd` (a -2, -3 ... suffix if taken).

    `root` defaults to $FOOTLAB_RECORDINGS_DIR, else recordings/ of the checkout."""
    import os

    root = Path(root or os.environ.get("FOOTLAB_RECORDINGS_DIR") or RECORDINGS_DIR)
    root.mkdir(parents=True, exist_ok=True)
    stamp = time.strftime("%Y%m%d-%H%M%S", time.localtime(when))
    base = f"{stamp}-{session.robot}-{session.scenario.name}-{session.variant}"
    p, k = root / f"{base}{suffix}", 2
    while p.exists() or p.with_suffix(".mcap").exists():
        p, k = root / f"{base}-{k}{suffix}", k + 1
    return p


class Recorder:
    """Records one session: the `Telemetry` observer captures in the loop's thread; a writer process turns the
    batches into rerun (and MCAP) data, with a file sink and optionally a loopback gRPC server (live view).

    A small sender thread pickles each batch (numpy copies, about 0.1 ms per 100 ms) into a pipe to the
    writer, so the loop never blocks and never shares a GIL with rerun. The writer is a plain
    `python -c` subprocess (no re-import of the caller's main module). It ignores SIGINT/SIGTERM and finishes
    its files when told to (`close`) or when the pipe closes because this process died, even by SIGKILL: a
    recording always ends with a footer and holds everything up to the last batch sent.

    Args:
        session: the session to record; the telemetry observer is appended to `session.observers`.
        path: the .rrd file, or None (live only).
        mcap: also write `path` with suffix .mcap.
        grpc_port: also serve the stream on rerun+http://127.0.0.1:<port>/proxy (a gRPC server sink).
        grpc_url: also stream to this rerun gRPC server (a client sink), e.g. the live viewer's.
        layout: blueprint name in layouts/ (default: the scenario's).
        optimize: compact the .rrd when it is finished (`optimize`).
        telemetry: keyword arguments for `Telemetry` (flush_period_s, capacity, every3d).
    """

    def __init__(self, session, path: Path | None, mcap: bool = False, grpc_port: int | None = None,
                 grpc_url: str | None = None, layout: str | None = None, optimize: bool = True, **telemetry):
        import atexit
        import queue
        import threading

        self.session, self.path = session, Path(path) if path is not None else None
        self.mcap_path = self.path.with_suffix(".mcap") if mcap and self.path is not None else None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        self.grpc_uri = (f"rerun+http://127.0.0.1:{int(grpc_port)}/proxy" if grpc_port is not None
                         else grpc_url or "")
        self.meta = RunMeta.of(session)
        self.stats: dict = {}
        self.closed = False
        self.telemetry = Telemetry(session, self, **telemetry)
        config = {"path": None if self.path is None else str(self.path),
                  "mcap_path": None if self.mcap_path is None else str(self.mcap_path),
                  "grpc_port": grpc_port, "grpc_url": grpc_url, "recording_id": str(uuid.uuid4()),
                  "robot": session.robot,
                  "scenario": session.scenario.name, "layout": layout or getattr(session.scenario, "layout", None),
                  "name": f"{session.robot} {session.scenario.name} [{session.variant}]",
                  "meta": self.meta.to_json(), "static": self.telemetry.static_info(session),
                  "optimize": optimize}
        self.process, self._tx, self._rx = _start_writer()
        self._queue: queue.SimpleQueue = queue.SimpleQueue()
        self._queue.put(("config", config))
        self._sender = threading.Thread(target=self._send_loop, name="footlab-recorder-pipe", daemon=True)
        self._sender.start()
        session.observers.append(self.telemetry)
        atexit.register(self.close)

    def submit(self, batch, telemetry) -> None:
        """Telemetry sink: queue a full batch (returns at once)."""
        self._queue.put(batch)

    def _send_loop(self) -> None:
        broken = False
        while True:
            item = self._queue.get()
            if item is None:
                return
            if not isinstance(item, tuple):
                batch, item = item, ("batch", item.payload(self.telemetry.seen))
                self.telemetry.release(batch)
            if not broken:
                try:
                    self._tx.send(item)
                except (BrokenPipeError, OSError):
                    broken = True  # the writer died; keep draining so the loop never blocks

    def close(self, result: dict | None = None, timeout_s: float = 60.0) -> None:
        """Send the last batch and the result, let the writer finish the files. Safe to call twice."""
        import atexit

        if self.closed:
            return
        self.closed = True
        atexit.unregister(self.close)
        if self.telemetry in self.session.observers:
            self.session.observers.remove(self.telemetry)
        self.telemetry.close()
        self._queue.put(("close", None if result is None else json.dumps(result, default=float)))
        self._queue.put(None)
        self._sender.join(timeout_s)
        try:
            if self._rx.poll(timeout_s):
                self.stats = self._rx.recv()[1]
        except (EOFError, OSError):
            pass
        try:
            self.process.wait(timeout_s)
        except Exception:
            self.process.kill()
            self.process.wait(5.0)
        self._tx.close()
        self._rx.close()
        if not self.stats and self.path is not None:
            print(f"footlab: recording: the writer process ended without finishing (exit code "
                  f"{self.process.returncode}); {self.path} may be incomplete", file=sys.stderr)
        for e in self.stats.get("errors", [])[:3]:
            print(f"footlab: recording: {e}", file=sys.stderr)


def optimize(path: Path, timeout_s: float = 300.0) -> str:
    """Compact the chunks of a finished .rrd in place (`rerun rrd optimize`: about 40 % smaller, 10x fewer
    chunks). Keeps the original if anything fails. Returns "ok" or the reason it was skipped."""
    import os
    import subprocess

    tmp = path.with_name(path.name + ".optimizing")
    try:
        r = subprocess.run([rerun_binary(), "rrd", "optimize", str(path), "-o", str(tmp)], capture_output=True,
                           timeout=timeout_s, env=dict(os.environ, RERUN_ANALYTICS="0"))
        if r.returncode != 0 or not tmp.exists() or tmp.stat().st_size == 0:
            return f"skipped (rerun rrd optimize exit {r.returncode})"
        os.replace(tmp, path)
        return "ok"
    except (OSError, subprocess.SubprocessError) as e:
        return f"skipped ({type(e).__name__})"
    finally:
        if tmp.exists():
            tmp.unlink()


def _start_writer():
    """(Popen, send connection, receive connection) of a new writer process."""
    import os
    import subprocess
    from multiprocessing.connection import Connection

    to_child_r, to_child_w = os.pipe()
    to_parent_r, to_parent_w = os.pipe()
    root = str(Path(__file__).resolve().parents[1])
    env = dict(os.environ, RERUN_ANALYTICS="0", PYTHONPATH=os.pathsep.join(
        [root] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])))
    # Niced before anything is imported, so that every thread (rerun's own too) is background work: on a busy
    # machine the control loop gets the CPU first.
    code = f"import os; os.nice(10); from app.recording import writer_main; writer_main({to_child_r}, {to_parent_w})"
    proc = subprocess.Popen([sys.executable, "-c", code], pass_fds=(to_child_r, to_parent_w), env=env,
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, close_fds=True)
    os.close(to_child_r)
    os.close(to_parent_w)
    return proc, Connection(to_child_w, readable=False), Connection(to_parent_r, writable=False)


def writer_main(rx_fd: int, tx_fd: int) -> None:
    """The writer process: rerun stream with its sinks, metadata, StreamWriter; runs until close or EOF."""
    import signal
    from multiprocessing.connection import Connection

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_IGN)
    from app.telemetry import StreamWriter
    from layouts import blueprint_for

    rx, tx = Connection(rx_fd, writable=False), Connection(tx_fd, readable=False)
    _, config = rx.recv()
    rec = rr.RecordingStream(APP_ID, recording_id=config["recording_id"])
    sinks: list = []
    if config["path"]:
        sinks.append(rr.FileSink(config["path"]))
    if config["grpc_port"] is not None:
        sinks.append(rr.GrpcServerSink(bind_ip="127.0.0.1", port=int(config["grpc_port"])))
    if config.get("grpc_url"):
        sinks.append(rr.GrpcSink(config["grpc_url"]))
    rec.set_sinks(*sinks, default_blueprint=blueprint_for(config["robot"], config["scenario"], config["layout"]))
    rec.set_log_tick_enabled(False)
    rec.set_log_time_enabled(False)
    rec.send_recording_name(config["name"])
    rec.log("meta/run", rr.TextDocument(config["meta"]), static=True)
    mcap = None
    stats: dict = {"batches": 0, "write_s": 0.0, "errors": []}
    cpu0 = time.process_time()
    try:
        if config["mcap_path"]:
            from app.mcap_writer import McapWriter

            mcap = McapWriter(config["mcap_path"], RunMeta(**json.loads(config["meta"])))
        writer = StreamWriter(rec, config["static"], mcap)
        while True:
            try:
                kind, body = rx.recv()
            except (EOFError, OSError):
                break  # the session's process is gone: finish what we have
            if kind == "close":
                if body:
                    rec.log("meta/result", rr.TextDocument(body), static=True)
                break
            t0 = time.perf_counter()
            try:
                writer.write(body)
            except Exception as e:  # keep recording; report at close
                stats["errors"].append(f"batch failed: {type(e).__name__}: {e}")
            stats["write_s"] += time.perf_counter() - t0
            stats["batches"] += 1
    finally:
        if mcap is not None:
            mcap.close()
        rec.flush(timeout_sec=30.0)
        rec.disconnect()
        if config["path"] and config.get("optimize", True):
            stats["optimize"] = optimize(Path(config["path"]))
        stats["cpu_s"] = time.process_time() - cpu0  # all threads of the writer (rerun's too), after setup
        try:
            tx.send(("done", stats))
        except (BrokenPipeError, OSError):
            pass


# ----- live view: a loopback rerun server and web viewer -----------------------------------------------------
def rerun_binary() -> str:
    """Path of the rerun CLI shipped with rerun-sdk (no shell shim in between)."""
    import shutil
    from pathlib import Path

    try:
        import rerun_cli

        p = Path(rerun_cli.__file__).parent / "rerun"
        if p.exists():
            return str(p)
    except ImportError:
        pass
    exe = shutil.which("rerun")
    if exe is None:
        raise FileNotFoundError("the rerun CLI is not installed (pip install rerun-sdk)")
    return exe


def viewer_url(web_port: int, grpc_uri: str) -> str:
    from urllib.parse import quote

    return f"http://127.0.0.1:{web_port}/?url={quote(grpc_uri, safe='')}"


def start_rerun_server(grpc_port: int, web_port: int, files: tuple = (), memory_limit: str = "1GiB",
                       timeout_s: float = 20.0):
    """The rerun CLI as a loopback gRPC proxy (127.0.0.1:grpc_port) plus web viewer (127.0.0.1:web_port)
    connected to it, serving `files` (.rrd) and whatever SDK streams send to `rr.GrpcSink(grpc_uri(grpc_port))`.
    Returns the Popen."""
    import os
    import subprocess
    import urllib.request

    env = dict(os.environ, RERUN_ANALYTICS="0")
    proc = subprocess.Popen([rerun_binary(), "--serve-web", "--bind", "127.0.0.1", "--port", str(grpc_port),
                             "--web-viewer-port", str(web_port), "--server-memory-limit", memory_limit,
                             *[str(f) for f in files]],
                            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    t_end = time.monotonic() + timeout_s
    while time.monotonic() < t_end:
        if proc.poll() is not None:
            raise RuntimeError(f"the rerun web viewer exited at start (ports {grpc_port}/{web_port} in use?)")
        try:
            urllib.request.urlopen(f"http://127.0.0.1:{web_port}/", timeout=1).close()
            return proc
        except OSError:
            time.sleep(0.1)
    stop_process(proc)
    raise RuntimeError(f"the rerun web viewer did not answer on 127.0.0.1:{web_port} within {timeout_s:g} s")


def start_rerun_server_for_file(path, grpc_port: int, web_port: int):
    """(Popen, gRPC uri) of a loopback rerun server and web viewer showing the recording `path`."""
    return start_rerun_server(grpc_port, web_port, files=(path,)), grpc_uri(grpc_port)


def grpc_uri(grpc_port: int) -> str:
    return f"rerun+http://127.0.0.1:{int(grpc_port)}/proxy"


def stop_process(proc, timeout_s: float = 5.0) -> None:
    """Terminate a child we started, then kill it if it does not exit."""
    if proc is None or proc.poll() is not None:
        return
    proc.terminate()
    try:
        proc.wait(timeout_s)
    except Exception:
        proc.kill()
        proc.wait(timeout_s)


class LiveViewer:
    """The live rerun web viewer of `footlab serve`, on loopback, across sessions.

    One rerun server (gRPC proxy + web viewer, both on 127.0.0.1) lives as long as the viewer; `attach`
    starts a recorder for a session that streams to it (and to recordings/ when `record`), closing the
    previous session's. Each session is its own recording in the viewer.

    Attributes:
        url: the page to open or embed: http://127.0.0.1:<web_port>/?url=<grpc uri>.
        grpc_uri: where SDK streams connect.
        recorder: the current session's app.recording.Recorder (None before the first attach).
    """

    def __init__(self, grpc_port: int = 9876, web_port: int = 9090, record: bool = True, mcap: bool = False):
        import threading

        self.grpc_uri = grpc_uri(grpc_port)
        self.url = viewer_url(web_port, self.grpc_uri)
        self.record, self.mcap = record, mcap
        self.recorder = None
        self._lock = threading.Lock()
        self.server = start_rerun_server(grpc_port, web_port)

    @property
    def recording_path(self):
        return None if self.recorder is None else self.recorder.path

    def attach(self, session) -> None:
        """Record and stream `session` (use as a workbench session hook); ends the previous session's."""
        with self._lock:
            old = self.recorder
            self.recorder = Recorder(session, recording_path(session) if self.record else None,
                                     mcap=self.mcap and self.record, grpc_url=self.grpc_uri)
        if old is not None:
            old.close(old.session.result())

    def close(self) -> None:
        with self._lock:
            rec, self.recorder = self.recorder, None
        if rec is not None:
            rec.close(rec.session.result())
        stop_process(self.server)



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


def entity_components(chunks) -> dict[str, set[str]]:
    """Entity path -> the components logged on it (static or not), e.g. {"/feet/left/F_z": {"Scalars:scalars"}}."""
    out: dict[str, set[str]] = {}
    for ch in chunks:
        names = {n for n in ch.to_record_batch().schema.names if ":" in n}
        out.setdefault(ch.entity_path, set()).update(names)
    return out


def scalar_series(chunks, entity: str) -> tuple[np.ndarray, np.ndarray]:
    """(t (n,) [s], values (n, k)) of an entity's `Scalars`, in time order (rows of all its chunks)."""
    ts, vs = [], []
    for ch in chunks:
        if ch.entity_path != entity or ch.is_static:
            continue
        rb = ch.to_record_batch()
        if "Scalars:scalars" not in rb.schema.names:
            continue
        ts.append(time_seconds(rb))
        col = rb.column("Scalars:scalars")
        vs.append(np.array(col.to_pylist(), float).reshape(len(col), -1))
    if not ts:
        return np.zeros(0), np.zeros((0, 0))
    t, v = np.concatenate(ts), np.concatenate(vs)
    order = np.argsort(t, kind="stable")
    return t[order], v[order]


def series_names(chunks, entity: str) -> list[str]:
    """The static `SeriesLines:names` of an entity (the last logged)."""
    names: list[str] = []
    for ch in chunks:
        if ch.entity_path == entity and ch.is_static:
            rb = ch.to_record_batch()
            if "SeriesLines:names" in rb.schema.names:
                names = rb.column("SeriesLines:names").to_pylist()[-1]
    return names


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


# ----- sample recordings -------------------------------------------------------------------------------------
SAMPLES_DIR = RECORDINGS_DIR / "samples"
# The board under step 2 (touchdown at about 3.1 s) keeps a sample short: < 5 MB at the full 1 kHz rate.
SAMPLES = {"early_contact": ({"board.step": 2}, 4.6), "heel_only": ({"board.step": 2}, 4.6)}


def make_samples(out: Path = SAMPLES_DIR) -> list[Path]:
    """(Re)write recordings/samples/<scenario>-<variant>.rrd for the scenarios in `SAMPLES`."""
    from app.sessions import make_session

    out.mkdir(parents=True, exist_ok=True)
    paths = []
    for scenario, (sets, duration) in SAMPLES.items():
        session = make_session("lola", scenario, None, dict(sets), duration=duration)
        path = out / f"{scenario}-{session.variant}.rrd"
        rec = Recorder(session, path)
        while session.tick():
            pass
        rec.close(session.result())
        paths.append(path)
        print(f"{path}: {path.stat().st_size / 1e6:.1f} MB, {session.t:.2f} s, {session.result()['status']}")
    return paths


if __name__ == "__main__":
    make_samples()
