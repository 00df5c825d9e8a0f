"""The headless core loop: sim adapter + controller + metrics, one servo tick at a time.

`LolaSession` is what `footlab run`, the benchmark, the workbench and the telemetry all drive. Observers
(callables taking the session) are called after every tick; the controller never knows who is watching.
"""
from __future__ import annotations

from typing import Callable

import numpy as np

from app import scenarios
from app.session_base import SessionEdits, TickTimes, build_param_set
from app.sim import LolaSim, SimConfig, SimDiverged
from controllers.hybrid_control import at_limit
from controllers.lola import LolaController, lola_param_decls
from controllers.params import ParamSet
from models import LOLA_ROBOT, LOLA_SCENE, model_hash
from models.contact import apply_noslip, apply_pad_contact
from models.servos import apply_servos
from models.terrain import build_spec

__all__ = ["LolaSession", "SessionEdits", "TickTimes", "build_params"]  # the latter two re-exported


def build_params(scenario: scenarios.Scenario, variant: str, sets: dict[str, object]) -> ParamSet:
    """Registry for a run: declarations of robot + scenario, scenario overrides, variant switches, then --set."""
    return build_param_set(lola_param_decls() + list(scenario.params), scenario, variant, sets)


class LolaSession(SessionEdits):
    """One run of LOLA in one scenario. Call `tick()` until it returns False, or `run()`."""

    robot = "lola"
    sim_error = SimDiverged

    def __init__(self, scenario: str | scenarios.Scenario = "flat", variant: str | None = None,
                 sets: dict[str, object] | None = None, seed: int = 0, duration: float | None = None,
                 params: ParamSet | None = None):
        self._bind_run(scenario, variant, sets, seed, params, build_params)
        self.controller = LolaController(str(LOLA_ROBOT), self.params)
        self.pattern = self.controller.pattern
        self.terrain = self.scenario.build_terrain(self.params.values, self.pattern)
        self.spec = build_spec(str(LOLA_SCENE), self.terrain)
        apply_pad_contact(self.spec, float(self.params["contact.solimp_d"]))  # models/contact.py
        apply_noslip(self.spec, int(self.params["contact.noslip_iterations"]))
        apply_servos(self.spec, float(self.params["servo.kp"]))  # models/servos.py
        self.sim = LolaSim(self.spec.compile(), SimConfig(switch_max_tilt_deg=float(
            self.params["contact.switch_max_tilt_deg"])))  # models/contact.py
        bp, bq, j = self.controller.initial_configuration()
        bp[2] += self.terrain.start_height - self.sim.static_sink()  # start_height: on a platform (step_off)
        self.sim.set_configuration(bp, bq, j)
        self.duration = duration if duration is not None else (self.scenario.duration or self.pattern.duration)
        self.model_hash = model_hash(LOLA_SCENE)
        self.observers: list[Callable[[LolaSession], None]] = []
        self.tracker = self.scenario.metrics(self) if self.scenario.metrics is not None else None
        self.disturbance = self.scenario.disturbance(self) if self.scenario.disturbance is not None else None
        self.events: list[tuple[float, str, str]] = []
        self.status = "walking"
        self.error = ""
        self.times = TickTimes(int(self.duration / self.sim.dt) + 10)
        self.com0 = self.sim.com_world()
        self.max_abs_incl = np.zeros(2)
        self.ticks = 0
        self.sensors = None
        self.command = None
        self.wall = 0.0

    # ----- the loop -----------------------------------------------------------------------------------
    def tick(self) -> bool:
        """One servo tick: read sensors, step the controller, apply, step physics. False when done."""
        if self.done:
            return False
        s, cmd = self._control()
        ix, iy = s.incl.tolist()
        mx, my = self.max_abs_incl.tolist()
        if not (abs(ix) <= mx and abs(iy) <= my):  # a new maximum (or NaN): as np.maximum
            np.maximum(self.max_abs_incl, np.abs(s.incl), out=self.max_abs_incl)
        if cmd.stop:
            self._stop(s.t)
        else:
            self.sim.apply(cmd.q_des)
            if self.disturbance is not None:
                self.disturbance.apply(self)
            self._step_physics(s.t)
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
        c = self.controller
        k_end = c.plan_index(c.fall_time if c.fall_time is not None else self.t)
        return int(np.sum(np.diff(pat.contact[: k_end + 1].astype(int), axis=0) > 0))

    def result(self) -> dict:
        c = self.controller
        sig = c.signals
        height = {"max_abs_dz_m": c.max_abs_dz,  # the force control's largest height modification (hybrid.max_dz)
                  "com_height_error_m": (sig["com_height"] - sig["com_height_ref"]) if sig else None}  # at the end
        lim = float(self.params["hybrid.max_dz"])
        if at_limit(c.max_abs_dz, lim):  # a run that walks on can still have railed its height control
            height["warnings"] = [f"a foot's height modification reached its limit hybrid.max_dz ({lim:g} m), "
                                  f"where the force control is clamped; the CoM height over the loaded feet at "
                                  f"the end: {100 * height['com_height_error_m']:+.1f} cm against the plan's"]
        return {**self._result_head(self.steps_completed()), **height, **self._result_tail(),
                **(self.tracker.result() if self.tracker is not None else {}),
                **(self.disturbance.result() if self.disturbance is not None else {})}
