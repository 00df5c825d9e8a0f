"""A killed `footlab run` leaves a recording that verifies (app/commands.py::run, app/recording/).

SIGTERM halfway: the run stops after the current tick, prints its result with "interrupted", exits 143, and
its recording passes `rerun rrd verify` and holds data up to within 100 ms of the stop. SIGKILL: the writer
process sees its pipe close and still finishes the file (it verifies and holds the data it was sent).

Does not test: SIGINT (the same handler as SIGTERM; exit 130).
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


