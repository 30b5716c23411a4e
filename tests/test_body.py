"""RigidBody: the matrices of equations.md, the power principle, forward/inverse dynamics, batching."""

import numpy as np
import pytest
from hypothesis import given, settings

import wmrdyn
from strategies import angles, bodies, forces, vectors

PROPS = settings(max_examples=60, deadline=None)


def lecture_D(m, I, xb, yb):
    # equations.md, "Matrix form (lecture eq. 7-8)", typed in by hand
    return np.array([[m, 0, -m * yb], [0, m, m * xb], [-m * yb, m * xb, I + m * (xb**2 + yb**2)]])


def lecture_n(m, xb, yb, xi):
    u, v, r = xi
    return np.array([-m * r * (v + xb * r), m * r * (u - yb * r), m * r * (xb * u + yb * v)])


def lecture_newton_euler(m, I, xb, yb, xi, xi_dot):
    # equations.md, "Newton-Euler equations": F = m a_C, M_z = I_cz r_dot + m (x_bc a_cy - y_bc a_cx)
    u, v, r = xi
    ud, vd, rd = xi_dot
    acx = ud - v * r - xb * r**2 - yb * rd
    acy = vd + u * r - yb * r**2 + xb * rd
    return np.array([m * acx, m * acy, I * rd + m * (xb * acy - yb * acx)])


def test_lecture_robot_matrices():
    body = wmrdyn.RigidBody(12.0, 0.7, (0.15, -0.08))
    np.testing.assert_allclose(body.inertia_matrix(), lecture_D(12.0, 0.7, 0.15, -0.08), rtol=0, atol=1e-15)
    xi = np.array([0.8, -0.3, 2.0])
    np.testing.assert_allclose(body.nonlinear_forces(xi), lecture_n(12.0, 0.15, -0.08, xi), rtol=0, atol=1e-14)


@PROPS
@given(bodies(), vectors(), vectors())
def test_matrix_form_equals_newton_euler_equations(body, xi, xi_dot):
    m, I, (xb, yb) = float(body.mass), float(body.inertia), body.centroid
    expected = lecture_newton_euler(m, I, xb, yb, xi, xi_dot)
    np.testing.assert_allclose(body.inverse_dynamics(xi, xi_dot), expected, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(lecture_D(m, I, xb, yb) @ xi_dot + lecture_n(m, xb, yb, xi), expected, rtol=1e-12, atol=1e-9)


@PROPS
@given(bodies(), vectors())
def test_n_does_no_work(body, xi):
    n = body.nonlinear_forces(xi)
    assert abs(xi @ n) <= 1e-12 * (1 + np.abs(xi) @ np.abs(n))
    np.testing.assert_allclose(body.coriolis_matrix(xi) @ xi, n, atol=1e-12)
    C = body.coriolis_matrix(xi)
    np.testing.assert_array_equal(C, -C.T)


@PROPS
@given(bodies())
def test_D_symmetric_positive_definite_with_schur_complement_I(body):
    D = body.inertia_matrix()
    np.testing.assert_array_equal(D, D.T)
    assert np.all(np.linalg.eigvalsh(D) > 0)
    schur = D[2, 2] - D[2, :2] @ np.linalg.solve(D[:2, :2], D[:2, 2])
    np.testing.assert_allclose(schur, body.inertia, rtol=1e-9)


@PROPS
@given(bodies(), vectors(), vectors(forces))
def test_inverse_of_forward_dynamics_is_identity(body, xi, tau):
    xi_dot = body.forward_dynamics(xi, tau)
    np.testing.assert_allclose(body.inverse_dynamics(xi, xi_dot), tau, rtol=1e-10, atol=1e-9)
    # the closed-form solve against a general linear solver
    np.testing.assert_allclose(xi_dot, np.linalg.solve(body.inertia_matrix(), tau - body.nonlinear_forces(xi)), rtol=1e-8, atol=1e-8)


@PROPS
@given(bodies(), vectors(), vectors())
def test_centroid_acceleration_parts(body, xi, xi_dot):
    (xb, yb), (u, v, r), (ud, vd, rd) = body.centroid, xi, xi_dot
    parts = body.centroid_acceleration_terms(xi, xi_dot)
    np.testing.assert_allclose(parts.slip, [ud, vd])
    np.testing.assert_allclose(parts.tangential, np.cross([0, 0, rd], [xb, yb, 0])[:2], atol=1e-15)
    np.testing.assert_allclose(parts.coriolis, np.cross([0, 0, r], [u, v, 0])[:2], atol=1e-15)
    np.testing.assert_allclose(parts.centripetal, np.cross([0, 0, r], np.cross([0, 0, r], [xb, yb, 0]))[:2], atol=1e-12)
    a = body.centroid_acceleration(xi, xi_dot)
    np.testing.assert_allclose(a, [ud - v * r - xb * r**2 - yb * rd, vd + u * r - yb * r**2 + xb * rd], atol=1e-12)
    # Newton's equation: F = m a_C
    np.testing.assert_allclose(body.inverse_dynamics(xi, xi_dot)[:2], body.mass * a, rtol=1e-12, atol=1e-9)


def test_centroid_acceleration_is_second_derivative_of_centroid_position():
    # Independent check by finite differences of P_C = P_B + R(psi) P along a smooth motion.
    body = wmrdyn.RigidBody(3.0, 0.4, (0.3, -0.2))
    t0, h = 0.7, 1e-4

    def pose(t):  # a smooth pose history of B in I
        return np.array([np.sin(t), 0.5 * t**2, 0.3 * t + 0.2 * np.cos(2 * t)])

    def centroid(t):
        x, y, psi = pose(t)
        return np.array([x, y]) + wmrdyn.body_to_world(psi)[:2, :2] @ body.centroid

    def eta_dot(t):
        return (pose(t + h) - pose(t - h)) / (2 * h)

    xi = lambda t: wmrdyn.world_to_body_velocity(pose(t), eta_dot(t))
    xi_dot = (xi(t0 + h) - xi(t0 - h)) / (2 * h)
    a_world = (centroid(t0 + h) - 2 * centroid(t0) + centroid(t0 - h)) / h**2
    R = wmrdyn.body_to_world(pose(t0)[2])[:2, :2]
    np.testing.assert_allclose(body.centroid_acceleration(xi(t0), xi_dot), R.T @ a_world, atol=1e-5)


@PROPS
@given(bodies(), vectors(), vectors(forces))
def test_energy_and_power(body, xi, tau):
    T = body.kinetic_energy(xi)
    np.testing.assert_allclose(T, 0.5 * xi @ body.inertia_matrix() @ xi, rtol=1e-12, atol=1e-12)
    # dT/dt = xi^T D xi_dot = xi^T (tau - n) = xi^T tau
    xi_dot = body.forward_dynamics(xi, tau)
    np.testing.assert_allclose(xi @ body.inertia_matrix() @ xi_dot, body.power(xi, tau), rtol=1e-8, atol=1e-8)


@PROPS
@given(bodies(), vectors(), vectors(), vectors(forces), angles)
def test_inertial_form_matches_differentiating_J_xi(body, eta, xi, tau, psi):
    eta = np.array([eta[0], eta[1], psi])
    J = wmrdyn.body_to_world(psi)
    eta_dot = J @ xi
    # eta_ddot = d/dt (J xi) = J xi_dot + J_dot xi
    expected = J @ body.forward_dynamics(xi, tau) + wmrdyn.body_to_world_rate(psi, xi[2]) @ xi
    np.testing.assert_allclose(body.inertial_forward_dynamics(eta, eta_dot, tau), expected, rtol=1e-9, atol=1e-9)
    M = body.inertial_mass_matrix(psi)
    C = body.inertial_coriolis_matrix(psi, eta_dot[2])
    np.testing.assert_allclose(M @ expected + C @ eta_dot, J @ tau, rtol=1e-9, atol=1e-8)
    np.testing.assert_allclose(M, M.T, atol=1e-12)


def test_inertial_form_M_dot_minus_2C_is_skew():
    # The standard passivity property of the inertial-frame form, by finite differences of M(psi).
    body = wmrdyn.RigidBody(5.0, 0.3, (0.2, 0.1))
    psi, r, h = 0.4, 1.3, 1e-6
    M_dot = (body.inertial_mass_matrix(psi + h * r) - body.inertial_mass_matrix(psi - h * r)) / (2 * h)
    S = M_dot - 2 * body.inertial_coriolis_matrix(psi, r)
    np.testing.assert_allclose(S, -S.T, atol=1e-7)


def test_batched_calls_equal_loop_of_single_calls():
    rng = np.random.default_rng(0)
    N = 7
    masses, inertias = rng.uniform(1, 20, N), rng.uniform(0.1, 3, N)
    centroids = rng.uniform(-0.5, 0.5, (N, 2))
    batch = wmrdyn.RigidBody(masses, inertias, centroids)
    xi, tau, xi_dot = rng.normal(size=(3, N, 3))
    psi = rng.normal(size=N)
    singles = [wmrdyn.RigidBody(masses[i], inertias[i], centroids[i]) for i in range(N)]
    for name, args in [
        ("inertia_matrix", ()),
        ("nonlinear_forces", (xi,)),
        ("forward_dynamics", (xi, tau)),
        ("inverse_dynamics", (xi, xi_dot)),
        ("centroid_acceleration", (xi, xi_dot)),
        ("kinetic_energy", (xi,)),
        ("power", (xi, tau)),
        ("inertial_mass_matrix", (psi,)),
    ]:
        got = getattr(batch, name)(*args)
        loop = np.stack([getattr(b, name)(*(a[i] for a in args)) for i, b in enumerate(singles)])
        np.testing.assert_allclose(got, loop, rtol=1e-14, atol=1e-14, err_msg=name)


def test_parameters_broadcast_against_states():
    body = wmrdyn.RigidBody(12.0, 0.7, (0.15, -0.08))
    xi = np.random.default_rng(1).normal(size=(4, 5, 3))
    out = body.forward_dynamics(xi, np.zeros(3))
    assert out.shape == (4, 5, 3)
    np.testing.assert_allclose(out[2, 3], body.forward_dynamics(xi[2, 3], np.zeros(3)))


def test_special_case_centroid_at_B():
    body = wmrdyn.RigidBody(4.0, 0.5, (0.0, 0.0))
    xi, xi_dot = np.array([1.0, 2.0, 3.0]), np.array([0.1, 0.2, 0.3])
    u, v, r = xi
    ud, vd, rd = xi_dot
    np.testing.assert_allclose(body.inverse_dynamics(xi, xi_dot), [4 * (ud - v * r), 4 * (vd + u * r), 0.5 * rd])


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(mass=0.0, inertia=1.0, centroid=(0, 0)), "mass"),
        (dict(mass=-2.0, inertia=1.0, centroid=(0, 0)), "mass"),
        (dict(mass=np.nan, inertia=1.0, centroid=(0, 0)), "mass"),
        (dict(mass=1.0, inertia=0.0, centroid=(0, 0)), "inertia"),
        (dict(mass=1.0, inertia=np.inf, centroid=(0, 0)), "inertia"),
        (dict(mass=1.0, inertia=1.0, centroid=(0, 0, 0)), "centroid"),
        (dict(mass=1.0, inertia=1.0, centroid=(np.nan, 0)), "centroid"),
        (dict(mass="heavy", inertia=1.0, centroid=(0, 0)), "mass"),
        (dict(mass=[1.0, 2.0], inertia=[1.0, 2.0, 3.0], centroid=(0, 0)), "mass, inertia"),
    ],
)
def test_bad_parameters_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=field):
        wmrdyn.RigidBody(**kwargs)


def test_bad_states_name_the_argument():
    body = wmrdyn.RigidBody(1.0, 1.0)
    with pytest.raises(ValueError, match=r"xi: expected an array of shape \(\.\.\., 3\)"):
        body.nonlinear_forces([1.0, 2.0])
    with pytest.raises(ValueError, match="tau: expected finite"):
        body.forward_dynamics([0, 0, 0], [0, np.nan, 0])


def test_immutable():
    body = wmrdyn.RigidBody(1.0, 1.0, (0.1, 0.2))
    with pytest.raises(AttributeError):
        body.mass = 2.0
    with pytest.raises(ValueError):
        body.centroid[0] = 5.0
