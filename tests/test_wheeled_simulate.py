"""Simulating wheeled robots: energy = work along every trajectory, constraints held, closed forms.

References: the work of the wheel torques integrated by Simpson's rule from the recorded power
(independent of the integrator); a differential drive from rest under equal torques (constant
acceleration, exact for RK4); a castor trailing a straight motion, tan(theta/2) = tan(theta0/2) e^(-u t/d).
"""

import numpy as np
import pytest
from scipy.integrate import cumulative_simpson

import wmrdyn
from wheeled_cases import ALL, make, point_velocity, unit
from wmrdyn.engine.inputs import Constant, InputTable, as_input
from wmrdyn.engine.integrators import get_integrator
from wmrdyn.engine.simulate import time_grid

OPTS = dict(wheel_mass=0.5, wheel_spin_inertia=0.004, wheel_yaw_inertia=0.002)


# -- the reference: one robot's (eta, xi, s, c) integrated with the KKT solve -------------------------


def _steering_input_rate(signal, t) -> np.ndarray:
    """s_ddot [rad/s^2]: 0 for a constant or a callable; for a table the slope of its segment that
    starts at or before ``t`` (the right-hand derivative), 0 before its first and from its last time on."""
    if isinstance(signal, InputTable) and signal.times.size > 1:
        times = signal.times
        if t < times[0] or t >= times[-1]:
            return np.zeros(signal.values.shape[-1])
        j = int(np.searchsorted(times, t, side="right") - 1)
        return (signal.values[j + 1] - signal.values[j]) / (times[j + 1] - times[j])
    size = signal.value.shape[-1] if isinstance(signal, Constant) else signal.size
    return np.zeros(size)


def simulate_wheeled(robot, *, duration, dt, pose=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), tau=(0.0, 0.0, 0.0),
                     wheel_torques=None, steering=None, steering_rates=None, method="rk4", rtol=None, atol=None):  # fmt: skip
    """The reference of the engine for one wheeled robot (what ``wmrdyn.engine.wheeled_simulate`` did
    before the engine described every model by its ``dynamics``): the state y = (eta, xi, s, c) with

        eta_dot = J(psi) xi,  xi_dot = the KKT solve of WheeledRobot._accelerations,
        s_dot = the steering-rate input,  c_dot = each castor's own rate,

    integrated by wmrdyn.engine.integrators on the time grid, and the trajectory's fields recomputed
    from the samples with the robot's own methods. No validation: the inputs must be good.
    """
    k, nc = robot.steering_size, robot.n_castors
    s0 = np.zeros(k) if steering is None else np.asarray(steering, dtype=float).reshape(k)
    torque = as_input(np.zeros(robot.n_inputs) if wheel_torques is None else wheel_torques, name="wheel_torques", size=robot.n_inputs)
    rate = as_input(np.zeros(k) if steering_rates is None else steering_rates, name="steering_rates", size=k)
    force = as_input(tau, name="tau", size=3)
    integrator = get_integrator(method, rtol=rtol, atol=atol)
    t = time_grid(duration, dt)
    i_xi, i_s, i_c = slice(3, 6), slice(6, 6 + k), slice(6 + k, 6 + k + nc)

    def f(time, y):
        eta, xi, s = y[:3], y[i_xi], y[i_s]
        s_dot = rate(time, eta, xi)
        s_ddot = _steering_input_rate(rate, time) if k else None
        xi_dot, _ = robot._accelerations(xi, torque(time, eta, xi), s, s_dot, force(time, eta, xi), s_ddot)
        c, sn = np.cos(y[2]), np.sin(y[2])
        out = np.empty_like(y)
        # eta_dot = J(psi) xi
        out[0] = c * xi[0] - sn * xi[1]
        out[1] = sn * xi[0] + c * xi[1]
        out[2] = xi[2]
        out[i_xi] = xi_dot
        out[i_s] = s_dot
        if nc:
            out[i_c] = robot._castor_rates(xi, y[i_c])
        return out

    y0 = np.concatenate([np.asarray(pose, dtype=float), np.asarray(velocity, dtype=float), s0, np.zeros(nc)])
    Y = integrator.integrate(f, t, y0)
    pose, xi, s, c = Y[:, :3], Y[:, 3:6], Y[:, 6 : 6 + k], Y[:, 6 + k : 6 + k + nc]
    w = np.array([torque(tk, pk, vk) for tk, pk, vk in zip(t, pose, xi)]).reshape(len(t), robot.n_inputs)
    s_dot = np.array([rate(tk, pk, vk) for tk, pk, vk in zip(t, pose, xi)]).reshape(len(t), k)
    f_ext = np.array([force(tk, pk, vk) for tk, pk, vk in zip(t, pose, xi)]).reshape(len(t), 3)
    s_ddot = np.array([_steering_input_rate(rate, tk) for tk in t]).reshape(len(t), k) if k else None
    xi_dot, lam = robot._accelerations(xi, w, s, s_dot, f_ext, s_ddot)
    B = robot.input_matrix(s if k else None)
    applied = (B @ w[..., None])[..., 0] + f_ext  # tau = B w + tau_ext, so Trajectory.work is their work
    extra = {"wheel_torques": w, "wheel_rates": robot._rates(xi, s if k else None, c if nc else None)}
    if robot.n_constraints:
        extra["constraint_forces"] = lam
    if k:
        extra["steering"] = s
        extra["steering_rates"] = s_dot
        extra["steering_angles"] = robot.steering_angles(s)
        extra["steering_torques"] = robot._steering_torques(xi_dot, s, s_dot, s_ddot)
    if nc:
        extra["castor_angles"] = c
    T = robot._energy(xi, s if k else None, s_dot if k else None)
    return wmrdyn.Trajectory(t=t, pose=pose, velocity=xi, tau=applied, kinetic_energy=T, extra=extra)


def _robot(kind):
    return make(kind, wmrdyn.RigidBody(9.0, 0.4, (0.07, -0.03)), 0.06, OPTS)


def _torques(n):
    phase = np.arange(n)
    return lambda t, pose, xi: 0.4 * np.sin(1.3 * t + phase) + 0.2


def _run(kind, **kw):
    robot = _robot(kind)
    k = robot.steering_size
    options = dict(duration=2.0, dt=0.005, wheel_torques=_torques(robot.n_inputs))
    if k:
        options.update(steering=np.full(k, 0.1), steering_rates=lambda t, pose, xi: 0.5 * np.cos(2.0 * t + np.arange(k)))
    options.update(kw)
    return robot, wmrdyn.simulate(robot, **options)


def _steering_power(robot, traj):
    """The steering actuators' power tau_steer . beta_dot [W] at the samples (0 without steering)."""
    if "steering_torques" not in traj.extra:
        return np.zeros(len(traj))
    J = robot.linkage.jacobian(traj.extra["steering"])
    beta_dot = np.einsum("...ij,...j->...i", J, traj.extra["steering_rates"])
    return np.sum(traj.extra["steering_torques"] * beta_dot, axis=-1)


def _left_out_power(robot, traj):
    """The power of the reaction part I_yaw beta'(s) s_ddot that a callable steering rate leaves out [W].

    The simulator cannot differentiate a callable (wmrdyn.simulate: s_ddot = 0 for it), so
    along _run's s_dot = 0.5 cos(2 t + i), whose s_ddot = -sin(2 t + i) is known here, the energy
    changes by sum_i I_yaw,i (r + beta_dot_i) (beta'(s) s_ddot)_i more than the recorded power says.
    """
    if "steering_torques" not in traj.extra:
        return np.zeros(len(traj))
    k = robot.steering_size
    s_ddot = -np.sin(2.0 * traj.t[:, None] + np.arange(k))
    J = robot.linkage.jacobian(traj.extra["steering"])
    beta_dot = np.einsum("...ij,...j->...i", J, traj.extra["steering_rates"])
    beta_ddot = np.einsum("...ij,...j->...i", J, s_ddot)
    return np.sum(robot._yaw * (traj.velocity[:, 2:3] + beta_dot) * beta_ddot, axis=-1)


@pytest.mark.parametrize("kind", ALL)
def test_a_constant_steering_rate_balances_the_energy_with_no_correction(kind):
    # a constant s_dot has s_ddot = 0 exactly: dT = the work of the wheel torques and the steering actuators
    k = _robot(kind).steering_size
    if not k:
        pytest.skip("no steering")
    robot, traj = _run(kind, steering_rates=np.array([0.4, -0.3])[:k])
    work = np.concatenate([[0.0], cumulative_simpson(traj.power + _steering_power(robot, traj), x=traj.t)])
    dT = traj.kinetic_energy - traj.kinetic_energy[0]
    assert np.abs(_steering_power(robot, traj)).max() > 1e-4  # the steering actuators did work
    np.testing.assert_allclose(dT, work, atol=1e-7 * np.abs(dT).max())


@pytest.mark.parametrize("kind", ALL)
def test_kinetic_energy_changes_by_the_work_of_the_wheel_torques(kind):
    robot, traj = _run(kind)
    s = traj.extra.get("steering")
    # the recorded power is the power of the wheel torques: w . phi_dot of the driven wheels
    phi_dot = traj.extra["wheel_rates"][:, list(robot.driven_wheels)]
    np.testing.assert_allclose(traj.power, np.sum(traj.extra["wheel_torques"] * phi_dot, axis=1), rtol=1e-10, atol=1e-12)
    # and the steering actuators deliver tau_steer . beta_dot besides (steered wheels' yaw inertia)
    # (and, for _run's callable steering rate, the reaction part the simulator leaves out)
    work = np.concatenate([[0.0], cumulative_simpson(traj.power + _steering_power(robot, traj) + _left_out_power(robot, traj), x=traj.t)])
    dT = traj.kinetic_energy - traj.kinetic_energy[0]
    assert np.abs(dT).max() > 0.1  # the torques did something
    np.testing.assert_allclose(dT, work, atol=1e-7 * np.abs(dT).max())
    # the recorded energy includes the wheel spins and the steered wheels' yaw
    np.testing.assert_allclose(traj.kinetic_energy, robot.kinetic_energy(traj.velocity, s, traj.extra.get("steering_rates")), rtol=1e-14)
    if OPTS["wheel_spin_inertia"]:
        assert np.all(traj.kinetic_energy[1:] > robot.body.kinetic_energy(traj.velocity[1:]))


@pytest.mark.parametrize("kind", ALL)
def test_constraints_hold_and_the_records_match_the_robot(kind):
    robot, traj = _run(kind)
    s = traj.extra.get("steering")
    c = traj.extra.get("castor_angles")
    A = robot.constraint_matrix(s)
    # held to the integrator's accuracy: where steering turns A, RK4 drifts off it by O(dt^4)
    np.testing.assert_allclose((A @ traj.velocity[:, :, None])[..., 0], 0.0, atol=1e-10 * (1 + np.abs(traj.velocity).max()))
    np.testing.assert_allclose(traj.extra["wheel_rates"], robot.wheel_rates(traj.velocity, s, c), rtol=1e-12, atol=1e-12)
    w = traj.extra["wheel_torques"]
    if robot.n_constraints:
        lam = robot.constraint_forces(traj.velocity, w, steering=s, steering_rates=traj.extra.get("steering_rates"))
        np.testing.assert_allclose(traj.extra["constraint_forces"], lam, rtol=1e-12, atol=1e-12)
    else:
        assert "constraint_forces" not in traj.extra
    if robot.steering_size:
        np.testing.assert_allclose(traj.extra["steering_angles"], robot.steering_angles(s))
    assert ("castor_angles" in traj.extra) == bool(robot.n_castors)
    assert traj.extra["wheel_rates"].shape == (len(traj), robot.n_wheels)


def test_car_follows_the_bicycle_kinematics_under_a_constant_steering_rate():
    robot = _robot("car-like")
    traj = wmrdyn.simulate(robot, duration=1.5, dt=0.005, velocity=(0.8, 0.0, 0.0), wheel_torques=(0.3, 0.2), steering_rates=(0.4,))
    delta = traj.extra["steering"][:, 0]
    np.testing.assert_allclose(delta, 0.4 * traj.t, atol=1e-12)
    u, v, r = traj.velocity.T
    np.testing.assert_allclose(v, 0.0, atol=1e-10)
    np.testing.assert_allclose(r, u * np.tan(delta) / robot.wheelbase, atol=1e-10)
    assert traj.extra["constraint_forces"].shape == (len(traj), 4)


def test_differential_drive_from_rest_under_equal_torques():
    m_c, d, R, m_w, I_w = 8.0, 0.1, 0.06, 0.4, 0.003
    robot = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(m_c, 0.3, (d, 0.0)), R, 0.2, wheel_mass=m_w, wheel_spin_inertia=I_w)
    tau = 0.25
    traj = wmrdyn.simulate(robot, duration=2.0, dt=0.01, pose=(1.0, -2.0, 0.4), wheel_torques=(tau, tau))
    a = 2 * tau / R / (m_c + 2 * m_w + 2 * I_w / R**2)  # straight line, constant acceleration
    t = traj.t
    np.testing.assert_allclose(traj.velocity, np.column_stack([a * t, 0 * t, 0 * t]), atol=1e-12)
    np.testing.assert_allclose(traj.pose[:, 0], 1.0 + np.cos(0.4) * a * t**2 / 2, atol=1e-12)
    np.testing.assert_allclose(traj.pose[:, 1], -2.0 + np.sin(0.4) * a * t**2 / 2, atol=1e-12)
    np.testing.assert_allclose(traj.extra["wheel_rates"], np.column_stack([a * t / R] * 2), atol=1e-10)
    np.testing.assert_allclose(traj.extra["constraint_forces"], 0.0, atol=1e-12)


def test_castor_turns_to_trail_a_straight_motion():
    robot = make("castor-drive", wmrdyn.RigidBody(5.0, 0.2))
    castor = robot.wheels[2]
    u = 0.6
    traj = wmrdyn.simulate(robot, duration=1.0, dt=0.002, velocity=(u, 0.0, 0.0))
    theta = castor.orientation + traj.extra["castor_angles"][:, 0]
    # theta_dot = -(u / d) sin(theta):  tan(theta / 2) = tan(theta0 / 2) exp(-u t / d)
    expected = 2 * np.arctan(np.tan(castor.orientation / 2) * np.exp(-u * traj.t / castor.offset))
    np.testing.assert_allclose(theta, expected, atol=1e-9)
    # its contact point does not slip sideways and its wheel rolls with it
    e = unit(theta)
    vc = point_velocity(traj.velocity, castor.position)
    np.testing.assert_allclose(traj.extra["wheel_rates"][:, 2], np.sum(vc * e, axis=1) / castor.radius, atol=1e-12)


def test_rk45_and_tables_work_for_a_wheeled_robot():
    robot = _robot("car-like")
    table = wmrdyn.InputTable([0.0, 1.0, 2.0], [[0.5, 0.5], [0.0, 0.2], [0.0, 0.0]], name="wheel_torques")
    traj = wmrdyn.simulate(robot, duration=2.0, dt=0.01, wheel_torques=table, steering_rates=([0.0, 2.0], [[0.3], [-0.3]]), method="rk45")
    np.testing.assert_allclose(traj.extra["wheel_torques"][100], [0.0, 0.2])
    work = np.concatenate([[0.0], cumulative_simpson(traj.power + _steering_power(robot, traj), x=traj.t)])
    dT = traj.kinetic_energy - traj.kinetic_energy[0]
    # the tables have kinks at t = 1 s: Simpson's rule is less exact there, hence the looser bound
    np.testing.assert_allclose(dT, work, atol=1e-5 * np.abs(dT).max())


def test_the_trajectory_and_its_extras_round_trip_through_csv(tmp_path):
    _, traj = _run("car-like", duration=0.2)
    path = traj.to_csv(tmp_path / "car.csv")
    header = path.read_text().splitlines()[0].split(",")
    for column in ("wheel_rates_front-right", "wheel_torques_rear-right", "constraint_forces_rear-left", "steering_0", "steering_rates_0",
                   "steering_angles_front-right"):  # fmt: skip
        assert column in header
    back = wmrdyn.Trajectory.from_csv(path)
    for name, value in traj.extra.items():
        np.testing.assert_array_equal(back.extra[name], value)
    np.testing.assert_array_equal(back.kinetic_energy, traj.kinetic_energy)


def test_simulate_dispatches_to_the_wheeled_simulation():
    robot = _robot("omni3")
    # a fixed layout with a constant input runs in the compiled mobility-coordinate kernels ...
    a = wmrdyn.simulate(robot, duration=0.1, dt=0.01, wheel_torques=(0.1, 0.2, 0.3))
    b = simulate_wheeled(robot, duration=0.1, dt=0.01, wheel_torques=(0.1, 0.2, 0.3))
    np.testing.assert_allclose(a.pose, b.pose, rtol=0, atol=1e-14)
    np.testing.assert_allclose(a.velocity, b.velocity, rtol=0, atol=1e-13)
    assert sorted(a.extra) == sorted(b.extra)
    for key in a.extra:
        np.testing.assert_allclose(a.extra[key], b.extra[key], rtol=0, atol=1e-11, err_msg=key)
    # ... a callable input takes the NumPy twin of those kernels, the same steps
    w = lambda t, pose, xi: np.array([0.1, 0.2, 0.3])
    d = wmrdyn.simulate(robot, duration=0.1, dt=0.01, wheel_torques=w)
    np.testing.assert_array_equal(
        d.pose, wmrdyn.simulate(robot, duration=0.1, dt=0.01, wheel_torques=(0.1, 0.2, 0.3), backend="numpy").pose
    )
    np.testing.assert_allclose(d.pose, b.pose, rtol=0, atol=1e-14)
    np.testing.assert_allclose(d.velocity, b.velocity, rtol=0, atol=1e-13)
    # an extra force tau on the body is allowed and counted in the power
    c = wmrdyn.simulate(robot, duration=0.1, dt=0.01, tau=(1.0, 0.0, 0.0))
    assert c.velocity[-1, 0] > 0 and c.work[-1] > 0


def test_bad_wheeled_simulations():
    dd = _robot("differential-drive")
    with pytest.raises(ValueError, match=r"velocity: .*no-slip.*nearest admissible velocity is \[0.5, 0.0, 0.2\]"):
        wmrdyn.simulate(dd, duration=1.0, dt=0.1, velocity=(0.5, 0.1, 0.2))
    with pytest.raises(ValueError, match="wheel_torques"):
        wmrdyn.simulate(dd, duration=1.0, dt=0.1, wheel_torques=(0.1, 0.2, 0.3))
    with pytest.raises(ValueError, match="steering: this robot has no steerable wheels"):
        wmrdyn.simulate(dd, duration=1.0, dt=0.1, steering=(0.1,))
    with pytest.raises(ValueError, match="steering_rates: this robot has no steerable wheels"):
        wmrdyn.simulate(dd, duration=1.0, dt=0.1, steering_rates=(0.1,))
    car = _robot("car-like")
    with pytest.raises(ValueError, match="velocity: .*no-slip"):  # r must be u tan(delta) / L
        wmrdyn.simulate(car, duration=1.0, dt=0.1, velocity=(0.5, 0.0, 0.0), steering=(0.3,))
    with pytest.raises(ValueError, match=r"steering: expected"):
        wmrdyn.simulate(car, duration=1.0, dt=0.1, steering=(0.3, 0.1))
    with pytest.raises(TypeError, match="wheel_torques: only a WheeledRobot"):
        wmrdyn.simulate(wmrdyn.RigidBody(1.0, 1.0), duration=1.0, dt=0.1, wheel_torques=(1.0,))
