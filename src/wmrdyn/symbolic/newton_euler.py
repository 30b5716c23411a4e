"""The Newton-Euler derivation, step by step as in lecture 11 part 2: Newton's equation and Euler's axiom.

    P_C = P_B + R P                                   position of C (P fixed in B)
    P_C_dot = R (v_B + omega_B x P)                   R_dot = S(omega) R, eta_dot = J(psi) xi
    a_C = a_B + alpha_B x P + omega_B x v_B + omega_B x (omega_B x P)      in B (lecture eq. 4-6)
          slip   tangential    Coriolis        centripetal
    F = m a_C                                         Newton's equation
    M_B = I_C alpha_B + omega_B x (I_C omega_B) + m P x a_C              Euler's axiom about B
    D xi_dot + n(xi) = tau                            matrix form (lecture eq. 7-8)

The planar derivation differentiates P_C(t) = (x, y, 0) + R(psi) P twice in the inertial frame and maps
the result into B with R^T; the 6-DOF one uses the transport theorem d/dt (R x) = R (x_dot + omega_B x x),
which is R_dot = R S(omega_B) for a general rotation.
"""

from __future__ import annotations

import time
from dataclasses import replace

import sympy as sp

from . import _algebra as alg
from .equations import EquationsOfMotion, Step
from .symbols import centroidal_inertia, planar_symbols, spatial_symbols, t

__all__ = ["newton_euler"]


def newton_euler(spatial: bool = False) -> EquationsOfMotion:
    """Derive D xi_dot + n(xi) = tau with Newton's equation and Euler's axiom, keeping every step.

    Parameters
    ----------
    spatial : bool
        False (default): the planar model in xi = (u, v, r) with parameters (m, I_cz, x_bc, y_bc).
        True: the general 6-DOF rigid body (lecture eq. 1) in nu = (u, v, w, p, q, r) with a full
        centroidal inertia tensor and P = (x_bc, y_bc, z_bc); tau = (F_x, F_y, F_z, M_x, M_y, M_z).

    Returns
    -------
    EquationsOfMotion
        D, n and the steps: position, velocity and acceleration of C (slip, tangential, Coriolis and
        centripetal terms apart), Newton's equation, Euler's axiom, the equations of motion.
    """
    start = time.perf_counter()
    eom = _spatial() if spatial else _planar()
    return replace(eom, seconds=time.perf_counter() - start)


def _acceleration_split(a_B, alpha_B, omega_B, v_B, P):
    """The lecture's four named parts of a_C in B (eq. 4-6)."""
    return {
        "slip": a_B,
        "tangential": alg.cross(alpha_B, P),
        "Coriolis": alg.cross(omega_B, v_B),
        "centripetal": alg.cross(omega_B, alg.cross(omega_B, P)),
    }


_SPLIT_LHS = {
    "slip": ("a_B", r"a_B"),
    "tangential": ("alpha_B x P", r"\alpha_B \times P"),
    "Coriolis": ("omega_B x v_B", r"\omega_B \times v_B"),
    "centripetal": ("omega_B x (omega_B x P)", r"\omega_B \times (\omega_B \times P)"),
}


def _split_steps(split, freeze):
    return [
        Step(f"{name} acceleration", _SPLIT_LHS[name][0], freeze(term), _SPLIT_LHS[name][1], "part of a_C (lecture eq. 4-6)")
        for name, term in split.items()
    ]


def _check_zero(what: str, M) -> None:
    # The derivation proves its own intermediate identities; a failure is a bug, never bad input.
    if not alg.is_zero_matrix(M):
        raise RuntimeError(f"Newton-Euler derivation: {what} does not hold: residual {sp.Matrix(M).T}")


def _matrix_form(lhs, symbols):
    """Split tau = lhs into D xi_dot + n(xi): D = d lhs / d xi_dot, n = lhs at xi_dot = 0."""
    acc = sp.Matrix(symbols.acceleration)
    D = lhs.jacobian(acc).applyfunc(sp.expand)
    n = lhs.subs({a: 0 for a in acc}).applyfunc(sp.expand)
    _check_zero("linearity in the accelerations", D * acc + n - lhs)
    return D, n


def _planar() -> EquationsOfMotion:
    sym = planar_symbols()
    m, I_cz, x_bc, y_bc = sym.parameters
    fn = alg.time_functions(sym.pose + sym.velocity)
    x, y, psi = (fn[s] for s in sym.pose)
    u, v, r = (fn[s] for s in sym.velocity)
    rates = dict(zip(sym.velocity, sym.acceleration))

    def freeze(e):
        return alg.freeze_time(e, fn, rates)

    angles = [sym.pose[2]]

    def to_body(vec):
        return vec.applyfunc(lambda e: alg.trig_reduce(freeze(e), angles))

    steps = []
    # ^I P_C = ^I P_B + R(psi) ^B P: a vector sum; P is fixed in B.
    P = sp.Matrix([x_bc, y_bc, 0])
    R = alg.rotation_z(psi)
    P_C = sp.Matrix([x, y, 0]) + R * P
    steps.append(Step("position of C", "P_C", freeze(P_C), r"{}^{I}P_C", "P_C = P_B + R(psi) P"))

    # R_dot = S(omega) R with omega = (0, 0, psi_dot).
    omega_I = sp.Matrix([0, 0, psi.diff(t)])
    _check_zero("R_dot = S(omega) R", R.diff(t) - alg.skew(omega_I) * R)
    steps.append(Step("rotation rate", "R_dot", freeze(alg.skew(omega_I) * R), r"\dot{R}", "R_dot = S(omega) R"))

    P_C_dot = P_C.diff(t)
    steps.append(Step("velocity of C", "P_C_dot", freeze(P_C_dot), r"{}^{I}\dot{P}_C", "P_B_dot + R_dot P, P_dot = 0 (eq. 2)"))

    # eta_dot = J(psi) xi: the body velocities enter.
    J = R  # planar: J(psi) is R(psi) with the heading row
    xi = sp.Matrix([u, v, r])
    kinematics = dict(zip([x.diff(t), y.diff(t), psi.diff(t)], J * xi))
    steps.append(Step("kinematics", "eta_dot", freeze(J * xi), r"\dot{\eta}", "eta_dot = J(psi) xi"))

    P_C_dot = P_C_dot.subs(kinematics)
    v_C = to_body(R.T * P_C_dot)
    steps.append(Step("velocity of C in B", "v_C", v_C, r"{}^{B}v_C", "R^T P_C_dot = v_B + omega_B x P (lecture eq. 3)"))

    P_C_ddot = P_C_dot.diff(t).subs(kinematics)
    a_C = to_body(R.T * P_C_ddot)
    steps.append(Step("acceleration of C in B", "a_C", a_C, r"{}^{B}a_C", "R^T P_C_ddot (lecture eq. 5)"))

    omega_B, v_B = sp.Matrix([0, 0, r]), sp.Matrix([u, v, 0])
    split = _acceleration_split(v_B.diff(t), omega_B.diff(t), omega_B, v_B, P)
    _check_zero("a_C = slip + tangential + Coriolis + centripetal", a_C - freeze(sum(split.values(), sp.zeros(3, 1))))
    steps += _split_steps(split, freeze)

    # Newton's equation F = m a_C, in B axes.
    F = m * a_C[:2, 0]
    steps.append(Step("Newton's equation", "(F_x, F_y)", F, r"\begin{bmatrix}F_x\\F_y\end{bmatrix}", "F = m a_C"))

    # Euler's axiom about B: the centroidal moment plus the moment of the inertia force m a_C at C.
    r_dot = sym.acceleration[2]
    M_z = I_cz * r_dot + m * (x_bc * a_C[1] - y_bc * a_C[0])
    steps.append(Step("Euler's axiom", "M_z", M_z, "M_z", "M_z = I_cz r_dot + m (x_bc a_cy - y_bc a_cx)"))

    lhs = sp.Matrix([F[0], F[1], M_z]).applyfunc(sp.expand)
    steps.append(Step("equations of motion", "tau", lhs, r"\tau", "(F_x, F_y, M_z), before the matrix split"))
    D, n = _matrix_form(lhs, sym)
    return EquationsOfMotion(D, n, sym, "newton-euler", False, tuple(steps))


def _spatial() -> EquationsOfMotion:
    sym = spatial_symbols()
    m = sym.mass
    fn = alg.time_functions(sym.velocity)
    u, v, w, p, q, r = (fn[s] for s in sym.velocity)
    rates = dict(zip(sym.velocity, sym.acceleration))

    def freeze(e):
        return alg.freeze_time(e, fn, rates)

    def body_rate(vec):
        # Body components of d/dt (R vec): the transport theorem, from R_dot = R S(omega_B).
        return vec.diff(t) + alg.cross(omega_B, vec)

    P = sym.centroid
    v_B, omega_B = sp.Matrix([u, v, w]), sp.Matrix([p, q, r])
    Rm, P_Bm, Pm = sp.MatrixSymbol("R", 3, 3), sp.MatrixSymbol("P_B", 3, 1), sp.MatrixSymbol("P", 3, 1)
    S_omega, v_Bm = sp.MatrixSymbol("S(omega_B)", 3, 3), sp.MatrixSymbol("v_B", 3, 1)
    steps = [
        Step("position of C", "P_C", P_Bm + Rm * Pm, r"{}^{I}P_C", "P fixed in B; R rotates B into I"),
        Step(
            "rotation rate", "R_dot", Rm * S_omega, r"\dot{R}", "R_dot = R S(omega_B) = S(omega_I) R, omega_B in B axes", r"R\, S(\omega_B)"
        ),
        Step(
            "velocity of C",
            "P_C_dot",
            Rm * (v_Bm + S_omega * Pm),
            r"{}^{I}\dot{P}_C",
            "P_B_dot = R v_B, R_dot P = R (omega_B x P) (lecture eq. 3)",
            r"R\,(v_B + \omega_B \times P)",
        ),
    ]
    v_C = v_B + alg.cross(omega_B, P)
    steps.append(Step("velocity of C in B", "v_C", freeze(v_C), r"{}^{B}v_C", "v_B + omega_B x P"))

    a_C = body_rate(v_C)
    steps.append(
        Step(
            "acceleration of C in B",
            "a_C",
            freeze(a_C).applyfunc(sp.expand),
            r"{}^{B}a_C",
            "R^T P_C_ddot = d/dt v_C + omega_B x v_C (lecture eq. 4-5)",
        )
    )
    split = _acceleration_split(v_B.diff(t), omega_B.diff(t), omega_B, v_B, P)
    _check_zero("a_C = slip + tangential + Coriolis + centripetal", a_C - sum(split.values(), sp.zeros(3, 1)))
    steps += _split_steps(split, freeze)

    F = m * a_C
    steps.append(Step("Newton's equation", "F", freeze(F).applyfunc(sp.expand), "F", "F = m a_C"))

    I_C = centroidal_inertia(sym)
    H_C = I_C * omega_B
    steps.append(Step("angular momentum about C", "H_C", freeze(H_C), "H_C", "I_C omega_B, in B axes"))
    M_C = body_rate(H_C)  # Euler's axiom about the centroid: M_C = d/dt H_C
    M_B = M_C + alg.cross(P, F)  # moved to B: the inertia force at C adds its moment P x F
    steps.append(Step("Euler's axiom", "M_B", freeze(M_B).applyfunc(sp.expand), "M_B", "I_C alpha_B + omega_B x (I_C omega_B) + m P x a_C"))

    # The lecture's eq. 1 writes the same moment with the inertia about B (parallel-axis theorem).
    I_B = I_C + m * ((P.T * P)[0, 0] * sp.eye(3) - P * P.T)
    steps.append(Step("parallel-axis theorem", "I_B", I_B, "I_B", "I_C + m (|P|^2 1 - P P^T)"))
    alpha_B = omega_B.diff(t)
    a_B = v_B.diff(t)
    M_B_eq1 = I_B * alpha_B + alg.cross(omega_B, I_B * omega_B) + m * alg.cross(P, a_B + alg.cross(omega_B, v_B))
    _check_zero("Euler's axiom in the form of lecture eq. 1", M_B - M_B_eq1)
    steps.append(
        Step(
            "Euler's axiom about B (lecture eq. 1)",
            "M_B",
            freeze(M_B_eq1),
            "M_B",
            "I_B alpha_B + omega_B x (I_B omega_B) + m P x (a_B + omega_B x v_B), the same",
        )
    )

    lhs = freeze(sp.Matrix.vstack(F, M_B)).applyfunc(sp.expand)
    steps.append(Step("equations of motion", "tau", lhs, r"\tau", "(F, M_B), before the matrix split"))
    D, n = _matrix_form(lhs, sym)
    return EquationsOfMotion(D, n, sym, "newton-euler", True, tuple(steps))
