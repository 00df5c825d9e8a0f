"""Parameter presets as TOML: the whole registry (or part of it) saved and loaded by name.

A preset is a TOML document whose keys are registry names. Dotted names become tables, so `hybrid.delta`
is written as `delta = 0.032` under `[hybrid]` (TOML reads it back as the same dotted key). Every value line
carries a comment with the symbol, unit, equation and allowed range, so a preset file documents itself:

    [hybrid]
    delta = 0.032  # δ [s], (6), (8); range [0.02, 0.1] s

Loading checks the whole document before anything changes: an unknown key, a value of the wrong type or one
outside the declared range refuses the preset with an `InvalidParam` that names the key.

See also: `controllers.params` (the registry), `app.workbench` (Save/Load preset buttons).
"""
from __future__ import annotations

import math
import tomllib
from pathlib import Path

from controllers.params import InvalidParam, Param, ParamSet


def _toml_value(p: Param, v: float) -> str:
    if p.kind == "bool":
        return "true" if v else "false"
    if p.kind == "int":
        return str(int(v))
    if not math.isfinite(v):
        raise InvalidParam(f"{p.name}={v} is not finite and cannot be saved")
    return repr(float(v))


def _comment(p: Param) -> str:
    parts = [s for s in (p.symbol, f"[{p.unit}]" if p.unit and p.unit != "1" else "", p.equation) if s]
    return f"{', '.join(parts)}; range {p.range_text()}" if parts else f"range {p.range_text()}"


def _table_and_key(name: str) -> tuple[str, str]:
    table, _, key = name.rpartition(".")
    return table, key


def _quote(key: str) -> str:
    """A TOML key: bare when it can be, else a basic string."""
    if key and all(c.isalnum() or c in "_-" for c in key):
        return key
    return '"' + key.replace("\\", "\\\\").replace('"', '\\"') + '"'


def dumps(params: ParamSet, names: list[str] | None = None, header: str = "") -> str:
    """Serialise `names` (default: every parameter) of `params` as a TOML preset, tables in registry order."""
    names = list(params.decls) if names is None else names
    tables: dict[str, list[str]] = {}
    for n in names:
        table, key = _table_and_key(n)
        tables.setdefault(table, []).append(key)
    lines = [f"# {ln}" for ln in header.splitlines()] if header else []
    for table, keys in sorted(tables.items(), key=lambda kv: kv[0] != ""):  # top-level keys first
        if lines:
            lines.append("")
        if table:
            lines.append("[" + ".".join(_quote(t) for t in table.split(".")) + "]")
        for key in keys:
            name = f"{table}.{key}" if table else key
            p = params.decls[name]
            lines.append(f"{_quote(key)} = {_toml_value(p, params[name])}  # {_comment(p)}")
    return "\n".join(lines) + "\n"


def _flatten(doc: dict, prefix: str = "") -> dict[str, object]:
    out: dict[str, object] = {}
    for k, v in doc.items():
        name = f"{prefix}.{k}" if prefix else k
        if isinstance(v, dict):
            out.update(_flatten(v, name))
        else:
            out[name] = v
    return out


def parse(text: str, params: ParamSet) -> dict[str, float]:
    """Parse and check a preset against the registry; returns name -> coerced value. Changes nothing.

    Raises:
        InvalidParam: TOML syntax error, unknown key, wrong type or out-of-range value (names the key).
    """
    try:
        doc = tomllib.loads(text)
    except tomllib.TOMLDecodeError as e:
        raise InvalidParam(f"preset is not valid TOML: {e}") from None
    out: dict[str, float] = {}
    for name, value in _flatten(doc).items():
        if name not in params.decls:
            raise InvalidParam(f"preset key {name!r} is not a parameter of this robot and scenario; "
                               f"see `footlab params` for the list")
        p = params.decls[name]
        if isinstance(value, (list, str)) or (isinstance(value, bool) and p.kind != "bool"):
            raise InvalidParam(f"preset key {name!r}: {value!r} is not a {p.kind}; allowed {p.range_text()}")
        try:
            out[name] = p.coerce(value)
        except InvalidParam as e:
            raise InvalidParam(f"preset key {name!r}: {e}") from None
    return out


def apply(params: ParamSet, text: str, t: float = 0.0) -> dict[str, float]:
    """Check a whole preset, then apply it at sim time `t` (recorded in the history). Returns the values."""
    values = parse(text, params)
    params.update(values, t)
    return values


def save(path: str | Path, params: ParamSet, header: str = "") -> Path:
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(dumps(params, header=header), encoding="utf-8")
    return path


def load(path: str | Path, params: ParamSet, t: float = 0.0) -> dict[str, float]:
    return apply(params, Path(path).read_text(encoding="utf-8"), t)
