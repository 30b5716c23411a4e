"""ROS2, the linearly implicit step for stiff models (``method="ros2"``), against what does not come from
its code:

- the Prothero-Robinson equation y' = lambda (y - g) + g' (exact solution g): second order on the
  smooth part and no instability at h |lambda| = 1e5 (L-stability), for the standalone integrator;
- the exact motion of a rigid body under a constant force (the closed form): the fused step converges
  at order 2, on both backends, with its Jacobian over every state (the heading's column included);
- a skid-steer on stiff tyres at dt = 1e-3 s, 15 times past the explicit methods' stable step: it
  agrees with Radau at tight tolerances to 1e-5 m, converges at order 2, the NumPy twin equals the
  compiled kernel, no warning is given; starting, braking and reversing stay finite under every law;
  the energy balance closes to the method's error;
- a closed loop (a compiled controller inside the ROS2 step) equals its NumPy twin;
- the default method, ``"auto"``, is ROS2 exactly where the step is past the model's stable explicit
  step (the same numbers as ``method="ros2"``) and RK4 elsewhere (the same numbers as ``"rk4"``).
"""

from __future__ import annotations

import warnings

import numpy as np
import pytest

import wmrdyn
from wmrdyn import Coulomb, LinearTyre, MagicFormula, RigidBody
from wmrdyn.engine.integrators import ROS2, ROS2_REFRESH
from wmrdyn.engine.protocol import HAVE_NUMBA
from wmrdyn.model.closed_form import constant_force_motion

BACKEND = "numba" if HAVE_NUMBA else "numpy"


def test_the_integrator_is_second_order_and_l_stable_on_prothero_robinson():
    g, dg = np.sin, np.cos
    exact = lambda t: g(t)  # noqa: E731

    def error(lam, h):
        t = np.arange(0.0, 2.0 + h / 2, h)
        y = ROS2().integrate(lambda t, y: lam * (y - g(t)) + dg(t), t, np.array([g(0.0)]))
        return np.max(np.abs(y[:, 0] - exact(t)))

    # non-stiff: the error falls as h^2
    e1, e2 = error(-1.0, 0.02), error(-1.0, 0.01)
    assert 3.6 < e1 / e2 < 4.4
    # very stiff: h |lambda| up to 1e5, where an explicit method grows by |1 + h lambda| per step: bounded,
    # and still order 2 (the f_t term: without it the stiff solution loses an order)
    s1, s2 = error(-1e6, 0.05), error(-1e6, 0.025)
    assert s1 < 2e-3 and 3.6 < s1 / s2 < 4.4


def test_the_fused_step_converges_at_order_two_on_the_constant_force_closed_form():
    body = RigidBody(12.0, 0.6, (0.1, -0.05))
    tau = np.array([3.0, -1.0, 0.8])
    pose0, vel0 = np.array([0.2, -0.1, 0.3]), np.array([0.4, 0.2, 1.5])
    t_end = 2.0
    errors = {}
    for dt in (4e-3, 2e-3):
        got = wmrdyn.simulate(
            body, duration=t_end, dt=dt, pose=pose0, velocity=vel0, tau=tau, method="ros2", backend=BACKEND, progress=False
        )
        twin = wmrdyn.simulate(
            body, duration=t_end, dt=dt, pose=pose0, velocity=vel0, tau=tau, method="ros2", backend="numpy", progress=False
        )
        np.testing.assert_allclose(got.pose, twin.pose, rtol=0, atol=1e-11)
        pose, vel = constant_force_motion(body, got.t, pose0, vel0, tau)
        errors[dt] = max(np.max(np.abs(got.pose - pose)), np.max(np.abs(got.velocity - vel)))
    assert 3.5 < errors[4e-3] / errors[2e-3] < 4.5
    assert errors[2e-3] < 1e-4


# -- stiff tyres --------------------------------------------------------------------------------------

TORQUES = wmrdyn.InputTable([0, 1, 2, 3, 4], [[2, 2], [2, -1], [-3, -3], [1, 2], [0, 0]], name="wheel_torques")


def _skid(law):
    chassis = RigidBody(mass=20.0, inertia=0.8, centroid=(0.03, 0.01))
    return wmrdyn.SkidSteer(chassis, 0.08, 0.2, 0.25, wheel_mass=0.5, wheel_spin_inertia=2e-3, ground=law, cg_height=0.1)


def test_stiff_tyres_at_a_millisecond_step_agree_with_radau_at_order_two():
    robot = _skid(LinearTyre(10.0, 8.0))
    stable = robot.dynamics(None, batch=False).options["stable_step"]
    assert stable < 1e-4  # the explicit methods would need dt < 7e-5 s
    kw = dict(duration=4.0, wheel_torques=TORQUES, progress=False)
    ref = wmrdyn.simulate(robot, dt=1e-3, method="radau", rtol=1e-8, atol=1e-10, **kw)  # 2.5e-10 m from rtol 1e-10's
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # past the stable step, yet no warning: ROS2 is L-stable
        got = wmrdyn.simulate(robot, dt=1e-3, method="ros2", backend=BACKEND, **kw)
    twin = wmrdyn.simulate(robot, dt=1e-3, method="ros2", backend="numpy", **kw)
    np.testing.assert_allclose(got.pose, twin.pose, rtol=0, atol=1e-10)
    np.testing.assert_allclose(got.velocity, twin.velocity, rtol=0, atol=1e-9)
    err = np.max(np.abs(got.pose - ref.pose))
    assert err < 1e-5  # 3.6e-6 m (benchmarks/ros2_accuracy.py), where RK4 at this step is 2.8 cm off
    coarse = wmrdyn.simulate(robot, dt=2e-3, method="ros2", backend=BACKEND, **kw)
    ratio = np.max(np.abs(coarse.pose - ref.pose[::2])) / err
    assert 3.0 < ratio < 5.0
    assert np.all(got.extra["tyre_dissipation"] >= -1e-12)
    # W is formed every ROS2_REFRESH-th step and kept between: against W formed at every step (the twin's
    # run on floats generated anew with the constant at 1), the same error to 5 %
    from wmrdyn.engine import kernel

    runs = kernel._FLOAT_RUNS
    try:
        kernel.ROS2_REFRESH, kernel._FLOAT_RUNS = 1, {}
        every = wmrdyn.simulate(robot, dt=1e-3, method="ros2", backend="numpy", **kw)
    finally:
        kernel.ROS2_REFRESH, kernel._FLOAT_RUNS = ROS2_REFRESH, runs
    assert not np.array_equal(twin.pose, every.pose)  # the two do differ
    err_every = np.max(np.abs(every.pose - ref.pose))
    assert abs(err - err_every) < 0.05 * err_every


def test_a_car_steered_on_stiff_tyres_keeps_its_steering_in_the_implicit_block():
    """The car-like template on LinearTyre, steered at 0.3 rad/s (a stable explicit step of 4e-7 s): at
    dt = 1e-3 s within 1e-4 m of dt = 1e-5 s over 2 s (1.2e-5 m). The steering state is slow, but the
    tyres' forces turn with it: with its column outside ROS2's block the run was 2.9 mm off."""
    import tomllib

    from wmrdyn.io.scenario import parse_scenario, template

    data = tomllib.loads(template("car-like"))
    data["ground"] = {"model": "linear", "longitudinal_stiffness": 2000.0, "cornering_stiffness": 2000.0}
    runs = []
    for dt, every in ((1e-3, 1), (1e-5, 100)):
        data["simulation"] = {"duration": 2.0, "dt": dt, "method": "ros2"}
        sc = parse_scenario(data)
        assert sc.robot.dynamics(None, batch=False).options["stable_step"] < 1e-6
        runs.append(wmrdyn.simulate(sc.robot, progress=False, backend=BACKEND, save_every=every, **sc.simulation_options()))
    assert np.max(np.linalg.norm(runs[0].pose[:, :2] - runs[1].pose[:, :2], axis=-1)) < 1e-4


def _skid_pair(law):
    """Two of _skid's robots, the first the same, the second 30 % heavier."""
    chassis = RigidBody(mass=[20.0, 26.0], inertia=[0.8, 1.0], centroid=[(0.03, 0.01), (0.03, 0.01)])
    return wmrdyn.SkidSteer(chassis, 0.08, 0.2, 0.25, wheel_mass=0.5, wheel_spin_inertia=2e-3, ground=law, cg_height=0.1)


@pytest.mark.parametrize("backend", [BACKEND, "numpy"])
def test_the_kept_factors_make_a_run_independent_of_its_kernel_calls(backend, monkeypatch):
    """W's factors pass from one kernel call to the next (kernel.carry_width): a run cut into calls of 37
    steps, no multiple of ROS2_REFRESH, has the bits of the run in one call, for a batch and for one robot
    (whose calls are longer: their length is set by the robots' number)."""
    from wmrdyn.engine import simulate as sim

    pair = _skid_pair(LinearTyre(10.0, 8.0))
    kw = dict(duration=0.5, dt=1e-3, wheel_torques=TORQUES, method="ros2", backend=backend, progress=False)
    whole = wmrdyn.simulate_batch(pair, **kw)
    alone = wmrdyn.simulate(_skid(LinearTyre(10.0, 8.0)), **kw)
    monkeypatch.setattr(sim, "_CHUNK_TABLE_STEPS", 37)
    cut = wmrdyn.simulate_batch(pair, **kw)
    cut_alone = wmrdyn.simulate(_skid(LinearTyre(10.0, 8.0)), **kw)
    np.testing.assert_array_equal(cut.pose, whole.pose)
    np.testing.assert_array_equal(cut.velocity, whole.velocity)
    np.testing.assert_array_equal(cut_alone.pose, alone.pose)
    # (a chassis of arrays rounds its composite body's entries apart from one of scalars; on NumPy one
    # robot runs on floats, math's atan against NumPy's)
    np.testing.assert_allclose(alone.pose, whole.pose[0], rtol=0, atol=1e-12)


def test_the_default_method_is_ros2_past_the_stable_step_and_rk4_below_it():
    from wmrdyn.engine.simulate import resolve_method

    robot = _skid(Coulomb(0.6))
    stable = robot.dynamics(None, batch=False).options["stable_step"]
    kw = dict(wheel_torques=TORQUES, progress=False)
    # ROS2 in the kernel the other tests here compile; RK4 below the stable step (5.7e-5 s) on the twin, for
    # fewer steps, rather than compiling the kernel's explicit steps for this one check
    for dt, expected, run in (
        (1e-3, "ros2", dict(duration=0.3, backend=BACKEND)),
        (0.5 * stable, "rk4", dict(duration=0.02, backend="numpy")),
    ):
        kw.update(run)
        assert resolve_method(robot, dt) == expected
        with warnings.catch_warnings():
            warnings.simplefilter("error")  # no stable-step warning either way
            auto = wmrdyn.simulate(robot, dt=dt, **kw)
        chosen = wmrdyn.simulate(robot, dt=dt, method=expected, **kw)
        np.testing.assert_array_equal(auto.pose, chosen.pose)
        batch = wmrdyn.simulate_batch(robot, dt=dt, save_every=0, **kw)
        np.testing.assert_array_equal(batch.pose[0, -1], chosen.pose[-1])
    # ideal rolling and the rigid body state no stable step: RK4 at any step
    assert resolve_method(wmrdyn.DifferentialDrive(RigidBody(10.0, 0.5, (0.1, 0.0)), 0.06, 0.2), 0.1) == "rk4"
    assert resolve_method(robot, 1e-3, "euler") == "euler"
    with pytest.warns(RuntimeWarning, match="stable step"):  # an explicit method asked for past its stable step
        wmrdyn.simulate(robot, dt=1e-3, method="rk4", **kw)
    with pytest.raises(ValueError, match=r"method 'auto' takes no options .* got \['rtol'\]"):
        wmrdyn.simulate(robot, dt=1e-3, rtol=1e-6, **kw)
    with pytest.raises(ValueError, match=r"method: expected one of \['auto', "):
        wmrdyn.simulate(robot, dt=1e-3, method="verlet", **kw)


@pytest.mark.parametrize("law", [LinearTyre(15.0, 12.0), MagicFormula(10, 1.9, 0.9, 0.97), Coulomb(0.7)], ids=["linear", "mf", "coulomb"])
def test_start_brake_and_reverse_at_a_millisecond_step(law):
    robot = wmrdyn.DifferentialDrive(RigidBody(10.0, 0.5, (0.0, 0.0)), 0.06, 0.2, ground=law, wheel_mass=0.5, wheel_spin_inertia=2e-3)
    t = [0.0, 1.0, 1.02, 2.0, 2.02, 3.0]  # drive, brake and reverse, then let go
    table = wmrdyn.InputTable(t, [[0.3, 0.3], [0.3, 0.3], [-0.5, -0.5], [-0.5, -0.5], [0.0, 0.0], [0.0, 0.0]], name="wheel_torques")
    res = wmrdyn.simulate(robot, duration=3.0, dt=1e-3, wheel_torques=table, method="ros2", backend=BACKEND, progress=False)
    ref = wmrdyn.simulate(robot, duration=3.0, dt=2e-5, wheel_torques=table, save_every=50, method="rk4", backend=BACKEND, progress=False)
    assert np.all(np.isfinite(res.velocity)) and np.all(np.isfinite(res.extra["wheel_rates"]))
    u = res.velocity[:, 0]
    assert u.max() > 0.05 and u.min() < -0.05  # it went forward, then backward
    assert np.max(np.abs(res.pose - ref.pose)) < 1e-4  # and where RK4 at a 50 times shorter step goes


def test_the_energy_balance_closes_at_a_millisecond_step():
    robot = _skid(MagicFormula(10, 1.9, 0.9, 0.97))
    res = wmrdyn.simulate(robot, duration=4.0, dt=1e-3, wheel_torques=TORQUES, method="ros2", backend=BACKEND, progress=False)
    P = res.extra["tyre_dissipation"]
    assert np.all(P >= -1e-12)
    power = res.extra["input_power"] - P.sum(axis=-1)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(res.t))])
    dT = res.kinetic_energy - res.kinetic_energy[0]
    assert np.max(np.abs(dT - work)) <= 2e-3 * np.max(np.abs(work))


def _damp(t, pose, velocity):  # a stiff velocity loop, gain 1e4 1/s: RK4 at dt = 1e-2 s would diverge
    out = np.empty(3)
    out[0] = 12.0 * 1e4 * (0.5 - velocity[0])
    out[1] = -12.0 * 1e4 * velocity[1]
    out[2] = 0.6 * (1.0 - velocity[2])
    return out


if HAVE_NUMBA:  # at the top level of this module: its kernel is imported by name and cached on disk
    import numba

    _damp = numba.njit(_damp)


@pytest.mark.skipif(not HAVE_NUMBA, reason="a compiled controller needs Numba")
def test_a_compiled_controller_inside_the_implicit_step_equals_the_twin():
    body = RigidBody(12.0, 0.6, (0.1, -0.05))
    damp = _damp
    kw = dict(duration=1.0, dt=1e-2, velocity=(0.0, 0.0, 0.0), tau=damp, method="ros2", progress=False)
    got = wmrdyn.simulate_batch(body, backend="numba", **kw)
    twin = wmrdyn.simulate_batch(body, backend="numpy", **kw)
    np.testing.assert_allclose(got.pose, twin.pose, rtol=0, atol=1e-12)
    assert np.all(np.isfinite(got.velocity))
