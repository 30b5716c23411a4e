"""Controllers in the loop (wmrdyn.control), against what does not come from their code:

- each reference's derivatives against central differences of its own positions, and its compiled
  twin against the NumPy evaluation; the table spline passes through its points;
- computed torque on the exact model: the pose error of the simulated robot follows the closed-form
  solution of e'' + K_d e' + K_p e = 0 (rigid body, and a mecanum platform through its wheel torques);
- tracking: a differential drive with its centroid off the axle converges onto a figure eight from a
  0.5 m error, under 1 mm in steady state with the exact model; with a 20 % mass error the error stays
  bounded (a few millimetres);
- the compiled loop of a batch gives the Python callable's numbers;
- bad gains, references and models are refused with the field's name.
"""

from __future__ import annotations

import numpy as np
import pytest

import wmrdyn
from wmrdyn.control import Circle, ComputedTorque, FigureEight, Line, TableReference, Tracking
from wmrdyn.engine.protocol import HAVE_NUMBA

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="the controllers compile with Numba")

T = np.linspace(0.33, 9.71, 11)  # off the table's knots, where its third derivative jumps
t_table = np.linspace(0.0, 10.0, 21)
REFERENCES = {
    "line": Line((1.0, -2.0), 0.4, 1.5),
    "circle": Circle((0.5, 0.5), 2.0, -0.8, phase=0.3),
    "figure eight": FigureEight((0.0, 1.0), 2.0, 12.0),
    "table": TableReference(t_table, np.stack([np.cos(0.5 * t_table) * 3.0, np.sin(0.3 * t_table) * 2.0 + t_table], -1)),
}


@pytest.mark.parametrize("name", list(REFERENCES))
def test_a_reference_is_its_own_derivative_and_compiles_to_the_same_numbers(name):
    ref = REFERENCES[name]
    h = 1e-4
    at, plus, minus = ref.at(T), ref.at(T + h), ref.at(T - h)
    for value, derivative, scale in ((0, 2, 1), (1, 3, 1), (2, 4, 1), (3, 5, 1), (4, 6, 1), (5, 7, 1), (8, 9, 1), (9, 10, 1)):
        fd = (plus[value] - minus[value]) / (2 * h)
        if value == 8:  # psi: unwrap the difference
            fd = np.angle(np.exp(1j * (plus[value] - minus[value]))) / (2 * h)
        np.testing.assert_allclose(at[derivative], fd, rtol=1e-5, atol=1e-6 * scale, err_msg=f"{ref} field {derivative}")
    np.testing.assert_allclose(at[8], np.arctan2(at[3], at[2]), atol=1e-15)
    f = ref.function()
    compiled = np.array([f(t) for t in T]).T
    np.testing.assert_allclose(compiled, np.array(at), rtol=0, atol=1e-13)


def test_the_table_reference_passes_through_its_points_and_refuses_a_stop():
    pts = np.stack([np.cos(0.5 * t_table), np.sin(0.5 * t_table)], -1)
    ref = TableReference(t_table, pts)
    x, y = ref.at(t_table)[:2]
    np.testing.assert_allclose(np.stack([x, y], -1), pts, atol=1e-14)
    with pytest.raises(ValueError, match="points: the path stops at t = 0"):
        TableReference(t_table, np.stack([t_table**2, 0 * t_table], -1))
    with pytest.raises(ValueError, match="times: expected strictly increasing"):
        TableReference(t_table[::-1], pts)
    with pytest.raises(ValueError, match="speed: a line reference needs a speed != 0"):
        Line((0, 0), 0.0, 0.0)
    with pytest.raises(ValueError, match="radius"):
        Circle((0, 0), -1.0)


def _error_dynamics(e0, de0, kp, kd, t):
    """The closed form of e'' + kd e' + kp e = 0 (distinct real roots or a double root)."""
    disc = kd * kd - 4 * kp
    if abs(disc) < 1e-12:
        lam = -kd / 2
        return (e0 + (de0 - lam * e0) * t) * np.exp(lam * t)
    l1, l2 = np.roots([1.0, kd, kp])
    b = (de0 - l1 * e0) / (l2 - l1)
    return np.real((e0 - b) * np.exp(l1 * t) + b * np.exp(l2 * t))


@pytest.mark.parametrize("plant", ["rigid body", "mecanum"])
def test_computed_torque_gives_the_linear_error_dynamics_on_the_exact_model(plant):
    body = wmrdyn.RigidBody(12.0, 0.6, (0.1, -0.05))
    model = body if plant == "rigid body" else wmrdyn.Mecanum(body, 0.05, 0.2, 0.15, wheel_mass=0.3, wheel_spin_inertia=2e-3)
    ref = Circle((0.0, 0.0), 1.0, 0.5)
    kp, kd = np.array([4.0, 6.0, 9.0]), np.array([5.0, 5.0, 6.0])
    ctrl = ComputedTorque(model, ref, kp=kp, kd=kd)
    assert ctrl.input_name == ("tau" if plant == "rigid body" else "wheel_torques")
    R0 = ref.at(np.array(0.0))
    pose0 = np.array([R0[0] - 0.3, R0[1] + 0.2, R0[8] - 0.25])
    res = wmrdyn.simulate(model, duration=4.0, dt=1e-3, pose=pose0, velocity=(0.0, 0.0, 0.0), save_every=50, progress=False,
                          **{ctrl.input_name: ctrl})  # fmt: skip
    R = ref.at(res.t)
    got = np.stack([R[0] - res.pose[:, 0], R[1] - res.pose[:, 1], np.angle(np.exp(1j * (R[8] - res.pose[:, 2])))], -1)
    e0 = np.array([0.3, -0.2, 0.25])
    de0 = np.array([R0[2], R0[3], R0[9]])  # the robot starts at rest
    want = np.stack([_error_dynamics(e0[i], de0[i], kp[i], kd[i], res.t) for i in range(3)], -1)
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-8)


def _drive(mass=10.0, centroid=(0.1, 0.0)):
    m = np.asarray(mass, dtype=float)
    return wmrdyn.DifferentialDrive(wmrdyn.RigidBody(m, 0.05 * m, centroid), 0.07, 0.21, wheel_mass=0.5, wheel_spin_inertia=0.01)


def test_tracking_a_figure_eight_converges_with_the_exact_model_and_stays_bounded_with_a_wrong_mass():
    ref = FigureEight(size=2.0, period=20.0)
    ctrl = Tracking(_drive(), ref)
    masses = np.array([10.0, 8.0, 12.0])  # exact, -20 %, +20 %
    plants = _drive(masses, np.tile([0.1, 0.0], (3, 1)))
    res = wmrdyn.simulate_batch(plants, duration=40.0, dt=1e-3, pose=(0.5, 0.0, 0.0), wheel_torques=ctrl, save_every=10, progress=False)
    R = ref.at(res.t)
    err = np.hypot(res.pose[..., 0] - R[0], res.pose[..., 1] - R[1])
    steady = res.t > 20.0
    assert err[0, 0] == pytest.approx(0.5)
    assert err[0, steady].max() < 1e-3  # in fact to rounding: 1e-13 m
    assert err[0, -1] < 1e-9
    for i in (1, 2):  # the wrong mass: bounded, a few millimetres, never diverging
        assert 1e-4 < err[i, steady].max() < 1e-2
        assert err[i].max() <= 0.5 + 1e-9


def test_the_compiled_loop_gives_the_python_callables_numbers():
    ref = FigureEight(size=2.0, period=20.0)
    ctrl = Tracking(_drive(), ref)
    kw = dict(duration=2.0, dt=1e-3, pose=(0.5, 0.0, 0.0), progress=False)
    a = wmrdyn.simulate(_drive(), wheel_torques=ctrl, **kw)
    b = wmrdyn.simulate(_drive(), wheel_torques=lambda t, p, v: ctrl(t, p, v), **kw)
    np.testing.assert_allclose(a.pose, b.pose, rtol=0, atol=1e-12)
    np.testing.assert_allclose(a.extra["wheel_torques"], b.extra["wheel_torques"], rtol=0, atol=1e-10)


def test_bad_controllers_are_refused_with_the_field():
    ref = Line()
    with pytest.raises(ValueError, match="kp"):
        ComputedTorque(wmrdyn.RigidBody(1.0, 1.0), ref, kp=-1.0)
    with pytest.raises(ValueError, match="kd: expected one gain > 0 or 3"):
        ComputedTorque(wmrdyn.RigidBody(1.0, 1.0), ref, kd=[1.0, 2.0])
    with pytest.raises(TypeError, match="reference"):
        ComputedTorque(wmrdyn.RigidBody(1.0, 1.0), "circle")
    with pytest.raises(ValueError, match="use wmrdyn.control.Tracking"):
        ComputedTorque(_drive(), ref)
    with pytest.raises(ValueError, match=r"model: tracking needs the admissible velocities xi = \(u, 0, r\)"):
        Tracking(wmrdyn.Mecanum(wmrdyn.RigidBody(1.0, 1.0), 0.05, 0.2, 0.15, wheel_spin_inertia=1e-3), ref)
    with pytest.raises(TypeError, match="model: tracking takes a differential drive"):
        Tracking(wmrdyn.RigidBody(1.0, 1.0), ref)
    with pytest.raises(ValueError, match="model: a controller takes the model of one robot"):
        Tracking(_drive(np.array([1.0, 2.0]), np.zeros((2, 2))), ref)
