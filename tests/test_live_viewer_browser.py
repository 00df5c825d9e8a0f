"""The live rerun web viewer of `footlab serve` (app.telemetry.start_live_viewer) in headless chromium.

The workbench (app/workbench/, what `footlab serve` runs) walks LOLA at 1x; `start_live_viewer` streams its
session to a loopback rerun server and serves the web viewer on 127.0.0.1, wired the way `serve` wires it
(`session_hooks`, `rerun_url`). The page must show the viewer's canvas, both servers must listen on loopback
only, and closing must leave a recording of the live session that verifies.

Does not test: what the canvas draws (WebGL pixels); a screenshot goes to tests/artifacts/ for a person.
"""
from __future__ import annotations

import os
import shutil
import socket
import subprocess
import time
from pathlib import Path

import pytest

playwright_sync = pytest.importorskip("playwright.sync_api")
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
if not Path(CHROMIUM).exists():
    pytest.skip("Debian chromium is not installed (apt-get install chromium)", allow_module_level=True)

from app import recording  # noqa: E402
from app.telemetry import start_live_viewer  # noqa: E402
from app.workbench import Workbench  # noqa: E402

ARTIFACTS = Path(__file__).resolve().parent / "artifacts"
FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run"]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def listeners(port: int) -> list[str]:
    out = subprocess.run(["ss", "-ltnH", f"sport = :{port}"], capture_output=True, text=True).stdout
    return [line.split()[3] for line in out.splitlines() if line.strip()]


@pytest.fixture()
def live(tmp_path, monkeypatch):
    monkeypatch.setenv("FOOTLAB_RECORDINGS_DIR", str(tmp_path))
    monkeypatch.setenv("RERUN_ANALYTICS", "0")
    wb = Workbench("lola", "flat_long", host="127.0.0.1", port=free_port(), speed=1.0, fps=10.0,
                   start_paused=True)
    lv = start_live_viewer(wb.session, grpc_port=free_port(), web_port=free_port())
    wb.session_hooks.append(lv.attach)
    wb.rerun_url = lv.url
    wb.start()
    wb.paused = False
    yield wb, lv
    wb.stop()
    lv.close()


def test_live_viewer_shows_its_canvas(live):
    wb, lv = live
    grpc_port = int(lv.grpc_uri.rsplit(":", 1)[1].split("/")[0])
    web_port = int(lv.url.split(":")[2].split("/")[0])
    for port in (grpc_port, web_port):
        assert listeners(port) and all(a.startswith("127.0.0.1:") for a in listeners(port)), listeners(port)
    with playwright_sync.sync_playwright() as pw:
        browser = pw.chromium.launch(executable_path=CHROMIUM, args=FLAGS)
        page = browser.new_page(viewport={"width": 1280, "height": 800})
        page.goto(lv.url)
        canvas = page.wait_for_selector("canvas", state="visible", timeout=240_000)  # 3-20 s idle; loaded: more
        box = canvas.bounding_box()
        assert box and box["width"] > 300 and box["height"] > 200
        t0 = wb.session.t
        deadline = time.monotonic() + 60
        while wb.session.t < t0 + 1.0 and time.monotonic() < deadline:
            page.wait_for_timeout(250)  # the session keeps streaming while the page is open
        ARTIFACTS.mkdir(exist_ok=True)
        try:  # for a person; software WebGL on a loaded machine can take longer than this
            page.screenshot(path=str(ARTIFACTS / "live_rerun_viewer.png"), timeout=60_000)
        except playwright_sync.TimeoutError:
            pass
        browser.close()
    assert wb.session.t > t0  # it kept walking (slowly on a loaded machine)
    path = lv.recording_path
    wb.stop()
    lv.close()
    cp = subprocess.run(["rerun", "rrd", "verify", str(path)], capture_output=True, text=True,
                        env={**os.environ, "RERUN_ANALYTICS": "0"})
    assert cp.returncode == 0, cp.stderr
    assert recording.read_recording(path).t_end > 0.5
