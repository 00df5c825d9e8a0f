"""Second-order low-pass filter lpf(T, u) of the paper's Appendix 1 (Sygulla & Rixen 2020).

The continuous prototype is F(s) = 1 / (T^2 s^2 + 2 T s + 1) (critically damped, double pole at
-1/T), discretised with the bilinear (Tustin) transform s = (2/dt) (z - 1)/(z + 1). The filter works
element-wise on arrays of any shape, which eq. (20) needs for the 3x3 matrix V_f.

Used by: eq. (12) (T = 0.003 s, early-contact feed-forward) and eq. (20) (T = 0.005 s, V_f).
"""
from __future__ import annotations

import numpy as np


def bilinear_coefficients(T: float, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Return (b, a) of the discrete filter, a[0] == 1.

    Args:
        T: time constant in [s], > 0.
        dt: sample time in [s], > 0.
    """
    if T <= 0.0 or dt <= 0.0:
        raise ValueError(f"lpf needs T > 0 and dt > 0, got T={T}, dt={dt}")
    k = 2.0 / dt
    # Denominator T^2 s^2 + 2 T s + 1 with s = k (z-1)/(z+1), multiplied by (z+1)^2.
    c2 = (T * k) ** 2
    c1 = 2.0 * T * k
    a0 = c2 + c1 + 1.0
    a1 = 2.0 - 2.0 * c2
    a2 = c2 - c1 + 1.0
    b = np.array([1.0, 2.0, 1.0]) / a0
    a = np.array([1.0, a1 / a0, a2 / a0])
    return b, a


class LowPass2:
    """lpf(T, u) as a stateful filter (direct form II transposed), element-wise over `shape`.

    The recursion runs on Python floats, element by element, with the same coefficients and the same operations
    in the same order as the array form (y = b0 u + z1, z1 = b1 u − a1 y + z2, z2 = b2 u − a2 y): IEEE doubles
    either way, so the outputs are bit-identical to it, without numpy's per-operation overhead (~0.7 us for each
    of the nine array operations a tick; the 3-vector of (12) and the 3x3 V_f of (20) are far below the size where
    numpy pays off). The output `y` is a new array every call.

    Attributes:
        T: time constant in [s].
        dt: sample time in [s].
        y: the last output, an array of `shape` (a numpy float for shape ()).
    """

    def __init__(self, T: float, dt: float, shape: tuple[int, ...] = (), initial: float | np.ndarray = 0.0):
        self.T = float(T)
        self.dt = float(dt)
        self._b, self._a = bilinear_coefficients(self.T, self.dt)
        self._shape = tuple(shape)
        self._b0, self._b1, self._b2 = self._b.tolist()
        self._a1, self._a2 = self._a[1:].tolist()
        self.reset(initial)

    def reset(self, value: float | np.ndarray = 0.0) -> None:
        """Set the filter to steady state at `value` (output == input == value)."""
        v = np.broadcast_to(np.asarray(value, dtype=float), self._shape)
        # Steady state of DF-II transposed: y = v, z1 = (b1 - a1) v + z2, z2 = (b2 - a2) v.
        c1, c2 = self._b1 - self._a1, self._b2 - self._a2
        vs = v.ravel().tolist()
        self._z2 = [c2 * x for x in vs]
        self._z1 = [c1 * x + z2 for x, z2 in zip(vs, self._z2)]
        self.y = v.copy()

    def __call__(self, u: float | np.ndarray) -> np.ndarray:
        """Advance one sample with input `u` (of the filter's shape, or broadcastable to it); the new output."""
        u = np.asarray(u, dtype=float)
        if u.shape != self._shape:
            u = np.broadcast_to(u, self._shape)
        us = u.ravel().tolist()
        b0, b1, b2, a1, a2 = self._b0, self._b1, self._b2, self._a1, self._a2
        ys = [b0 * x + z1 for x, z1 in zip(us, self._z1)]
        self._z1 = [b1 * x - a1 * y + z2 for x, y, z2 in zip(us, ys, self._z2)]
        self._z2 = [b2 * x - a2 * y for x, y in zip(us, ys)]
        y = np.array(ys)
        if len(self._shape) != 1:
            y = y.reshape(self._shape)[()]  # [()]: shape () gives a numpy float, as the array form does
        self.y = y
        return y


class ScalarLowPass2:
    """lpf(T, u) for one scalar signal: the recursion of `LowPass2` in Python floats.

    Same coefficients and the same operations in the same order as `LowPass2` on a 0-d array (both are IEEE
    doubles, so the outputs are identical), without its conversions of the input and output to arrays.
    """

    def __init__(self, T: float, dt: float, initial: float = 0.0):
        self.T = float(T)
        self.dt = float(dt)
        b, a = bilinear_coefficients(self.T, self.dt)
        self._b0, self._b1, self._b2 = b.tolist()
        self._a1, self._a2 = a[1:].tolist()
        self.reset(initial)

    def reset(self, value: float = 0.0) -> None:
        """Set the filter to steady state at `value` (output == input == value)."""
        v = float(value)
        self._z2 = (self._b2 - self._a2) * v
        self._z1 = (self._b1 - self._a1) * v + self._z2
        self.y = v

    def __call__(self, u: float) -> float:
        """Advance one sample with input `u`; return the new output."""
        u = float(u)
        y = self._b0 * u + self._z1
        self._z1 = self._b1 * u - self._a1 * y + self._z2
        self._z2 = self._b2 * u - self._a2 * y
        self.y = y
        return y
