"""`footlab bench --robot lola --live [--json]`: the live workbench loop with one headless page connected.

Starts the workbench in-process on a free loopback port, opens one headless Debian chromium page (playwright,
flags from STACK.md), walks `--seconds` of wall time at 1x and reports:
- the real-time factor held (sim time / wall time over the window; target >= 1.0),
- the longest lag behind real time and the time spent more than 100 ms behind (target: never > 100 ms),
- the scene-update rate the page received: websocket frames that carry robot pose updates, decoded from
  viser's wire format (target >= 30 Hz), next to the rate the server sent and the page's animation frames.
A benchmark: it prints figures and never fails on them. The machine's load average is printed with them,
since a 2-core box shares its cores between the sim, chromium and whatever else runs.

See also: `app.workbench` (the loop measured), `app.bench` (the headless benchmark).
"""
from __future__ import annotations

import json
import os
import shutil
import socket
import subprocess
import sys
import time
from pathlib import Path
from dataclasses import dataclass, field
from typing import Any

import msgspec
import zstandard

from app import scenarios
from app.workbench import Workbench

FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-background-networking",
         "--disable-component-update", "--disable-sync", "--no-first-run"]
POSE_TYPES = {"SetPositionMessage", "SetOrientationMessage"}
RAF_COUNTER = """(() => { window.__footlabFrames = 0;
  const f = () => { window.__footlabFrames++; requestAnimationFrame(f); }; requestAnimationFrame(f); })();"""


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@dataclass
class FrameCounter:
    """Counts websocket frames from the server, and those with robot pose updates (viser wire format:
    8-byte raw length, 8-byte compressed length, zstd msgpack {"messages": [...]}, binary buffers)."""

    frames: int = 0
    pose_frames: int = 0
    errors: int = 0
    _zstd: Any = field(default_factory=zstandard.ZstdDecompressor)

    def __call__(self, payload: bytes | str) -> None:
        self.frames += 1
        if isinstance(payload, str):
            return
        try:
            n_raw = int.from_bytes(payload[:8], "little")
            n_comp = int.from_bytes(payload[8:16], "little")
            inner = self._zstd.decompress(payload[16:16 + n_comp], max_output_size=n_raw)
            msgs = msgspec.msgpack.decode(inner).get("messages", ())
        except Exception:  # noqa: BLE001 - an unknown frame is counted, not classified
            self.errors += 1
            return
        if any(m.get("type") in POSE_TYPES and str(m.get("name", "")).startswith("/robot/") for m in msgs):
            self.pose_frames += 1


PREFIX = "FOOTLAB_BENCH "


def _child(robot: str, scenario: str, fps: float) -> int:
    """The server process: a workbench driven over stdin ("go", "stop", "quit"), answers on stdout."""
    wb = Workbench(robot, scenario, host="127.0.0.1", port=free_port(), speed=1.0, fps=fps,
                   start_paused=True).start()

    def say(obj: dict) -> None:
        print(PREFIX + json.dumps(obj, default=float), flush=True)

    say({"url": wb.url})
    marks: dict = {}
    for line in sys.stdin:
        cmd = line.strip()
        if cmd == "go":
            with wb.lock:
                wb.stats.reset(wb.session.t)
                marks = {"wall": time.perf_counter(), "sim": wb.session.t, "sent": wb.frames_sent}
                wb.paused = False
            say({"ok": True})
        elif cmd == "stop":
            with wb.lock:
                st, s = wb.stats, wb.session
                wall = time.perf_counter() - marks["wall"]
                med, p99 = s.times.stats()
                say({"wall_s": wall, "sim_s": s.t - marks["sim"], "max_lag_ms": st.max_lag * 1e3,
                     "time_behind_over_100ms_s": st.lag_over_100ms_s, "resyncs": st.resyncs,
                     "resync_s": st.resync_s, "scene_updates_sent_hz": (wb.frames_sent - marks["sent"]) / wall,
                     "status": s.status, "controller_step_us": {"median": med, "p99": p99}, "fps_target": wb.fps})
        elif cmd == "quit":
            break
    wb.stop()
    return 0


def _ask(proc: subprocess.Popen, line: str | None = None) -> dict:
    if line is not None:
        proc.stdin.write(line + "\n")
        proc.stdin.flush()
    for out in proc.stdout:
        if out.startswith(PREFIX):
            return json.loads(out[len(PREFIX):])
    raise RuntimeError(f"the workbench process ended (exit code {proc.wait()})")


def measure(robot: str = "lola", seconds: float = 10.0, viewport: tuple[int, int] = (1280, 800),
            scenario: str | None = None, fps: float = 50.0) -> dict:
    """Run the live loop with one page for `seconds` of wall time at 1x; return the figures.

    The workbench runs in its own process, as `footlab serve` does: the browser driver's Python side then
    shares no interpreter lock with the sim thread."""
    from playwright.sync_api import sync_playwright

    chromium = shutil.which("chromium") or "/usr/bin/chromium"
    scenario = scenario or scenarios.for_robot(robot)[0].name
    root = Path(__file__).resolve().parents[1]
    proc = subprocess.Popen([sys.executable, "-m", "app.bench_live", "--child", robot, scenario, str(fps)],
                            cwd=root, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)
    load0 = os.getloadavg()
    counter = FrameCounter()
    try:
        url = _ask(proc)["url"]
        with sync_playwright() as p:
            browser = p.chromium.launch(executable_path=chromium, args=FLAGS, headless=True)
            page = browser.new_page(viewport={"width": viewport[0], "height": viewport[1]})
            page.add_init_script(RAF_COUNTER)
            page.on("websocket", lambda ws: ws.on("framereceived", counter))
            t_connect = time.perf_counter()
            page.goto(url)
            page.wait_for_selector("canvas")
            page.get_by_text("Connected").wait_for(timeout=60000)
            t_connect = time.perf_counter() - t_connect
            page.wait_for_timeout(2000)  # first draws and shader compiles
            raf0, frames0, pose0 = page.evaluate("window.__footlabFrames"), counter.frames, counter.pose_frames
            wall0 = time.perf_counter()
            _ask(proc, "go")
            page.wait_for_timeout(seconds * 1000.0)  # also delivers the websocket events to the counter
            server = _ask(proc, "stop")
            wall = time.perf_counter() - wall0
            raf = page.evaluate("window.__footlabFrames") - raf0
            frames, pose = counter.frames - frames0, counter.pose_frames - pose0
            browser.close()
        _ask_quit(proc)
    finally:
        if proc.poll() is None:
            proc.kill()
    return {
        "robot": robot, "scenario": scenario, "speed": 1.0, **server, "rtf": server["sim_s"] / server["wall_s"],
        "scene_updates_received_hz": pose / wall, "ws_frames_received_hz": frames / wall,
        "page_animation_frames_hz": raf / wall, "undecoded_frames": counter.errors, "page_connect_s": t_connect,
        "viewport": list(viewport), "cpu_count": os.cpu_count(), "loadavg_before": load0,
        "loadavg_after": os.getloadavg(),
        "targets": {"rtf_min": 1.0, "max_lag_ms": 100.0, "scene_updates_received_hz_min": 30.0},
    }


def _ask_quit(proc: subprocess.Popen) -> None:
    try:
        proc.stdin.write("quit\n")
        proc.stdin.flush()
        proc.wait(timeout=15)
    except (OSError, subprocess.TimeoutExpired):
        proc.kill()


def report_text(r: dict) -> str:
    ok = lambda c: "ok" if c else "MISSED"  # noqa: E731
    return "\n".join([
        f"live workbench, {r['robot']} {r['scenario']} at 1x, one headless chromium page "
        f"{r['viewport'][0]}x{r['viewport'][1]}, {r['wall_s']:.1f} s wall:",
        f"  real-time factor held  {r['rtf']:.3f}  (target >= 1.0: {ok(r['rtf'] >= 0.995)})",
        f"  longest lag            {r['max_lag_ms']:.0f} ms, {r['time_behind_over_100ms_s']:.2f} s spent "
        f"> 100 ms behind, {r['resyncs']} re-anchors  (target < 100 ms: {ok(r['max_lag_ms'] < 100)})",
        f"  scene updates          sent {r['scene_updates_sent_hz']:.1f} Hz, received by the page "
        f"{r['scene_updates_received_hz']:.1f} Hz  (target >= 30 Hz: {ok(r['scene_updates_received_hz'] >= 30)})",
        f"  page                   {r['page_animation_frames_hz']:.1f} animation frames/s, "
        f"{r['ws_frames_received_hz']:.1f} websocket frames/s, connected in {r['page_connect_s']:.1f} s",
        f"  controller step        median {r['controller_step_us']['median']:.0f} us, "
        f"p99 {r['controller_step_us']['p99']:.0f} us; status {r['status']}",
        f"  machine                {r['cpu_count']} cores, load average {r['loadavg_before'][0]:.1f} before, "
        f"{r['loadavg_after'][0]:.1f} after",
    ])


def main(cmd: Any) -> int:
    """Entry for `footlab bench --live` (cmd: `app.cli.Bench`; `seconds` is the wall-clock window at 1x)."""
    r = measure(cmd.robot, float(cmd.seconds))
    print(report_text(r))
    if getattr(cmd, "json", False):
        print(json.dumps(r, default=float))
    return 0


if __name__ == "__main__":
    if len(sys.argv) == 5 and sys.argv[1] == "--child":
        sys.exit(_child(sys.argv[2], sys.argv[3], float(sys.argv[4])))
    sys.exit("usage: footlab bench --robot lola --live [--json]")
