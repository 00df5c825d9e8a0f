"""The headless core loop: sim adapter + controller + metrics, one servo tick at a time.

`LolaSession` is what `footlab run`, the benchmark, the workbench and the telemetry all drive. Observers
(callables taking the session) are called after every tick; the controller never knows who is watching.
"""
from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Callable

import mujoco
import numpy as np

from app import scenarios
from app.sim import LolaSim, SimDiverged
from controllers.lola import LolaController, lola_param_decls
from controllers.params import InvalidParam, ParamSet
from models import LOLA_ROBOT, LOLA_SCENE, model_hash
from models.terrain import Board, add_board_geom, build_spec


def build_params(scenario: scenarios.Scenario, variant: str, sets: dict[str, object]) -> ParamSet:
    """Registry for a run: declarations of robot + scenario, scenario overrides, variant switches, then --set."""
    if variant not in scenario.variants:
        raise InvalidParam(f"variant {variant!r} not offered by scenario {scenario.name}; "
                           f"allowed: {', '.join(scenario.variants) or 'none'}")
    ps = ParamSet.from_decls(lola_param_decls() + list(scenario.params))
    ps.update(scenario.overrides)
    ps.update(scenario.variants[variant])
    ps.history.clear()
    ps.update(sets)
    ps.history.clear()
    return ps


@dataclass
class TickTimes:
    """Controller step times in [us], preallocated."""

    buf: np.ndarray
    n: int = 0

    def add(self, us: float) -> None:
        if self.n < len(self.buf):
            self.buf[self.n] = us
        self.n += 1

    def stats(self) -> tuple[float, float]:
        v = self.buf[: min(self.n, len(self.buf))]
        return (float(np.median(v)), float(np.percentile(v, 99))) if len(v) else (float("nan"), float("nan"))


class SessionEdits:
    """What both robots' sessions share: the run loop and the live edits (parameters, boards).

    A session defines tick(), result(), params, events, terrain, spec, sim, t, ticks and wall."""

    progress_every = 1000  # ticks between progress callbacks

    def run(self, progress: Callable[[float], None] | None = None) -> dict:
        t0 = time.perf_counter()
        while self.tick():
            if progress is not None and self.ticks % self.progress_every == 0:
                progress(self.t)
        self.wall += time.perf_counter() - t0
        return self.result()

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


class LolaSession(SessionEdits):
    """One run of LOLA in one scenario. Call `tick()` until it returns False, or `run()`."""

    robot = "lola"

    def __init__(self, scenario: str | scenarios.Scenario = "flat", variant: str | None = None,
                 sets: dict[str, object] | None = None, seed: int = 0, duration: float | None = None,
                 params: ParamSet | None = None):
        self.scenario = scenarios.get(scenario) if isinstance(scenario, str) else scenario
        self.variant = variant or self.scenario.default_variant
        self.seed = seed
        self.params = params if params is not None else build_params(self.scenario, self.variant, sets or {})
        self.controller = LolaController(str(LOLA_ROBOT), self.params)
        self.pattern = self.controller.pattern
        self.terrain = self.scenario.build_terrain(self.params.values, self.pattern)
        self.spec = build_spec(str(LOLA_SCENE), self.terrain)
        self.sim = LolaSim(self.spec.compile())
        bp, bq, j = self.controller.initial_configuration()
        self.sim.set_configuration(bp, bq, j)
        self.duration = duration if duration is not None else (self.scenario.duration or self.pattern.duration)
        self.model_hash = model_hash(LOLA_SCENE)
        self.observers: list[Callable[[LolaSession], None]] = []
        self.tracker = self.scenario.metrics(self) if self.scenario.metrics is not None else None
        self.events: list[tuple[float, str, str]] = []
        self.status = "walking"
        self.error = ""
        self.times = TickTimes(np.zeros(int(self.duration / self.sim.dt) + 10))
        self.com0 = self.sim.com_world()
        self.max_abs_incl = np.zeros(2)
        self.ticks = 0
        self.sensors = None
        self.command = None
        self.wall = 0.0

    # ----- the loop -----------------------------------------------------------------------------------
    @property
    def t(self) -> float:
        return self.sim.time

    @property
    def done(self) -> bool:
        return self.status != "walking" or self.t >= self.duration - 1e-9

    def tick(self) -> bool:
        """One servo tick: read sensors, step the controller, apply, step physics. False when done."""
        if self.done:
            return False
        s = self.sim.read()
        t0 = time.perf_counter()
        cmd = self.controller.step(s)
        self.times.add((time.perf_counter() - t0) * 1e6)
        self.sensors, self.command = s, cmd
        np.maximum(self.max_abs_incl, np.abs(s.incl), out=self.max_abs_incl)
        if cmd.stop:
            self.status = "fell"
            self.events.append((s.t, "fall", self.controller.fall_reason))
        else:
            self.sim.apply(cmd.q_des)
            try:
                self.sim.step()
            except SimDiverged as e:
                self.status, self.error = "fell", str(e)
                self.events.append((s.t, "sim_diverged", str(e)))
        self.ticks += 1
        if self.tracker is not None:
            self.tracker.update(self)
        for obs in self.observers:
            obs(self)
        return not self.done

    # ----- results ----------------------------------------------------------------------------------
    def steps_completed(self) -> int:
        """Planned touchdowns reached before the end (or the fall)."""
        pat = self.pattern
        k_end = pat.index(self.controller.fall_time if self.controller.fall_time is not None else self.t)
        return int(np.sum(np.diff(pat.contact[: k_end + 1].astype(int), axis=0) > 0))

    def result(self) -> dict:
        med, p99 = self.times.stats()
        fell = self.status == "fell"
        com = self.sim.com_world()
        return {
            "robot": self.robot, "scenario": self.scenario.name, "variant": self.variant, "seed": self.seed,
            "status": "fell" if fell else "ok",
            "fall_time_s": self.controller.fall_time if fell else None,
            "fall_reason": (self.controller.fall_reason or self.error) if fell else "",
            "sim_time_s": round(self.t, 4), "steps": self.steps_completed(),
            "distance_m": float(com[0] - self.com0[0]),
            "lateral_drift_m": float(com[1] - self.com0[1]),
            "max_abs_sagittal_incl_deg": float(np.degrees(self.max_abs_incl[1])),
            "max_abs_frontal_incl_deg": float(np.degrees(self.max_abs_incl[0])),
            "rtf": self.t / self.wall if self.wall > 0 else None,
            "controller_step_us": {"median": med, "p99": p99},
            "model_hash": self.model_hash,
            "boards": [b.as_dict() for b in self.terrain.boards],
            **(self.tracker.result() if self.tracker is not None else {}),
        }
