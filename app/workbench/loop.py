"""The workbench's two threads: the sim thread holding real time, and the scene thread at `fps`.

The sim thread keeps a wall-clock anchor and runs as many ticks as sim time is behind it, so a stall is caught
up tick by tick, never skipped. Behind by more than `resync_s` (a sustained overload) it re-anchors and counts
the slip on the status line. Lags are wall time behind the real-time target [s].
"""
from __future__ import annotations

import collections
import logging
import math
import os
import threading
import time
from dataclasses import dataclass, field
from typing import Any

import mujoco
import numpy as np

log = logging.getLogger("footlab.workbench")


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


class SimLoop:
    """Workbench mixin: the sim and scene thread bodies. Uses the Workbench's `session`, `lock`, `scene_lock`,
    `paused`, `speed`, `resync_s`, `fps`, `sim_nice`, `stats`, `_stop`, `_anchor`, `_tick_dt`, `_run_until`,
    `_push`, `_scene`, `report` and `_update_status`."""

    def _raise_priority(self) -> None:
        if self.sim_nice is None:
            return
        try:  # Linux: per-thread nice value; going below 0 needs CAP_SYS_NICE (root), else nothing changes
            os.setpriority(os.PRIO_PROCESS, threading.get_native_id(), self.sim_nice)
        except (OSError, AttributeError) as e:
            log.info("%s keeps the default priority (%s)", threading.current_thread().name, e)

    # ----- the sim thread ----------------------------------------------------------------------------------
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
            dt = self._tick_dt or float(getattr(s.sim, "dt", s.sim.model.opt.timestep))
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

    # ----- the scene thread --------------------------------------------------------------------------------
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
