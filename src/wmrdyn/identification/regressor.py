"""The equations a log is fitted to: tau = Y(xi, xi_dot) theta, linear in the inertial parameters.

:func:`regressor` gives the rigid body's Y (the same numbers as :meth:`RigidBody.inverse_dynamics`);
:func:`equations` the rows a model's log is fitted to: the rigid body's three, or for a robot on ideal
rolling with a fixed wheel layout the admissible projections Sigma^T of D_w xi_dot + n_w = B w + tau,
linear in (theta, I_s), with the derivatives of Y that the noise model needs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validate as check
from ..engine.simulate import describe
from ..model.body import RigidBody

__all__ = ["THETA", "regressor", "inertial_parameters"]

THETA = ("m", "m_x_bc", "m_y_bc", "I_B")
"""The names of the linear parameters theta = (m [kg], m x_bc [kg m], m y_bc [kg m], I_B [kg m^2])."""

_ROW_NAMES = ("F_x", "F_y", "M_z")
_ROW_UNITS = ("N", "N", "N m")


def inertial_parameters(body: RigidBody) -> np.ndarray:
    """theta = (m [kg], m x_bc [kg m], m y_bc [kg m], I_B [kg m^2]) of ``body``, shape ``batch_shape + (4,)``.

    I_B = I_cz + m (x_bc^2 + y_bc^2) is the yaw inertia about B (:attr:`RigidBody.inertia_about_body`).

    Parameters
    ----------
    body : RigidBody
        The body (batched parameters give one theta per robot).
    """
    m, xb, yb, IB = np.broadcast_arrays(body.mass, body.x_bc, body.y_bc, body.inertia_about_body)
    return np.stack([m, m * xb, m * yb, IB], axis=-1)


def regressor(xi, xi_dot) -> np.ndarray:
    """Y(xi, xi_dot), shape ``(..., 3, 4)``, with tau = Y theta for theta = (m, m x_bc, m y_bc, I_B).

    Rows (F_x [N], F_y [N], M_z [N m]) in B, columns the entries of :data:`THETA`:

        Y = [[u_dot - r v,   -r^2,            -r_dot,            0    ],
             [v_dot + r u,    r_dot,          -r^2,              0    ],
             [0,              v_dot + r u,    -(u_dot - r v),    r_dot]]

    so that ``regressor(xi, xi_dot) @ inertial_parameters(body)`` equals
    ``body.inverse_dynamics(xi, xi_dot)``: D xi_dot + n(xi).

    Parameters
    ----------
    xi : array_like, shape (..., 3)
        Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
    xi_dot : array_like, shape (..., 3)
        Its time derivative (u_dot, v_dot [m/s^2], r_dot [rad/s^2]), B-frame components.
    """
    xi = check.vector("xi", xi, 3)
    xi_dot = check.vector("xi_dot", xi_dot, 3)
    xi, xi_dot = np.broadcast_arrays(xi, xi_dot)
    return _body_regressor(xi, xi_dot)


def _body_regressor(xi: np.ndarray, xi_dot: np.ndarray) -> np.ndarray:
    u, v, r = xi[..., 0], xi[..., 1], xi[..., 2]
    ud, vd, rd = xi_dot[..., 0], xi_dot[..., 1], xi_dot[..., 2]
    ax = ud - r * v  # the centroid's acceleration in B, without the terms of the offset P
    ay = vd + r * u
    Y = np.zeros(xi.shape[:-1] + (3, 4))
    # F_x = m (u_dot - r v) - (m x_bc) r^2 - (m y_bc) r_dot
    Y[..., 0, 0], Y[..., 0, 1], Y[..., 0, 2] = ax, -(r**2), -rd
    # F_y = m (v_dot + r u) + (m x_bc) r_dot - (m y_bc) r^2
    Y[..., 1, 0], Y[..., 1, 1], Y[..., 1, 2] = ay, rd, -(r**2)
    # M_z = I_B r_dot + (m x_bc)(v_dot + r u) - (m y_bc)(u_dot - r v)
    Y[..., 2, 1], Y[..., 2, 2], Y[..., 2, 3] = ay, -ax, rd
    return Y


def _body_jacobians(xi: np.ndarray) -> np.ndarray:
    """dY/d xi_c, shape (K, 3 channels, 3 rows, 4): Y is quadratic in xi, so these are linear in xi."""
    u, v, r = xi[:, 0], xi[:, 1], xi[:, 2]
    J = np.zeros((xi.shape[0], 3, 3, 4))
    J[:, 0, 1, 0] = J[:, 0, 2, 1] = r  # d/du: (v_dot + r u) -> r
    J[:, 1, 0, 0] = -r  # d/dv: (u_dot - r v) -> -r
    J[:, 1, 2, 2] = r
    J[:, 2, 0, 0], J[:, 2, 0, 1] = -v, -2 * r  # d/dr
    J[:, 2, 1, 0], J[:, 2, 1, 2] = u, -2 * r
    J[:, 2, 2, 1], J[:, 2, 2, 2] = u, v
    return J


def _body_rate_jacobians() -> np.ndarray:
    """dY/d xi_dot_c, shape (3 channels, 3 rows, 4): constant, Y is linear in xi_dot."""
    J = np.zeros((3, 3, 4))
    J[0, 0, 0], J[0, 2, 2] = 1.0, -1.0  # u_dot
    J[1, 1, 0], J[1, 2, 1] = 1.0, 1.0  # v_dot
    J[2, 0, 2], J[2, 1, 1], J[2, 2, 3] = -1.0, 1.0, 1.0  # r_dot
    return J


def _body_curvatures() -> np.ndarray:
    """d^2 Y / d xi_c^2, shape (3 channels, 3 rows, 4): only -r^2 has one (the mixed terms r v, r u
    pair two independent channels, whose noise products average to zero)."""
    C = np.zeros((3, 3, 4))
    C[2, 0, 1] = C[2, 1, 2] = -2.0
    return C


@dataclass(frozen=True)
class _Equations:
    """The equations a log is fitted to: rows P^T (Y(xi, xi_dot) theta_body [+ H^T H xi_dot I_s]) = P^T tau.

    ``project`` (3, R) selects the rows (the identity for a rigid body, the mobility basis Sigma of a
    wheeled robot), ``spin`` (3, 3) is H^T H (None without wheels). ``motors`` (the DC motors of
    :mod:`wmrdyn.identification.motors`, where the log's currents drive the fit) adds the columns of
    (k_t, b, tau_c), which take the logged currents; tau is then 0 (the motors' torques are in the columns).
    """

    project: np.ndarray
    rows: tuple[str, ...]
    units: tuple[str, ...]
    spin: np.ndarray | None = None
    motors: object = None

    @property
    def names(self) -> tuple[str, ...]:
        from .motors import MOTOR_THETA

        return THETA + (("I_s",) if self.spin is not None else ()) + (MOTOR_THETA if self.motors is not None else ())

    @property
    def body_columns(self) -> int:
        """The columns of the inertial parameters (theta and I_s), before the motors'."""
        return len(THETA) + (self.spin is not None)

    def regressor(self, xi, xi_dot, currents=None) -> np.ndarray:
        Y = _body_regressor(xi, xi_dot)
        if self.spin is not None:  # D_w = D + I_s H^T H: the column of I_s is H^T H xi_dot
            Y = np.concatenate([Y, (xi_dot @ self.spin.T)[..., :, None]], axis=-1)
        Y = np.einsum("ir,...ip->...rp", self.project, Y)
        if self.motors is not None:
            Y = np.concatenate([Y, self.motors.columns(xi, currents)], axis=-1)
        return Y

    def jacobians(self, xi) -> np.ndarray:
        J = _body_jacobians(xi)
        if self.spin is not None:
            J = np.concatenate([J, np.zeros(J.shape[:-1] + (1,))], axis=-1)
        J = np.einsum("ir,kcip->kcrp", self.project, J)
        if self.motors is not None:
            J = np.concatenate([J, self.motors.jacobians(xi)], axis=-1)
        return J

    def rate_jacobians(self) -> np.ndarray:
        J = _body_rate_jacobians()
        if self.spin is not None:
            J = np.concatenate([J, self.spin.T[:, :, None]], axis=-1)  # d(H^T H xi_dot)_i / d xi_dot_c
        J = np.einsum("ir,cip->crp", self.project, J)
        if self.motors is not None:  # the motors' columns take no acceleration
            J = np.concatenate([J, np.zeros(J.shape[:-1] + (3,))], axis=-1)
        return J

    def curvatures(self) -> np.ndarray:
        C = _body_curvatures()
        if self.spin is not None:
            C = np.concatenate([C, np.zeros(C.shape[:-1] + (1,))], axis=-1)
        C = np.einsum("ir,cip->crp", self.project, C)
        if self.motors is not None:  # (their own, which change from sample to sample: sample_curvatures)
            C = np.concatenate([C, np.zeros(C.shape[:-1] + (3,))], axis=-1)
        return C

    def sample_curvatures(self, xi):
        """The curvatures that change from sample to sample (K, 3, R, P): the motors' Coulomb column; None without."""
        if self.motors is None:
            return None
        C = self.motors.curvatures(xi)
        return np.concatenate([np.zeros(C.shape[:-1] + (self.body_columns,)), C], axis=-1)


_RIGID = _Equations(project=np.eye(3), rows=_ROW_NAMES, units=_ROW_UNITS)


def description(robot):
    """The model's :class:`~wmrdyn.engine.protocol.Dynamics`, or a TypeError naming ``robot``."""
    try:
        if isinstance(robot, type):  # a class, not a model
            raise TypeError
        return describe(robot)
    except TypeError:
        raise TypeError(
            f"robot: expected a WheeledRobot (e.g. a DifferentialDrive), a RigidBody or None, got {check._show(robot)}"
        ) from None


def is_body(robot) -> bool:
    """Whether ``robot`` is None or a model that is its own chassis (a rigid body): the rigid body's equations."""
    return robot is None or description(robot).chassis is robot


def equations(robot) -> _Equations:
    """The rows a log of ``robot`` is fitted to: the rigid body's (``robot`` None or a rigid body), else
    those of a robot on ideal rolling (:func:`_wheeled_equations`)."""
    return _RIGID if is_body(robot) else _wheeled_equations(robot)


def _wheeled_equations(robot) -> _Equations:
    """The admissible rows of a fixed-layout robot on ideal rolling, and its H^T H, from its description:
    its state the mobility coordinates z (``state_kinds``), its admissible directions S (``mobility``),
    and its wheels' rates phi_dot = H xi where it has wheels (``wheel_rate_matrix()``)."""
    dyn = description(robot)
    if dyn.mobility is None or "mobility" not in dyn.state_kinds:
        stated = "its state is not the mobility coordinates of a fixed layout" if dyn.mobility is not None else \
            "it states no admissible velocities xi = S z (Dynamics.mobility)" + ("" if "mobility" in dyn.state_kinds else
                                                                               " and no mobility coordinates (Dynamics.state_kinds)")  # fmt: skip
        raise ValueError(
            "robot: identification takes a rigid body or a robot on ideal rolling (ground=None) with fixed wheels or "
            f"Swedish wheels only, whose description states its admissible velocities and mobility coordinates; {stated}: "
            f"got {check._clip(repr(robot))} ({dyn.name})"
        )
    if dyn.parameter_shape[0] > 1:
        raise ValueError(f"robot: expected one robot, got a batch of {dyn.parameter_shape[0]}")
    S = np.asarray(dyn.mobility, dtype=float)
    rates = getattr(robot, "wheel_rate_matrix", None)
    H = np.asarray(rates(), dtype=float) if callable(rates) else None  # no wheels that spin: no I_s
    # where the admissible directions are axes of B (a differential drive: u and r), keep the rows'
    # own names and units; otherwise the rows are the components of Sigma^T tau
    axes = np.abs(S) > 1 - 1e-12
    if np.all(np.sum(axes, axis=0) == 1) and np.allclose(np.abs(S)[~axes], 0.0, atol=1e-12):
        index = [int(np.argmax(axes[:, j])) for j in range(S.shape[1])]
        order = np.argsort(index)
        S = np.abs(S[:, order])
        rows = tuple(_ROW_NAMES[index[j]] for j in order)
        units = tuple(_ROW_UNITS[index[j]] for j in order)
    else:
        rows = tuple(f"(Sigma^T tau)_{j}" for j in range(S.shape[1]))
        units = ("-",) * S.shape[1]
    return _Equations(project=S, rows=rows, units=units, spin=None if H is None else H.T @ H)
