"""The time derivative of a steered (or castored) :class:`~wmrdyn.WheeledRobot` as plain scalar arithmetic.

The same functions run under Numba (P, y, u, du tuples of float64 scalars) and under NumPy (tuples of
arrays over the robots): see :mod:`wmrdyn.engine.protocol`. They compute what
``WheeledRobot._accelerations`` computes with its batched KKT solve (see :mod:`wmrdyn.wheeled.robot`):

    D_w xi_dot + n_w = B w + tau + A^T lambda,   A xi_dot + A_dot xi = 0
    D_w = D + sum_j I_j h_j h_j^T                  (inertial wheels j, rows h_j = rolling(theta_j + gamma_j) / R_j)
    n_w = n(xi) + sum_j h_j I_j beta_dot_j (dh_j . xi) + (0, 0, sum_i I_yaw,i beta_ddot_i)
    dh_j = no_slip(theta_j) / R_j (steered wheels only),   A_dot row = -rolling(theta) beta_dot

written out entry by entry: D_w^-1 by cofactors (of D_w scaled by 1 / D_00, so that nothing over- or
underflows for a robot of 1e-300 kg), and the pseudo-inverse (A D_w^-1 A^T)^+ of the KKT solve
through the constraint rows that are independent at generic steering states (chosen once by
:func:`layout`; at most two, since the degree of mobility is >= 1), which span the row space of A:
with q_k = D_w^-1 a_k for those rows and G = A [q_k] over all the rows,

    D_w^-1 A^T lambda = sum_k q_k mu_k,   mu = (G^T G)^-1 G^T b,   b = -A_dot xi - A D_w^-1 f

a 1x1 or 2x2 system that gives the pseudo-inverse's least-norm answer, also off the constraints
(where b leaves the range of G). At a singular steering state, where the kept rows themselves become
dependent, the small system is singular (the pseudo-inverse is not): this path then returns inf/NaN.

State y = (x, y, psi, u, v, r, s_0 .. s_{k-1}, c_0 .. c_{nc-1}) (steering states, then castor angles), then
with second-order servos the steering rates s_dot_0 .. s_dot_{k-1}, then with motors of L > 0 the motors'
currents i_0 .. i_{n_in-1}.
Inputs u = (w_0 .. w_{n_in-1}, tau_x, tau_y, tau_z, sdot_0 .. sdot_{k-1}); du has u's layout, and its
steering part is s_ddot (the rest is not read).

Layout Z (Python ints), with n_h inertial wheels (every wheel but the castors) and n_r kept rows:

    Z[0] n_in     driven wheels (wheel torques)        Z[4] n_r      constraint rows kept (0, 1 or 2)
    Z[1] k        steering states                      Z[5] linkage  0 IndependentSteering, 1 AckermannSteering
    Z[2] nc       castors                              Z[6] ns       steerable wheels (columns of beta)
    Z[3] n_h      inertial wheels                      Z[7] n_c      rows of A (``constrained_wheels``)
    Z[8 + j]                the steering column (into beta) turning inertial wheel j, or -1
    Z[8 + n_h + j]          the wheel-torque index of inertial wheel j, or -1 (not driven)
    Z[8 + 2 n_h + r]        the steering column turning row r of A, or -1
    Z[8 + 2 n_h + n_c + k]  the index of kept row k among the rows of A
    Z[8 + 2 n_h + n_c + n_r]      1 with DC motors (``actuators=``), 2 with motors of L > 0, else 0
    Z[9 + 2 n_h + n_c + n_r]      1 with steering servos (``servo=``), 2 with second-order ones, else 0

Parameters P, one row per robot (``parameters``; geometry repeated on every row):

    P[0] m, P[1] D_02 = -m y_bc, P[2] D_12 = m x_bc, P[3] D_22 = I_cz + m (x_bc^2 + y_bc^2)  (composite body)
    P[4] L, P[5] t            the Ackermann wheelbase and half track (0, 0 for IndependentSteering)
    P[6 + i]                  I_yaw of steerable wheel i (i < ns)
    P[6 + ns + 8 j + 0..7]    inertial wheel j: X, Y, cos(alpha + gamma), sin(alpha + gamma), 1 / R_e (R_e its rate scale),
                              spin inertia, cos alpha, sin alpha  (gamma the rate offset: a Swedish wheel's
                              roller angle, else 0)
    then 4 per row of A:      X, Y, cos alpha, sin alpha of its wheel
    then 4 per castor:        X, Y, alpha, offset d
    then, with motors, :data:`~wmrdyn.wheeled.motors.MOTOR_PARAMETERS` per driven wheel (and with L > 0 the
    n_in inductances after them), and with servos :data:`~wmrdyn.wheeled.servo.SERVO_PARAMETERS` per
    steering state (:data:`~wmrdyn.wheeled.servo.SECOND_ORDER_PARAMETERS` for second-order servos)

With DC motors the first n_in inputs are the motors' commands (volts or duties) and each driven wheel's
torque is its motor's at the wheel's rate phi_dot = h . xi, which on ideal rolling the body velocity and
the steering angle set (:func:`~wmrdyn.wheeled.motors.motor_torque`); the rotors' N^2 J_r are in the spin
inertias; with L > 0 the torque is the current state's (:func:`~wmrdyn.wheeled.motors.current_torque`) and
:func:`aux_rate` gives the currents' rates. With servos the steering inputs are the commanded steering
states, and s_dot, s_ddot come from :func:`~wmrdyn.wheeled.servo.servo_rate` instead of the inputs (for
second-order servos s_dot is the state, s_ddot :func:`~wmrdyn.wheeled.servo.servo_acceleration`). Only the
specialized ``rate`` (the one the engine runs) and :func:`aux_rate` know motors and servos; the generic
:func:`rate` takes the wheel torques and steering rates as inputs.

The steering angles enter as cos and sin (theta = alpha + beta by the angle-sum formulas); for the
Ackermann linkage cos beta = X_v / sqrt(Q), sin beta = Y_v / sqrt(Q) from one sin and cos of delta.
"""

from __future__ import annotations

import numpy as np

from ..engine.protocol import register_jitable
from ._algebra import _GENERIC_STEERING, _rank
from .motors import MOTOR_PARAMETERS, current_rate, inductances, motor_kind, motor_parameters
from .servo import SECOND_ORDER_PARAMETERS, SERVO_PARAMETERS, servo_acceleration, servo_order, servo_parameters, servo_rate
from .steering import AckermannSteering, IndependentSteering

__all__ = ["layout", "parameters", "rate", "aux_rate", "kept_rows", "specialized", "specialized_source"]

_LINKAGES = {IndependentSteering: 0, AckermannSteering: 1}


def _linkage_kind(robot) -> int:
    kind = _LINKAGES.get(type(robot.linkage))
    if kind is None:
        raise NotImplementedError(
            f"linkage: the scalar rate knows IndependentSteering and AckermannSteering, got {type(robot.linkage).__name__}"
        )
    return kind


def _samples(robot):
    k = robot.steering_size
    return [np.array([g + 0.37 * j for j in range(k)]) for g in _GENERIC_STEERING] if k else [np.zeros(0)]


def kept_rows(robot) -> tuple[int, ...]:
    """The rows of A (indices into ``constrained_wheels``) that the scalar KKT solve keeps, for ``robot``.

    Greedily, in row order, each row that raises the rank of the kept ones at every generic steering
    state (those of ``WheeledRobot._degrees``); the kept rows reach the rank of A there.
    """
    rows_at = [robot._rows(s)[2] for s in _samples(robot)]
    full = max(_rank(A) for A in rows_at)
    keep: list[int] = []
    for j in range(robot.n_constraints):
        if all(_rank(A[keep + [j]]) > len(keep) for A in rows_at):
            keep.append(j)
    if len(keep) != full or full > 2:  # cannot happen for a robot that moves (rank A <= 2)
        raise NotImplementedError(f"wheels: no set of {full} constraint rows is independent at the generic steering states")
    return tuple(keep)


def layout(robot) -> tuple[int, ...]:
    """Z, the structure of ``robot`` as Python ints (see the module); NotImplementedError for another linkage.

    Parameters
    ----------
    robot : WheeledRobot
        A robot with steering or castors.
    """
    kind = _linkage_kind(robot)
    inertial, steerable = robot._inertial, robot._steerable
    driven = robot._driven
    keep = kept_rows(robot)
    col = [steerable.index(i) if i in steerable else -1 for i in inertial]
    torque = [driven.index(i) if i in driven else -1 for i in inertial]
    row_col = [steerable.index(i) if i in steerable else -1 for i in robot._constrained]
    head = [robot.n_inputs, robot.steering_size, robot.n_castors, len(inertial), len(keep), kind, len(steerable), robot.n_constraints]
    actuators = [motor_kind(robot.actuators), servo_order(robot.servo)]
    return tuple(int(z) for z in head + col + torque + row_col + list(keep) + actuators)


def parameters(robot) -> np.ndarray:
    """P, shape (N or 1, p) float64: the composite body's D entries and the wheel and linkage constants.

    Parameters
    ----------
    robot : WheeledRobot
        A robot with steering or castors (chassis parameters of shape () or (N,)).
    """
    _linkage_kind(robot)
    body = robot.body
    m, xb, yb, I = (np.asarray(a, dtype=float) for a in np.broadcast_arrays(body.mass, body.x_bc, body.y_bc, body.inertia))
    N = max(m.size, 1)
    m, xb, yb, I = (a.reshape(-1) for a in (m, xb, yb, I))
    cols = [m, -m * yb, m * xb, body.inertia_about_body.reshape(-1) + 0.0 * m]
    link = robot.linkage
    shared = [link.wheelbase, link.half_track] if isinstance(link, AckermannSteering) else [0.0, 0.0]
    shared += [float(v) for v in robot._yaw]
    for j, i in enumerate(robot._inertial):
        a, g = robot._alpha[i], robot._alpha[i] + robot._rate_offset[i]
        # the spin inertia with the rotor's N^2 J_r where a motor drives the wheel (robot._spin)
        shared += [robot._X[i], robot._Y[i], np.cos(g), np.sin(g), 1.0 / robot._rate_scale[i], robot._spin[j], np.cos(a), np.sin(a)]
    for i in robot._constrained:
        a = robot._alpha[i]
        shared += [robot._X[i], robot._Y[i], np.cos(a), np.sin(a)]
    for i in robot._castors:
        shared += [robot._X[i], robot._Y[i], robot._alpha[i], robot.wheels[i].offset]
    extra = []
    if robot.actuators is not None:
        extra.append(motor_parameters(robot.actuators, N))
        if motor_kind(robot.actuators) == 2:
            extra.append(inductances(robot.actuators, N))
    if robot.servo is not None:
        extra.append(servo_parameters(robot.servo, N))
    P = np.empty((N, 4 + len(shared) + sum(e.shape[1] for e in extra)))
    for j, c in enumerate(cols):
        P[:, j] = c
    P[:, 4 : 4 + len(shared)] = np.asarray(shared, dtype=float)
    at = 4 + len(shared)
    for e in extra:
        P[:, at : at + e.shape[1]] = e
        at += e.shape[1]
    return np.ascontiguousarray(P)


@register_jitable
def _actuator_bases(Z):
    """Where the motors' and the servos' parameters start in P, for the layout Z (the motors' inductances,
    with L > 0, right after the motors' blocks, at motors + MOTOR_PARAMETERS n_in)."""
    n_in, nc, n_h, n_r, ns, n_c = Z[0], Z[2], Z[3], Z[4], Z[6], Z[7]
    motors = 6 + ns + 8 * n_h + 4 * n_c + 4 * nc
    kind = Z[8 + 2 * n_h + n_c + n_r]
    if kind == 2:  # the blocks and the inductances
        return motors, motors + (MOTOR_PARAMETERS + 1) * n_in
    return motors, motors + MOTOR_PARAMETERS * n_in * kind


@register_jitable
def _beta(Z, P, y, u, du, col, sd, cd):
    """(cos beta, sin beta, beta_dot, beta_ddot) of steering column ``col``, the steering rates and
    accelerations the inputs u and du; sd, cd = sin, cos of the Ackermann state delta (unused for
    independent steering)."""
    n_in = Z[0]
    if Z[5] == 1:
        return _beta_at(Z, P, y, u[n_in + 3], du[n_in + 3], col, sd, cd)
    return _beta_at(Z, P, y, u[n_in + 3 + col], du[n_in + 3 + col], col, sd, cd)


@register_jitable
def _beta_at(Z, P, y, dd, ddd, col, sd, cd):
    """(cos beta, sin beta, beta_dot, beta_ddot) of steering column ``col`` whose steering state (delta
    for Ackermann, s_col for independent steering) moves at rate ``dd`` and acceleration ``ddd``."""
    if Z[5] == 1:
        # Ackermann: beta = atan2(L sin d, L cos d -+ t sin d), left (col 0) with -, right with +
        sg = 2.0 * col - 1.0
        L, t = P[4], P[5]
        Yv = L * sd
        Xv = L * cd + sg * t * sd
        iQ = 1.0 / (Xv * Xv + Yv * Yv)
        irq = np.sqrt(iQ)
        J = L * L * iQ
        # d2beta/ddelta2 = -L^2 (-+ 2 L t cos 2d + t^2 sin 2d) / Q^2
        Hs = -(L * L) * (sg * 2.0 * L * t * (cd * cd - sd * sd) + t * t * (2.0 * sd * cd)) * (iQ * iQ)
        return Xv * irq, Yv * irq, J * dd, J * ddd + Hs * dd * dd
    # independent: beta = s
    b = y[6 + col]
    return np.cos(b), np.sin(b), dd, ddd


@register_jitable
def _solve3(c00, c01, c02, c11, c12, c22, idet, b0, b1, b2):
    """D^-1 b with D^-1 = C idet, C the (symmetric) cofactor matrix and idet = 1 / det D."""
    return (
        (c00 * b0 + c01 * b1 + c02 * b2) * idet,
        (c01 * b0 + c11 * b1 + c12 * b2) * idet,
        (c02 * b0 + c12 * b1 + c22 * b2) * idet,
    )


@register_jitable
def _pick(Z, P, y, u, du, col, sd, cd, B):
    """(cos beta, sin beta, beta_dot, beta_ddot) of steering column ``col``: from ``B``, those of the
    first four columns computed once per rate, else computed here."""
    if col < 4:
        return B[col]
    return _beta(Z, P, y, u, du, col, sd, cd)


@register_jitable
def _row(Z, P, y, u, du, r, sd, cd, B):
    """Row r of A: its no-slip row a and e = -(A_dot xi)_r = (rolling . xi) beta_dot."""
    n_h, ns = Z[3], Z[6]
    base = 6 + ns + 8 * n_h + 4 * r
    X, Y, ct, st = P[base], P[base + 1], P[base + 2], P[base + 3]
    col = Z[8 + 2 * n_h + r]
    e = 0.0 * y[0]
    if col >= 0:
        cb, sb, bd, bdd = _pick(Z, P, y, u, du, col, sd, cd, B)
        ct, st = ct * cb - st * sb, st * cb + ct * sb
        e = (ct * y[3] + st * y[4] + (X * st - Y * ct) * y[5]) * bd
    return -st, ct, X * ct + Y * st, e


@register_jitable
def rate(Z, P, y, u, du, c, s):
    """(x_dot, y_dot, psi_dot, u_dot, v_dot, r_dot): eta_dot = J(psi) xi and the constrained xi_dot."""
    n_in, n_h, n_r, ns = Z[0], Z[3], Z[4], Z[6]
    vu, vv, vr = y[3], y[4], y[5]
    z = 0.0 * y[0]
    sd, cd = z, z + 1.0
    if Z[5] == 1:  # Ackermann: sin and cos of delta, once
        sd, cd = np.sin(y[6]), np.cos(y[6])
    # the steering angles' cos, sin and rates of the first four columns, once
    one = (z + 1.0, z, z, z)
    B = (
        _beta(Z, P, y, u, du, 0, sd, cd) if ns > 0 else one,
        _beta(Z, P, y, u, du, 1, sd, cd) if ns > 1 else one,
        _beta(Z, P, y, u, du, 2, sd, cd) if ns > 2 else one,
        _beta(Z, P, y, u, du, 3, sd, cd) if ns > 3 else one,
    )
    m, d02, d12, d22 = P[0], P[1], P[2], P[3]
    # D_w = D + sum_j I_j h_j h_j^T (upper triangle)
    D00 = m + z
    D11 = m + z
    D01 = z
    D02 = d02 + z
    D12 = d12 + z
    D22 = d22 + z
    # f = B w + tau - n_w, n(xi) = r (-(m v + D12 r), m u + D02 r, D12 u - D02 v)
    f0 = u[n_in] + vr * (m * vv + d12 * vr)
    f1 = u[n_in + 1] - vr * (m * vu + d02 * vr)
    f2 = u[n_in + 2] - vr * (d12 * vu - d02 * vv)
    for j in range(n_h):
        base = 6 + ns + 8 * j
        X, Y, cp, sn = P[base], P[base + 1], P[base + 2], P[base + 3]
        sc, Iw, ct, st = P[base + 4], P[base + 5], P[base + 6], P[base + 7]
        col = Z[8 + j]
        bd = z
        if col >= 0:  # theta = alpha + beta: turn the rows by beta
            cb, sb, bd, bdd = _pick(Z, P, y, u, du, col, sd, cd, B)
            cp, sn = cp * cb - sn * sb, sn * cb + cp * sb
            ct, st = ct * cb - st * sb, st * cb + ct * sb
        # h = rolling(theta + gamma) / R_e
        h0, h1, h2 = cp * sc, sn * sc, (X * sn - Y * cp) * sc
        D00 = D00 + Iw * h0 * h0
        D01 = D01 + Iw * h0 * h1
        D02 = D02 + Iw * h0 * h2
        D11 = D11 + Iw * h1 * h1
        D12 = D12 + Iw * h1 * h2
        D22 = D22 + Iw * h2 * h2
        q = Z[8 + n_h + j]
        if q >= 0:  # B w: the driven wheel's torque along its row
            w = u[q]
            f0 = f0 + h0 * w
            f1 = f1 + h1 * w
            f2 = f2 + h2 * w
        if col >= 0:  # H^T I_w H_dot xi, H_dot row = no_slip(theta) / R_e * beta_dot
            g = Iw * bd * (-st * vu + ct * vv + (X * ct + Y * st) * vr) * sc
            f0 = f0 - h0 * g
            f1 = f1 - h1 * g
            f2 = f2 - h2 * g
    for i in range(ns):  # the steering reaction: n_w,r += sum_i I_yaw,i beta_ddot_i
        cb, sb, bd, bdd = _pick(Z, P, y, u, du, i, sd, cd, B)
        f2 = f2 - P[6 + i] * bdd
    # D_w^-1 = C / det, of D_w scaled by 1 / D_00 (so that neither det nor the sums below over- or
    # underflow for a tiny or huge robot): D_w^-1 x = Ds^-1 (x / D_00)
    k_ = 1.0 / D00
    D00, D01, D02, D11, D12, D22 = D00 * k_, D01 * k_, D02 * k_, D11 * k_, D12 * k_, D22 * k_
    c00 = D11 * D22 - D12 * D12
    c01 = D02 * D12 - D01 * D22
    c02 = D01 * D12 - D02 * D11
    c11 = D00 * D22 - D02 * D02
    c12 = D01 * D02 - D00 * D12
    c22 = D00 * D11 - D01 * D01
    det = 1.0 / (D00 * c00 + D01 * c01 + D02 * c02)  # its reciprocal, by which the solves multiply
    a0, a1, a2 = _solve3(c00, c01, c02, c11, c12, c22, det, f0 * k_, f1 * k_, f2 * k_)
    x_dot = c * vu - s * vv
    y_dot = s * vu + c * vv
    if n_r == 0:
        return x_dot, y_dot, vr, a0, a1, a2
    # xi_dot = a + D_w^-1 A^T lambda with lambda = (A D_w^-1 A^T)^+ b, b = -A_dot xi - A a: the
    # least-norm multipliers of all the rows, written on the kept rows K that span A's row space:
    # D_w^-1 A^T lambda = sum_k q_k mu_k, q_k = D_w^-1 a_k, mu = (G^T G)^-1 G^T b, G = A [q_k]
    # (equal to the pseudo-inverse's answer also off the constraints, where b leaves G's range)
    n_c = Z[7]
    first = 8 + 2 * n_h + n_c
    p0, p1, p2, _ = _row(Z, P, y, u, du, Z[first], sd, cd, B)
    q00, q01, q02 = _solve3(c00, c01, c02, c11, c12, c22, det, p0, p1, p2)
    q10, q11, q12 = z, z, z
    if n_r == 2:
        r0, r1, r2, _ = _row(Z, P, y, u, du, Z[first + 1], sd, cd, B)
        q10, q11, q12 = _solve3(c00, c01, c02, c11, c12, c22, det, r0, r1, r2)
    g00, g01, g11, h0, h1 = z, z, z, z, z
    for rr in range(n_c):
        e0_, e1_, e2_, e = _row(Z, P, y, u, du, rr, sd, cd, B)
        b = e - (e0_ * a0 + e1_ * a1 + e2_ * a2)
        G0 = e0_ * q00 + e1_ * q01 + e2_ * q02
        G1 = e0_ * q10 + e1_ * q11 + e2_ * q12
        g00 = g00 + G0 * G0
        g01 = g01 + G0 * G1
        g11 = g11 + G1 * G1
        h0 = h0 + G0 * b
        h1 = h1 + G1 * b
    if n_r == 1:
        mu0 = h0 / g00
        return x_dot, y_dot, vr, a0 + q00 * mu0, a1 + q01 * mu0, a2 + q02 * mu0
    dG = g00 * g11 - g01 * g01
    mu0 = (g11 * h0 - g01 * h1) / dG
    mu1 = (g00 * h1 - g01 * h0) / dG
    return (
        x_dot,
        y_dot,
        vr,
        a0 + q00 * mu0 + q10 * mu1,
        a1 + q01 * mu0 + q11 * mu1,
        a2 + q02 * mu0 + q12 * mu1,
    )


@register_jitable
def aux_rate(Z, P, y, u, du, c, s, i):
    """y_dot[i], i >= 6: the steering rate s_dot for a steering state, the castor's own rate for a castor."""
    n_in, k, n_h, ns, n_c = Z[0], Z[1], Z[3], Z[6], Z[7]
    if i < 6 + k:
        q = i - 6
        if Z[9 + 2 * n_h + n_c + Z[4]] == 1:  # a servo: s_dot = clip((c - s) / T, -r_max, r_max)
            b = _actuator_bases(Z)[1] + SERVO_PARAMETERS * q
            return servo_rate(P, b, u[n_in + 3 + q], du[n_in + 3 + q], y[i])[0]
        if Z[9 + 2 * n_h + n_c + Z[4]] == 2:  # a second-order servo: s_dot is a state
            return y[6 + k + Z[2] + q] + 0.0 * y[0]
        return u[n_in + 3 + q] + 0.0 * y[0]
    if i >= 6 + k + Z[2]:  # the actuators' states: second-order servos' rates, the motors' currents
        return _actuator_rate(Z, P, y, u, i)
    return _castor_rate(P, y, i, 6 + ns + 8 * n_h + 4 * n_c + 4 * (i - 6 - k))


@register_jitable
def _castor_rate(P, y, i, base):
    """y_dot[i] of a castor's angle, its parameters (X, Y, alpha, d) at P[base:]: c . xi =
    no_slip(theta) . xi / d - r with theta = alpha + y[i]."""
    X, Y, al, d = P[base], P[base + 1], P[base + 2], P[base + 3]
    th = al + y[i]
    ct, st = np.cos(th), np.sin(th)
    return (-st * y[3] + ct * y[4] + (X * ct + Y * st) * y[5]) / d - y[5]


@register_jitable
def _actuator_rate(Z, P, y, u, i):
    """y_dot[i] for i >= 6 + k + nc: s_ddot of a second-order servo's steering rate state
    (:func:`~wmrdyn.wheeled.servo.servo_acceleration`), else di/dt of a motor's current (L > 0,
    :func:`~wmrdyn.wheeled.motors.current_rate`) at its driven wheel's rate h . xi."""
    n_in, k, n_h, n_c = Z[0], Z[1], Z[3], Z[7]
    flags = 8 + 2 * n_h + n_c + Z[4]
    k2 = k if Z[flags + 1] == 2 else 0
    q = i - 6 - k - Z[2]
    motors, servos = _actuator_bases(Z)
    if q < k2:
        return servo_acceleration(P, servos + SECOND_ORDER_PARAMETERS * q, u[n_in + 3 + q], y[6 + q], y[i])
    j = q - k2
    return current_rate(P, motors + MOTOR_PARAMETERS * j, P[motors + MOTOR_PARAMETERS * n_in + j], u[j], _driven_rate(Z, P, y, j), y[i])


@register_jitable
def _driven_rate(Z, P, y, q):
    """phi_dot = h . xi [rad/s] of the inertial wheel whose wheel torque is input q (as the rate computes it)."""
    n_h, ns = Z[3], Z[6]
    z = 0.0 * y[0]
    sd, cd = z, z + 1.0
    if Z[5] == 1:
        sd, cd = np.sin(y[6]), np.cos(y[6])
    omega = z
    for j in range(n_h):
        if Z[8 + n_h + j] == q:
            base = 6 + ns + 8 * j
            X, Y, cp, sn, sc = P[base], P[base + 1], P[base + 2], P[base + 3], P[base + 4]
            col = Z[8 + j]
            if col >= 0:  # turned by the steering angle
                cb, sb, bd, bdd = _beta_at(Z, P, y, z, z, col, sd, cd)
                cp, sn = cp * cb - sn * sb, sn * cb + cp * sb
            h0, h1, h2 = cp * sc, sn * sc, (X * sn - Y * cp) * sc
            omega = h0 * y[3] + h1 * y[4] + h2 * y[5]
    return omega


# -- the same rate, specialized to one layout ----------------------------------------------------------


def specialized(Z: tuple):
    """A module whose ``rate`` is :func:`rate` (and ``aux_rate`` :func:`aux_rate`) written out for the layout ``Z``: every loop over the
    wheels and rows unrolled, every index a constant, the same operations in the same order (so the
    same numbers), and none of the generic version's branches on Z or tuple lookups by a variable
    index, which cost the compiled kernel most of its time. Generated once per layout
    (:func:`wmrdyn.engine.protocol.generated_module`).

    Its ``records(Z, P, y, u, du)``, the same solve, returns what a sample records instead of the
    rate (the model's ``records``, :mod:`wmrdyn.engine.protocol`): (tau_x, tau_y, M_z) = B w + tau
    [N, N, N m] in B, the kinetic energy T [J], the multiplier lambda [N] of every row of A
    (``constrained_wheels`` order), the steering torque I_yaw,i (r_dot + beta_ddot_i) [N m] of each
    steerable wheel and the rate phi_dot = h . xi [rad/s] of each wheel but the castors."""
    from ..engine.protocol import generated_module

    return generated_module("wmrdyn_steered", specialized_source(tuple(int(z) for z in Z)))


def specialized_source(Z: tuple) -> str:
    """The Python source of :func:`specialized`'s module for the layout ``Z``: its ``rate`` and its
    ``records`` (see :func:`specialized`)."""
    imports = "from wmrdyn.wheeled.steered_dynamics import _beta, _beta_at, _solve3\nfrom wmrdyn.wheeled.motors import motor_torque\nfrom wmrdyn.wheeled.servo import servo_rate"
    n_h, n_c, n_r = Z[3], Z[7], Z[4]
    imports += _actuator_imports(Z[8 + 2 * n_h + n_c + n_r], Z[9 + 2 * n_h + n_c + n_r])
    imports += "\nfrom wmrdyn.wheeled.steered_dynamics import _castor_rate" if Z[2] else ""
    imports += "\nfrom wmrdyn.wheeled.steered_dynamics import _actuator_rate" if _actuator_states(Z) else ""
    return generated_source("wmrdyn.wheeled.steered_dynamics.specialized", Z, imports, _solve_lines, aux=_aux_lines)


def _actuator_states(Z: tuple) -> int:
    """How many actuator states the layout ``Z`` has after its steering and castor states: a second-order
    servo's steering rates and the currents of motors of L > 0 (:func:`_actuator_rate`'s)."""
    n_in, k, n_h, n_r, n_c = Z[0], Z[1], Z[3], Z[4], Z[7]
    flags = 8 + 2 * n_h + n_c + n_r
    return (k if Z[flags + 1] == 2 else 0) + (n_in if Z[flags] == 2 else 0)


def _aux_lines(Z: tuple) -> list[str]:
    """The body of the specialized ``aux_rate(Z, P, y, u, du, c, s, i)``: for each state after the core,
    the branch of the generic :func:`aux_rate` that the layout takes, with its indices as constants (the
    same operations, so the same numbers), so that the kernel compiles no servo, castor or motor code
    that the layout does not have."""
    n_in, k, nc, n_h, n_r, ns, n_c = Z[0], Z[1], Z[2], Z[3], Z[4], Z[6], Z[7]
    servo = Z[9 + 2 * n_h + n_c + n_r]
    servos = _actuator_bases(Z)[1]
    L = []
    for q in range(k):  # the steering states
        i, a = 6 + q, n_in + 3 + q
        if servo == 1:
            value = f"servo_rate(P, {servos + SERVO_PARAMETERS * q}, u[{a}], du[{a}], y[{i}])[0]"
        elif servo == 2:
            value = f"y[{6 + k + nc + q}] + 0.0 * y[0]"
        else:
            value = f"u[{a}] + 0.0 * y[0]"
        L += [f"    if i == {i}:", f"        return {value}"]
    for j in range(nc):  # the castors
        i = 6 + k + j
        L += [f"    if i == {i}:", f"        return _castor_rate(P, y, {i}, {6 + ns + 8 * n_h + 4 * n_c + 4 * j})"]
    return L + ["    return _actuator_rate(Z, P, y, u, i)" if _actuator_states(Z) else "    return 0.0 * y[0]"]


def _actuator_imports(motors: int, servos: int) -> str:
    """The further imports of a specialized module with motors of L > 0 (``motors`` 2) or second-order
    servos (``servos`` 2); none otherwise, so that the other layouts' modules stay as they were."""
    return ("\nfrom wmrdyn.wheeled.motors import current_torque" if motors == 2 else "") + (
        "\nfrom wmrdyn.wheeled.servo import servo_acceleration" if servos == 2 else ""
    )


def generated_source(who: str, Z: tuple, imports: str, lines, *, aux=None) -> str:
    """A module of a layout's ``rate(Z, P, y, u, du, c, s)`` and ``records(Z, P, y, u, du)``, their
    bodies ``lines(Z, records=False)`` and ``lines(Z, records=True)`` (lists of source lines), and with
    ``aux`` its ``aux_rate(Z, P, y, u, du, c, s, i)``, of body ``aux(Z)``."""
    L = [
        f'"""Generated by {who} for the layout {Z}: do not edit."""',
        "import numpy as np",
        "from wmrdyn.engine.protocol import register_jitable",
        imports,
        "",
        "",
        "@register_jitable",
        "def rate(Z, P, y, u, du, c, s):",
    ]
    L += lines(Z, records=False)
    L += ["", "", "@register_jitable", "def records(Z, P, y, u, du):"]
    L += lines(Z, records=True)
    if aux is not None:
        L += ["", "", "@register_jitable", "def aux_rate(Z, P, y, u, du, c, s, i):"] + aux(Z)
    return "\n".join(L) + "\n"


@register_jitable
def state_observe(Z, P, y, c, s):
    """The pose of B in I and xi in B: the first six entries of a state (eta, xi, ...)."""
    return y[0], y[1], y[2], y[3], y[4], y[5]


@register_jitable
def nothing_saved(Z, P, y, c, s):
    """No saved values besides the state."""
    return ()


def _solve_lines(Z: tuple, *, records: bool) -> list[str]:
    """The body of the specialized ``rate`` (returns y_dot[:6]) or ``records`` (returns the recorded
    quantities), the same statements up to the solve."""
    n_in, k, nc, n_h, n_r, kind, ns, n_c = Z[:8]
    col = Z[8 : 8 + n_h]
    torque = Z[8 + n_h : 8 + 2 * n_h]
    row_col = Z[8 + 2 * n_h : 8 + 2 * n_h + n_c]
    kept = Z[8 + 2 * n_h + n_c : 8 + 2 * n_h + n_c + n_r]
    L = [
        "    vu, vv, vr = y[3], y[4], y[5]",
        "    z = 0.0 * y[0]",
        "    sd, cd = np.sin(y[6]), np.cos(y[6])" if kind == 1 else "    sd, cd = z, z + 1.0",
    ]
    servo = Z[9 + 2 * n_h + n_c + n_r]
    L += _steering_lines(Z, n_in, k, kind, ns, _actuator_bases(Z)[1] if servo else None, 6 + k + nc if servo == 2 else None)
    motors = _actuator_bases(Z)[0] if Z[8 + 2 * n_h + n_c + n_r] else None
    # with L > 0 the torque is the current state's, the currents after the castors and the servos' rates
    currents = 6 + k + nc + (k if servo == 2 else 0) if Z[8 + 2 * n_h + n_c + n_r] == 2 else None
    L += [
        "    m, d02, d12, d22 = P[0], P[1], P[2], P[3]",
        "    D00 = m + z", "    D11 = m + z", "    D01 = z", "    D02 = d02 + z", "    D12 = d12 + z", "    D22 = d22 + z",
        f"    f0 = u[{n_in}] + vr * (m * vv + d12 * vr)",
        f"    f1 = u[{n_in + 1}] - vr * (m * vu + d02 * vr)",
        f"    f2 = u[{n_in + 2}] - vr * (d12 * vu - d02 * vv)",
    ]  # fmt: skip
    if records:  # tau = B w + tau_ext, applied to the chassis
        L.append(f"    t0, t1, t2 = u[{n_in}] + z, u[{n_in + 1}] + z, u[{n_in + 2}] + z")
    for j in range(n_h):
        base = 6 + ns + 8 * j
        L.append(f"    X, Y, cp, sn = P[{base}], P[{base + 1}], P[{base + 2}], P[{base + 3}]")
        L.append(f"    sc, Iw, ct, st = P[{base + 4}], P[{base + 5}], P[{base + 6}], P[{base + 7}]")
        b = col[j]
        if b >= 0:
            L.append(f"    cp, sn = cp * cb{b} - sn * sb{b}, sn * cb{b} + cp * sb{b}")
            L.append(f"    ct, st = ct * cb{b} - st * sb{b}, st * cb{b} + ct * sb{b}")
        L += [
            "    h0, h1, h2 = cp * sc, sn * sc, (X * sn - Y * cp) * sc",
            "    D00 = D00 + Iw * h0 * h0", "    D01 = D01 + Iw * h0 * h1", "    D02 = D02 + Iw * h0 * h2",
            "    D11 = D11 + Iw * h1 * h1", "    D12 = D12 + Iw * h1 * h2", "    D22 = D22 + Iw * h2 * h2",
        ]  # fmt: skip
        if records:  # the wheel's rate phi_dot = h . xi
            L.append(f"    phi{j} = h0 * vu + h1 * vv + h2 * vr")
        if torque[j] >= 0:
            if motors is None:
                L.append(f"    w = u[{torque[j]}]")
            elif currents is not None:  # the motor's torque of its current at the wheel's rate h . xi
                L.append(
                    f"    w = current_torque(P, {motors + MOTOR_PARAMETERS * torque[j]}, y[{currents + torque[j]}], h0 * vu + h1 * vv + h2 * vr)"
                )
            else:  # the motor's torque at the wheel's rate h . xi (ideal rolling)
                L.append(
                    f"    w, i_, V_ = motor_torque(P, {motors + MOTOR_PARAMETERS * torque[j]}, u[{torque[j]}], h0 * vu + h1 * vv + h2 * vr)"
                )
            L += ["    f0 = f0 + h0 * w", "    f1 = f1 + h1 * w", "    f2 = f2 + h2 * w"]
            if records:
                L += ["    t0 = t0 + h0 * w", "    t1 = t1 + h1 * w", "    t2 = t2 + h2 * w"]
        if b >= 0:
            L += [f"    g = Iw * bd{b} * (-st * vu + ct * vv + (X * ct + Y * st) * vr) * sc",
                  "    f0 = f0 - h0 * g", "    f1 = f1 - h1 * g", "    f2 = f2 - h2 * g"]  # fmt: skip
    for i in range(ns):
        L.append(f"    f2 = f2 - P[{6 + i}] * bdd{i}")
    if records:  # T = 1/2 xi^T D_w xi + sum_i I_yaw,i (r beta_dot_i + 1/2 beta_dot_i^2)
        L.append("    T = 0.5 * (vu * (D00 * vu + D01 * vv + D02 * vr) + vv * (D01 * vu + D11 * vv + D12 * vr)"
                 " + vr * (D02 * vu + D12 * vv + D22 * vr))")  # fmt: skip
        for i in range(ns):
            L.append(f"    T = T + P[{6 + i}] * (vr * bd{i} + 0.5 * bd{i} * bd{i})")
        L.append("    Dm = D00")  # the scale of the solve below, which the multipliers take back
    L += [
        "    k_ = 1.0 / D00",
        "    D00, D01, D02, D11, D12, D22 = D00 * k_, D01 * k_, D02 * k_, D11 * k_, D12 * k_, D22 * k_",
        "    c00 = D11 * D22 - D12 * D12", "    c01 = D02 * D12 - D01 * D22", "    c02 = D01 * D12 - D02 * D11",
        "    c11 = D00 * D22 - D02 * D02", "    c12 = D01 * D02 - D00 * D12", "    c22 = D00 * D11 - D01 * D01",
        "    det = 1.0 / (D00 * c00 + D01 * c01 + D02 * c02)",
        "    a0, a1, a2 = _solve3(c00, c01, c02, c11, c12, c22, det, f0 * k_, f1 * k_, f2 * k_)",
    ]  # fmt: skip
    if not records:
        L += ["    x_dot = c * vu - s * vv", "    y_dot = s * vu + c * vv"]
    if n_r == 0:
        if records:
            return L + _record_tail(ns, n_c, n_r, n_h, "a2")
        return L + ["    return x_dot, y_dot, vr, a0, a1, a2"]
    for r in range(n_c):  # the rows of A: a_r and e_r = -(A_dot xi)_r
        base = 6 + ns + 8 * n_h + 4 * r
        L.append(f"    X, Y, ct, st = P[{base}], P[{base + 1}], P[{base + 2}], P[{base + 3}]")
        L.append(f"    e_{r} = 0.0 * y[0]")
        b = row_col[r]
        if b >= 0:
            L.append(f"    ct, st = ct * cb{b} - st * sb{b}, st * cb{b} + ct * sb{b}")
            L.append(f"    e_{r} = (ct * vu + st * vv + (X * st - Y * ct) * vr) * bd{b}")
        L.append(f"    a0_{r}, a1_{r}, a2_{r} = -st, ct, X * ct + Y * st")
    K0 = kept[0]
    L.append(f"    q00, q01, q02 = _solve3(c00, c01, c02, c11, c12, c22, det, a0_{K0}, a1_{K0}, a2_{K0})")
    if n_r == 2:
        K1 = kept[1]
        L.append(f"    q10, q11, q12 = _solve3(c00, c01, c02, c11, c12, c22, det, a0_{K1}, a1_{K1}, a2_{K1})")
    else:
        L.append("    q10, q11, q12 = z, z, z")
    L.append("    g00, g01, g11, h0, h1 = z, z, z, z, z")
    for r in range(n_c):
        L += [
            f"    b = e_{r} - (a0_{r} * a0 + a1_{r} * a1 + a2_{r} * a2)",
            f"    G0 = a0_{r} * q00 + a1_{r} * q01 + a2_{r} * q02",
            f"    G1 = a0_{r} * q10 + a1_{r} * q11 + a2_{r} * q12",
            "    g00 = g00 + G0 * G0", "    g01 = g01 + G0 * G1", "    g11 = g11 + G1 * G1",
            "    h0 = h0 + G0 * b", "    h1 = h1 + G1 * b",
        ]  # fmt: skip
    if n_r == 1:
        L += ["    mu0 = h0 / g00"]
        if not records:
            return L + ["    return x_dot, y_dot, vr, a0 + q00 * mu0, a1 + q01 * mu0, a2 + q02 * mu0"]
        return L + _multiplier_lines(n_c, kept) + _record_tail(ns, n_c, n_r, n_h, "a2 + q02 * mu0")
    L += [
        "    dG = g00 * g11 - g01 * g01",
        "    mu0 = (g11 * h0 - g01 * h1) / dG",
        "    mu1 = (g00 * h1 - g01 * h0) / dG",
    ]
    if not records:
        return L + ["    return (x_dot, y_dot, vr, a0 + q00 * mu0 + q10 * mu1, a1 + q01 * mu0 + q11 * mu1, a2 + q02 * mu0 + q12 * mu1)"]
    return L + _multiplier_lines(n_c, kept) + _record_tail(ns, n_c, n_r, n_h, "a2 + q02 * mu0 + q12 * mu1")


def _steering_lines(Z: tuple, n_in: int, k: int, kind: int, ns: int, servos, rates=None) -> list[str]:
    """The lines that give each steering column's (cos beta, sin beta, beta_dot, beta_ddot) as cb{b}, sb{b},
    bd{b}, bdd{b}: from the inputs (s_dot, s_ddot), or with servos (their parameters from P[servos]) from
    each state's servo, s_dot and s_ddot as sr{q}, sa{q}; second-order servos' s_dot are the states from
    y[rates] on (``rates`` None: first-order servos)."""
    if servos is None:
        return [f"    cb{b}, sb{b}, bd{b}, bdd{b} = _beta(Z, P, y, u, du, {b}, sd, cd)" for b in range(ns)]
    if rates is not None:
        L = [
            f"    sr{q}, sa{q} = y[{rates + q}], servo_acceleration(P, {servos + SECOND_ORDER_PARAMETERS * q}, u[{n_in + 3 + q}], "
            f"y[{6 + q}], y[{rates + q}])"
            for q in range(k)
        ]
    else:
        L = [
            f"    sr{q}, sa{q} = servo_rate(P, {servos + SERVO_PARAMETERS * q}, u[{n_in + 3 + q}], du[{n_in + 3 + q}], y[{6 + q}])"
            for q in range(k)
        ]
    for b in range(ns):
        q = 0 if kind == 1 else b
        L.append(f"    cb{b}, sb{b}, bd{b}, bdd{b} = _beta_at(Z, P, y, sr{q}, sa{q}, {b}, sd, cd)")
    return L


def _multiplier_lines(n_c: int, kept: tuple) -> list[str]:
    """lambda of every row of A from mu (the multipliers on the kept rows R, of the solve scaled by
    1 / D_00, so D_00 mu): A = C R with C = A R^T (R R^T)^-1, and A^T lambda = R^T D_00 mu with
    lambda in the range of A give lambda = C (C^T C)^-1 D_00 mu, the pseudo-inverse's least-norm
    multipliers."""
    n_r = len(kept)
    L = []
    for r in range(n_c):  # d_rk = a_r . a_K(k)
        for kk, K in enumerate(kept):
            L.append(f"    d{r}_{kk} = a0_{r} * a0_{K} + a1_{r} * a1_{K} + a2_{r} * a2_{K}")
    if n_r == 1:
        L.append(f"    iR = 1.0 / d{kept[0]}_0")
        L += [f"    C{r}_0 = d{r}_0 * iR" for r in range(n_c)]
        L.append("    S00 = " + " + ".join(f"C{r}_0 * C{r}_0" for r in range(n_c)))
        L.append("    nu0 = mu0 / S00 * Dm")
        L += [f"    lam{r} = C{r}_0 * nu0" for r in range(n_c)]
        return L
    K0, K1 = kept
    L += [
        f"    R00, R01, R11 = d{K0}_0, d{K0}_1, d{K1}_1",
        "    iR = 1.0 / (R00 * R11 - R01 * R01)",
    ]
    for r in range(n_c):  # c_r = d_r (R R^T)^-1
        L.append(f"    C{r}_0, C{r}_1 = (d{r}_0 * R11 - d{r}_1 * R01) * iR, (d{r}_1 * R00 - d{r}_0 * R01) * iR")
    L.append("    S00 = " + " + ".join(f"C{r}_0 * C{r}_0" for r in range(n_c)))
    L.append("    S01 = " + " + ".join(f"C{r}_0 * C{r}_1" for r in range(n_c)))
    L.append("    S11 = " + " + ".join(f"C{r}_1 * C{r}_1" for r in range(n_c)))
    L += [
        "    iS = 1.0 / (S00 * S11 - S01 * S01)",
        "    nu0, nu1 = (S11 * mu0 - S01 * mu1) * iS * Dm, (S00 * mu1 - S01 * mu0) * iS * Dm",
    ]
    L += [f"    lam{r} = C{r}_0 * nu0 + C{r}_1 * nu1" for r in range(n_c)]
    return L


def _record_tail(ns: int, n_c: int, n_r: int, n_h: int, r_dot: str) -> list[str]:
    """The return of ``records``: (tau_0..2, T, lambda_0..n_c-1, steering torque_0..ns-1, wheel rate of
    each inertial wheel), the steering torque I_yaw,i (r_dot + beta_ddot_i)."""
    L = [f"    rd = {r_dot}"]
    lam = [f"lam{r}" for r in range(n_c)] if n_r else []
    torques = [f"P[{6 + i}] * (rd + bdd{i})" for i in range(ns)]
    rates = [f"phi{j}" for j in range(n_h)]
    return L + ["    return (" + ", ".join(["t0", "t1", "t2", "T"] + lam + torques + rates) + ",)"]
