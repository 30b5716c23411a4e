"""The steering reaction: a car-like robot with wheel yaw inertia, checked against an independent model.

The reference is a multibody model written here from scratch, in inertial coordinates: generalized
velocities v = (x_dot, y_dot, psi_dot, phi_dot_1..4) of the chassis origin B in I, its heading and the
wheel spins; the chassis and the wheel masses as point masses and yaw inertias (a steered wheel's yaw
inertia turns at psi_dot + beta_dot_i, beta_i(delta) imposed through the Ackermann linkage, written
out with SymPy), the spin inertias on phi_i; the no-slip and rolling rows of every wheel as the
constraints G(q) v = 0, with their G_dot v terms, and Gauss's principle (the KKT system) for v_dot.
It shares no code with :mod:`wmrdyn.wheeled.robot`.
"""

import numpy as np
import pytest
import sympy as sp

import wmrdyn
from wmrdyn import RigidBody
from wmrdyn.wheeled.drives import CarLike

L_, T_, R_ = 1.3, 0.45, 0.2
M_W, I_SPIN, I_YAW = 3.0, 0.06, 0.09
CHASSIS = RigidBody(mass=20.0, inertia=4.0, centroid=(0.55, 0.07))


def _linkage():
    d = sp.symbols("d")
    out = []
    for sign in (-1, 1):  # left, right
        beta = sp.atan2(L_ * sp.sin(d), L_ * sp.cos(d) + sign * T_ * sp.sin(d))
        out.append([sp.lambdify(d, e, "numpy") for e in (beta, sp.diff(beta, d), sp.diff(beta, d, 2))])
    return out


LINK = _linkage()
# wheels: (position in B, steered index or None)
WHEELS = [((0.0, T_), None), ((0.0, -T_), None), ((L_, T_), 0), ((L_, -T_), 1)]


def _rot(psi):
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s], [s, c]])


def _reference_vdot(q, v, delta, d_dot, d_ddot, w):
    """v_dot of the reference model at q = (x, y, psi), v (7,), steering delta, its rate and acceleration."""
    psi, r = q[2], v[2]
    Rm = _rot(psi)
    S = np.array([[0.0, -1.0], [1.0, 0.0]])
    n = 3 + len(WHEELS)
    M = np.zeros((n, n))
    h = np.zeros(n)

    def point(p, m):
        nonlocal M, h
        p = np.asarray(p, float)
        J = np.zeros((2, n))
        J[:, :2] = np.eye(2)
        J[:, 2] = Rm @ S @ p
        Jdv = -(r**2) * (Rm @ p)  # J_dot v of a point fixed in B
        M += m * J.T @ J
        h += m * J.T @ Jdv
        return J, Jdv

    point(CHASSIS.centroid, float(CHASSIS.mass))
    M[2, 2] += float(CHASSIS.inertia)
    G, g = [], []
    for i, (p, steer) in enumerate(WHEELS):
        J, Jdv = point(p, M_W)
        M[2, 2] += I_YAW
        M[3 + i, 3 + i] += I_SPIN
        if steer is None:
            beta = beta_dot = 0.0
        else:
            f0, f1, f2 = LINK[steer]
            beta, beta_dot = f0(delta), f1(delta) * d_dot
            # the imposed yaw of the steered wheel: d/dt dT/dpsi_dot gains I_yaw beta_ddot
            h[2] += I_YAW * (f1(delta) * d_ddot + f2(delta) * d_dot**2)
        th, th_dot = psi + beta, r + beta_dot
        e, nn = np.array([np.cos(th), np.sin(th)]), np.array([-np.sin(th), np.cos(th)])
        vp = J @ v
        lat = nn @ J  # no slip: n . v_p = 0
        roll = e @ J  # rolling: e . v_p - R phi_dot = 0
        roll = roll.copy()
        roll[3 + i] -= R_
        G += [lat, roll]
        g += [-th_dot * (e @ vp) + nn @ Jdv, th_dot * (nn @ vp) + e @ Jdv]
    G, g = np.array(G), np.array(g)
    Q = np.zeros(n)
    Q[3], Q[4] = w  # the rear wheels' motor torques on their spins
    Minv = np.linalg.inv(M)
    a = Minv @ (Q - h)
    mu = np.linalg.pinv(G @ Minv @ G.T, rcond=1e-12) @ (-g - G @ a)
    return a + Minv @ G.T @ mu


def _reference_state(xi, psi, delta):
    """v (7,) of the reference for a body velocity xi in B."""
    Rm = _rot(psi)
    v = np.zeros(7)
    v[:2] = Rm @ xi[:2]
    v[2] = xi[2]
    for i, (p, steer) in enumerate(WHEELS):
        beta = 0.0 if steer is None else LINK[steer][0](delta)
        th = psi + beta
        vp = v[:2] + xi[2] * Rm @ np.array([-p[1], p[0]])
        v[3 + i] = np.array([np.cos(th), np.sin(th)]) @ vp / R_
    return v


def _to_body(q, v, vdot):
    Rm = _rot(q[2])
    u, vv = Rm.T @ v[:2]
    ax, ay = Rm.T @ vdot[:2]
    return np.array([ax + v[2] * vv, ay - v[2] * u, vdot[2]])


@pytest.fixture(scope="module")
def robot():
    return CarLike(CHASSIS, R_, L_, T_, wheel_mass=M_W, wheel_spin_inertia=I_SPIN, wheel_yaw_inertia=I_YAW)


def test_accelerations_agree_with_the_reference(robot):
    rng = np.random.default_rng(7)
    worst = 0.0
    for _ in range(20):
        delta, d_dot, d_ddot = rng.uniform(-0.6, 0.6), rng.uniform(-2, 2), rng.uniform(-5, 5)
        u, psi = rng.uniform(-3, 3), rng.uniform(-np.pi, np.pi)
        w = rng.uniform(-5, 5, 2)
        xi = np.array([u, 0.0, u * np.tan(delta) / L_])
        got = robot.forward_dynamics(xi, w, steering=[delta], steering_rates=[d_dot], steering_accelerations=[d_ddot])
        q = np.array([0.3, -0.2, psi])
        v = _reference_state(xi, psi, delta)
        ref = _to_body(q, v, _reference_vdot(q, v, delta, d_dot, d_ddot, w))
        worst = max(worst, np.max(np.abs(got - ref)) / max(1.0, np.max(np.abs(ref))))
    assert worst < 1e-10


def test_the_steering_reaction_matters(robot):
    # without it (the old model) the accelerations are off by far more than the tolerance
    xi, delta, d_dot = np.array([2.0, 0.0, 2.0 * np.tan(0.3) / L_]), 0.3, 1.5
    full = robot.forward_dynamics(xi, [1.0, 1.0], steering=[delta], steering_rates=[d_dot])
    bare = CarLike(CHASSIS, R_, L_, T_, wheel_mass=M_W, wheel_spin_inertia=I_SPIN, wheel_yaw_inertia=0.0)
    q = np.array([0.0, 0.0, 0.0])
    v = _reference_state(xi, 0.0, delta)
    ref = _to_body(q, v, _reference_vdot(q, v, delta, d_dot, 0.0, [1.0, 1.0]))
    assert np.max(np.abs(full - ref)) < 1e-10
    assert np.max(np.abs(full - bare.forward_dynamics(xi, [1.0, 1.0], steering=[delta], steering_rates=[d_dot]))) > 1e-4


def _reference_run(xi0, delta0, d_dot, w, dt, n):
    # state (x, y, psi, delta, v (7)): the same classical RK4
    def f(y):
        q, delta, v = y[:3], y[3], y[4:]
        out = np.empty_like(y)
        out[:3] = v[:3]
        out[3] = d_dot
        out[4:] = _reference_vdot(q, v, delta, d_dot, 0.0, w)
        return out

    y = np.concatenate([[0.0, 0.0, 0.0, delta0], _reference_state(xi0, 0.0, delta0)])
    for _ in range(n):
        k1 = f(y)
        k2 = f(y + 0.5 * dt * k1)
        k3 = f(y + 0.5 * dt * k2)
        k4 = f(y + dt * k3)
        y = y + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


@pytest.mark.parametrize("batch", [False, True])
def test_trajectory_agrees_with_the_reference(robot, batch):
    delta0, d_dot, w, dt = -0.2, 0.35, np.array([2.0, 1.5]), 1e-3
    xi0 = np.array([1.5, 0.0, 1.5 * np.tan(delta0) / L_])
    kw = dict(duration=2.0, dt=dt, velocity=xi0, wheel_torques=w, steering=[delta0], steering_rates=[d_dot])
    if batch:
        tr = wmrdyn.simulate_batch(robot, **kw)
        pose = tr.pose[0, -1]
    else:
        tr = wmrdyn.simulate(robot, **kw)
        pose = tr.pose[-1]
    ref = _reference_run(xi0, delta0, d_dot, w, dt, 2000)
    assert np.max(np.abs(pose - ref[:3])) < 1e-9


def test_energy_balance_with_the_steering_work(robot):
    # T(t) - T(0) = work of B w + tau + the integral of sum_i tau_steer,i beta_dot_i
    delta0, dt = -0.2, 1e-3
    xi0 = np.array([1.5, 0.0, 1.5 * np.tan(delta0) / L_])
    table = (np.array([0.0, 1.0, 2.0]), np.array([[0.8], [-0.5], [0.3]]))
    tr = wmrdyn.simulate(robot, duration=2.0, dt=dt, velocity=xi0, wheel_torques=[1.0, 0.5], steering=[delta0], steering_rates=table)
    s, s_dot = tr.extra["steering"], tr.extra["steering_rates"]
    beta_dot = robot.linkage.jacobian(s)[..., 0] * s_dot
    p = np.sum(tr.extra["steering_torques"] * beta_dot, axis=1)
    steer_work = np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * dt)])
    dT = tr.kinetic_energy - tr.kinetic_energy[0]
    assert np.max(np.abs(dT - tr.work - steer_work)) < 1e-5 * max(1.0, np.max(np.abs(dT)))
    assert np.max(np.abs(steer_work)) > 1e-3  # the steering work is not negligible here
    # the steering torques are I_yaw (r_dot + beta_ddot) from the independent reference
    k = 700
    xi, delta = tr.velocity[k], s[k, 0]
    d_ddot = -0.5 - 0.8  # the table's slope on [0, 1]
    v = _reference_state(xi, 0.0, delta)
    r_dot = _reference_vdot(np.zeros(3), v, delta, s_dot[k, 0], d_ddot, [1.0, 0.5])[2]
    expect = [I_YAW * (r_dot + LINK[j][1](delta) * d_ddot + LINK[j][2](delta) * s_dot[k, 0] ** 2) for j in (0, 1)]
    assert np.allclose(tr.extra["steering_torques"][k], expect, rtol=1e-9, atol=1e-12)
