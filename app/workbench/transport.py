"""The Run tab: play/pause, one servo tick, one gait step, reset, speed, scenario and variant, and the push tool.

See also: `app.workbench.loop` (the sim thread these controls steer).
"""
from __future__ import annotations

import contextlib
import math

import mujoco
import numpy as np
import viser

from app import scenarios

SPEEDS: dict[str, float] = {"0.1x": 0.1, "0.25x": 0.25, "0.5x": 0.5, "1x": 1.0, "as fast as possible": math.inf}


class TransportPanel:
    """Workbench mixin: the transport controls, the scenario/variant pickers and the torso push.

    Uses the Workbench's `server`, `session`, `lock`, `_gui`, `guard`, `restart`, `_tick`, and sets `paused`,
    `speed`, `_run_until`, `_anchor`, `_push`."""

    # ----- GUI ---------------------------------------------------------------------------------------------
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

    @contextlib.contextmanager
    def _quiet(self):
        """Server-side updates of the dropdowns call their callbacks: ignore them meanwhile."""
        self._quiet_depth += 1
        try:
            yield
        finally:
            self._quiet_depth -= 1

    # ----- actions (called from callbacks and tests; all take the lock) -------------------------------------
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
