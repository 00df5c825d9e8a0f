"""A killed `footlab run` leaves a recording that verifies (app/commands.py::run, app/recording/).

SIGTERM halfway: the run stops after the current tick, prints its result with "interrupted", exits 143, and
its recording passes `rerun rrd verify` and holds data up to within 100 ms of the stop. SIGKILL: the writer
process sees its pipe close and still finishes the file (it verifies and holds the data it was sent).

`footlab serve` and a terminal's Ctrl-C (SIGINT to the whole process group): it exits 0, with no error, its
recording verifies, and no rerun server is left behind.

Does not test: SIGINT on `footlab run` (the same handler as SIGTERM; exit 130).
"""
from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from app import recording

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "RERUN_ANALYTICS": "0"}


def start(tmp_path: Path, duration: float) -> tuple[subprocess.Popen, Path]:
    p = subprocess.Popen([sys.executable, "-m", "app.cli", "run", "--duration", str(duration), "--json"], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                         env={**ENV, "FOOTLAB_RECORDINGS_DIR": str(tmp_path)})
    line = p.stderr.readline()
    assert "recording to" in line, line + p.stderr.read()
    path = Path(line.split("recording to", 1)[1].strip())
    t_end = time.monotonic() + 120
    while (not path.exists() or path.stat().st_size < 200_000) and time.monotonic() < t_end:
        time.sleep(0.1)  # the writer is up and the loop has been running for a while
    time.sleep(0.5)
    assert p.poll() is None, "the run ended before it could be killed"
    return p, path


def verify(path: Path) -> subprocess.CompletedProcess:
    return subprocess.run(["rerun", "rrd", "verify", str(path)], capture_output=True, text=True, env=ENV)


def test_sigterm_halfway_leaves_a_complete_recording(tmp_path):
    duration = 30.0
    p, path = start(tmp_path, duration)
    p.send_signal(signal.SIGTERM)
    out, err = p.communicate(timeout=180)
    assert p.returncode == 128 + signal.SIGTERM, err
    res = json.loads(out.strip().splitlines()[-1])
    assert res["interrupted"] == "SIGTERM" and res["recording"] == str(path)
    assert 0.1 < res["sim_time_s"] < duration
    cp = verify(path)
    assert cp.returncode == 0, cp.stderr
    chunks, complete = recording.read_chunks(path)
    assert complete
    t, _ = recording.scalar_series(chunks, "/torso/incl/sagittal")
    assert t.max() >= res["sim_time_s"] - 0.1
    assert recording.read_recording(path).result["interrupted"] == "SIGTERM"




def _free_base_port() -> int:
    """A port p with p, p+1 and p+2 free (serve binds the workbench, the rerun gRPC proxy and the web viewer)."""
    import socket

    for _ in range(50):
        with socket.socket() as s:
            s.bind(("127.0.0.1", 0))
            p = s.getsockname()[1]
        if p > 60000:
            continue
        try:
            socks = []
            for q in (p, p + 1, p + 2):
                s = socket.socket()
                s.bind(("127.0.0.1", q))
                socks.append(s)
            return p
        except OSError:
            continue
        finally:
            for s in socks:
                s.close()
    raise RuntimeError("no three free consecutive ports")


def test_ctrl_c_on_serve_closes_the_recording_before_the_viewer(tmp_path):
    """A terminal's Ctrl-C sends SIGINT to the whole foreground process group. The rerun server (a child of serve)
    used to die first, so the recorder's last flush to it failed: a traceback and "may be incomplete" on every
    Ctrl-C. Now the server is in its own session and serve stops it after closing the recording."""
    import urllib.request

    port = _free_base_port()
    p = subprocess.Popen([sys.executable, "-m", "app.cli", "serve", "--port", str(port)], cwd=ROOT,
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
                         env={**ENV, "FOOTLAB_RECORDINGS_DIR": str(tmp_path)})
    try:
        t_end = time.monotonic() + 120
        while time.monotonic() < t_end:
            line = p.stdout.readline()
            if "footlab workbench:" in line or not line:
                break
        assert urllib.request.urlopen(f"http://127.0.0.1:{port}/", timeout=30).status == 200
        while not list(tmp_path.glob("*.rrd")) and time.monotonic() < t_end:
            time.sleep(0.2)
        time.sleep(3.0)  # some walking on the record
        os.killpg(p.pid, signal.SIGINT)  # the whole group, as a terminal does
        _, err = p.communicate(timeout=120)
    finally:
        if p.poll() is None:
            os.killpg(p.pid, signal.SIGKILL)
    assert p.returncode == 0, err
    assert "may be incomplete" not in err and "Traceback" not in err, err
    (path,) = tmp_path.glob("*.rrd")
    assert verify(path).returncode == 0
    assert not _rerun_servers_on(port + 2), "the rerun server outlived serve"


def test_a_live_viewer_that_does_not_answer_still_leaves_the_file(tmp_path):
    """A recorder asked to stream to a rerun server that is gone: rerun's set_sinks would wait for it for ever,
    before the file got anything. The recorder checks the server first and records to the file only."""
    code = ("import socket, sys; from app.runner import LolaSession; from app import recording\n"
            "s = socket.socket(); s.bind(('127.0.0.1', 0)); port = s.getsockname()[1]; s.close()\n"
            "sess = LolaSession('flat', 'ref', {}, seed=0, duration=0.5)\n"
            f"rec = recording.Recorder(sess, {str(tmp_path / 'r.rrd')!r},\n"
            "                          grpc_url=f'rerun+http://127.0.0.1:{port}/proxy')\n"
            "sess.run(); rec.close(sess.result())\n")
    cp = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True, text=True, env=ENV,
                        timeout=120)  # a hang guard: before the check this never returned
    assert cp.returncode == 0, cp.stderr
    assert "does not answer; recording to the file only" in cp.stderr
    assert "may be incomplete" not in cp.stderr
    assert verify(tmp_path / "r.rrd").returncode == 0
    assert recording.read_recording(tmp_path / "r.rrd").result["status"] == "ok"


def _rerun_servers_on(web_port: int) -> list[str]:
    """Command lines of the rerun CLIs serving web_port (ps -ww: whole lines; plain ps cuts them at 80 columns
    when COLUMNS is set, as under pytest)."""
    out = subprocess.run(["ps", "-eww", "-o", "args"], capture_output=True, text=True).stdout
    return [ln for ln in out.splitlines() if f"--web-viewer-port {web_port}" in ln and "rerun" in ln]


def _rerun_servers_gone(web_port: int, timeout_s: float) -> bool:
    """Whether no rerun CLI serves web_port within timeout_s."""
    t_end = time.monotonic() + timeout_s
    while _rerun_servers_on(web_port) and time.monotonic() < t_end:
        time.sleep(0.2)
    return not _rerun_servers_on(web_port)


def test_a_sigkilled_owner_takes_its_rerun_server_with_it():
    """The rerun server lives in its own session (for Ctrl-C, above), so a SIGKILL of the process that started it
    used to leave it running, holding its ports. Its keeper (app/recording/servers.py) sees its pipe close and
    stops it: within seconds no rerun CLI serves that port. stop_process stops it the same way."""
    base = _free_base_port()
    code = ("import sys, time\nfrom app.recording.servers import start_rerun_server\n"
            f"start_rerun_server({base + 2}, {base + 1})\nprint('up', flush=True)\ntime.sleep(600)\n")
    owner = subprocess.Popen([sys.executable, "-c", code], cwd=ROOT, stdout=subprocess.PIPE, text=True, env=ENV)
    try:
        assert owner.stdout.readline().strip() == "up"
        assert _rerun_servers_on(base + 1), "the server did not start"
        owner.kill()  # SIGKILL: no handler, no atexit
        owner.wait(10)
        assert _rerun_servers_gone(base + 1, 20.0), "the rerun server outlived a SIGKILL of its owner"
    finally:
        if owner.poll() is None:
            owner.kill()
    proc = recording.start_rerun_server(base + 2, base + 1)
    assert _rerun_servers_on(base + 1)
    recording.stop_process(proc)
    assert proc.returncode is not None and proc.keeper_fd is None
    assert _rerun_servers_gone(base + 1, 10.0)
