"""Pose regulation of a differential drive (:class:`wmrdyn.control.PoseRegulation`, after Aicardi et al. 1995),
run inside the kernels as data, proven against what holds independently of its code:

- on the exact model the velocity error (u_c - u, omega_c - r) decays as exp(-k_v t), with u_c and
  omega_c computed here from the saved poses by the kinematic law, in the test's own arithmetic;
- once the velocity error has died out, Aicardi's Lyapunov function V = (rho^2 + alpha^2 + h theta^2) / 2
  falls along the saved trajectory, and the robot ends at the goal's position and heading;
- the compiled kernel gives the NumPy twin's numbers to the bit, and another goal or other gains
  compile nothing; bad arguments are refused by name.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import wmrdyn
from wmrdyn.control import PoseRegulation
from wmrdyn.engine.protocol import HAVE_NUMBA

DRIVE = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.1, 0.0)), 0.07, 0.21, wheel_mass=0.5, wheel_spin_inertia=0.01)
GOAL = (1.5, 1.0, math.pi / 2)


def _polar(pose, goal):
    """rho, alpha, theta of the poses (K, 3) about the goal."""
    d = np.asarray(goal[:2]) - pose[:, :2]
    rho = np.hypot(d[:, 0], d[:, 1])
    alpha = np.angle(np.exp(1j * (np.arctan2(d[:, 1], d[:, 0]) - pose[:, 2])))
    theta = np.angle(np.exp(1j * (alpha + pose[:, 2] - goal[2])))
    return rho, alpha, theta


def test_the_velocity_error_decays_at_kv_and_the_robot_reaches_the_goal():
    ctrl = PoseRegulation(DRIVE, GOAL, gamma=1.0, k=3.0, h=1.0, kv=10.0)
    tr = wmrdyn.simulate(DRIVE, duration=25.0, dt=1e-3, wheel_torques=ctrl, backend="numpy", progress=False)
    rho, alpha, theta = _polar(tr.pose, GOAL)
    uc = np.cos(alpha) * rho
    wc = 3.0 * alpha + np.sinc(2.0 * alpha / np.pi) * (alpha + theta)  # cos a sin a / a = sin 2a / 2a
    error = np.stack([uc - tr.velocity[:, 0], wc - tr.velocity[:, 2]], -1)
    # to 1e-9 while rho > 1e-4 m (10 s; it is 5e-11 there): nearer, alpha = atan2 of a vector of rounding's size
    early = tr.t <= 10.0
    np.testing.assert_allclose(error[early], error[0] * np.exp(-10.0 * tr.t[early])[:, None], rtol=0, atol=1e-9)
    assert np.abs(error[0]).max() > 1.0  # it started from rest, far from the law's velocity
    V = 0.5 * (rho**2 + alpha**2 + theta**2)
    late = (tr.t > 2.0) & early  # once the velocity error is under 1e-8
    assert np.all(np.diff(V[late]) < 0.0), np.diff(V[late]).max()
    assert rho[-1] < 1e-6 and abs(np.angle(np.exp(1j * (tr.pose[-1, 2] - GOAL[2])))) < 1e-3
    np.testing.assert_allclose(tr.velocity[-1], 0.0, atol=1e-3)


@pytest.mark.skipif(not HAVE_NUMBA, reason="the compiled kernels need Numba")
def test_compiled_equals_the_twin_and_another_goal_compiles_nothing():
    from test_controller_data import _compiles

    run = dict(duration=0.5, dt=1e-3, pose=(0.2, -0.1, 0.3), progress=False)
    ctrl = PoseRegulation(DRIVE, GOAL, gamma=2.0, kv=15.0)
    a = wmrdyn.simulate(DRIVE, wheel_torques=ctrl, backend="numba", **run)
    b = wmrdyn.simulate(DRIVE, wheel_torques=ctrl, backend="numpy", **run)
    np.testing.assert_array_equal(a.pose, b.pose)
    np.testing.assert_array_equal(a.velocity, b.velocity)
    other = PoseRegulation(DRIVE, (-1.0, 2.0, -1.0), gamma=0.5, k=5.0, h=2.0, kv=8.0)
    assert _compiles(lambda: wmrdyn.simulate(DRIVE, wheel_torques=other, backend="numba", **run)) == 0


def test_bad_arguments_are_refused_by_name():
    car = wmrdyn.CarLike(wmrdyn.RigidBody(10.0, 0.4, (0.25, 0.0)), 0.08, 0.5, 0.2)
    with pytest.raises(ValueError, match="model"):
        PoseRegulation(car, GOAL)
    with pytest.raises(ValueError, match="model: pose regulation needs the admissible velocities"):
        PoseRegulation(wmrdyn.Mecanum(wmrdyn.RigidBody(10.0, 0.5), 0.05, 0.2, 0.15), GOAL)
    with pytest.raises(TypeError, match="model: pose regulation takes a differential drive"):
        PoseRegulation(wmrdyn.RigidBody(2.0, 0.5), GOAL)
    with pytest.raises(ValueError, match="goal: expected the pose"):
        PoseRegulation(DRIVE, (1.0, 2.0))
    with pytest.raises(ValueError, match="goal"):
        PoseRegulation(DRIVE, (1.0, math.nan, 0.0))
    for name in ("gamma", "k", "h", "kv"):
        with pytest.raises(ValueError, match=name):
            PoseRegulation(DRIVE, GOAL, **{name: 0.0})
    # called from Python it is the kernels' arithmetic: at the goal, no command
    np.testing.assert_allclose(PoseRegulation(DRIVE, GOAL)(0.0, list(GOAL), [0.0, 0.0, 0.0]), [0.0, 0.0], atol=1e-12)
