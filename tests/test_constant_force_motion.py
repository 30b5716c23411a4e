"""constant_force_motion: the near-exact reference under a constant body-frame tau."""

import numpy as np
import pytest

import wmrdyn
from wmrdyn.model.closed_form import constant_force_motion, torque_free_motion

BODY = wmrdyn.RigidBody(12.0, 0.7, (0.15, -0.08))
XI0 = np.array([0.8, -0.3, 2.0])


def test_without_force_it_is_torque_free_motion():
    t = np.linspace(0, 10, 41)
    a = constant_force_motion(BODY, t, (0.3, -1.0, 0.4), XI0, (0.0, 0.0, 0.0))
    b = torque_free_motion(BODY, t, (0.3, -1.0, 0.4), XI0)
    np.testing.assert_allclose(a[0], b[0], atol=1e-14)
    np.testing.assert_allclose(a[1], b[1], atol=1e-14)


@pytest.mark.parametrize("tau", [(1.0, 0.5, 0.2), (-2.0, 1.0, -0.5), (0.0, 3.0, 1.0)])
def test_agrees_with_rk45_in_the_body_state(tau):
    run = wmrdyn.simulate(BODY, duration=10.0, dt=0.1, pose=(0.3, -1.0, 0.4), velocity=XI0, tau=tau, method="rk45",
                          rtol=1e-13, atol=1e-14, coordinates="body")  # fmt: skip
    pose, xi = constant_force_motion(BODY, run.t, (0.3, -1.0, 0.4), XI0, tau)
    np.testing.assert_allclose(pose, run.pose, atol=2e-11)
    np.testing.assert_allclose(xi, run.velocity, atol=2e-11)


def test_satisfies_the_equations_of_motion():
    # D xi_dot + n(xi) = tau and eta_dot = J(psi) xi, by central differences of the returned motion
    tau = np.array([1.0, 0.5, 0.2])
    t = np.linspace(1.0, 9.0, 9)
    eps = 1e-5
    pose, xi = constant_force_motion(BODY, t, (0, 0, 0), XI0, tau)
    p_plus, xi_plus = constant_force_motion(BODY, t + eps, (0, 0, 0), XI0, tau)
    p_minus, xi_minus = constant_force_motion(BODY, t - eps, (0, 0, 0), XI0, tau)
    xi_dot = (xi_plus - xi_minus) / (2 * eps)
    np.testing.assert_allclose(BODY.inverse_dynamics(xi, xi_dot), np.broadcast_to(tau, xi.shape), atol=1e-7)
    np.testing.assert_allclose((p_plus - p_minus) / (2 * eps), wmrdyn.pose_rate(pose, xi), atol=1e-8)


def test_bad_times():
    with pytest.raises(ValueError, match="t"):
        constant_force_motion(BODY, [1.0, 0.5], (0, 0, 0), XI0, (1, 0, 0))
    with pytest.raises(ValueError, match="tau"):
        constant_force_motion(BODY, [1.0], (0, 0, 0), XI0, (1, 0))
