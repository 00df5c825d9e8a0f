"""Scenarios: a robot, a terrain built relative to the planned footsteps, parameter overrides and variants.

A scenario's own parameters (board height, position, walking speed, ...) are `Param`s under the scenario's
namespace (e.g. `board.height`) and are set with the same `--set` as the controller's. Variants `ref` and `new`
differ only in method switches: every other value is shared.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable

from controllers.params import Param
from controllers.walking_pattern import WalkingPattern
from models.terrain import Board, Terrain

ALL_METHODS_OFF = {"early_contact.enabled": 0.0, "partial.enabled": 0.0, "com_accel.enabled": 0.0}
ALL_METHODS_ON = {"early_contact.enabled": 1.0, "partial.enabled": 1.0, "com_accel.enabled": 1.0}


@dataclass(frozen=True)
class Scenario:
    """One experiment.

    Attributes:
        name, robot, description, paper: identity and provenance.
        params: the scenario's own parameters.
        overrides: robot-parameter values this scenario uses instead of the registry defaults.
        variants: variant name -> method-switch values (the only difference between variants).
        terrain: builds the boards from the scenario values and the planned pattern (None: flat floor).
        duration: simulated time in [s]; None = the whole planned walk.
    """

    name: str
    robot: str
    description: str
    paper: str = ""
    params: tuple[Param, ...] = ()
    overrides: dict[str, float] = field(default_factory=dict)
    variants: dict[str, dict[str, float]] = field(default_factory=dict)
    terrain: Callable[[dict, WalkingPattern], Terrain] | None = None
    duration: float | None = None
    default_variant: str = "new"
    metrics: Callable[[object], object] | None = None
    """factory of a tracker (update(session) each tick, result() -> dict of extra JSON keys)."""
    custom_run: Callable[..., dict] | None = None
    """for scenarios made of several runs (a sweep): (variant, sets, seed, duration) -> result dict."""
    layout: str = "overview"
    """rerun blueprint name in layouts/."""
    disturbance: Callable[[object], object] | None = None
    """factory of an external disturbance (apply(session) before each physics step; result() -> dict of extra
    JSON keys), e.g. a push; the controller does not know of it."""

    def build_terrain(self, values: dict, pattern: WalkingPattern) -> Terrain:
        return Terrain() if self.terrain is None else self.terrain(values, pattern)

    def as_dict(self) -> dict:
        return {"name": self.name, "robot": self.robot, "description": self.description, "paper": self.paper,
                "variants": {k: v for k, v in self.variants.items()}, "default_variant": self.default_variant,
                "overrides": dict(self.overrides), "params": [p.as_dict() for p in self.params]}


SCENARIOS: dict[str, Scenario] = {}


def register(s: Scenario) -> Scenario:
    if s.name in SCENARIOS:
        raise ValueError(f"scenario {s.name} registered twice")
    SCENARIOS[s.name] = s
    return s


def get(name: str) -> Scenario:
    if name not in SCENARIOS:
        raise KeyError(f"unknown scenario {name!r}; known: {', '.join(sorted(SCENARIOS))}")
    return SCENARIOS[name]


def for_robot(robot: str) -> list[Scenario]:
    return [s for s in SCENARIOS.values() if s.robot == robot]


FLAT_VARIANTS = {"ref": ALL_METHODS_OFF, "new": ALL_METHODS_ON}

register(Scenario(
    "flat", "lola", "20 steps at 0.5 m/s on flat ground", "Validation setup",
    overrides={"pattern.n_steps": 20}, variants=FLAT_VARIANTS))

# 2 minutes of walking: t_start + (n + 1) T_step + t_stop = 1 + 148 * 0.8 + 1 = 120.4 s.
register(Scenario(
    "flat_long", "lola", "2 minutes of walking at 0.5 m/s on flat ground", "Validation setup",
    overrides={"pattern.n_steps": 147}, variants=FLAT_VARIANTS))


def board_under_step(pattern: WalkingPattern, step: int, dx: float, length: float, width: float,
                     height: float, name: str) -> Board:
    """A board centred `dx` ahead of the planned touchdown point of step `step` (0-based)."""
    if not 0 <= step < len(pattern.footsteps):
        raise ValueError(f"step {step} is not a planned step (0..{len(pattern.footsteps) - 1})")
    x, y, _ = pattern.footsteps[step]
    return Board(x + dx, y, length, width, height, name=name)


def _register_optional() -> None:
    """Scenario modules of other robots and of the paper experiments register themselves on import."""
    import importlib

    for mod in ("app.scenarios_lola", "app.scenarios_hume"):
        try:
            importlib.import_module(mod)
        except ModuleNotFoundError as e:
            if e.name != mod:
                raise


_register_optional()
