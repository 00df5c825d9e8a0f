"""The workbench: one viser server, one session, a sim thread and a scene thread, and the GUI they share.

Three threads share one session (`app.sessions.make_session`) under `Workbench.lock`: the sim thread
(`app.workbench.loop`), the scene thread (`app.workbench.scene`), and viser's callback threads, which change the
session under the lock so an edit lands between two ticks and applies at the next one. Every callback runs
through `Workbench.guard`: an exception is logged and shown in the page, and never reaches the sim or scene
thread. The tabs are mixins, one per file: `transport` (Run), `gains`, `boards`, `overlays`; `status` is the
status line.
"""
from __future__ import annotations

import collections
import logging
import threading
import time
import traceback
from typing import Any, Callable

import viser

from app import scenarios
from app.workbench.boards import BoardsPanel
from app.workbench.gains import GainsPanel
from app.workbench.loop import LoopStats, SimLoop
from app.workbench.overlays import OverlaysPanel
from app.workbench.scene import Scene
from app.workbench.status import StatusLine
from app.workbench.transport import TransportPanel
from controllers.params import InvalidParam
from models.terrain import Board

log = logging.getLogger("footlab.workbench")


class Workbench(SimLoop, TransportPanel, GainsPanel, BoardsPanel, OverlaysPanel, StatusLine):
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
        self.session_hooks: list[Callable[[Any], None]] = [_attach_fall_diagnosis]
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
        self._scene = Scene(self)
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


def _attach_fall_diagnosis(session: Any) -> None:
    """Every session carries its robot's fall diagnosis (`app.diagnosis_events.attach_diagnosis`), read by the
    status line once the robot falls; its findings go on the time line as events, which the recording and the
    rerun viewer show."""
    from app import diagnosis_events

    diagnosis_events.attach_diagnosis(session)
