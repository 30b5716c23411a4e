"""Closed-form torque-free motion: the exact reference for every integrator.

With tau = 0 the kinetic energy is constant, the centroid C moves on a straight line at constant
inertial velocity and the heading grows linearly (equations.md, "Conservation of power"):

    v_C(0) = J(psi0) [u0 - r0 y_bc, v0 + r0 x_bc]
    psi(t) = psi0 + r0 t,   P_C(t) = P_C(0) + v_C(0) t,   P_B(t) = P_C(t) - R(psi(t)) P
"""

from __future__ import annotations

import numpy as np

from . import _validate as check
from .body import RigidBody

__all__ = ["torque_free_motion"]


def torque_free_motion(body: RigidBody, t, pose, velocity) -> tuple[np.ndarray, np.ndarray]:
    """Exact pose and body velocity of a torque-free body at times ``t``.

    Parameters
    ----------
    body : RigidBody
        The body (only its centroid P matters: torque-free motion does not depend on m or I_cz).
    t : array_like, shape (T,)
        Times [s] measured from the initial state.
    pose : array_like, shape (3,)
        Initial pose eta0 = (x [m], y [m], psi [rad]) of B in I.
    velocity : array_like, shape (3,)
        Initial body velocity xi0 = (u [m/s], v [m/s], r [rad/s]) in B.

    Returns
    -------
    pose : ndarray, shape (T, 3)
        eta(t), with psi unwrapped.
    velocity : ndarray, shape (T, 3)
        xi(t) in B axes.
    """
    t = check.finite("t", t)
    x0, y0, psi0 = check.vector("pose", pose, 3)
    u0, v0, r0 = check.vector("velocity", velocity, 3)
    xb, yb = float(body.x_bc), float(body.y_bc)
    c0, s0 = np.cos(psi0), np.sin(psi0)
    # v_C(0) = J(psi0) [u0 - r0 y_bc, v0 + r0 x_bc]
    vcb = np.array([u0 - r0 * yb, v0 + r0 * xb])
    vc = np.array([c0 * vcb[0] - s0 * vcb[1], s0 * vcb[0] + c0 * vcb[1]])
    pc0 = np.array([x0 + c0 * xb - s0 * yb, y0 + s0 * xb + c0 * yb])
    psi = psi0 + r0 * t
    c, s = np.cos(psi), np.sin(psi)
    pc = pc0 + vc * t[..., None]
    # P_B(t) = P_C(t) - R(psi(t)) P
    xB = pc[..., 0] - (c * xb - s * yb)
    yB = pc[..., 1] - (s * xb + c * yb)
    # xi(t): the velocity of B is v_C - omega x (R P), in B axes
    u = c * vc[0] + s * vc[1] + r0 * yb
    v = -s * vc[0] + c * vc[1] - r0 * xb
    return np.stack([xB, yB, psi], axis=-1), np.stack([u, v, np.full_like(psi, r0)], axis=-1)
