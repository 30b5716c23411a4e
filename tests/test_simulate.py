"""Simulation against the closed-form torque-free motion and the power balance."""

import numpy as np
import pytest

import wmrdyn

LECTURE = dict(mass=12.0, inertia=0.7, centroid=(0.15, -0.08))
XI0 = (0.8, -0.3, 2.0)


@pytest.fixture(scope="module")
def body():
    return wmrdyn.RigidBody(**LECTURE)


def position_error(traj, body, pose0=(0.0, 0.0, 0.0)):
    exact_pose, _ = wmrdyn.torque_free_motion(body, traj.t, pose0, XI0)
    return np.max(np.linalg.norm(traj.pose[:, :2] - exact_pose[:, :2], axis=1))


def test_rk4_torque_free_matches_closed_form(body):
    traj = wmrdyn.simulate(body, duration=10.0, dt=1e-3, velocity=XI0, method="rk4")
    assert position_error(traj, body) < 1e-9
    exact_pose, exact_xi = wmrdyn.torque_free_motion(body, traj.t, (0, 0, 0), XI0)
    np.testing.assert_allclose(traj.pose[:, 2], exact_pose[:, 2], atol=1e-9)
    np.testing.assert_allclose(traj.velocity, exact_xi, atol=1e-9)
    # T is conserved
    np.testing.assert_allclose(traj.kinetic_energy, traj.kinetic_energy[0], rtol=1e-10)


def test_closed_form_from_a_turned_start(body):
    pose0 = (1.0, -2.0, 0.7)
    traj = wmrdyn.simulate(body, duration=3.0, dt=1e-3, pose=pose0, velocity=XI0)
    assert position_error(traj, body, pose0) < 1e-9


def test_rk45_torque_free_matches_closed_form(body):
    traj = wmrdyn.simulate(body, duration=10.0, dt=1e-2, velocity=XI0, method="rk45", rtol=1e-10, atol=1e-12)
    assert position_error(traj, body) < 1e-7


def test_euler_converges_at_first_order(body):
    # In the lecture's body-frame state; in centroidal coordinates torque-free motion is exact even for Euler.
    errors = [
        position_error(wmrdyn.simulate(body, duration=2.0, dt=dt, velocity=XI0, method="euler", coordinates="body"), body)
        for dt in (4e-3, 2e-3, 1e-3)
    ]
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 2.0, rtol=0.05)


def test_rk4_converges_at_fourth_order(body):
    errors = [position_error(wmrdyn.simulate(body, duration=2.0, dt=dt, velocity=XI0, coordinates="body"), body) for dt in (4e-2, 2e-2)]
    assert 14 < errors[0] / errors[1] < 18


def test_power_balance_along_a_forced_trajectory(body):
    # dT/dt = xi^T tau: the change of T equals the work of tau (trapezoid rule on the RK4 samples).
    residuals = []
    for dt in (1e-3, 5e-4):
        traj = wmrdyn.simulate(body, duration=10.0, dt=dt, velocity=XI0, tau=(1.0, 0.0, 0.2))
        dT = traj.kinetic_energy[-1] - traj.kinetic_energy[0]
        residuals.append((dT - traj.work[-1]) / dT)
    assert abs(residuals[-1]) < 1e-8
    # what is left is the trapezoid rule's own O(dt^2) error, not the model's
    assert 3.8 < residuals[0] / residuals[1] < 4.2


def test_tabulated_and_callable_inputs_agree(body):
    times = np.array([0.0, 1.0, 2.0])
    values = np.array([[1.0, 0.0, 0.0], [0.0, 2.0, 0.5], [0.0, 0.0, -1.0]])
    table = wmrdyn.simulate(body, duration=2.0, dt=1e-3, velocity=XI0, tau=(times, values))

    def tau(t, pose, velocity):
        return np.array([np.interp(t, times, values[:, j]) for j in range(3)])

    call = wmrdyn.simulate(body, duration=2.0, dt=1e-3, velocity=XI0, tau=tau)
    np.testing.assert_allclose(table.pose, call.pose, rtol=0, atol=1e-13)
    np.testing.assert_allclose(table.tau[[0, 1000, 2000]], values)


def test_state_feedback_callable_sees_pose_and_velocity(body):
    # A damping law tau = -k xi removes energy: T must decay monotonically.
    traj = wmrdyn.simulate(body, duration=2.0, dt=1e-3, velocity=XI0, tau=lambda t, pose, xi: -2.0 * xi)
    assert np.all(np.diff(traj.kinetic_energy) < 0)
    np.testing.assert_allclose(traj.tau, -2.0 * traj.velocity)


def test_time_grid_ends_at_duration():
    t = wmrdyn.simulate(wmrdyn.RigidBody(1, 1), duration=1.0, dt=0.3).t
    np.testing.assert_allclose(t, [0, 0.3, 0.6, 0.9, 1.0])
    assert len(wmrdyn.simulate(wmrdyn.RigidBody(1, 1), duration=10.0, dt=1e-3).t) == 10001


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(duration=-1.0, dt=1e-3), "duration"),
        (dict(duration=1.0, dt=0.0), "dt"),
        (dict(duration=1.0, dt=2.0), "dt"),
        (dict(duration=1.0, dt=0.1, pose=(0, 0)), "pose"),
        (dict(duration=1.0, dt=0.1, velocity=(np.nan, 0, 0)), "velocity"),
        (dict(duration=1.0, dt=0.1, tau=(1, 2)), "tau"),
        (dict(duration=1.0, dt=0.1, tau=lambda t, p, v: np.zeros(2)), "tau"),
        (dict(duration=1.0, dt=0.1, method="leapfrog"), "method"),
        (dict(duration=1.0, dt=0.1, method="rk4", rtol=1e-6), "rk4"),
    ],
)
def test_bad_arguments(kwargs, message):
    with pytest.raises(ValueError, match=message):
        wmrdyn.simulate(wmrdyn.RigidBody(1.0, 1.0), **kwargs)


def test_model_must_be_one_rigid_body():
    with pytest.raises(TypeError, match="model"):
        wmrdyn.simulate("robot", duration=1.0, dt=0.1)
