"""The velocity PID (wmrdyn.control.VelocityPID) and the engine's controller states, against what does
not come from their code:

- on a body turning about its centroid, the yaw error with PI and with PID (its filtered derivative)
  follows the closed form of the linear closed loop (the matrix exponential of its three states), on
  both backends, under RK4 and ROS2;
- the recorded integral state is the trapezoidal integral of the saved velocity error;
- a PI law removes a constant disturbance from a differential drive's velocity; the same P law does not;
- a batch equals its robots run one by one, the compiled kernel equals the NumPy twin, and an adaptive
  method (the Python path) agrees with RK4;
- a controller object of one's own with one state (z' = 1) gets z(t) = t from the engine;
- bad gains, references and initial states are refused with the field's name.
"""

from __future__ import annotations

import functools
import math

import numpy as np
import pytest
from scipy.linalg import expm

import wmrdyn
from wmrdyn.control import FigureEight, VelocityPID
from wmrdyn.engine.protocol import HAVE_NUMBA, numba

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="the controllers compile with Numba")

I_Z = 0.5
BODY = wmrdyn.RigidBody(4.0, I_Z)  # its centroid at B: yaw decouples from translation


def _yaw_closed_form(t, e0, kp, ki, kd, wf):
    """e = r_r - r of I r' = kp e + ki z_I + kd wf (e - z_D), z_I' = e, z_D' = wf (e - z_D), from
    (e0, 0, 0): the linear system's matrix exponential."""
    A = np.array([[-(kp + kd * wf) / I_Z, -ki / I_Z, kd * wf / I_Z], [1.0, 0.0, 0.0], [wf, 0.0, -wf]])
    return np.array([(expm(A * s) @ np.array([e0, 0.0, 0.0]))[0] for s in t])


@functools.cache
def _pid(law):  # one object per law: its closed-loop kernels compile once for the module
    kp, ki, kd, wf = 2.0, 3.0, (0.1 if law == "PID" else 0.0), 20.0
    ctrl = VelocityPID(BODY, (0.0, 0.0, 0.8), kp=[5.0, 5.0, kp], ki=[0.0, 0.0, ki], kd=[0.0, 0.0, kd], derivative_bandwidth=wf)
    return ctrl, (kp, ki, kd, wf)


def _yaw_error(ctrl, gains, dt, **kw):
    res = wmrdyn.simulate(BODY, duration=3.0, dt=dt, tau=ctrl, save_every=round(0.05 / dt), progress=False, **kw)
    np.testing.assert_allclose(res.velocity[:, :2], 0.0, atol=1e-14)  # no translation asked for, none made
    assert res.extra["controller_state"].shape == (res.t.size, ctrl.n_states)
    return np.abs(0.8 - res.velocity[:, 2] - _yaw_closed_form(res.t, 0.8, *gains)).max()


# the compiled kernel with the controller's states is proven on PID (its six states hold PI's three and
# the filter's); PI's own kernel would compile for another 20 s to prove the same code with fewer states
@pytest.mark.parametrize(("law", "backend"), [("PI", "numpy"), ("PID", "numpy"), ("PID", "numba")])
def test_the_yaw_error_follows_the_closed_loops_closed_form(law, backend):
    ctrl, gains = _pid(law)
    assert ctrl.n_states == (6 if law == "PID" else 3)
    assert _yaw_error(ctrl, gains, 1e-3, backend=backend) < 1e-9


@pytest.mark.parametrize("law", ["PI", "PID"])
def test_ros2_with_a_controllers_states_is_of_order_two(law):
    ctrl, gains = _pid(law)
    coarse, fine = (_yaw_error(ctrl, gains, dt, method="ros2") for dt in (1e-3, 5e-4))
    assert coarse < 1e-4 and 3.5 < coarse / fine < 4.5


def test_the_integral_state_is_the_integral_of_the_velocity_error():
    ref = FigureEight(size=1.0, period=10.0)
    drive = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.1, 0.0)), 0.07, 0.21, wheel_mass=0.5, wheel_spin_inertia=0.01)
    ctrl = VelocityPID(drive, ref, kp=[20.0, 0.0, 5.0], ki=[40.0, 0.0, 10.0])
    res = wmrdyn.simulate(drive, duration=4.0, dt=1e-3, wheel_torques=ctrl, progress=False, backend="numpy")
    R = ref.at(res.t)
    e = np.stack([np.hypot(R[2], R[3]) - res.velocity[:, 0], -res.velocity[:, 1], R[9] - res.velocity[:, 2]], -1)
    integral = np.concatenate([np.zeros((1, 3)), np.cumsum(0.5 * (e[1:] + e[:-1]) * np.diff(res.t)[:, None], axis=0)])
    np.testing.assert_allclose(res.extra["controller_state"], integral, rtol=0, atol=1e-6)
    assert np.abs(integral).max() > 1e-2  # the test sees something


def test_an_integral_removes_a_constant_disturbance_and_a_proportional_law_alone_does_not():
    drive = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.1, 0.0)), 0.07, 0.21, wheel_mass=0.5, wheel_spin_inertia=0.01)
    want = np.array([0.5, 0.0, 0.4])
    push = (-3.0, 1.0, 0.4)  # a constant force and moment on the body [N, N, N m], in B
    kw = dict(duration=20.0, dt=2e-3, tau=push, save_every=10000, progress=False, backend="numpy")  # no compile: the twin
    pi = wmrdyn.simulate(drive, wheel_torques=VelocityPID(drive, want, kp=[30.0, 0.0, 6.0], ki=[60.0, 0.0, 12.0]), **kw)
    p = wmrdyn.simulate(drive, wheel_torques=VelocityPID(drive, want, kp=[30.0, 0.0, 6.0]), **kw)
    assert np.abs(pi.velocity[-1] - want).max() < 1e-6
    assert np.abs(p.velocity[-1] - want).max() > 1e-2


def test_a_batch_equals_single_runs_and_the_kernel_equals_the_twin_and_the_python_path():
    masses = np.array([3.0, 4.0, 6.0])
    bodies = wmrdyn.RigidBody(masses, 0.5 * masses / 4.0, (0.05, -0.02))
    ctrl = VelocityPID(wmrdyn.RigidBody(4.0, 0.5, (0.05, -0.02)), (1.0, 0.2, 0.5), kp=8.0, ki=10.0, kd=0.05, feedforward=True)
    kw = dict(duration=1.0, dt=1e-3, tau=ctrl, save_every=100, progress=False)
    batch = wmrdyn.simulate_batch(bodies, **kw)
    twin = wmrdyn.simulate_batch(bodies, backend="numpy", **kw)
    np.testing.assert_allclose(batch.pose, twin.pose, rtol=0, atol=1e-13)
    np.testing.assert_allclose(batch.extra["controller_state"], twin.extra["controller_state"], rtol=0, atol=1e-13)
    for i, m in enumerate(masses):
        one = wmrdyn.simulate(wmrdyn.RigidBody(m, 0.5 * m / 4.0, (0.05, -0.02)), **kw)
        np.testing.assert_array_equal(one.pose, batch.pose[i])
        np.testing.assert_array_equal(one.extra["controller_state"], batch.extra["controller_state"][i])
        np.testing.assert_allclose(one.tau, batch.tau[i], rtol=0, atol=1e-12)
    adaptive = wmrdyn.simulate(
        wmrdyn.RigidBody(4.0, 0.5, (0.05, -0.02)), method="rk45", rtol=1e-10, atol=1e-12, **{**kw, "save_every": 100}
    )
    np.testing.assert_allclose(adaptive.pose, batch.pose[1], rtol=0, atol=1e-7)
    np.testing.assert_allclose(adaptive.extra["controller_state"], batch.extra["controller_state"][1], rtol=0, atol=1e-7)
    # the recorded input is the law at the saved state, its own states included
    t, pose, vel, z = one.t[4], one.pose[4], one.velocity[4], one.extra["controller_state"][4]
    assert ctrl(t, pose, vel, z)[:3] == pytest.approx(one.tau[4], abs=1e-12)


def _clock_law(t, pose, velocity, z):
    return 0.0, 0.0, 0.0, 1.0


if HAVE_NUMBA:  # at the top level of this module: its kernel is imported by name and cached on disk
    _clock_law = numba.njit(_clock_law)


class _Clock:
    """A controller object of one's own with one state, z' = 1, and no input: z(t) = t."""

    input_name, size, n_states, initial_state = "tau", 3, 1, np.array([2.0])

    def as_compiled(self):
        return _clock_law


def test_a_controller_of_ones_own_with_a_state_gets_it_integrated():
    for backend in ("numpy", "numba"):
        res = wmrdyn.simulate(BODY, duration=1.5, dt=0.1, tau=_Clock(), velocity=(0.1, 0.0, 0.2), progress=False, backend=backend)
        np.testing.assert_allclose(res.extra["controller_state"][:, 0], 2.0 + res.t, rtol=0, atol=1e-14)


def test_bad_velocity_laws_are_refused_with_the_field():
    with pytest.raises(ValueError, match=r"ki: expected gains >= 0, got \[-1.0, -1.0, -1.0\]"):
        VelocityPID(BODY, ki=-1.0)
    with pytest.raises(ValueError, match="kp, ki, kd: every gain is 0"):
        VelocityPID(BODY, kp=0.0)
    with pytest.raises(ValueError, match=r"kd: expected one gain >= 0 or 3, got shape \(2,\)"):
        VelocityPID(BODY, kd=[1.0, 2.0])
    with pytest.raises(ValueError, match=r"reference: expected a Reference or a constant body velocity"):
        VelocityPID(BODY, (1.0, 0.0))
    with pytest.raises(ValueError, match="derivative_bandwidth"):
        VelocityPID(BODY, kd=1.0, derivative_bandwidth=0.0)
    with pytest.raises(ValueError, match=r"initial: expected the 3 states of the law, shape \(3,\), got shape \(6,\)"):
        VelocityPID(BODY, ki=1.0, initial=np.zeros(6))
    with pytest.raises(ValueError, match="reference"):
        VelocityPID(BODY, (math.inf, 0.0, 0.0))
