"""The signal tables: which controller keys are logged, with what shape, at which entity path, drawn how.

One `Signal` row per controller key (name, shape, entity path, kind), declared per robot (`SIGNAL_TABLES`).
Rows that share an entity path become the series of one plot (e.g. F_z desired and measured); `expand` turns
a table into those `Entity` records and the capture shape of every key.
"""
from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NamedTuple

import numpy as np

Kind = Literal["series", "step", "tensor", "points2d", "lines2d", "pads2d"]
FEET = ("left", "right")
SCALAR_KINDS = ("series", "step")
TIMELINE = "t"


@dataclass(frozen=True)
class Signal:
    """One row of a robot's signal table.

    Attributes:
        key: name in `controller.signals`, or in `SESSION_SOURCES` (read from the session).
        shape: value shape per tick, () for a scalar; None for a variable-size object (kind "lines2d").
        path: entity path. "{foot}" splits axis 0 into left/right; "{comp}" splits the next axis by `comps`.
        kind: "series" (lines), "step" (step-shaped lines, for codes and switches), "tensor" (a heat map per
            foot), "points2d" (a point in the 2D foot view), "lines2d" (a list of (2, 2) segments), "pads2d"
            (the (4,) pad switches of a foot, drawn as filled pads).
        series: the series name inside the entity (str), or one name per remaining element (tuple).
        comps: names for the "{comp}" axis.
        every: log every n-th tick only (2D views and tensors: the plots keep the full rate).
        default: value used while the key is absent (None: the signal is skipped until it appears).
        unit: SI unit, for the reader.
        event: if set, each rising edge (0 -> nonzero) of a series also logs a TextLog "<event>: <series>" at
            events/<event> (e.g. early-contact detections), unless the session reports such events itself.
    """

    key: str
    shape: tuple[int, ...] | None
    path: str
    kind: Kind = "series"
    series: str | tuple[str, ...] = ""
    comps: tuple[str, ...] = ()
    every: int = 1
    default: float | None = None
    unit: str = ""
    event: str = ""


# Foot-frame 2D views are drawn toe up: view u = -y_foot, v = -x_foot (rerun's 2D y axis points down).
_COMP_TXY = ("T_x", "T_y", "F_z")
_PADS = ("pad0_FL", "pad1_FR", "pad2_RL", "pad3_RR")
_V = tuple(f"V{i}{j}" for i in (1, 2, 3) for j in (1, 2, 3))
_PLANES = ("frontal", "sagittal")

COMMON_SIGNALS: tuple[Signal, ...] = (
    Signal("controller_step_us", (), "timing/controller_step", series="controller_step", unit="us"),
)


LOLA_SIGNALS: tuple[Signal, ...] = (
    # Torso inclination, measured and desired (eq. 1: φ_d = 0); Figs 7, 13, 16, 17.
    Signal("incl", (2,), "torso/incl/{comp}", comps=_PLANES, series="measured", unit="rad"),
    Signal("incl_desired", (2,), "torso/incl/{comp}", comps=_PLANES, series="desired", default=0.0, unit="rad"),
    Signal("incl_rate", (2,), "torso/incl_rate", series=_PLANES, unit="rad/s"),
    Signal("delta_T_com", (3,), "torso/delta_T_com", series=("T_x", "T_y", "T_z"), unit="N m"),
    # Per foot: desired and measured wrench λ = [T_x, T_y, F_z] (torso frame), loads, blending, early contact.
    Signal("lambda_d", (2, 3), "feet/{foot}/{comp}", comps=_COMP_TXY, series="desired"),
    Signal("lambda", (2, 3), "feet/{foot}/{comp}", comps=_COMP_TXY, series="measured"),
    Signal("force_error", (2, 3), "feet/{foot}/force_error", series=_COMP_TXY),
    Signal("rho", (2,), "feet/{foot}/rho", series="rho"),
    Signal("b", (2,), "feet/{foot}/b", series="b_f"),
    Signal("a_ec", (2,), "feet/{foot}/a_ec", series="a_ec"),
    Signal("ec_detected", (2,), "feet/{foot}/ec_detected", "step", series="ec_detected", event="early_contact"),
    Signal("ec_window", (2,), "feet/{foot}/ec_window", "step", series="ec_window"),  # planned and in the air
    Signal("dw", (2, 3), "feet/{foot}/dw", series=("sin_gamma_x", "sin_gamma_y", "z"), unit="1, 1, m"),
    Signal("dw_dot", (2, 3), "feet/{foot}/dw_dot", series=("gamma_x", "gamma_y", "z"), unit="1/s, 1/s, m/s"),
    # Contact states (Fig. 12): bit codes 0-15 and the raw pad switches.
    Signal("code_raw", (2,), "feet/{foot}/code", "step", series="raw"),
    Signal("code_enh", (2,), "feet/{foot}/code", "step", series="enhanced"),
    Signal("pads_raw", (2, 4), "feet/{foot}/pads", "step", series=_PADS),
    # V_f (13), (20): element series at full rate and a heat map.
    Signal("V", (2, 3, 3), "feet/{foot}/V/elements", series=_V),
    Signal("V", (2, 3, 3), "feet/{foot}/V/matrix", "tensor", every=20),
    Signal("V_raw", (2, 3, 3), "feet/{foot}/V/raw_matrix", "tensor", every=50),
    Signal("dw_ec", (2, 3), "feet/{foot}/dw_ec", series=("gamma_x_dot", "gamma_y_dot", "z_dot"), unit="1/s, 1/s, m/s"),
    Signal("a_contact", (2,), "feet/{foot}/a_contact", series="a_contact"),
    # CoP in the foot frame with the Fig. 10 boundaries and the closed pads (2D foot view).
    Signal("cop_foot", (2, 2), "feet/{foot}/cop", series=("x", "y"), unit="m"),
    Signal("cop_foot", (2, 2), "feet/{foot}/sole/cop", "points2d", every=10),
    Signal("boundaries", None, "feet/{foot}/sole/boundaries", "lines2d", every=10),
    Signal("pads_raw", (2, 4), "feet/{foot}/sole/pads", "pads2d", every=10),
    # CoM (Figs 16; eqs 23-26).
    Signal("ddz_c", (), "com/ddz_c", series="ddz_c", unit="m/s^2"),
    Signal("ddz_c_h", (), "com/ddz_c", series="ddz_c_h", unit="m/s^2"),
    Signal("com_height", (), "com/height", series="measured", unit="m"),
    Signal("com_height_ref", (), "com/height", series="reference", unit="m"),
    # the CoM offset the method commanded, Δz_c: (25)'s input with com_accel.own_offset = 1 (not the default)
    Signal("com_accel_offset", (), "com/offset", series="dz_c", unit="m"),
    Signal("cop_desired", (2,), "com/cop_desired", series=("x", "y"), unit="m"),
    # Gait phase of the plan.
    Signal("step", (), "gait/phase", "step", series="step"),
    Signal("swing", (), "gait/phase", "step", series="swing"),
    Signal("ds", (), "gait/phase", "step", series="double_support"),
) + COMMON_SIGNALS

# Hume rows (keys per the Hume controller; shapes are checked on first sight and mismatches skipped with a
# warning, so rows can be added before the controller exposes them).
HUME_SIGNALS: tuple[Signal, ...] = (
    Signal("incl", (2,), "torso/incl/{comp}", comps=_PLANES, series="measured", unit="rad"),
    Signal("incl_desired", (2,), "torso/incl/{comp}", comps=_PLANES, series="desired", default=0.0, unit="rad"),
    Signal("f_int_ref", (), "hume/f_int", series="reference", unit="N"),
    Signal("f_int_act", (), "hume/f_int", series="actual", unit="N"),
    Signal("pip_pred_x", (2,), "hume/phase/x", series=("predicted_x", "predicted_xd")),
    Signal("pip_act_x", (2,), "hume/phase/x", series=("actual_x", "actual_xd")),
    Signal("pip_pred_y", (2,), "hume/phase/y", series=("predicted_y", "predicted_yd")),
    Signal("pip_act_y", (2,), "hume/phase/y", series=("actual_y", "actual_yd")),
    # Phase portraits (x vs x-dot, y vs y-dot): points with a trail (layouts/hume.py shows the last second).
    Signal("pip_pred_x", (2,), "hume/portrait/x/predicted", "points2d", every=10),
    Signal("pip_act_x", (2,), "hume/portrait/x/actual", "points2d", every=10),
    Signal("pip_pred_y", (2,), "hume/portrait/y/predicted", "points2d", every=10),
    Signal("pip_act_y", (2,), "hume/portrait/y/actual", "points2d", every=10),
    Signal("footstep", (3,), "hume/planner/footstep", series=("x", "y", "z"), unit="m"),
    Signal("phase", (), "hume/state_machine", "step", series="phase"),
    Signal("tau_cmd", (6,), "hume/torque/commanded", series=tuple(f"j{i}" for i in range(6)), unit="N m"),
    Signal("tau_meas", (6,), "hume/torque/measured", series=tuple(f"j{i}" for i in range(6)), unit="N m"),
) + COMMON_SIGNALS

SIGNAL_TABLES: dict[str, tuple[Signal, ...]] = {"lola": LOLA_SIGNALS, "hume": HUME_SIGNALS}


def _controller_step_us(session) -> float:
    tt = getattr(session, "times", None)
    if tt is None or tt.n == 0:
        return float("nan")
    return float(tt.buf[min(tt.n, len(tt.buf)) - 1])


# Signals the session (not the controller) provides: key -> f(session).
SESSION_SOURCES = {"controller_step_us": _controller_step_us}


# ----- a table expanded into entities -------------------------------------------------------------------------
class Column(NamedTuple):
    """One series of an entity: element `flat` of the flattened value of `key`."""

    key: str
    flat: int
    name: str


@dataclass
class Entity:
    """One rerun entity: a plot (scalar kinds: several columns) or a 2D/tensor item (one foot of one key)."""

    path: str
    kind: Kind
    every: int
    columns: list[Column]
    foot: int | None = None
    event: str = ""


def expand(table: tuple[Signal, ...]) -> tuple[list[Entity], dict[str, tuple[int, ...] | None]]:
    """Entities (rows with the same path merged) and the capture shape of every key. Raises ValueError."""
    ents: dict[str, Entity] = {}
    shapes: dict[str, tuple[int, ...] | None] = {}
    for s in table:
        if s.key in shapes and shapes[s.key] != s.shape:
            raise ValueError(f"signal {s.key}: declared with shapes {shapes[s.key]} and {s.shape}")
        shapes[s.key] = s.shape
        for path, cols, foot in _expand_row(s):
            e = ents.get(path)
            if e is None:
                ents[path] = Entity(path, s.kind, s.every, list(cols), foot, s.event)
            elif e.kind != s.kind or e.every != s.every or s.kind not in SCALAR_KINDS:
                raise ValueError(f"entity {path}: rows of different kinds or rates, or a non-scalar kind twice")
            else:
                e.columns += cols
    return list(ents.values()), shapes


def _expand_row(s: Signal) -> list[tuple[str, list[Column], int | None]]:
    shape = s.shape or ()
    per_foot = "{foot}" in s.path
    if per_foot and (not shape or shape[0] != 2) and s.shape is not None:
        raise ValueError(f"signal {s.key}: path has {{foot}} but shape {s.shape} does not start with 2")
    if s.kind not in SCALAR_KINDS:
        return [(s.path.format(foot=FEET[f]), [Column(s.key, f, "")], f if per_foot else None)
                for f in (range(2) if per_foot else [0])]
    axes = list(shape)
    feet = [(FEET[f], f) for f in range(2)] if per_foot else [("", 0)]
    if per_foot:
        axes.pop(0)
    comps = [("", 0)]
    if "{comp}" in s.path:
        if not axes or axes[0] != len(s.comps):
            raise ValueError(f"signal {s.key}: {len(s.comps)} comps for shape {s.shape}")
        comps = [(c, i) for i, c in enumerate(s.comps)]
        axes.pop(0)
    rest = int(np.prod(axes)) if axes else 1
    names = (s.series,) if isinstance(s.series, str) else tuple(s.series)
    if names == ("",):
        names = (s.key,) if rest == 1 else tuple(f"{s.key}{i}" for i in range(rest))
    if len(names) != rest:
        raise ValueError(f"signal {s.key}: {len(names)} series names for {rest} elements")
    n_comp = len(comps) if "{comp}" in s.path else 1
    out = []
    for fname, f in feet:
        for cname, c in comps:
            base = (f * n_comp + c) * rest
            cols = [Column(s.key, base + r, names[r]) for r in range(rest)]
            out.append((s.path.format(foot=fname, comp=cname), cols, f if per_foot else None))
    return out


def signal_table(robot: str) -> tuple[Signal, ...]:
    if robot not in SIGNAL_TABLES:
        raise ValueError(f"no signal table for robot {robot!r}; known: {', '.join(SIGNAL_TABLES)}")
    return SIGNAL_TABLES[robot]
