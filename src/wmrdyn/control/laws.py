"""The controllers' laws as plain arithmetic on a row of numbers: what the compiled kernels call.

A controller of :mod:`wmrdyn.control.controllers` is data: the kind of law (one function of this
module) and one row C of floats holding everything else (the model's terms, the gains, the reference).
The kernels import the law by its module path, like a model's functions, and take C as an array with
one row per robot (one row: shared), so that a kernel is compiled once per machine and library version
for each model structure and kind of law, and never for new gains, another reference or another robot.

Every law has the signature ``law(t, pose, velocity, z, C, out)``: time t [s], the pose (x [m], y [m],
psi [rad]) in I, the body velocity xi = (u [m/s], v [m/s], r [rad/s]) in B, the controller's states z
(unused by a law without states), the row C, and ``out``, an array the law writes its input into
(``n_out`` values, see below), followed by z's time derivative where it has states. The laws are
``register_jitable``: Numba compiles them into the kernels, and without Numba (or on the NumPy twin)
they run as the same Python on floats.

The row of a law designed on the model's dynamics (computed torque, tracking, the velocity PID) begins
with the model's terms (:data:`TERMS` values), at fixed offsets:

    D_w (3 x 3, row-major) | Q (3 x 3 x 3) | n_out | K (4 x 3, its first n_out rows used)
    | motors (0 or 1) | per output: its wheel's row of B^T (3), its motor's 11 parameters

with f = D_w a + n(xi), n_i(xi) = xi^T Q_i xi, and the wheel torques w = K f (see
:func:`wmrdyn.control.controllers.model_terms`). On a robot with DC motors (``actuators=``) the law
outputs each motor's command instead (volts, or a duty of the supply): the motor's inverse at the
wheel's rolling rate omega = (B^T xi)_a, V = R i + k_e N omega with i = w / (eta N k_t) + tau_f(N omega)
/ k_t, clipped to the supply (:func:`_command`; the forward law is
:func:`wmrdyn.wheeled.motors.motor_torque`, whose current limit still applies). A reference motion (:mod:`wmrdyn.control.references`)
is stored as ``kind, length, parameters...`` (``kind`` -1: none) and read by :func:`reference_at`.

The laws of a steered robot need no dynamics: :func:`pure_pursuit` steers toward a point of the
reference ahead (the geometry of B on the rear axle and the wheelbase), and :func:`speed_pi` drives the
wheels to hold a speed, so that their rows begin with their own parameters.
"""

from __future__ import annotations

import math

import numpy as np

from ..engine.protocol import register_jitable
from .references import _heading, _point_scalar

__all__ = [
    "TERMS",
    "computed_torque",
    "tracking",
    "velocity_pid",
    "pose_regulation",
    "turn_in_place",
    "pure_pursuit",
    "speed_pi",
    "reference_at",
    "pack_terms",
    "pack_reference",
]

_D, _Q, _NOUT, _K, _M = 0, 9, 36, 37, 49
_MOTOR = 3 + 11  # per output: the wheel's row of B^T, the motor's parameters (wmrdyn.wheeled.motors)
TERMS = _M + 1 + 4 * _MOTOR
"""The number of values of the model's terms at the start of every law's row."""


def pack_terms(D, Q, K, motors=None) -> np.ndarray:
    """The model's terms as the first :data:`TERMS` values of a row: D_w (3, 3), Q (3, 3, 3), K (n_out, 3),
    and ``motors``: None, or (B^T (n_out, 3), the motors' parameters (n_out, 11)) of a robot with DC motors."""
    K = np.asarray(K, dtype=float)
    padded = np.zeros((4, 3))
    padded[: K.shape[0]] = K
    block = np.zeros((4, _MOTOR))
    if motors is not None:
        rows, params = (np.asarray(x, dtype=float) for x in motors)
        block[: K.shape[0], :3], block[: K.shape[0], 3:] = rows, params
    return np.concatenate([np.asarray(D, dtype=float).reshape(9), np.asarray(Q, dtype=float).reshape(27), [float(K.shape[0])], padded.reshape(12),
                           [0.0 if motors is None else 1.0], block.reshape(-1)])  # fmt: skip


def pack_reference(reference) -> np.ndarray:
    """A reference motion as ``kind, length, parameters...`` (``None``: kind -1, no parameters)."""
    if reference is None:
        return np.array([-1.0, 0.0])
    p = np.asarray(reference._params(), dtype=float).reshape(-1)
    return np.concatenate([[float(reference._kind), float(p.size)], p])


@register_jitable
def reference_at(C, o, t):
    """The reference stored at C[o:] at time t [s]: x, y, x', y', x'', y'', x''', y''', psi, psi', psi''."""
    kind = int(C[o])
    n = int(C[o + 1])
    x, y, dx, dy, ddx, ddy, dddx, dddy = _point_scalar(kind, C[o + 2 : o + 2 + n], t)
    psi, dpsi, ddpsi = _heading(dx, dy, ddx, ddy, dddx, dddy)
    return x, y, dx, dy, ddx, ddy, dddx, dddy, psi, dpsi, ddpsi


@register_jitable
def _quadratic(C, i, u, v, r):
    q = _Q + 9 * i
    return (C[q] * u * u + C[q + 4] * v * v + C[q + 8] * r * r
            + 2.0 * (C[q + 1] * u * v + C[q + 2] * u * r + C[q + 5] * v * r))  # fmt: skip


@register_jitable
def _force(C, a0, a1, a2, u, v, r):
    """f = D_w a + n(xi) [N, N, N m], xi = (u, v, r): the generalized force giving xi_dot = a."""
    return (C[0] * a0 + C[1] * a1 + C[2] * a2 + _quadratic(C, 0, u, v, r),
            C[3] * a0 + C[4] * a1 + C[5] * a2 + _quadratic(C, 1, u, v, r),
            C[6] * a0 + C[7] * a1 + C[8] * a2 + _quadratic(C, 2, u, v, r))  # fmt: skip


@register_jitable
def _command(C, o, w, u, v, r):
    """The command (volts, or a duty) under which the motor at C[o + 3:] gives the wheel torque w [N m] at
    the wheel's rate omega = C[o:o + 3] . xi [rad/s] (the inverse of its law, without its current limit)."""
    p = o + 3
    wm = C[p + 6] * (C[o] * u + C[o + 1] * v + C[o + 2] * r)  # omega_m = N omega
    tf = C[p + 8] * wm
    if C[p + 9] != 0.0:
        tf = tf + C[p + 9] * wm / math.sqrt(wm * wm + C[p + 10] * C[p + 10])
    i = w / (C[p + 7] * C[p + 6] * C[p + 3]) + tf / C[p + 3]
    V = min(max(C[p + 5] * i + C[p + 4] * wm, -C[p + 1]), C[p + 1])
    return V / C[p]


@register_jitable
def _emit(C, f0, f1, f2, velocity, out):
    """out[:n_out] = K f, the wheel torques, or on a robot with motors their commands; returns n_out."""
    n_out = int(C[_NOUT])
    motors = C[_M] != 0.0
    for a in range(n_out):
        k = _K + 3 * a
        w = C[k] * f0 + C[k + 1] * f1 + C[k + 2] * f2
        if motors:
            w = _command(C, _M + 1 + _MOTOR * a, w, velocity[0], velocity[1], velocity[2])
        out[a] = w
    return n_out


@register_jitable
def computed_torque(t, pose, velocity, z, C, out):
    """Computed torque on the pose (:class:`~wmrdyn.control.ComputedTorque`). C: the terms, then
    kp (3) [1/s^2], kd (3) [1/s], then the reference."""
    g = TERMS
    x, y, dx, dy, ddx, ddy, _, _, psi, dpsi, ddpsi = reference_at(C, g + 6, t)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    u, v, r = velocity[0], velocity[1], velocity[2]
    # eta_dot = J(psi) xi; the errors in I, the heading's wrapped
    ex, ey = x - pose[0], y - pose[1]
    ep = math.atan2(math.sin(psi - pose[2]), math.cos(psi - pose[2]))
    ax = ddx + C[g + 3] * (dx - (c * u - s * v)) + C[g] * ex
    ay = ddy + C[g + 4] * (dy - (s * u + c * v)) + C[g + 1] * ey
    ap = ddpsi + C[g + 5] * (dpsi - r) + C[g + 2] * ep
    # xi_dot_d = J^T eta_ddot_d - J^T J_dot xi, J^T J_dot xi = r (-v, u, 0)
    f0, f1, f2 = _force(C, c * ax + s * ay + r * v, -s * ax + c * ay - r * u, ap, u, v, r)
    _emit(C, f0, f1, f2, velocity, out)


@register_jitable
def tracking(t, pose, velocity, z, C, out):
    """Kanayama's tracking law with the velocity loop on the dynamics (:class:`~wmrdyn.control.Tracking`).
    C: the terms, then k_1 [1/s], k_2 [1/m^2], k_3 [1/m], k_v [1/s], then the reference."""
    g = TERMS
    k1, k2, k3, kv = C[g], C[g + 1], C[g + 2], C[g + 3]
    x, y, dx, dy, ddx, ddy, _, _, psi, dpsi, ddpsi = reference_at(C, g + 4, t)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    u, v, r = velocity[0], velocity[1], velocity[2]
    e1 = c * (x - pose[0]) + s * (y - pose[1])
    e2 = -s * (x - pose[0]) + c * (y - pose[1])
    e3 = math.atan2(math.sin(psi - pose[2]), math.cos(psi - pose[2]))
    vr = math.sqrt(dx * dx + dy * dy)
    dvr = (dx * ddx + dy * ddy) / vr
    wr, dwr = dpsi, ddpsi
    s3, c3 = math.sin(e3), math.cos(e3)
    vc = vr * c3 + k1 * e1
    wc = wr + vr * (k2 * e2 + k3 * s3)
    de1 = r * e2 - u + vr * c3
    de2 = -r * e1 + vr * s3
    de3 = wr - r
    dvc = dvr * c3 - vr * s3 * de3 + k1 * de1
    dwc = dwr + dvr * (k2 * e2 + k3 * s3) + vr * (k2 * de2 + k3 * c3 * de3)
    f0, f1, f2 = _force(C, dvc + kv * (vc - u), 0.0, dwc + kv * (wc - r), u, v, r)
    _emit(C, f0, f1, f2, velocity, out)


@register_jitable
def velocity_pid(t, pose, velocity, z, C, out):
    """The velocity PID (:class:`~wmrdyn.control.VelocityPID`). C: the terms, then kp (3), ki (3),
    kd (3), omega_f, feedforward (0/1), integral (0/1), filter (0/1), the constant reference xi_r (3),
    then the reference path (kind -1: the constant)."""
    g = TERMS
    wf = C[g + 9]
    integral, filtered = C[g + 11] != 0.0, C[g + 12] != 0.0
    u, v, r = velocity[0], velocity[1], velocity[2]
    if C[g + 16] < 0.0:  # a constant xi_r
        ur, vr, rr, dur, dvr, drr = C[g + 13], C[g + 14], C[g + 15], 0.0, 0.0, 0.0
    else:  # (xi_r, xi_r') of a robot on the path, heading along its tangent
        _, _, dx, dy, ddx, ddy, _, _, _, dpsi, ddpsi = reference_at(C, g + 16, t)
        ur, vr, rr = math.sqrt(dx * dx + dy * dy), 0.0, dpsi
        dur, dvr, drr = (dx * ddx + dy * ddy) / ur, 0.0, ddpsi
    e0, e1, e2 = ur - u, vr - v, rr - r
    zi0 = zi1 = zi2 = zd0 = zd1 = zd2 = 0.0
    if integral:
        zi0, zi1, zi2 = z[0], z[1], z[2]
    if filtered:
        q = 3 if integral else 0
        zd0, zd1, zd2 = z[q], z[q + 1], z[q + 2]
    f0 = C[g] * e0 + C[g + 3] * zi0 + C[g + 6] * wf * (e0 - zd0)
    f1 = C[g + 1] * e1 + C[g + 4] * zi1 + C[g + 7] * wf * (e1 - zd1)
    f2 = C[g + 2] * e2 + C[g + 5] * zi2 + C[g + 8] * wf * (e2 - zd2)
    if C[g + 10] != 0.0:
        a0, a1, a2 = _force(C, dur, dvr, drr, u, v, r)
        f0, f1, f2 = f0 + a0, f1 + a1, f2 + a2
    q = _emit(C, f0, f1, f2, velocity, out)
    if integral:
        out[q], out[q + 1], out[q + 2] = e0, e1, e2
        q += 3
    if filtered:
        out[q], out[q + 1], out[q + 2] = wf * (e0 - zd0), wf * (e1 - zd1), wf * (e2 - zd2)


@register_jitable
def _sinc2(a):
    """(f, f') with f(a) = cos a sin a / a = sin 2a / 2a (1 at a = 0) and f' = df/da, both to rounding
    near 0 by their series."""
    x = 2.0 * a
    if abs(x) < 1e-4:
        x2 = x * x
        return 1.0 - x2 / 6.0, 2.0 * x * (x2 / 30.0 - 1.0 / 3.0)
    return math.sin(x) / x, 2.0 * (x * math.cos(x) - math.sin(x)) / (x * x)


@register_jitable
def pose_regulation(t, pose, velocity, z, C, out):
    """Aicardi et al.'s pose regulation with the velocity loop on the dynamics
    (:class:`~wmrdyn.control.PoseRegulation`). C: the terms, then gamma [1/s], k [1/s], h [-], k_v [1/s],
    the goal (x [m], y [m], psi [rad]) in I.

    With the goal at distance rho and bearing alpha in B, and theta = alpha + psi - psi_g (wrapped) its
    bearing in the goal's frame, the kinematic law u_c = gamma cos(alpha) rho, omega_c = k alpha +
    gamma (cos alpha sin alpha / alpha)(alpha + h theta), and the dynamics asked for xi_dot_d =
    (u_c' + k_v (u_c - u), 0, omega_c' + k_v (omega_c - r)), u_c' and omega_c' along the motion
    (rho' = -u cos alpha, alpha' = -r + u sin(alpha) / rho, theta' = u sin(alpha) / rho)."""
    g = TERMS
    gam, k, h, kv = C[g], C[g + 1], C[g + 2], C[g + 3]
    c, s = math.cos(pose[2]), math.sin(pose[2])
    u, v, r = velocity[0], velocity[1], velocity[2]
    ex, ey = C[g + 4] - pose[0], C[g + 5] - pose[1]
    xb, yb = c * ex + s * ey, -s * ex + c * ey
    rho = math.sqrt(xb * xb + yb * yb)
    alpha = math.atan2(yb, xb)
    phi = alpha + pose[2] - C[g + 6]
    theta = math.atan2(math.sin(phi), math.cos(phi))
    ca, sa = math.cos(alpha), math.sin(alpha)
    f, df = _sinc2(alpha)
    uc = gam * ca * rho
    wc = k * alpha + gam * f * (alpha + h * theta)
    q = u * sa / rho if rho > 0.0 else 0.0  # at the goal itself alpha = 0: no turn
    da, dth = q - r, q
    duc = gam * (ca * (-u * ca) - sa * da * rho)
    dwc = k * da + gam * (df * da * (alpha + h * theta) + f * (da + h * dth))
    f0, f1, f2 = _force(C, duc + kv * (uc - u), 0.0, dwc + kv * (wc - r), u, v, r)
    _emit(C, f0, f1, f2, velocity, out)


@register_jitable
def turn_in_place(t, pose, velocity, z, C, out):
    """A turn in place to a heading with a hold on the position (:class:`~wmrdyn.control.TurnInPlace`).
    C: the terms, then k_psi [1/s], r_max [rad/s], kp [N m s/rad], ki [N m/rad], kx [N/m], ku [N s/m],
    the heading psi_g [rad] and the position (x_h, y_h) [m] in I to hold.

    r_d = clip(k_psi e_psi, -r_max, r_max) with e_psi = psi_g - psi wrapped; the generalized force
    f = (kx e_x - ku u, 0, kp (r_d - r) + ki z) in B, e_x the held position's lead along the heading and
    z' = r_d - r (its one state); the input K f."""
    g = TERMS
    kpsi, rmax, kp, ki, kx, ku = C[g], C[g + 1], C[g + 2], C[g + 3], C[g + 4], C[g + 5]
    d = C[g + 6] - pose[2]
    e = math.atan2(math.sin(d), math.cos(d))
    rd = min(max(kpsi * e, -rmax), rmax)
    er = rd - velocity[2]
    lead = math.cos(pose[2]) * (C[g + 7] - pose[0]) + math.sin(pose[2]) * (C[g + 8] - pose[1])
    q = _emit(C, kx * lead - ku * velocity[0], 0.0, kp * er + ki * z[0], velocity, out)
    out[q] = er


@register_jitable
def pure_pursuit(t, pose, velocity, z, C, out):
    """Pure pursuit steering (:class:`~wmrdyn.control.PurePursuit`). C: wheelbase L [m], look-ahead
    time T [s], steering lock [rad], rates (0: the output is the steering angle, 1: its rate, with the
    angle the law commands as its one state z), the rate loop's gain [1/s], then the reference.

    The target is the reference point at t + T; with (x_B, y_B) its position in B (the centre of the rear
    axle), the circle through B tangent to the heading and through the target has the curvature
    kappa = 2 y_B / (x_B^2 + y_B^2), and the bicycle's steering angle for it is atan(L kappa), clipped to
    the lock (Coulter 1992)."""
    L, T, lock, ks = C[0], C[1], C[2], C[4]
    x, y, _, _, _, _, _, _, _, _, _ = reference_at(C, 5, t + T)
    c, s = math.cos(pose[2]), math.sin(pose[2])
    ex, ey = x - pose[0], y - pose[1]
    xb, yb = c * ex + s * ey, -s * ex + c * ey
    l2 = xb * xb + yb * yb
    kappa = 2.0 * yb / l2 if l2 > 0.0 else 0.0  # the target at B itself: straight on
    delta = min(max(math.atan(L * kappa), -lock), lock)
    if C[3] != 0.0:
        rate = ks * (delta - z[0])
        out[0] = rate
        out[1] = rate
    else:
        out[0] = delta


@register_jitable
def speed_pi(t, pose, velocity, z, C, out):
    """The speed PI of the driven wheels (:class:`~wmrdyn.control.SpeedPI`). C: the number of outputs n,
    kp [N m s/m], ki [N m/m] (0: no integral, no state), the position gain k_x [1/s], the output's limit
    [N m], the constant speed [m/s], then the reference (kind -1: the constant speed).

    The speed to hold is the reference's speed |p_r'| plus k_x e_x, e_x = (p_r - p) . (cos psi, sin psi)
    the reference point's lead along the heading (a constant speed has none); with e = v - u, every
    output is clip(kp e + ki z, -limit, limit), and the integral z' = e stops while the clip holds e
    back (conditional integration, against wind-up)."""
    n, kp, ki, kx, cap = int(C[0]), C[1], C[2], C[3], C[4]
    if C[6] < 0.0:
        v = C[5]
    else:
        x, y, dx, dy, _, _, _, _, _, _, _ = reference_at(C, 6, t)
        lead = math.cos(pose[2]) * (x - pose[0]) + math.sin(pose[2]) * (y - pose[1])
        v = math.sqrt(dx * dx + dy * dy) + kx * lead
    e = v - velocity[0]
    integral = ki > 0.0
    w = kp * e + (ki * z[0] if integral else 0.0)
    wc = min(max(w, -cap), cap)
    for a in range(n):
        out[a] = wc
    if integral:
        out[n] = e if (wc == w or e * w < 0.0) else 0.0
