"""A wheeled robot of fixed geometry as a model of the engine, in mobility coordinates.

The robots share one wheel layout without steering (differential drive, mecanum, omni, any layout of
fixed standard and Swedish wheels); their chassis may differ. The reduction (lecture notation; see
:mod:`wmrdyn.wheeled.robot` for the constrained dynamics): with fixed geometry the constraint matrix
A, the wheel-rate matrix H and the input matrix B = H_d^T are constant, and so is the mobility matrix
S (3 x k, orthonormal columns spanning the null space of A, S^T A^T = 0, k = degree of mobility).
Every admissible velocity is

    xi = S z                      (z: the k mobility coordinates [m/s or rad/s])

and, A being constant, A xi_dot = 0 makes the accelerations admissible too: xi_dot = S z_dot.
The constrained dynamics

    D_w xi_dot + n_w(xi) = B w + tau + A^T lambda,      D_w = D + H^T I_w H

have velocity terms n_w(xi) = n(xi) + H^T I_w H_dot xi = n(xi): H_dot = 0 for fixed geometry, so the
wheel spins add inertia and no velocity terms. A left product with S^T removes the constraint forces
(S^T A^T lambda = 0) and leaves k ordinary differential equations:

    M_r z_dot + S^T n(S z) = q,   q = S^T (B w + tau),   M_r = S^T D_w S  (k x k, positive definite)
    eta_dot = J(psi) S z

This is exactly the KKT solution of :meth:`wmrdyn.WheeledRobot.forward_dynamics`, xi_dot =
S M_r^-1 S^T f with f = B w + tau - n(xi), written in the coordinates in which the constraints cannot
drift: A xi = A S z = 0 at every step, to the rounding of S alone. The kinetic energy, body plus wheel
spins, is T = 1/2 xi^T D_w xi = 1/2 z^T M_r z.

The state y = (x, y, psi, z_0, z_1, z_2) is padded to three mobility coordinates: for k < 3, S has
zero columns and M_r^-1 zero rows and columns beyond k, so the padded z_j stay exactly 0. q is linear
in w and tau (``project``), so an open-loop input is projected before the run.

Per-robot parameters P: the composite body's m [kg], x_bc, y_bc [m] (which give n(xi)), the upper
triangles of M_r^-1 (00, 01, 02, 11, 12, 22) and of M_r, S row by row (9), G = S^T B (3 rows of
n_inputs) and H S (one row of 3 per wheel), which gives the wheel rates saved at each sample. The layout
Z = (n_inputs, n_wheels).

With DC motors (``actuators=``, :mod:`wmrdyn.wheeled.motors`) the wheel torques depend on the state, so
q is formed inside the rate (:func:`motor_rate`) from the user's commands (volts or duties) and the
driven wheels' rates (H S)_j z, and nothing is projected ahead: Z = (n_inputs, n_wheels, 1, then the
wheel index of each driven wheel), and P ends with :data:`~wmrdyn.wheeled.motors.MOTOR_PARAMETERS`
entries per motor. The rotors' reflected inertias are in the wheels' spin inertias, so in M_r and T.

With motors of inductance L > 0 each motor's winding current is a state after z: y = (x, y, psi, z_0,
z_1, z_2, i_0 .. i_(n-1)), Z[2] = 2, P ends with the n inductances after the motors' blocks, the torques
come from the current states (:func:`inductive_rate`) and the currents' rates from
:func:`current_rate_of`; the samples save the currents after the wheel rates.
"""

from __future__ import annotations

import numpy as np

from ..engine.protocol import Dynamics, KernelCost, register_jitable
from . import signals
from .motors import (MOTOR_PARAMETERS, current_rate, current_torque, inductances, inductive_stable_step, initial_currents,
                     motor_extras, motor_parameters, motor_records, motor_stable_rates, motor_torque)  # fmt: skip

__all__ = ["reduced_dynamics", "fixed_dynamics", "reduced_rate"]

_S = 15  # where S starts in P
_G = 24  # where G = S^T B starts in P


COST = KernelCost(compile_seconds=10.0, numpy_step_seconds=1.9e-4, numpy_robot_step_seconds=9e-7, numpy_one_step_seconds=3.5e-5)
"""Compile time and NumPy-twin speed of this model's kernel on a two-core machine (measured)."""


def reduced_dynamics(robot):
    """(S, M_r, S^T B) of a robot of fixed geometry: M_r z_dot + S^T n(S z) = S^T (B w + tau), xi = S z.

    Parameters
    ----------
    robot : WheeledRobot
        A robot without steering states (its chassis may be batched, shape (N,)).

    Returns
    -------
    S : ndarray, shape (3, k)
        The mobility matrix (orthonormal columns spanning the admissible xi; S^T A^T = 0).
    M_r : ndarray, shape (..., k, k)
        S^T D_w S [kg, kg m, kg m^2]: the reduced mass matrix, body and wheel spins.
    G : ndarray, shape (k, n_inputs)
        S^T B: the reduced generalized force of unit wheel torques [1/m, 1/m, 1].
    """
    if robot.steering_size:
        raise ValueError(
            f"robot: the reduction to constant mobility coordinates needs fixed geometry, got {robot.steering_size} steering states"
        )
    S = robot.mobility_matrix()
    D = robot._fixed_terms.D
    return S, S.T @ D @ S, S.T @ robot.input_matrix()


@register_jitable
def reduced_rate(Z, P, y, u, du, c, s):
    """dy/dt for y = (x, y, psi, z_0, z_1, z_2): (J(psi) S z [m/s, m/s, rad/s], M_r^-1 (q - S^T n(S z))).

    u = q, the reduced generalized force (see the module); c = cos psi, s = sin psi.
    """
    m, xb, yb = P[0], P[1], P[2]
    z0, z1, z2 = y[3], y[4], y[5]
    # xi = S z
    uu = P[15] * z0 + P[16] * z1 + P[17] * z2
    v = P[18] * z0 + P[19] * z1 + P[20] * z2
    r = P[21] * z0 + P[22] * z1 + P[23] * z2
    # n(xi) = [-m r (v + x_bc r), m r (u - y_bc r), m r (x_bc u + y_bc v)]  (the composite body's)
    mr = m * r
    n0 = -mr * (v + xb * r)
    n1 = mr * (uu - yb * r)
    n2 = mr * (xb * uu + yb * v)
    # b = q - S^T n;   z_dot = M_r^-1 b
    b0 = u[0] - (P[15] * n0 + P[18] * n1 + P[21] * n2)
    b1 = u[1] - (P[16] * n0 + P[19] * n1 + P[22] * n2)
    b2 = u[2] - (P[17] * n0 + P[20] * n1 + P[23] * n2)
    # eta_dot = J(psi) xi
    return (
        c * uu - s * v,
        s * uu + c * v,
        r,
        P[3] * b0 + P[4] * b1 + P[5] * b2,
        P[4] * b0 + P[6] * b1 + P[7] * b2,
        P[5] * b0 + P[7] * b1 + P[8] * b2,
    )


@register_jitable
def motor_rate(Z, P, y, u, du, c, s):
    """dy/dt as :func:`reduced_rate` for a robot with DC motors: u = (V_0 .. V_(n-1), tau_x, tau_y, tau_z), the
    commands (volts or duties) and the external force; q = G w + S^T tau with w_j = the motor's torque at its
    wheel's rate phi_dot = (H S)_j . z (:func:`~wmrdyn.wheeled.motors.motor_torque`)."""
    n, nw = Z[0], Z[1]
    z0, z1, z2 = y[3], y[4], y[5]
    # q = S^T tau + sum_j G_j w_j(omega_j), then the rate of that q
    t0, t1, t2 = u[n], u[n + 1], u[n + 2]
    q0 = P[15] * t0 + P[18] * t1 + P[21] * t2
    q1 = P[16] * t0 + P[19] * t1 + P[22] * t2
    q2 = P[17] * t0 + P[20] * t1 + P[23] * t2
    motors = _G + 3 * n + 3 * nw
    for j in range(n):
        row = _G + 3 * n + 3 * Z[3 + j]
        omega = P[row] * z0 + P[row + 1] * z1 + P[row + 2] * z2
        w, i, V = motor_torque(P, motors + MOTOR_PARAMETERS * j, u[j], omega)
        q0 = q0 + P[_G + j] * w
        q1 = q1 + P[_G + n + j] * w
        q2 = q2 + P[_G + 2 * n + j] * w
    return reduced_rate(Z, P, y, (q0, q1, q2), du, c, s)


@register_jitable
def inductive_rate(Z, P, y, u, du, c, s):
    """dy/dt[:6] as :func:`motor_rate` for motors of L > 0: each torque w_j from its current state
    y[6 + j] (:func:`~wmrdyn.wheeled.motors.current_torque`) at its wheel's rate (H S)_j . z."""
    n, nw = Z[0], Z[1]
    z0, z1, z2 = y[3], y[4], y[5]
    t0, t1, t2 = u[n], u[n + 1], u[n + 2]
    q0 = P[15] * t0 + P[18] * t1 + P[21] * t2
    q1 = P[16] * t0 + P[19] * t1 + P[22] * t2
    q2 = P[17] * t0 + P[20] * t1 + P[23] * t2
    motors = _G + 3 * n + 3 * nw
    for j in range(n):
        row = _G + 3 * n + 3 * Z[3 + j]
        omega = P[row] * z0 + P[row + 1] * z1 + P[row + 2] * z2
        w = current_torque(P, motors + MOTOR_PARAMETERS * j, y[6 + j], omega)
        q0 = q0 + P[_G + j] * w
        q1 = q1 + P[_G + n + j] * w
        q2 = q2 + P[_G + 2 * n + j] * w
    return reduced_rate(Z, P, y, (q0, q1, q2), du, c, s)


@register_jitable
def current_rate_of(Z, P, y, u, du, c, s, i):
    """y_dot[i], i >= 6: di_j/dt [A/s] of motor j = i - 6 (:func:`~wmrdyn.wheeled.motors.current_rate`), under
    its command u[j] at its wheel's rate (H S)_j . z, its inductance at P[the motors' end + j]."""
    n, nw = Z[0], Z[1]
    j = i - 6
    row = _G + 3 * n + 3 * Z[3 + j]
    omega = P[row] * y[3] + P[row + 1] * y[4] + P[row + 2] * y[5]
    motors = _G + 3 * n + 3 * nw
    return current_rate(P, motors + MOTOR_PARAMETERS * j, P[motors + MOTOR_PARAMETERS * n + j], u[j], omega, y[i])


@register_jitable
def inductive_saved(Z, P, y, c, s, i):
    """Saved value i >= 7: the wheel rates (:func:`reduced_wheel_rate`), then the motors' currents [A]."""
    if i < 7 + Z[1]:
        return reduced_wheel_rate(Z, P, y, c, s, i)
    return y[6 + (i - 7 - Z[1])]


@register_jitable
def reduced_project(Z, P, w):
    """q = G w + S^T tau from the user's inputs (w_0 .. w_(n-1), tau_x, tau_y, tau_z), n = Z[0]."""
    n = Z[0]
    t0, t1, t2 = w[n], w[n + 1], w[n + 2]
    q0 = P[15] * t0 + P[18] * t1 + P[21] * t2
    q1 = P[16] * t0 + P[19] * t1 + P[22] * t2
    q2 = P[17] * t0 + P[20] * t1 + P[23] * t2
    for j in range(n):
        q0 = q0 + P[_G + j] * w[j]
        q1 = q1 + P[_G + n + j] * w[j]
        q2 = q2 + P[_G + 2 * n + j] * w[j]
    return q0, q1, q2


@register_jitable
def reduced_saved(Z, P, y, c, s):
    """(x, y, psi, u, v, r, T): the pose, xi = S z in B [m/s, m/s, rad/s] and T = 1/2 z^T M_r z [J]."""
    z0, z1, z2 = y[3], y[4], y[5]
    # T = 1/2 xi^T D_w xi = 1/2 z^T M_r z
    Mz0 = P[9] * z0 + P[10] * z1 + P[11] * z2
    Mz1 = P[10] * z0 + P[12] * z1 + P[13] * z2
    Mz2 = P[11] * z0 + P[13] * z1 + P[14] * z2
    return (
        y[0], y[1], y[2],
        P[15] * z0 + P[16] * z1 + P[17] * z2,
        P[18] * z0 + P[19] * z1 + P[20] * z2,
        P[21] * z0 + P[22] * z1 + P[23] * z2,
        0.5 * (z0 * Mz0 + z1 * Mz1 + z2 * Mz2),
    )  # fmt: skip


@register_jitable
def reduced_wheel_rate(Z, P, y, c, s, i):
    """Saved value i >= 7: the wheel rate phi_dot_(i - 7) = (H S)_(i - 7) . z [rad/s]."""
    base = _G + 3 * Z[0] + 3 * (i - 7)
    return P[base] * y[3] + P[base + 1] * y[4] + P[base + 2] * y[5]


@register_jitable
def reduced_observe(Z, P, y, c, s):
    """The pose of B in I and xi = S z in B."""
    z0, z1, z2 = y[3], y[4], y[5]
    return (
        y[0], y[1], y[2],
        P[15] * z0 + P[16] * z1 + P[17] * z2,
        P[18] * z0 + P[19] * z1 + P[20] * z2,
        P[21] * z0 + P[22] * z1 + P[23] * z2,
    )  # fmt: skip


def fixed_dynamics(robot, *, batch, constraint_forces=False, refuse=None) -> Dynamics:
    """The :class:`~wmrdyn.engine.protocol.Dynamics` of a :class:`~wmrdyn.WheeledRobot` of fixed geometry.

    Parameters
    ----------
    robot : WheeledRobot
        N robots of one layout without steering or castors (chassis parameters of shape () or (N,)).
    batch : bool
        Whether the run is a batch; one robot (False) records its constraint forces.
    constraint_forces : bool
        Record the constraint forces lambda [N] at the samples of a batch too.
    refuse : callable or None
        ``refuse(name, value) -> Exception`` for a keyword the robot does not take.
    """
    S = robot.mobility_matrix()
    dm = S.shape[1]
    body = robot.body
    N = int(np.prod(body.batch_shape)) if body.batch_shape else 1
    # pad to three mobility coordinates: zero columns of S, zero rows and columns of M_r^-1
    Sp = np.zeros((3, 3))
    Sp[:, :dm] = S
    H = robot.wheel_rate_matrix()  # (n_wheels, 3): phi_dot = H xi = (H S) z
    B = robot.input_matrix()
    Gp = np.zeros((3, robot.n_inputs))
    Gp[:dm] = S.T @ B
    shared = np.concatenate([Sp.reshape(9), Gp.reshape(-1), (H @ Sp).reshape(-1)])
    motors = robot.actuators
    inductive = motors is not None and motors[0].inductive  # a current state per motor
    n_cur = robot.n_inputs if inductive else 0
    n_motor = 0 if motors is None else MOTOR_PARAMETERS * len(motors) + n_cur
    width = 15 + shared.size + n_motor

    def params():  # N rows: built once the run's size is known to fit
        M = S.T @ robot._fixed_terms.D @ S  # M_r = S^T D_w S, (N, k, k)
        Mp = np.zeros((N, 3, 3))
        Mi = np.zeros((N, 3, 3))
        Mp[:, :dm, :dm] = M
        Mi[:, :dm, :dm] = np.linalg.inv(np.broadcast_to(M, (N, dm, dm)))
        Mi = 0.5 * (Mi + np.swapaxes(Mi, -1, -2))  # the rate reads its upper triangle
        upper = ([0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2])
        P = np.empty((N, width))
        P[:, 0:3] = np.stack(np.broadcast_arrays(body.mass, body.x_bc, body.y_bc, np.empty(N))[:3], axis=-1).reshape(N, 3)
        P[:, 3:9] = Mi[:, upper[0], upper[1]]
        P[:, 9:15] = Mp[:, upper[0], upper[1]]
        P[:, 15 : 15 + shared.size] = shared
        if motors is not None:
            P[:, 15 + shared.size : width - n_cur] = motor_parameters(motors, N)
        if inductive:
            P[:, width - n_cur :] = inductances(motors, N)
        return P

    def start(values):
        eta, xi = values["pose"], values["velocity"]
        robot._check_admissible(xi, np.zeros(xi.shape[:-1] + (0,)), per_robot=xi.ndim == 2 and xi.shape[0] > 1)
        if not inductive:
            return np.concatenate(np.broadcast_arrays(eta, xi @ Sp), axis=-1)
        parts = (eta, xi @ Sp, initial_currents(motors, values, N))
        Nr = max(x.shape[0] if x.ndim == 2 else 1 for x in parts)
        return np.concatenate([np.broadcast_to(x, (Nr, x.shape[-1])) for x in parts], axis=-1)

    record_lambda = (constraint_forces or not batch) and robot.n_constraints > 0

    def finish(t, samples, inputs, slopes):
        N_, K = samples.shape[:2]
        f = inputs["tau"]
        xi = samples[:, :, 3:6]
        extra = {}
        if motors is None:
            w = inputs["wheel_torques"]
        else:  # the motors' torques at the samples, from the commands and the driven wheels' rates
            currents = samples[:, :, 7 + robot.n_wheels : 7 + robot.n_wheels + n_cur] if inductive else None
            rec = motor_records(
                motors, motor_parameters(motors, N), inputs[command], samples[:, :, [7 + i for i in robot._driven]], currents
            )
            w = rec["motor_torques"]
            extra[command] = np.broadcast_to(inputs[command], (N_, K, robot.n_inputs))
            extra.update(rec)
        applied = np.broadcast_to(_matvec(w, B.T) + f, (N_, K, 3))  # tau = B w + tau_ext
        extra.update({"wheel_torques": np.broadcast_to(w, (N_, K, robot.n_inputs)), "wheel_rates": samples[:, :, 7 : 7 + robot.n_wheels]})
        if record_lambda:
            # lambda after the fact, with the robot's own KKT solve (samples first, robots second)
            wb, fb = (np.swapaxes(np.broadcast_to(x, (N_, K, x.shape[2])), 0, 1) for x in (w, f))
            lam = robot._accelerations(np.swapaxes(xi, 0, 1), wb, np.zeros(0), np.zeros(0), fb)[1]
            extra["constraint_forces"] = np.ascontiguousarray(np.swapaxes(lam, 0, 1))
        return {"tau": applied, "kinetic_energy": samples[:, :, 6], "extra": extra}

    values = 10 + 7 + robot.n_inputs + robot.n_wheels + (robot.n_constraints if record_lambda else 0)
    options = {"cost": COST, "refuse": refuse, "project_shared": True}
    if motors is None:
        command = None
        layout, inputs, rate, project, n_kernel = (
            (robot.n_inputs, robot.n_wheels),
            (("wheel_torques", robot.n_inputs), ("tau", 3)),
            reduced_rate,
            reduced_project,
            3,
        )
    else:
        command = motors[0].input_name
        layout = (robot.n_inputs, robot.n_wheels, 2 if inductive else 1) + tuple(robot._driven)
        inputs, rate, project, n_kernel = ((command, robot.n_inputs), ("tau", 3)), inductive_rate if inductive else motor_rate, None, None
        actuator_extras = ((command, robot.n_inputs),) + tuple((name, robot.n_inputs) for name in motor_extras(motors))
        values += len(actuator_extras) * robot.n_inputs + n_cur
        step = (inductive_stable_step(_reduced_mass(robot, S, N), (H @ S)[list(robot._driven)], motors, N) if inductive
                else _motor_stable_step(robot, S, H, motors, N))  # fmt: skip
        options = {"cost": COST, "refuse": refuse, "stable_step": step}
    if motors is None:
        actuator_extras = ()
    extras = (
        actuator_extras
        + (("wheel_torques", robot.n_inputs), ("wheel_rates", robot.n_wheels))
        + ((("constraint_forces", robot.n_constraints),) if record_lambda else ())
    )
    labels = signals.labels(robot, inputs + extras, command=command or "wheel_torques")
    if inductive:  # the currents: states after z, their rates by current_rate_of, saved after the wheel rates
        currents = dict(
            state=("x", "y", "psi", "z_0", "z_1", "z_2") + signals.state_names("i", labels.get("motor_currents"), n_cur),
            initial=(("motor_currents", n_cur),),
            aux_rate=current_rate_of,
            n_core=6,
            n_saved=7 + robot.n_wheels + n_cur,
            aux_saved=inductive_saved,
            saved_names=tuple(f"motor_currents[{j}]" for j in range(n_cur)),
        )
    else:
        currents = dict(
            state=("x", "y", "psi", "z_0", "z_1", "z_2"), n_saved=7 + robot.n_wheels, aux_saved=reduced_wheel_rate, saved_names=()
        )
    return Dynamics(
        name="a wheeled robot of fixed geometry (mobility coordinates)",
        # the padding coordinates z_dm .. z_2 stay 0: no states of the robot
        state_kinds=("position", "position", "heading") + ("mobility",) * dm + ("unused",) * (3 - dm) + ("own",) * n_cur,
        chassis=robot.chassis,
        mobility=S,
        state=currents.pop("state"),
        initial=currents.pop("initial", ()),
        aux_rate=currents.pop("aux_rate", None),
        n_core=currents.pop("n_core", None),
        heading=2,
        layout=layout,
        params=params,
        params_shape=(N, width),
        inputs=inputs,
        start=start,
        rate=rate,
        saved=reduced_saved,
        observe=reduced_observe,
        project=project,
        n_kernel_inputs=n_kernel,
        finish=finish,
        n_saved=currents["n_saved"],
        n_saved_core=7,
        aux_saved=currents["aux_saved"],
        saved_names=("x", "y", "psi", "u", "v", "r", "kinetic_energy")
        + tuple(f"wheel_rates[{j}]" for j in range(robot.n_wheels))
        + currents["saved_names"],
        certified=("pose", "velocity", "kinetic_energy", "wheel_rates"),
        values_per_sample=values,
        extras=extras,
        options=options,
        labels=labels,
        units=signals.units(inputs + extras),
    )


def _motor_stable_step(robot, S, H, motors, N) -> float:
    """The longest step [s] at which RK4 follows the motors' fastest mode: 2.78 / lambda, lambda the largest
    eigenvalue of M_r^-1 C with C = sum_j c_j (H S)_j^T (H S)_j, c_j the motor's damping of its wheel's spin
    (:attr:`~wmrdyn.wheeled.motors.DCMotor.damping`), for the robot of the batch with the shortest step."""
    c = motor_stable_rates(motors, N)  # (N, n_in)
    HS = (H @ S)[list(robot._driven)]  # (n_in, k)
    M = _reduced_mass(robot, S, N)
    C = np.einsum("nj,ja,jb->nab", c, HS, HS)
    with np.errstate(all="ignore"):
        lam = np.max(np.real(np.linalg.eigvals(np.linalg.solve(M, C))), axis=-1)
    worst = float(np.max(lam)) if lam.size else 0.0
    return 2.78 / worst if worst > 0 else float("inf")


def _reduced_mass(robot, S, N) -> np.ndarray:
    """M_r = S^T D_w S of the N robots, shape (N, k, k)."""
    return np.broadcast_to(S.T @ robot._fixed_terms.D @ S, (N,) + (S.shape[1],) * 2)


def _matvec(x, M):
    """x @ M for x (..., a) and M (a, b), as one matrix product over all leading entries."""
    if x.shape[-1] == 0:  # a robot without driven wheels
        return np.zeros(x.shape[:-1] + (M.shape[-1],))
    return (np.reshape(x, (-1, x.shape[-1])) @ M).reshape(x.shape[:-1] + (M.shape[-1],))
