"""`footlab serve`: the browser workbench. The robot walks live in viser; gains, boards and pushes change the run.

Three threads share one session (`app.sessions.make_session`) under `Workbench.lock`:
- the sim thread ticks the session at the servo rate and holds real time: it keeps a wall-clock anchor and
  runs as many ticks as sim time is behind it, so a stall is caught up tick by tick, never skipped. Behind by
  more than `resync_s` (a sustained overload) it re-anchors and counts the slip on the status line;
- the scene thread copies what it draws under the lock (a few arrays), then sends it outside the lock at
  `fps` inside `server.atomic()`, with `server.flush()` after the block (STACK.md);
- viser's callback threads change the session under the lock, so an edit lands between two ticks and applies
  at the next one. Every callback runs through `Workbench.guard`: an exception is logged and shown in the
  page, and never reaches the sim or scene thread.

The workbench works from the session surface and the MJCF only (bodies, geoms, the free-floating root body),
so LOLA and Hume share it. Foot overlays read the controller signals where present: "pads_raw", "code_enh",
"cop_foot", "boundaries", "lambda", "lambda_d", "step", "swing", "ds"; Hume's "pip_com_path" and
"next_footstep". Telemetry plugs in through `add_session_hook` (called with each new session) and the
`rerun_url` property (a link in the page when set).

See also: `app.meshes` (geoms to meshes), `app.presets` (TOML presets), `app.bench_live` (the live benchmark).

The package, one concept per module: `server` (the `Workbench` class: session, threads, GUI frame),
`loop` (sim and scene threads, real-time pacing), `transport` (Run tab, push), `gains` (Gains tab, presets),
`boards` (Boards tab, board actions and scene items), `overlays` (Overlays tab and drawing), `scene`
(the 3-D view), `status` (status line), `geometry` (pure helpers), `serve` (`footlab serve`).
"""
from app.workbench.boards import BOARD_RGB, refresh_derived
from app.workbench.gains import param_hint, param_label, slider_step
from app.workbench.geometry import (FEET, LAYOUTS, board_aabb, boundary_segments, convex_hull, foot_index,
                                    layout_boards, loop_segments, mats_to_quats, next_landing, next_touchdown,
                                    overlapping, quat_z_axis, rect_segments, touchdowns_after)
from app.workbench.loop import LoopStats
from app.workbench.overlays import FOOT_RGB, PAD_RGB
from app.workbench.scene import Scene, Snapshot
from app.workbench.serve import main
from app.workbench.server import Workbench, log
from app.workbench.transport import SPEEDS

__all__ = ["BOARD_RGB", "FEET", "FOOT_RGB", "LAYOUTS", "PAD_RGB", "SPEEDS", "LoopStats", "Scene", "Snapshot",
           "Workbench", "board_aabb", "boundary_segments", "convex_hull", "foot_index", "layout_boards", "log",
           "loop_segments", "main", "mats_to_quats", "next_landing", "next_touchdown", "overlapping", "param_hint",
           "param_label", "quat_z_axis", "rect_segments", "refresh_derived", "slider_step", "touchdowns_after"]
