"""`footlab bench --robot hume`: where the time of one 0.667 ms Hume servo tick goes, in one process.

Runs the `balance` scenario (continuous stepping, estimator in the loop) for `cmd.seconds` of simulated time after
the supported start and reports, all timed inside that loop: the physics time per tick (the `sim.substeps` mj_step
calls), the SEA integration + sensors + physics (`HumeSim.step` + `read`), the full loop per tick (sensors + controller + SEAs +
physics, no GUI, no logging), the real-time factor at the 0.667 ms servo period and the controller step's median
and p99. Prints figures; asserts nothing (speed lives here, not in the tests). Targets of issue 6: RTF >= 3,
controller p99 < 667 us.
"""
from __future__ import annotations

import mujoco
import numpy as np

from app import cli
from app.bench import Timed, time_ticks


def bench_hume(seconds: float, scenario: str = "balance") -> dict:
    from app.hume_runner import HumeSession

    sess = HumeSession(scenario, None, {}, duration=seconds + 1.0)
    dt = 0.000667
    while sess.t < 0.9 and sess.tick():  # past the supported start, so the timing covers stepping
        pass
    sess.times.n = 0
    n = int(round(seconds / dt))
    k = int(sess.sim.substeps)
    # Physics and the sim adapter timed inside the loop (their cost while stepping, not after it).
    physics = sess.sim.physics_step = Timed(mujoco.mj_step, n * k)
    read, step = sess.sim.read, sess.sim.step
    t_read, t_step = Timed(read, n), Timed(step, n)
    sess.sim.read, sess.sim.step = t_read, t_step
    try:
        loop = time_ticks(sess, n)
    finally:
        del sess.sim.physics_step, sess.sim.read, sess.sim.step
    ctrl_med, ctrl_p99 = sess.times.stats()
    whole = physics.times()[: physics.n // k * k]
    bare = whole.reshape(-1, k).sum(axis=1) if len(whole) else np.full(1, np.nan)
    m_ticks = min(t_read.n, t_step.n)
    simstep = t_read.times()[:m_ticks] + t_step.times()[:m_ticks]
    loop_us, bare_us, sim_us = (float(np.mean(x) * 1e6) for x in (loop, bare, simstep))
    return {
        "robot": "hume", "scenario": scenario, "sim_seconds": float(len(loop) * dt), "status": sess.status,
        "steps": int(sess.controller.sm.steps), "servo_period_us": dt * 1e6, "physics_substeps": k,
        "mj_step_us_per_tick": bare_us, "sim_adapter_us_per_tick": sim_us, "loop_us_per_tick": loop_us,
        "loop_us_per_tick_median": float(np.median(loop) * 1e6),
        "rtf_at_median_tick": dt / float(np.median(loop)),
        "loop_over_mj_step": loop_us / bare_us, "rtf": dt * 1e6 / loop_us,
        "controller_step_us": {"median": ctrl_med, "p99": ctrl_p99},
        "targets": {"rtf": 3.0, "controller_p99_us": 667.0},
    }


def main(cmd: cli.Bench) -> int:
    r = bench_hume(cmd.seconds)
    text = (f"hume bench over {r['sim_seconds']:.1f} s of stepping ({r['steps']} steps, {r['status']}): "
            f"mj_step x{r['physics_substeps']} {r['mj_step_us_per_tick']:.1f} us/tick, sensors + SEAs + physics "
            f"{r['sim_adapter_us_per_tick']:.1f} us/tick, full loop {r['loop_us_per_tick']:.1f} us/tick "
            f"({r['loop_over_mj_step']:.1f}x mj_step; median tick {r['loop_us_per_tick_median']:.0f} us), real-time factor "
            f"{r['rtf']:.2f} (target 3; {r['rtf_at_median_tick']:.2f} at the median tick), controller "
            f"median {r['controller_step_us']['median']:.0f} us, p99 {r['controller_step_us']['p99']:.0f} us "
            f"(target < 667 us, servo period {r['servo_period_us']:.0f} us)")
    cli.emit(r, cmd.json, text)
    return 0
