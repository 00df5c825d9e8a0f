"""Recording one session: the `Recorder` (a telemetry sink) and the writer process it feeds through a pipe.

The writer process owns the rerun stream and its sinks (file, gRPC server or client), the metadata and the
MCAP twin; finished .rrd files are compacted with `rerun rrd optimize` (`optimize`).
"""
from __future__ import annotations

import json
import sys
import time
import uuid
from pathlib import Path

import rerun as rr

from app.recording.meta import APP_ID, RunMeta
from app.recording.servers import grpc_reachable, grpc_uri, rerun_binary
from app.telemetry import Telemetry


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
        if self.path is not None:
            session.recording_path = self.path  # where this run is recorded (the workbench's `whatif` hint)
        self.mcap_path = self.path.with_suffix(".mcap") if mcap and self.path is not None else None
        if self.path is not None:
            self.path.parent.mkdir(parents=True, exist_ok=True)
        if grpc_url and not grpc_reachable(grpc_url):
            # rerun's set_sinks waits for a gRPC server that is not there for ever, before the file sink gets
            # anything: the recording would be lost and close() would wait minutes (found with a dead viewer)
            print(f"footlab: recording: the live viewer at {grpc_url} does not answer; recording to the file only",
                  file=sys.stderr)
            grpc_url = None
        self.grpc_uri = grpc_uri(grpc_port) if grpc_port is not None else grpc_url or ""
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
    root = str(Path(__file__).resolve().parents[2])
    env = dict(os.environ, RERUN_ANALYTICS="0", PYTHONPATH=os.pathsep.join(
        [root] + ([os.environ["PYTHONPATH"]] if os.environ.get("PYTHONPATH") else [])))
    # Niced before anything is imported, so that every thread (rerun's own too) is background work: on a busy
    # machine the control loop gets the CPU first.
    code = f"import os; os.nice(10); from app.recording.writer import writer_main; writer_main({to_child_r}, {to_parent_w})"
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
        try:  # a live viewer that is gone (its server stopped first) fails the flush; the file is still written
            rec.flush(timeout_sec=30.0)
        except RuntimeError as e:
            stats["errors"].append(f"the live stream ended early ({e}); the files are complete")
        try:
            rec.disconnect()
        except RuntimeError:
            pass
        if config["path"] and config.get("optimize", True):
            stats["optimize"] = optimize(Path(config["path"]))
        stats["cpu_s"] = time.process_time() - cpu0  # all threads of the writer (rerun's too), after setup
        try:
            tx.send(("done", stats))
        except (BrokenPipeError, OSError):
            pass
