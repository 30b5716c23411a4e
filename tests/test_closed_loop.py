"""Closed loops: an input given as a ``numba.njit`` function of (t, pose, velocity[, i]) runs inside the
compiled kernels, and gives the numbers of the same controller as a plain Python callable."""

import numpy as np
import pytest

import wmrdyn
from wmrdyn.engine.protocol import HAVE_NUMBA

numba = pytest.importorskip("numba") if HAVE_NUMBA else None
pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="Numba is not installed or is disabled")

BODY = wmrdyn.RigidBody(2.0, 0.5, (0.1, 0.05))
_njit = numba.njit if numba is not None else (lambda fn: fn)

# compiled at the top level of a module: the kernels import them by name and are cached on disk, and the
# test workers share them (tests/compiled_laws.py's push also serves test_controller_data.py); a compiled
# function defined in a test's body is passed to its kernel instead (the steered robot's below)
if HAVE_NUMBA:
    from compiled_laws import push as heading_hold  # drives u to 1 m/s, v to 0, r to 0.5 rad/s

    heading_hold_python = heading_hold.py_func  # the same law as a plain Python callable


@_njit
def speed_hold(t, pose, velocity, i):
    # per-robot gain: robot i pushes (1 + i / 10) times harder towards u = 0.5 m/s, and damps its yaw rate
    k = 1.0 + 0.1 * i
    return (k * (0.5 - velocity[0]) - 0.2 * velocity[2], k * (0.5 - velocity[0]) + 0.2 * velocity[2])


speed_hold_python = getattr(speed_hold, "py_func", speed_hold)


@pytest.mark.parametrize("coordinates", ["centroidal", "body"])
@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_a_compiled_controller_gives_the_python_callables_numbers(coordinates, method):
    compiled = heading_hold
    kw = dict(duration=3.0, dt=1e-3, velocity=(0.2, 0.0, 0.0), coordinates=coordinates, method=method)
    a = wmrdyn.simulate(BODY, tau=compiled, backend="numba", **kw)
    b = wmrdyn.simulate(BODY, tau=heading_hold_python, **kw)
    c = wmrdyn.simulate(BODY, tau=compiled, backend="numpy", **kw)
    for x, y in ((a, b), (a, c)):
        np.testing.assert_allclose(x.pose, y.pose, rtol=0, atol=1e-12)
        np.testing.assert_allclose(x.velocity, y.velocity, rtol=0, atol=1e-12)
        np.testing.assert_allclose(x.tau, y.tau, rtol=0, atol=1e-12)
    # what is recorded is the controller at the saved states
    again = np.array([heading_hold_python(t, p, v) for t, p, v in zip(a.t[::100], a.pose[::100], a.velocity[::100])])
    np.testing.assert_allclose(a.tau[::100], again, rtol=0, atol=1e-14)
    assert abs(a.velocity[-1, 0] - 1.0) < 0.3 * abs(a.velocity[0, 0] - 1.0)  # the loop closes on the speed


def test_the_robot_index_gives_each_robot_its_own_gain():
    N = 6
    robot = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(np.linspace(8.0, 12.0, N), 0.5, (0.05, 0.0)), 0.07, 0.21, wheel_spin_inertia=0.01)
    batch = wmrdyn.simulate_batch(robot, duration=2.0, dt=1e-3, velocity=(0.1, 0.0, 0.0), wheel_torques=speed_hold, progress=False)
    for i in (0, 3, 5):
        alone = wmrdyn.DifferentialDrive(
            wmrdyn.RigidBody(np.linspace(8.0, 12.0, N)[i], 0.5, (0.05, 0.0)), 0.07, 0.21, wheel_spin_inertia=0.01
        )
        one = wmrdyn.simulate(
            alone, duration=2.0, dt=1e-3, velocity=(0.1, 0.0, 0.0), wheel_torques=lambda t, p, v, i=i: speed_hold_python(t, p, v, i)
        )
        np.testing.assert_allclose(batch.pose[i], one.pose, rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.extra["wheel_torques"][i], one.extra["wheel_torques"], rtol=0, atol=1e-12)
    assert not np.allclose(batch.pose[0], batch.pose[5])


def test_a_closed_loop_steered_robot_runs_compiled_and_matches_numpy():
    car = wmrdyn.CarLike(wmrdyn.RigidBody(10.0, 0.5, (0.2, 0.0)), 0.07, 0.55, 0.2, wheel_spin_inertia=0.01, wheel_yaw_inertia=0.005)

    @numba.njit
    def cruise(t, pose, velocity):
        return (3.0 * (1.0 - velocity[0]), 3.0 * (1.0 - velocity[0]))

    kw = dict(duration=2.0, dt=1e-3, velocity=(0.5, 0.0, 0.0), wheel_torques=cruise, steering_rates=(0.2,))
    a, b = (wmrdyn.simulate(car, backend=backend, **kw) for backend in ("numba", "numpy"))
    np.testing.assert_allclose(a.pose, b.pose, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.extra["steering_torques"], b.extra["steering_torques"], rtol=0, atol=1e-12)


def test_a_compiled_controller_of_the_wrong_shape_is_refused_before_the_run():
    @numba.njit
    def short(t, pose, velocity):
        return np.zeros(2)

    with pytest.raises(ValueError, match=r"tau: the compiled function returned shape \(2,\) at t=0.0, expected \(3,\)"):
        wmrdyn.simulate(BODY, duration=1.0, dt=1e-2, tau=short)

    @numba.njit
    def nan(t, pose, velocity):
        return np.full(3, np.nan)

    with pytest.raises(ValueError, match="tau: the compiled function returned non-finite values"):
        wmrdyn.simulate_batch(BODY, duration=1.0, dt=1e-2, tau=nan)


def test_a_python_callable_is_still_refused_by_simulate_batch_with_advice():
    with pytest.raises(ValueError, match="tau: simulate_batch takes a constant, a table or a numba.njit function"):
        wmrdyn.simulate_batch(BODY, duration=1.0, dt=1e-2, tau=heading_hold_python)
