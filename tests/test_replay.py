"""`footlab replay` (app/replay.py).

A truncated or corrupt file: exit code non-zero and exactly one line on stderr that names the file and the
problem, no traceback. A good file: the viser page and the rerun web viewer answer on loopback, the scrub data
holds every link's poses, and SIGTERM ends it cleanly.

Does not test: what the pages draw (the browser tests do that for the live views).
"""
from __future__ import annotations

import os
import random
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from pathlib import Path

import pytest

from app import recording, replay

ROOT = Path(__file__).resolve().parents[1]
ENV = {**os.environ, "RERUN_ANALYTICS": "0"}


@pytest.fixture(scope="module")
def good(tmp_path_factory) -> Path:
    from app.sessions import make_session

    s = make_session("lola", "flat", None, {}, duration=0.6)
    rec = recording.Recorder(s, tmp_path_factory.mktemp("replay") / "good.rrd")
    while s.tick():
        pass
    rec.close(s.result())
    return rec.path


def replay_cli(*args: str, **kw) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-m", "app.cli", "replay", *args], cwd=ROOT, capture_output=True,
                          text=True, env=ENV, timeout=60, **kw)


@pytest.mark.parametrize("cut", [0.5, 0.93])
def test_truncated_file_gives_one_line(good, tmp_path, cut):
    bad = tmp_path / "truncated.rrd"
    data = good.read_bytes()
    bad.write_bytes(data[: int(len(data) * cut)])
    cp = replay_cli(str(bad))
    assert cp.returncode != 0
    lines = cp.stderr.strip().splitlines()
    assert len(lines) == 1, cp.stderr
    assert str(bad) in lines[0] and "truncated or corrupt" in lines[0]
    assert "Traceback" not in cp.stderr + cp.stdout


def test_not_a_recording(tmp_path):
    bad = tmp_path / "notes.rrd"
    bad.write_text("hello")
    cp = replay_cli(str(bad))
    assert cp.returncode != 0 and len(cp.stderr.strip().splitlines()) == 1 and str(bad) in cp.stderr
    cp = replay_cli(str(tmp_path / "missing.rrd"))
    assert cp.returncode != 0 and "no such file" in cp.stderr and "Traceback" not in cp.stderr


def test_scrub_data_holds_every_link(good):
    chunks, complete = recording.read_chunks(good)
    assert complete
    scrub = replay.load_scrub(chunks)
    assert {"torso", "l_foot", "r_foot"} <= set(scrub.bodies)
    torso = scrub.bodies["torso"]
    assert len(torso.t) == 60 and torso.meshes  # every 10th tick of 0.6 s
    assert scrub.t_end == pytest.approx(0.599, abs=0.002)
    p0, q0 = torso.pose_at(0.0)
    p1, _ = torso.pose_at(scrub.t_end)
    assert abs(q0 @ q0 - 1) < 1e-5 and p1[0] > p0[0] - 0.05


def _free_ports(k: int = 3) -> int:
    for _ in range(50):
        base = random.randint(20000, 40000)
        try:
            socks = []
            for i in range(k):
                s = socket.socket()
                s.bind(("127.0.0.1", base + i))
                socks.append(s)
            for s in socks:
                s.close()
            return base
        except OSError:
            for s in socks:
                s.close()
    raise RuntimeError("no free ports")


def _start_cli(args: list[str], ready: str, timeout_s: float) -> tuple[subprocess.Popen, str]:
    """`python -m app.cli ARGS`, read until its stdout has printed `ready` (or it exited, or timeout_s passed);
    returns the process and what it printed (with its stderr once it exited)."""
    p = subprocess.Popen([sys.executable, "-m", "app.cli", *args], cwd=ROOT, stdout=subprocess.PIPE,
                         stderr=subprocess.PIPE, text=True, env=ENV)
    t_end, out = time.monotonic() + timeout_s, ""
    while ready not in out and time.monotonic() < t_end and p.poll() is None:
        out += p.stdout.readline()
    return p, out + (p.stderr.read() if p.poll() is not None else "")


def _sigterm(p: subprocess.Popen) -> None:
    """SIGTERM, then wait up to 30 s (killed and raised if it does not end)."""
    p.send_signal(signal.SIGTERM)
    try:
        p.wait(30)
    except subprocess.TimeoutExpired:
        p.kill()
        raise


def test_replay_serves_both_pages_on_loopback(good):
    port = _free_ports()
    p, out = _start_cli(["replay", str(good), "--port", str(port)], "rerun viewer:", 60)
    try:
        assert "rerun viewer: http://127.0.0.1:" in out, out
        for url in (f"http://127.0.0.1:{port}/", f"http://127.0.0.1:{port + 1}/"):
            with urllib.request.urlopen(url, timeout=10) as r:
                assert r.status == 200
    finally:
        _sigterm(p)
    assert p.returncode == 0, p.stderr.read()


def _bindable(port: int) -> bool:
    with socket.socket() as s:
        try:
            s.bind(("127.0.0.1", port))
            return True
        except OSError:
            return False


def test_serve_stops_its_rerun_viewer_on_sigterm():
    """`footlab serve` ends on SIGTERM as on Ctrl-C (as replay above does): exit 0, and its rerun viewer child is
    stopped, so the viewer's ports (port + 1, port + 2) are free again for the next serve or replay. Without the
    handler SIGTERM killed serve past its cleanup and the orphaned viewer kept both ports."""
    port = _free_ports()
    p, out = _start_cli(["serve", "--port", str(port), "--no-record"], "footlab workbench:", 90)
    try:
        assert "rerun viewer at http://127.0.0.1:" in out and "footlab workbench:" in out, out
        assert not _bindable(port + 1) and not _bindable(port + 2)  # the viewer holds them while serving
    finally:
        _sigterm(p)
    assert p.returncode == 0, p.stderr.read()
    t_end = time.monotonic() + 10
    while not (_bindable(port + 1) and _bindable(port + 2)) and time.monotonic() < t_end:
        time.sleep(0.2)
    assert _bindable(port + 1) and _bindable(port + 2)
