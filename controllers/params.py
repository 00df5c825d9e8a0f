"""The one parameter registry: every tunable value is declared once, here or in the module that uses it.

A `Param` carries its name, paper default, allowed range, unit, paper symbol, equation and section. The
declaration drives the CLI `--set`, the workbench sliders, TOML presets and the log of edits. Modules
declare `PARAMS: list[Param]` next to the code that uses them; `ParamSet` gathers them.
"""
from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Iterable


class InvalidParam(ValueError):
    """A parameter key is unknown or its value lies outside the declared range."""


@dataclass(frozen=True)
class Param:
    """One tunable value.

    Attributes:
        name: dotted key, e.g. "hybrid.delta".
        default: the paper's value (or our documented choice where the paper gives none).
        lo, hi: inclusive allowed range; a range is a promise that the robot still walks at both ends.
        unit: SI unit string, e.g. "s", "N/m", "1".
        symbol: the paper's symbol, e.g. "δ".
        equation: the equation (or figure/section) that uses it, e.g. "(6), (8)".
        section: paper section, used to group sliders.
        doc: one line.
        kind: "float", "int" or "bool" (bool: a method switch, 0/1).
    """

    name: str
    default: float
    lo: float
    hi: float
    unit: str = "1"
    symbol: str = ""
    equation: str = ""
    section: str = ""
    doc: str = ""
    kind: str = "float"

    def __post_init__(self) -> None:
        if not (self.lo <= self.default <= self.hi):
            raise ValueError(f"{self.name}: default {self.default} outside [{self.lo}, {self.hi}]")

    def range_text(self) -> str:
        if self.kind == "bool":
            return "{0, 1} (false/true)"
        return f"[{self.lo:g}, {self.hi:g}] {self.unit}".strip()

    def coerce(self, value: object) -> float:
        """Parse and range-check `value`; raise InvalidParam naming the key and its range."""
        if self.kind == "bool":
            if isinstance(value, str):
                low = value.strip().lower()
                table = {"1": 1.0, "true": 1.0, "on": 1.0, "yes": 1.0, "0": 0.0, "false": 0.0, "off": 0.0, "no": 0.0}
                if low not in table:
                    raise InvalidParam(f"{self.name}: {value!r} is not a boolean; allowed {self.range_text()}")
                return table[low]
            if isinstance(value, (bool, int, float)) and float(value) in (0.0, 1.0):
                return float(value)
            raise InvalidParam(f"{self.name}: {value!r} is not a boolean; allowed {self.range_text()}")
        try:
            v = float(value)  # type: ignore[arg-type]
        except (TypeError, ValueError):
            raise InvalidParam(f"{self.name}: {value!r} is not a number; allowed {self.range_text()}") from None
        if not math.isfinite(v) or v < self.lo or v > self.hi:
            raise InvalidParam(f"{self.name}={value} is out of range; allowed {self.range_text()}")
        if self.kind == "int" and v != int(v):
            raise InvalidParam(f"{self.name}={value} must be an integer in {self.range_text()}")
        return v

    def as_dict(self, value: float | None = None) -> dict:
        return {
            "name": self.name, "value": self.default if value is None else value, "default": self.default,
            "lo": self.lo, "hi": self.hi, "unit": self.unit, "symbol": self.symbol, "equation": self.equation,
            "section": self.section, "doc": self.doc, "kind": self.kind,
        }


@dataclass
class ParamSet:
    """Current values for a set of declared parameters, with a history of edits.

    `history` holds (sim_time_s, name, old, new) for every change made through `set`.
    """

    decls: dict[str, Param]
    values: dict[str, float] = field(default_factory=dict)
    history: list[tuple[float, str, float, float]] = field(default_factory=list)

    @classmethod
    def from_decls(cls, decls: Iterable[Param]) -> "ParamSet":
        d: dict[str, Param] = {}
        for p in decls:
            if p.name in d:
                raise ValueError(f"parameter {p.name} declared twice")
            d[p.name] = p
        return cls(decls=d, values={k: p.default for k, p in d.items()})

    def __getitem__(self, name: str) -> float:
        return self.values[name]

    def __contains__(self, name: str) -> bool:
        return name in self.decls

    def decl(self, name: str) -> Param:
        if name not in self.decls:
            raise InvalidParam(f"unknown parameter {name!r}; see `footlab params` for the list")
        return self.decls[name]

    def validate(self, name: str, value: object) -> float:
        return self.decl(name).coerce(value)

    def set(self, name: str, value: object, t: float = 0.0) -> float:
        """Check and apply one value; record it in the history. Returns the coerced value."""
        v = self.validate(name, value)
        old = self.values[name]
        if v != old:
            self.values[name] = v
            self.history.append((float(t), name, old, v))
        return v

    def update(self, items: dict[str, object], t: float = 0.0) -> None:
        """Validate all items first, then apply: a bad key changes nothing."""
        checked = {k: self.validate(k, v) for k, v in items.items()}
        for k, v in checked.items():
            self.set(k, v, t)

    def reset_defaults(self, t: float = 0.0) -> None:
        self.update({k: p.default for k, p in self.decls.items()}, t)

    def as_dict(self) -> dict[str, float]:
        return dict(self.values)
