"""Hostile inputs to wmrdyn.control (issue 20): each reproduction gives one clear line that names the
user's argument (with its bound where it has one), never an AttributeError from deep inside, a
TypeError from the ``re`` module, a raw broadcast error, a RuntimeWarning, or a non-finite result
returned as if it were one.

The bounds are proven sufficient as well as enforced: a reference at the edge of its bounds still
evaluates to finite numbers, and a discretization just inside float64's range still succeeds.
"""

from __future__ import annotations

import numpy as np
import pytest

import wmrdyn
from wmrdyn.control import (Circle, ComputedTorque, FigureEight, Line, TableReference, Tracking, VelocityPID,
                            discretize, linearize, to_nlsys)  # fmt: skip

pytestmark = pytest.mark.filterwarnings("error")  # no NumPy RuntimeWarning may reach the user

BODY = wmrdyn.RigidBody(2.0, 0.3, (0.1, 0.0))
DRIVE = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.1, 0.0)), 0.1, 0.3, wheel_spin_inertia=0.01)
DOUBLE_INTEGRATOR = (np.array([[0.0, 1.0], [0.0, 0.0]]), np.array([[0.0], [1.0]]))


# -- a controller's model ------------------------------------------------------------------------------


@pytest.mark.parametrize("model", [None, "x", 5, wmrdyn.RigidBody, object()], ids=["None", "str", "int", "class", "object"])
@pytest.mark.parametrize("make", [lambda m: ComputedTorque(m, Line()), lambda m: Tracking(m, Line()),
                                  lambda m: VelocityPID(m, (1.0, 0.0, 0.0))], ids=["ComputedTorque", "Tracking", "VelocityPID"])  # fmt: skip
def test_a_controller_refuses_what_is_not_a_model_naming_model(model, make):
    with pytest.raises(TypeError, match=r"^model: expected a RigidBody or a WheeledRobot, got "):
        make(model)


# -- no non-finite result returned as success ---------------------------------------------------------


def test_linearize_with_a_step_that_overflows_the_zero_order_hold_raises_naming_dt():
    with pytest.raises(FloatingPointError, match=r"^A, B, dt: the zero-order hold .* overflows float64 .* dt = 1e\+300 s"):
        linearize(BODY, velocity=(1.0, 0.0, 0.2), dt=1e300)
    A_d, B_d = linearize(BODY, velocity=(1.0, 0.0, 0.2), dt=0.01)  # an ordinary step: finite
    assert np.all(np.isfinite(A_d)) and np.all(np.isfinite(B_d))


@pytest.mark.parametrize("A, B, dt, shown", [
    (DOUBLE_INTEGRATOR[0], DOUBLE_INTEGRATOR[1], 1e300, r"dt = 1e\+300 s, with max \|A\| = 1 1/s"),  # B_d ~ dt^2 / 2
    (1e200 * np.eye(2), DOUBLE_INTEGRATOR[1], 1.0, r"dt = 1.0 s, with max \|A\| = 1e\+200 1/s"),  # e^(1e200)
    (1e300 * np.eye(2), DOUBLE_INTEGRATOR[1], 1e300, r"dt = 1e\+300 s"),  # A dt itself overflows
    (np.stack([DOUBLE_INTEGRATOR[0], 1e3 * np.eye(2)]), DOUBLE_INTEGRATOR[1], 1.0, r"dt = 1.0 s \(batch entry \(1,\)\)"),
])  # fmt: skip
def test_discretize_raises_rather_than_return_an_overflowed_pair(A, B, dt, shown):
    with pytest.raises(FloatingPointError, match=r"^A, B, dt: .*overflows float64 \(inf or nan\) for " + shown):
        discretize(A, B, dt)


def test_discretize_just_inside_float64_gives_the_closed_form():
    # e^(a dt) with a dt = 700 < log(1.8e308) = 709.8: representable, and the closed form of a scalar system
    A_d, B_d = discretize([[700.0]], [[1.0]], 1.0)
    assert A_d[0, 0] == pytest.approx(np.exp(700.0), rel=1e-12)
    assert B_d[0, 0] == pytest.approx(np.expm1(700.0) / 700.0, rel=1e-12)
    # the double integrator over dt = 1e150: B_d = (dt^2 / 2, dt), finite
    A_d, B_d = discretize(*DOUBLE_INTEGRATOR, 1e150)
    np.testing.assert_allclose(B_d[:, 0], [0.5e300, 1e150], rtol=1e-12)


@pytest.mark.parametrize("make, message", [
    (lambda: Circle(radius=1e-300), r"^radius: expected a value >= 1e-12 \(and <= 1e\+12\), got 1e-300"),
    (lambda: Circle(radius=1e300), r"^radius: expected values of magnitude <= 1e\+12"),
    (lambda: Circle(speed=1e300), r"^speed: expected values of magnitude <= 1e\+12"),
    (lambda: Circle(centre=(1e13, 0.0)), r"^centre: expected values of magnitude <= 1e\+12"),
    (lambda: FigureEight(period=1e-300), r"^period: expected a value >= 1e-12 \(and <= 1e\+12\), got 1e-300"),
    (lambda: FigureEight(size=1e-300), r"^size: expected a value >= 1e-12"),
    (lambda: FigureEight(period=0.0), r"^period: expected a value > 0"),
    (lambda: Line(speed=1e300), r"^speed: expected values of magnitude <= 1e\+12"),
    (lambda: Line(heading=1e300), r"^heading: expected values of magnitude <= 1e\+12"),
    (lambda: TableReference(np.arange(4) * 1e-300, [[0, 0], [1, 1], [2, 0], [3, 1]]), r"^times: the spline .* overflows float64"),
    (lambda: TableReference(np.arange(4.0), [[0, 0], [1, 1], [2, 0], [3, 1e300]]), r"^points: expected values of magnitude <= 1e\+12"),
])  # fmt: skip
def test_a_reference_whose_values_would_overflow_is_refused_with_its_bound(make, message):
    with pytest.raises(ValueError, match=message):
        make()


@pytest.mark.parametrize("reference", [
    Circle(radius=1e-12, speed=1e12), Circle(radius=1e12, speed=1e12), Circle(radius=1e-12, speed=-1e-12),
    FigureEight(size=1e12, period=1e-12), FigureEight(size=1e-12, period=1e-12), FigureEight(size=1e12, period=1e12),
    Line(start=(1e12, -1e12), heading=1e12, speed=1e12),
], ids=repr)  # fmt: skip
def test_a_reference_at_the_edge_of_its_bounds_is_finite(reference):
    values = np.stack(reference.at(np.array([0.0, 0.37, 1e3])))
    assert np.all(np.isfinite(values))


def test_a_reference_that_overflows_at_a_time_raises_naming_t():
    with pytest.raises(FloatingPointError, match=r"^t: Line\(.*\) is not finite \(inf or nan\) at t = 1e\+300 s"):
        Line(speed=1e12).at(np.array([0.0, 1e300]))


@pytest.mark.parametrize("call, message", [
    (lambda c: c(0.0, (np.nan, 0.0, 0.0), (1.0, 0.0, 0.0)), r"^pose: expected finite values, got \[nan, 0, 0\]"),
    (lambda c: c(0.0, (0.0, 0.0, 0.0), (1.0, np.inf, 0.0)), r"^velocity: expected finite values"),
    (lambda c: c(np.nan, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0)), r"^t: expected finite values"),
    (lambda c: c(0.0, (0.0, 0.0), (1.0, 0.0, 0.0)), r"^pose: expected shape \(3,\), got shape \(2,\)"),
    (lambda c: c([0.0, 1.0], (0.0, 0.0, 0.0), (1.0, 0.0, 0.0)), r"^t: expected one time \[s\], got shape \(2,\)"),
])  # fmt: skip
@pytest.mark.parametrize("controller", [ComputedTorque(BODY, Line()), Tracking(DRIVE, FigureEight()), VelocityPID(DRIVE, (1.0, 0.0, 0.1))],
                         ids=["ComputedTorque", "Tracking", "VelocityPID"])  # fmt: skip
def test_a_controller_called_with_a_nan_state_refuses_it(controller, call, message):
    with pytest.raises(ValueError, match=message):
        call(controller)


def test_a_controller_whose_output_overflows_raises():
    ctrl = Tracking(DRIVE, FigureEight())
    with pytest.raises(FloatingPointError, match=r"^Tracking: the law's output is not finite \(inf or nan\) at t = 0.0, pose = \[1e\+308"):
        ctrl(0.0, (1e308, 0.0, 0.0), (0.0, 0.0, 0.0))  # k_1 e_1 = 2e308
    pid = VelocityPID(DRIVE, (1.0, 0.0, 0.1), ki=1.0)
    with pytest.raises(ValueError, match=r"^z: expected finite values"):
        pid(0.0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), z=(np.nan, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"^z: expected shape \(3,\), got shape \(2,\)"):
        pid(0.0, (0.0, 0.0, 0.0), (1.0, 0.0, 0.0), z=(0.0, 0.0))
    assert np.all(np.isfinite(ctrl(0.0, (0.3, 0.0, 0.0), (0.5, 0.0, 0.0))))  # an ordinary state: the law's numbers


# -- errors that name the user's argument -------------------------------------------------------------


def test_linearize_names_the_operating_point_whose_batch_does_not_fit():
    batch = wmrdyn.RigidBody(np.full(5, 2.0), np.full(5, 0.3))
    with pytest.raises(
        ValueError, match=r"^pose: batch shape \(2,\) \(an array of shape \(2, 3\)\) does not broadcast with the model's batch of 5 robots"
    ):
        linearize(batch, pose=np.zeros((2, 3)))
    with pytest.raises(ValueError, match=r"^tau: batch shape \(4,\)"):
        linearize(batch, tau=np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"^pose, tau: batch shapes do not broadcast \(pose \(2, 3\), tau \(4, 3\)\)"):
        linearize(BODY, pose=np.zeros((2, 3)), tau=np.zeros((4, 3)))
    with pytest.raises(ValueError, match=r"^pose: expected an array of shape \(\.\.\., 3\), got shape \(2,\)"):
        linearize(BODY, pose=(2, 3))
    A, _ = linearize(batch, pose=np.zeros((7, 1, 3)))  # what does broadcast still does
    assert A.shape == (7, 5, 6, 6)


def test_to_nlsys_names_a_bad_name():
    pytest.importorskip("control")
    with pytest.raises(TypeError, match=r"^name: expected a string .* got 5 \(int\)"):
        to_nlsys(BODY, name=5)
    with pytest.raises(ValueError, match=r"^name: expected a non-empty name"):
        to_nlsys(BODY, name=" ")
    with pytest.raises(ValueError, match=r"^outputs: expected one of"):
        to_nlsys(BODY, outputs=["state"])
    assert to_nlsys(BODY, name="body").name == "body"


def test_tracking_error_names_the_argument_whose_shape_does_not_fit():
    ctrl = Tracking(DRIVE, FigureEight())
    t = np.linspace(0.0, 1.0, 4)
    with pytest.raises(
        ValueError, match=r"^pose: expected shape \(\.\.\., 4, 3\), one pose at each of the 4 times of t, got shape \(5, 3\)"
    ):
        ctrl.tracking_error(t, np.zeros((5, 3)))
    with pytest.raises(ValueError, match=r"^pose: expected an array of shape \(\.\.\., 3\), got shape \(4, 2\)"):
        ctrl.tracking_error(t, np.zeros((4, 2)))
    with pytest.raises(ValueError, match=r"^t: expected times of shape \(K,\), got shape \(2, 2\)"):
        ctrl.tracking_error(np.zeros((2, 2)), np.zeros((2, 2, 3)))
    with pytest.raises(ValueError, match=r"^pose: expected finite values"):
        ctrl.tracking_error(t, np.full((4, 3), np.nan))
    # what fits: B's distance from the reference point at each time, for a batch of robots
    x, y = FigureEight().at(t)[:2]
    pose = np.zeros((2, 4, 3))
    pose[1, :, 0] = 1.0
    np.testing.assert_allclose(ctrl.tracking_error(t, pose), [np.hypot(x, y), np.hypot(1.0 - x, y)], rtol=0, atol=1e-15)
