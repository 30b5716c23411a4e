"""Small symbolic tools shared by the derivations: cross products, rotations, exact trigonometric reduction."""

from __future__ import annotations

import sympy as sp

from . import symbols as S


def skew(a) -> sp.Matrix:
    """S(a), the skew-symmetric matrix with S(a) b = a x b."""
    a1, a2, a3 = a
    return sp.Matrix([[0, -a3, a2], [a3, 0, -a1], [-a2, a1, 0]])


def cross(a, b) -> sp.Matrix:
    """a x b for 3-vectors (column matrices)."""
    return skew(a) * sp.Matrix(b)


def rotation_z(angle) -> sp.Matrix:
    """R_z(angle), the rotation about the z axis; the planar R(psi) of the lecture."""
    c, s = sp.cos(angle), sp.sin(angle)
    return sp.Matrix([[c, -s, 0], [s, c, 0], [0, 0, 1]])


def rotation_zyx(phi, theta, psi) -> sp.Matrix:
    """R = R_z(psi) R_y(theta) R_x(phi), the rotation from B to I for Z-Y-X Euler angles (roll, pitch, yaw)."""
    cf, sf, ct, st = sp.cos(phi), sp.sin(phi), sp.cos(theta), sp.sin(theta)
    R_x = sp.Matrix([[1, 0, 0], [0, cf, -sf], [0, sf, cf]])
    R_y = sp.Matrix([[ct, 0, st], [0, 1, 0], [-st, 0, ct]])
    return rotation_z(psi) * R_y * R_x


def euler_rates_to_body(phi, theta) -> sp.Matrix:
    """T^-1(phi, theta): omega_B = T^-1 (phi_dot, theta_dot, psi_dot) for Z-Y-X Euler angles."""
    cf, sf, ct, st = sp.cos(phi), sp.sin(phi), sp.cos(theta), sp.sin(theta)
    return sp.Matrix([[1, 0, -st], [0, cf, ct * sf], [0, -sf, ct * cf]])


def body_to_euler_rates(phi, theta) -> sp.Matrix:
    """T(phi, theta) = (T^-1)^-1: (phi_dot, theta_dot, psi_dot) = T omega_B, singular at theta = +-pi/2."""
    cf, sf, ct, st = sp.cos(phi), sp.sin(phi), sp.cos(theta), sp.sin(theta)
    return sp.Matrix([[1, sf * st / ct, cf * st / ct], [0, cf, -sf], [0, sf / ct, cf / ct]])


def trig_reduce(expr, angles):
    """An exact normal form of ``expr`` modulo cos(a)^2 + sin(a)^2 = 1 for each angle a.

    cos and sin become polynomial variables; numerator and denominator are reduced modulo the ideal
    (c^2 + s^2 - 1, ...) (these polynomials already form a Groebner basis) and the quotient is
    cancelled. Far faster than ``trigsimp`` on large expressions, and a proof: the result is 0 exactly
    when ``expr`` vanishes identically.
    """
    expr = sp.sympify(expr)
    angles = [a for a in angles if expr.has(a)]
    if not angles:
        return sp.expand(expr)
    cs = [sp.Dummy(f"c_{a}") for a in angles]
    ss = [sp.Dummy(f"s_{a}") for a in angles]
    back = {}
    forward = {}
    for a, c, s in zip(angles, cs, ss):
        forward[sp.cos(a)] = c
        forward[sp.sin(a)] = s
        back[c], back[s] = sp.cos(a), sp.sin(a)
    e = sp.together(expr.xreplace(forward))
    if e.has(*angles):
        raise ValueError(f"trig_reduce: expected a rational function of cos and sin of {angles}, got {expr}")
    ideal = [c**2 + s**2 - 1 for c, s in zip(cs, ss)]
    gens = [*cs, *ss, *sorted(e.free_symbols - set(cs) - set(ss), key=str)]
    num, den = sp.fraction(e)

    def normal(poly):
        return sp.reduced(sp.expand(poly), ideal, *gens)[1]

    reduced = sp.cancel(normal(num) / normal(den))
    num, den = sp.fraction(reduced)
    return sp.expand(normal(num)).xreplace(back) / sp.expand(normal(den)).xreplace(back)


def time_functions(names: tuple[sp.Symbol, ...]) -> dict[sp.Symbol, sp.Expr]:
    """{symbol: symbol_name(t)}: the time-dependent versions of the given symbols."""
    return {s: sp.Function(s.name, real=True)(S.t) for s in names}


def freeze_time(expr, functions: dict[sp.Symbol, sp.Expr], rates: dict[sp.Symbol, sp.Symbol] | None = None):
    """Replace f(t) by its symbol and d f(t)/dt by the rate symbol (``rates[symbol]``, or ``<name>_dot``)."""
    mapping = {}
    for sym, f in functions.items():
        rate = (rates or {}).get(sym) or sp.Symbol(f"{sym.name}_dot", real=True)
        mapping[sp.Derivative(f, (S.t, 2))] = sp.Symbol(f"{sym.name}_ddot", real=True)
        mapping[sp.Derivative(f, S.t)] = rate
        mapping[f] = sym
    return sp.sympify(expr).xreplace(mapping) if not isinstance(expr, sp.MatrixBase) else expr.xreplace(mapping)


def expand_matrix(M) -> sp.ImmutableMatrix:
    """Entry-wise expansion: the canonical form of polynomial entries."""
    return sp.ImmutableMatrix(M).applyfunc(sp.expand)


def is_zero_matrix(M) -> bool:
    """True when every entry of ``M`` expands to 0 (a proof for polynomial entries)."""
    return all(sp.expand(e) == 0 for e in sp.Matrix(M))
