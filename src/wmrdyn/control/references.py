"""Reference motions for the controllers: a point (x_r(t), y_r(t)) in the inertial frame I and its
derivatives, the heading of its tangent psi_r = atan2(y_r', x_r') and the speed v_r = |p_r'|.

Each reference is a small immutable object. ``reference.at(t)`` evaluates it on arrays of times (NumPy);
its compiled twin, ``reference.function()``, is a ``numba.njit`` function of t that the controllers call
inside the kernels. Both return the same 11 numbers (the tuple :data:`FIELDS`):

    x, y [m], x', y' [m/s], x'', y'' [m/s^2], x''', y''' [m/s^3], psi [rad], psi' [rad/s], psi'' [rad/s^2]

with psi' = (x' y'' - y' x'') / v^2 and psi'' its derivative, v^2 = x'^2 + y'^2. A path whose speed
passes through 0 has no tangent there: the references refuse such parameters (``Line`` with speed 0),
and a table is refused where its spline's speed vanishes at a knot.

- :class:`Line`: from ``start`` [m] along ``heading`` [rad] at ``speed`` [m/s].
- :class:`Circle`: about ``centre`` [m], ``radius`` [m], at ``speed`` [m/s] (counter-clockwise for
  speed > 0), starting at angle ``phase`` [rad].
- :class:`FigureEight`: Gerono's lemniscate x = x_c + a sin(w t), y = y_c + (a/2) sin(2 w t), w = 2 pi /
  ``period``; its speed never vanishes (x' and y' are never 0 together).
- :class:`TableReference`: a cubic spline through (t_k, x_k, y_k) (SciPy's ``CubicSpline``, not-a-knot
  or periodic ends), held on its first and last segments' polynomials outside the table.

Every parameter is finite and at most :data:`LARGEST` (1e12) in magnitude, and a size (a radius, a
figure eight's size and period) at least :data:`SMALLEST` (1e-12), as in a scenario file: a circle of
radius 1e-300 m would turn at 1e300 rad/s, and its derivatives overflow. ``at`` raises a
``FloatingPointError`` naming ``t`` where a value is still not finite (a line at t = 1e300 s).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .. import _validate as check
from ..engine.protocol import register_jitable

__all__ = ["FIELDS", "Reference", "Line", "Circle", "FigureEight", "TableReference"]

FIELDS = ("x", "y", "dx", "dy", "ddx", "ddy", "dddx", "dddy", "psi", "dpsi", "ddpsi")
"""The names of the values a reference gives at a time, in order."""

LARGEST = check.LARGEST
"""The largest magnitude of a reference's parameter (SI units): the robot's and a scenario file's bound."""
SMALLEST = check.SMALLEST
"""The smallest size (a radius [m], a figure eight's size [m] or period [s]): the robot's bound on a size."""


@register_jitable
def _heading(dx, dy, ddx, ddy, dddx, dddy):
    """psi, psi', psi'' of the tangent from the first three derivatives (NumPy or scalars)."""
    Q = dx * dx + dy * dy
    N = dx * ddy - dy * ddx
    dN = dx * dddy - dy * dddx
    dQ = 2.0 * (dx * ddx + dy * ddy)
    return np.arctan2(dy, dx), N / Q, (dN * Q - N * dQ) / (Q * Q)


class Reference:
    """Base class: subclasses define ``_kind`` (an int) and ``_params()`` (a float array) and the
    polynomial or trigonometric point of ``_point``; ``at`` and ``function`` follow."""

    _kind: int = -1

    def _params(self) -> np.ndarray:
        raise NotImplementedError

    def at(self, t) -> tuple:
        """The reference at times ``t`` [s] (array_like, any shape): the tuple of :data:`FIELDS`, each of t's shape."""
        t = check.finite("t", t)
        with np.errstate(all="ignore"):
            point = _point(self._kind, self._params(), t)
            values = tuple(point) + tuple(_heading(*point[2:8]))
        bad = ~np.isfinite(np.stack(values))
        if np.any(bad):
            at = np.asarray(t).reshape(-1)[int(np.argmax(bad.reshape(len(FIELDS), -1).any(axis=0)))]
            raise FloatingPointError(f"t: {check._clip(repr(self))} is not finite (inf or nan) at t = {float(at)!r} s: "
                                     "its position or derivatives overflow float64 there")  # fmt: skip
        return values

    def function(self):
        """The compiled twin of :meth:`at` for one time: a ``numba.njit`` function ``f(t) -> tuple of 11 floats``."""
        from ..engine.protocol import numba

        kind, params = self._kind, self._params()
        point, heading = numba.njit(_point_scalar), numba.njit(_heading)

        @numba.njit
        def f(t):
            x, y, dx, dy, ddx, ddy, dddx, dddy = point(kind, params, t)
            psi, dpsi, ddpsi = heading(dx, dy, ddx, ddy, dddx, dddy)
            return x, y, dx, dy, ddx, ddy, dddx, dddy, psi, dpsi, ddpsi

        return f


@dataclass(frozen=True)
class Line(Reference):
    """A straight line from ``start`` = (x_0, y_0) [m] in I along ``heading`` [rad] at ``speed`` [m/s] (!= 0)."""

    start: tuple = (0.0, 0.0)
    heading: float = 0.0
    speed: float = 1.0
    _kind = 0

    def __post_init__(self):
        object.__setattr__(self, "start", _point_arg("start", self.start))
        object.__setattr__(self, "heading", _number("heading", self.heading))
        speed = _number("speed", self.speed)
        if abs(speed) < SMALLEST:  # 0, or a speed so small that the law divides by it into inf
            raise ValueError(
                f"speed: a line reference needs a speed != 0 (its heading is its tangent's), of magnitude at least {SMALLEST:g}, got {speed!r}"
            )
        object.__setattr__(self, "speed", speed)

    def _params(self):
        return np.array([*self.start, math.cos(self.heading) * self.speed, math.sin(self.heading) * self.speed])


@dataclass(frozen=True)
class Circle(Reference):
    """A circle about ``centre`` [m] of ``radius`` [m] (> 0) at ``speed`` [m/s] (!= 0; > 0 counter-clockwise),
    starting at the angle ``phase`` [rad] about the centre."""

    centre: tuple = (0.0, 0.0)
    radius: float = 1.0
    speed: float = 1.0
    phase: float = 0.0
    _kind = 1

    def __post_init__(self):
        object.__setattr__(self, "centre", _point_arg("centre", self.centre))
        object.__setattr__(self, "radius", _size("radius", self.radius))
        speed = _number("speed", self.speed)
        if abs(speed) < SMALLEST:
            raise ValueError(f"speed: a circle reference needs a speed != 0, of magnitude at least {SMALLEST:g}, got {speed!r}")
        object.__setattr__(self, "speed", speed)
        object.__setattr__(self, "phase", _number("phase", self.phase))

    def _params(self):
        return np.array([*self.centre, self.radius, self.speed / self.radius, self.phase])


@dataclass(frozen=True)
class FigureEight(Reference):
    """Gerono's lemniscate about ``centre`` [m]: x = x_c + a sin(w t), y = y_c + (a/2) sin(2 w t), with
    ``size`` a [m] (> 0) and w = 2 pi / ``period`` [s] (> 0). It starts at the centre heading atan(1) = 45 deg."""

    centre: tuple = (0.0, 0.0)
    size: float = 2.0
    period: float = 20.0
    _kind = 2

    def __post_init__(self):
        object.__setattr__(self, "centre", _point_arg("centre", self.centre))
        object.__setattr__(self, "size", _size("size", self.size))
        object.__setattr__(self, "period", _size("period", self.period))

    def _params(self):
        return np.array([*self.centre, self.size, 2.0 * math.pi / self.period])


@dataclass(frozen=True, init=False)
class TableReference(Reference):
    """A cubic spline through the points ``points`` (K, 2) [m] in I at ``times`` (K,) [s] (strictly
    increasing, K >= 4), with SciPy's ``CubicSpline`` (``bc_type="not-a-knot"``, or ``"periodic"`` when
    the path closes: first and last points equal). Its speed must not vanish at a knot."""

    times: np.ndarray
    coefficients: np.ndarray
    _kind = 3

    def __init__(self, times, points, *, periodic: bool = False):
        from scipy.interpolate import CubicSpline

        times = _bounded("times", check.finite("times", times))
        points = _bounded("points", check.finite("points", points))
        if times.ndim != 1 or times.size < 4:
            raise ValueError(f"times: expected a 1-D array of at least 4 times, got shape {times.shape}")
        if np.any(np.diff(times) <= 0):
            raise ValueError("times: expected strictly increasing times")
        if points.shape != (times.size, 2):
            raise ValueError(f"points: expected shape ({times.size}, 2) to match the times, got {points.shape}")
        if periodic and not np.allclose(points[0], points[-1]):
            raise ValueError(f"points: a periodic table must end where it starts, got {points[0].tolist()} and {points[-1].tolist()}")
        with np.errstate(all="ignore"):
            spline = CubicSpline(times, points, bc_type="periodic" if periodic else "not-a-knot")
            speed = np.linalg.norm(spline(times, 1), axis=-1)
        if not (np.all(np.isfinite(spline.c)) and np.all(np.isfinite(speed))):
            gap = float(np.min(np.diff(times)))
            raise ValueError(f"times: the spline through the points overflows float64 (knots {gap:.3g} s apart at the closest); "
                             "space the times further apart or the points closer together")  # fmt: skip
        if np.any(speed <= 1e-9 * (1.0 + np.abs(points).max())):
            k = int(np.argmin(speed))
            raise ValueError(f"points: the path stops at t = {times[k]:g} s (speed {speed[k]:.3g} m/s): its heading is undefined there")
        object.__setattr__(self, "times", check.frozen(times))
        # (4, K-1, 2) -> rows: segment k, columns [t_k, then c3, c2, c1, c0 for x, then for y]
        c = spline.c
        table = np.concatenate([times[:-1, None], c[:, :, 0].T, c[:, :, 1].T], axis=1)
        object.__setattr__(self, "coefficients", check.frozen(np.ascontiguousarray(table)))

    def _params(self):
        return self.coefficients.reshape(-1)


def _bounded(name, arr: np.ndarray) -> np.ndarray:
    """``arr`` (finite), or a ValueError naming it where an entry exceeds :data:`LARGEST` in magnitude."""
    if arr.size and np.max(np.abs(arr)) > LARGEST:
        raise ValueError(f"{name}: expected values of magnitude <= {LARGEST:g}, got {check._show(arr)}")
    return arr


def _point_arg(name, value) -> tuple:
    """One point (x, y) [m] as a tuple of floats, or a ValueError naming it."""
    arr = _bounded(name, check.vector(name, value, 2))
    if arr.ndim != 1:
        raise ValueError(f"{name}: expected one point (x, y) [m], got shape {arr.shape}")
    return tuple(float(v) for v in arr)


def _number(name, value) -> float:
    arr = _bounded(name, check.finite(name, value))
    if arr.ndim != 0:
        raise ValueError(f"{name}: expected one number, got shape {arr.shape}")
    return float(arr)


def _size(name, value) -> float:
    """One size (> 0) within [:data:`SMALLEST`, :data:`LARGEST`], or a ValueError naming it with the bounds."""
    x = _number(name, check.positive(name, value))
    if x < SMALLEST:
        raise ValueError(f"{name}: expected a value >= {SMALLEST:g} (and <= {LARGEST:g}), got {x!r}")
    return x


@register_jitable
def _point_scalar(kind, p, t):
    """(x, y, x', y', x'', y'', x''', y''') at one time t [s] (plain scalar code, compiled by ``function``)."""
    if kind == 0:  # line
        return p[0] + p[2] * t, p[1] + p[3] * t, p[2], p[3], 0.0, 0.0, 0.0, 0.0
    if kind == 1:  # circle: angle phase + w t
        a = p[4] + p[3] * t
        w = p[3]
        c, s = math.cos(a), math.sin(a)
        R = p[2]
        return p[0] + R * c, p[1] + R * s, -R * w * s, R * w * c, -R * w * w * c, -R * w * w * s, R * w * w * w * s, -R * w * w * w * c
    if kind == 2:  # Gerono's lemniscate
        a, w = p[2], p[3]
        s1, c1 = math.sin(w * t), math.cos(w * t)
        s2, c2 = math.sin(2.0 * w * t), math.cos(2.0 * w * t)
        return (p[0] + a * s1, p[1] + 0.5 * a * s2, a * w * c1, a * w * c2, -a * w * w * s1, -2.0 * a * w * w * s2,
                -a * w * w * w * c1, -4.0 * a * w * w * w * c2)  # fmt: skip
    # a table: rows of 9 (t_k, x: c3 c2 c1 c0, y: c3 c2 c1 c0); the segment holding t (the end ones outside)
    K = len(p) // 9
    lo, hi = 0, K - 1
    while lo < hi:  # the last segment whose start is <= t
        mid = (lo + hi + 1) // 2
        if p[9 * mid] <= t:
            lo = mid
        else:
            hi = mid - 1
    b = 9 * lo
    d = t - p[b]
    x3, x2, x1, x0 = p[b + 1], p[b + 2], p[b + 3], p[b + 4]
    y3, y2, y1, y0 = p[b + 5], p[b + 6], p[b + 7], p[b + 8]
    return (((x3 * d + x2) * d + x1) * d + x0, ((y3 * d + y2) * d + y1) * d + y0,
            (3.0 * x3 * d + 2.0 * x2) * d + x1, (3.0 * y3 * d + 2.0 * y2) * d + y1,
            6.0 * x3 * d + 2.0 * x2, 6.0 * y3 * d + 2.0 * y2, 6.0 * x3, 6.0 * y3)  # fmt: skip


def _point(kind, p, t):
    """:func:`_point_scalar` at every time of the array t: the compiled twin's numbers, time by time."""
    rows = [_point_scalar(kind, p, float(x)) for x in t.reshape(-1)]
    return tuple(np.array([row[j] for row in rows]).reshape(t.shape) for j in range(8))
