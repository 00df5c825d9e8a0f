"""What the LOLA and Hume sessions share: the parameter registry of a run, tick timing, the run loop, live edits
and the robot-independent part of the result.

See also: `app.runner.LolaSession`, `app.hume_runner.HumeSession` (the two robots' sessions) and `app.sessions`
(the robot-independent entry).
"""
from __future__ import annotations

import time
from typing import Callable

import mujoco
import numpy as np

from app import scenarios
from controllers.params import InvalidParam, ParamSet
from models.terrain import Board, add_board_geom


def build_param_set(decls: list, scenario: scenarios.Scenario, variant: str, sets: dict[str, object]) -> ParamSet:
    """Registry for a run: `decls` (robot + scenario), scenario overrides, variant switches, then --set.

    Edit history is cleared after the scenario/variant layers and after --set, so a run starts with none."""
    if variant not in scenario.variants:
        raise InvalidParam(f"variant {variant!r} not offered by scenario {scenario.name}; "
                           f"allowed: {', '.join(scenario.variants) or 'none'}")
    ps = ParamSet.from_decls(decls)
    ps.update(scenario.overrides)
    ps.update(scenario.variants[variant])
    ps.history.clear()
    ps.update(sets)
    ps.history.clear()
    return ps


class TickTimes:
    """Controller step times in [us], preallocated for `n` ticks (later ticks are counted, not kept)."""

    def __init__(self, n: int):
        self.buf = np.zeros(n)
        self.n = 0

    def add(self, us: float) -> None:
        if self.n < len(self.buf):
            self.buf[self.n] = us
        self.n += 1

    def stats(self) -> tuple[float, float]:
        """(median, p99) in [us]; nan when no tick was timed."""
        v = self.buf[: min(self.n, len(self.buf))]
        return (float(np.median(v)), float(np.percentile(v, 99))) if len(v) else (float("nan"), float("nan"))


class SessionEdits:
    """What both robots' sessions share: the run loop, the live edits (parameters, boards) and the tick parts.

    A session defines tick(), result(), params, events, terrain, spec, sim, controller, times, status, error,
    duration, ticks, wall, com0, max_abs_incl, and `sim_error` (its simulator's divergence exception)."""

    progress_every = 1000  # ticks between progress callbacks
    sim_error: type[Exception] = RuntimeError

    def _bind_run(self, scenario: str | scenarios.Scenario, variant: str | None, sets: dict | None, seed: int,
                  params: ParamSet | None, build: Callable[..., ParamSet]) -> None:
        """The run's identity: scenario, variant (default: the scenario's own), seed and the parameter registry
        (`params`, or `build(scenario, variant, sets)`)."""
        self.scenario = scenarios.get(scenario) if isinstance(scenario, str) else scenario
        self.variant = variant or self.scenario.default_variant
        self.seed = seed
        self.params = params if params is not None else build(self.scenario, self.variant, sets or {})

    # ----- the loop -----------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.sim.time

    @property
    def done(self) -> bool:
        return self.status != "walking" or self.sim.data.time >= self.duration - 1e-9  # self.t, inlined

    def run(self, progress: Callable[[float], None] | None = None, until: float | None = None) -> dict:
        """Tick to the end of the run (or, with `until`, to the first tick past that sim time [s]); the result."""
        t0 = time.perf_counter()
        while self.tick():
            if progress is not None and self.ticks % self.progress_every == 0:
                progress(self.t)
            if until is not None and self.t > until + 1e-9:
                break
        self.wall += time.perf_counter() - t0
        return self.result()

    def _control(self):
        """Read the sensors and step the controller (timed); keeps both as `sensors`, `command`."""
        s = self.sim.read()
        t0 = time.perf_counter()
        cmd = self.controller.step(s)
        self.times.add((time.perf_counter() - t0) * 1e6)
        self.sensors, self.command = s, cmd
        return s, cmd

    def _stop(self, t: float) -> None:
        """The controller asked to stop (its fall detection): the run ends as a fall."""
        self.status = "fell"
        self.events.append((t, "fall", self.controller.fall_reason))

    def _step_physics(self, t: float) -> None:
        """Step the simulator; a diverged state ends the run as a fall."""
        try:
            self.sim.step()
        except self.sim_error as e:
            self.status, self.error = "fell", str(e)
            self.events.append((t, "sim_diverged", str(e)))

    # ----- live edits -----------------------------------------------------------------------------------
    def set_param(self, name: str, value: object) -> float:
        """Change a parameter; it applies at the next tick and is recorded with its sim time."""
        v = self.params.set(name, value, self.t)
        self.events.append((self.t, "param", f"{name}={v:g}"))
        return v

    def add_board(self, board: Board) -> Board:
        """Add a board while running (MjSpec.recompile keeps the state). The controller is not told."""
        self.terrain.add(board)
        add_board_geom(self.spec, board)
        m, d = self.spec.recompile(self.sim.model, self.sim.data)
        mujoco.mj_forward(m, d)  # recompile leaves sensors and contacts empty until the next step
        self.sim.replace_model(m, d)
        self.events.append((self.t, "board", f"{board.name} at ({board.x:.3f}, {board.y:.3f}) h={board.height:.3f}"))
        return board

    # ----- results ----------------------------------------------------------------------------------
    def _result_head(self, steps: int) -> dict:
        """The robot-independent first keys of result(): identity, outcome, distance, inclination, timing."""
        med, p99 = self.times.stats()
        fell = self.status == "fell"
        com = self.sim.com_world()
        ctl = self.controller
        return {
            "robot": self.robot, "scenario": self.scenario.name, "variant": self.variant, "seed": self.seed,
            "status": "fell" if fell else "ok",
            "fall_time_s": ctl.fall_time if fell else None,
            "fall_reason": (ctl.fall_reason or self.error) if fell else "",
            "sim_time_s": round(self.t, 4), "steps": steps,
            "distance_m": float(com[0] - self.com0[0]),
            "lateral_drift_m": float(com[1] - self.com0[1]),
            "max_abs_sagittal_incl_deg": float(np.degrees(self.max_abs_incl[1])),
            "max_abs_frontal_incl_deg": float(np.degrees(self.max_abs_incl[0])),
            "rtf": self.t / self.wall if self.wall > 0 else None,
            "controller_step_us": {"median": med, "p99": p99},
        }

    def _result_tail(self) -> dict:
        """The robot-independent last keys of result(): model hash and the boards placed."""
        return {"model_hash": self.model_hash, "boards": [b.as_dict() for b in self.terrain.boards]}
