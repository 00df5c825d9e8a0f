"""Foot contact model of Sygulla & Rixen 2020, "Unplanned partial footholds": eqs. (13), (18), (19), (1A).

The foot touches the ground through four rectangular pads. Pressure is linear in penetration with stiffness
per unit area c_z in [N/m^3]: p(x, y) = -c_z dh with dh = w_3 + y sin(gx) - x sin(gy), integrated over the closed
pads, gives the wrench about the TCP (the sole centre, foot frame x forward, y left, z up)

    lambda_f = [T_x, T_y, F_z] = U w_f,   w_f = [sin(gx), sin(gy), z_TCP - z_c]   (13)

    U = c_z [[-Ixx,     Ixy,     -rcy A],
             [ Ixy,    -Iyy,      rcx A],
             [-rcy A,   rcx A,   -A    ]]

so -U / c_z = integral of phi phi^T dA with phi = [y, -x, 1]: U is symmetric negative definite for any nonempty
contact, and V = U^-1 exists and is negative definite too. Units: U[:2, :2] in [N m / 1], U[:2, 2] and U[2, :2]
in [N] (i.e. [N m / m] and [N / 1]), U[2, 2] in [N/m].

Pads are indexed 0 front-left (+x,+y), 1 front-right (+x,-y), 2 rear-left (-x,+y), 3 rear-right (-x,-y); a
contact state is coded as sum(closed_i << i), so 15 is full contact, 12 heel-only and 3 toe-only.

Sign note: the paper says V_f-dot is negative definite when a contact closes. With U negative definite as in (13),
adding a pad adds a positive definite Gram term to -U / c_z, so V = U^-1 *increases* (towards 0): V-dot is positive
definite on closing (|V| shrinks, which is what "effective foot velocity is reduced" means). Tested.

See also: `controllers.partial_footholds` (the estimation pipeline of Fig. 9 that uses this model).
"""
from __future__ import annotations

from dataclasses import dataclass, field
from typing import NamedTuple, Sequence

import numpy as np

N_PADS = 4


def _default_centres() -> np.ndarray:
    return np.array([[0.085, 0.045], [0.085, -0.045], [-0.085, 0.045], [-0.085, -0.045]])


def _default_half_sizes() -> np.ndarray:
    return np.tile([0.025, 0.020], (N_PADS, 1))


@dataclass(frozen=True)
class PadLayout:
    """Pad rectangles in the foot frame, relative to the TCP.

    Attributes:
        centres: pad centres (x, y) in [m], shape (4, 2), pad order 0 FL, 1 FR, 2 RL, 3 RR.
        half_sizes: half edge lengths (a_x, a_y) in [m], shape (4, 2), all > 0.
    """

    centres: np.ndarray = field(default_factory=_default_centres)  # (4, 2)
    half_sizes: np.ndarray = field(default_factory=_default_half_sizes)  # (4, 2)

    def __post_init__(self) -> None:
        c = np.asarray(self.centres, dtype=float)
        h = np.asarray(self.half_sizes, dtype=float)
        if c.shape != (N_PADS, 2) or h.shape != (N_PADS, 2):
            raise ValueError(f"PadLayout needs (4, 2) centres and half_sizes, got {c.shape} and {h.shape}")
        if np.any(h <= 0.0):
            raise ValueError(f"PadLayout half_sizes must be > 0, got {h.tolist()}")
        object.__setattr__(self, "centres", c)
        object.__setattr__(self, "half_sizes", h)
        object.__setattr__(self, "key", (c.tobytes(), h.tobytes()))  # the geometry by value, for caches

    key: tuple[bytes, bytes] = field(init=False, repr=False, compare=False)

    @classmethod
    def default(cls) -> "PadLayout":
        """LOLA-like layout: centres (+-0.085, +-0.045) m, pads 0.05 m (x) by 0.04 m (y)."""
        return cls()

    @property
    def areas(self) -> np.ndarray:
        """Pad areas in [m^2], shape (4,)."""
        return 4.0 * self.half_sizes[:, 0] * self.half_sizes[:, 1]

    def foot_box(self) -> tuple[float, float, float, float]:
        """Bounding box of all pads (x_min, x_max, y_min, y_max) in [m]."""
        lo = (self.centres - self.half_sizes).min(axis=0)
        hi = (self.centres + self.half_sizes).max(axis=0)
        return float(lo[0]), float(hi[0]), float(lo[1]), float(hi[1])


class ContactGeometry(NamedTuple):
    """Contact-area parameters of eqs. (18)-(19), all relative to the TCP.

    Attributes:
        A: contact area in [m^2].
        rcx, rcy: area centroid in [m].
        Ixx: integral of y^2 dA in [m^4] (eq. 18).
        Iyy: integral of x^2 dA in [m^4] (eq. 18).
        Ixy: integral of x y dA in [m^4] (eq. 19).
    """

    A: float
    rcx: float
    rcy: float
    Ixx: float
    Iyy: float
    Ixy: float


def pads_to_code(closed: Sequence[bool]) -> int:
    """Bit code sum(closed_i << i) of four pad states, 0..15."""
    if len(closed) != N_PADS:
        raise ValueError(f"expected {N_PADS} pad states, got {len(closed)}")
    return sum(1 << i for i, c in enumerate(closed) if c)


def code_to_pads(code: int) -> tuple[bool, bool, bool, bool]:
    """Inverse of `pads_to_code`."""
    if not 0 <= int(code) <= 15:
        raise ValueError(f"contact code must be in 0..15, got {code}")
    return tuple(bool((int(code) >> i) & 1) for i in range(N_PADS))  # type: ignore[return-value]


def contact_geometry(closed: Sequence[bool], layout: PadLayout) -> ContactGeometry:
    """Contact geometry of the closed pads by eqs. (18)-(19), exact rectangle integrals.

    Each closed pad counts with its whole rectangle (its own second moment included: a pad of half sizes
    (a_x, a_y) centred at (c_x, c_y) adds A_i (c_y^2 + a_y^2 / 3) to Ixx). If no pad is closed, full contact
    is assumed, as the paper prescribes.

    Args:
        closed: four pad states (True = closed), pad order 0 FL, 1 FR, 2 RL, 3 RR.
        layout: the pad rectangles.
    """
    mask = np.array([bool(c) for c in closed])
    if mask.shape != (N_PADS,):
        raise ValueError(f"expected {N_PADS} pad states, got {len(mask)}")
    if not mask.any():
        mask[:] = True
    a = layout.areas[mask]  # (k,)
    cx, cy = layout.centres[mask].T  # (k,), (k,)
    hx, hy = layout.half_sizes[mask].T
    area = float(a.sum())
    return ContactGeometry(
        A=area,
        rcx=float(a @ cx) / area,
        rcy=float(a @ cy) / area,
        Ixx=float(a @ (cy**2 + hy**2 / 3.0)),
        Iyy=float(a @ (cx**2 + hx**2 / 3.0)),
        Ixy=float(a @ (cx * cy)),
    )


def full_contact(layout: PadLayout) -> ContactGeometry:
    """Geometry with all four pads closed."""
    return contact_geometry([True] * N_PADS, layout)


def _check_cz(c_z: float) -> None:
    if not c_z > 0.0:
        raise ValueError(f"ground stiffness c_z must be > 0 in [N/m^3], got {c_z}")


def stiffness_matrix(geom: ContactGeometry, c_z: float) -> np.ndarray:
    """Contact stiffness U of eq. (13), lambda_f = U w_f.

    Args:
        geom: contact geometry relative to the TCP.
        c_z: ground stiffness per unit area in [N/m^3].

    Returns:
        U, shape (3, 3), rows [T_x, T_y, F_z], columns [sin gx, sin gy, z].
    """
    _check_cz(c_z)
    A, rcx, rcy, Ixx, Iyy, Ixy = geom
    return c_z * np.array([
        [-Ixx, Ixy, -rcy * A],
        [Ixy, -Iyy, rcx * A],
        [-rcy * A, rcx * A, -A],
    ])


def inverse_stiffness_closed_form(geom: ContactGeometry, c_z: float) -> np.ndarray:
    """V = U^-1 by the closed form of eq. (1A).

    Discrepancy in the paper: the scalar printed as "det(U_f,r)",
    c_z (Ixy^2 - 2 A Ixy rcx rcy + A Ixx rcx^2 + A Iyy rcy^2 - Ixx Iyy), is not the determinant of U: the
    true determinant is det(U) = A c_z^2 times that scalar (checked symbolically, and numerically in
    tests/test_contact_model.py). The printed matrix is correspondingly adj(U) / (A c_z^2), so the
    printed quotient, and this function, give the correct inverse; only the name "det" is wrong. The
    entries themselves have no sign slip.

    Args:
        geom: contact geometry relative to the TCP, A > 0.
        c_z: ground stiffness per unit area in [N/m^3].

    Returns:
        V, shape (3, 3), maps [T_x, T_y, F_z] to [sin gx, sin gy, z].
    """
    _check_cz(c_z)
    A, rcx, rcy, Ixx, Iyy, Ixy = geom
    if not A > 0.0:
        raise ValueError(f"contact area must be > 0, got {A}")
    d = c_z * (Ixy**2 - 2.0 * A * Ixy * rcx * rcy + A * Ixx * rcx**2 + A * Iyy * rcy**2 - Ixx * Iyy)
    v13 = Ixy * rcx - Iyy * rcy
    v23 = Ixx * rcx - Ixy * rcy
    m = np.array([
        [Iyy - A * rcx**2, Ixy - A * rcx * rcy, v13],
        [Ixy - A * rcx * rcy, Ixx - A * rcy**2, v23],
        [v13, v23, -(Ixy**2 - Ixx * Iyy) / A],
    ])
    return m / d


def v_full(layout: PadLayout, c_z: float) -> np.ndarray:
    """V_full = U^-1 for full contact, shape (3, 3), the static model of eq. (21)."""
    return inverse_stiffness_closed_form(full_contact(layout), c_z)
