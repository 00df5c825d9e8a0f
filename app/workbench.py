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
"""
from __future__ import annotations

import collections
import contextlib
import html
import logging
import math
import os
import re
import threading
import time
import traceback
import warnings
from dataclasses import dataclass, field
from typing import Any, Callable

import mujoco
import numpy as np
import viser

from app import meshes, presets, scenarios
from controllers.params import InvalidParam, Param
from models.terrain import Board

log = logging.getLogger("footlab.workbench")

SPEEDS: dict[str, float] = {"0.1x": 0.1, "0.25x": 0.25, "0.5x": 0.5, "1x": 1.0, "as fast as possible": math.inf}
FEET = ("left", "right")
FOOT_RGB = ((30, 90, 230), (220, 40, 30))
PAD_RGB = {"open": (90, 90, 95), "raw": (70, 160, 255), "enh": (255, 160, 0), "both": (40, 190, 70)}
BOARD_RGB = (194, 153, 107)
LAYOUTS = ("heel-only", "toe-only", "step-down", "uneven plate")


# ----- pure helpers: geometry of the plan, boards and overlays ------------------------------------------
def next_touchdown(pattern: Any, t: float, foot: int) -> tuple[int, np.ndarray] | None:
    """Sample index and planned TCP position (3,) [m] of foot `foot`'s next planned touchdown after `t`:
    the end of its current swing, or of its next one. None when the plan has no touchdown of it left."""
    k = pattern.index(t)
    sw = np.asarray(pattern.swing)
    ends = np.flatnonzero((sw[k:-1] == foot) & (sw[k + 1:] != foot)) + k + 1
    if len(ends) == 0:
        return None
    k_td = int(ends[0])
    return k_td, np.asarray(pattern.foot_pos[k_td, foot], float).copy()


def next_landing(session: Any, foot: int) -> tuple[float, np.ndarray] | None:
    """Time [s] (nan if unknown) and position (3,) [m] where `foot` lands next, robot-agnostic: from the
    planned pattern when the session has one (LOLA), else from the controller's "next_footstep" signal for
    the swinging foot (Hume's PIP planner: swing foot = 1 - "stance"). None when there is no landing to come."""
    pattern = getattr(session, "pattern", None)
    if pattern is not None:
        nxt = next_touchdown(pattern, session.t, foot)
        return None if nxt is None else (nxt[0] * pattern.dt, nxt[1])
    sig = session.controller.signals
    nf, stance = sig.get("next_footstep"), sig.get("stance")
    if nf is None or stance is None or int(stance) == foot:
        return None
    return float("nan"), np.asarray(nf, float).copy()


def foot_index(session: Any, side: int) -> int:
    """The robot's index of its left (side 0) or right (side 1) foot: the one further to +y or -y now.
    LOLA numbers its feet left 0, right 1; Hume right 0, left 1 (the papers' conventions)."""
    pattern = getattr(session, "pattern", None)
    if pattern is not None:
        y = np.asarray(pattern.foot_pos[pattern.index(session.t), :, 1])
    else:
        feet = session.controller.signals.get("feet")
        if feet is None:
            return side
        y = np.asarray(feet)[:, 1]
    return int(np.argmax(y)) if side == 0 else int(np.argmin(y))


def touchdowns_after(pattern: Any, t: float) -> list[tuple[int, int, np.ndarray]]:
    """All planned touchdowns after `t` in time order: (sample index, foot, TCP position (3,))."""
    k = pattern.index(t)
    sw = np.asarray(pattern.swing)
    out = []
    for f in (0, 1):
        for e in np.flatnonzero((sw[k:-1] == f) & (sw[k + 1:] != f)) + k + 1:
            out.append((int(e), f, np.asarray(pattern.foot_pos[e, f], float).copy()))
    return sorted(out, key=lambda r: r[0])


def board_aabb(b: Board, margin: float = 0.0) -> np.ndarray:
    """(2, 3) world box [min, max] of a board (yaw included), grown by `margin` [m]."""
    c, s = abs(math.cos(b.yaw)), abs(math.sin(b.yaw))
    hx, hy = c * b.length / 2 + s * b.width / 2, s * b.length / 2 + c * b.width / 2
    lo = np.array([b.x - hx, b.y - hy, b.z0]) - margin
    hi = np.array([b.x + hx, b.y + hy, b.z0 + b.height]) + margin
    return np.stack([lo, hi])


def overlapping(box: np.ndarray, boxes: np.ndarray) -> np.ndarray:
    """Mask of the boxes (k, 2, 3) that overlap `box` (2, 3)."""
    if len(boxes) == 0:
        return np.zeros(0, bool)
    return np.all((boxes[:, 0] < box[1]) & (boxes[:, 1] > box[0]), axis=1)


def convex_hull(points: np.ndarray) -> np.ndarray:
    """Counter-clockwise convex hull (k, 2) of 2-D points (Andrew's monotone chain)."""
    pts = sorted(set(map(tuple, np.round(np.asarray(points, float), 6))))
    if len(pts) <= 2:
        return np.array(pts, float).reshape(-1, 2)

    def cross(o, a, b):
        return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

    lower, upper = [], []
    for p in pts:
        while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
            lower.pop()
        lower.append(p)
    for p in reversed(pts):
        while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
            upper.pop()
        upper.append(p)
    return np.array(lower[:-1] + upper[:-1], float)


def loop_segments(poly: np.ndarray, z: float) -> np.ndarray:
    """Closed polygon (k, 2) -> line segments (k, 2, 3) at height z."""
    p3 = np.column_stack([poly, np.full(len(poly), z)])
    return np.stack([p3, np.roll(p3, -1, axis=0)], axis=1)


def rect_segments(centre: np.ndarray, half: tuple[float, float], z: float) -> np.ndarray:
    """Axis-aligned rectangle outline (4, 2, 3) around `centre` (2,) with half sizes (hx, hy)."""
    hx, hy = half
    corners = np.array([[hx, hy], [-hx, hy], [-hx, -hy], [hx, -hy]]) + np.asarray(centre[:2])
    return loop_segments(corners, z)


def layout_boards(kind: str, pattern: Any, t: float, foot: int, height: float, length: float,
                  width: float) -> list[Board]:
    """Boards of one of the paper's layouts, placed relative to the next planned touchdowns of `foot`.

    heel-only: the board's front edge under the TCP, so the heel pads land on it and the toe pads in the air.
    toe-only: its rear edge under the TCP. step-down: a platform under the next two touchdowns (one per foot)
    that the robot steps onto unexpectedly and then steps down from. uneven plate: plates of 25-100 % of
    `height` under the next four touchdowns, shifted +-3..6 cm so each one is a partial foothold.
    """
    nxt = next_touchdown(pattern, t, foot)
    if nxt is None:
        raise ValueError(f"the plan has no touchdown of the {FEET[foot]} foot left")
    _, p = nxt
    if kind == "heel-only":
        return [Board(p[0] - length / 2, p[1], length, width, height)]
    if kind == "toe-only":
        return [Board(p[0] + length / 2, p[1], length, width, height)]
    tds = [td for td in touchdowns_after(pattern, t) if td[0] >= nxt[0]]
    if kind == "step-down":
        if len(tds) < 2:
            raise ValueError("the plan has fewer than two touchdowns left")
        xs = [tds[0][2][0], tds[1][2][0]]
        ys = [pattern.foot_pos[tds[0][0], f, 1] for f in (0, 1)]
        x0, x1 = min(xs) - 0.15, max(xs) + 0.15
        y0, y1 = min(ys) - width / 2, max(ys) + width / 2
        return [Board((x0 + x1) / 2, (y0 + y1) / 2, x1 - x0, y1 - y0, height)]
    if kind == "uneven plate":
        scale, dx = (1.0, 0.5, 0.75, 0.25), (0.06, -0.06, 0.03, -0.03)
        return [Board(td[2][0] + dx[i], td[2][1], min(length, 0.25), width, max(height * scale[i], 0.002))
                for i, td in enumerate(tds[:4])]
    raise ValueError(f"unknown layout {kind!r}; known: {', '.join(LAYOUTS)}")


def slider_step(p: Param) -> float:
    """A decimal step that gives about 200-2000 positions over the range and hits the paper value."""
    if p.kind == "int":
        return 1
    span = p.hi - p.lo
    step = 10.0 ** math.floor(math.log10(span / 200.0)) if span > 0 else 1.0
    for _ in range(6):
        n = (p.default - p.lo) / step
        if abs(n - round(n)) < 1e-6:
            break
        step /= 10.0
    return step


def param_hint(p: Param) -> str:
    sym = f"{p.symbol}, " if p.symbol else ""
    return (f"{p.name}: {p.doc} ({sym}[{p.unit}], eq. {p.equation or '-'}; range {p.range_text()}; "
            f"paper value {p.default:g})")


def param_label(p: Param) -> str:
    """Slider label: the key, then the symbol, unit and equation, all visible."""
    parts = [p.name]
    if p.symbol:
        parts.append(p.symbol)
    if p.unit and p.unit != "1":
        parts.append(f"[{p.unit}]")
    if p.equation and p.equation[0] in "(F":
        parts.append(p.equation)
    return " ".join(parts)


# ----- real-time pacing ----------------------------------------------------------------------------------
@dataclass
class LoopStats:
    """What the sim thread measured since `reset()`. Lags are wall time behind the real-time target [s]."""

    wall0: float = 0.0
    sim0: float = 0.0
    ticks: int = 0
    max_lag: float = 0.0
    lag_over_100ms_s: float = 0.0
    resyncs: int = 0
    resync_s: float = 0.0
    lags: collections.deque = field(default_factory=lambda: collections.deque(maxlen=20000))

    def reset(self, sim_t: float) -> None:
        self.wall0, self.sim0, self.ticks = time.perf_counter(), sim_t, 0
        self.max_lag = self.lag_over_100ms_s = self.resync_s = 0.0
        self.resyncs = 0
        self.lags.clear()


@dataclass
class Snapshot:
    """What the scene thread draws, copied under the lock."""

    t: float
    body_pos: np.ndarray
    body_quat: np.ndarray
    pad_pos: np.ndarray
    pad_quat: np.ndarray
    tcp_pos: np.ndarray
    tcp_mat: np.ndarray
    com: np.ndarray
    com_plan: np.ndarray
    geom_force: np.ndarray  # (g, 3) world force on each robot collision geom [N]
    geom_force_at: np.ndarray  # (g, 3) force-weighted contact point
    contact_pts: np.ndarray  # (c, 3)
    signals: dict
    touchdowns: list
    boards: list
    status: str


class Workbench:
    """The live workbench: one viser server, one session, a sim thread and a scene thread.

    Args:
        robot, scenario, variant: what to run (scenario None: the robot's first).
        host, port: where viser listens (loopback unless told otherwise).
        speed: real-time factor target (math.inf: as fast as possible).
        fps: scene updates per second.
        start_paused: wait for Play before the first tick.
        record: passed on to the telemetry hooks (`footlab serve --no-record` sets it False).
        resync_s: behind real time by more than this [s], the loop re-anchors (counted on the status line).
        sim_nice: nice value asked for the sim and scene threads (Linux, root only below 0; None: leave it).
            A software-rendered browser on the same 2 cores (chromium raises its own threads to nice -8)
            otherwise starves the 1 kHz loop.
    """

    def __init__(self, robot: str = "lola", scenario: str | None = None, variant: str | None = None,
                 host: str = "127.0.0.1", port: int = 8080, speed: float = 1.0, fps: float = 50.0,
                 start_paused: bool = False, record: bool = True, resync_s: float = 2.0,
                 sim_nice: int | None = -10):
        self.robot = robot
        self.scenario = scenario or scenarios.for_robot(robot)[0].name
        self.variant = variant
        self.host, self.port = host, port
        self.speed, self.fps, self.record, self.resync_s = speed, fps, record, resync_s
        self.sim_nice = sim_nice
        self.paused = start_paused
        self.lock = threading.RLock()  # the session: sim thread, callbacks, snapshots
        self.scene_lock = threading.RLock()  # scene handles and parameter controls; taken before `lock`
        self._synced: dict[str, float] = {}
        self._quiet_depth = 0
        self._history_text = ""
        self._last_report = 0.0
        self.session_hooks: list[Callable[[Any], None]] = []
        self.messages: collections.deque = collections.deque(maxlen=3)
        self.stats = LoopStats()
        self.frames_sent = 0
        self._rerun_url: str | None = None
        self._stop = threading.Event()
        self._threads: list[threading.Thread] = []
        self._run_until: Callable[[Any], bool] | None = None
        self._push: tuple | None = None  # (body, force (3,) [N], end time [s], (data, qfrc) applied last)
        self._tick_dt: float | None = None  # sim time per tick, measured
        self._user_boards: list[Board] = []
        self._board_counter = 0
        self._anchor: tuple[float, float] | None = None
        self._rtf_window: collections.deque = collections.deque(maxlen=8)
        self.server: viser.ViserServer | None = None
        self.session = self._make_session(self.robot, self.scenario, self.variant, {})

    # ----- sessions ------------------------------------------------------------------------------------
    def _make_session(self, robot: str, scenario: str, variant: str | None, sets: dict) -> Any:
        from app.sessions import make_session

        s = make_session(robot, scenario, variant, sets)
        for hook in self.session_hooks:
            hook(s)
        return s

    def add_session_hook(self, hook: Callable[[Any], None]) -> None:
        """Call `hook(session)` now for the current session and for every new one (reset, scenario change):
        the place for telemetry to attach its observers."""
        with self.lock:
            self.session_hooks.append(hook)
            hook(self.session)

    def restart(self, robot: str | None = None, scenario: str | None = None, variant: str | None = None,
                keep_params: bool = True, keep_boards: bool = True) -> None:
        """Start the run again (a new session), keeping the edited parameters and the dropped boards."""
        robot, scenario = robot or self.robot, scenario or self.scenario
        same = robot == self.robot and scenario == self.scenario
        with self.lock:
            old = self.session
            sets = dict(old.params.values) if keep_params and same else {}
            if variant is not None and variant != old.variant:  # the new variant's switches win
                for switches in old.scenario.variants.values():
                    for k in switches:
                        sets.pop(k, None)
            variant = variant or (self.variant if same else None)
            boards = [Board(**b.as_dict()) for b in self._user_boards] if keep_boards and same else []
        new = self._make_session(robot, scenario, variant, sets)
        for b in boards:
            new.add_board(b)
        with self.lock:
            rebuild_gui = (robot != self.robot or set(new.params.decls) != set(old.params.decls))
            self.robot, self.scenario, self.variant = robot, scenario, new.variant
            self.session, self._user_boards = new, boards
            if self._push is not None and self._push[3] is not None:
                self._push[3][0].qfrc_applied -= self._push[3][1]
            self._run_until, self._push, self._anchor, self._tick_dt = None, None, None, None
            self.stats.reset(new.t)
        if self.server is not None:
            self._on_new_session(rebuild_gui)

    # ----- threads -------------------------------------------------------------------------------------
    def start(self) -> "Workbench":
        self.server = viser.ViserServer(host=self.host, port=self.port, verbose=False)
        self.port = self.server.get_port()
        self._build_gui()
        self._scene = _Scene(self)
        self._scene.rebuild()
        self.stats.reset(self.session.t)
        for target, name in ((self._sim_loop, "footlab-sim"), (self._scene_loop, "footlab-scene")):
            th = threading.Thread(target=target, name=name, daemon=True)
            th.start()
            self._threads.append(th)
        return self

    def stop(self) -> None:
        self._stop.set()
        for th in self._threads:
            th.join(timeout=5.0)
        if self.server is not None:
            self.server.stop()

    @property
    def url(self) -> str:
        host = "127.0.0.1" if self.host in ("0.0.0.0", "") else self.host
        return f"http://{host}:{self.port}"

    def _raise_priority(self) -> None:
        if self.sim_nice is None:
            return
        try:  # Linux: per-thread nice value; going below 0 needs CAP_SYS_NICE (root), else nothing changes
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), self.sim_nice)
        except (OSError, AttributeError) as e:
            log.info("%s keeps the default priority (%s)", threading.current_thread().name, e)

    def _sim_loop(self) -> None:
        self._raise_priority()
        while not self._stop.is_set():
            try:
                wait = self._sim_iteration()
            except Exception as e:  # noqa: BLE001 - the sim thread must survive anything
                self.paused = True
                self.report(f"sim thread stopped the run: {type(e).__name__}: {e}", error=e)
                wait = 0.05
            if wait > 0:
                time.sleep(wait)

    def _sim_iteration(self) -> float:
        """Run the ticks that are due; return how long to sleep [s]."""
        with self.lock:
            s = self.session
            if self.paused or s.done:
                self._anchor = None
                return 0.005
            dt = self._tick_dt or float(s.sim.model.opt.timestep)
            now = time.perf_counter()
            if math.isinf(self.speed):
                n, self._anchor = 20, None
            else:
                if self._anchor is None:
                    self._anchor = (now, s.t)
                behind = self._anchor[1] + (now - self._anchor[0]) * self.speed - s.t  # sim [s]
                lag = behind / self.speed  # wall [s]
                self._record_lag(lag, now)
                if lag > self.resync_s:
                    self.stats.resyncs += 1
                    self.stats.resync_s += lag
                    self._anchor = (now, s.t)
                    log.warning("fell %.2f s behind real time; re-anchored (the sim runs slower than %gx)",
                                lag, self.speed)
                    return 0.0
                n = min(int(behind / dt + 1e-9), 10)
                if n <= 0:
                    return max(min((dt - behind) / self.speed, 0.002), 0.0002)
            for _ in range(n):
                if not self._tick(s):
                    break
        return 0.0

    def _record_lag(self, lag: float, now: float) -> None:
        st = self.stats
        st.max_lag = max(st.max_lag, lag)
        if st.lags and lag > 0.1:
            st.lag_over_100ms_s += now - st.lags[-1][0]
        st.lags.append((now, lag))

    def _tick(self, s: Any) -> bool:
        """One servo tick with the push force applied; False to stop this batch."""
        if self._push is not None:
            self._apply_push(s)
        t0 = s.t
        s.tick()
        if s.t > t0:
            self._tick_dt = s.t - t0
        self.stats.ticks += 1
        if self._run_until is not None and self._run_until(s):
            self._run_until, self.paused = None, True
            return False
        return not s.done

    def _apply_push(self, s: Any) -> None:
        """The push as generalized forces (`qfrc_applied`) of the force at the root body's CoM: the sims
        write `xfrc_applied` themselves (Hume's supported start), `qfrc_applied` is left to us."""
        body, force, t_end, last = self._push
        m, d = s.sim.model, s.sim.data
        if last is not None and last[0] is d:
            d.qfrc_applied -= last[1]
        if s.t < t_end - 1e-9:
            q = np.zeros(m.nv)
            mujoco.mj_applyFT(m, d, force, np.zeros(3), d.xipos[body].copy(), body, q)
            d.qfrc_applied += q
            self._push = (body, force, t_end, (d, q))
        else:
            self._push = None

    def _scene_loop(self) -> None:
        self._raise_priority()  # light (2-3 ms a frame), but starved by a software-rendering browser otherwise
        period, next_t, last_status = 1.0 / self.fps, time.perf_counter(), 0.0
        while not self._stop.is_set():
            try:
                with self.scene_lock:
                    self._scene.draw()
                    self.frames_sent += 1
                    now = time.perf_counter()
                    if now - last_status > 0.25:
                        last_status = now
                        self._update_status()
            except Exception as e:  # noqa: BLE001 - keep drawing whatever happens
                self.report(f"scene update failed: {type(e).__name__}: {e}", error=e)
                time.sleep(0.5)
            next_t += period
            delay = next_t - time.perf_counter()
            if delay < -period:
                next_t = time.perf_counter()
            time.sleep(max(delay, 0.001))

    # ----- messages and callback guard -----------------------------------------------------------------
    def report(self, text: str, client: Any = None, error: BaseException | None = None,
               level: str = "error") -> None:
        """Show a message in the page (message box for every tab, a notification for `client` or all) and log."""
        now = time.monotonic()
        if self.messages and self.messages[0][2] == text and now - self._last_report < 5.0:
            return  # the same failure again (a scene thread retrying): logged and shown once
        self._last_report = now
        if error is not None:
            log.error("%s\n%s", text, "".join(traceback.format_exception(error)))
        else:
            (log.warning if level == "error" else log.info)(text)
        try:
            t = self.session.t
        except Exception:  # noqa: BLE001
            t = float("nan")
        self.messages.appendleft((t, level, text))
        if self.server is None:
            return
        try:
            lines = [f"{'⚠️' if lv == 'error' else 'ℹ️'} t={tt:.3f} s: {msg}" for tt, lv, msg in self.messages]
            self._gui["messages"].content = "  \n".join(lines)
            self._gui["messages"].visible = True
            clients = [client] if client is not None else list(self.server.get_clients().values())
            for c in clients:
                try:
                    c.add_notification("Refused" if level == "error" else "Note", text, auto_close_seconds=8.0,
                                       color="red" if level == "error" else "blue")
                except Exception:  # noqa: BLE001 - a tab that just closed
                    pass
        except Exception:  # noqa: BLE001
            log.exception("could not show a message in the page")

    def guard(self, fn: Callable[[Any], None]) -> Callable[[Any], None]:
        """Wrap a GUI callback: refusals (InvalidParam, ValueError) and crashes are shown, never raised."""

        def wrapped(event: Any = None) -> None:
            client = getattr(event, "client", None)
            try:
                fn(event)
            except (InvalidParam, ValueError, KeyError) as e:
                self.report(str(e.args[0] if isinstance(e, KeyError) and e.args else e), client)
            except Exception as e:  # noqa: BLE001
                self.report(f"{type(e).__name__}: {e} (see the server log)", client, error=e)

        return wrapped

    # ----- rerun hook ----------------------------------------------------------------------------------
    @property
    def rerun_url(self) -> str | None:
        return self._rerun_url

    @rerun_url.setter
    def rerun_url(self, url: str | None) -> None:
        """Set by the telemetry module: shows a link to the rerun viewer in the page."""
        self._rerun_url = url
        if self.server is not None:
            h = self._gui["rerun"]
            h.content = f"[Open the rerun viewer]({url})" if url else ""
            h.visible = bool(url)

    # ----- GUI -----------------------------------------------------------------------------------------
    def _build_gui(self) -> None:
        srv, g = self.server, {}
        self._gui = g
        srv.gui.configure_theme(control_width="large", show_share_button=False)
        srv.initial_camera.position = (1.4, -1.9, 1.25)
        srv.initial_camera.look_at = (0.0, 0.0, 0.6)
        srv.scene.configure_environment_map("warehouse", environment_intensity=0.35)
        srv.scene.configure_default_lights(True, cast_shadow=True)
        g["status"] = srv.gui.add_html("<div>starting…</div><div>&nbsp;</div><div>&nbsp;</div>")
        g["messages"] = srv.gui.add_markdown("", visible=False)
        g["rerun"] = srv.gui.add_markdown("", visible=False)
        tabs = srv.gui.add_tab_group()
        with tabs.add_tab("Run", viser.Icon.PLAYER_PLAY):
            self._build_transport()
            self._build_push()
        self._gains_tab = tabs.add_tab("Gains", viser.Icon.ADJUSTMENTS)
        with self._gains_tab:
            self._build_presets()
        with tabs.add_tab("Boards", viser.Icon.BOX):
            self._build_boards()
        with tabs.add_tab("Overlays", viser.Icon.EYE):
            self._build_overlays()
        self._build_param_gui()

    def _build_transport(self) -> None:
        srv, g, G = self.server, self._gui, self.guard
        g["play"] = srv.gui.add_button("Play", icon=viser.Icon.PLAYER_PLAY)
        g["pause"] = srv.gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
        g["tick"] = srv.gui.add_button("One servo tick", icon=viser.Icon.PLAYER_TRACK_NEXT,
                                       hint="advance one servo tick (1 ms for LOLA) and stay paused")
        g["gait"] = srv.gui.add_button("One gait step", icon=viser.Icon.PLAYER_SKIP_FORWARD,
                                       hint="run to the start of the next gait step, then pause")
        g["reset"] = srv.gui.add_button("Reset", icon=viser.Icon.REFRESH, color="red",
                                        hint="start the run again; edited parameters and dropped boards are kept")
        speed_name = next((k for k, v in SPEEDS.items() if v == self.speed), "1x")
        g["speed"] = srv.gui.add_dropdown("Speed", list(SPEEDS), initial_value=speed_name)
        options = [f"{s.robot} · {s.name}" for s in scenarios.SCENARIOS.values()]
        g["scenario"] = srv.gui.add_dropdown("Scenario", options, initial_value=f"{self.robot} · {self.scenario}",
                                             hint="picking one starts it (the robot changes with it)")
        g["variant"] = srv.gui.add_dropdown("Variant", list(self.session.scenario.variants) or [self.session.variant],
                                            initial_value=self.session.variant,
                                            hint="ref: all paper methods off; new: on. Picking one restarts.")
        g["play"].on_click(G(lambda e: self._set_paused(False)))
        g["pause"].on_click(G(lambda e: self._set_paused(True)))
        g["tick"].on_click(G(lambda e: self.single_tick()))
        g["gait"].on_click(G(lambda e: self.gait_step()))
        g["reset"].on_click(G(lambda e: self.restart()))
        g["speed"].on_update(G(lambda e: self._set_speed(g["speed"].value)))
        g["scenario"].on_update(G(lambda e: self._pick_scenario(g["scenario"].value)))
        g["variant"].on_update(G(lambda e: self._pick_variant(g["variant"].value)))

    def _build_push(self) -> None:
        srv, g = self.server, self._gui
        with srv.gui.add_folder("Push the torso"):
            g["push_impulse"] = srv.gui.add_slider("impulse [N s]", 0.0, 60.0, 1.0, 15.0)
            g["push_dir"] = srv.gui.add_slider("direction [deg]", -180.0, 180.0, 5.0, 90.0,
                                               hint="0 = +x (walking direction), 90 = +y (to the left)")
            g["push_ms"] = srv.gui.add_slider("duration [ms]", 5.0, 100.0, 5.0, 20.0)
            g["push"] = srv.gui.add_button("Push", icon=viser.Icon.HAND_FINGER)
        g["push"].on_click(self.guard(lambda e: self.push(g["push_impulse"].value, g["push_dir"].value,
                                                          g["push_ms"].value / 1000.0)))

    def _build_presets(self) -> None:
        srv, g, G = self.server, self._gui, self.guard
        srv.gui.add_markdown("<small>A change applies at the next control tick and is kept in the history with "
                             "its sim time. Values read only when the controller plans (LOLA's walking pattern) "
                             "apply at the next Reset. Hover a control for its meaning, range and paper value."
                             "</small>")
        g["set_text"] = srv.gui.add_text("Set KEY=VALUE", "", hint="e.g. hybrid.delta=0.04; applies at the next tick")
        g["history"] = srv.gui.add_markdown("*no edits yet*")
        with srv.gui.add_folder("Presets", expand_by_default=False):
            g["save"] = srv.gui.add_button("Save preset", icon=viser.Icon.DOWNLOAD,
                                           hint="download the whole parameter set as TOML (also shown below)")
            g["load"] = srv.gui.add_upload_button(
                "Load preset", icon=viser.Icon.UPLOAD, mime_type=".toml",
                hint="a TOML preset; refused whole if one key is unknown or out of range")
            g["toml"] = srv.gui.add_text("TOML", "", multiline=True)
            g["apply_toml"] = srv.gui.add_button("Apply TOML text")
            g["defaults"] = srv.gui.add_button("Reset to paper values", color="orange")
        g["set_text"].on_update(G(lambda e: self._set_from_text(g["set_text"].value, e)))
        g["save"].on_click(G(self._save_preset))
        g["load"].on_upload(G(lambda e: self.load_preset(g["load"].value.content.decode("utf-8"), e)))
        g["apply_toml"].on_click(G(lambda e: self.load_preset(g["toml"].value, e)))
        g["defaults"].on_click(G(lambda e: self.reset_defaults()))

    def _build_param_gui(self) -> None:
        """One slider per registry parameter, grouped by section; method switches as checkboxes."""
        for h in getattr(self, "_param_folders", []):
            h.remove()
        self._param_folders, self._param_handles = [], {}
        ps = self.session.params
        sections: dict[str, list[Param]] = {}
        for p in ps.decls.values():
            sections.setdefault("Methods" if p.kind == "bool" else (p.section or "Other"), []).append(p)
        order = ["Methods"] + [s for s in sections if s != "Methods"]
        with self._gains_tab:
            for sec in order:
                if sec not in sections:
                    continue
                folder = self.server.gui.add_folder(sec, expand_by_default=sec == "Methods")
                self._param_folders.append(folder)
                with folder:
                    for p in sections[sec]:
                        self._param_handles[p.name] = self._param_control(p, ps[p.name])

    def _param_control(self, p: Param, value: float):
        srv = self.server
        if p.kind == "bool":
            h = srv.gui.add_checkbox(param_label(p), bool(value), hint=param_hint(p))
        else:
            step = slider_step(p)
            init = int(value) if p.kind == "int" else float(value)
            lo, hi = (int(p.lo), int(p.hi)) if p.kind == "int" else (p.lo, p.hi)
            h = srv.gui.add_slider(param_label(p), lo, hi, step, init, hint=param_hint(p))
        h.on_update(self.guard(lambda e, name=p.name, h=h: self._on_param_control(name, h, e)))
        return h

    def _on_param_control(self, name: str, handle: Any, event: Any) -> None:
        v = float(handle.value)
        with self.lock:
            p, cur = self.session.params.decls.get(name), self.session.params.values.get(name)
        if p is None or v == cur:
            return
        tol = 1e-9 * (p.hi - p.lo)
        if p.lo - tol <= v <= p.hi + tol:  # a slider end with float noise
            v = min(max(v, p.lo), p.hi)
        try:
            self.set_param(name, v)
        except InvalidParam:
            handle.value = bool(cur) if isinstance(handle.value, bool) else cur
            raise

    def _build_boards(self) -> None:
        srv, g, G = self.server, self._gui, self.guard
        g["board_h"] = srv.gui.add_slider("height [cm]", 0.1, 8.0, 0.1, 3.0)
        g["board_l"] = srv.gui.add_number("length [m]", 0.30, min=0.05, max=2.0, step=0.01)
        g["board_w"] = srv.gui.add_number("width [m]", 0.20, min=0.05, max=2.0, step=0.01)
        g["drop_l"] = srv.gui.add_button("Drop board under left foot", icon=viser.Icon.ARROW_BAR_TO_DOWN)
        g["drop_r"] = srv.gui.add_button("Drop board under right foot", icon=viser.Icon.ARROW_BAR_TO_DOWN)
        with srv.gui.add_folder("Paper layouts"):
            g["layout"] = srv.gui.add_dropdown("layout", list(LAYOUTS))
            g["layout_foot"] = srv.gui.add_dropdown("foot", list(FEET), initial_value="right")
            g["layout_go"] = srv.gui.add_button("Place layout")
        g["clear_boards"] = srv.gui.add_button("Delete all boards")
        self._boards_folder = srv.gui.add_folder("Boards in the scene")
        with self._boards_folder:
            g["no_boards"] = srv.gui.add_markdown("*none*")
        g["drop_l"].on_click(G(lambda e: self.drop_board(0)))
        g["drop_r"].on_click(G(lambda e: self.drop_board(1)))
        g["layout_go"].on_click(G(lambda e: self.place_layout(g["layout"].value,
                                                              FEET.index(g["layout_foot"].value))))
        g["clear_boards"].on_click(G(lambda e: [self.delete_board(b.name) for b in list(self._user_boards)]))

    def _build_overlays(self) -> None:
        srv, g = self.server, self._gui
        legend = (f"pads: <span style='color:rgb{PAD_RGB['both']}'>■</span> raw and enhanced closed · "
                  f"<span style='color:rgb{PAD_RGB['enh']}'>■</span> enhanced only (CoP) · "
                  f"<span style='color:rgb{PAD_RGB['raw']}'>■</span> raw only (closing delay) · "
                  f"<span style='color:rgb{PAD_RGB['open']}'>■</span> open<br>"
                  "forces: light green per pad (1 mm/N, MuJoCo), dark green measured F_z and orange desired "
                  "F_z per foot (0.5 mm/N); CoP yellow, Fig. 10 boundaries magenta; support polygon cyan; "
                  "CoM purple (planned: light purple and the path); next touchdowns yellow")
        self.overlay_checks = {}
        items = [("pads", "Pads: raw / enhanced contact"), ("cop", "CoP per foot and boundaries (Fig. 10)"),
                 ("forces", "Contact forces (measured, desired)"), ("support", "Support polygon"),
                 ("footsteps", "Planned footsteps"), ("com", "CoM and planned CoM"),
                 ("pip", "Hume: PIP-predicted CoM path and next footstep")]
        for key, label in items:
            self.overlay_checks[key] = srv.gui.add_checkbox(label, True)
        g["follow"] = srv.gui.add_checkbox("Camera follows the robot", True)
        self.overlay_checks["pip"].visible = self.robot == "hume"
        srv.gui.add_html(f"<div style='font-size:0.8em'>{legend}</div>")

    def _on_new_session(self, rebuild_gui: bool) -> None:
        g = self._gui
        s = self.session
        with self.scene_lock, self.server.atomic(), self._quiet():
            g["scenario"].value = f"{self.robot} · {self.scenario}"
            variants = list(s.scenario.variants) or [s.variant]
            if list(g["variant"].options) != variants:
                g["variant"].options = variants
            g["variant"].value = s.variant
            self.overlay_checks["pip"].visible = self.robot == "hume"
            if rebuild_gui:
                self._build_param_gui()
            self._synced = {}
            self._sync_param_controls()
            self._scene.rebuild()
        self.server.flush()

    @contextlib.contextmanager
    def _quiet(self):
        """Server-side updates of the dropdowns call their callbacks: ignore them meanwhile."""
        self._quiet_depth += 1
        try:
            yield
        finally:
            self._quiet_depth -= 1

    # ----- actions (called from callbacks and tests; all take the lock) --------------------------------------
    def _set_paused(self, paused: bool) -> None:
        with self.lock:
            self.paused, self._run_until = paused, None

    def _set_speed(self, name: str) -> None:
        with self.lock:
            self.speed, self._anchor = SPEEDS[name], None

    def _pick_scenario(self, label: str) -> None:
        if self._quiet_depth:
            return
        robot, _, name = label.partition(" · ")
        if (robot, name) != (self.robot, self.scenario):
            try:
                self.restart(robot, name)
            except ModuleNotFoundError as e:
                with self._quiet():
                    self._gui["scenario"].value = f"{self.robot} · {self.scenario}"
                raise ValueError(f"{robot} sessions are not available yet ({e})") from None

    def _pick_variant(self, variant: str) -> None:
        if not self._quiet_depth and variant != self.session.variant:
            self.restart(variant=variant)

    def single_tick(self) -> None:
        with self.lock:
            self.paused, self._run_until = True, None
            if not self.session.done:
                self._tick(self.session)

    def gait_step(self) -> None:
        """Run (at the chosen speed) until the gait step index changes, then pause."""
        with self.lock:
            s = self.session
            step0, t_max = s.controller.signals.get("step"), s.t + 3.0
            if step0 is None:
                t_stop = s.t + 0.1
                self._run_until = lambda ss: ss.t >= t_stop
            else:
                self._run_until = lambda ss: ss.controller.signals.get("step") != step0 or ss.t >= t_max
            self.paused = False

    def set_param(self, name: str, value: object) -> float:
        with self.lock:
            v = self.session.set_param(name, value)
        self._sync_param_controls([name])
        self._update_history()
        return v

    def _set_from_text(self, text: str, event: Any) -> None:
        if not text.strip():
            return
        if "=" not in text:
            raise ValueError(f"expected KEY=VALUE, got {text!r}")
        key, val = (x.strip() for x in text.split("=", 1))
        v = self.set_param(key, val)
        self.report(f"{key} = {v:g} from the next tick", getattr(event, "client", None), level="info")

    def load_preset(self, text: str, event: Any = None) -> dict:
        with self.lock:
            try:
                values = presets.apply(self.session.params, text, self.session.t)
            except InvalidParam as e:
                raise InvalidParam(f"Preset refused: {e}") from None
            for k, v in values.items():
                self.session.events.append((self.session.t, "param", f"{k}={v:g}"))
        self._sync_param_controls()
        self._update_history()
        self.report(f"preset loaded: {len(values)} values", getattr(event, "client", None), level="info")
        return values

    def preset_text(self) -> str:
        with self.lock:
            s = self.session
            return presets.dumps(s.params, header=f"Footlab preset: {s.robot} / {s.scenario.name} "
                                                 f"[{s.variant}], saved at sim time {s.t:.3f} s")

    def _save_preset(self, event: Any) -> None:
        text = self.preset_text()
        self._gui["toml"].value = text
        if event is not None and event.client is not None:
            event.client.send_file_download(f"footlab_{self.robot}_{self.scenario}.toml", text.encode())

    def reset_defaults(self) -> None:
        with self.lock:
            self.session.params.reset_defaults(self.session.t)
            self.session.events.append((self.session.t, "param", "reset to paper values"))
        self._sync_param_controls()
        self._update_history()

    def _sync_param_controls(self, names: list[str] | None = None) -> None:
        """Bring the controls to the registry values that changed since the last sync (presets, resets,
        hooks, the CLI). A control the user just moved is left alone: its registry value follows it."""
        with self.scene_lock:
            handles = getattr(self, "_param_handles", {})
            with self.lock:
                values = dict(self.session.params.values)
            for name in names or list(handles):
                h = handles.get(name)
                if h is None or name not in values or self._synced.get(name) == values[name]:
                    continue
                v = values[name]
                want = bool(v) if isinstance(h.value, bool) else (int(v) if isinstance(h.value, int) else v)
                if h.value != want:
                    h.value = want
                self._synced[name] = v

    def _update_history(self) -> None:
        with self.lock:
            hist = list(self.session.params.history[-6:])
        lines = [f"t={t:.3f} s · `{n}` {old:g} → {new:g}" for t, n, old, new in reversed(hist)]
        text = "**parameter history** (sim time)  \n" + "  \n".join(lines) if lines else "*no edits yet*"
        if self.server is not None and text != self._history_text:
            self._history_text = text
            self._gui["history"].content = text

    def push(self, impulse: float, direction_deg: float, duration: float) -> None:
        """A horizontal impulse [N s] at the root body's CoM, spread over `duration` [s] (whole ticks)."""
        if duration <= 0:
            raise ValueError("push duration must be > 0")
        with self.lock:
            s = self.session
            m = s.sim.model
            free = np.flatnonzero(m.jnt_type == mujoco.mjtJoint.mjJNT_FREE)
            body = int(m.jnt_bodyid[free[0]]) if len(free) else 1
            a = math.radians(direction_deg)
            force = impulse / duration * np.array([math.cos(a), math.sin(a), 0.0])
            self._push = (body, force, s.t + duration, None)
            s.events.append((s.t, "push", f"{impulse:g} N s at {direction_deg:g} deg over {duration * 1e3:g} ms"))

    # ----- boards --------------------------------------------------------------------------------------
    def _board_size(self, height: float | None = None, length: float | None = None,
                    width: float | None = None) -> tuple[float, float, float]:
        """Board size [m]: the arguments, else the Boards tab's fields."""
        g = getattr(self, "_gui", {})
        h = height if height is not None else g["board_h"].value / 100.0
        L = length if length is not None else float(g["board_l"].value)
        W = width if width is not None else float(g["board_w"].value)
        if not 0.0 < h <= 0.08:
            raise ValueError(f"board height {h * 100:g} cm is outside 0-8 cm")
        if not (0.05 <= L <= 2.0 and 0.05 <= W <= 2.0):
            raise ValueError(f"board length {L:g} m and width {W:g} m must lie in [0.05, 2] m")
        return h, L, W

    def _robot_boxes(self, s: Any) -> tuple[np.ndarray, list[int]]:
        m, d = s.sim.model, s.sim.data
        geoms = [g for g in range(m.ngeom) if m.geom_bodyid[g] != 0]
        return meshes.geom_world_aabbs(m, d, geoms), geoms

    def _check_clear(self, s: Any, b: Board, margin: float = 0.003) -> None:
        boxes, geoms = self._robot_boxes(s)
        hit = overlapping(board_aabb(b, margin), boxes)
        if hit.any():
            m = s.sim.model
            names = sorted({m.body(int(m.geom_bodyid[geoms[i]])).name for i in np.flatnonzero(hit)})
            raise ValueError(f"board refused: it would intersect the robot ({', '.join(names[:4])}"
                             f"{', ...' if len(names) > 4 else ''}) at its current pose")

    def _new_name(self, s: Any) -> str:
        taken = {b.name for b in s.terrain.boards}
        while True:
            self._board_counter += 1
            name = f"board{self._board_counter}"
            if name not in taken:
                return name

    def add_boards(self, boards: list[Board]) -> list[Board]:
        """Check every board against the robot's current geometry, then add them all (or none)."""
        with self.lock:
            s = self.session
            for b in boards:
                b.validate()
                self._check_clear(s, b)
            for b in boards:
                b.name = b.name or self._new_name(s)
                s.add_board(b)
                self._user_boards.append(b)
            _refresh_derived(s)
        return boards

    def drop_board(self, side: int, height: float | None = None, length: float | None = None,
                   width: float | None = None) -> Board:
        """A board where the left (side 0) or right (1) foot lands next: the end of its swing if it swings
        now, else of its next one. Sizes in [m] (default: the Boards tab). Refused if it would hit the robot."""
        h, L, W = self._board_size(height, length, width)
        with self.lock:
            s = self.session
            nxt = next_landing(s, foot_index(s, side))
            if nxt is None:
                raise ValueError(f"board refused: no landing of the {FEET[side]} foot is planned now")
            _, p = nxt
            return self.add_boards([Board(float(p[0]), float(p[1]), L, W, h)])[0]

    def place_layout(self, kind: str, side: int, height: float | None = None, length: float | None = None,
                     width: float | None = None) -> list[Board]:
        """One of the paper's board layouts (`LAYOUTS`) at the next touchdowns of the left (0) or right (1) foot."""
        h, L, W = self._board_size(height, length, width)
        with self.lock:
            s = self.session
            if getattr(s, "pattern", None) is None:
                raise ValueError("board layouts are placed on a planned walk; this robot plans step by step")
            return self.add_boards(layout_boards(kind, s.pattern, s.t, foot_index(s, side), h, L, W))

    def _find_board(self, s: Any, name: str) -> Board:
        for b in s.terrain.boards:
            if b.name == name:
                return b
        raise ValueError(f"no board named {name!r}")

    def edit_board(self, name: str, x: float | None = None, y: float | None = None, height: float | None = None,
                   length: float | None = None, width: float | None = None) -> Board:
        """Move or resize a board in place: model geom_pos/geom_size (+ rbound and aabb), spec and record."""
        with self.lock:
            s = self.session
            b = self._find_board(s, name)
            new = Board(**{**b.as_dict(), **{k: v for k, v in dict(x=x, y=y, height=height, length=length,
                                                                        width=width).items() if v is not None}})
            new.validate()
            self._check_clear(s, new, margin=0.0)
            m = s.sim.model
            g = m.geom(name).id
            m.geom_pos[g] = new.centre
            m.geom_size[g] = new.half_size
            # mj_setConst would recompute these but also resets qpos (measured): set them by hand.
            m.geom_rbound[g] = float(np.linalg.norm(new.half_size))
            m.geom_aabb[g] = np.concatenate([np.zeros(3), new.half_size])
            spec = getattr(s, "spec", None)
            if spec is not None:
                sg = spec.geom(name)
                sg.pos, sg.size = new.centre.tolist(), new.half_size.tolist()
            for k in ("x", "y", "height", "length", "width"):
                setattr(b, k, getattr(new, k))
            for ub in self._user_boards:
                if ub.name == name:
                    for k in ("x", "y", "height", "length", "width"):
                        setattr(ub, k, getattr(new, k))
            s.events.append((s.t, "board", f"{name} moved to ({b.x:.3f}, {b.y:.3f}) h={b.height:.3f}"))
            return b

    def delete_board(self, name: str) -> None:
        with self.lock:
            s = self.session
            b = self._find_board(s, name)
            if hasattr(s, "remove_board"):
                s.remove_board(name)
            else:
                spec = getattr(s, "spec", None)
                if spec is None:
                    raise ValueError("this session cannot delete boards (no spec)")
                spec.delete(spec.geom(name))
                m, d = spec.recompile(s.sim.model, s.sim.data)
                s.sim.replace_model(m, d)
                s.terrain.boards.remove(b)
                s.events.append((s.t, "board", f"{name} deleted"))
            _refresh_derived(s)
            self._user_boards = [u for u in self._user_boards if u.name != name]

    # ----- status ----------------------------------------------------------------------------------------
    def _update_status(self) -> None:
        with self.lock:
            s = self.session
            t, status, sig = s.t, s.status, s.controller.signals
            now = time.perf_counter()
            self._rtf_window.append((now, t))
            med = _recent_median(s.times)
            done = s.done
            reason = getattr(s.controller, "fall_reason", "") or getattr(s, "error", "")
            paused = self.paused
            st = self.stats
        w0, t0 = self._rtf_window[0]
        rtf = (t - t0) / (now - w0) if now - w0 > 0.2 else float("nan")
        step, swing, ds = sig.get("step"), sig.get("swing"), sig.get("ds")
        if "phase_name" in sig:  # a robot with a state machine (Hume)
            phase = f"{sig['phase_name']}, {sig.get('steps', 0)} steps"
        elif step is None or step < 0:
            phase = "standing"
        else:
            phase = f"step {step}, " + ("double support" if ds or swing in (None, -1) else f"{FEET[int(swing)]} swing")
        if status == "fell":
            state = f"<b style='color:#d00'>fell</b>: {html.escape(reason)} — press Reset"
        elif done:
            state = "<b>finished</b> (end of the plan) — press Reset"
        else:
            state = "<b>walking</b>" + (" · <b style='color:#c60'>paused</b>" if paused else "")
        slip = f" · <span style='color:#c60'>behind real time {st.resyncs}x ({st.resync_s:.1f} s)</span>" \
            if st.resyncs else ""
        line = "<div style='white-space:nowrap;overflow:hidden;text-overflow:ellipsis;padding:0 0.6em'>{}</div>"
        self._gui["status"].content = "".join(line.format(x) for x in (
            state,
            f"t = {t:.3f} s · RTF {_fmt(rtf, '.2f')} · controller {_fmt(med, '.0f')} µs{slip}",
            f"{phase} · {self.robot} · {self.scenario} [{s.variant}]"))
        self._sync_param_controls()
        self._update_history()


def _refresh_derived(s: Any) -> None:
    """`MjSpec.recompile` keeps the state but returns MjData with zero sensordata and no contacts until the
    next step: the next tick's sensors would read a 1 ms drop-out (all pads open, no foot force; enough to
    make Hume fall after a few boards). `mj_forward` recomputes them from the same state."""
    mujoco.mj_forward(s.sim.model, s.sim.data)


def _fmt(x: float, spec: str) -> str:
    return format(x, spec) if math.isfinite(x) else "-"


def _recent_median(times: Any, n: int = 500) -> float:
    """Median of the last `n` controller step times [us] of a session's `TickTimes` (nan if none)."""
    try:
        k = min(times.n, len(times.buf))
        v = times.buf[max(0, k - n):k]
        return float(np.median(v)) if len(v) else float("nan")
    except AttributeError:
        return float("nan")


class _Scene:
    """The 3-D view: robot meshes, world geoms, boards with gizmos and the overlays."""

    def __init__(self, wb: Workbench):
        self.wb = wb
        self.srv = wb.server
        self.handles: dict[str, Any] = {}
        self.board_items: dict[str, dict] = {}
        self.robot_drawn: str | None = None
        self.model_seen = None
        self.n_seg: dict[str, int] = {}
        self._tops: dict[tuple[str, int], float] = {}

    # ----- indexing (on each new model) -----
    def _index(self, s: Any) -> None:
        m = s.sim.model
        self.model_seen = m
        self.root = next((int(m.jnt_bodyid[j]) for j in range(m.njnt)
                          if m.jnt_type[j] == mujoco.mjtJoint.mjJNT_FREE), 1)
        pads = []
        for g in range(m.ngeom):
            mt = re.match(r"^([lr])_pad(\d+)$", m.geom(g).name or "")
            if mt:
                pads.append(("lr".index(mt.group(1)), int(mt.group(2)), g))
        self.pads = sorted(pads)
        self.pad_ids = np.array([g for _, _, g in self.pads], int)
        # Each pad is drawn twice: over the pad itself (seen from the side) and as a thin tile on the top of
        # its foot (seen from above, where the sole hides the pads): `pad_lift` [m] up the pad's z axis.
        size = np.array([2.0 * m.geom_size[g] for g in self.pad_ids]).reshape(-1, 3)
        self.pad_size = np.concatenate([size * 1.1 + [0, 0, 0.002], size * [0.8, 0.8, 0.0] + [0, 0, 0.003]])
        self.pad_lift = np.array([self._top_z(m, int(m.geom_bodyid[g])) + 0.0025 - m.geom_pos[g, 2]
                                  for g in self.pad_ids])
        tcps = []
        for name in ("l_tcp", "r_tcp"):
            try:
                tcps.append(m.site(name).id)
            except KeyError:
                pass
        self.tcp_ids = np.array(tcps if len(tcps) == 2 else [], int)
        # CoP and boundaries are drawn on the top of the foot too, `tcp_lift` [m] above the TCP.
        self.tcp_lift = np.array([self._top_z(m, int(m.site_bodyid[i])) + 0.005 - m.site_pos[i, 2]
                                  for i in self.tcp_ids])
        self.coll_geoms = np.array([g for g in range(m.ngeom) if m.geom_bodyid[g] != 0
                                    and (m.geom_contype[g] or m.geom_conaffinity[g])], int)
        self.coll_index = {int(g): i for i, g in enumerate(self.coll_geoms)}
        if len(self.pad_ids):
            ext = np.array([[abs(m.geom_pos[g, 0]) + m.geom_size[g, 0], abs(m.geom_pos[g, 1]) + m.geom_size[g, 1]]
                            for g in self.pad_ids])
            self.sole_half = tuple(ext.max(axis=0))
        else:
            self.sole_half = (0.11, 0.065)

    def _top_z(self, m: mujoco.MjModel, body: int) -> float:
        """Highest point [m] of a robot body's shown geoms along its own z axis (body frame), cached per robot
        (boards change the model, never the robot)."""
        key = (self.wb.robot, body)
        if key not in self._tops:
            zs = [meshes.geom_in_body(m, g)[0][:, 2].max() for g in meshes.shown_geoms(m) if m.geom_bodyid[g] == body]
            self._tops[key] = float(max(zs)) if zs else 0.0
        return self._tops[key]

    # ----- static parts -----
    def rebuild(self) -> None:
        """(Re)create everything: on start, on a new session, on a robot change."""
        wb = self.wb
        with wb.lock:
            s = wb.session
            self._index(s)
            m = s.sim.model
            robot_meshes = meshes.body_meshes(m) if self.robot_drawn != wb.robot else None
            board_names = {b.name for b in s.terrain.boards}
            planes = [g for g in range(m.ngeom) if m.geom_bodyid[g] == 0 and m.geom_size[g, 0] == 0
                      and m.geom_type[g] == mujoco.mjtGeom.mjGEOM_PLANE]
            floor_rgb = tuple(int(c * 255) for c in meshes.geom_rgba(m, planes[0])[:3]) if planes else None
            world = meshes.body_meshes(m, include_world=True, exclude=lambda g: (
                m.geom_bodyid[g] != 0 or g in planes or m.geom(g).name in board_names))
            world = [b for b in world if b.body_id == 0]
            pat = getattr(s, "pattern", None)
            steps = np.asarray(pat.footsteps, float).reshape(-1, 3) if pat is not None else np.zeros((0, 3))
            step_feet = np.asarray(pat.footstep_foot, int) if pat is not None else np.zeros(0, int)
            com_path = (np.asarray(pat.com[:: max(1, int(0.02 / pat.dt))], float) if pat is not None
                        else np.zeros((0, 3)))
        if robot_meshes is not None:
            for k in [k for k in self.handles if k.startswith("/robot/")]:
                self.handles.pop(k).remove()
            self.body_ids = np.array([bm.body_id for bm in robot_meshes], int)
            self.robot_names = [f"/robot/{bm.name}" for bm in robot_meshes]
            for bm in robot_meshes:
                self.handles[f"/robot/{bm.name}"] = self.srv.scene.add_mesh_trimesh(
                    f"/robot/{bm.name}", bm.to_trimesh())
            self.robot_drawn = wb.robot
        for k in [k for k in self.handles if k.startswith("/world/") or k.startswith("/plan/")
                  or k.startswith("/ov/")]:
            self.handles.pop(k).remove()
        self.n_seg.clear()
        for bm in world:
            self.handles["/world/static"] = self.srv.scene.add_mesh_trimesh("/world/static", bm.to_trimesh())
        # Infinite planes (the floor) are drawn by the grid's own plane: a 400 m mesh costs software WebGL
        # 50 of its 60 frames per second.
        self.handles["/world/grid"] = self.srv.scene.add_grid(
            "/world/grid", 20.0, 20.0, cell_size=0.1, section_size=1.0, infinite_grid=True, fade_distance=25.0,
            plane_color=floor_rgb or (255, 255, 255), plane_opacity=1.0 if floor_rgb else 0.0, shadow_opacity=0.25,
            position=(0.0, 0.0, -0.0005), cell_color=(175, 180, 185), section_color=(120, 125, 130))
        self._static_plan(steps, step_feet, com_path)
        self._dynamic_handles()

    def _static_plan(self, steps: np.ndarray, step_feet: np.ndarray, com_path: np.ndarray) -> None:
        sc = self.srv.scene
        if len(steps):
            segs = np.concatenate([rect_segments(p, self.sole_half, 0.002) for p in steps])
            cols = np.repeat(np.array([FOOT_RGB[f] for f in step_feet], np.uint8), 4, axis=0)
            cols = np.repeat(cols[:, None, :], 2, axis=1)
            self.handles["/plan/footsteps"] = sc.add_line_segments("/plan/footsteps", segs, cols, thickness=0.007)
        if len(com_path) > 1:
            segs = np.stack([com_path[:-1], com_path[1:]], axis=1)
            self.handles["/plan/com"] = sc.add_line_segments("/plan/com", segs, (150, 60, 200), thickness=0.006)

    def _dynamic_handles(self) -> None:
        sc, h = self.srv.scene, self.handles
        n = len(self.pad_ids)
        if n:
            box_v, box_f = meshes.primitive(mujoco.mjtGeom.mjGEOM_BOX, np.array([0.5, 0.5, 0.5]))
            h["/ov/pads"] = sc.add_batched_meshes_simple(
                "/ov/pads", box_v, box_f, np.tile([1.0, 0, 0, 0], (2 * n, 1)), np.zeros((2 * n, 3)),
                batched_scales=self.pad_size, batched_colors=np.tile(PAD_RGB["open"], (2 * n, 1)).astype(np.uint8),
                cast_shadow=False, receive_shadow=False, lod="off")
        sph_v, sph_f = meshes.primitive(mujoco.mjtGeom.mjGEOM_SPHERE, np.array([1.0, 0, 0]))
        h["/ov/cop"] = sc.add_batched_meshes_simple(
            "/ov/cop", sph_v, sph_f, np.tile([1.0, 0, 0, 0], (2, 1)), np.zeros((2, 3)),
            batched_scales=np.zeros(2), batched_colors=np.array([[255, 230, 0], [255, 230, 0]], np.uint8),
            cast_shadow=False, receive_shadow=False, lod="off")
        h["/ov/com"] = sc.add_icosphere("/ov/com", 0.035, (150, 60, 200), cast_shadow=False)
        h["/ov/com_ground"] = sc.add_icosphere("/ov/com_ground", 0.015, (150, 60, 200), cast_shadow=False)
        h["/ov/com_plan"] = sc.add_icosphere("/ov/com_plan", 0.02, (220, 180, 255), cast_shadow=False)
        h["/ov/next"] = sc.add_line_segments("/ov/next", np.zeros((8, 2, 3)), (255, 200, 0), thickness=0.008)

    def _segments(self, key: str, segs: np.ndarray, color: Any, thickness: float, visible: bool) -> None:
        """Line segments whose count changes: padded with zero-length segments to a power-of-two capacity,
        so the page re-creates the node only when the capacity grows (new nodes cost the client much more
        than new points)."""
        segs = np.asarray(segs, np.float32).reshape(-1, 2, 3)
        n = len(segs)
        cap = max(8, self.n_seg.get(key, 0))
        while cap < n:
            cap *= 2
        pad = np.repeat(segs[:1, :1] if n else np.zeros((1, 1, 3), np.float32), 2, axis=1)
        pts = np.concatenate([segs, np.repeat(pad, cap - n, axis=0)])
        if isinstance(color, tuple):
            cols = np.tile(np.array(color, np.uint8), (cap, 2, 1))
        else:
            cols = np.zeros((cap, 2, 3), np.uint8)
            cols[:n] = color
        h = self.handles.get(key)
        if h is None or self.n_seg.get(key) != cap:
            if h is not None:
                h.remove()
            self.handles[key] = self.srv.scene.add_line_segments(key, pts, cols, thickness=thickness,
                                                                 visible=visible)
            self.n_seg[key] = cap
        else:
            h.points = pts
            h.colors = cols
            h.visible = visible

    # ----- per frame -----
    def snapshot(self) -> Snapshot:
        wb = self.wb
        with wb.lock:
            s = wb.session
            m, d = s.sim.model, s.sim.data
            if m is not self.model_seen:
                self._index(s)
            gf = np.zeros((len(self.coll_geoms), 3))
            gp = np.zeros((len(self.coll_geoms), 3))
            pts, f6 = [], np.zeros(6)
            for i in range(d.ncon):
                c = d.contact[i]
                g1, g2 = int(c.geom1), int(c.geom2)
                robot = g2 if g2 in self.coll_index else (g1 if g1 in self.coll_index else None)
                if robot is None:
                    continue
                mujoco.mj_contactForce(m, d, i, f6)
                fw = c.frame.reshape(3, 3).T @ f6[:3]
                if robot == g1:
                    fw = -fw
                j = self.coll_index[robot]
                gf[j] += fw
                gp[j] += max(fw[2], 0.0) * c.pos
                if f6[0] > 1.0:
                    pts.append(c.pos.copy())
            pat = getattr(s, "pattern", None)
            com_plan = np.asarray(pat.com[pat.index(s.t)], float).copy() if pat is not None else np.full(3, np.nan)
            snap = Snapshot(
                t=s.t, body_pos=d.xpos[self.body_ids].copy(), body_quat=d.xquat[self.body_ids].copy(),
                pad_pos=d.geom_xpos[self.pad_ids].copy(), pad_quat=_mats_to_quats(d.geom_xmat[self.pad_ids]),
                tcp_pos=d.site_xpos[self.tcp_ids].copy(), tcp_mat=d.site_xmat[self.tcp_ids].copy().reshape(-1, 3, 3),
                com=d.subtree_com[self.root].copy(), com_plan=com_plan,
                geom_force=gf, geom_force_at=gp, contact_pts=np.array(pts).reshape(-1, 3),
                signals=dict(s.controller.signals), touchdowns=[next_landing(s, f) for f in (0, 1)],
                boards=[b.as_dict() for b in s.terrain.boards], status=s.status)
        return snap

    def draw(self) -> None:
        snap = self.snapshot()
        wb, h = self.wb, self.handles
        on = {k: c.value for k, c in wb.overlay_checks.items()}
        with self.srv.atomic():
            for name, pos, quat in zip(self.robot_names, snap.body_pos, snap.body_quat):
                hb = h[name]
                hb.position = pos
                hb.wxyz = quat
            self._draw_pads(snap, on.get("pads", False))
            self._draw_cop(snap, on.get("cop", False))
            self._draw_forces(snap, on.get("forces", False))
            self._draw_support(snap, on.get("support", False))
            self._draw_plan(snap, on.get("footsteps", False), on.get("com", False))
            if wb.robot == "hume":
                self._draw_pip(snap, on.get("pip", False))
            self._sync_boards(snap.boards)
            self._follow(snap)
        self.srv.flush()

    def _draw_pads(self, snap: Snapshot, visible: bool) -> None:
        hp = self.handles.get("/ov/pads")
        if hp is None:
            return
        hp.visible = visible
        if not visible:
            return
        raw = np.asarray(snap.signals.get("pads_raw", np.zeros((2, 4), bool)), bool)
        enh_code = snap.signals.get("code_enh")
        cols = np.zeros((len(self.pads), 3), np.uint8)
        for i, (f, p, _) in enumerate(self.pads):
            r = bool(raw[f, p]) if raw.shape[0] > f and raw.shape[1] > p else False
            e = bool((int(enh_code[f]) >> p) & 1) if enh_code is not None else r
            cols[i] = PAD_RGB["both" if r and e else "enh" if e else "raw" if r else "open"]
        up = np.stack([_quat_z_axis(q) for q in snap.pad_quat]) if len(snap.pad_quat) else np.zeros((0, 3))
        hp.batched_positions = np.concatenate([snap.pad_pos, snap.pad_pos + up * self.pad_lift[:, None]])
        hp.batched_wxyzs = np.concatenate([snap.pad_quat, snap.pad_quat])
        hp.batched_colors = np.concatenate([cols, cols])

    def _draw_cop(self, snap: Snapshot, visible: bool) -> None:
        hc = self.handles["/ov/cop"]
        sig = snap.signals
        if not visible or len(snap.tcp_pos) != 2:
            hc.visible = False
            self._segments("/ov/bounds", np.zeros((0, 2, 3)), (255, 60, 200), 0.004, False)
            return
        cop = sig.get("cop_foot")
        if cop is None and "lambda" in sig:  # fallback: CoP about the TCP from the measured wrench
            lam = np.asarray(sig["lambda"], float)
            with np.errstate(divide="ignore", invalid="ignore"):
                cop = np.where(lam[:, 2:3] > 30.0, np.column_stack([-lam[:, 1], lam[:, 0]]) / lam[:, 2:3], np.nan)
        cop = np.full((2, 2), np.nan) if cop is None else np.asarray(cop, float)
        pos, scl = np.zeros((2, 3)), np.zeros(2)
        for f in range(2):
            if np.all(np.isfinite(cop[f])):
                pos[f] = snap.tcp_pos[f] + snap.tcp_mat[f] @ np.array([cop[f, 0], cop[f, 1], self.tcp_lift[f] + 0.003])
                scl[f] = 0.014
        hc.batched_positions, hc.batched_scales, hc.visible = pos, scl, True
        segs = []
        for f, foot_b in enumerate(sig.get("boundaries") or []):
            for seg in _boundary_segments(foot_b):
                p3 = np.column_stack([seg, np.full(2, self.tcp_lift[f])])
                segs.append(snap.tcp_pos[f] + p3 @ snap.tcp_mat[f].T)
        self._segments("/ov/bounds", np.array(segs).reshape(-1, 2, 3), (255, 60, 200), 0.004, True)

    def _draw_forces(self, snap: Snapshot, visible: bool) -> None:
        segs, cols = [], []
        if visible:
            for j in range(len(self.coll_geoms)):
                f = snap.geom_force[j]
                if f[2] > 1.0:
                    at = snap.geom_force_at[j] / f[2]
                    segs.append([at, at + 0.001 * f])  # 1 mm per N
                    cols.append([(40, 200, 90)] * 2)
            sig = snap.signals
            if len(snap.tcp_pos) == 2:
                for key, rgb, dx in (("lambda", (0, 130, 60), -0.03), ("lambda_d", (230, 120, 0), 0.03)):
                    if key in sig:
                        lam = np.asarray(sig[key], float)
                        for f in range(2):
                            base = snap.tcp_pos[f] + snap.tcp_mat[f] @ np.array([dx, 0.0, 0.0])
                            segs.append([base, base + np.array([0.0, 0.0, 0.0005 * lam[f, 2]])])  # 0.5 mm per N
                            cols.append([rgb] * 2)
        self._segments("/ov/forces", np.array(segs).reshape(-1, 2, 3),
                       np.array(cols, np.uint8).reshape(-1, 2, 3) if cols else (40, 200, 90), 0.006, visible)

    def _draw_support(self, snap: Snapshot, visible: bool) -> None:
        segs = np.zeros((0, 2, 3))
        if visible and len(snap.contact_pts) >= 3:
            hull = convex_hull(snap.contact_pts[:, :2])
            if len(hull) >= 3:
                segs = loop_segments(hull, float(np.min(snap.contact_pts[:, 2])) + 0.003)
        self._segments("/ov/support", segs, (0, 170, 200), 0.005, visible)

    def _draw_plan(self, snap: Snapshot, footsteps: bool, com: bool) -> None:
        h = self.handles
        if "/plan/footsteps" in h:
            h["/plan/footsteps"].visible = footsteps
        nxt = [rect_segments(td[1], self.sole_half, 0.003) for td in snap.touchdowns if td is not None]
        hn = h["/ov/next"]
        if footsteps and nxt:
            segs = np.concatenate(nxt + [np.zeros((8 - 4 * len(nxt), 2, 3))]) if len(nxt) < 2 else np.concatenate(nxt)
            hn.points = segs.astype(np.float32)
        hn.visible = footsteps and bool(nxt)
        for k in ("/plan/com", "/ov/com", "/ov/com_ground", "/ov/com_plan"):
            if k in h:
                h[k].visible = com
        if com:
            h["/ov/com"].position = snap.com
            h["/ov/com_ground"].position = (snap.com[0], snap.com[1], 0.002)
            planned = bool(np.all(np.isfinite(snap.com_plan)))
            h["/ov/com_plan"].visible = planned
            if planned:
                h["/ov/com_plan"].position = snap.com_plan

    def _draw_pip(self, snap: Snapshot, visible: bool) -> None:
        sig = snap.signals
        path = np.asarray(sig.get("pip_com_path", np.zeros((0, 3))), float).reshape(-1, 3)
        segs = np.stack([path[:-1], path[1:]], axis=1) if len(path) > 1 else np.zeros((0, 2, 3))
        self._segments("/ov/pip", segs, (255, 90, 160), 0.006, visible)
        nf = sig.get("next_footstep")
        segs = rect_segments(np.asarray(nf, float), self.sole_half, 0.004) if nf is not None else np.zeros((0, 2, 3))
        self._segments("/ov/pip_step", segs, (255, 90, 160), 0.008, visible)

    def _follow(self, snap: Snapshot) -> None:
        """Keep each tab's camera target over the robot's root body; the tab's orbit and zoom stay its own."""
        if not len(snap.body_pos) or not self.wb._gui["follow"].value:
            return
        target = snap.body_pos[0, :2]
        with warnings.catch_warnings():
            warnings.filterwarnings("ignore", message="Queued a .* on a closed connection")  # a tab just closed
            for c in list(self.srv.get_clients().values()):
                try:
                    shift = target - np.asarray(c.camera.look_at)[:2]
                    if np.linalg.norm(shift) > 2e-3:
                        c.camera.position = np.asarray(c.camera.position) + np.array([shift[0], shift[1], 0.0])
                except Exception:  # noqa: BLE001 - camera not known yet, or the tab is gone
                    pass

    # ----- boards: scene items and their GUI -----
    def _sync_boards(self, boards: list[dict]) -> None:
        names = {b["name"] for b in boards}
        for name in [n for n in self.board_items if n not in names]:
            for item in self.board_items.pop(name).values():
                if hasattr(item, "remove"):
                    item.remove()
        for b in boards:
            it = self.board_items.get(b["name"])
            if it is None:
                self._add_board_items(b)
            elif it["state"] != b:
                it["box"].position = (b["x"], b["y"], b["z0"] + b["height"] / 2)
                it["box"].dimensions = (b["length"], b["width"], b["height"])
                it["gizmo"].position = (b["x"], b["y"], b["z0"] + b["height"])
                it["state"] = dict(b)
        self.wb._gui["no_boards"].visible = not boards

    def _add_board_items(self, b: dict) -> None:
        wb, sc, name = self.wb, self.srv.scene, b["name"]
        quat = (math.cos(b["yaw"] / 2), 0.0, 0.0, math.sin(b["yaw"] / 2))
        box = sc.add_box(f"/boards/{name}", dimensions=(b["length"], b["width"], b["height"]), color=BOARD_RGB,
                         position=(b["x"], b["y"], b["z0"] + b["height"] / 2), wxyz=quat)
        gizmo = sc.add_transform_controls(f"/gizmos/{name}", scale=0.25, active_axes=(True, True, False),
                                          disable_rotations=True, position=(b["x"], b["y"], b["z0"] + b["height"]))
        with wb._boards_folder:
            folder = self.srv.gui.add_folder(name)
        with folder:
            hh = self.srv.gui.add_number("height [cm]", round(b["height"] * 100, 2), min=0.1, max=8.0, step=0.1)
            ll = self.srv.gui.add_number("length [m]", round(b["length"], 3), min=0.05, max=2.0, step=0.01)
            ww = self.srv.gui.add_number("width [m]", round(b["width"], 3), min=0.05, max=2.0, step=0.01)
            dl = self.srv.gui.add_button(f"Delete {name}", color="red")
        G = wb.guard

        def moved(_e, name=name, gizmo=gizmo):
            try:
                wb.edit_board(name, x=float(gizmo.position[0]), y=float(gizmo.position[1]))
            except ValueError:
                st = self.board_items[name]["state"]
                gizmo.position = (st["x"], st["y"], st["z0"] + st["height"])
                raise

        def sized(field: str, handle: Any, scale: float) -> Callable[[Any], None]:
            def cb(_e) -> None:
                st = self.board_items[name]["state"]
                if abs(float(handle.value) / scale - st[field]) < 1e-12:
                    return
                try:
                    wb.edit_board(name, **{field: float(handle.value) / scale})
                except ValueError:
                    handle.value = round(st[field] * scale, 4)  # refused: the field shows the board again
                    raise
            return G(cb)

        gizmo.on_update(G(moved))
        hh.on_update(sized("height", hh, 100.0))
        ll.on_update(sized("length", ll, 1.0))
        ww.on_update(sized("width", ww, 1.0))
        dl.on_click(G(lambda e: wb.delete_board(name)))
        self.board_items[name] = {"box": box, "gizmo": gizmo, "folder": folder, "state": dict(b)}


def _boundary_segments(foot_boundaries: Any) -> list[np.ndarray]:
    """Boundary segments (2, 2) [m] in the foot frame from the "boundaries" signal of one foot: a list of
    (2, 2) segments, an (m, 2, 2) array, or `Boundary` records with `.segments`."""
    out = []
    items = foot_boundaries if isinstance(foot_boundaries, (list, tuple)) else [foot_boundaries]
    for it in items:
        seg = getattr(it, "segments", it)
        arr = np.asarray(seg, float)
        if arr.size and arr.size % 4 == 0:
            out.extend(arr.reshape(-1, 2, 2))
    return out


def _quat_z_axis(q: np.ndarray) -> np.ndarray:
    """Third column of the rotation of a unit quaternion (w, x, y, z)."""
    w, x, y, z = q
    return np.array([2 * (x * z + w * y), 2 * (y * z - w * x), 1 - 2 * (x * x + y * y)])


def _mats_to_quats(mats: np.ndarray) -> np.ndarray:
    out = np.zeros((len(mats), 4))
    for i, mat in enumerate(mats):
        mujoco.mju_mat2Quat(out[i], np.asarray(mat, float))
    return out


def main(cmd: Any) -> int:
    """`footlab serve`: start the workbench, print the URL, serve until Ctrl-C."""
    logging.basicConfig(level=logging.INFO, format="%(asctime)s %(name)s %(levelname)s %(message)s")
    logging.getLogger("websockets").setLevel(logging.WARNING)
    scenario = cmd.scenario or ("flat_long" if cmd.robot == "lola" else None)  # keeps walking for 2 min
    wb = Workbench(cmd.robot, scenario, host=cmd.host, port=cmd.port, record=not cmd.no_record)
    wb.start()
    live = None
    try:  # the rerun web viewer on loopback, fed live; it also writes the recording unless --no-record
        from app.telemetry import start_live_viewer

        live = start_live_viewer(None, grpc_port=cmd.port + 1, web_port=cmd.port + 2, record=not cmd.no_record)
        wb.add_session_hook(live.attach)
        wb.rerun_url = live.url
        print(f"footlab: rerun viewer at {live.url}", flush=True)
    except Exception as e:  # the workbench works without it
        log.warning("rerun live viewer not started: %s", e)
        live = None
    print(f"footlab workbench: {wb.url}  ({wb.robot} · {wb.scenario}; Ctrl-C to stop)", flush=True)
    if wb.host not in ("127.0.0.1", "localhost", "::1"):
        print(f"footlab: listening on {wb.host}, reachable from other machines", flush=True)
    try:
        while True:
            time.sleep(3600)
    except KeyboardInterrupt:
        pass
    finally:
        wb.stop()
        if live is not None:
            live.close()
    return 0
