"""`footlab replay FILE`: scrub a recording in the rerun web viewer and in a viser workbench page.

- rerun: the rerun CLI serves the file on loopback (`rerun --serve-web --bind 127.0.0.1 ...`): its web viewer
  opens it with the blueprint stored in the recording (the scenario's layout);
- viser: the robot's meshes and link poses and the boards, read back from the .rrd (no model needed), with a
  time slider (and play/pause) that moves them.

The file is read in full before anything starts: a truncated or corrupt file gives one line on stderr naming
the file and the problem, and exit code 2 (app.recording.RecordingError through the CLI). A file without a
footer (the writer did not finish) is shown with a warning.

Ports: viser on `--port`, the rerun web viewer on port + 1, its gRPC server on port + 2.
"""
from __future__ import annotations

import signal
import sys
import threading
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from app import recording


@dataclass
class BodyTrack:
    """One link: meshes in its frame (name, vertices, faces, RGBA per vertex), and its world pose over time
    (t (n,), pos (n, 3), quat w-x-y-z (n, 4))."""

    name: str
    meshes: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]] = field(default_factory=list)
    t: np.ndarray = field(default_factory=lambda: np.zeros(0))
    pos: np.ndarray = field(default_factory=lambda: np.zeros((0, 3)))
    quat: np.ndarray = field(default_factory=lambda: np.zeros((0, 4)))

    def pose_at(self, t: float) -> tuple[np.ndarray, np.ndarray] | None:
        """The last pose at or before `t` (the first if `t` is earlier), or None without poses."""
        if not len(self.t):
            return None
        i = max(0, int(np.searchsorted(self.t, t, side="right")) - 1)
        return self.pos[i], self.quat[i]


@dataclass
class Scrub:
    """What the viser page shows: the links, the boards (t_from, board dict) and the time range [s]."""

    bodies: dict[str, BodyTrack]
    boards: list[tuple[float, dict]]
    t_start: float
    t_end: float


def load_scrub(chunks) -> Scrub:
    """Link meshes and poses and board snapshots from the chunks of a recording."""
    bodies: dict[str, BodyTrack] = {}
    poses: dict[str, list] = {}
    boards: list[tuple[float, dict]] = []
    t_lo, t_hi = np.inf, 0.0
    for ch in chunks:
        ep = ch.entity_path
        rb = ch.to_record_batch()
        names = rb.schema.names
        if not ch.is_static:
            ts = recording.time_seconds(rb)
            if len(ts):
                t_lo, t_hi = min(t_lo, float(ts.min())), max(t_hi, float(ts.max()))
        parts = ep.strip("/").split("/")
        if len(parts) == 4 and parts[:2] == ["world", "robot"] and "Mesh3D:vertex_positions" in names:
            v = np.array(rb.column("Mesh3D:vertex_positions")[0].as_py(), np.float32).reshape(-1, 3)
            f = np.array(rb.column("Mesh3D:triangle_indices")[0].as_py(), np.uint32).reshape(-1, 3)
            if "Mesh3D:vertex_colors" in names:
                c = np.array(rb.column("Mesh3D:vertex_colors")[0].as_py(), np.uint32)
                colors = np.stack([(c >> 24) & 255, (c >> 16) & 255, (c >> 8) & 255, c & 255], 1).astype(np.uint8)
            else:
                colors = np.tile(np.array([180, 180, 180, 255], np.uint8), (len(v), 1))
            bodies.setdefault(parts[2], BodyTrack(parts[2])).meshes.append((parts[3], v, f, colors))
        elif len(parts) == 3 and parts[:2] == ["world", "robot"] and "Transform3D:translation" in names:
            ts = recording.time_seconds(rb)
            tr = np.array([x[0] for x in rb.column("Transform3D:translation").to_pylist()], float)
            q = np.array([x[0] for x in rb.column("Transform3D:quaternion").to_pylist()], float)  # x, y, z, w
            poses.setdefault(parts[2], []).append((ts, tr, q[:, [3, 0, 1, 2]]))
        elif ep == "/meta/board":
            import json

            ts = recording.time_seconds(rb)
            for t, txt in zip(ts, rb.column("TextDocument:text").to_pylist()):
                d = json.loads(txt[0] if isinstance(txt, list) else txt)
                d.pop("t", None)
                boards.append((float(t), d))
    for name, parts in poses.items():
        b = bodies.setdefault(name, BodyTrack(name))
        t = np.concatenate([p[0] for p in parts])
        order = np.argsort(t, kind="stable")
        b.t, b.pos, b.quat = t[order], np.concatenate([p[1] for p in parts])[order], \
            np.concatenate([p[2] for p in parts])[order]
    return Scrub(bodies, sorted(boards, key=lambda x: x[0]), 0.0 if t_lo == np.inf else t_lo, t_hi)


class ReplayPage:
    """The viser page: link meshes, boards, a time slider and play/pause. `set_time` moves everything."""

    def __init__(self, scrub: Scrub, port: int, title: str = ""):
        import trimesh
        import viser

        self.scrub = scrub
        self.server = viser.ViserServer(host="127.0.0.1", port=port)
        sc = self.server.scene
        sc.add_grid("/floor", width=40.0, height=8.0, position=(15.0, 0.0, 0.0))
        self.frames = {}
        for name, b in scrub.bodies.items():
            self.frames[name] = sc.add_frame(f"/robot/{name}", show_axes=False)
            for gname, v, f, colors in b.meshes:
                sc.add_mesh_trimesh(f"/robot/{name}/{gname}",
                                    trimesh.Trimesh(v, f, vertex_colors=colors, process=False))
        self.boards = []
        for i, (t, d) in enumerate(scrub.boards):
            h = sc.add_box(f"/boards/{d['name']}_{i}", color=(194, 153, 107),
                           dimensions=(d["length"], d["width"], d["height"]),
                           position=(d["x"], d["y"], d.get("z0", 0.0) + d["height"] / 2),
                           wxyz=(np.cos(d.get("yaw", 0.0) / 2), 0.0, 0.0, np.sin(d.get("yaw", 0.0) / 2)))
            self.boards.append((t, d["name"], h))
        gui = self.server.gui
        if title:
            gui.add_markdown(title)
        self.slider = gui.add_slider("time [s]", min=scrub.t_start, max=max(scrub.t_end, scrub.t_start + 1e-3),
                                     step=0.01, initial_value=scrub.t_start)
        self.play = gui.add_button("Play / pause")
        self.playing = False
        self.slider.on_update(lambda _: self.set_time(self.slider.value))
        self.play.on_click(lambda _: setattr(self, "playing", not self.playing))
        self.set_time(scrub.t_start)

    def set_time(self, t: float) -> None:
        with self.server.atomic():
            for name, fr in self.frames.items():
                pose = self.scrub.bodies[name].pose_at(t)
                if pose is not None:
                    fr.position, fr.wxyz = tuple(pose[0]), tuple(pose[1])
            # The latest snapshot of each board at or before t is shown; later ones and earlier ones hidden.
            latest = {}
            for i, (tb, name, _) in enumerate(self.boards):
                if tb <= t + 1e-9:
                    latest[name] = i
            for i, (_, name, h) in enumerate(self.boards):
                h.visible = latest.get(name) == i
        self.server.flush()

    def step(self, dt: float) -> None:
        """Advance the slider while playing (real time)."""
        if self.playing:
            t = self.slider.value + dt
            self.slider.value = self.scrub.t_start if t > self.scrub.t_end else t
            self.set_time(self.slider.value)

    def close(self) -> None:
        self.server.stop()


def main(cmd) -> int:
    """`footlab replay FILE [--port P]`: serve both views until Ctrl-C or SIGTERM."""
    from app.recording import start_rerun_server_for_file, stop_process, viewer_url

    path = Path(cmd.file)
    chunks, complete = recording.read_chunks(path)  # RecordingError: one line, exit 2 (cli.main)
    contents = recording.read_recording(path)
    if not complete:
        print(f"footlab: warning: recording {path} has no footer (its writer did not finish); showing the "
              f"{contents.t_end:.2f} s it holds", file=sys.stderr)
    scrub = load_scrub(chunks)
    m = contents.meta
    port = int(cmd.port)
    rerun_proc, uri = start_rerun_server_for_file(path, grpc_port=port + 2, web_port=port + 1)
    page = None
    stop = threading.Event()
    old = {s: signal.signal(s, lambda *_: stop.set()) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        rerun_url = viewer_url(port + 1, uri)
        page = ReplayPage(scrub, port, f"**{m.robot} {m.scenario} [{m.variant}]**, seed {m.seed}, "
                                       f"{scrub.t_end:.2f} s — [rerun viewer]({rerun_url})")
        print(f"footlab replay: {path} ({m.robot} {m.scenario} [{m.variant}], {scrub.t_end:.2f} s)\n"
              f"  workbench (3D scrubbing): http://127.0.0.1:{port}\n  rerun viewer: {rerun_url}", flush=True)
        last = time.monotonic()
        while not stop.wait(0.05):
            now = time.monotonic()
            page.step(now - last)
            last = now
    finally:
        for s, h in old.items():
            signal.signal(s, h)
        if page is not None:
            page.close()
        stop_process(rerun_proc)
    return 0
