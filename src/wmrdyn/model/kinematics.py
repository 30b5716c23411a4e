"""Planar kinematics: the rotation J(psi) from the body frame B to the inertial frame I.

    eta_dot = J(psi) xi,    J(psi) = [[cos psi, -sin psi, 0],
                                      [sin psi,  cos psi, 0],
                                      [0,        0,       1]]

eta = (x, y, psi) is the pose of B in I (m, m, rad); xi = (u, v, r) the velocity of B in B axes
(m/s, m/s, rad/s). Every function takes leading batch dimensions.
"""

from __future__ import annotations

import numpy as np

from .._validate import finite, vector

__all__ = ["body_to_world", "body_to_world_rate", "pose_rate", "world_to_body_velocity"]


def body_to_world(psi) -> np.ndarray:
    """J(psi), shape ``(..., 3, 3)``: maps body velocities xi (B axes) to pose rates eta_dot (I axes).

    Parameters
    ----------
    psi : array_like, shape (...)
        Heading of B in I [rad], the angle from X_I to X_B.
    """
    psi = finite("psi", psi)
    c, s = np.cos(psi), np.sin(psi)
    J = np.zeros(psi.shape + (3, 3))
    J[..., 0, 0] = c
    J[..., 0, 1] = -s
    J[..., 1, 0] = s
    J[..., 1, 1] = c
    J[..., 2, 2] = 1.0
    return J


def body_to_world_rate(psi, r) -> np.ndarray:
    """J_dot = dJ/dt = r dJ/dpsi, shape ``(..., 3, 3)``.

    Parameters
    ----------
    psi : array_like, shape (...)
        Heading [rad].
    r : array_like, shape (...)
        Yaw rate psi_dot [rad/s].
    """
    psi = finite("psi", psi)
    r = finite("r", r)
    psi, r = np.broadcast_arrays(psi, r)
    c, s = np.cos(psi), np.sin(psi)
    Jd = np.zeros(psi.shape + (3, 3))
    Jd[..., 0, 0] = -s * r
    Jd[..., 0, 1] = -c * r
    Jd[..., 1, 0] = c * r
    Jd[..., 1, 1] = -s * r
    return Jd


def pose_rate(eta, xi) -> np.ndarray:
    """eta_dot = J(psi) xi, shape ``(..., 3)``: (x_dot, y_dot) [m/s] in I and psi_dot [rad/s].

    Parameters
    ----------
    eta : array_like, shape (..., 3)
        Pose (x [m], y [m], psi [rad]) of B in I.
    xi : array_like, shape (..., 3)
        Body velocity (u [m/s], v [m/s], r [rad/s]) of B, in B axes.
    """
    eta = vector("eta", eta, 3)
    xi = vector("xi", xi, 3)
    c, s = np.cos(eta[..., 2]), np.sin(eta[..., 2])
    u, v, r = xi[..., 0], xi[..., 1], xi[..., 2]
    c, s, u, v, r = np.broadcast_arrays(c, s, u, v, r)
    return np.stack([c * u - s * v, s * u + c * v, r], axis=-1)


def world_to_body_velocity(eta, eta_dot) -> np.ndarray:
    """xi = J(psi)^T eta_dot, shape ``(..., 3)``: the inverse of :func:`pose_rate` (J is orthogonal).

    Parameters
    ----------
    eta : array_like, shape (..., 3)
        Pose (x [m], y [m], psi [rad]) of B in I.
    eta_dot : array_like, shape (..., 3)
        Pose rate (x_dot, y_dot [m/s] in I, psi_dot [rad/s]).
    """
    eta = vector("eta", eta, 3)
    eta_dot = vector("eta_dot", eta_dot, 3)
    c, s = np.cos(eta[..., 2]), np.sin(eta[..., 2])
    xd, yd, pd = eta_dot[..., 0], eta_dot[..., 1], eta_dot[..., 2]
    c, s, xd, yd, pd = np.broadcast_arrays(c, s, xd, yd, pd)
    return np.stack([c * xd + s * yd, -s * xd + c * yd, pd], axis=-1)
