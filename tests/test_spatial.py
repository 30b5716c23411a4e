"""SpatialRigidBody: Pinocchio's free flyer, its own identities, and its planar restriction RigidBody.

Pinocchio is the independent reference: a JointModelFreeFlyer whose body carries pin.Inertia(m, P, I_C)
(P the lever from the joint frame to C, I_C about C), gravity zero. Its velocity is (linear, angular)
in the local (joint) frame and its acceleration the derivative of those local components, which is
exactly nu = (u, v, w, p, q, r) and nu_dot with B at the joint: no convention change was needed.
"""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from wmrdyn import RigidBody, SpatialRigidBody

pin = pytest.importorskip("pinocchio")


def random_inertia(rng, shape=()):
    """A physical centroidal tensor: I_C = tr(Sigma) 1 - Sigma for a random second-moment matrix Sigma > 0."""
    B = rng.normal(size=shape + (3, 3))
    sigma = B @ np.swapaxes(B, -1, -2) + 0.05 * np.eye(3)
    return np.trace(sigma, axis1=-2, axis2=-1)[..., None, None] * np.eye(3) - sigma


def random_body(rng, shape=()):
    return SpatialRigidBody(rng.uniform(0.2, 20.0, shape), random_inertia(rng, shape), rng.normal(size=shape + (3,)))


def free_flyer(body: SpatialRigidBody):
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelFreeFlyer(), pin.SE3.Identity(), "body")
    model.appendBodyToJoint(joint, pin.Inertia(float(body.mass), body.centroid, body.inertia), pin.SE3.Identity())
    model.gravity = pin.Motion.Zero()
    return model, model.createData()


def random_configuration(rng):
    quaternion = rng.normal(size=4)
    return np.concatenate([rng.normal(size=3), quaternion / np.linalg.norm(quaternion)])


def close(actual, desired):
    scale = max(1.0, float(np.max(np.abs(desired))))
    np.testing.assert_allclose(actual, desired, rtol=1e-12, atol=1e-12 * scale)


# -- against Pinocchio ----------------------------------------------------------------------------


@pytest.mark.parametrize("seed", range(20))
def test_against_pinocchio_free_flyer(seed):
    rng = np.random.default_rng(seed)
    body = random_body(rng)
    model, data = free_flyer(body)
    q, nu, tau = random_configuration(rng), rng.normal(size=6) * 3, rng.normal(size=6) * 10

    M = pin.crba(model, data, q)
    M = np.triu(M) + np.triu(M, 1).T  # crba fills the upper triangle
    close(body.mass_matrix(), M)
    close(body.nonlinear_forces(nu), pin.nonLinearEffects(model, data, q, nu))
    nu_dot = body.forward_dynamics(nu, tau)
    close(body.inverse_dynamics(nu, nu_dot), pin.rnea(model, data, q, nu, nu_dot))
    close(nu_dot, pin.aba(model, data, q, nu, tau))
    # Pinocchio's C(q, v) v (computeCoriolisMatrix) is n too, though its matrix differs from Kirchhoff's C
    C_pin = pin.computeCoriolisMatrix(model, data, q, nu)
    close(body.coriolis_matrix(nu) @ nu, C_pin @ nu)


# -- its own identities ---------------------------------------------------------------------------

vectors = st.lists(st.floats(-5, 5), min_size=6, max_size=6).map(np.array)


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), nu=vectors, tau=vectors)
def test_forward_and_inverse_dynamics_are_inverse(seed, nu, tau):
    body = random_body(np.random.default_rng(seed))
    close(body.inverse_dynamics(nu, body.forward_dynamics(nu, tau)), tau)
    b = tau
    close(body.solve_mass_matrix(b), np.linalg.solve(body.mass_matrix(), b))


@settings(max_examples=40, deadline=None)
@given(seed=st.integers(0, 2**32 - 1), nu=vectors, tau=vectors)
def test_power_principle(seed, nu, tau):
    body = random_body(np.random.default_rng(seed))
    n = body.nonlinear_forces(nu)
    scale = np.linalg.norm(nu) * np.linalg.norm(n)
    assert abs(nu @ n) <= 1e-12 * max(scale, 1.0)
    C = body.coriolis_matrix(nu)
    np.testing.assert_allclose(C, -C.T, atol=0)
    close(C @ nu, n)
    # dT/dt = nu^T M nu_dot = nu^T tau along the dynamics
    nu_dot = body.forward_dynamics(nu, tau)
    dT = nu @ body.mass_matrix() @ nu_dot
    assert abs(dT - body.power(nu, tau)) <= 1e-11 * max(1.0, abs(nu) @ abs(tau))
    assert np.isclose(body.kinetic_energy(nu), 0.5 * nu @ body.mass_matrix() @ nu, rtol=1e-13)
    close(body.momentum(nu), body.mass_matrix() @ nu)


def test_mass_matrix_blocks_and_parallel_axis():
    rng = np.random.default_rng(3)
    body = random_body(rng)
    M, m, P, I_C = body.mass_matrix(), body.mass, body.centroid, body.inertia
    np.testing.assert_array_equal(M, M.T)
    assert np.all(np.linalg.eigvalsh(M) > 0)
    close(body.inertia_about_body, I_C + m * (P @ P * np.eye(3) - np.outer(P, P)))
    close(M[3:, :3], m * np.array([[0, -P[2], P[1]], [P[2], 0, -P[0]], [-P[1], P[0], 0]]))


def test_batched_parameters_and_states():
    rng = np.random.default_rng(4)
    body = random_body(rng, (5,))
    nu, tau = rng.normal(size=(7, 5, 6)), rng.normal(size=(7, 5, 6))
    assert body.batch_shape == (5,)
    assert body.mass_matrix().shape == (5, 6, 6)
    nu_dot = body.forward_dynamics(nu, tau)
    assert nu_dot.shape == (7, 5, 6)
    for k in range(5):
        single = SpatialRigidBody(body.mass[k], body.inertia[k], body.centroid[k])
        np.testing.assert_allclose(nu_dot[:, k], single.forward_dynamics(nu[:, k], tau[:, k]), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(body.nonlinear_forces(nu)[:, k], single.nonlinear_forces(nu[:, k]), rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(body.kinetic_energy(nu)[:, k], single.kinetic_energy(nu[:, k]), rtol=1e-13)
    # one body, many states
    one = random_body(rng)
    assert one.forward_dynamics(nu, tau).shape == (7, 5, 6)
    assert one.coriolis_matrix(nu).shape == (7, 5, 6, 6)


# -- the planar restriction -----------------------------------------------------------------------


def test_planar_restriction_equals_RigidBody():
    # Arbitrary z_bc and products of inertia: they load only F_z, M_x, M_y.
    rng = np.random.default_rng(5)
    body = random_body(rng, (50,))
    planar = body.planar()
    assert isinstance(planar, RigidBody)
    np.testing.assert_array_equal(planar.mass, body.mass)
    np.testing.assert_array_equal(planar.inertia, body.inertia[:, 2, 2])
    np.testing.assert_array_equal(planar.centroid, body.centroid[:, :2])

    rows = [0, 1, 5]
    # D: the same entries, formed by the same operations: equal bit for bit.
    np.testing.assert_array_equal(body.mass_matrix()[:, rows][:, :, rows], planar.inertia_matrix())
    xi, xi_dot = rng.normal(size=(50, 3)), rng.normal(size=(50, 3))
    nu, nu_dot = np.zeros((50, 6)), np.zeros((50, 6))
    nu[:, rows], nu_dot[:, rows] = xi, xi_dot
    # n: algebraically identical (proved symbolically in test_symbolic.py), evaluated in another order
    np.testing.assert_allclose(body.nonlinear_forces(nu)[:, rows], planar.nonlinear_forces(xi), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(body.inverse_dynamics(nu, nu_dot)[:, rows], planar.inverse_dynamics(xi, xi_dot), rtol=1e-14, atol=1e-13)
    np.testing.assert_allclose(body.kinetic_energy(nu), planar.kinetic_energy(xi), rtol=1e-14)


# -- validation -----------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(mass=0.0), "mass"),
        (dict(mass=-1.0), "mass"),
        (dict(inertia=np.eye(2)), r"inertia: expected an array of shape \(\.\.\., 3, 3\)"),
        (dict(inertia=[[1, 0.5, 0], [0, 1, 0], [0, 0, 1]]), "inertia: expected a symmetric"),
        (dict(inertia=np.diag([1.0, -1.0, 1.0])), "inertia: expected a positive definite"),
        (dict(inertia=np.diag([1.0, np.nan, 1.0])), "inertia: expected finite"),
        (dict(centroid=(0.0, 0.0)), "centroid"),
        (dict(mass=np.ones(3), centroid=np.zeros((4, 3))), "do not broadcast"),
    ],
)
def test_invalid_parameters_name_the_field(kwargs, match):
    args = dict(mass=1.0, inertia=np.eye(3), centroid=(0.1, 0.0, 0.2)) | kwargs
    with pytest.raises(ValueError, match=match):
        SpatialRigidBody(**args)


def test_invalid_states_name_the_field():
    body = SpatialRigidBody(1.0, np.eye(3))
    with pytest.raises(ValueError, match="nu"):
        body.nonlinear_forces([1.0, 2.0, 3.0])
    with pytest.raises(ValueError, match="tau"):
        body.forward_dynamics(np.zeros(6), [np.inf] * 6)
    with pytest.raises(ValueError, match="nu_dot"):
        body.inverse_dynamics(np.zeros(6), np.zeros(5))


def test_immutable():
    body = SpatialRigidBody(1.0, np.eye(3), (0.1, 0.2, 0.3))
    with pytest.raises(ValueError):
        body.inertia[0, 0] = 5.0
    with pytest.raises(AttributeError):
        body.mass = 2.0
    assert "SpatialRigidBody(mass=1.0" in repr(body)
