"""Contact-estimation pipeline of Fig. 9 and the control matrix of eq. (21) (Sygulla & Rixen 2020,
"Unplanned partial footholds"). One instance of each class per foot, stepped once per control tick:
CopCalculator -> ContactEstimator (with the raw pads) -> ContactModelFilter -> V_f -> control_matrix (21).

Our reading of Fig. 10 (the figure itself is missing from the text; the caption and text describe it). A
boundary is a half-plane n . r_CoP > c placed at the edge of the closed pads that faces the open side, moved
by the margin d into the open side; the CoP must cross it to close pads:
    (a) one pad i: an x-line at its inner x-edge + d closes the pad at the other end of the same side (i ^ 2);
        a y-line at its inner y-edge + d closes the pad on the other side of the same end (i ^ 1).
    (b) two pads along an edge: one line across that edge (inner edge + d) closes both other pads. Diagonal
        pairs (our choice, not in the paper): one dimension across the diagonal too; the line runs parallel to
        the line through both pad centres, at the edge of the pads' convex hull + d, one per open pad.
    (c) three pads, pad m open: an L-corner, the x-line at the inner x-edge of the closed pad on m's side and the
        y-line at the inner y-edge of the closed pad at m's end, each + d; the CoP must cross both. The corner lies
        inside the true support polygon (a CoP at the foot centre closes m), so, as the paper says of its
        simplification, it overestimates the area. Rules are re-applied within a tick until nothing changes.
"""
from __future__ import annotations

import math
from typing import Mapping, NamedTuple, Sequence

import numpy as np

from controllers.contact_model import (
    ContactGeometry, PadLayout, code_to_pads, contact_geometry, inverse_stiffness_closed_form, pads_to_code, v_full,
)
from controllers.lowpass import LowPass2
from controllers.params import Param

_SEC = "Unplanned partial footholds"
PARAMS: list[Param] = [
    Param("partial.enabled", 1.0, 0.0, 1.0, "1", "", "(16), (21)", _SEC,
          "Dynamic contact model V_f(t); 0 = static full-contact model V_full (paper's 'ref').", "bool"),
    Param("partial.dt_c", 0.02, 0.0, 0.1, "s", "Δt_c", "Fig. 9 (i)", _SEC,
          "Closing delay on first contact; not given in the paper: 20 ms covers the spread of pad triggering "
          "during load build-up and stays well inside double support."),
    Param("partial.margin_d", 0.02, 0.0, 0.02, "m", "d", "Fig. 10", _SEC,
          "CoP boundary margin; not given in the paper. It must exceed the FT CoP's error, which the foot's inertia "
          "makes 10-24 mm at p99 while a foot lands on a partial foothold (python -m app.cop_calibration): at "
          "10 mm both toe pads of heel_only were closed 140 ms before the toe touched. 20 mm stays below half "
          "of the 50 mm gap between left and right pads."),
    Param("partial.cop_load_frac", 0.3, 0.0, 1.0, "1", "", "Fig. 9 (1)", _SEC,
          "CoP calculator active when F_z exceeds this fraction of the body weight."),
    Param("partial.T_V", 0.005, 0.001, 0.05, "s", "T", "(20)", _SEC, "Low-pass time constant for V_f."),
    Param("partial.g_p", 0.1, 0.0, 0.5, "1", "g_p", "(21)", _SEC,
          "Gain on V_f - V_full in the control law (a 20-step flat walk: 0.7 wobbles to 2.3 deg, 1.0 falls)."),
]
_D = {p.name: p.default for p in PARAMS}


def cop_foot_xy(wrench_tcp: Sequence[float]) -> np.ndarray:
    """CoP (x, y) in [m], foot frame, from lambda_f = [T_x, T_y, F_z] about the TCP (in [N m, N m, N]).

    With T_x = int y p dA, T_y = -int x p dA, F_z = int p dA: x = -T_y / F_z, y = T_x / F_z.
    """
    tx, ty, fz = (float(v) for v in wrench_tcp)
    return np.array([-ty / fz, tx / fz])


def _floats3(v: Sequence[float]) -> tuple[float, float, float]:
    """Three Python floats from a (3,) array (one tolist) or any 3-sequence."""
    a, b, c = v.tolist() if isinstance(v, np.ndarray) else v
    return float(a), float(b), float(c)


_NAN2 = np.full(2, np.nan)
_NAN2.flags.writeable = False  # one shared "no CoP" value: read-only, so no consumer can alter it


class CopOutput(NamedTuple):
    cop_foot_xy: np.ndarray  # (2,) [m], NaN when inactive
    active: bool
    fz: float  # [N]
    threshold_n: float  # [N]


class CopCalculator:
    """Module 1 of Fig. 9: the foot CoP, active only when F_z > load_frac * body weight.

    Attributes:
        body_weight_n: robot weight in [N].
        load_frac: activation threshold as a fraction of the body weight, in [1].
        out: the last CopOutput.
    """

    def __init__(self, body_weight_n: float, load_frac: float = _D["partial.cop_load_frac"]):
        if not body_weight_n > 0.0:
            raise ValueError(f"body weight must be > 0 N, got {body_weight_n}")
        self.body_weight_n, self.load_frac = float(body_weight_n), float(load_frac)
        self.out = CopOutput(np.full(2, np.nan), False, 0.0, self.load_frac * self.body_weight_n)

    def step(self, wrench_tcp: Sequence[float]) -> CopOutput:
        tx, ty, fz = _floats3(wrench_tcp)
        th = self.load_frac * self.body_weight_n
        active = fz > (0.0 if 0.0 > th else th)  # max(th, 0.0)
        cop = np.array([-ty / fz, tx / fz]) if active else _NAN2  # cop_foot_xy, inlined
        self.out = CopOutput(cop, active, fz, th)
        return self.out


class Boundary(NamedTuple):
    """One Fig. 10 rule: close `closes` (bit code) when n_k . r_CoP > c_k for all k.

    Attributes:
        normals: unit normals, shape (k, 2). offsets: c_k in [m], shape (k,).
        closes: bit code of the pads this rule closes.
        segments: the boundary lines clipped to the foot box, shape (m, 2, 2) [m], for plotting.
    """

    normals: np.ndarray
    offsets: np.ndarray
    closes: int
    segments: np.ndarray

    def crossed(self, cop: np.ndarray) -> bool:
        return bool(np.all(self.normals @ cop > self.offsets))


def _clip_line(n: np.ndarray, c: float, others: list[tuple[np.ndarray, float]], box) -> np.ndarray | None:
    """Segment of the line n . p = c inside the box and the half-planes a . p >= b (Liang-Barsky)."""
    x0, x1, y0, y1 = box
    cons = [(np.array([1.0, 0.0]), x0), (np.array([-1.0, 0.0]), -x1),
            (np.array([0.0, 1.0]), y0), (np.array([0.0, -1.0]), -y1)] + others
    p0, u = n * c, np.array([-n[1], n[0]])
    lo, hi = -np.inf, np.inf
    for a, b in cons:
        au, slack = a @ u, a @ p0 - b
        if abs(au) < 1e-12:
            if slack < 0.0:
                return None
        elif au > 0.0:
            lo = max(lo, -slack / au)
        else:
            hi = min(hi, -slack / au)
    return np.array([p0 + lo * u, p0 + hi * u]) if lo < hi else None


def _boundary(planes: list[tuple[np.ndarray, float]], closes: int, layout: PadLayout) -> Boundary:
    box = layout.foot_box()
    segs = [s for k, (n, c) in enumerate(planes)
            if (s := _clip_line(n, c, planes[:k] + planes[k + 1:], box)) is not None]
    return Boundary(np.array([n for n, _ in planes]), np.array([c for _, c in planes]), closes,
                    np.array(segs).reshape(-1, 2, 2))


def _edge_plane(pads: Sequence[int], toward: np.ndarray, layout: PadLayout, d: float) -> tuple[np.ndarray, float]:
    """Half-plane beyond the edge of `pads` facing unit direction `toward`, moved by d."""
    support = [toward @ layout.centres[i] + np.abs(toward) @ layout.half_sizes[i] for i in pads]
    return toward, float(max(support) + d)


_BOUNDARY_CACHE: dict[tuple[int, tuple[bytes, bytes], float], list[Boundary]] = {}


def boundaries(code: int, layout: PadLayout, margin_d: float) -> list[Boundary]:
    """The Fig. 10 rules for the closed-pad bit code (empty for 0 and 15); see the module docstring.

    Cached per (code, layout geometry, d): the rules depend on nothing else, and the estimator asks every tick.
    The layout is keyed by its values (`PadLayout.key`), not its id: Python reuses the id of a freed layout, and a
    new layout with other pads then got the old one's rules (found in review)."""
    key = (int(code), layout.key, float(margin_d))
    hit = _BOUNDARY_CACHE.get(key)
    if hit is None:
        hit = _BOUNDARY_CACHE[key] = _boundaries(code, layout, margin_d)
    return hit


def _boundaries(code: int, layout: PadLayout, margin_d: float) -> list[Boundary]:
    closed = [i for i, c in enumerate(code_to_pads(code)) if c]
    cen, ex, ey = layout.centres, np.array([1.0, 0.0]), np.array([0.0, 1.0])

    def axis(i: int, j: int, e: np.ndarray) -> np.ndarray:  # +-e pointing from pad i toward pad j
        return e * np.sign(e @ (cen[j] - cen[i]))

    out: list[Boundary] = []
    if len(closed) == 1:
        (i,) = closed
        for j, e in ((i ^ 2, ex), (i ^ 1, ey)):
            out.append(_boundary([_edge_plane([i], axis(i, j, e), layout, margin_d)], 1 << j, layout))
    elif len(closed) == 2:
        i, j = closed
        rest = [m for m in range(4) if m not in closed]
        if i ^ j in (1, 2):  # along an edge: front/rear pair (x) or left/right pair (y)
            u = axis(i, rest[0], ex if i ^ j == 1 else ey)
            out.append(_boundary([_edge_plane(closed, u, layout, margin_d)], sum(1 << m for m in rest), layout))
        else:  # diagonal pair
            t = (cen[j] - cen[i]) / np.linalg.norm(cen[j] - cen[i])
            for m in rest:
                n = np.array([-t[1], t[0]])
                n = n if n @ (cen[m] - cen[i]) > 0.0 else -n
                out.append(_boundary([_edge_plane(closed, n, layout, margin_d)], 1 << m, layout))
    elif len(closed) == 3:
        (m,) = [k for k in range(4) if k not in closed]
        px = _edge_plane([m ^ 2], axis(m ^ 2, m, ex), layout, margin_d)  # closed pad on m's side
        py = _edge_plane([m ^ 1], axis(m ^ 1, m, ey), layout, margin_d)  # closed pad at m's end
        out.append(_boundary([px, py], 1 << m, layout))
    return out


def enhance_by_cop(code: int, cop: np.ndarray, layout: PadLayout, margin_d: float) -> int:
    """Strategy (iii): apply the Fig. 10 rules until the state stops changing; 0 and NaN CoP stay as they are."""
    if code == 0 or code == 15:
        return code
    cop = np.asarray(cop, dtype=float)
    if not all(math.isfinite(c) for c in cop.ravel().tolist()):
        return code
    # The rules of one state close disjoint pads, so their sum is the union of their bits.
    while (new := code | sum(b.closes for b in boundaries(code, layout, margin_d) if b.crossed(cop))) != code:
        code = new
    return code


class EstimatorOutput(NamedTuple):
    raw_code: int
    enhanced_code: int
    cop_closed_code: int  # pads closed by the CoP rules this tick
    first_contact: bool  # the closing delay of this stance phase has passed
    boundaries: list[Boundary]  # rules of the current enhanced state
    cop_foot_xy: np.ndarray  # (2,) [m], NaN when inactive

    @property
    def boundary_segments(self) -> list[np.ndarray]:
        """All boundary line segments, each (2, 2) [[x0, y0], [x1, y1]] in [m], foot frame."""
        return [s for b in self.boundaries for s in b.segments]


class ContactEstimator:
    """Module 2 of Fig. 9: closing delay (i), latching (ii) and CoP-based enhancement (iii).

    Attributes:
        layout: pad geometry. dt_c: closing delay in [s]. margin_d: boundary margin in [m].
        dt: control period in [s]. out: the last EstimatorOutput.
    """

    def __init__(self, layout: PadLayout | None = None, dt_c: float = _D["partial.dt_c"],
                 margin_d: float = _D["partial.margin_d"], dt: float = 0.001):
        if dt <= 0.0 or dt_c < 0.0 or margin_d < 0.0:
            raise ValueError(f"need dt > 0, dt_c >= 0, margin_d >= 0; got {dt}, {dt_c}, {margin_d}")
        self.layout = layout or PadLayout.default()
        self.dt_c, self.margin_d, self.dt = float(dt_c), float(margin_d), float(dt)
        self.reset()

    def reset(self) -> None:
        """Swing state: nothing closed, closing delay armed."""
        self._ticks_closed = [0, 0, 0, 0]  # consecutive closed ticks per pad; n + 1 = persisted n dt
        self._any_ticks = False  # any(self._ticks_closed), kept as a bool
        self._first_contact, self._enhanced = False, 0
        self.out = EstimatorOutput(0, 0, 0, False, [], np.full(2, np.nan))

    def step(self, raw_closed: Sequence[bool], in_swing: bool, cop_xy: np.ndarray | None = None) -> EstimatorOutput:
        """Advance one tick.

        Args:
            raw_closed: four raw pad switch states. in_swing: the foot is in its planned swing phase.
            cop_xy: foot CoP in [m] from the CopCalculator; None or NaN when inactive.
        """
        if isinstance(raw_closed, np.ndarray):
            raw = raw_closed if raw_closed.dtype == bool else raw_closed.astype(bool)
            if raw.shape != (4,):
                raise ValueError(f"expected 4 pad states, got {raw.shape}")
            b0, b1, b2, b3 = raw.tolist()
        else:  # a sequence of four truth values (the controller passes Python lists)
            closed = [bool(c) for c in raw_closed]
            if len(closed) != 4:
                raise ValueError(f"expected 4 pad states, got {(len(closed),)}")
            b0, b1, b2, b3 = closed
        raw_code = b0 | b1 << 1 | b2 << 2 | b3 << 3  # Python bools: the shifts make it an int
        if in_swing:
            if self._first_contact or self._enhanced or self._any_ticks:
                self.reset()
            if self.out.raw_code != raw_code:
                self.out = self.out._replace(raw_code=raw_code)
            return self.out
        if self._enhanced == 15 and self._first_contact:
            # Latched full contact: nothing can change until the next swing (fast path, same result).
            o = self.out
            if o.raw_code != raw_code or o.cop_foot_xy is not cop_xy:  # o._replace(raw_code=, cop_foot_xy=)
                self.out = EstimatorOutput(raw_code, o.enhanced_code, o.cop_closed_code, o.first_contact,
                                           o.boundaries, cop_xy)
            return self.out
        cop = _NAN2 if cop_xy is None else np.asarray(cop_xy, dtype=float)
        self._ticks_closed = ticks = [n + 1 if c else 0 for n, c in zip(self._ticks_closed, (b0, b1, b2, b3))]
        self._any_ticks = raw_code != 0
        n_c = round(self.dt_c / self.dt)
        self._first_contact |= any(n - 1 >= n_c for n in ticks)
        if self._first_contact:
            self._enhanced |= raw_code
        before = self._enhanced
        self._enhanced = enhance_by_cop(before, cop, self.layout, self.margin_d)
        self.out = EstimatorOutput(raw_code, self._enhanced, self._enhanced & ~before, self._first_contact,
                                   boundaries(self._enhanced, self.layout, self.margin_d), cop)
        return self.out


class ContactModelOutput(NamedTuple):
    geometry: ContactGeometry
    v_f_raw: np.ndarray  # (3, 3) V_f,r by (1A)
    v_f: np.ndarray  # (3, 3) filtered, eq. (20)


class ContactModelFilter:
    """Modules 3-4 of Fig. 9: geometry (18)-(19), V_f,r by (1A), V_f = lpf(T, V_f,r) element-wise (20).

    Attributes:
        c_z: ground stiffness in [N/m^3]. v_full: V_full, (3, 3). out: the last ContactModelOutput.
    """

    def __init__(self, c_z: float, layout: PadLayout | None = None, T: float = _D["partial.T_V"], dt: float = 0.001):
        self.layout, self.c_z = layout or PadLayout.default(), float(c_z)
        self.v_full = v_full(self.layout, self.c_z)
        self._lpf = LowPass2(T, dt, shape=(3, 3), initial=self.v_full)
        self._cache: dict[tuple[int, float], tuple[ContactGeometry, np.ndarray, float]] = {}  # + max |V_f,r|
        self._settled_code: tuple[int, float] | None = None
        self.reset()

    def set_time_constant(self, T: float) -> None:
        """A new T of (20) from the next step on, the filter kept at its present output (a live edit)."""
        if T != self._lpf.T:
            self._lpf = LowPass2(T, self._lpf.dt, shape=(3, 3), initial=self._lpf.y)
            self._settled_code = None

    def reset(self) -> None:
        """Steady state at full contact."""
        self._lpf.reset(self.v_full)
        self._settled_code = None
        self.out = ContactModelOutput(contact_geometry([True] * 4, self.layout), self.v_full.copy(), self.v_full.copy())

    def step(self, enhanced_code: int) -> ContactModelOutput:
        settled = self._settled_code
        if settled is not None and settled[0] == enhanced_code and settled[1] == self.c_z \
                and self.out.v_f is self.out.v_f_raw:
            return self.out  # the settled branch below, once it has handed out v_raw itself (fast path)
        key = (int(enhanced_code), self.c_z)
        hit = self._cache.get(key)
        if hit is None:
            g = contact_geometry(code_to_pads(enhanced_code), self.layout)  # 0 -> full contact
            v_raw = self.v_full if enhanced_code in (0, 15) else inverse_stiffness_closed_form(g, self.c_z)
            hit = self._cache[key] = (g, v_raw, float(np.abs(v_raw).max()))
        g, v_raw, v_raw_max = hit
        if self._settled_code == key:  # input unchanged and the filter at rest on it: output is v_raw
            if self.out.v_f is not v_raw:
                self.out = ContactModelOutput(g, v_raw, v_raw)
            return self.out
        y = self._lpf(v_raw)  # a new array every call: the filter never writes into an output it handed out
        if float(np.abs(y - v_raw).max()) <= 1e-12 * v_raw_max:
            self._lpf.reset(v_raw)
            self._settled_code = key
        else:
            self._settled_code = None
        self.out = ContactModelOutput(g, v_raw, y)
        return self.out


def control_matrix(V_f: np.ndarray, V_full: np.ndarray, g_p: float) -> np.ndarray:
    """Eq. (21): V_full + g_p (V_f - V_full), the matrix that multiplies lambda_dot_f of eq. (22).

    (21) is (16) with the V_f-dot term dropped; the text prints "V_f(t) ~ 0", a lost dot: V_f-dot ~ 0 is meant.
    """
    if not 0.0 <= g_p <= 1.0:
        raise ValueError(f"g_p must lie in [0, 1], got {g_p}")
    return V_full + g_p * (np.asarray(V_f) - V_full)


class PartialFootholdPipeline:
    """The whole Fig. 9 chain for one foot; `partial.enabled` = 0 gives the static model V_f = V_full."""

    def __init__(self, body_weight_n: float, c_z: float, layout: PadLayout | None = None, dt: float = 0.001,
                 params: Mapping[str, float] | None = None):
        p = {**_D, **(params or {})}
        self.enabled = bool(p["partial.enabled"])
        self.cop = CopCalculator(body_weight_n, p["partial.cop_load_frac"])
        self.estimator = ContactEstimator(layout, p["partial.dt_c"], p["partial.margin_d"], dt)
        self.model = ContactModelFilter(c_z, self.estimator.layout, p["partial.T_V"], dt)
        self.v_f = self.model.v_full.copy()

    def step(self, wrench_tcp: Sequence[float], raw_closed: Sequence[bool], in_swing: bool) -> np.ndarray:
        """One tick; returns V_f (3, 3). The returned array is `model.v_full` itself when V_f equals it."""
        e = self.estimator.step(raw_closed, in_swing, self.cop.step(wrench_tcp).cop_foot_xy)
        m = self.model.step(e.enhanced_code)
        self.v_f = m.v_f if self.enabled else self.model.v_full
        return self.v_f
