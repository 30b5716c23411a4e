"""The documented symbols of the derivations, in the lecture's notation.

Planar model (``docs/equations.md``)

    parameters  m, I_cz, x_bc, y_bc        mass [kg], yaw inertia about C [kg m^2], P = (x_bc, y_bc) [m]
    velocity    xi     = (u, v, r)          surge, sway [m/s], yaw rate [rad/s], of B in B axes
    rates       xi_dot = (u_dot, v_dot, r_dot)
    forces      tau    = (F_x, F_y, M_z)    force along B's axes [N], moment about B's z axis [N m]
    pose        eta    = (x, y, psi)        of B in I [m, m, rad]

General rigid body (lecture eq. 1)

    parameters  m, I_cx, I_cy, I_cz, I_cxy, I_cxz, I_cyz, x_bc, y_bc, z_bc
                the entries of the centroidal inertia tensor I_C (in B axes) and P = (x_bc, y_bc, z_bc):
                I_C = [[I_cx, I_cxy, I_cxz], [I_cxy, I_cy, I_cyz], [I_cxz, I_cyz, I_cz]]
                (I_cxy is the tensor entry, i.e. minus the product of inertia: I_cxy = -int x y dm)
    velocity    nu     = (u, v, w, p, q, r) = (v_B, omega_B), B's linear and angular velocity in B axes
    rates       nu_dot = (u_dot, v_dot, w_dot, p_dot, q_dot, r_dot)
    forces      tau    = (F_x, F_y, F_z, M_x, M_y, M_z), force along B's axes and moment about B
    pose        (x, y, z, phi, theta, psi)  position of B in I and Z-Y-X Euler angles (roll, pitch, yaw)

Every symbol is real; the time functions of the derivations (``u(t)`` ...) are replaced by these
symbols in the results.
"""

from __future__ import annotations

from typing import NamedTuple

import sympy as sp

__all__ = ["SymbolSet", "planar_symbols", "spatial_symbols", "centroidal_inertia", "t"]

#: time [s]
t = sp.Symbol("t", real=True)


def _real(names: str) -> tuple[sp.Symbol, ...]:
    return tuple(sp.symbols(names, real=True))


m = sp.Symbol("m", positive=True)
I_cx, I_cy, I_cz, I_cxy, I_cxz, I_cyz = _real("I_cx I_cy I_cz I_cxy I_cxz I_cyz")
x_bc, y_bc, z_bc = _real("x_bc y_bc z_bc")
u, v, w, p, q, r = _real("u v w p q r")
u_dot, v_dot, w_dot, p_dot, q_dot, r_dot = _real("u_dot v_dot w_dot p_dot q_dot r_dot")
F_x, F_y, F_z, M_x, M_y, M_z = _real("F_x F_y F_z M_x M_y M_z")
x, y, z, phi, theta, psi = _real("x y z phi theta psi")


class SymbolSet(NamedTuple):
    """The symbols of one model: what an :class:`~wmrdyn.symbolic.EquationsOfMotion` is written in."""

    parameters: tuple[sp.Symbol, ...]
    velocity: tuple[sp.Symbol, ...]
    acceleration: tuple[sp.Symbol, ...]
    force: tuple[sp.Symbol, ...]
    pose: tuple[sp.Symbol, ...]

    @property
    def centroid(self) -> sp.Matrix:
        """P, the position of C relative to B in B axes, always a 3-vector (planar: z_bc = 0)."""
        names = {s.name: s for s in self.parameters}
        return sp.Matrix([names["x_bc"], names["y_bc"], names.get("z_bc", sp.S.Zero)])

    @property
    def mass(self) -> sp.Symbol:
        """m."""
        return self.parameters[0]


def planar_symbols() -> SymbolSet:
    """The planar model's symbols: parameters (m, I_cz, x_bc, y_bc), xi = (u, v, r), tau = (F_x, F_y, M_z)."""
    return SymbolSet(
        parameters=(m, I_cz, x_bc, y_bc),
        velocity=(u, v, r),
        acceleration=(u_dot, v_dot, r_dot),
        force=(F_x, F_y, M_z),
        pose=(x, y, psi),
    )


def spatial_symbols() -> SymbolSet:
    """The 6-DOF model's symbols: ten inertial parameters, nu = (u, v, w, p, q, r), tau = (F, M)."""
    return SymbolSet(
        parameters=(m, I_cx, I_cy, I_cz, I_cxy, I_cxz, I_cyz, x_bc, y_bc, z_bc),
        velocity=(u, v, w, p, q, r),
        acceleration=(u_dot, v_dot, w_dot, p_dot, q_dot, r_dot),
        force=(F_x, F_y, F_z, M_x, M_y, M_z),
        pose=(x, y, z, phi, theta, psi),
    )


def centroidal_inertia(symbols: SymbolSet) -> sp.Matrix:
    """I_C, the centroidal inertia tensor in B axes, of the 6-DOF model."""
    names = {s.name: s for s in symbols.parameters}
    return sp.Matrix(
        [
            [names["I_cx"], names["I_cxy"], names["I_cxz"]],
            [names["I_cxy"], names["I_cy"], names["I_cyz"]],
            [names["I_cxz"], names["I_cyz"], names["I_cz"]],
        ]
    )
