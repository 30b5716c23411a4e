"""simulate_batch for wheeled robots: each robot of a batch is the single-robot wheeled simulation, the
compiled and NumPy kernels agree, the constraints hold, energy balances the work of the wheel torques,
and bad input names its field.

References: ``simulate_wheeled`` of tests/test_wheeled_simulate.py on one robot (the former Python path
of ``wheeled_simulate``, which integrates (eta, xi) with the KKT solve of ``WheeledRobot.forward_dynamics``),
and the power balance
dT/dt = w . phi_dot + xi . tau of the constrained dynamics.
"""

import inspect
import re

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wmrdyn
from wmrdyn import FixedWheel, InputTable, SwedishWheel, WheeledRobot
from wmrdyn.engine.protocol import HAVE_NUMBA
from wmrdyn.engine.simulate import time_grid
from wmrdyn.wheeled import fixed_dynamics, robot_dynamics, steered_dynamics
from wmrdyn.wheeled.fixed_dynamics import reduced_dynamics, reduced_rate

from test_wheeled_simulate import simulate_wheeled  # the single-robot KKT path, the reference
from wheeled_cases import make, robots, states

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="Numba is not installed or is disabled")
BACKENDS = ["numpy"] + (["numba"] if HAVE_NUMBA else [])


def uses_reduced_kernel(robot) -> bool:
    """Whether the engine runs ``robot`` on the mobility-coordinate model of fixed geometry."""
    return robot.dynamics().rate is reduced_rate


OPTS = dict(wheel_mass=0.4, wheel_spin_inertia=3e-3, wheel_yaw_inertia=1e-3)
FIXED = ("differential-drive", "mecanum", "omni3", "fixed-swedish", "pivot")
STEERED = ("car-like", "castor-drive")


def layout(kind, chassis):
    """A robot of ``kind`` on ``chassis``: the presets, and two custom layouts of fixed geometry."""
    if kind == "fixed-swedish":  # (2, 0): one fixed wheel at an angle, two Swedish wheels; S not along the axes
        R = 0.06
        w = dict(mass=0.4, spin_inertia=3e-3, yaw_inertia=1e-3)
        return WheeledRobot(chassis, [FixedWheel((0.1, 0.05), 0.3, R, **w), SwedishWheel((-0.2, 0.2), 0.4, R, 0.2, **w),
                                      SwedishWheel((-0.2, -0.2), -0.4, R, -0.3, driven=False, **w)])  # fmt: skip
    if kind == "pivot":  # (1, 0): two fixed wheels at right angles; it only turns about one point
        w = dict(mass=0.3, spin_inertia=2e-3)
        return WheeledRobot(chassis, [FixedWheel((0.2, 0.0), 0.0, 0.05, **w), FixedWheel((0.0, 0.2), np.pi / 2, 0.05, **w)])
    return make(kind, chassis, 0.07, OPTS)


def fleet(kind, N, seed=0):
    """(batched robot, list of its N single robots, admissible initial velocities (N, 3), steering (N, k))."""
    rng = np.random.default_rng(seed)
    chassis = wmrdyn.RigidBody(rng.uniform(4, 15, N), rng.uniform(0.2, 1.5, N), rng.uniform(-0.15, 0.15, (N, 2)))
    robot = layout(kind, chassis)
    singles = [layout(kind, wmrdyn.RigidBody(chassis.mass[i], chassis.inertia[i], chassis.centroid[i])) for i in range(N)]
    k = robot.steering_size
    steering = rng.uniform(-0.4, 0.4, (N, k))
    S = robot.mobility_matrix(steering if k else None)
    xi0 = np.einsum("...ij,...j->...i", np.broadcast_to(S, (N,) + S.shape[-2:]), rng.normal(size=(N, robot.degree_of_mobility)))
    return robot, singles, xi0, steering, rng


def assert_same(run, i, one, tol=1e-10):
    np.testing.assert_array_equal(run.t, one.t)
    for name in ("pose", "velocity", "tau", "kinetic_energy"):
        np.testing.assert_allclose(getattr(run, name)[i], getattr(one, name), rtol=tol, atol=tol, err_msg=name)
    assert set(run.extra) - {"constraint_forces"} == set(one.extra) - {"constraint_forces"}
    for name, value in one.extra.items():
        if name in run.extra:
            np.testing.assert_allclose(run.extra[name][i], value, rtol=tol, atol=tol, err_msg=name)


# -- each robot of a batch is the single-robot simulation ------------------------------------------


@pytest.mark.parametrize("inputs", ["constant", "table"])
@pytest.mark.parametrize("kind", FIXED + STEERED)
def test_each_robot_equals_the_single_robot_simulation(kind, inputs):
    N = 3
    robot, singles, xi0, steering, rng = fleet(kind, N)
    duration, dt = 0.3, 1e-2
    t = time_grid(duration, dt)
    pose = np.column_stack([rng.normal(size=(N, 2)), rng.uniform(-3, 3, N)])
    tau = rng.normal(size=(N, 3)) * 0.3
    if inputs == "constant":
        w = rng.normal(size=(N, robot.n_inputs))
        w_i = list(w)
    else:
        w = np.sin(t[:, None, None] * rng.uniform(1, 5, (1, N, robot.n_inputs)) + rng.normal(size=(1, N, robot.n_inputs)))
        w_i = [InputTable(t, w[:, i]) for i in range(N)]
    kw, kw_i = {}, [{} for _ in range(N)]
    if robot.steering_size:
        s_dot = rng.normal(size=(N, robot.steering_size))
        kw = dict(steering=steering, steering_rates=s_dot)
        kw_i = [dict(steering=steering[i], steering_rates=s_dot[i]) for i in range(N)]
    run = wmrdyn.simulate_batch(robot, duration=duration, dt=dt, pose=pose, velocity=xi0, tau=tau, wheel_torques=w,
                                constraint_forces=True, **kw)  # fmt: skip
    assert run.pose.shape == (N, t.size, 3) and run.extra["wheel_rates"].shape == (N, t.size, robot.n_wheels)
    for i, one in enumerate(singles):
        ref = simulate_wheeled(one, duration=duration, dt=dt, pose=pose[i], velocity=xi0[i], tau=tau[i], wheel_torques=w_i[i], **kw_i[i])
        assert_same(run, i, ref)
        if one.n_constraints:
            np.testing.assert_allclose(run.extra["constraint_forces"][i], ref.extra["constraint_forces"], rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("kind", ["mecanum", "car-like"])
def test_a_shared_input_table_with_its_own_times(kind):
    N = 2
    robot, singles, xi0, steering, rng = fleet(kind, N, seed=3)
    table = InputTable([0.0, 0.07, 0.2, 0.31], rng.normal(size=(4, robot.n_inputs)), name="wheel_torques")
    rates = InputTable([0.0, 0.3], [[0.5], [-0.5]])
    kw = dict(steering=steering, steering_rates=rates) if robot.steering_size else {}
    run = wmrdyn.simulate_batch(robot, duration=0.25, dt=1e-2, velocity=xi0, wheel_torques=table, **kw)
    for i, one in enumerate(singles):
        kw_i = dict(steering=steering[i], steering_rates=rates) if robot.steering_size else {}
        assert_same(run, i, simulate_wheeled(one, duration=0.25, dt=1e-2, velocity=xi0[i], wheel_torques=table, **kw_i))


@pytest.mark.parametrize("method", ["euler", "rk4"])
@pytest.mark.parametrize("kind", ["differential-drive", "car-like"])
def test_euler_and_an_uneven_last_step(kind, method):
    robot, singles, xi0, steering, rng = fleet(kind, 2, seed=4)
    w = rng.normal(size=(2, robot.n_inputs))
    k = robot.steering_size
    run = wmrdyn.simulate_batch(robot, duration=0.105, dt=1e-2, velocity=xi0, wheel_torques=w, method=method,
                                **(dict(steering=steering) if k else {}))  # fmt: skip
    for i, one in enumerate(singles):
        ref = simulate_wheeled(one, duration=0.105, dt=1e-2, velocity=xi0[i], wheel_torques=w[i], method=method,
                              **(dict(steering=steering[i]) if k else {}))  # fmt: skip
        assert_same(run, i, ref)


@pytest.mark.parametrize("kind", ["omni3", "pivot", "car-like"])
def test_one_chassis_shared_by_robots_that_differ_in_their_states(kind):
    robot = layout(kind, wmrdyn.RigidBody(7.0, 0.4, (0.03, -0.02)))
    rng = np.random.default_rng(9)
    k = robot.steering_size
    steering = rng.uniform(-0.3, 0.3, (4, k))
    S = robot.mobility_matrix(steering if k else None)
    xi0 = np.einsum("...ij,...j->...i", np.broadcast_to(S, (4,) + S.shape[-2:]), rng.normal(size=(4, robot.degree_of_mobility)))
    w = rng.normal(size=robot.n_inputs)  # shared by all
    kw = dict(steering=steering) if k else {}
    run = wmrdyn.simulate_batch(robot, duration=0.1, dt=1e-2, velocity=xi0, wheel_torques=w, **kw)
    assert run.n_robots == 4
    for i in range(4):
        ref = simulate_wheeled(robot, duration=0.1, dt=1e-2, velocity=xi0[i], wheel_torques=w, **(dict(steering=steering[i]) if k else {}))
        assert_same(run, i, ref)


def test_a_robot_without_driven_wheels_coasts():
    robot = WheeledRobot(wmrdyn.RigidBody(5.0, 0.3, (0.1, 0.05)), [FixedWheel((0.2, 0.0), 0.0, 0.05, driven=False, spin_inertia=1e-3),
                                                                   FixedWheel((0.0, 0.2), np.pi / 2, 0.05, driven=False)])  # fmt: skip
    xi0 = robot.mobility_matrix() @ [1.5]
    run = wmrdyn.simulate_batch(robot, duration=0.2, dt=1e-2, velocity=xi0, constraint_forces=True)
    assert run.extra["wheel_torques"].shape == (1, 21, 0)
    np.testing.assert_allclose(run.kinetic_energy, run.kinetic_energy[0, 0], rtol=1e-13)
    assert_same(run, 0, simulate_wheeled(robot, duration=0.2, dt=1e-2, velocity=xi0))


def test_the_layouts_that_take_the_reduced_kernel():
    body = wmrdyn.RigidBody(5.0, 0.3)
    assert all(uses_reduced_kernel(layout(kind, body)) for kind in FIXED)
    assert not any(uses_reduced_kernel(layout(kind, body)) for kind in STEERED + ("tricycle",))


# -- the two kernels, the reduction -------------------------------------------------------------------


@needs_numba
@pytest.mark.parametrize("save_every", [1, 3, 0])
@pytest.mark.parametrize("kind", ["differential-drive", "mecanum", "pivot"])
def test_compiled_kernel_equals_numpy_twin(kind, save_every):
    N = 45  # one full block of 32 robots and a partial one
    robot, _, xi0, _, rng = fleet(kind, N, seed=1)
    xi0 = xi0 * 4.0  # yaw rates up to ~10 rad/s: some steps turn by more than 1/4 rad and take the exact path
    table = rng.normal(size=(21, N, robot.n_inputs))
    kw = dict(duration=1.0, dt=0.05, velocity=xi0, wheel_torques=table, tau=(0.1, -0.2, 0.05), save_every=save_every)
    fast = wmrdyn.simulate_batch(robot, backend="numba", **kw)
    ref = wmrdyn.simulate_batch(robot, backend="numpy", **kw)
    assert np.max(np.abs(xi0[:, 2])) * 0.05 > 0.25  # RK4's last stage turns by h r
    for name in ("pose", "velocity", "kinetic_energy"):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=1e-12, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(fast.extra["wheel_rates"], ref.extra["wheel_rates"], rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(fast.t, ref.t)
    one = wmrdyn.simulate_batch(robot, backend="numba", threads=1, **kw)
    np.testing.assert_array_equal(one.pose, fast.pose)


@settings(max_examples=25, deadline=None)
@given(st.data())
def test_reduced_equations_are_the_constrained_dynamics(data):
    # M_r z_dot + S^T n(S z) = S^T (B w + tau) gives xi_dot = S z_dot equal to the KKT solution
    robot = data.draw(robots(kinds=("differential-drive", "mecanum", "omni3", "castor-drive")))
    xi, w, _, _, tau = data.draw(states(robot))
    S, M, G = reduced_dynamics(robot)
    np.testing.assert_allclose(S.T @ S, np.eye(S.shape[1]), atol=1e-14)
    if robot.n_constraints:
        np.testing.assert_allclose(robot.constraint_matrix() @ S, 0.0, atol=1e-14)
    z = S.T @ xi
    np.testing.assert_allclose(S @ z, xi, atol=1e-12)
    z_dot = np.linalg.solve(M, G @ w + S.T @ tau - S.T @ robot.body.nonlinear_forces(xi))
    expected = robot.forward_dynamics(xi, w, tau=tau)
    np.testing.assert_allclose(S @ z_dot, expected, rtol=1e-9, atol=1e-9)
    # the kernels' rate function, with its padded matrices (the row layout of fixed_dynamics: m, x_bc,
    # y_bc, the upper triangles of M_r^-1 and M_r, S row by row, G = S^T B)
    dm = S.shape[1]
    Sp = np.zeros((3, 3))
    Sp[:, :dm] = S
    Mi = np.zeros((3, 3))
    Mi[:dm, :dm] = np.linalg.inv(M)
    Gp = np.zeros((3, robot.n_inputs))
    Gp[:dm] = G
    b = robot.body
    P = (float(b.mass), float(b.x_bc), float(b.y_bc), *Mi[[0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2]], *np.zeros(6),
         *Sp.reshape(9), *Gp.reshape(-1))  # fmt: skip
    q = np.zeros(3)
    q[:dm] = G @ w + S.T @ tau
    y = (0.0, 0.0, 0.7, *(Sp.T @ xi))
    rate = reduced_rate((robot.n_inputs,), P, y, tuple(q), (0.0, 0.0, 0.0), np.cos(0.7), np.sin(0.7))
    np.testing.assert_allclose(Sp @ np.array(rate[3:]), expected, rtol=1e-9, atol=1e-9)
    np.testing.assert_allclose(rate[:3], wmrdyn.pose_rate((0.0, 0.0, 0.7), xi), atol=1e-12)


def test_reduction_needs_fixed_geometry():
    with pytest.raises(ValueError, match="fixed geometry"):
        reduced_dynamics(layout("car-like", wmrdyn.RigidBody(5.0, 0.3)))


# -- physics: constraints, energy ------------------------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("kind", ["differential-drive", "fixed-swedish", "pivot"])
def test_constraints_hold_exactly_for_fixed_geometry(kind, backend):
    robot, _, xi0, _, rng = fleet(kind, 8, seed=2)
    run = wmrdyn.simulate_batch(robot, duration=3.0, dt=1e-3, velocity=xi0, wheel_torques=rng.normal(size=(8, robot.n_inputs)),
                                save_every=50, backend=backend)  # fmt: skip
    residual = np.einsum("cj,nkj->nkc", robot.constraint_matrix(), run.velocity)
    assert np.max(np.abs(residual)) <= 1e-12
    assert np.max(np.abs(run.velocity)) > 1.0  # the robots did move


@pytest.mark.parametrize("kind", ["differential-drive", "mecanum", "omni3", "car-like"])
def test_energy_change_equals_the_work_of_the_wheel_torques(kind):
    # dT/dt = w . phi_dot_driven + xi . tau: T(end) - T(0) equals the trapezoid rule's integral of that
    # power, with an error of order dt^2 (RK4's own error is of order dt^4)
    N = 3
    residuals = []
    for dt in (0.02, 0.01, 0.005):
        robot, _, xi0, steering, rng = fleet(kind, N, seed=5)
        t = time_grid(1.0, dt)
        w = 0.5 + np.sin(3.0 * t[:, None, None] + np.arange(robot.n_inputs)[None, None, :] + np.arange(N)[None, :, None])
        tau = np.array([0.2, -0.1, 0.05])
        kw = dict(steering=steering, steering_rates=(0.4,)) if robot.steering_size else {}
        run = wmrdyn.simulate_batch(robot, duration=1.0, dt=dt, velocity=xi0, tau=tau, wheel_torques=w, **kw)
        driven_rates = run.extra["wheel_rates"][..., list(robot.driven_wheels)]
        power = np.sum(run.extra["wheel_torques"] * driven_rates, axis=-1) + run.velocity @ tau
        if robot.steering_size:  # and the steering actuators' power, tau_steer . beta_dot
            J = robot.linkage.jacobian(run.extra["steering"])
            beta_dot = np.einsum("...ij,...j->...i", J, run.extra["steering_rates"])
            power = power + np.sum(run.extra["steering_torques"] * beta_dot, axis=-1)
        work = np.sum(0.5 * (power[:, 1:] + power[:, :-1]) * np.diff(run.t), axis=-1)
        dT = run.kinetic_energy[:, -1] - run.kinetic_energy[:, 0]
        assert np.all(np.abs(dT) > 1e-2)
        residuals.append(dT - work)
    r = np.array(residuals)
    assert np.all(np.abs(r[-1]) < 1e-3 * np.abs(dT))
    orders = np.log2(r[:-1] / r[1:])
    assert np.all((orders > 1.9) & (orders < 2.1)), orders
    # Richardson: without the trapezoid rule's dt^2 term, what is left is of a far higher order
    extrapolated = (4.0 * r[2] - r[1]) / 3.0
    assert np.all(np.abs(extrapolated) < 1e-6 * np.abs(dT)), extrapolated / dT


def test_kinetic_energy_includes_the_wheel_spins():
    robot, _, xi0, _, _ = fleet("mecanum", 4, seed=6)
    run = wmrdyn.simulate_batch(robot, duration=0.2, dt=1e-2, velocity=xi0, save_every=0)
    xi = run.final_velocity
    spins = 0.5 * OPTS["wheel_spin_inertia"] * np.sum(run.extra["wheel_rates"][:, -1] ** 2, axis=-1)
    np.testing.assert_allclose(run.kinetic_energy[:, -1], robot.body.kinetic_energy(xi) + spins, rtol=1e-12)


# -- saving ---------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["differential-drive", "car-like"])
def test_save_every_and_final_state_only(kind):
    robot, _, xi0, steering, rng = fleet(kind, 3, seed=7)
    w = rng.normal(size=(26, 3, robot.n_inputs))
    kw = dict(duration=0.25, dt=1e-2, velocity=xi0, wheel_torques=w)
    if robot.steering_size:
        kw.update(steering=steering, steering_rates=(0.3,))
    full = wmrdyn.simulate_batch(robot, **kw)
    every4 = wmrdyn.simulate_batch(robot, save_every=4, **kw)
    final = wmrdyn.simulate_batch(robot, save_every=0, **kw)
    index = [0, 4, 8, 12, 16, 20, 24, 25]
    np.testing.assert_array_equal(every4.t, full.t[index])
    np.testing.assert_array_equal(final.t, [0.25])
    for name in ("pose", "velocity", "tau", "kinetic_energy"):
        np.testing.assert_allclose(getattr(every4, name), getattr(full, name)[:, index], rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(getattr(final, name), getattr(full, name)[:, -1:], rtol=1e-13, atol=1e-13)
    for name in full.extra:
        np.testing.assert_allclose(every4.extra[name], full.extra[name][:, index], rtol=1e-13, atol=1e-13)
        np.testing.assert_allclose(final.extra[name], full.extra[name][:, -1:], rtol=1e-13, atol=1e-13)


def test_batch_trajectory_extra_round_trip(tmp_path):
    robot, _, xi0, _, _ = fleet("differential-drive", 2, seed=8)
    run = wmrdyn.simulate_batch(robot, duration=0.05, dt=1e-2, velocity=xi0, wheel_torques=(0.3, -0.1), constraint_forces=True)
    back = wmrdyn.BatchTrajectory.from_npz(run.to_npz(tmp_path / "run.npz"))
    assert set(back.extra) == {"wheel_torques", "wheel_rates", "constraint_forces"}
    for name, value in run.extra.items():
        np.testing.assert_array_equal(back.extra[name], value)
    one = run.robot(1)
    np.testing.assert_array_equal(one.extra["wheel_rates"], run.extra["wheel_rates"][1])
    with pytest.raises(ValueError, match="extra"):
        wmrdyn.BatchTrajectory(t=run.t, pose=run.pose, velocity=run.velocity, tau=run.tau, kinetic_energy=run.kinetic_energy,
                               extra={"wheel_rates": run.extra["wheel_rates"][:, :-1]})  # fmt: skip
    rigid = wmrdyn.simulate_batch(wmrdyn.RigidBody(1.0, 1.0), duration=0.05, dt=1e-2, backend="numpy")
    assert rigid.extra == {}


# -- bad input ------------------------------------------------------------------------------------

DD = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(np.array([5.0, 6.0]), 0.3), 0.05, 0.2)
CAR = wmrdyn.CarLike(wmrdyn.RigidBody(5.0, 0.3), 0.05, 0.5, 0.2)


@pytest.mark.parametrize(
    "robot, kwargs, field",
    [
        (DD, dict(wheel_torques=(1.0, 2.0, 3.0)), "wheel_torques"),
        (DD, dict(wheel_torques=(1.0, np.nan)), "wheel_torques"),
        (DD, dict(wheel_torques=np.zeros((5, 2, 2))), "wheel_torques"),  # 11 step times expected
        (DD, dict(wheel_torques=np.zeros((11, 3, 2))), "robots"),
        (DD, dict(wheel_torques=np.zeros((2, 2, 11, 2))), "wheel_torques"),
        (DD, dict(wheel_torques=lambda t, p, v: np.zeros(2)), "wheel_torques"),
        (DD, dict(wheel_torques=InputTable([0.0, 1.0], np.zeros((2, 3)))), "wheel_torques values"),
        (DD, dict(tau=(np.inf, 0.0, 0.0)), "tau"),
        (DD, dict(velocity=(0.0, 0.5, 0.0)), "velocity"),
        (DD, dict(velocity=(0.0, np.nan, 0.0)), "velocity"),
        (DD, dict(pose=np.zeros((3, 3))), "robots"),
        (DD, dict(steering=(0.1,)), "steering"),
        (DD, dict(steering_rates=(0.1,)), "steering_rates"),
        (DD, dict(coordinates="centroidal"), "coordinates"),
        (DD, dict(method="rk45"), "method"),
        (DD, dict(save_every=-1), "save_every"),
        (DD, dict(backend="gpu"), "backend"),
        (DD, dict(constraint_forces="yes"), "constraint_forces"),
        (CAR, dict(steering=(0.1, 0.2)), "steering"),
        (CAR, dict(steering=np.zeros((2, 2, 1))), "steering"),
        (CAR, dict(steering_rates=(np.nan,)), "steering_rates"),
        (CAR, dict(steering_rates=np.zeros((4, 1, 1))), "steering_rates"),
        (CAR, dict(velocity=(1.0, 0.0, 1.0), steering=(0.1,)), "velocity"),
    ],
)
def test_bad_input_names_the_field(robot, kwargs, field):
    args = dict(duration=0.1, dt=1e-2)
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        wmrdyn.simulate_batch(robot, **args)


def test_bad_models_and_keywords():
    with pytest.raises(TypeError, match="wheel_torques"):
        wmrdyn.simulate_batch(wmrdyn.RigidBody(1.0, 1.0), duration=0.1, dt=1e-2, wheel_torques=(1.0, 1.0))
    with pytest.raises(TypeError, match="constraint_forces"):
        wmrdyn.simulate_batch(wmrdyn.RigidBody(1.0, 1.0), duration=0.1, dt=1e-2, constraint_forces=True)
    with pytest.raises(ValueError, match="model"):
        wmrdyn.simulate_batch(wmrdyn.DifferentialDrive(wmrdyn.RigidBody(np.ones((2, 2)), 1.0), 0.05, 0.2), duration=0.1, dt=1e-2)


# -- documentation ----------------------------------------------------------------------------------


# the arguments of a model's arithmetic, rate(Z, P, y, u, du, c, s) and the like, are documented once
# by the model protocol (wmrdyn.engine.protocol), not by each model's function
PROTOCOL_ARGUMENTS = {"Z", "P", "y", "u", "du", "c", "s", "i", "u_user"}


@pytest.mark.parametrize("module", [fixed_dynamics, steered_dynamics, robot_dynamics], ids=lambda m: m.__name__)
def test_public_functions_document_every_parameter(module):
    checked = 0
    for name in module.__all__:
        obj = getattr(module, name)
        if not inspect.isfunction(obj):
            continue
        doc = inspect.getdoc(obj)
        assert doc and len(doc) > 20, f"{name} has no docstring"
        params = [p for p in inspect.signature(obj).parameters if p not in PROTOCOL_ARGUMENTS]
        missing = [p for p in params if not re.search(rf"\b{re.escape(p)}\b", doc)]
        assert not missing, f"{name} does not document {missing}"
        checked += 1
    assert checked >= 1


@needs_numba
@pytest.mark.parametrize("save_every", [1, 0])
def test_steered_records_compiled_equal_numpy(save_every):
    """A steered layout's recorded fields (B w + tau, kinetic energy, constraint forces, steering
    torques: the model's ``records``) computed compiled after a compiled run and on NumPy arrays after
    the twin's run agree to rounding, with a table of steering rates (so beta_ddot is not zero)."""
    N = 37
    rng = np.random.default_rng(5)
    chassis = wmrdyn.RigidBody(rng.uniform(8, 12, N), rng.uniform(0.4, 0.6, N), rng.uniform(-0.05, 0.05, (N, 2)))
    robot = wmrdyn.CarLike(chassis, 0.06, 0.5, 0.2, wheel_mass=0.5, wheel_spin_inertia=2e-3, wheel_yaw_inertia=1e-3)
    S = robot.mobility_matrix()
    xi0 = np.broadcast_to(S @ (S.T @ np.array([0.8, -0.3, 2.0])), (N, 3))
    kw = dict(duration=0.5, dt=0.01, velocity=xi0, wheel_torques=rng.normal(size=(N, 2)), save_every=save_every,
              steering_rates=0.3 * np.sin(np.linspace(0, 3, 51))[:, None, None] * np.ones((1, N, 1)), constraint_forces=True)  # fmt: skip
    fast = wmrdyn.simulate_batch(robot, backend="numba", **kw)
    ref = wmrdyn.simulate_batch(robot, backend="numpy", **kw)
    for name in ("tau", "kinetic_energy"):
        np.testing.assert_allclose(getattr(fast, name), getattr(ref, name), rtol=1e-12, atol=1e-12, err_msg=name)
    for name in ("constraint_forces", "steering_torques", "wheel_rates"):
        scale = np.max(np.abs(ref.extra[name]))
        assert scale > 0, name
        np.testing.assert_allclose(fast.extra[name], ref.extra[name], rtol=1e-11, atol=1e-11 * scale, err_msg=name)
