"""The model's arithmetic on Python floats (``wmrdyn.engine.scalar``): NumPy's semantics on every special
value, the same numbers as the arithmetic on arrays, and the twin's one robot on it."""

from __future__ import annotations

import math

import numpy as np
import pytest

import wmrdyn
from wmrdyn.engine import kernel, scalar
from wmrdyn.wheeled import tyres

SPECIAL = [0.0, -0.0, 1.5, -2.25, 1e308, -1e308, 5e-324, math.inf, -math.inf, math.nan]


def _same(a, b) -> bool:
    """Equal as floats, sign of zero and NaN included."""
    a, b = float(a), float(b)
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return a == b and math.copysign(1.0, a) == math.copysign(1.0, b)


@pytest.mark.parametrize("name", ["maximum", "minimum", "arctan2"])
def test_binary_functions_on_floats_are_numpys_on_every_special_pair(name):
    fast, slow = getattr(scalar.FLOAT_NUMPY, name), getattr(np, name)
    with np.errstate(all="ignore"):
        for a in SPECIAL:
            for b in SPECIAL:
                got, want = fast(a, b), slow(np.float64(a), np.float64(b))
                assert isinstance(got, float)
                assert _same(got, want), (name, a, b, got, want)


@pytest.mark.parametrize("name", ["sin", "cos", "tan", "arctan", "tanh", "sqrt", "exp", "abs", "sign"])
def test_unary_functions_on_floats_are_numpys_on_special_values(name):
    fast, slow = getattr(scalar.FLOAT_NUMPY, name), getattr(np, name)
    with np.errstate(all="ignore"):
        for x in SPECIAL + [710.0, -1e-300, 3.0e5]:
            got, want = fast(x), slow(np.float64(x))
            assert isinstance(got, float)
            if name in ("tan", "arctan", "tanh") and math.isfinite(x) and abs(x) > 1e-300:
                # NumPy's own SIMD loops may differ from libm in the last bit; libm is what the kernels call
                assert got == pytest.approx(float(want), rel=4e-16, abs=0.0), (name, x)
            else:
                assert _same(got, want), (name, x, got, want)


def test_functions_on_floats_hand_arrays_to_numpy():
    x = np.array([-1.0, 0.25, 4.0])
    with np.errstate(invalid="ignore"):
        np.testing.assert_array_equal(scalar.FLOAT_NUMPY.sqrt(x), np.sqrt(x))
    np.testing.assert_array_equal(scalar.FLOAT_NUMPY.maximum(x, 0.5), np.maximum(x, 0.5))
    np.testing.assert_array_equal(scalar.FLOAT_NUMPY.where(x > 0, x, 0.0), np.where(x > 0, x, 0.0))
    assert scalar.FLOAT_NUMPY.zeros is np.zeros  # every other name is NumPy's own


def test_a_function_on_floats_gives_the_numbers_of_the_original_and_leaves_it_alone():
    P = tuple(tyres.MagicFormula(B=10.0, C=1.9, D=1.0, E=0.97).parameters())
    fast = scalar.on_floats(tyres.tyre_forces)
    assert fast is not tyres.tyre_forces and scalar.on_floats(tyres.tyre_forces) is fast  # made once
    assert tyres.tyre_forces.__globals__["np"] is np  # the module's own functions keep NumPy
    rng = np.random.default_rng(3)
    for kappa, alpha in rng.normal(scale=0.3, size=(200, 2)):
        want = tyres.tyre_forces(tyres.MAGIC_FORMULA, P, 0, np.float64(kappa), np.float64(alpha), 1.0, 2.0, np.tan(alpha))
        got = fast(tyres.MAGIC_FORMULA, P, 0, float(kappa), float(alpha), 1.0, 2.0, float(np.tan(alpha)))
        assert all(isinstance(g, float) for g in got)
        np.testing.assert_allclose(got, want, rtol=2e-15, atol=1e-300)


def test_lu_on_floats_is_the_kernels_lu():
    rng = np.random.default_rng(4)
    for ms in (1, 3, 7):
        A = rng.normal(size=(ms, ms))
        b = rng.normal(size=ms)
        M = np.zeros((ms, ms + 2))
        M[:, :ms], M[:, ms] = A, b
        kernel._lu(M, ms)
        kernel._lu_solve(M, ms)
        rows = [list(map(float, r)) for r in A]
        x = scalar.lu_solve(rows, scalar.lu(rows, ms), list(map(float, b)))
        assert x == M[:, ms].tolist()  # the same operations in the same order
        np.testing.assert_allclose(A @ np.array(x), b, atol=1e-12)


@pytest.mark.parametrize("ground", [None, wmrdyn.LinearTyre(longitudinal_stiffness=2000.0, cornering_stiffness=2000.0)])
def test_the_twins_one_robot_on_floats_matches_its_arrays(ground, monkeypatch):
    """One robot on floats (scalar.on_floats) and the same robot twice in a batch on arrays: the same
    run, to the last bits that NumPy's own arctan may change."""
    chassis = wmrdyn.RigidBody(15.0, 0.6, (0.01, 0.0))
    robot = wmrdyn.Mecanum(chassis, 0.05, 0.2, 0.17, wheel_mass=0.6, wheel_spin_inertia=7.5e-4, wheel_yaw_inertia=4e-4, ground=ground)
    options = dict(duration=0.3, dt=1e-3, method="ros2" if ground is not None else "rk4", wheel_torques=[-0.1, 0.1, 0.12, -0.1],
                   backend="numpy")  # fmt: skip
    pose = np.zeros((2, 3))
    calls = []
    on_floats_model = scalar.on_floats_model
    monkeypatch.setattr(scalar, "on_floats_model", lambda dyn: calls.append(dyn) or on_floats_model(dyn))
    one = wmrdyn.simulate(robot, **options, progress=False)
    assert calls  # the one robot ran on floats...
    del calls[:]
    two = wmrdyn.simulate_batch(robot, pose=pose, **options, progress=False)
    assert not calls  # ...and the batch on arrays
    for field in ("pose", "velocity", "tau"):
        np.testing.assert_allclose(getattr(one, field), getattr(two, field)[0], rtol=1e-12, atol=1e-14)
    assert np.abs(one.velocity).max() > 0.01  # it moved


def _float_runs():
    """(model, options) of one robot on the twin, each taking another branch of the run on floats."""
    body = wmrdyn.RigidBody(3.0, 0.2, (0.1, 0.05))
    car = wmrdyn.CarLike(wmrdyn.RigidBody(8.0, 0.25, (0.2, 0.0)), 0.06, 0.5, 0.2, wheel_mass=0.4, wheel_spin_inertia=7.2e-4,
                         wheel_yaw_inertia=3.6e-4)  # fmt: skip
    table = wmrdyn.InputTable([0.0, 0.02, 0.05], [[1.0, 2.0, 0.3], [0.0, -1.0, 0.5], [0.5, 0.5, 0.5]])
    pid = wmrdyn.control.VelocityPID(body, (1.0, 0.2, 0.5), kp=8.0, ki=10.0, kd=0.05)  # states of its own
    return [
        (body, dict(velocity=(0.5, 0.2, 0.7), tau=table)),  # a table: its nodes and slopes step by step
        (body, dict(velocity=(0.5, 0.2, 600.0), tau=(1.0, 2.0, 30.0))),  # RK4's stage angles past the series': exact
        (car, dict(velocity=(0.5, 0.0, 0.0), wheel_torques=[0.2, 0.3], steering_rates=[0.3])),  # an aux_rate
        (body, dict(velocity=(0.5, 0.2, 0.7), tau=pid)),  # a controller, its states in ROS2's Jacobian
    ]


@pytest.mark.parametrize("method", ["euler", "rk4", "ros2"])
def test_the_twins_generated_run_on_floats_is_its_loop_on_floats_to_the_bit(method, monkeypatch):
    """The run generated per structure (kernel._floats_source, with ROS2's LU unrolled) and the twin's loop
    on floats (kernel._advance_numpy, the same operations written once for every structure): the same bits."""
    options = dict(duration=0.05, dt=1e-3, method=method, backend="numpy", progress=False, save_every=3)
    for model, kw in _float_runs():
        fast = wmrdyn.simulate(model, **options, **kw)
        with monkeypatch.context() as m:
            m.setattr(kernel, "_advance_floats", kernel._advance_numpy)
            loop = wmrdyn.simulate(model, **options, **kw)
        for field in ("t", "pose", "velocity", "tau"):
            assert np.array_equal(getattr(fast, field), getattr(loop, field)), (method, field)
        assert fast.extra.keys() == loop.extra.keys()
        assert all(np.array_equal(fast.extra[k], loop.extra[k]) for k in fast.extra), method


def test_the_run_on_floats_writes_its_saves_in_runs_and_is_made_once_per_structure(monkeypatch):
    monkeypatch.setattr(kernel, "_FLOAT_ROWS", 7)  # saves written out every 7: runs, and a remainder
    monkeypatch.setattr(kernel, "_FLOAT_RUNS", {})
    body = wmrdyn.RigidBody(3.0, 0.2, (0.1, 0.05))
    options = dict(duration=0.05, dt=1e-3, velocity=(0.5, 0.2, 0.7), method="rk4", progress=False)
    one = wmrdyn.simulate(body, tau=(1.0, 2.0, 0.3), backend="numpy", **options)
    again = wmrdyn.simulate(body, tau=(0.5, -1.0, 0.2), backend="numpy", **options)
    assert len(kernel._FLOAT_RUNS) == 1  # another input of the same kind: the same run
    two = wmrdyn.simulate_batch(body, pose=np.zeros((2, 3)), tau=(1.0, 2.0, 0.3), backend="numpy", **options)  # arrays
    np.testing.assert_allclose(one.pose, two.pose[1], rtol=1e-13, atol=1e-15)
    assert one.pose.shape == (51, 3) and not np.array_equal(one.pose, again.pose)


def test_a_run_on_floats_that_diverges_is_reported_as_on_arrays():
    """Python floats raise where NumPy's arrays give inf or nan (math.cos of an infinite heading raises
    ValueError): the chunk runs again on arrays, and the divergence is reported in the engine's words."""
    body = wmrdyn.RigidBody(1.0, 1e-300, (0.0, 0.0))
    with pytest.raises(FloatingPointError, match="the simulation diverged: pose is not finite"):
        wmrdyn.simulate(body, duration=0.05, dt=1e-3, tau=[0.0, 0.0, 1e300], backend="numpy", progress=False)
