"""Kinematics: J(psi) orthogonal, J_dot its derivative, pose_rate and its inverse, batching."""

import numpy as np
import pytest

import wmrdyn


def test_J_is_a_rotation_about_z():
    psi = np.linspace(-7, 7, 29)
    J = wmrdyn.body_to_world(psi)
    assert J.shape == (29, 3, 3)
    np.testing.assert_allclose(J @ np.swapaxes(J, -1, -2), np.broadcast_to(np.eye(3), J.shape), atol=1e-15)
    np.testing.assert_allclose(np.linalg.det(J), 1.0)
    # X_B expressed in I points at heading psi
    np.testing.assert_allclose(J[:, :2, 0], np.stack([np.cos(psi), np.sin(psi)], -1))


def test_J_dot_is_the_time_derivative():
    psi, r, h = 0.3, -1.7, 1e-6
    fd = (wmrdyn.body_to_world(psi + r * h) - wmrdyn.body_to_world(psi - r * h)) / (2 * h)
    np.testing.assert_allclose(wmrdyn.body_to_world_rate(psi, r), fd, atol=1e-9)


def test_pose_rate_is_J_xi_and_inverts():
    rng = np.random.default_rng(3)
    eta, xi = rng.normal(size=(2, 10, 3))
    eta_dot = wmrdyn.pose_rate(eta, xi)
    np.testing.assert_allclose(eta_dot, np.einsum("nij,nj->ni", wmrdyn.body_to_world(eta[:, 2]), xi), atol=1e-15)
    np.testing.assert_allclose(wmrdyn.world_to_body_velocity(eta, eta_dot), xi, atol=1e-15)


def test_bad_input():
    with pytest.raises(ValueError, match="psi: expected finite"):
        wmrdyn.body_to_world(np.nan)
    with pytest.raises(ValueError, match="eta"):
        wmrdyn.pose_rate([0, 0], [0, 0, 0])
