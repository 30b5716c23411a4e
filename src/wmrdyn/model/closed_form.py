"""Closed-form torque-free motion, and motion under a constant body-frame force: exact references.

With tau = 0 the kinetic energy is constant, the centroid C moves on a straight line at constant
inertial velocity and the heading grows linearly (equations.md, "Conservation of power"):

    v_C(0) = J(psi0) [u0 - r0 y_bc, v0 + r0 x_bc]
    psi(t) = psi0 + r0 t,   P_C(t) = P_C(0) + v_C(0) t,   P_B(t) = P_C(t) - R(psi(t)) P
"""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from .body import RigidBody

__all__ = ["torque_free_motion", "constant_force_motion"]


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


def constant_force_motion(body: RigidBody, t, pose, velocity, tau, *, panel: float = 0.05) -> tuple[np.ndarray, np.ndarray]:
    """Pose and body velocity under a constant tau in B, to about machine precision.

    The moment about the centroid, M_C = M_z - (x_bc F_y - y_bc F_x), is then constant, so the yaw
    is exactly quadratic, and the centroid follows the turning force by two quadratures:

        alpha = M_C / I_cz,   r(t) = r0 + alpha t,   psi(t) = psi0 + r0 t + alpha t^2 / 2
        v_C(t) = v_C(0) + (1/m) int_0^t R(psi(s)) F ds
        P_C(t) = P_C(0) + v_C(0) t + (1/m) int_0^t (t - s) R(psi(s)) F ds

    The integrands are smooth, so composite 16-point Gauss-Legendre quadrature on panels no longer
    than ``panel`` seconds is exact to rounding for the turn rates of ground robots. With tau = 0 this
    is :func:`torque_free_motion`.

    Parameters
    ----------
    body : RigidBody
        The body (scalar parameters).
    t : array_like, shape (T,)
        Nondecreasing times >= 0 [s] measured from the initial state.
    pose : array_like, shape (3,)
        Initial eta0 = (x [m], y [m], psi [rad]) of B in I.
    velocity : array_like, shape (3,)
        Initial xi0 = (u [m/s], v [m/s], r [rad/s]) in B.
    tau : array_like, shape (3,)
        The constant (F_x [N], F_y [N]) along B's axes and M_z [N m] about B.
    panel : float
        The longest quadrature panel [s]; shorten it for turn rates far above 10 rad/s.

    Returns
    -------
    pose : ndarray, shape (T, 3)
        eta(t), with psi unwrapped.
    velocity : ndarray, shape (T, 3)
        xi(t) in B axes.
    """
    t = check.finite("t", t)
    if t.ndim != 1 or np.any(t < 0) or np.any(np.diff(t) < 0):
        raise ValueError(f"t: expected nondecreasing times >= 0 of shape (T,), got {check._show(t)}")
    panel = float(check.positive("panel", panel))
    x0, y0, psi0 = check.vector("pose", pose, 3)
    u0, v0, r0 = check.vector("velocity", velocity, 3)
    Fx, Fy, Mz = check.vector("tau", tau, 3)
    m, I = float(body.mass), float(body.inertia)
    xb, yb = float(body.x_bc), float(body.y_bc)
    alpha = (Mz - (xb * Fy - yb * Fx)) / I
    c0, s0 = np.cos(psi0), np.sin(psi0)
    vcb = np.array([u0 - r0 * yb, v0 + r0 * xb])
    vc0 = np.array([c0 * vcb[0] - s0 * vcb[1], s0 * vcb[0] + c0 * vcb[1]])
    pc0 = np.array([x0 + c0 * xb - s0 * yb, y0 + s0 * xb + c0 * yb])

    # G(t) = int_0^t R(psi) F ds and S(t) = int_0^t s R(psi) F ds on panels that end at every t
    t_end = float(t[-1]) if t.size else 0.0
    edges = np.union1d(np.concatenate([[0.0], t]), np.linspace(0.0, t_end, int(np.ceil(t_end / panel)) + 1))
    nodes, weights = np.polynomial.legendre.leggauss(16)
    a, b = edges[:-1, None], edges[1:, None]
    s = 0.5 * (a + b) + 0.5 * (b - a) * nodes
    w = 0.5 * (b - a) * weights
    ps = psi0 + r0 * s + 0.5 * alpha * s * s
    f = np.stack([np.cos(ps) * Fx - np.sin(ps) * Fy, np.sin(ps) * Fx + np.cos(ps) * Fy], axis=-1)  # (P, 16, 2)
    zero = np.zeros((1, 2))
    G = np.concatenate([zero, np.cumsum(np.sum(w[..., None] * f, axis=1), axis=0)])
    S = np.concatenate([zero, np.cumsum(np.sum((w * s)[..., None] * f, axis=1), axis=0)])
    k = np.searchsorted(edges, t)
    tt = t[:, None]
    vc = vc0 + G[k] / m
    pc = pc0 + vc0 * tt + (tt * G[k] - S[k]) / m
    psi = psi0 + r0 * t + 0.5 * alpha * t * t
    r = r0 + alpha * t
    c, sn = np.cos(psi), np.sin(psi)
    # P_B = P_C - R(psi) P;  xi = R(psi)^T v_C - omega x P
    xB = pc[:, 0] - (c * xb - sn * yb)
    yB = pc[:, 1] - (sn * xb + c * yb)
    u = c * vc[:, 0] + sn * vc[:, 1] + r * yb
    v = -sn * vc[:, 0] + c * vc[:, 1] - r * xb
    return np.stack([xB, yB, psi], axis=-1), np.stack([u, v, r], axis=-1)
