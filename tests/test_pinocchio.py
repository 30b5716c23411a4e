"""Pinocchio oracle: a JointModelPlanar body gives D through crba and n through nonLinearEffects."""

import numpy as np
import pytest

import wmrdyn

pin = pytest.importorskip("pinocchio")


def planar_model(mass, inertia, centroid):
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "base")
    # The lever (x_bc, y_bc, 0) and the inertia about the centroid; only its zz entry matters in the plane.
    lever = np.array([centroid[0], centroid[1], 0.0])
    model.appendBodyToJoint(joint, pin.Inertia(mass, lever, np.diag([1.0, 1.0, inertia])), pin.SE3.Identity())
    model.gravity.setZero()
    return model, model.createData()


def test_random_cases_match_crba_and_nonlinear_effects():
    rng = np.random.default_rng(2026)
    for _ in range(200):
        m, I = rng.uniform(0.1, 50), rng.uniform(0.01, 10)
        P = rng.uniform(-1, 1, 2)
        body = wmrdyn.RigidBody(m, I, P)
        model, data = planar_model(m, I, P)
        psi = rng.uniform(-np.pi, np.pi)
        q = np.array([rng.normal(), rng.normal(), np.cos(psi), np.sin(psi)])
        xi = rng.normal(scale=3.0, size=3)  # Pinocchio's planar velocity is (vx, vy, wz) in the joint frame
        tau = rng.normal(scale=10.0, size=3)
        D_pin = pin.crba(model, data, q)
        D_pin = np.triu(D_pin) + np.triu(D_pin, 1).T  # crba fills the upper triangle
        np.testing.assert_allclose(body.inertia_matrix(), D_pin, rtol=0, atol=1e-12)
        np.testing.assert_allclose(body.nonlinear_forces(xi), pin.nonLinearEffects(model, data, q, xi), rtol=0, atol=1e-12)
        np.testing.assert_allclose(body.forward_dynamics(xi, tau), pin.aba(model, data, q, xi, tau), rtol=1e-10, atol=1e-10)
        np.testing.assert_allclose(body.inverse_dynamics(xi, tau), pin.rnea(model, data, q, xi, tau), rtol=0, atol=1e-11)
