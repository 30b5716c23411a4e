"""A wheeled robot on a tyre law as a model of the engine: wheels that slip (``WheeledRobot(..., ground=law)``).

With a tyre law there are no rolling or no-slip constraints: each wheel's spin rate is a state, and the
ground pushes on each wheel at its contact with the force of the law (:mod:`wmrdyn.wheeled.tyres`):

    D xi_dot + n(xi) = tau + sum_j G_j^T F_j - (0, 0, sum_i I_yaw,i beta_ddot_i)
    I_j omega_dot_j = w_j - R_e,j F_x,j                    (w_j the wheel's motor torque, 0 if undriven)
    eta_dot = J(psi) xi,   s_dot = the steering rates

D and n(xi) are the composite body's (chassis plus wheel masses, :attr:`WheeledRobot.body`). Wheel j
sits at (x_j, y_j) in B; its traction direction rho_j has angle theta_j = alpha_j + beta_j (+ gamma_j,
the roller angle of a Swedish wheel, whose rollers leave the direction across rho free: no lateral
force); R_e,j = R_j cos gamma_j is its tread's radius along rho. F_j = (F_x, F_y) in the wheel's axes
turns into B as (c F_x - s F_y, s F_x + c F_y) with c, s of theta_j, and G_j^T F_j adds its moment
x_j F_by - y_j F_bx about B. The slip (kappa_j, alpha_j) comes from the contact velocity and the tread
speed R_e,j omega_j (:func:`~wmrdyn.wheeled.tyres.slip`, with the law's blend speed). Castor wheels
count as frictionless supports: they carry load and no horizontal force, and their swivel is not
modelled.

Normal loads: the static loads F0 (:func:`normal_loads`) plus the load transfer of a centroid at height
h = ``cg_height`` [m] above the ground. The inertial force -m a at the centroid (a its acceleration, in
B axes; m a the sum of the horizontal forces on the body) enters the moment balance:
sum F_z x = m g x_bc - h m a_x and sum F_z y = m g y_bc - h m a_y, so F_z,j = F0_j - h c_j . (m a) with
c_j the wheel's row of the same least-norm solution. Every law's force is F_z times a function of the
slip, phi_j, so m a = tau_xy + sum_j F_z,j b_j (b_j = phi_j turned into B) is linear in m a:

    [I + h sum_j b_j c_j^T] (m a) = tau_xy + sum_j F0_j b_j

a 2 x 2 solve at every evaluation of the rate: the transfer is exact, without a lag or an iteration.
A wheel whose load would go negative carries none (its lift-off and the robot's tipping are not
modelled further).

Kinetic energy T = 1/2 xi^T D xi + 1/2 sum_j I_j omega_j^2 + sum_i I_yaw,i (r beta_dot_i + 1/2 beta_dot_i^2),
and dT/dt = w . omega_d + xi . tau + sum_i tau_steer,i beta_dot_i - sum_j P_j, with P_j >= 0 the power
tyre j dissipates (:func:`~wmrdyn.wheeled.tyres.dissipated_power`).

State y = (x, y, psi, u, v, r, s_0 .. s_{k-1}, omega_0 .. omega_{n_s-1}) (pose of B in I, xi in B, the
steering states, the spin rates [rad/s]: one per ground wheel (every wheel but the castors, in wheel
order), or one per group of wheels geared together (``coupled=``: a skid-steer's side), whose spin obeys
(sum I_j) omega_dot = w - sum_j R_e,j F_x,j over its wheels), then with second-order steering servos the
steering rates s_dot_0 .. s_dot_{k-1}, then with motors of L > 0 the motors' currents i_0 .. i_{n_in-1}
[A]. Inputs u = (w_0 .. w_{n_in-1}, tau_x, tau_y, tau_z, sdot_0 .. sdot_{k-1}), as for ideal rolling.

Layout Z: Z[0] n_in, Z[1] k, Z[2] n_g, Z[3] 1 with load transfer (h > 0), Z[4] the spin states, Z[5]
linkage (0 independent, 1 Ackermann), Z[6] ns steerable wheels, Z[7] 1 with DC motors (``actuators=``), 2 with
motors of L > 0, then four per ground wheel j: Z[8 + 4 j] its steering column (or -1), Z[9 + 4 j] its
spin's wheel-torque index (or -1), Z[10 + 4 j] 1 for a Swedish wheel, Z[11 + 4 j] its spin state; last,
Z[8 + 4 n_g] 1 with steering servos (``servo=``), 2 with second-order ones.

Parameters P, one row per robot: P[0..3] m, D_02, D_12, D_22 of the composite body; P[4], P[5] the
Ackermann wheelbase and half track (0 otherwise); P[6 + i] I_yaw of steerable wheel i; then
:data:`WHEEL_PARAMETERS` per ground wheel from P[6 + ns + 19 j]: x, y, cos and sin of alpha + gamma,
R_e, I_j, the law's nine parameters, the static load F0 [N], h c_j (2), the law's kind. The kind is a
selector (:func:`~wmrdyn.engine.protocol.selector`) rather than part of Z: robots that differ only in
their tyre laws share one compiled kernel (a new law compiles nothing). With DC motors P ends with
:data:`~wmrdyn.wheeled.motors.MOTOR_PARAMETERS` entries per driven wheel, the input's first n_in entries
are the motors' commands (volts or duties), and each driven spin's torque is the motor's at that spin's
rate (:func:`~wmrdyn.wheeled.motors.motor_torque`); the rotors' N^2 J_r are in the spin inertias I_j.
With L > 0 the motors' n_in inductances follow their blocks, the torque is the current state's
(:func:`~wmrdyn.wheeled.motors.current_torque`) and the current's rate
:func:`~wmrdyn.wheeled.motors.current_rate` at its spin's rate. With steering servos P ends with
:data:`~wmrdyn.wheeled.servo.SERVO_PARAMETERS` entries per steering state
(:data:`~wmrdyn.wheeled.servo.SECOND_ORDER_PARAMETERS` for second-order servos), the steering inputs are
the commanded steering states, and s_dot, s_ddot are the servos' (:func:`~wmrdyn.wheeled.servo.servo_rate`;
for second-order servos s_dot the state and s_ddot :func:`~wmrdyn.wheeled.servo.servo_acceleration`).
"""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ..engine.protocol import Dynamics, KernelCost, register_jitable
from . import signals
from .steered_dynamics import _actuator_imports, _solve3, generated_source, nothing_saved, state_observe, _steering_lines
from .servo import INPUT as SERVO_INPUT, servo_order, servo_parameters, servo_stable_step, servo_steering_rates, servo_width
from .steering import AckermannSteering, IndependentSteering
from .motors import (MOTOR_PARAMETERS, inductances, initial_currents, motor_extras, motor_kind, motor_parameters, motor_records,
                     motor_stable_rates, rk4_stable_step)  # fmt: skip
from .tyres import COULOMB, N_TYRE_PARAMETERS, TyreLaw, contact_velocity

__all__ = ["layout", "parameters", "normal_loads", "stable_step", "specialized", "slip_dynamics", "WHEEL_PARAMETERS"]

WHEEL_PARAMETERS = 10 + N_TYRE_PARAMETERS
"""Entries of P per ground wheel."""

_KIND = 9 + N_TYRE_PARAMETERS
"""Where a ground wheel's law kind sits in its block of P."""

GRAVITY = 9.81
"""g [m/s^2], the default of ``WheeledRobot(..., gravity=)``."""


def _ground_wheels(robot) -> tuple[int, ...]:
    return tuple(i for i, w in enumerate(robot.wheels) if not w.is_castor)


def _linkage_kind(robot) -> int:
    kind = {IndependentSteering: 0, AckermannSteering: 1}.get(type(robot.linkage))
    if kind is None:
        raise NotImplementedError(f"a steering linkage of the user's ({type(robot.linkage).__name__}) on a tyre law")
    return kind


def spin_groups(robot) -> list[list[int]]:
    """The spin states of ``robot`` on its tyre law: for each, the ground wheels (indices among the
    ground wheels) that it turns: one wheel each, or the wheels geared together (``coupled=``)."""
    ground = _ground_wheels(robot)
    groups, seen = [], set()
    for j, i in enumerate(ground):
        if j in seen:
            continue
        partners = next((g for g in robot.coupled if i in g), (i,))
        members = [ground.index(q) for q in partners]
        seen.update(members)
        groups.append(members)
    return groups


def _law(robot, j: int) -> TyreLaw:
    """The tyre law of ground wheel j."""
    return robot.ground[j] if isinstance(robot.ground, tuple) else robot.ground


def layout(robot) -> tuple[int, ...]:
    """Z of ``robot`` on its tyre law (see the module)."""
    ground = _ground_wheels(robot)
    groups = spin_groups(robot)
    spin = {j: g for g, members in enumerate(groups) for j in members}
    Z = [
        robot.n_inputs,
        robot.steering_size,
        len(ground),
        int(robot.cg_height > 0),
        len(groups),
        _linkage_kind(robot),
        len(robot._steerable),
        motor_kind(robot.actuators),
    ]
    for j, i in enumerate(ground):
        col = robot._steerable.index(i) if i in robot._steerable else -1
        driven = [ground[q] for q in groups[spin[j]] if ground[q] in robot._driven]  # the group's motor
        torque = robot._driven.index(driven[0]) if driven else -1
        Z += [col, torque, int(robot.wheels[i].kind == "swedish"), spin[j]]
    Z.append(servo_order(robot.servo))
    return tuple(int(z) for z in Z)


def normal_loads(robot) -> np.ndarray:
    """The static normal loads F_z [N] of the ground wheels, shape (N or 1, n_g).

    The supports (the ground wheels at their centres and the castors at their pivots, their swivel not
    being modelled) carry m g with no moment about the centroid:
    sum F_z = m g, sum F_z x = m g x_bc, sum F_z y = m g y_bc (m, x_bc, y_bc of the composite body).
    Three supports not on a line give the loads exactly; more take the least-norm loads (equal vertical
    compliance); supports on a line carry the centroid only when it lies on that line. A centroid
    that the supports cannot carry, or that puts a negative load on a wheel (outside the support
    polygon), is refused with a ValueError.
    """
    body, g = robot.body, robot.gravity
    X, Y = robot._X, robot._Y  # every wheel is a support, castors included
    A = np.stack([np.ones_like(X), X, Y])
    m = np.atleast_1d(np.asarray(body.mass, dtype=float))
    xb, yb = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (body.x_bc, body.y_bc))
    m, xb, yb = np.broadcast_arrays(m, xb, yb)
    W = m * g
    b = np.stack([W, W * xb, W * yb], axis=-1)  # (N, 3)
    Ap = np.linalg.pinv(A)
    F = b @ Ap.T  # least-norm solutions, (N, n_supports)
    residual = np.abs(F @ A.T - b).max(axis=-1)
    if np.any(residual > 1e-9 * np.maximum(W, 1e-300) * (1.0 + np.abs(X).max() + np.abs(Y).max())):
        raise ValueError(
            "ground: the wheels cannot carry the centroid (they stand on a line that the centroid is off, "
            f"centroid {np.round(np.stack([xb, yb], -1)[np.argmax(residual)], 6).tolist()} m); {robot._support_advice}"
        )
    if np.any(F < -1e-12 * W[:, None]):
        r, j = np.unravel_index(np.argmin(F / W[:, None]), F.shape)
        raise ValueError(
            f"ground: the centroid lies outside the support polygon; {robot._wheel_label(j)} "
            f"would carry {F[r, j]:.6g} N (it would lift off)"
        )
    ground = _ground_wheels(robot)
    return np.maximum(F[:, list(ground)], 0.0)


def _transfer(robot) -> np.ndarray:
    """c_j, shape (n_g, 2): F_z,j = static_j - h c_j . (m a), the ground wheels' rows of the least-norm
    solution of the balance with the inertial force -m a at the centroid's height h (see the module)."""
    A = np.stack([np.ones(len(robot.wheels)), robot._X, robot._Y])
    Ap = np.linalg.pinv(A)  # (n_supports, 3): F_z = Ap @ (m g, m g x_bc - h m a_x, m g y_bc - h m a_y)
    return Ap[list(_ground_wheels(robot)), 1:3]


def stable_step(robot, P: np.ndarray) -> float:
    """The longest step [s] at which RK4 follows the fastest mode of ``robot`` on its tyres, estimated at
    the slowest slip (v_ref = v_min), the static loads doubled for the transfer: 2.78 / lambda with
    lambda the largest of each wheel's spin mode R_e^2 k F_z / (I v_min) and the chassis' sliding modes
    k sum F_z / (m v_min), k the law's force per unit load and unit slip at zero slip (C_k and C_a;
    B C D; mu v_min / v_eps). 0 where the estimate passes the float64 range (a law on the limits of its
    coefficients)."""
    return _stiffness(robot, P)[0]


# a law's coefficients that set its force per unit load and unit slip speed, k / v_min, with the value
# they typically take (a dry road's tyre, docs/slip.md) and which way a change makes the model less stiff
_STIFFENERS = {
    0: (("longitudinal_stiffness", 0, 10.0, "smaller"), ("cornering_stiffness", 1, 10.0, "smaller"), ("min_speed", 8, 0.1, "larger")),
    1: (("B", 0, 10.0, "smaller"), ("D", 2, 1.0, "smaller"), ("lateral B", 4, 10.0, "smaller"), ("lateral D", 6, 1.0, "smaller"), ("min_speed", 8, 0.1, "larger")),
    2: (("friction", 0, 1.0, "smaller"), ("slip_speed", 1, 0.01, "larger")),
}  # fmt: skip


def _stiffness(robot, P: np.ndarray):
    """(:func:`stable_step`, the tyre coefficient that makes the model stiff or None): the coefficient
    of the stiffest law (the largest k / v_min, on the robot of the batch with the shortest step) that
    lies farthest, and more than 10 times, from its typical value (:data:`_STIFFENERS`), as
    ``{"parameter": name, "value": v, "change": "smaller" | "larger"}``."""
    ground, ns = _ground_wheels(robot), len(robot._steerable)
    with np.errstate(all="ignore"):  # coefficients on their limits: inf, not a warning
        lam = np.zeros(P.shape[0])
        total = np.zeros(P.shape[0])
        k_max = np.zeros(P.shape[0])
        per_law = []
        for j in range(len(ground)):
            base = 6 + ns + WHEEL_PARAMETERS * j
            T = P[:, base + 6 : base + 6 + N_TYRE_PARAMETERS]
            v_min, Fz = T[:, -1], 2.0 * P[:, base + 6 + N_TYRE_PARAMETERS]
            kind = _law(robot, j).kind
            if kind == 0:
                k = np.maximum(T[:, 0], T[:, 1])
            elif kind == 1:
                k = np.maximum(T[:, 0] * T[:, 1] * T[:, 2], T[:, 4] * T[:, 5] * T[:, 6])
            else:
                k = T[:, 0] * v_min / T[:, 1]
            lam = np.maximum(lam, P[:, base + 4] ** 2 * k * Fz / (P[:, base + 5] * v_min))
            total, k_max = total + Fz, np.maximum(k_max, k / v_min)
            per_law.append(k / v_min)
        lam = np.maximum(lam, k_max * total / P[:, 0])
        worst = float(np.max(lam)) if lam.size else 0.0
        if np.isnan(worst) or worst == np.inf:  # past the float64 range: stiffer than any step follows
            step = 0.0
        else:
            step = 2.78 / worst if worst > 0 else float("inf")
        if not per_law or not worst > 0:
            return float(step), None
        r = int(np.nanargmax(np.where(np.isnan(lam), -np.inf, lam)))
        j = int(np.nanargmax([np.nan_to_num(stiff[r], nan=-np.inf) for stiff in per_law]))
        base = 6 + ns + WHEEL_PARAMETERS * j
        T = P[r, base + 6 : base + 6 + N_TYRE_PARAMETERS]
        best, culprit = 10.0, None
        for name, index, typical, change in _STIFFENERS[_law(robot, j).kind]:
            value = float(T[index])
            far = value / typical if change == "smaller" else typical / value
            if far > best:
                best, culprit = far, {"parameter": name, "value": value, "change": change}
    if culprit is not None and isinstance(robot.ground, tuple):
        culprit["parameter"] = f"ground[{j}] {culprit['parameter']}"
    return float(step), culprit


def parameters(robot) -> np.ndarray:
    """P, shape (N or 1, p) float64 (see the module)."""
    body = robot.body
    m, xb, yb = (np.atleast_1d(np.asarray(a, dtype=float)) for a in (body.mass, body.x_bc, body.y_bc))
    IB = np.atleast_1d(np.asarray(body.inertia_about_body, dtype=float))
    m, xb, yb, IB = np.broadcast_arrays(m, xb, yb, IB)
    Fz = normal_loads(robot)
    ground = _ground_wheels(robot)
    transfer = _transfer(robot)
    laws = [_law(robot, j).parameters().reshape(-1, N_TYRE_PARAMETERS) for j in range(len(ground))]  # (1 or N, 9) each
    N = max([m.size, Fz.shape[0]] + [law.shape[0] for law in laws])
    ns = len(robot._steerable)
    motors, servos = robot.actuators, robot.servo
    width = 6 + ns + WHEEL_PARAMETERS * len(ground)
    n_motor = 0 if motors is None else (MOTOR_PARAMETERS + (motor_kind(motors) == 2)) * len(motors)  # (and the inductances)
    P = np.zeros((N, width + n_motor + (0 if servos is None else servo_width(servos) * len(servos))))
    P[:, 0], P[:, 1], P[:, 2], P[:, 3] = m, -m * yb, m * xb, IB
    link = robot.linkage
    if isinstance(link, AckermannSteering):
        P[:, 4], P[:, 5] = link.wheelbase, link.half_track
    P[:, 6 : 6 + ns] = robot._yaw
    for j, i in enumerate(ground):
        base = 6 + ns + WHEEL_PARAMETERS * j
        g = robot._alpha[i] + robot._rate_offset[i]
        # the spin inertia with the rotor's N^2 J_r where a motor drives the wheel (robot._spin)
        P[:, base : base + 6] = [robot._X[i], robot._Y[i], np.cos(g), np.sin(g), robot._rate_scale[i], robot._spin[j]]
        P[:, base + 6 : base + 6 + N_TYRE_PARAMETERS] = laws[j]
        P[:, base + 6 + N_TYRE_PARAMETERS] = Fz[:, j]
        P[:, base + 7 + N_TYRE_PARAMETERS : base + 9 + N_TYRE_PARAMETERS] = robot.cg_height * transfer[j]
        P[:, base + _KIND] = _law(robot, j).kind
    if motors is not None:
        P[:, width : width + MOTOR_PARAMETERS * len(motors)] = motor_parameters(motors, N)
        if motor_kind(motors) == 2:
            P[:, width + MOTOR_PARAMETERS * len(motors) : width + n_motor] = inductances(motors, N)
    if servos is not None:
        P[:, width + n_motor :] = servo_parameters(servos, N)
    return np.ascontiguousarray(P)


# -- the arithmetic (NumPy and Numba) ---------------------------------------------------------------


@register_jitable
def body_solve(P, f0, f1, f2):
    """xi_dot = D^-1 f, D of the composite body (m, D_02, D_12, D_22 in P[0..3]), by cofactors of D / m."""
    k_ = 1.0 / P[0]
    D02, D12, D22 = P[1] * k_, P[2] * k_, P[3] * k_
    # D / m = [[1, 0, D02], [0, 1, D12], [D02, D12, D22]]
    c00 = D22 - D12 * D12
    c01 = D02 * D12
    c02 = -D02
    c11 = D22 - D02 * D02
    c12 = -D12
    c22 = 1.0 + 0.0 * D22
    det = 1.0 / (c00 + D02 * c02)
    return _solve3(c00, c01, c02, c11, c12, c22, det, f0 * k_, f1 * k_, f2 * k_)


# -- written out per layout -------------------------------------------------------------------------


def specialized(Z: tuple):
    """The module of ``rate(Z, P, y, u, du, c, s)`` (all of y_dot) and ``records(Z, P, v, u, du)`` for the
    layout Z, every loop over the wheels written out (generated once per layout,
    :func:`wmrdyn.engine.protocol.generated_module`).

    ``records`` returns (tau_x, tau_y, M_z) [N, N, N m] (tau plus the tyres' forces on the body, in
    B), T [J], then per ground wheel (kappa, alpha [rad], F_x, F_y, F_z [N], P [W] dissipated), then
    the steering torque I_yaw,i (r_dot + beta_ddot_i) [N m] of each steerable wheel, then the power put
    in, w . omega + tau . xi + sum_i tau_steer,i beta_dot_i [W].
    """
    from ..engine.protocol import generated_module

    return generated_module("wmrdyn_slip", specialized_source(tuple(int(z) for z in Z)))


def specialized_source(Z: tuple) -> str:
    """The Python source of :func:`specialized`'s module."""
    imports = (
        "from wmrdyn.engine.protocol import selector\n"
        "from wmrdyn.wheeled.tyres import contact_velocity, slip_tangent, tyre_forces, coulomb_forces\n"
        "from wmrdyn.wheeled.slip_dynamics import body_solve\nfrom wmrdyn.wheeled.steered_dynamics import _beta, _beta_at\n"
        "from wmrdyn.wheeled.motors import motor_torque\nfrom wmrdyn.wheeled.servo import servo_rate"
    ) + _actuator_imports(Z[7], Z[8 + 4 * Z[2]])
    if Z[7] == 2:
        imports += "\nfrom wmrdyn.wheeled.motors import current_rate"
    return generated_source("wmrdyn.wheeled.slip_dynamics.specialized", Z, imports, _lines)


def _contact_lines(Z: tuple, j: int, records: bool) -> list[str]:
    """Ground wheel j's contact, written out for the layout Z: ``ct{j}, st{j}`` (c, s of its traction
    direction in B, turned by its steering angle beta where it steers), ``vx{j}, vy{j}`` [m/s] (the
    contact's velocity in those axes), ``tr{j}`` [m/s] (the tread speed), ``ka{j}`` (kappa), ``vf{j}``
    [m/s] (v_ref), ``ta{j}`` (tan alpha = v_y / v_ref; 0 on a Swedish wheel, whose rollers leave the
    lateral direction free) and ``px{j}, py{j}`` (F_x / F_z, F_y / F_z in its axes: every law's force is
    proportional to the normal load); with ``records`` also ``al{j}``, alpha [rad], which the samples
    record. The rate takes the arctangent for alpha only where the law uses alpha: on ``Coulomb`` it
    calls :func:`~wmrdyn.wheeled.tyres.coulomb_forces` on tan alpha, with the same numbers.
    Its indices are constants and its branches on Z are taken here, so that a layout without steering
    compiles no steering linkage and none of Z's lookups."""
    k, ns = Z[1], Z[6]
    b, col = 6 + ns + WHEEL_PARAMETERS * j, Z[8 + 4 * j]
    L = [f"    X{j}, Y{j}, ct{j}, st{j} = P[{b}], P[{b + 1}], P[{b + 2}], P[{b + 3}]"]
    if col >= 0:  # theta = alpha + beta: turn the direction by beta
        L += [f"    cb{j}, sb{j}, bd{j}, bdd{j} = _beta(Z, P, y, u, du, {col}, sd, cd)",
              f"    ct{j}, st{j} = ct{j} * cb{j} - st{j} * sb{j}, st{j} * cb{j} + ct{j} * sb{j}"]  # fmt: skip
    L += [f"    vx{j}, vy{j} = contact_velocity(X{j}, Y{j}, ct{j}, st{j}, y[3], y[4], y[5])",
          f"    tr{j} = P[{b + 4}] * y[{6 + k + Z[11 + 4 * j]}]"]  # fmt: skip
    L += [f"    ka{j}, ta{j}, vf{j} = slip_tangent(vx{j}, vy{j}, tr{j}, P[{b + 6 + N_TYRE_PARAMETERS - 1}])",
          f"    kd{j} = selector(P[{b + _KIND}])"]  # fmt: skip
    if Z[10 + 4 * j] == 1:  # a Swedish wheel: the rollers leave the lateral direction free (atan(0 t) = 0 atan(t), its sign too)
        L.append(f"    ta{j} = 0.0 * ta{j}")
    if records:  # alpha, which the samples record
        return L + [f"    al{j} = np.arctan(ta{j})",
                    f"    px{j}, py{j} = tyre_forces(kd{j}, P, {b + 6}, ka{j}, al{j}, 1.0 + 0.0 * vx{j}, vf{j}, ta{j})"]  # fmt: skip
    L += [f"    if kd{j} == {COULOMB}:",
          f"        px{j}, py{j} = coulomb_forces(P, {b + 6}, ka{j}, ta{j}, 1.0 + 0.0 * vx{j}, vf{j})",
          "    else:",
          f"        px{j}, py{j} = tyre_forces(kd{j}, P, {b + 6}, ka{j}, np.arctan(ta{j}), 1.0 + 0.0 * vx{j}, vf{j}, ta{j})"]  # fmt: skip
    return L


def _lines(Z: tuple, *, records: bool) -> list[str]:
    n_in, k, n_g, kind, ns = Z[0], Z[1], Z[2], Z[5], Z[6]
    L = [
        "    vu, vv, vr = y[3], y[4], y[5]",
        "    z = 0.0 * y[0]",
        "    sd, cd = np.sin(y[6]), np.cos(y[6])" if kind == 1 else "    sd, cd = z, z + 1.0",
        "    m, d02, d12 = P[0], P[1], P[2]",
        # f = tau - n(xi), n(xi) = r (-(m v + D12 r), m u + D02 r, D12 u - D02 v)
        f"    t0, t1, t2 = u[{n_in}] + z, u[{n_in + 1}] + z, u[{n_in + 2}] + z",
    ]
    F0 = 6 + N_TYRE_PARAMETERS  # a wheel's static load, then h c_j, in its block
    for j in range(n_g):
        L += [
            *_contact_lines(Z, j, records),  # ct, st, vx, vy, tr, ka, ta, px, py of wheel j (al too in the records)
            f"    bx{j}, by{j} = ct{j} * px{j} - st{j} * py{j}, st{j} * px{j} + ct{j} * py{j}",  # per unit load, in B
        ]
    if Z[3] == 1:  # load transfer: [I + h sum_j b_j c_j^T] (m a) = tau_xy + sum_j F0_j b_j, then F_z,j = F0_j - h c_j . (m a)
        blocks = [6 + ns + WHEEL_PARAMETERS * j for j in range(n_g)]
        L += [
            "    m00 = 1.0 + " + " + ".join(f"bx{j} * P[{b + F0 + 1}]" for j, b in enumerate(blocks)),
            "    m01 = " + " + ".join(f"bx{j} * P[{b + F0 + 2}]" for j, b in enumerate(blocks)),
            "    m10 = " + " + ".join(f"by{j} * P[{b + F0 + 1}]" for j, b in enumerate(blocks)),
            "    m11 = 1.0 + " + " + ".join(f"by{j} * P[{b + F0 + 2}]" for j, b in enumerate(blocks)),
            "    r0 = t0 + " + " + ".join(f"P[{b + F0}] * bx{j}" for j, b in enumerate(blocks)),
            "    r1 = t1 + " + " + ".join(f"P[{b + F0}] * by{j}" for j, b in enumerate(blocks)),
            "    iM = 1.0 / (m00 * m11 - m01 * m10)",
            "    q0, q1 = (m11 * r0 - m01 * r1) * iM, (m00 * r1 - m10 * r0) * iM",
        ]
        L += [f"    Fz{j} = np.maximum(P[{b + F0}] - (P[{b + F0 + 1}] * q0 + P[{b + F0 + 2}] * q1), 0.0)" for j, b in enumerate(blocks)]
    else:
        L += [f"    Fz{j} = P[{6 + ns + WHEEL_PARAMETERS * j + F0}] + z" for j in range(n_g)]
    for j in range(n_g):
        base = 6 + ns + WHEEL_PARAMETERS * j
        L += [
            f"    Fx{j}, Fy = Fz{j} * px{j}, Fz{j} * py{j}",
            f"    bx, by = Fz{j} * bx{j}, Fz{j} * by{j}",
            f"    t0, t1, t2 = t0 + bx, t1 + by, t2 + (P[{base}] * by - P[{base + 1}] * bx)",
        ]
        if records:
            L += [f"    w{j} = (ka{j}, al{j}, Fx{j}, Fy, Fz{j}, -(Fx{j} * (vx{j} - tr{j}) + Fy * vy{j}))"]
    L += [
        "    f0 = t0 + vr * (m * vv + d12 * vr)",
        "    f1 = t1 - vr * (m * vu + d02 * vr)",
        "    f2 = t2 - vr * (d12 * vu - d02 * vv)",
    ]
    motors = 6 + ns + WHEEL_PARAMETERS * n_g
    servos = motors + (MOTOR_PARAMETERS + (Z[7] == 2)) * n_in * min(Z[7], 1) if Z[8 + 4 * n_g] else None
    # the states after the spins: a second-order servo's steering rates, then the currents (L > 0)
    k2 = k if Z[8 + 4 * n_g] == 2 else 0
    rates, currents = 6 + k + Z[4], 6 + k + Z[4] + k2
    L += _steering_lines(Z, n_in, k, kind, ns, servos, rates if k2 else None)
    for i in range(ns):  # the steering reaction: -sum_i I_yaw,i beta_ddot_i about z
        L.append(f"    f2 = f2 - P[{6 + i}] * bdd{i}")
    L.append("    a0, a1, a2 = body_solve(P, f0, f1, f2)")
    torques = {}  # the wheel torque of each driven spin state: the input, or its motor's at the spin's rate
    for g, members in enumerate(_members(Z)):
        torque = Z[9 + 4 * members[0]]
        if torque < 0:
            continue
        if Z[7] == 1:
            L.append(f"    wm{g}, im{g}, vm{g} = motor_torque(P, {motors + MOTOR_PARAMETERS * torque}, u[{torque}], y[{6 + k + g}])")
            torques[g] = f"wm{g}"
        elif Z[7] == 2:  # the torque of the motor's current state
            L.append(f"    wm{g} = current_torque(P, {motors + MOTOR_PARAMETERS * torque}, y[{currents + torque}], y[{6 + k + g}])")
            torques[g] = f"wm{g}"
        else:
            torques[g] = f"u[{torque}]"
    if not records:
        spins = []
        for g, members in enumerate(_members(Z)):  # I_g omega_dot_g = w_g - sum_j R_e,j F_x,j over the wheels it turns
            w = torques.get(g, "0.0")
            blocks = [6 + ns + WHEEL_PARAMETERS * j for j in members]
            drag = " + ".join(f"P[{b + 4}] * Fx{j}" for j, b in zip(members, blocks))
            inertia = " + ".join(f"P[{b + 5}]" for b in blocks)
            spins.append(f"({w} - ({drag})) / ({inertia})")
        steer = [f"u[{n_in + 3 + q}] + z" if servos is None else f"sr{q}" for q in range(k)]
        out = ["c * vu - s * vv", "s * vu + c * vv", "vr", "a0", "a1", "a2"] + steer + spins
        out += [f"sa{q}" for q in range(k2)]  # a second-order servo's s_ddot
        if Z[7] == 2:  # each motor's di/dt at its spin's rate
            spin_of = {Z[9 + 4 * members[0]]: g for g, members in enumerate(_members(Z)) if Z[9 + 4 * members[0]] >= 0}
            out += [f"current_rate(P, {motors + MOTOR_PARAMETERS * j}, P[{motors + MOTOR_PARAMETERS * n_in + j}], u[{j}], "
                    f"y[{6 + k + spin_of[j]}], y[{currents + j}])" for j in range(n_in)]  # fmt: skip
        return L + ["    return (" + ", ".join(out) + ",)"]
    # T = 1/2 xi^T D xi + 1/2 sum I_j omega_j^2 + sum_i I_yaw,i (r beta_dot_i + 1/2 beta_dot_i^2)
    L.append("    T = 0.5 * (m * (vu * vu + vv * vv) + 2.0 * vr * (d02 * vu + d12 * vv) + P[3] * vr * vr)")
    for j in range(n_g):
        base, g = 6 + ns + WHEEL_PARAMETERS * j, 6 + k + Z[11 + 4 * j]
        L.append(f"    T = T + 0.5 * P[{base + 5}] * y[{g}] * y[{g}]")
    for i in range(ns):
        L.append(f"    T = T + P[{6 + i}] * (vr * bd{i} + 0.5 * bd{i} * bd{i})")
    # the power put in: w . omega + tau . xi + sum_i tau_steer,i beta_dot_i
    L.append(f"    Pin = u[{n_in}] * vu + u[{n_in + 1}] * vv + u[{n_in + 2}] * vr")
    for g, w in torques.items():
        L.append(f"    Pin = Pin + {w} * y[{6 + k + g}]")
    for i in range(ns):
        L.append(f"    ts{i} = P[{6 + i}] * (a2 + bdd{i})")
        L.append(f"    Pin = Pin + ts{i} * bd{i}")
    out = ["t0", "t1", "t2", "T"] + [f"w{j}[{q}]" for j in range(n_g) for q in range(6)]
    out += [f"ts{i}" for i in range(ns)] + ["Pin"]
    return L + ["    return (" + ", ".join(out) + ",)"]


def _members(Z: tuple) -> list[list[int]]:
    """The ground wheels of each spin state, from the layout."""
    groups = [[] for _ in range(Z[4])]
    for j in range(Z[2]):
        groups[Z[11 + 4 * j]].append(j)
    return groups


def check_ground(robot, ground) -> TyreLaw | None:
    """``ground`` as the robot's tyre law (None: ideal rolling), or a ValueError / TypeError naming it."""
    if ground is None:
        return None
    n_g = len(_ground_wheels(robot))
    if isinstance(ground, (list, tuple)):
        if len(ground) != n_g:
            raise ValueError(f"ground: expected one tyre law per wheel but the castors ({n_g}), got {len(ground)}")
        for j, law in enumerate(ground):
            if not isinstance(law, TyreLaw):
                raise TypeError(f"ground[{j}]: expected a tyre law (LinearTyre, MagicFormula, Coulomb), got {check._show(law)}")
        laws = ground = tuple(ground)
    elif isinstance(ground, TyreLaw):
        laws = (ground,)
    else:
        raise TypeError(
            f"ground: expected None (ideal rolling), a tyre law (LinearTyre, MagicFormula, Coulomb) or one per wheel, got {check._show(ground)}"
        )
    for i, w in enumerate(robot.wheels):
        if not w.is_castor and not w.spin_inertia > 0:
            raise ValueError(
                f"ground: on a tyre law each wheel's spin is a state and needs a spin inertia > 0; "
                f"{robot._wheel_label(i)} has spin_inertia = {w.spin_inertia}"
            )
    for law in laws:
        shape = law.batch_shape
        if shape and shape != tuple(robot.body.batch_shape):
            raise ValueError(f"ground: a batch of tyre laws must match the chassis' batch shape {robot.body.batch_shape}, got {shape}")
    return ground


# -- the model ----------------------------------------------------------------------------------------


def slip_dynamics(robot, *, batch: bool, refuse) -> Dynamics:
    """The :class:`~wmrdyn.engine.protocol.Dynamics` of ``robot`` on its tyre law (see the module).

    Initial values: ``pose``, ``velocity`` (any xi: nothing constrains it), ``steering`` and
    ``wheel_rates`` [rad/s] of the ground wheels (default: free rolling at the initial velocity, each
    tread speed equal to its contact's speed along its traction direction).
    """
    Z, params = layout(robot), parameters(robot)
    step, culprit = _stiffness(robot, params)
    module = specialized(Z)
    k, n_in = robot.steering_size, robot.n_inputs
    ground = _ground_wheels(robot)
    n_g, ns = len(ground), len(robot._steerable)
    groups = spin_groups(robot)
    n_s = len(groups)
    of_wheel = [next(g for g, members in enumerate(groups) if j in members) for j in range(n_g)]
    motors, servos = robot.actuators, robot.servo
    # states after the spins: a second-order servo's steering rates, then the currents of motors of L > 0
    k2 = k if servo_order(servos) == 2 else 0
    n_cur = n_in if motor_kind(motors) == 2 else 0
    at_rates, at_currents = 6 + k + n_s, 6 + k + n_s + k2

    def start(values):
        eta, xi = values["pose"], values["velocity"]
        s0 = values.get("steering", np.zeros(k))
        Nr = max(x.shape[0] if x.ndim == 2 else 1 for x in (eta, xi, s0) + ((values["wheel_rates"],) if "wheel_rates" in values else ()))
        eta, xi, s0 = (np.broadcast_to(x, (Nr, x.shape[-1])) for x in (eta, xi, s0))
        if "wheel_rates" in values:
            omega = np.broadcast_to(values["wheel_rates"], (Nr, n_s))
        else:  # free rolling: R_e omega = the contact's speed along rho (of a group's first wheel)
            beta = robot.steering_angles(s0) if k else np.zeros((Nr, 0))
            omega = np.empty((Nr, n_s))
            for g, members in enumerate(groups):
                j = members[0]
                i = ground[j]
                theta = robot._alpha[i] + robot._rate_offset[i] + (beta[:, robot._steerable.index(i)] if i in robot._steerable else 0.0)
                c, s = np.cos(theta), np.sin(theta)
                vx, _ = contact_velocity(robot._X[i], robot._Y[i], c, s, xi[:, 0], xi[:, 1], xi[:, 2])
                omega[:, g] = vx / robot._rate_scale[i]
        parts = [eta, xi, s0, omega, np.zeros((Nr, k2))]
        if n_cur:  # the motors' initial currents
            i0 = initial_currents(motors, values, params.shape[0])
            Nr = max(Nr, i0.shape[0] if i0.ndim == 2 else 1)
            parts = [np.broadcast_to(x, (Nr, x.shape[-1])) for x in parts] + [np.broadcast_to(i0, (Nr, n_cur))]
        return np.concatenate(parts, axis=-1)

    command = "wheel_torques" if motors is None else motors[0].input_name
    steer = "steering_rates" if servos is None else SERVO_INPUT
    # the spin state of each driven wheel (its motor turns it)
    driven_spin = [of_wheel[ground.index(i)] for i in robot._driven]

    def finish(t, samples, inputs, slopes, records):
        N_, K = samples.shape[:2]
        extra = {}
        if motors is None:
            w = np.broadcast_to(inputs["wheel_torques"], (N_, K, n_in))
        else:
            rec = motor_records(
                motors,
                params[:, 6 + ns + WHEEL_PARAMETERS * n_g : 6 + ns + WHEEL_PARAMETERS * n_g + MOTOR_PARAMETERS * n_in],
                inputs[command],
                samples[:, :, [6 + k + g for g in driven_spin]],
                samples[:, :, at_currents : at_currents + n_cur] if n_cur else None,
            )
            w = rec["motor_torques"]
            extra[command] = np.broadcast_to(inputs[command], (N_, K, n_in))
            extra.update(rec)
        per_wheel = records[:, :, 4 : 4 + 6 * n_g].reshape(N_, K, n_g, 6)
        extra.update(
            {
                "wheel_torques": w,
                "wheel_rates": samples[:, :, [6 + k + g for g in of_wheel]],
                "slip_ratios": per_wheel[..., 0],
                "slip_angles": per_wheel[..., 1],
                "longitudinal_forces": per_wheel[..., 2],
                "lateral_forces": per_wheel[..., 3],
                "normal_loads": per_wheel[..., 4],
                "tyre_dissipation": per_wheel[..., 5],
                "input_power": records[:, :, -1],
            }
        )
        if k:
            extra["steering"] = np.ascontiguousarray(samples[:, :, 6 : 6 + k])
            if servos is None:
                extra["steering_rates"] = np.broadcast_to(inputs["steering_rates"], (N_, K, k))
            elif k2:  # the second-order servos' rates: states
                extra["steering_rates"] = np.ascontiguousarray(samples[:, :, at_rates : at_rates + k])
                extra[SERVO_INPUT] = np.broadcast_to(inputs[SERVO_INPUT], (N_, K, k))
            else:  # the servos' rates at the samples
                at = params.shape[1] - servo_width(servos) * k
                extra["steering_rates"] = servo_steering_rates(params[:, at:], inputs[SERVO_INPUT], samples[:, :, 6 : 6 + k])
                extra[SERVO_INPUT] = np.broadcast_to(inputs[SERVO_INPUT], (N_, K, k))
            extra["steering_angles"] = robot.steering_angles(extra["steering"])
            extra["steering_torques"] = records[:, :, 4 + 6 * n_g : 4 + 6 * n_g + ns]
        return {"tau": records[:, :, 0:3], "kinetic_energy": records[:, :, 3], "extra": extra}

    wheel_fields = (
        "wheel_rates",
        "slip_ratios",
        "slip_angles",
        "longitudinal_forces",
        "lateral_forces",
        "normal_loads",
        "tyre_dissipation",
    )
    extras = (("wheel_torques", n_in),) + tuple((name, n_g) for name in wheel_fields) + (("input_power", 1),)
    if motors is not None:
        extras = ((command, n_in),) + tuple((name, n_in) for name in motor_extras(motors)) + extras
        # the motors damp the spins: their fastest mode, c_j / I_g, shortens the stable step
        inertia = np.stack([sum(params[:, 6 + ns + WHEEL_PARAMETERS * j + 5] for j in groups[g]) for g in driven_spin], axis=-1)
        if n_cur:  # with L > 0 each spin and its motor's current: a mode of two states
            step = min(step, _inductive_spin_step(motors, inertia))
        else:
            rates = motor_stable_rates(motors, params.shape[0])
            worst = float(np.max(rates / inertia))
            step = min(step, 2.78 / worst) if worst > 0 else step
    if k:
        extras += (("steering", k), ("steering_rates", k), ("steering_angles", ns), ("steering_torques", ns))
    if servos is not None:
        extras += ((SERVO_INPUT, k),)
        step = min(step, servo_stable_step(servos, params.shape[0]))
    inputs = ((command, n_in), ("tau", 3)) + (((steer, k),) if k else ())
    labels = signals.labels(robot, inputs + extras, command=command, wheels=ground)
    names = (("x", "y", "psi", "u", "v", "r") + signals.state_names("s", labels.get("steering"), k)
             + signals.state_names("omega", signals.spin_labels(robot, groups, ground), n_s)
             + signals.state_names("s_dot", labels.get("steering"), k2) + signals.state_names("i", labels.get("motor_currents"), n_cur))  # fmt: skip
    return Dynamics(
        name="a wheeled robot on a tyre law",
        state_kinds=("position", "position", "heading") + ("velocity",) * 3 + ("steering",) * k + ("spin",) * n_s
        + ("own",) * (k2 + n_cur),
        chassis=robot.chassis,
        # what its wheels would admit rolling without slipping (its state is xi and the spins, not z)
        mobility=robot.mobility_matrix() if not k and not robot.n_castors else None,
        state=names,
        heading=2,
        layout=Z,
        params=params,
        inputs=inputs,
        initial=((("steering", k),) if k else ()) + (("wheel_rates", n_s),) + ((("motor_currents", n_cur),) if n_cur else ()),
        start=start,
        rate=module.rate,
        saved=nothing_saved,
        observe=state_observe,
        finish=finish,
        n_saved=0,
        saves_state=True,
        values_per_sample=11 + n_in + 7 * n_g + 2 * k + 2 * ns + (0 if motors is None else 7 * n_in) + (0 if servos is None else k) + 2 * n_cur,
        extras=extras,
        labels=labels,
        units=signals.units(inputs + extras),
        records=module.records,
        n_records=5 + 6 * n_g + ns,
        certified=("pose", "velocity", "wheel_rates") + (("steering",) if k else ()),
        options={"cost": KernelCost(compile_seconds=20.0, numpy_step_seconds=1.5e-3, numpy_robot_step_seconds=2e-5, numpy_one_step_seconds=4e-4),
                 "refuse": refuse, "stable_step": step, "stiffness": culprit,
                 # P as an array row, not a tuple: contact, tyre_forces and body_solve are typed once per
                 # layout's tuple lengths, not once per length of P, and the kernels compile 14-37 % faster
                 # with the same bits and speed (docs/architecture.md; a tyre law's lanes do not vectorize)
                 "array_params": True,
                 "selectors": tuple(6 + ns + WHEEL_PARAMETERS * j + _KIND for j in range(n_g)),
                 # ROS2's Jacobian block: every state but the pose. The fast modes live in xi and the spins
                 # (the tyres' forces on the contact velocities) and the motors' currents (L / R); the
                 # steering states and a second-order servo's rates are slow themselves, but the forces
                 # turn with them, and without their columns a car steered at 0.3 rad/s on stiff tyres
                 # was 1.9 mm off after 4 s at dt = 1e-3 s, with them 8.8e-7 m (docs/slip.md)
                 "stiff": tuple(range(3, len(names)))},
    )  # fmt: skip


def _inductive_spin_step(motors, inertia: np.ndarray) -> float:
    """The longest RK4 step [s] on each driven spin and its motor's current (L > 0), the linear modes of
    I omega_dot = eta N k_t i - c omega, L di/dt = -R i - k_e N omega (c the friction's damping at the wheel,
    :attr:`~wmrdyn.wheeled.motors.DCMotor.friction_damping`; the tyre's own modes are bounded apart), for
    the robot of the batch with the shortest step; ``inertia`` (N, n_in) the spins' inertias I."""
    N = inertia.shape[0]
    modes = []
    for j, m in enumerate(motors):
        c, gain, emf, rate = (np.broadcast_to(np.asarray(v, dtype=float).reshape(-1), (N,)) for v in (
            m.friction_damping, m.efficiency * m.gear_ratio * m.torque_constant, m.back_emf_constant * m.gear_ratio / m.inductance,
            m.resistance / m.inductance))  # fmt: skip
        A = np.zeros((N, 2, 2))
        A[:, 0, 0], A[:, 0, 1] = -c / inertia[:, j], gain / inertia[:, j]
        A[:, 1, 0], A[:, 1, 1] = -emf, -rate
        with np.errstate(all="ignore"):
            modes.append(np.linalg.eigvals(A))
    return rk4_stable_step(np.concatenate(modes))
