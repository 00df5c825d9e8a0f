"""Robot-independent entry: make a headless session for a robot and scenario.

Both session classes offer the same surface: tick(), run(), result(), set_param(), add_board(), params,
controller (with .signals), sim (model/data), terrain, events, observers, t, done, status.
"""
from __future__ import annotations

from app import scenarios


def session_class(robot: str):
    if robot == "lola":
        from app.runner import LolaSession

        return LolaSession
    if robot == "hume":
        from app.hume_runner import HumeSession  # provided by the Hume module

        return HumeSession
    raise ValueError(f"unknown robot {robot!r}; known: lola, hume")


def make_session(robot: str, scenario: str, variant: str | None = None, sets: dict | None = None, seed: int = 0,
                 duration: float | None = None):
    sc = scenarios.get(scenario)
    if sc.robot != robot:
        raise ValueError(f"scenario {scenario!r} is for robot {sc.robot}, not {robot}")
    return session_class(robot)(sc, variant, sets or {}, seed=seed, duration=duration)


def build_params(robot: str, scenario: str | None):
    if robot == "lola":
        from app.runner import build_params as bp

        sc = scenarios.get(scenario or "flat")
    else:
        from app.hume_runner import build_params as bp

        sc = scenarios.get(scenario or "balance")
    return sc, bp(sc, sc.default_variant, {})
