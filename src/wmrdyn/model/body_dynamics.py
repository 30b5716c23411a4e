"""The rigid body as a model of the engine (:mod:`wmrdyn.engine.protocol`): its state, rate and samples.

Two state coordinates, each integrated by the engine with explicit Euler or the classical RK4:

``"body"`` (the lecture's state): y = (x, y, psi, u, v, r)
    eta_dot = J(psi) xi,   xi_dot = D^-1 (tau - n(xi))

``"centroidal"``: y = (X_C, Y_C, psi, V_Cx, V_Cy, r), the centroid C's position and velocity in I
    P_C_dot = v_C,   psi_dot = r,   m v_C_dot = R(psi) F,   I_cz r_dot = M_z - (x_bc F_y - y_bc F_x)
    (F = (F_x, F_y) in B axes; the last term moves M_z from B to C.) Torque-free motion is linear in
    these coordinates, so Euler and RK4 follow it exactly, and a constant body-frame tau makes psi
    quadratic in time, which RK4 also integrates exactly; only the turning of F costs accuracy.

Parameters per robot P = (m [kg], 1/m, 1/I_cz, x_bc [m], y_bc [m], I_cz [kg m^2]); the input is
tau = (F_x [N], F_y [N], M_z [N m]) in B. Each sample keeps (x, y, psi, u, v, r, T): the pose of B in
I, the body velocity in B and the kinetic energy [J].
"""

from __future__ import annotations

import numpy as np

from ..engine.protocol import Dynamics, KernelCost, register_jitable

__all__ = ["COORDINATES", "centroidal_state", "body_state", "body_rate", "centroidal_rate", "rigid_body_dynamics"]

COORDINATES = ("centroidal", "body")


@register_jitable
def centroidal_state(xb, yb, x, y, psi, u, v, r):
    """(eta, xi) -> (P_C, psi, v_C, r): centroid position [m] and velocity [m/s] in I.

    Scalars or arrays (one entry per robot): (xb, yb) = (x_bc, y_bc) [m] in B; (x, y, psi) = eta in I
    [m, m, rad]; (u, v, r) = xi in B [m/s, m/s, rad/s]. Returns (X_C, Y_C, psi, V_Cx, V_Cy, r).
    """
    c = np.cos(psi)
    s = np.sin(psi)
    # P_C = P_B + R(psi) P;   v_C = R(psi) (v_B + omega x P) = R(psi) [u - r y_bc, v + r x_bc]
    a = u - r * yb
    b = v + r * xb
    return x + (c * xb - s * yb), y + (s * xb + c * yb), psi, c * a - s * b, s * a + c * b, r


@register_jitable
def body_state(xb, yb, X, Y, psi, vx, vy, r):
    """(P_C, psi, v_C, r) -> (eta, xi): the inverse of :func:`centroidal_state`.

    (xb, yb) = (x_bc, y_bc) [m]; (X, Y) = P_C [m] and (vx, vy) = v_C [m/s] in I; psi [rad]; r [rad/s].
    Returns (x, y, psi, u, v, r): the pose of B in I and xi in B.
    """
    return _body_state(xb, yb, np.cos(psi), np.sin(psi), X, Y, psi, vx, vy, r)


@register_jitable
def _body_state(xb, yb, c, s, X, Y, psi, vx, vy, r):
    # P_B = P_C - R(psi) P;   xi = R(psi)^T v_C - omega x P
    return X - (c * xb - s * yb), Y - (s * xb + c * yb), psi, c * vx + s * vy + r * yb, -s * vx + c * vy - r * xb, r


@register_jitable
def centroidal_rate(Z, P, y, u, du, c, s):
    """dy/dt in centroidal coordinates, given c = cos psi and s = sin psi (see the module)."""
    im, iI, xb, yb = P[1], P[2], P[3], P[4]
    Fx, Fy, Mz = u[0], u[1], u[2]
    # m v_C_dot = R(psi) F;   I_cz r_dot = M_z - (x_bc F_y - y_bc F_x)
    return y[3], y[4], y[5], (c * Fx - s * Fy) * im, (s * Fx + c * Fy) * im, (Mz - (xb * Fy - yb * Fx)) * iI


@register_jitable
def body_rate(Z, P, y, u, du, c, s):
    """dy/dt in body coordinates, given c = cos psi and s = sin psi (see the module)."""
    m, im, iI, xb, yb = P[0], P[1], P[2], P[3], P[4]
    y3, y4, y5 = y[3], y[4], y[5]
    # eta_dot = J(psi) xi;   b = tau - n(xi);   xi_dot = D^-1 b (closed form, as RigidBody._solve)
    mr = m * y5
    b1 = u[0] - (-mr * (y4 + xb * y5))
    b2 = u[1] - mr * (y3 - yb * y5)
    b3 = u[2] - mr * (xb * y3 + yb * y4)
    rd = (b3 + yb * b1 - xb * b2) * iI
    return c * y3 - s * y4, s * y3 + c * y4, y5, b1 * im + yb * rd, b2 * im - xb * rd, rd


@register_jitable
def centroidal_saved(Z, P, y, c, s):
    """(x, y, psi, u, v, r, T) of a centroidal state whose psi has c = cos psi, s = sin psi."""
    m, xb, yb, I = P[0], P[3], P[4], P[5]
    x0, x1, x2, x3, x4, x5 = _body_state(xb, yb, c, s, y[0], y[1], y[2], y[3], y[4], y[5])
    # T = 1/2 m |v_C|^2 + 1/2 I_cz r^2 (Koenig): exact for the centroidal state itself
    return x0, x1, x2, x3, x4, x5, 0.5 * (m * (y[3] * y[3] + y[4] * y[4]) + I * (y[5] * y[5]))


@register_jitable
def body_saved(Z, P, y, c, s):
    """(x, y, psi, u, v, r, T) of a body-coordinate state: T = 1/2 xi^T D xi."""
    m, xb, yb, I = P[0], P[3], P[4], P[5]
    y3, y4, y5 = y[3], y[4], y[5]
    Du = m * (y3 - yb * y5)
    Dv = m * (y4 + xb * y5)
    Dr = m * (xb * y4 - yb * y3) + (I + m * (xb * xb + yb * yb)) * y5
    return y[0], y[1], y[2], y3, y4, y5, 0.5 * (y3 * Du + y4 * Dv + y5 * Dr)


@register_jitable
def centroidal_observe(Z, P, y, c, s):
    """The pose of B in I and xi in B of a centroidal state."""
    return _body_state(P[3], P[4], c, s, y[0], y[1], y[2], y[3], y[4], y[5])


@register_jitable
def body_observe(Z, P, y, c, s):
    """The pose and body velocity: the state itself."""
    return y[0], y[1], y[2], y[3], y[4], y[5]


COST = KernelCost(compile_seconds=8.0, numpy_step_seconds=1.4e-4, numpy_robot_step_seconds=5e-7, numpy_one_step_seconds=3e-5)
"""Compile time and NumPy-twin speed of this model's kernel on a two-core machine (measured)."""


_WHEELED = ("wheel_torques", "wheel_voltages", "duty", "steering", "steering_rates", "steering_commands", "wheel_rates")
"""What a wheeled robot takes and a rigid body does not."""


def _refuse(name, value):
    if name in _WHEELED:
        return TypeError(f"{name}: only a WheeledRobot takes {name}, got a RigidBody")
    return TypeError(f"{name}: a RigidBody takes no {name} (it takes pose, velocity and tau)")


def rigid_body_dynamics(body, coordinates=None, *, batch=True, **options) -> Dynamics:
    """The :class:`~wmrdyn.engine.protocol.Dynamics` of a :class:`~wmrdyn.RigidBody` (one robot per
    parameter entry) in ``coordinates`` ``"centroidal"`` (None: the default) or ``"body"``."""
    for name in options:
        raise TypeError(f"{name}: only a WheeledRobot takes {name}, got a RigidBody")
    coordinates = "centroidal" if coordinates is None else coordinates
    if not isinstance(coordinates, str) or coordinates not in COORDINATES:
        from .. import _validate as check

        raise ValueError(f"coordinates: expected one of {sorted(COORDINATES)}, got {check._show(coordinates)}")
    if len(body.batch_shape) > 1:
        raise ValueError(f"model: expected parameters of shape () or (N,), got batch shape {body.batch_shape}")
    m, I, xb, yb = np.broadcast_arrays(
        *(np.atleast_1d(np.asarray(a, dtype=float)) for a in (body.mass, body.inertia, body.x_bc, body.y_bc))
    )
    with np.errstate(all="ignore"):  # a body too light for 1/m to be finite diverges, and is reported so
        params = np.stack([m, 1.0 / m, 1.0 / I, xb, yb, I], axis=-1)
    centroidal = coordinates == "centroidal"

    def start(values):
        eta, xi = values["pose"], values["velocity"]
        if not centroidal:
            return np.concatenate(np.broadcast_arrays(eta, xi), axis=-1)
        with np.errstate(all="ignore"):  # a diverging run is reported by the engine
            if eta.ndim == xi.ndim == 1 and params.shape[0] == 1:  # one robot: floats, the same operations
                return np.array(centroidal_state(float(params[0, 3]), float(params[0, 4]), *eta.tolist(), *xi.tolist()))
            y = centroidal_state(params[:, 3], params[:, 4], *np.moveaxis(eta, -1, 0), *np.moveaxis(xi, -1, 0))
        return np.stack(np.broadcast_arrays(*y), axis=-1)

    def finish(t, samples, inputs, slopes):
        N, K = samples.shape[:2]
        return {"tau": np.broadcast_to(inputs["tau"], (N, K, 3)), "kinetic_energy": samples[:, :, 6], "extra": {}}

    return Dynamics(
        name=f"a rigid body ({coordinates} coordinates)",
        state=("X_C", "Y_C", "psi", "V_Cx", "V_Cy", "r") if centroidal else ("x", "y", "psi", "u", "v", "r"),
        heading=2,
        state_kinds=("position", "position", "heading", "velocity", "velocity", "velocity"),
        chassis=body,
        mobility=np.eye(3),  # every body velocity is admissible
        layout=(),
        params=params,
        inputs=(("tau", 3),),
        start=start,
        rate=centroidal_rate if centroidal else body_rate,
        saved=centroidal_saved if centroidal else body_saved,
        observe=centroidal_observe if centroidal else body_observe,
        finish=finish,
        n_saved=7,
        saved_names=("x", "y", "psi", "u", "v", "r", "kinetic_energy"),
        values_per_sample=16,
        certified=("pose", "velocity", "kinetic_energy"),
        options={"cost": COST, "refuse": _refuse},
    )
