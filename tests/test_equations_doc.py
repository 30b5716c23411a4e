"""docs/equations.md says what the code does: each formula of that page, typed in as it is written
there, evaluated against the code (section numbers are the page's). Independent references (Pinocchio,
MuJoCo, the symbolic derivations, the literature's reduced models) are the other tests' business."""

import numpy as np
import pytest

import wmrdyn
from wmrdyn.model import body_dynamics
from wmrdyn.wheeled.fixed_dynamics import reduced_dynamics

RNG = np.random.default_rng(20240611)
CASES = [
    (
        RNG.uniform(2, 20),
        RNG.uniform(0.1, 2),
        RNG.uniform(-0.3, 0.3, 2),
        RNG.uniform(-2, 2, 3),
        RNG.uniform(-3, 3, 3),
        RNG.uniform(-4, 4),
        RNG.uniform(-3, 3, 3),
    )
    for _ in range(5)
]
S3 = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 0.0]])


def rot(psi):
    c, s = np.cos(psi), np.sin(psi)
    return np.array([[c, -s], [s, c]])


@pytest.fixture(params=range(len(CASES)))
def case(request):
    m, I, P, xi, xi_dot, psi, tau = CASES[request.param]
    return wmrdyn.RigidBody(m, I, P), m, I, P[0], P[1], xi, xi_dot, psi, tau


def test_2_kinematics(case):
    body, m, I, xb, yb, xi, xi_dot, psi, tau = case
    J = wmrdyn.body_to_world(psi)
    np.testing.assert_allclose(J[:2, :2], rot(psi))
    np.testing.assert_allclose(J.T @ J, np.eye(3), atol=1e-15)
    np.testing.assert_allclose(wmrdyn.body_to_world_rate(psi, xi[2]), xi[2] * J @ S3, atol=1e-15)
    eta = (0.3, -0.2, psi)
    np.testing.assert_allclose(wmrdyn.pose_rate(eta, xi), J @ xi)
    np.testing.assert_allclose(wmrdyn.world_to_body_velocity(eta, J @ xi), xi)


def test_3_centroid_acceleration(case):
    body, m, I, xb, yb, xi, xi_dot, psi, tau = case
    u, v, r = xi
    ud, vd, rd = xi_dot
    parts = body.centroid_acceleration_terms(xi, xi_dot)
    np.testing.assert_allclose(parts.slip, [ud, vd])
    np.testing.assert_allclose(parts.tangential, rd * np.array([-yb, xb]))
    np.testing.assert_allclose(parts.coriolis, r * np.array([-v, u]))
    np.testing.assert_allclose(parts.centripetal, -(r**2) * np.array([xb, yb]))
    a = body.centroid_acceleration(xi, xi_dot)
    np.testing.assert_allclose(a, [ud - v * r - xb * r**2 - yb * rd, vd + u * r - yb * r**2 + xb * rd])
    # a_C = R^T p_C_ddot, with p_C_dot = R(psi) (u - r y_bc, v + r x_bc): differentiate along the motion
    h = 1e-5

    def p_C_dot(t):
        x = xi + t * xi_dot
        return rot(psi + r * t + 0.5 * rd * t * t) @ np.array([x[0] - x[2] * yb, x[1] + x[2] * xb])

    np.testing.assert_allclose(rot(psi).T @ (p_C_dot(h) - p_C_dot(-h)) / (2 * h), a, rtol=1e-7, atol=1e-7)


def test_4_newton_euler_and_the_matrix_form(case):
    body, m, I, xb, yb, xi, xi_dot, psi, tau = case
    u, v, r = xi
    ud, vd, rd = xi_dot
    ax, ay = body.centroid_acceleration(xi, xi_dot)
    Fx, Fy, Mz = body.inverse_dynamics(xi, xi_dot)
    np.testing.assert_allclose([Fx, Fy, Mz], [m * ax, m * ay, I * rd + m * (xb * ay - yb * ax)])
    np.testing.assert_allclose(
        [Fx, Fy, Mz],
        [
            m * (ud - v * r - xb * r**2 - yb * rd),
            m * (vd + u * r - yb * r**2 + xb * rd),
            (I + m * (xb**2 + yb**2)) * rd + m * (xb * (vd + u * r) - yb * (ud - v * r)),
        ],
    )
    I_bz = I + m * (xb**2 + yb**2)
    D = np.array([[m, 0, -m * yb], [0, m, m * xb], [-m * yb, m * xb, I_bz]])
    n = np.array([-m * r * (v + xb * r), m * r * (u - yb * r), m * r * (xb * u + yb * v)])
    np.testing.assert_allclose(body.inertia_matrix(), D)
    np.testing.assert_allclose(body.inertia_about_body, I_bz)
    np.testing.assert_allclose(body.nonlinear_forces(xi), n)
    np.testing.assert_allclose(np.linalg.det(D), m**2 * I)
    b = np.asarray(tau) - n
    r_dot = (b[2] + yb * b[0] - xb * b[1]) / I
    np.testing.assert_allclose(body.forward_dynamics(xi, tau), [b[0] / m + yb * r_dot, b[1] / m - xb * r_dot, r_dot])
    np.testing.assert_allclose(body.solve_inertia(b), np.linalg.solve(D, b))


def test_4_centroid_at_B():
    body = wmrdyn.RigidBody(3.0, 0.4)
    (u, v, r), (ud, vd, rd) = (0.5, -0.2, 1.5), (0.1, 0.3, -0.7)
    np.testing.assert_allclose(body.inverse_dynamics((u, v, r), (ud, vd, rd)), [3 * (ud - v * r), 3 * (vd + u * r), 0.4 * rd])


def test_5_lagrange_euler_momentum_form_and_energy(case):
    body, m, I, xb, yb, xi, xi_dot, psi, tau = case
    u, v, r = xi
    p = body.momentum(xi)
    np.testing.assert_allclose(p[:2], [m * (u - yb * r), m * (v + xb * r)])
    np.testing.assert_allclose(body.nonlinear_forces(xi), [-r * p[1], r * p[0], u * p[1] - v * p[0]])
    v_C = np.array([u - r * yb, v + r * xb])
    T = body.kinetic_energy(xi)
    np.testing.assert_allclose(T, 0.5 * m * v_C @ v_C + 0.5 * I * r**2)
    eta_dot = wmrdyn.body_to_world(psi) @ xi
    np.testing.assert_allclose(T, 0.5 * eta_dot @ body.inertial_mass_matrix(psi) @ eta_dot)
    # dT/dpsi at fixed eta_dot = v p_x - u p_y
    h = 1e-6
    dT = [0.5 * eta_dot @ body.inertial_mass_matrix(psi + s * h) @ eta_dot for s in (1, -1)]
    np.testing.assert_allclose((dT[0] - dT[1]) / (2 * h), v * p[0] - u * p[1], rtol=1e-6, atol=1e-8)


def test_6_power_principle(case):
    body, m, I, xb, yb, xi, xi_dot, psi, tau = case
    r = xi[2]
    Cb = m * r * np.array([[0, -1, -xb], [1, 0, -yb], [xb, yb, 0]])
    np.testing.assert_allclose(body.coriolis_matrix(xi), Cb)
    np.testing.assert_allclose(Cb, -Cb.T)
    np.testing.assert_allclose(Cb @ xi, body.nonlinear_forces(xi))
    assert abs(xi @ body.nonlinear_forces(xi)) < 1e-12
    xd = body.forward_dynamics(xi, tau)
    np.testing.assert_allclose(xi @ body.inertia_matrix() @ xd, body.power(xi, tau))
    np.testing.assert_allclose(body.power(xi, tau), xi @ tau)


def test_7_inertial_frame(case):
    body, m, I, xb, yb, xi, xi_dot, psi, tau = case
    r = xi[2]
    X, Y = rot(psi) @ [xb, yb]
    J, Jd, D = wmrdyn.body_to_world(psi), wmrdyn.body_to_world_rate(psi, r), body.inertia_matrix()
    M = np.array([[m, 0, -m * Y], [0, m, m * X], [-m * Y, m * X, body.inertia_about_body]])
    C = m * r * np.array([[0, 0, -X], [0, 0, -Y], [0, 0, 0]])
    np.testing.assert_allclose(body.inertial_mass_matrix(psi), M, atol=1e-14)
    np.testing.assert_allclose(body.inertial_mass_matrix(psi), J @ D @ J.T)
    np.testing.assert_allclose(body.inertial_coriolis_matrix(psi, r), C, atol=1e-14)
    np.testing.assert_allclose(C, J @ D @ Jd.T + J @ body.coriolis_matrix((0, 0, r)) @ J.T, atol=1e-14)
    Md = m * r * np.array([[0, 0, -X], [0, 0, -Y], [-X, -Y, 0]])  # d/dt of M
    np.testing.assert_allclose(Md - 2 * C, -(Md - 2 * C).T, atol=1e-14)
    eta, eta_dot = (0.4, 0.1, psi), J @ xi
    eta_ddot = body.inertial_forward_dynamics(eta, eta_dot, tau)
    np.testing.assert_allclose(M @ eta_ddot + C @ eta_dot, J @ tau, rtol=1e-10, atol=1e-10)
    np.testing.assert_allclose((J @ tau)[:2], rot(psi) @ tau[:2])


def test_8_centroidal_coordinates(case):
    body, m, I, xb, yb, xi, xi_dot, psi, (Fx, Fy, Mz) = case
    u, v, r = xi
    pB = np.array([0.7, -1.1])
    y = body_dynamics.centroidal_state(xb, yb, *pB, psi, u, v, r)
    R, P = rot(psi), np.array([xb, yb])
    np.testing.assert_allclose(y[:2], pB + R @ P)
    np.testing.assert_allclose(y[3:5], R @ [u - r * yb, v + r * xb])
    back = body_dynamics.body_state(xb, yb, *y)
    np.testing.assert_allclose(back[:2], pB)
    np.testing.assert_allclose(back[3:5], R.T @ np.array(y[3:5]) + r * np.array([yb, -xb]))
    P_ = (m, 1.0 / m, 1.0 / I, xb, yb, I)
    c, s = np.cos(y[2]), np.sin(y[2])
    rate = body_dynamics.centroidal_rate((), P_, y, (Fx, Fy, Mz), (0.0, 0.0, 0.0), c, s)
    np.testing.assert_allclose(rate, [y[3], y[4], r, *(R @ [Fx, Fy] / m), (Mz - (xb * Fy - yb * Fx)) / I])
    # torque-free: the rate depends only on components that do not change
    free = body_dynamics.centroidal_rate((), P_, y, (0.0, 0.0, 0.0), (0.0, 0.0, 0.0), c, s)
    np.testing.assert_allclose(free, [y[3], y[4], r, 0, 0, 0])


def test_9_torque_free_closed_form(case):
    body, m, I, xb, yb, xi, xi_dot, psi0, tau = case
    u0, v0, r0 = xi
    t = np.linspace(0.0, 3.0, 7)
    pose, vel = wmrdyn.torque_free_motion(body, t, (0.2, 0.3, psi0), xi)
    P = np.array([xb, yb])
    v_C = rot(psi0) @ [u0 - r0 * yb, v0 + r0 * xb]
    p_C0 = np.array([0.2, 0.3]) + rot(psi0) @ P
    for k, tk in enumerate(t):
        psi = psi0 + r0 * tk
        np.testing.assert_allclose(pose[k], [*(p_C0 + v_C * tk - rot(psi) @ P), psi], atol=1e-12)
        np.testing.assert_allclose(vel[k], [*(rot(psi).T @ v_C + r0 * np.array([yb, -xb])), r0], atol=1e-12)


# -- 10 wheeled robots -------------------------------------------------------------------------------


def rows(x, y, theta):
    c, s = np.cos(theta), np.sin(theta)
    return np.array([c, s, x * s - y * c]), np.array([-s, c, x * c + y * s])


def test_10_1_wheel_rows():
    x, y, alpha, R = 0.2, -0.15, 0.4, 0.05
    roll, slip = rows(x, y, alpha)
    w = wmrdyn.FixedWheel((x, y), alpha, R)
    np.testing.assert_allclose(w.rolling_row(), roll)
    np.testing.assert_allclose(w.no_slip_row(), slip)
    np.testing.assert_allclose(w.wheel_rate_row(), roll / R)
    xi = np.array([0.6, -0.4, 1.3])
    v_p = np.array([xi[0] - xi[2] * y, xi[1] + xi[2] * x])
    e, n = np.array([np.cos(alpha), np.sin(alpha)]), np.array([-np.sin(alpha), np.cos(alpha)])
    np.testing.assert_allclose([roll @ xi, slip @ xi], [e @ v_p, n @ v_p])
    # d(rolling)/dtheta = no slip, d(no slip)/dtheta = -rolling
    h = 1e-6
    np.testing.assert_allclose((rows(x, y, alpha + h)[0] - rows(x, y, alpha - h)[0]) / (2 * h), slip, atol=1e-9)
    np.testing.assert_allclose((rows(x, y, alpha + h)[1] - rows(x, y, alpha - h)[1]) / (2 * h), -roll, atol=1e-9)
    beta = 0.3
    st = wmrdyn.SteerableWheel((x, y), alpha, R)
    np.testing.assert_allclose(st.no_slip_row(beta), rows(x, y, alpha + beta)[1])
    np.testing.assert_allclose(st.wheel_rate_row(beta), rows(x, y, alpha + beta)[0] / R)
    d = 0.04
    ca = wmrdyn.CastorWheel((x, y), alpha, R, d)
    n_b = np.array([-np.sin(alpha + beta), np.cos(alpha + beta)])
    np.testing.assert_allclose(ca.steering_rate_row(beta) @ xi, n_b @ v_p / d - xi[2])
    gamma = np.pi / 4
    sw = wmrdyn.SwedishWheel((x, y), alpha, R, gamma)
    rho = np.array([np.cos(alpha + gamma), np.sin(alpha + gamma)])
    np.testing.assert_allclose(sw.wheel_rate_row(), rows(x, y, alpha + gamma)[0] / (R * np.cos(gamma)))
    phi_dot = sw.wheel_rate_row() @ xi
    np.testing.assert_allclose(rho @ (v_p - R * phi_dot * e), 0.0, atol=1e-14)


CHASSIS = wmrdyn.RigidBody(9.0, 0.4, (0.07, -0.03))
OPTS = dict(wheel_mass=0.5, wheel_spin_inertia=0.004, wheel_yaw_inertia=0.002)


def test_10_2_matrices_and_types():
    dd = wmrdyn.DifferentialDrive(CHASSIS, 0.06, 0.2, **OPTS)
    car = wmrdyn.CarLike(CHASSIS, 0.06, 0.5, 0.2, **OPTS)
    assert (dd.type, wmrdyn.Mecanum(CHASSIS, 0.05, 0.2, 0.15).type, car.type) == ((2, 0), (3, 0), (1, 1))
    for robot, s in ((dd, None), (car, [0.3])):
        H, A, B = robot.wheel_rate_matrix(s), robot.constraint_matrix(s), robot.input_matrix(s)
        np.testing.assert_allclose(B, H[list(robot.driven_wheels)].T)
        Sig = robot.mobility_matrix(s)
        np.testing.assert_allclose(A @ Sig, 0.0, atol=1e-14)
        np.testing.assert_allclose(Sig.T @ Sig, np.eye(robot.degree_of_mobility), atol=1e-14)
        assert robot.degree_of_mobility == 3 - np.linalg.matrix_rank(A)


def test_10_3_composite_body():
    robot = wmrdyn.CarLike(CHASSIS, 0.06, 0.5, 0.2, **OPTS)
    points = np.array([w.position for w in robot.wheels])
    m = 9.0 + 4 * 0.5
    P = (9.0 * np.array([0.07, -0.03]) + 0.5 * points.sum(axis=0)) / m
    I = 0.4 + 9.0 * np.sum((np.array([0.07, -0.03]) - P) ** 2) + np.sum(0.5 * np.sum((points - P) ** 2, axis=1) + 0.002)
    np.testing.assert_allclose([robot.body.mass, *robot.body.centroid, robot.body.inertia], [m, *P, I])


def test_10_4_and_10_5_constrained_dynamics_and_power():
    robot = wmrdyn.CarLike(CHASSIS, 0.06, 0.5, 0.2, **OPTS)
    s, s_dot, w, tau = np.array([0.3]), np.array([0.8]), np.array([0.4, -0.1]), np.array([0.2, 0.1, -0.05])
    xi = 1.3 * robot.mobility_matrix(s)[:, 0]
    Iw = np.diag([wh.spin_inertia for wh in robot.wheels])
    H = robot.wheel_rate_matrix(s)
    h = 1e-6
    beta_dot = robot.linkage.jacobian(s) @ s_dot
    H_dot = (robot.wheel_rate_matrix(s + h * s_dot) - robot.wheel_rate_matrix(s - h * s_dot)) / (2 * h)
    D_w = robot.body.inertia_matrix() + H.T @ Iw @ H
    # the steering reaction: beta_ddot = (d^2 beta / ds^2)[s_dot, s_dot] at s_ddot = 0, by differences
    beta_ddot = (robot.linkage.jacobian(s + h * s_dot) - robot.linkage.jacobian(s - h * s_dot)) @ s_dot / (2 * h)
    I_yaw = np.array([wh.yaw_inertia for wh in robot.wheels if wh.kind == "steerable"])
    n_w = robot.body.nonlinear_forces(xi) + H.T @ Iw @ H_dot @ xi + np.array([0.0, 0.0, I_yaw @ beta_ddot])
    np.testing.assert_allclose(robot.inertia_matrix(s), D_w)
    np.testing.assert_allclose(robot.nonlinear_forces(xi, s, s_dot), n_w, atol=1e-9)
    A, A_dot = robot.constraint_matrix(s), robot.constraint_matrix_rate(s, s_dot)
    assert beta_dot.shape == (2,)
    f = robot.input_matrix(s) @ w + tau - n_w
    a = np.linalg.solve(D_w, f)
    lam = np.linalg.pinv(A @ np.linalg.solve(D_w, A.T)) @ (-A_dot @ xi - A @ a)
    xi_dot = a + np.linalg.solve(D_w, A.T @ lam)
    got = robot.forward_dynamics(xi, w, steering=s, steering_rates=s_dot, tau=tau)
    np.testing.assert_allclose(got, xi_dot, atol=1e-8)
    np.testing.assert_allclose(robot.constraint_forces(xi, w, steering=s, steering_rates=s_dot, tau=tau), lam, atol=1e-7)
    np.testing.assert_allclose(A @ got + A_dot @ xi, 0.0, atol=1e-12)
    # dT/dt = xi^T D_w xi_dot + xi^T H^T I_w H_dot xi + sum_i I_yaw (r_dot beta_dot + r beta_ddot + beta_dot beta_ddot)
    #       = w . phi_dot_d + xi . tau + sum_i tau_steer,i beta_dot_i,  tau_steer,i = I_yaw (r_dot + beta_ddot_i)
    r, r_dot = xi[2], got[2]
    dT = xi @ D_w @ got + xi @ H.T @ Iw @ H_dot @ xi + I_yaw @ (r_dot * beta_dot + r * beta_ddot + beta_dot * beta_ddot)
    phi_d = robot.wheel_rates(xi, s)[list(robot.driven_wheels)]
    steering_power = (I_yaw * (r_dot + beta_ddot)) @ beta_dot
    np.testing.assert_allclose(dT, w @ phi_d + xi @ tau + steering_power, rtol=1e-7)
    T0 = 0.5 * xi @ robot.body.inertia_matrix() @ xi + 0.5 * np.sum(np.diag(Iw) * (H @ xi) ** 2)
    np.testing.assert_allclose(robot.kinetic_energy(xi, s), T0)
    np.testing.assert_allclose(robot.kinetic_energy(xi, s, s_dot), T0 + I_yaw @ (r * beta_dot + 0.5 * beta_dot**2))


@pytest.mark.parametrize("preset", ["differential-drive", "mecanum"])
def test_10_6_mobility_coordinates(preset):
    robot = (
        wmrdyn.DifferentialDrive(CHASSIS, 0.06, 0.2, **OPTS)
        if preset == "differential-drive"
        else wmrdyn.Mecanum(CHASSIS, 0.05, 0.2, 0.15, **OPTS)
    )
    S, M_r, G = reduced_dynamics(robot)
    D_w = robot.inertia_matrix()
    np.testing.assert_allclose(M_r, S.T @ D_w @ S)
    np.testing.assert_allclose(G, S.T @ robot.input_matrix())
    z = np.linspace(0.4, -0.9, S.shape[1])
    w = np.linspace(0.3, -0.2, robot.n_inputs)
    f = robot.input_matrix() @ w - robot.body.nonlinear_forces(S @ z)
    z_dot = np.linalg.solve(M_r, S.T @ f)
    np.testing.assert_allclose(robot.forward_dynamics(S @ z, w), S @ z_dot, atol=1e-12)


def test_10_7_differential_drive_and_mecanum():
    R, L, Is = 0.06, 0.2, 0.004
    robot = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(9.0, 0.4, (0.07, 0.0)), R, L, wheel_mass=0.5, wheel_spin_inertia=Is)
    assert robot.body.y_bc == 0.0
    m, d, I_bz = float(robot.body.mass), float(robot.body.x_bc), float(robot.body.inertia_about_body)
    u, r, wL, wR = 0.7, -1.2, 0.3, 0.45
    ud, _, rd = robot.forward_dynamics([u, 0.0, r], [wL, wR])
    np.testing.assert_allclose((m + 2 * Is / R**2) * ud - m * d * r**2, (wL + wR) / R)
    np.testing.assert_allclose((I_bz + 2 * L**2 * Is / R**2) * rd + m * d * u * r, L * (wR - wL) / R)
    np.testing.assert_allclose(R * robot.wheel_rates([u, 0.0, r]), [u - L * r, u + L * r])
    R, a, b = 0.05, 0.2, 0.15
    mec = wmrdyn.Mecanum(CHASSIS, R, a, b)
    u, v, r = 0.4, -0.3, 0.9
    l = a + b
    np.testing.assert_allclose(R * mec.wheel_rates([u, v, r]), [u - v - l * r, u + v + l * r, u + v - l * r, u - v + l * r])
