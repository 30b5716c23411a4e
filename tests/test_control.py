"""wmrdyn.control: the state equations' Jacobians are exact (finite differences of the model's own rate,
python-control's linearize, a hand derivation), batched, discretized exactly; the python-control and
CasADi bridges reproduce wmrdyn.simulate; docs/control.md's example runs."""

import inspect
import re
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wmrdyn
from wmrdyn.control import discretize, linearize, state_equations, to_casadi, to_nlsys
from wmrdyn.control import _codegen
from wmrdyn.control._trace import trace_rate
from wmrdyn.engine.simulate import describe

ct = pytest.importorskip("control")
casadi = pytest.importorskip("casadi")

ROOT = Path(__file__).resolve().parents[1]
CHASSIS = wmrdyn.RigidBody(10.0, 0.5, (0.2, 0.05))
TYRED = wmrdyn.RigidBody(20.0, 1.0, (0.05, 0.01))
DELTA = 0.2  # the car-like's steering state at its operating point [rad]


def _castor_drive():
    wheels = [wmrdyn.FixedWheel((0.0, 0.3), 0.0, 0.1, spin_inertia=0.01), wmrdyn.FixedWheel((0.0, -0.3), 0.0, 0.1, spin_inertia=0.01),
              wmrdyn.CastorWheel((0.4, 0.0), 0.0, 0.05, 0.05)]  # fmt: skip
    return wmrdyn.WheeledRobot(CHASSIS, wheels)


# each model at an operating point away from its kinks (a tyre's slip well inside its smooth range)
CASES = {
    "rigid-body": (lambda: wmrdyn.RigidBody(3.0, 0.2, (0.1, 0.05)), dict(velocity=(0.5, 0.2, 0.7), tau=(1.0, 2.0, 0.3))),
    "differential-drive": (lambda: wmrdyn.DifferentialDrive(CHASSIS, 0.1, 0.3, wheel_spin_inertia=0.01),
                           dict(velocity=(1.0, 0.0, 0.4), wheel_torques=(0.5, -0.2), tau=(0.1, 0.2, 0.3))),
    "mecanum": (lambda: wmrdyn.Mecanum(CHASSIS, 0.05, 0.3, 0.25, wheel_spin_inertia=0.002),
                dict(velocity=(1.0, 0.3, 0.4), wheel_torques=(0.5, -0.2, 0.1, 0.3))),
    "omni3": (lambda: wmrdyn.Omni3(CHASSIS, 0.05, 0.3, wheel_spin_inertia=0.002), dict(velocity=(1.0, 0.3, 0.4), wheel_torques=(0.5, -0.2, 0.1))),
    "car-like": (lambda: wmrdyn.CarLike(CHASSIS, 0.07, 0.55, 0.2, wheel_spin_inertia=0.01, wheel_yaw_inertia=0.005),
                 dict(velocity=(1.5, 0.0, 1.5 * np.tan(DELTA) / 0.55), steering=(DELTA,), wheel_torques=(0.5, 0.3), steering_rates=(0.3,))),
    "castor-drive": (_castor_drive, dict(velocity=(1.0, 0.0, 0.4), wheel_torques=(0.5, -0.2))),
    "skid-steer-linear": (lambda: wmrdyn.SkidSteer(TYRED, 0.1, 0.25, 0.3, wheel_spin_inertia=0.01, ground=wmrdyn.LinearTyre(10, 8)),
                          dict(velocity=(1.0, 0.05, 0.3), wheel_rates=(9.4, 11.2), wheel_torques=(1.0, 2.0))),
    "skid-steer-magic": (lambda: wmrdyn.SkidSteer(TYRED, 0.1, 0.25, 0.3, wheel_spin_inertia=0.01, cg_height=0.2,
                                                  ground=wmrdyn.MagicFormula(10, 1.9, 1.0, 0.97)),
                         dict(velocity=(1.0, 0.05, 0.3), wheel_rates=(9.4, 11.2), wheel_torques=(1.0, 2.0))),
    "skid-steer-coulomb": (lambda: wmrdyn.SkidSteer(TYRED, 0.1, 0.25, 0.3, wheel_spin_inertia=0.01, ground=wmrdyn.Coulomb(0.6)),
                           dict(velocity=(1.0, 0.05, 0.3), wheel_rates=(11.0, 12.5), wheel_torques=(1.0, 2.0))),
}  # fmt: skip
NAMES = list(CASES)
POSE = (1.0, 2.0, 0.3)


def _case(name):
    make, point = CASES[name]
    model = make()
    eq = state_equations(model)
    initial = {k: v for k, v in point.items() if k in dict(eq.initial)}
    inputs = {k: v for k, v in point.items() if k in dict(eq.groups)}
    x = eq.state(POSE, point["velocity"], **initial)
    u = eq.input(**inputs)
    return model, eq, x, u, point


def _scale(M):
    return max(1.0, np.abs(M).max())


def _central(fun, z, h_rel=1e-6):
    """d fun / dz by central differences, columns over z's entries."""
    cols = []
    for j in range(z.size):
        h = h_rel * max(1.0, abs(z[j]))
        e = np.zeros(z.size)
        e[j] = h
        cols.append((fun(z + e) - fun(z - e)) / (2 * h))
    return np.stack(cols, axis=-1)


# -- A and B: exact ----------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_jacobians_match_central_differences_of_the_model_rate(name):
    model, eq, x, u, _ = _case(name)
    A, B = eq.jacobians(x, u)
    A_fd = _central(lambda z: eq.model_rate(z, u), x)
    B_fd = _central(lambda z: eq.model_rate(x, z), u)
    assert np.abs(A - A_fd).max() <= 1e-7 * _scale(A), np.abs(A - A_fd).max()
    assert np.abs(B - B_fd).max() <= 1e-7 * _scale(B), np.abs(B - B_fd).max()
    assert np.count_nonzero(np.abs(A) > 1e-9) > eq.n  # not an empty Jacobian


def _richardson(fun, h0=1e-3, levels=5):
    """Richardson's extrapolation of forward differences D(h) = f' + c1 h + c2 h^2 + ... at h0, h0/2, ..."""
    R = [[fun(h0 / 2**k)] for k in range(levels)]
    for k in range(1, levels):
        for j in range(1, k + 1):
            R[k].append((2**j * R[k][j - 1] - R[k - 1][j - 1]) / (2**j - 1))
    return R[-1][-1]


@pytest.mark.parametrize("name", NAMES)
def test_jacobians_match_python_control_linearize(name):
    # python-control's linearize takes forward differences of the system's updfcn (the model's own rate):
    # extrapolated over its step eps, they reach the exact derivative to ~1e-11 (measured 7e-13 to 5e-11)
    model, eq, x, u, _ = _case(name)
    A, B = linearize(model, POSE, **CASES[name][1])
    sysm = to_nlsys(model)
    AB = _richardson(lambda h: (lambda lin: np.hstack([lin.A, lin.B]))(ct.linearize(sysm, x, u, eps=h)))
    A_pc, B_pc = AB[:, : eq.n], AB[:, eq.n :]
    assert np.abs(A - A_pc).max() <= 1e-9 * _scale(A), np.abs(A - A_pc).max()
    assert np.abs(B - B_pc).max() <= 1e-9 * _scale(B), np.abs(B - B_pc).max()


def test_rigid_body_jacobians_equal_the_hand_derivation():
    body = wmrdyn.RigidBody(3.0, 0.2, (0.1, 0.05))
    m, xb, yb = 3.0, 0.1, 0.05
    psi, (uu, v, r) = 0.3, (0.5, 0.2, 0.7)
    A, B = linearize(body, (1.0, 2.0, psi), (uu, v, r), (1.0, 2.0, 0.3))
    D = body.inertia_matrix()
    # n(xi) = [-m r (v + x_bc r), m r (u - y_bc r), m r (x_bc u + y_bc v)], differentiated by hand
    dn = np.array([[0.0, -m * r, -m * (v + 2 * xb * r)],
                   [m * r, 0.0, m * (uu - 2 * yb * r)],
                   [m * r * xb, m * r * yb, m * (xb * uu + yb * v)]])  # fmt: skip
    c, s = np.cos(psi), np.sin(psi)
    J = np.array([[c, -s, 0], [s, c, 0], [0, 0, 1]])
    dJ_xi = np.array([-s * uu - c * v, c * uu - s * v, 0.0])  # d(J xi)/dpsi
    np.testing.assert_allclose(A[3:, 3:], -np.linalg.solve(D, dn), rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(A[:3, 3:], J, atol=1e-15)
    np.testing.assert_allclose(A[:3, 2], dJ_xi, atol=1e-15)
    np.testing.assert_array_equal(A[:, :2], 0.0)
    np.testing.assert_array_equal(A[3:, :3], 0.0)
    np.testing.assert_allclose(B[3:], np.linalg.inv(D), rtol=1e-13, atol=1e-13)
    np.testing.assert_array_equal(B[:3], 0.0)


def test_rigid_body_derivation_equals_its_traced_rate():
    # two routes to the same f: the Newton-Euler derivation of D and n, and the engine's body_rate traced
    body = wmrdyn.RigidBody(3.0, 0.2, (0.1, 0.05))
    eq = state_equations(body)
    assert eq.derived == "newton-euler" and eq.states == ("x", "y", "psi", "u", "v", "r") and eq.inputs == ("F_x", "F_y", "M_z")
    dyn = describe(body, "body")
    tape, f, P, x, u = trace_rate(dyn, tuple(range(6)))
    traced = _codegen.build(tape.defs, f, P, x, u, name="traced body_rate")
    rng = np.random.default_rng(0)
    xs, us = rng.normal(size=(20, 6)), rng.normal(size=(20, 3))
    A, B = eq.jacobians(xs, us)
    values = traced.jacobian(tuple(dyn.parameters()[0]), tuple(xs.T), tuple(us.T))
    A2, B2 = np.zeros_like(A), np.zeros_like(B)
    for k, ((i, j), value) in enumerate(zip(traced.A_entries + traced.B_entries, values)):
        (A2 if k < len(traced.A_entries) else B2)[..., i, j] = value
    np.testing.assert_allclose(A, A2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(B, B2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(eq.rate(xs, us), eq.model_rate(xs, us), rtol=1e-13, atol=1e-13)


def test_a_model_of_the_users_linearizes():
    sys.path.insert(0, str(Path(__file__).parent))
    from unicycle_model import LaggedUnicycle

    model = LaggedUnicycle(0.5, 0.25)
    A, B = linearize(model, (0.0, 0.0, 0.4), (2.0, 0.0, 0.1), commands=(1.0, 0.0))
    # x_dot = v cos psi, y_dot = v sin psi, psi_dot = w, v_dot = (v_c - v) / T_v, w_dot = (w_c - w) / T_w
    expected = np.zeros((5, 5))
    expected[0, 2], expected[0, 3] = -2.0 * np.sin(0.4), np.cos(0.4)
    expected[1, 2], expected[1, 3] = 2.0 * np.cos(0.4), np.sin(0.4)
    expected[2, 4], expected[3, 3], expected[4, 4] = 1.0, -2.0, -4.0
    np.testing.assert_allclose(A, expected, atol=1e-15)
    np.testing.assert_allclose(B, [[0, 0], [0, 0], [0, 0], [2.0, 0], [0, 4.0]], atol=1e-15)


# -- batches ------------------------------------------------------------------------------------------------


def test_a_batch_of_bodies_and_points_is_each_alone():
    m, I = np.array([2.0, 3.0, 5.0]), np.array([0.1, 0.2, 0.4])
    P = np.array([[0.1, 0.0], [0.0, 0.2], [-0.1, 0.05]])
    bodies = wmrdyn.RigidBody(m, I, P)
    rng = np.random.default_rng(1)
    pose, vel, tau = rng.normal(size=(4, 1, 3)), rng.normal(size=(4, 3, 3)), rng.normal(size=(3,))
    A, B = linearize(bodies, pose, vel, tau)
    assert A.shape == (4, 3, 6, 6) and B.shape == (4, 3, 6, 3)
    for k in range(4):
        for i in range(3):
            Ai, Bi = linearize(wmrdyn.RigidBody(m[i], I[i], P[i]), pose[k, 0], vel[k, i], tau)
            np.testing.assert_allclose(A[k, i], Ai, rtol=1e-14, atol=1e-14)
            np.testing.assert_allclose(B[k, i], Bi, rtol=1e-14, atol=1e-14)


def test_a_batch_of_wheeled_robots_is_each_alone_and_shares_one_program():
    chassis = wmrdyn.RigidBody(np.array([8.0, 10.0, 14.0]), np.array([0.3, 0.5, 0.9]), np.array([[0.0, 0.0], [0.2, 0.05], [-0.1, 0.02]]))
    robots = wmrdyn.DifferentialDrive(chassis, 0.1, 0.3, wheel_spin_inertia=0.01)
    A, B = linearize(robots, POSE, (1.0, 0.0, 0.4), wheel_torques=(0.5, -0.2))
    assert A.shape == (3, 5, 5) and B.shape == (3, 5, 5)
    for i in range(3):
        one = wmrdyn.DifferentialDrive(
            wmrdyn.RigidBody(chassis.mass[i], chassis.inertia[i], chassis.centroid[i]), 0.1, 0.3, wheel_spin_inertia=0.01
        )
        Ai, Bi = linearize(one, POSE, (1.0, 0.0, 0.4), wheel_torques=(0.5, -0.2))
        np.testing.assert_allclose(A[i], Ai, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(B[i], Bi, rtol=1e-12, atol=1e-12)
        assert state_equations(one)._code is state_equations(robots)._code  # generated once per layout
    assert state_equations(robots) is state_equations(robots)


def test_the_fixed_layouts_drop_the_padding_coordinates():
    dd = wmrdyn.DifferentialDrive(CHASSIS, 0.1, 0.3)
    eq = state_equations(dd)
    assert eq.states == ("x", "y", "psi", "z_0", "z_1") and eq.derived == "traced"
    x = eq.state(POSE, (1.0, 0.0, 0.4))
    pose, xi = eq.observe(x)
    np.testing.assert_allclose(pose, POSE)
    np.testing.assert_allclose(xi, (1.0, 0.0, 0.4), atol=1e-15)
    np.testing.assert_allclose(x[3:], dd.mobility_matrix().T @ [1.0, 0.0, 0.4], atol=1e-15)  # z = S^T xi
    with pytest.raises(ValueError, match="velocity"):  # sideways: not admissible
        eq.state(POSE, (1.0, 0.5, 0.0))


# -- discrete time --------------------------------------------------------------------------------------------


def test_discretize_is_the_exact_zero_order_hold():
    body = wmrdyn.RigidBody(3.0, 0.2, (0.1, 0.05))
    A, B = linearize(body)  # at rest, psi = 0: x_dot = [0 1; 0 0] blocks, singular A
    h = 0.1
    Ad, Bd = discretize(A, B, h)
    Dinv = np.linalg.inv(body.inertia_matrix())
    np.testing.assert_allclose(Ad, np.block([[np.eye(3), h * np.eye(3)], [np.zeros((3, 3)), np.eye(3)]]), atol=1e-15)
    np.testing.assert_allclose(Bd, np.vstack([0.5 * h * h * Dinv, h * Dinv]), rtol=1e-13, atol=1e-15)
    # off rest, against the linear system integrated over the step with the input held
    from scipy.integrate import solve_ivp

    robot = wmrdyn.CarLike(CHASSIS, 0.07, 0.55, 0.2, wheel_spin_inertia=0.01)
    A, B = linearize(robot, POSE, CASES["car-like"][1]["velocity"], steering=(DELTA,), wheel_torques=(0.5, 0.3))
    Ad, Bd = linearize(robot, POSE, CASES["car-like"][1]["velocity"], steering=(DELTA,), wheel_torques=(0.5, 0.3), dt=0.05)
    rng = np.random.default_rng(2)
    x0, u0 = rng.normal(size=A.shape[0]), rng.normal(size=B.shape[1])
    step = solve_ivp(lambda t, z: A @ z + B @ u0, (0, 0.05), x0, rtol=1e-12, atol=1e-14).y[:, -1]
    np.testing.assert_allclose(Ad @ x0 + Bd @ u0, step, rtol=1e-9, atol=1e-11)
    Ads, Bds = discretize(np.stack([A, A]), np.stack([B, B]), np.array([0.05, 0.1]))
    np.testing.assert_allclose(Ads[0], Ad, rtol=1e-14, atol=1e-15)
    assert not np.allclose(Ads[1], Ad)


# -- the bridges ---------------------------------------------------------------------------------------------


@pytest.mark.parametrize("name", NAMES)
def test_casadi_function_equals_the_model_rate(name):
    model, eq, x, u, _ = _case(name)
    f = to_casadi(model)
    assert f.name_in() == ["x", "u"] and f.name_out() == ["x_dot"] and f.size1_in(0) == eq.n and f.size1_in(1) == eq.m
    rng = np.random.default_rng(3)
    points = [(x, u)] + [(x + 0.05 * rng.normal(size=x.size), u + 0.1 * rng.normal(size=u.size)) for _ in range(5)]
    for xk, uk in points:
        want = eq.model_rate(xk, uk)
        got = np.asarray(f(xk, uk)).reshape(-1)
        assert np.abs(got - want).max() <= 1e-12 * max(1.0, np.abs(want).max()), np.abs(got - want).max()


def test_nlsys_names_its_signals_and_parameters():
    robot = wmrdyn.CarLike(CHASSIS, 0.07, 0.55, 0.2, wheel_spin_inertia=0.01)
    sysm = to_nlsys(robot, name="car")
    assert sysm.name == "car"
    assert sysm.state_labels == ["x", "y", "psi", "u", "v", "r", "s_0"]
    # the driven wheels by the robot's names; the Ackermann linkage's one steering state by its number
    assert sysm.input_labels == ["wheel_torques[rear_left]", "wheel_torques[rear_right]", "F_x", "F_y", "M_z", "steering_rates[0]"]
    assert sysm.output_labels == sysm.state_labels
    assert sysm.params == {"m": 10.0, "I_cz": 0.5, "x_bc": 0.2, "y_bc": 0.05}
    assert to_nlsys(robot, outputs="pose_velocity").output_labels == ["x", "y", "psi", "u", "v", "r"]
    # a changed chassis changes the dynamics as the rebuilt robot's do
    heavier = wmrdyn.CarLike(wmrdyn.RigidBody(20.0, 0.5, (0.2, 0.05)), 0.07, 0.55, 0.2, wheel_spin_inertia=0.01)
    _, eq, x, u, _ = _case("car-like")
    got = sysm.dynamics(0.0, x, u, params={"m": 20.0})
    np.testing.assert_allclose(got, state_equations(heavier).model_rate(x, u), rtol=1e-14, atol=1e-14)
    assert not np.allclose(got, sysm.dynamics(0.0, x, u))


RUNS = {  # model, initial values and constant inputs for 5 s
    "rigid-body": (lambda: wmrdyn.RigidBody(3.0, 0.2, (0.1, 0.05)), dict(velocity=(0.5, 0.2, 0.7), tau=(1.0, 0.5, 0.1))),
    "differential-drive": (lambda: wmrdyn.DifferentialDrive(CHASSIS, 0.1, 0.3, wheel_spin_inertia=0.01),
                           dict(velocity=(1.0, 0.0, 0.4), wheel_torques=(0.2, 0.3))),
    "car-like": (lambda: wmrdyn.CarLike(CHASSIS, 0.07, 0.55, 0.2, wheel_spin_inertia=0.01, wheel_yaw_inertia=0.005),
                 dict(velocity=(1.0, 0.0, np.tan(DELTA) / 0.55), steering=(DELTA,), wheel_torques=(0.2, 0.2), steering_rates=(-0.05,))),
    "skid-steer-linear": (lambda: wmrdyn.SkidSteer(TYRED, 0.1, 0.25, 0.3, wheel_spin_inertia=0.05, ground=wmrdyn.LinearTyre(10, 8)),
                          dict(velocity=(1.0, 0.0, 0.0), wheel_torques=(0.5, 1.5))),
}  # fmt: skip


def _reference(name):
    make, point = RUNS[name]
    model = make()
    eq = state_equations(model)
    t = np.linspace(0.0, 5.0, 51)
    ref = wmrdyn.simulate(model, duration=5.0, dt=0.1, pose=POSE, method="rk45", rtol=1e-10, atol=1e-12, **point)
    assert np.allclose(ref.t, t)
    initial = {k: v for k, v in point.items() if k in dict(eq.initial)}
    x0 = eq.state(POSE, point["velocity"], **initial)
    u0 = eq.input(**{k: v for k, v in point.items() if k in dict(eq.groups)})
    return model, eq, t, ref, x0, u0


def _assert_follows(eq, states, ref):
    pose, xi = eq.observe(states)
    err = max(np.abs(pose - ref.pose).max(), np.abs(xi - ref.velocity).max())
    assert err <= 1e-6, err
    assert np.abs(ref.pose[-1] - ref.pose[0]).max() > 1.0  # it went somewhere


@pytest.mark.parametrize("name", list(RUNS))
def test_nlsys_reproduces_simulate(name):
    model, eq, t, ref, x0, u0 = _reference(name)
    resp = ct.input_output_response(to_nlsys(model), t, np.repeat(u0[:, None], t.size, axis=1), x0,
                                    solve_ivp_kwargs={"method": "DOP853", "rtol": 1e-10, "atol": 1e-12})  # fmt: skip
    _assert_follows(eq, resp.states.T, ref)


@pytest.mark.parametrize("name", list(RUNS))
def test_casadi_integrator_reproduces_simulate(name):
    model, eq, t, ref, x0, u0 = _reference(name)
    f = to_casadi(model)
    x, u = casadi.SX.sym("x", eq.n), casadi.SX.sym("u", eq.m)
    F = casadi.integrator("F", "cvodes", {"x": x, "p": u, "ode": f(x, u)}, 0.0, list(t[1:]), {"abstol": 1e-12, "reltol": 1e-10})
    states = np.vstack([x0, np.asarray(F(x0=x0, p=u0)["xf"]).T])
    _assert_follows(eq, states, ref)


# -- what is refused --------------------------------------------------------------------------------------------


def test_a_rate_that_is_not_scalar_code_is_refused_naming_the_model():
    class Twin:  # a steering linkage of the user's, in NumPy: the robot's rate is its NumPy KKT solve
        size, n_wheels = 1, 2

        def angles(self, s):
            return np.repeat(np.asarray(s, float)[..., :1], 2, axis=-1)

        def jacobian(self, s):
            return np.ones(np.shape(s)[:-1] + (2, 1))

    robot = wmrdyn.WheeledRobot(CHASSIS, [wmrdyn.SteerableWheel((0.4, 0.2), 0.0, 0.1), wmrdyn.SteerableWheel((0.4, -0.2), 0.0, 0.1)],
                                linkage=Twin())  # fmt: skip
    for call in (lambda: linearize(robot), lambda: to_casadi(robot), lambda: state_equations(robot)):
        with pytest.raises(NotImplementedError, match=r"WheeledRobot .*cannot be traced"):
            call()


def test_errors_name_the_field():
    body = wmrdyn.RigidBody(3.0, 0.2)
    with pytest.raises(ValueError, match="^pose"):
        linearize(body, pose=(1.0, 2.0))
    with pytest.raises(TypeError, match="^velocity"):
        linearize(body, velocity="fast")
    with pytest.raises(TypeError, match="^wheel_torques"):
        linearize(body, wheel_torques=(1.0, 1.0))
    with pytest.raises(TypeError, match="^steering"):
        linearize(body, steering=(0.1,))
    with pytest.raises(ValueError, match="^steering"):
        linearize(wmrdyn.DifferentialDrive(CHASSIS, 0.1, 0.3), steering=(0.1,))
    with pytest.raises(ValueError, match="^wheel_torques"):
        linearize(wmrdyn.DifferentialDrive(CHASSIS, 0.1, 0.3), wheel_torques=(1.0, 2.0, 3.0))
    with pytest.raises(ValueError, match="^dt"):
        linearize(body, dt=0.0)
    A, B = linearize(body)
    with pytest.raises(ValueError, match="^B"):
        discretize(A, B[:5], 0.1)
    with pytest.raises(ValueError, match="^A"):
        discretize(A[:, :5], B, 0.1)
    with pytest.raises(ValueError, match="^model"):
        to_nlsys(wmrdyn.RigidBody([1.0, 2.0], 0.2))
    with pytest.raises(ValueError, match="^model"):
        to_casadi(wmrdyn.RigidBody([1.0, 2.0], 0.2))
    with pytest.raises(ValueError, match="^outputs"):
        to_nlsys(body, outputs="everything")
    with pytest.raises(ValueError, match="^m:"):
        to_nlsys(body).dynamics(0.0, np.zeros(6), np.zeros(3), params={"m": -1.0})
    with pytest.raises(TypeError, match="^model"):
        state_equations(object())


def test_the_bridges_say_how_to_install_what_they_need(monkeypatch):
    monkeypatch.setitem(sys.modules, "control", None)
    monkeypatch.setitem(sys.modules, "casadi", None)
    with pytest.raises(ImportError, match=r"wmrdyn\[control\]"):
        to_nlsys(wmrdyn.RigidBody(3.0, 0.2))
    with pytest.raises(ImportError, match=r"wmrdyn\[control\]"):
        to_casadi(wmrdyn.RigidBody(3.0, 0.2))


def test_importing_wmrdyn_control_imports_neither_python_control_nor_casadi():
    code = "import sys, wmrdyn, wmrdyn.control; assert 'control' not in sys.modules and 'casadi' not in sys.modules; print('ok')"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120,
                         env={**__import__("os").environ, "PYTHONPATH": str(ROOT / "src")})  # fmt: skip
    assert out.stdout.strip() == "ok", out.stderr


def test_every_public_argument_is_documented():
    import wmrdyn.control as wc

    for name in wc.__all__:
        obj = getattr(wc, name)
        members = [(name, obj)] + ([(f"{name}.{a}", getattr(obj, a)) for a, v in vars(obj).items()
                                    if not a.startswith("_") and inspect.isfunction(v)] if inspect.isclass(obj) else [])  # fmt: skip
        for label, fn in members:
            doc = inspect.getdoc(fn)
            assert doc and len(doc) > 20, f"{label} has no docstring"
            for p, param in inspect.signature(fn).parameters.items():
                if p in ("self", "cls") or param.kind in (param.VAR_POSITIONAL, param.VAR_KEYWORD):
                    continue
                assert re.search(rf"\b{re.escape(p)}\b", doc), f"{label}: argument {p!r} is not documented"


# -- the docs --------------------------------------------------------------------------------------------------


def test_the_docs_example_runs_and_does_what_it_says():
    text = (ROOT / "docs" / "control.md").read_text(encoding="utf-8")
    blocks = re.findall(r"```python\n(.*?)```", text, flags=re.S)
    assert blocks
    namespace = {}
    exec(compile("\n".join(blocks), "docs/control.md", "exec"), namespace)
    traj = namespace["traj"]
    # from 0.5 m beside the line and 0.3 rad off its heading, back onto y = 0 along x at 1 m/s
    assert abs(traj.pose[-1, 1]) < 1e-4 and abs(traj.pose[-1, 2]) < 1e-4 and abs(traj.pose[-1, 0] - 10.0) < 1e-3
    assert abs(traj.pose[0, 1] - 0.5) < 1e-12
    assert np.all(np.real(namespace["poles"]) < 0)


def test_the_package_docstring_example_runs():
    import doctest

    import wmrdyn.control

    result = doctest.testmod(wmrdyn.control)
    assert result.attempted >= 3 and result.failed == 0
