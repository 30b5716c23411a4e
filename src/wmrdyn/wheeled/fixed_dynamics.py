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
"""

from __future__ import annotations

import numpy as np

from ..engine.protocol import Dynamics, KernelCost, register_jitable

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
        raise ValueError(f"robot: the reduction to constant mobility coordinates needs fixed geometry, got {robot.steering_size} steering states")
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

    def params():  # N rows: built once the run's size is known to fit
        M = S.T @ robot._fixed_terms.D @ S  # M_r = S^T D_w S, (N, k, k)
        Mp = np.zeros((N, 3, 3))
        Mi = np.zeros((N, 3, 3))
        Mp[:, :dm, :dm] = M
        Mi[:, :dm, :dm] = np.linalg.inv(np.broadcast_to(M, (N, dm, dm)))
        Mi = 0.5 * (Mi + np.swapaxes(Mi, -1, -2))  # the rate reads its upper triangle
        upper = ([0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2])
        P = np.empty((N, 15 + shared.size))
        P[:, 0:3] = np.stack(np.broadcast_arrays(body.mass, body.x_bc, body.y_bc, np.empty(N))[:3], axis=-1).reshape(N, 3)
        P[:, 3:9] = Mi[:, upper[0], upper[1]]
        P[:, 9:15] = Mp[:, upper[0], upper[1]]
        P[:, 15:] = shared
        return P

    def start(values):
        eta, xi = values["pose"], values["velocity"]
        robot._check_admissible(xi, np.zeros(xi.shape[:-1] + (0,)), per_robot=xi.ndim == 2 and xi.shape[0] > 1)
        return np.concatenate(np.broadcast_arrays(eta, xi @ Sp), axis=-1)

    record_lambda = (constraint_forces or not batch) and robot.n_constraints > 0

    def finish(t, samples, inputs, slopes):
        N_, K = samples.shape[:2]
        w, f = inputs["wheel_torques"], inputs["tau"]
        xi = samples[:, :, 3:6]
        applied = np.broadcast_to(_matvec(w, B.T) + f, (N_, K, 3))  # tau = B w + tau_ext
        extra = {"wheel_torques": np.broadcast_to(w, (N_, K, robot.n_inputs)), "wheel_rates": samples[:, :, 7:]}
        if record_lambda:
            # lambda after the fact, with the robot's own KKT solve (samples first, robots second)
            wb, fb = (np.swapaxes(np.broadcast_to(x, (N_, K, x.shape[2])), 0, 1) for x in (w, f))
            lam = robot._accelerations(np.swapaxes(xi, 0, 1), wb, np.zeros(0), np.zeros(0), fb)[1]
            extra["constraint_forces"] = np.ascontiguousarray(np.swapaxes(lam, 0, 1))
        return {"tau": applied, "kinetic_energy": samples[:, :, 6], "extra": extra}

    values = 10 + 7 + robot.n_inputs + robot.n_wheels + (robot.n_constraints if record_lambda else 0)
    return Dynamics(
        name="a wheeled robot of fixed geometry (mobility coordinates)",
        state=("x", "y", "psi", "z_0", "z_1", "z_2"),
        heading=2,
        layout=(robot.n_inputs, robot.n_wheels),
        params=params,
        params_shape=(N, 15 + shared.size),
        inputs=(("wheel_torques", robot.n_inputs), ("tau", 3)),
        start=start,
        rate=reduced_rate,
        saved=reduced_saved,
        observe=reduced_observe,
        project=reduced_project,
        n_kernel_inputs=3,
        finish=finish,
        n_saved=7 + robot.n_wheels,
        n_saved_core=7,
        aux_saved=reduced_wheel_rate,
        saved_names=("x", "y", "psi", "u", "v", "r", "kinetic_energy") + tuple(f"wheel_rates[{j}]" for j in range(robot.n_wheels)),
        certified=("pose", "velocity", "kinetic_energy", "wheel_rates"),
        values_per_sample=values,
        extras=(("wheel_torques", robot.n_inputs), ("wheel_rates", robot.n_wheels))
        + ((("constraint_forces", robot.n_constraints),) if record_lambda else ()),
        options={"cost": COST, "refuse": refuse, "project_shared": True},
    )


def _matvec(x, M):
    """x @ M for x (..., a) and M (a, b), as one matrix product over all leading entries."""
    if x.shape[-1] == 0:  # a robot without driven wheels
        return np.zeros(x.shape[:-1] + (M.shape[-1],))
    return (np.reshape(x, (-1, x.shape[-1])) @ M).reshape(x.shape[:-1] + (M.shape[-1],))
