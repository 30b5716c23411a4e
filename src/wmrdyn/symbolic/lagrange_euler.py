"""The Lagrange-Euler derivation (lecture 11 part 1): kinetic energy, Lagrange's equations, body velocities.

    T(q, q_dot) = 1/2 m |P_C_dot|^2 + 1/2 omega^T I_C omega            kinetic energy, inertial coordinates q
    d/dt (dT/dq_dot) - dT/dq = Q,   Q = W^T tau                         Lagrange's equations (no potential)
    q_dot = W^-1 nu,  then premultiply by W^-T                          to body velocities: D nu_dot + n = tau

Planar: q = eta = (x, y, psi), W = J(psi)^T, so Q = J(psi) tau and the map is q_dot = J xi,
q_ddot = J xi_dot + J_dot xi followed by a product with J^T (``docs/equations.md``).
T is written out in q and q_dot and differentiated directly.

6-DOF: q = (x, y, z, phi, theta, psi) with Z-Y-X Euler angles, nu = W(q) q_dot with
W = blockdiag(R^T, T^-1). T(q, q_dot) = T_B(W(q) q_dot) is differentiated by the chain rule,
dT/dq_dot = W^T dT_B/dnu and dT/dq = (d(W q_dot)/dq)^T dT_B/dnu, so the trigonometry stays in a
parameter-free 6x6 matrix that reduces to Kirchhoff's form [[S(omega), 0], [S(v), S(omega)]].
"""

from __future__ import annotations

import time
from dataclasses import replace

import sympy as sp

from . import _algebra as alg
from .equations import EquationsOfMotion, Step
from .symbols import centroidal_inertia, planar_symbols, spatial_symbols, t

__all__ = ["lagrange_euler"]


def lagrange_euler(spatial: bool = False) -> EquationsOfMotion:
    """Derive D xi_dot + n(xi) = tau from the kinetic energy with Lagrange's equations, keeping every step.

    Parameters
    ----------
    spatial : bool
        False (default): the planar model, q = eta = (x, y, psi), xi = (u, v, r).
        True: the 6-DOF rigid body, q = (x, y, z, phi, theta, psi) (Z-Y-X Euler angles),
        nu = (u, v, w, p, q, r).

    Returns
    -------
    EquationsOfMotion
        D, n and the steps: position and velocity of C, kinetic energy, generalized forces, Lagrange's
        equations, the map to body velocities.
    """
    start = time.perf_counter()
    eom = _spatial() if spatial else _planar()
    return replace(eom, seconds=time.perf_counter() - start)


def _check(what: str, ok: bool, value) -> None:
    # The derivation proves its own intermediate identities; a failure is a bug, never bad input.
    if not ok:
        raise RuntimeError(f"Lagrange-Euler derivation: {what} does not hold: {value}")


def _matrix_form(lhs, symbols):
    acc = sp.Matrix(symbols.acceleration)
    D = lhs.jacobian(acc).applyfunc(sp.expand)
    n = lhs.subs({a: 0 for a in acc}).applyfunc(sp.expand)
    _check("linearity in the accelerations", alg.is_zero_matrix(D * acc + n - lhs), lhs)
    return D, n


def _planar() -> EquationsOfMotion:
    sym = planar_symbols()
    m, I_cz, x_bc, y_bc = sym.parameters
    tau = sp.Matrix(sym.force)
    fn = alg.time_functions(sym.pose + sym.velocity)
    x, y, psi = (fn[s] for s in sym.pose)
    u, v, r = (fn[s] for s in sym.velocity)
    rates = dict(zip(sym.velocity, sym.acceleration))

    def freeze(e):
        return alg.freeze_time(e, fn, rates)

    angles = [sym.pose[2]]
    q = sp.Matrix([x, y, psi])
    q_dot = q.diff(t)

    steps = []
    R = alg.rotation_z(psi)[:2, :2]
    P_C = sp.Matrix([x, y]) + R * sp.Matrix([x_bc, y_bc])
    steps.append(Step("position of C", "P_C", freeze(P_C), r"{}^{I}P_C", "P_C = P_B + R(psi) P, in I"))
    P_C_dot = P_C.diff(t)
    steps.append(Step("velocity of C", "P_C_dot", freeze(P_C_dot), r"{}^{I}\dot{P}_C", "d/dt P_C"))

    # T = 1/2 m |P_C_dot|^2 + 1/2 I_cz psi_dot^2: no potential energy in the plane.
    T = sp.expand((m * (P_C_dot.T * P_C_dot)[0, 0] + I_cz * psi.diff(t) ** 2) / 2)
    steps.append(Step("kinetic energy", "T", alg.trig_reduce(freeze(T), angles), "T", "1/2 m |P_C_dot|^2 + 1/2 I_cz psi_dot^2"))

    lagrange = sp.Matrix([sp.diff(T.diff(qd), t) - T.diff(qi) for qi, qd in zip(q, q_dot)])
    steps.append(
        Step(
            "Lagrange's equations",
            "d/dt(dT/dq_dot) - dT/dq",
            freeze(lagrange).applyfunc(lambda e: alg.trig_reduce(e, angles)),
            r"\frac{d}{dt}\frac{\partial T}{\partial \dot{q}} - \frac{\partial T}{\partial q}",
            "= Q, q = eta = (x, y, psi)",
        )
    )
    J = alg.rotation_z(psi)
    steps.append(Step("generalized forces", "Q", freeze(J * tau), "Q", "Q = J(psi) tau (virtual power xi^T tau)"))

    # q_dot = J xi, q_ddot = J xi_dot + J_dot xi; then J^T (Lagrange) = J^T Q = tau.
    xi = sp.Matrix([u, v, r])
    q_dot_body = J * xi
    q_ddot_body = q_dot_body.diff(t).subs(psi.diff(t), r)
    to_body = {**dict(zip(q.diff(t, 2), q_ddot_body)), **dict(zip(q_dot, q_dot_body))}
    steps.append(Step("body velocities", "q_ddot", freeze(q_ddot_body), r"\ddot{q}", "q_dot = J xi, q_ddot = J xi_dot + J_dot xi"))
    lhs = freeze((J.T * lagrange.xreplace(to_body))).applyfunc(lambda e: alg.trig_reduce(e, angles))
    _check("independence of the heading", not any(e.has(sym.pose[2]) for e in lhs), lhs)
    steps.append(Step("equations of motion", "tau", lhs, r"\tau", "J^T (Lagrange's equations) = J^T J tau"))
    D, n = _matrix_form(lhs, sym)
    return EquationsOfMotion(D, n, sym, "lagrange-euler", False, tuple(steps))


def _spatial() -> EquationsOfMotion:
    sym = spatial_symbols()
    m = sym.mass
    nu = sp.Matrix(sym.velocity)
    v_B, omega_B = nu[:3, 0], nu[3:, 0]
    P = sym.centroid
    I_C = centroidal_inertia(sym)
    steps = []

    # Kinetic energy (Koenig): translation of C plus rotation about C. |P_C_dot| = |R^T P_C_dot| = |v_C|.
    v_C = v_B + alg.cross(omega_B, P)
    steps.append(Step("velocity of C in B", "v_C", v_C, r"{}^{B}v_C", "R^T P_C_dot = v_B + omega_B x P"))
    T_B = sp.expand((m * (v_C.T * v_C)[0, 0] + (omega_B.T * I_C * omega_B)[0, 0]) / 2)
    steps.append(Step("kinetic energy", "T", T_B, "T", "1/2 m |P_C_dot|^2 + 1/2 omega_B^T I_C omega_B"))

    # Inertial coordinates q and the velocity map nu = W(q) q_dot.
    x, y, z, phi, theta, psi = sym.pose
    angles = [phi, theta, psi]
    q = sp.Matrix(sym.pose)
    q_dot = sp.Matrix(sp.symbols("x_dot y_dot z_dot phi_dot theta_dot psi_dot", real=True))
    R = alg.rotation_zyx(phi, theta, psi)
    W = sp.diag(R.T, alg.euler_rates_to_body(phi, theta))
    W_inv = sp.diag(R, alg.body_to_euler_rates(phi, theta))
    _check("W^-1 W = 1", alg.is_zero_matrix((W_inv * W).applyfunc(lambda e: alg.trig_reduce(e, angles)) - sp.eye(6)), W_inv * W)
    steps.append(
        Step("inertial coordinates", "nu", W * q_dot, r"\nu", "nu = W(q) q_dot, W = blockdiag(R^T, T^-1), q = (x, y, z, phi, theta, psi)")
    )
    tau = sp.Matrix(sym.force)
    steps.append(Step("generalized forces", "Q", W.T * tau, "Q", "Q = W^T tau (virtual power nu^T tau)"))

    # Lagrange's equations with T(q, q_dot) = T_B(W(q) q_dot), by the chain rule:
    #   dT/dq_dot = W^T pi,  dT/dq = (d(W q_dot)/dq)^T pi,  pi = dT_B/dnu
    #   W^T tau = d/dt(W^T pi) - (d(W q_dot)/dq)^T pi
    #   tau = pi_dot + K pi,  K = W^-T (W_dot^T - (d(W q_dot)/dq)^T)  at q_dot = W^-1 nu
    pi = sp.Matrix([T_B.diff(s) for s in sym.velocity])
    steps.append(
        Step("body momenta", "dT/dnu", pi, r"\frac{\partial T}{\partial \nu}", "linear momentum and angular momentum about B, in B axes")
    )
    steps.append(
        Step(
            "Lagrange's equations",
            "d/dt(dT/dq_dot) - dT/dq",
            sp.MatrixSymbol("W^T", 6, 6) * sp.MatrixSymbol("pi_dot", 6, 1)
            + (sp.MatrixSymbol("W_dot^T", 6, 6) - sp.MatrixSymbol("(d(W q_dot)/dq)^T", 6, 6)) * sp.MatrixSymbol("pi", 6, 1),
            r"\frac{d}{dt}\frac{\partial T}{\partial \dot{q}} - \frac{\partial T}{\partial q}",
            "= Q, with dT/dq_dot = W^T pi and dT/dq = (d(W q_dot)/dq)^T pi",
            r"W^T \dot{\pi} + \left(\dot{W}^T - \left(\frac{\partial (W \dot{q})}{\partial q}\right)^T\right)"
            r" \pi",
        )
    )
    W_dot = sum((W.diff(qk) * qdk for qk, qdk in zip(q, q_dot)), sp.zeros(6, 6))
    K = W_inv.T * (W_dot.T - (W * q_dot).jacobian(q).T)
    K = K.xreplace(dict(zip(q_dot, W_inv * nu))).applyfunc(lambda e: alg.trig_reduce(e, angles))
    _check("independence of the pose", not K.has(*sym.pose), K)
    steps.append(
        Step(
            "Lagrange's equations in body velocities",
            "K(nu)",
            K,
            "K(\\nu)",
            "W^-T (W_dot^T - (d(W q_dot)/dq)^T): Kirchhoff's [[S(omega), 0], [S(v), S(omega)]]",
        )
    )

    fn = alg.time_functions(sym.velocity)
    pi_dot = alg.freeze_time(pi.xreplace(fn).diff(t), fn, dict(zip(sym.velocity, sym.acceleration)))
    lhs = (pi_dot + K * pi).applyfunc(sp.expand)
    steps.append(Step("equations of motion", "tau", lhs, r"\tau", "tau = d/dt(dT/dnu) + K(nu) dT/dnu"))
    D, n = _matrix_form(lhs, sym)
    return EquationsOfMotion(D, n, sym, "lagrange-euler", True, tuple(steps))
