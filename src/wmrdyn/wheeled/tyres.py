"""Tyre force laws: the force the ground puts on a wheel whose contact slips.

Each law is a small immutable parameter object (batched: array parameters describe one robot per
entry), and all of them share one scalar function, :func:`tyre_forces`, plain arithmetic that NumPy runs
on arrays and that Numba can compile into the kernels (see :mod:`wmrdyn.engine.protocol`).

Axes, per wheel (SAE-like): x along the wheel's rolling direction e = (cos theta, sin theta) in B,
y along its axle n = (-sin theta, cos theta), to its left; theta = alpha + beta (the wheel's orientation
plus its steering angle, :mod:`wmrdyn.wheeled.wheels`). Forces act on the wheel at its contact point,
in these axes [N]; normal loads F_z [N] are positive in compression.

Slip (:func:`contact_velocity`, :func:`slip`):

    (v_x, v_y) = (e . v_p, n . v_p),  v_p = (u - r y_w, v + r x_w)   the contact's velocity [m/s]
    v_ref = max(|v_x|, |R omega|, v_min)                              the blended reference speed [m/s]
    kappa = (R omega - v_x) / v_ref                                    slip ratio (> 0 driving)
    alpha = atan(v_y / v_ref)                                          slip angle [rad] (> 0: the contact
                                                                       slides to the wheel's left)

R omega [m/s] is the tread speed. Braking or rolling freely (|R omega| <= |v_x|, |v_x| >= v_min),
v_ref = |v_x| and these are the textbook definitions (Pacejka 2012, ch. 1); a locked wheel has
kappa = -1. Driving (|R omega| > |v_x|), v_ref = |R omega| and kappa = (R omega - v_x) / (R omega), the
driving-slip form that stays within [0, 1]; it is the textbook kappa / (1 + kappa), the same to first
order in the slip. The blend is the library's low-speed rule: kappa stays within [-2, 2] (a wheel
spinning at rest has kappa = 1, not infinity), and below v_min both slips become the slip velocities over
v_min, so every law gives a finite force that passes continuously through rest, stopping and
reversing (below v_min a linear law acts as a damper of coefficient C F_z / v_min). The slip
velocities themselves are recovered exactly: v_x - R omega = -v_ref kappa, v_y = v_ref tan alpha.

Laws (F_x, F_y in the wheel's axes, both opposing the slip velocity):

- :class:`LinearTyre`: F_x = C_k kappa F_z, F_y = -C_a alpha F_z, optionally capped on the friction
  circle |F| <= mu F_z (both scaled by the same factor);
- :class:`MagicFormula`: Pacejka's y(s) = D sin(C atan(B s - E (B s - atan(B s)))) per unit load,
  longitudinal in kappa and lateral in alpha [rad], combined by the friction ellipse: where
  (F_x / (D_x F_z))^2 + (F_y / (D_y F_z))^2 > 1, both are scaled back onto it;
- :class:`Coulomb`: rigid-plastic friction on the slip velocity v_s = (v_x - R omega, v_y),
  F = -mu F_z v_s / sqrt(|v_s|^2 + v_eps^2) (regularized below v_eps); or, with ``combined=False``,
  each axis on its own, F_x = -mu F_z v_sx / sqrt(v_sx^2 + v_eps^2) and likewise F_y.

Every law's coefficients are finite and at most 1e12 in magnitude, and the positive ones (stiffnesses,
B, C, D, friction, blend and slip speeds) at least 1e-12 (:data:`wmrdyn._validate.LARGEST`,
:data:`~wmrdyn._validate.SMALLEST`), the limits of a scenario's numbers: a blend speed of 5e-324 would
turn the slips into overflows, a stiffness factor of 5e-324 into a tyre that never pulls.

The power a tyre dissipates, :func:`dissipated_power`, P = -(F_x (v_x - R omega) + F_y v_y), is >= 0
for all three at every slip.

References: H. B. Pacejka, *Tire and Vehicle Dynamics*, 3rd ed., Butterworth-Heinemann 2012 (the magic
formula, ch. 4; slip definitions, ch. 1); E. Bakker, L. Nyborg, H. B. Pacejka, "Tyre modelling for use
in vehicle dynamics studies", SAE 870421 (1987).
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from typing import ClassVar

import numpy as np

from .. import _validate as check
from ..engine.protocol import register_jitable

__all__ = [
    "LinearTyre", "MagicFormula", "Coulomb", "TyreLaw", "TYRE_LAWS",
    "magic_formula", "tyre_forces", "coulomb_forces", "contact_velocity", "slip", "slip_tangent", "dissipated_power",
    "N_TYRE_PARAMETERS",
]  # fmt: skip

LINEAR, MAGIC_FORMULA, COULOMB = 0, 1, 2
"""The laws' kinds, the first argument of :func:`tyre_forces`."""

N_TYRE_PARAMETERS = 9
"""The length of a law's parameter vector (:meth:`TyreLaw.parameters`); its last entry is the law's
blend speed v_min [m/s] of :func:`slip`."""


# -- the arithmetic, shared by NumPy and the kernels -------------------------------------------------


@register_jitable
def magic_formula(B, C, D, E, s):
    """Pacejka's magic formula y = D sin(C atan(B s - E (B s - atan(B s)))) of slip s (scalars or arrays)."""
    Bs = B * s
    return D * np.sin(C * np.arctan(Bs - E * (Bs - np.arctan(Bs))))


@register_jitable
def tyre_forces(kind, P, o, kappa, alpha, Fz, v_ref, tan_alpha):
    """(F_x, F_y) [N] in the wheel's axes from the slip ratio ``kappa``, the slip angle ``alpha`` [rad]
    and its tangent ``tan_alpha``, the normal load ``Fz`` [N] and the reference speed ``v_ref`` [m/s]
    (see the module).

    ``kind``: :data:`LINEAR`, :data:`MAGIC_FORMULA` or :data:`COULOMB` (an integer fixed per wheel);
    ``P``: a sequence that holds the law's parameters (:meth:`TyreLaw.parameters`) from index ``o``.
    Coulomb's slip velocity takes ``tan_alpha`` (:func:`coulomb_forces`), the others ``alpha``:
    :meth:`TyreLaw.forces`, given alpha, passes tan(alpha); a model that has v_y / v_ref
    (:func:`slip_tangent`) calls :func:`coulomb_forces` itself on ``Coulomb`` and takes the arctangent
    for the others only, so that a robot on ``Coulomb`` takes none.
    """
    if kind == LINEAR:  # P[o:] = (C_k, C_a, mu or inf)
        fx = P[o] * kappa
        fy = -P[o + 1] * alpha
        cap = P[o + 2] / np.maximum(np.sqrt(fx * fx + fy * fy), 1e-300)  # the friction circle |F| <= mu F_z
        scale = np.minimum(cap, 1.0) * Fz
        return fx * scale, fy * scale
    if kind == MAGIC_FORMULA:  # P[o:] = (B_x, C_x, D_x, E_x, B_y, C_y, D_y, E_y)
        fx = magic_formula(P[o], P[o + 1], P[o + 2], P[o + 3], kappa)
        fy = -magic_formula(P[o + 4], P[o + 5], P[o + 6], P[o + 7], alpha)
        ex, ey = fx / P[o + 2], fy / P[o + 6]
        cap = 1.0 / np.maximum(np.sqrt(ex * ex + ey * ey), 1e-300)  # the friction ellipse
        scale = np.minimum(cap, 1.0) * Fz
        return fx * scale, fy * scale
    return coulomb_forces(P, o, kappa, tan_alpha, Fz, v_ref)


@register_jitable(inline="always")
def coulomb_forces(P, o, kappa, tan_alpha, Fz, v_ref):
    """:func:`tyre_forces` of ``Coulomb``, P[o:] = (mu, v_eps, w), on the slip velocity
    v_s = v_ref (-kappa, tan alpha) [m/s]: w = 0 combined (|F| <= mu F_z), w = 1 each axis on its own
    (|F_x|, |F_y| <= mu F_z), with no branch, so that arrays of laws mix."""
    sx = -v_ref * kappa
    sy = v_ref * tan_alpha
    e2 = P[o + 1] * P[o + 1]
    keep = 1.0 - P[o + 2]
    mu = P[o] * Fz
    return -mu * sx / np.sqrt(sx * sx + keep * sy * sy + e2), -mu * sy / np.sqrt(keep * sx * sx + sy * sy + e2)


@register_jitable
def contact_velocity(x, y, cos_theta, sin_theta, u, v, r):
    """(v_x, v_y) [m/s]: the velocity of a wheel's contact in its own axes, for a wheel centred at
    (x, y) [m] in B whose rolling direction has angle theta in B, on a body moving with xi = (u, v, r)."""
    px = u - r * y
    py = v + r * x
    return cos_theta * px + sin_theta * py, -sin_theta * px + cos_theta * py


@register_jitable
def slip(v_x, v_y, tread_speed, v_min):
    """(kappa, alpha [rad], v_ref [m/s]) from the contact velocity (v_x, v_y) [m/s] in the wheel's axes,
    the tread speed R omega [m/s] and the blend speed v_min [m/s] (see the module)."""
    kappa, tan_alpha, v_ref = slip_tangent(v_x, v_y, tread_speed, v_min)
    return kappa, np.arctan(tan_alpha), v_ref


@register_jitable
def slip_tangent(v_x, v_y, tread_speed, v_min):
    """(kappa, tan alpha = v_y / v_ref, v_ref [m/s]): :func:`slip` without the arctangent (which
    :func:`coulomb_forces` does not take)."""
    v_ref = np.maximum(np.maximum(np.abs(v_x), np.abs(tread_speed)), v_min)
    return (tread_speed - v_x) / v_ref, v_y / v_ref, v_ref


@register_jitable
def dissipated_power(Fx, Fy, v_x, v_y, tread_speed):
    """P = -(F_x (v_x - R omega) + F_y v_y) [W]: the power a tyre's forces (F_x, F_y) [N] take out of the
    motion, with the contact velocity (v_x, v_y) and tread speed R omega [m/s]; >= 0 for every law here."""
    return -(Fx * (v_x - tread_speed) + Fy * v_y)


# -- the laws ------------------------------------------------------------------------------------------


class TyreLaw:
    """What every tyre law offers: :meth:`forces`, and its ``kind`` and :meth:`parameters` for the kernels."""

    kind: ClassVar[int]
    name: ClassVar[str]

    def parameters(self) -> np.ndarray:
        """The law's parameter vector P of :func:`tyre_forces`, shape (..., 9): its coefficients (unused
        entries 0), then its blend speed v_min [m/s]."""
        raise NotImplementedError

    def __repr__(self) -> str:
        def show(value):
            if isinstance(value, tuple):
                return "(" + ", ".join(show(v) for v in value) + ")"
            if isinstance(value, np.ndarray):
                return repr(value.item()) if value.ndim == 0 else repr(value.tolist())
            return repr(value)

        args = ", ".join(f"{f.name}={show(getattr(self, f.name))}" for f in fields(self))
        return f"{type(self).__name__}({args})"

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The broadcast shape of the parameters (``()`` for one law)."""
        return self.parameters().shape[:-1]

    def forces(self, kappa, alpha, normal_load, speed=1.0) -> tuple[np.ndarray, np.ndarray]:
        """(F_x, F_y) [N] in the wheel's axes.

        Parameters
        ----------
        kappa : array_like
            Slip ratio (dimensionless, > 0 driving).
        alpha : array_like
            Slip angle [rad] (> 0 when the contact slides to the wheel's left).
        normal_load : array_like
            F_z [N], >= 0.
        speed : array_like
            The reference speed v_ref [m/s] of :func:`slip` (only :class:`Coulomb` reads it: its slip
            velocity is v_ref (-kappa, tan alpha)).

        Notes
        -----
        All four broadcast against each other and against the law's batch shape (shapes that do not
        are refused with a ``ValueError`` naming the argument). A force beyond the float64 range (a
        slip of 1e300) raises ``FloatingPointError``; no NumPy warning is emitted.
        """
        k = check.finite("kappa", kappa)
        a = check.finite("alpha", alpha)
        Fz = check.finite("normal_load", normal_load)
        if np.any(Fz < 0):
            raise ValueError(f"normal_load: expected loads >= 0 N, got {check._show(Fz)}")
        v = check.positive("speed", speed)
        _broadcastable(self, kappa=k, alpha=a, normal_load=Fz, speed=v)
        P = self.parameters()
        P = tuple(P[..., j] for j in range(N_TYRE_PARAMETERS))
        with np.errstate(all="ignore"):
            fx, fy = tyre_forces(self.kind, P, 0, k, a, Fz, v, np.tan(a))
        out = np.asarray(fx, dtype=float), np.asarray(fy, dtype=float)
        _finite(self, "forces", out, kappa=k, alpha=a, normal_load=Fz, speed=v)
        return out


def _finite(law: TyreLaw, method: str, out, **arguments) -> None:
    """Refuse a result beyond the float64 range (an inf or a NaN of finite arguments) with one
    ``FloatingPointError`` naming the method and its arguments."""
    if all(np.all(np.isfinite(part)) for part in out):
        return
    shown = ", ".join(f"{name} = {check._show(value)}" for name, value in arguments.items())
    raise FloatingPointError(f"{method}: the result overflows float64 (inf or nan) for {shown} of {law!r}")


def _broadcastable(law: TyreLaw, **arrays) -> None:
    """Refuse arguments whose shapes do not broadcast with each other and the law's batch shape, with a
    ``ValueError`` that names the first argument that does not fit."""
    seen = [("the law's parameters", law.batch_shape)]
    for name, arr in arrays.items():
        shape = np.shape(arr)
        try:
            np.broadcast_shapes(*(s for _, s in seen), shape)
        except ValueError:
            clash = next((other for other in seen if not _broadcasts(other[1], shape)), None)
            against = (
                f"{clash[0]}, shape {clash[1]}"
                if clash
                else f"the broadcast shape {np.broadcast_shapes(*(s for _, s in seen))} of {', '.join(n for n, _ in seen)}"
            )
            raise ValueError(f"{name}: shape {shape} does not broadcast with {against}") from None
        seen.append((name, shape))


def _broadcasts(a: tuple, b: tuple) -> bool:
    try:
        np.broadcast_shapes(a, b)
    except ValueError:
        return False
    return True


def _stack(*columns) -> np.ndarray:
    cols = np.broadcast_arrays(*(np.asarray(c, dtype=float) for c in columns))
    out = np.zeros(cols[0].shape + (N_TYRE_PARAMETERS,))
    for j, c in enumerate(cols):
        out[..., j] = c
    return check.frozen(out)


def _batch(names, *arrays):
    try:
        np.broadcast_shapes(*(a.shape for a in arrays))
    except ValueError:
        shapes = ", ".join(str(a.shape) for a in arrays)
        raise ValueError(f"{', '.join(names)}: batch shapes {shapes} do not broadcast") from None


@dataclass(frozen=True, init=False, eq=False, repr=False)
class LinearTyre(TyreLaw):
    """The linear tyre: F_x = C_k kappa F_z, F_y = -C_a alpha F_z, capped at mu F_z where given.

    Parameters
    ----------
    longitudinal_stiffness : float or array_like
        C_k, dimensionless (force per unit slip ratio, per unit normal load), from 1e-12 to 1e12.
    cornering_stiffness : float or array_like
        C_a [1/rad] (force per radian of slip angle, per unit normal load), from 1e-12 to 1e12.
    friction : float or array_like, optional
        mu from 1e-12 to 1e12: the forces are scaled together onto the circle |F| <= mu F_z where they exceed it
        (None: no cap).
    min_speed : float or array_like
        v_min [m/s] from 1e-12 to 1e12, the blend speed of :func:`slip` (default 0.1 m/s): below it the law acts as a
        damper of coefficient C F_z / v_min on the slip velocity.
    """

    kind: ClassVar[int] = LINEAR
    name: ClassVar[str] = "linear"
    longitudinal_stiffness: np.ndarray
    cornering_stiffness: np.ndarray
    friction: np.ndarray | None
    min_speed: np.ndarray

    def __init__(self, longitudinal_stiffness, cornering_stiffness, friction=None, *, min_speed=0.1):
        ck = check.bounded_size("longitudinal_stiffness", longitudinal_stiffness)
        ca = check.bounded_size("cornering_stiffness", cornering_stiffness, "[1/rad]")
        mu = None if friction is None else check.bounded_size("friction", friction)
        v = check.bounded_size("min_speed", min_speed, "[m/s]")
        _batch(("longitudinal_stiffness", "cornering_stiffness", "friction", "min_speed"), ck, ca, np.zeros(()) if mu is None else mu, v)
        object.__setattr__(self, "longitudinal_stiffness", check.frozen(ck))
        object.__setattr__(self, "cornering_stiffness", check.frozen(ca))
        object.__setattr__(self, "friction", None if mu is None else check.frozen(mu))
        object.__setattr__(self, "min_speed", check.frozen(v))

    def parameters(self) -> np.ndarray:
        mu = np.inf if self.friction is None else self.friction
        return _stack(self.longitudinal_stiffness, self.cornering_stiffness, mu, 0, 0, 0, 0, 0, self.min_speed)


@dataclass(frozen=True, init=False, eq=False, repr=False)
class MagicFormula(TyreLaw):
    """Pacejka's magic formula per unit load, y(s) = D sin(C atan(B s - E (B s - atan(B s)))).

    ``MagicFormula(B, C, D, E)(kappa)`` is the longitudinal force over the normal load, F_x / F_z;
    :meth:`lateral_curve` the lateral one, -F_y / F_z, of the slip angle alpha [rad]. Combined slip:
    the friction ellipse (see the module).

    Parameters
    ----------
    B, C, D, E : float or array_like
        The longitudinal coefficients: stiffness factor B from 1e-12 to 1e12, shape factor 1e-12 <= C < 2 (the force then
        never reverses against its slip, so the tyre never gives energy back), peak factor D from 1e-12 to 1e12 (the
        peak of F / F_z, the friction coefficient), curvature factor -1e12 <= E <= 1 (so that the argument of
        the sine grows with the slip).
    lateral : tuple (B, C, D, E), optional
        The lateral coefficients, alpha in radians (None: the longitudinal ones).
    min_speed : float or array_like
        v_min [m/s] from 1e-12 to 1e12, the blend speed of :func:`slip` (default 0.1 m/s).
    """

    kind: ClassVar[int] = MAGIC_FORMULA
    name: ClassVar[str] = "magic-formula"
    B: np.ndarray
    C: np.ndarray
    D: np.ndarray
    E: np.ndarray
    lateral: tuple
    min_speed: np.ndarray

    def __init__(self, B, C, D, E, *, lateral=None, min_speed=0.1):
        long = _magic_coefficients("", B, C, D, E)
        if lateral is None:
            lat = long
        else:
            if not isinstance(lateral, (tuple, list)) or len(lateral) != 4:
                raise ValueError(f"lateral: expected (B, C, D, E), got {check._show(lateral)}")
            lat = _magic_coefficients("lateral ", *lateral)
        v = check.bounded_size("min_speed", min_speed, "[m/s]")
        _batch(("B", "C", "D", "E", "lateral", "lateral", "lateral", "lateral", "min_speed"), *long, *lat, v)
        for name, value in zip("BCDE", long):
            object.__setattr__(self, name, value)
        object.__setattr__(self, "lateral", lat)
        object.__setattr__(self, "min_speed", check.frozen(v))

    def __call__(self, slip_ratio) -> np.ndarray:
        """F_x / F_z at slip ratio ``slip_ratio`` (array_like; broadcasts against the coefficients)."""
        s = check.finite("slip_ratio", slip_ratio)
        _broadcastable(self, slip_ratio=s)
        with np.errstate(all="ignore"):
            out = np.asarray(magic_formula(self.B, self.C, self.D, self.E, s), dtype=float)
        _finite(self, "__call__", (out,), slip_ratio=s)
        return out

    def lateral_curve(self, slip_angle) -> np.ndarray:
        """-F_y / F_z at slip angle ``slip_angle`` [rad] (pure lateral slip; broadcasts against the
        coefficients)."""
        a = check.finite("slip_angle", slip_angle)
        _broadcastable(self, slip_angle=a)
        with np.errstate(all="ignore"):
            out = np.asarray(magic_formula(*self.lateral, a), dtype=float)
        _finite(self, "lateral_curve", (out,), slip_angle=a)
        return out

    @property
    def peak_slip(self) -> np.ndarray:
        """The slip ratio at which :meth:`__call__` peaks (its value there is D); inf where C <= 1
        (the curve then rises to its limit without a peak)."""
        return _peak(self.B, self.C, self.E)

    @property
    def lateral_peak_slip(self) -> np.ndarray:
        """The slip angle [rad] at which :meth:`lateral_curve` peaks; inf where its C <= 1."""
        B, C, _, E = self.lateral
        return _peak(B, C, E)

    def parameters(self) -> np.ndarray:
        return _stack(self.B, self.C, self.D, self.E, *self.lateral, self.min_speed)


def _magic_coefficients(prefix, B, C, D, E):
    B = check.bounded_size(prefix + "B", B)
    C = check.bounded_size(prefix + "C", C)
    if np.any(C >= 2.0):
        raise ValueError(
            f"{prefix}C: expected a shape factor 0 < C < 2 (a force that never reverses against its slip), got {check._show(C)}"
        )
    D = check.bounded_size(prefix + "D", D)
    E = check.bounded(prefix + "E", E)
    if np.any(E > 1.0):
        raise ValueError(f"{prefix}E: expected a curvature factor E <= 1, got {check._show(E)}")
    return tuple(check.frozen(a) for a in (B, C, D, E))


def _peak(B, C, E) -> np.ndarray:
    """The slip s > 0 with C atan(phi(s)) = pi / 2, phi(s) = B s (1 - E) + E atan(B s) (increasing in s
    for E <= 1), by bisection on x = B s; inf where C <= 1."""
    with np.errstate(all="ignore"):  # the bracket's growth may pass the float64 range: never a warning
        return _bisect_peak(B, C, E)


def _bisect_peak(B, C, E) -> np.ndarray:
    B, C, E = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (B, C, E)))
    out = np.full(B.shape, np.inf)
    has = C > 1.0
    if not np.any(has):
        return out
    Bh, Ch, Eh = B[has], C[has], E[has]
    target = np.tan(0.5 * np.pi / Ch)

    def phi(x):
        return x * (1.0 - Eh) + Eh * np.arctan(x)

    lo, hi = np.zeros_like(Bh), np.ones_like(Bh)
    for _ in range(1000):  # grow the bracket (phi can grow as slowly as atan for E = 1)
        short = phi(hi) < target
        if not np.any(short):
            break
        hi = np.where(short, 2.0 * hi, hi)
    never = phi(hi) < target  # E = 1 and atan never reaches the target: no peak
    hi = np.where(never, 1.0, hi)
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        below = phi(mid) < target
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    out[has] = np.where(never, np.inf, 0.5 * (lo + hi) / Bh)
    return out


@dataclass(frozen=True, init=False, eq=False, repr=False)
class Coulomb(TyreLaw):
    """Rigid-plastic (Coulomb) friction on the contact's slip velocity, regularized at low sliding speed:
    F = -mu F_z v_s / sqrt(|v_s|^2 + v_eps^2), v_s = (v_x - R omega, v_y) [m/s] in the wheel's axes.

    Parameters
    ----------
    friction : float or array_like
        mu from 1e-12 to 1e12.
    slip_speed : float or array_like
        v_eps [m/s] from 1e-12 to 1e12: below it the force grows linearly with the sliding speed, as viscous friction
        of coefficient mu F_z / v_eps (default 0.01 m/s).
    combined : bool or array_like of bool
        True (default): isotropic friction, the force opposes the whole slip velocity and
        |F| <= mu F_z (a tread that slips along the wheel holds less sideways). False: each of the
        wheel's axes on its own, F_x = -mu F_z v_sx / sqrt(v_sx^2 + v_eps^2) and likewise F_y, so
        |F_x|, |F_y| <= mu F_z apart: the lateral friction of Kozlowski and Pazderski's skid-steer
        model (2004), which does not weaken while the tread slips (``docs/slip.md``).
    """

    kind: ClassVar[int] = COULOMB
    name: ClassVar[str] = "coulomb"
    friction: np.ndarray
    slip_speed: np.ndarray
    combined: np.ndarray

    def __init__(self, friction, slip_speed=0.01, *, combined=True):
        mu = check.bounded_size("friction", friction)
        v = check.bounded_size("slip_speed", slip_speed, "[m/s]")
        c = np.asarray(combined)
        if c.dtype != bool:
            raise ValueError(f"combined: expected True or False, got {check._show(combined)}")
        _batch(("friction", "slip_speed", "combined"), mu, v, c)
        object.__setattr__(self, "friction", check.frozen(mu))
        object.__setattr__(self, "slip_speed", check.frozen(v))
        c = np.array(c, dtype=bool)
        c.setflags(write=False)
        object.__setattr__(self, "combined", c)

    def parameters(self) -> np.ndarray:
        # v_min: any speed serves, the slip velocity comes back exactly from v_ref (see the module)
        return _stack(self.friction, self.slip_speed, np.logical_not(self.combined), 0, 0, 0, 0, 0, self.slip_speed)


TYRE_LAWS = {law.name: law for law in (LinearTyre, MagicFormula, Coulomb)}
"""The laws by the name a scenario file gives them (``[ground] model``)."""
