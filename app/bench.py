"""`footlab bench`: where the time of one servo tick goes, in one process.

Reports the `mj_step` time per control tick, timed inside the walking loop (the contacts and constraint work of
real walking), the full loop per tick (sensors + controller + physics, no GUI, no logging), their ratio, the
real-time factor, and the controller step's median and p99. A benchmark prints figures; nothing here asserts a
time. (Until Dec 2026 mj_step was timed after the walk with the last command held, ~14 us: the robot then stood
or lay still and the figure understated walking physics.)
"""
from __future__ import annotations

import time
from typing import Callable

import mujoco
import numpy as np

from app import cli


def time_ticks(sess, n: int) -> np.ndarray:
    """Wall time [s] of each of up to `n` session ticks; shorter when the session ends first. (k,)"""
    loop = np.empty(n)
    for i in range(n):
        t0 = time.perf_counter()
        if not sess.tick():
            return loop[:i]
        loop[i] = time.perf_counter() - t0
    return loop


class Timed:
    """`fn`, timed per call [s] (the first `n` calls kept): stands in for a simulator method during a bench, e.g.
    `sim.physics_step = Timed(mujoco.mj_step, n)`, so that the figure comes from the real loop."""

    def __init__(self, fn: Callable, n: int):
        self.fn, self.buf, self.n = fn, np.empty(n), 0

    def __call__(self, *args):
        t0 = time.perf_counter()
        out = self.fn(*args)
        if self.n < len(self.buf):
            self.buf[self.n] = time.perf_counter() - t0
            self.n += 1
        return out

    def times(self) -> np.ndarray:
        return self.buf[: self.n]


def bench_lola(seconds: float) -> dict:
    from app.runner import LolaSession

    # Full loop: a fresh walk, timed tick by tick; its mj_step calls are timed in place.
    sess = LolaSession("flat", "new", {"pattern.n_steps": max(2, int(seconds / 0.8) + 1)},
                       duration=seconds + 1.0)
    n = int(round(seconds / sess.sim.dt))
    k = sess.sim.substeps  # 1 at the model's servos
    physics = Timed(mujoco.mj_step, n * k)
    sess.sim.physics_step = physics
    loop = time_ticks(sess, n)
    del sess.sim.physics_step
    ctrl_med, ctrl_p99 = sess.times.stats()
    loop_us, bare_us = float(np.mean(loop) * 1e6), float(np.mean(physics.times()) * 1e6 * k)
    return {
        "robot": "lola", "sim_seconds": float(len(loop) * sess.sim.dt), "status": sess.status,
        "servo_period_us": sess.sim.dt * 1e6,
        "mj_step_us_per_tick": bare_us, "loop_us_per_tick": loop_us,
        "loop_over_mj_step": loop_us / bare_us,
        "rtf": sess.sim.dt * 1e6 / loop_us,
        "controller_step_us": {"median": ctrl_med, "p99": ctrl_p99},
    }


def main(cmd: cli.Bench) -> int:
    if cmd.live:
        from app import bench_live

        return bench_live.main(cmd)
    if cmd.telemetry:
        from app import bench_telemetry

        return bench_telemetry.main(cmd)
    if cmd.robot == "hume":
        from app import hume_bench

        return hume_bench.main(cmd)
    r = bench_lola(cmd.seconds)
    text = (f"lola bench over {r['sim_seconds']:.1f} s of walking: mj_step {r['mj_step_us_per_tick']:.1f} us/tick, "
            f"full loop {r['loop_us_per_tick']:.1f} us/tick ({r['loop_over_mj_step']:.1f}x mj_step), "
            f"real-time factor {r['rtf']:.2f}, controller median {r['controller_step_us']['median']:.0f} us, "
            f"p99 {r['controller_step_us']['p99']:.0f} us (servo period {r['servo_period_us']:.0f} us)")
    cli.emit(r, cmd.json, text)
    return 0
