"""WheeledRobot: composite body, kinematics, mobility types, and the constrained dynamics.

References: kinetic energy summed particle by particle; A_dot by finite differences of A; the power of
each wheel's lateral ground force from rigid-body kinematics; dT/dt by finite differences along the
motion; Newton's law for the centroid (RigidBody.centroid_acceleration).
"""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wmrdyn
from wheeled_cases import ALL, chassis, finite, make, point_velocity, robots, states, unit
from wmrdyn import FixedWheel, SteerableWheel, WheeledRobot


def _theta(robot, i, steering):
    w = robot.wheels[i]
    if w.steerable:
        beta = robot.steering_angles(steering)
        return w.orientation + beta[robot._steerable.index(i)]
    return w.orientation


# -- the composite body and the kinetic energy --------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_composite_body_has_the_kinetic_energy_of_its_parts(data):
    robot = data.draw(robots())
    xi = np.array(data.draw(st.tuples(*[st.floats(-2, 2, **finite)] * 3)))
    # chassis, plus each wheel as a point mass at its centre and a disc yawing at r
    T = robot.chassis.kinetic_energy(xi)
    for w in robot.wheels:
        vp = point_velocity(xi, w.position)
        T += 0.5 * w.mass * vp @ vp + 0.5 * w.yaw_inertia * xi[2] ** 2
    assert robot.body.kinetic_energy(xi) == pytest.approx(T, rel=1e-12, abs=1e-12)
    assert robot.body.mass == pytest.approx(robot.chassis.mass + sum(w.mass for w in robot.wheels))


@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_kinetic_energy_adds_the_wheel_spins(data):
    robot = data.draw(robots())
    xi, _, s, _, _ = data.draw(states(robot))
    # spin rate of each standard wheel from the velocity of its centre along its rolling direction
    spin = 0.0
    for i, w in enumerate(robot.wheels):
        if w.is_castor:
            continue
        direction = _theta(robot, i, s) + getattr(w, "roller_angle", 0.0)
        phi_dot = point_velocity(xi, w.position) @ unit(direction) / (w.radius * np.cos(getattr(w, "roller_angle", 0.0)))
        spin += 0.5 * w.spin_inertia * phi_dot**2
    assert robot.kinetic_energy(xi, s) == pytest.approx(robot.body.kinetic_energy(xi) + spin, rel=1e-10, abs=1e-12)
    # D_w = D + H^T I_w H
    H = robot.wheel_rate_matrix(s)
    I_w = np.diag([w.spin_inertia for w in robot.wheels])
    np.testing.assert_allclose(robot.inertia_matrix(s), robot.body.inertia_matrix() + H.T @ I_w @ H, rtol=1e-12, atol=1e-14)


# -- kinematics -------------------------------------------------------------------------------------


@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_admissible_velocities_keep_every_standard_wheel_from_slipping_sideways(data):
    robot = data.draw(robots())
    xi, _, s, _, _ = data.draw(states(robot))
    S = robot.mobility_matrix(s)
    assert S.shape == (3, robot.degree_of_mobility)
    np.testing.assert_allclose(S.T @ S, np.eye(robot.degree_of_mobility), atol=1e-12)
    np.testing.assert_allclose(robot.constraint_matrix(s) @ xi, 0.0, atol=1e-12)
    for i in robot.constrained_wheels:
        n = unit(_theta(robot, i, s) + np.pi / 2)
        assert point_velocity(xi, robot.wheels[i].position) @ n == pytest.approx(0.0, abs=1e-12)


def test_input_matrix_is_the_transpose_of_the_driven_wheel_rates():
    robot = make("tricycle", wmrdyn.RigidBody(5.0, 0.3, (0.1, 0.0)))
    assert robot.driven_wheels == (2,)
    B = robot.input_matrix([0.2])
    np.testing.assert_allclose(B[:, 0], robot.wheel_rate_matrix([0.2])[2])
    # virtual power: torque w at rate phi_dot gives w phi_dot = (B w) . xi
    xi = robot.mobility_matrix([0.2]) @ [1.3]
    w = np.array([0.7])
    assert (B @ w) @ xi == pytest.approx(w @ robot.wheel_rates(xi, [0.2])[[2]])


def test_castor_wheel_rates_follow_their_angle():
    robot = make("castor-drive", wmrdyn.RigidBody(5.0, 0.3))
    xi = np.array([0.4, 0.0, 0.5])
    for c in (0.0, 0.8):
        rate = robot.wheel_rates(xi, castor=[c])[2]
        castor = robot.wheels[2]
        assert rate == pytest.approx(point_velocity(xi, castor.position) @ unit(castor.orientation + c) / castor.radius)
    np.testing.assert_allclose(robot.castor_rates(xi, [0.8]), [robot.wheels[2].steering_rate_row(0.8) @ xi])


# -- mobility and steerability ------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kind, expected",
    [
        ("differential-drive", (2, 0)),
        ("car-like", (1, 1)),
        ("omni3", (3, 0)),
        ("mecanum", (3, 0)),
        ("castor-drive", (2, 0)),
        ("tricycle", (1, 1)),
        ("two-steer", (1, 2)),
        ("steer-omni", (2, 1)),
    ],
)
def test_types(kind, expected):
    robot = make(kind, wmrdyn.RigidBody(10.0, 0.5))
    assert robot.type == expected
    assert (robot.degree_of_mobility, robot.degree_of_steerability) == expected


def test_a_layout_that_cannot_move_is_rejected():
    body = wmrdyn.RigidBody(5.0, 0.3)
    # three fixed wheels whose axles x = 0, y = 0 and y = -x - 0.6 do not meet in one point
    wheels = [FixedWheel((0.0, 0.2), 0.0, 0.05), FixedWheel((0.4, 0.0), np.pi / 2, 0.05), FixedWheel((-0.3, -0.3), np.pi / 4, 0.05)]
    with pytest.raises(ValueError, match="cannot move.*degree of mobility 0"):
        WheeledRobot(body, wheels)
    # three independently steered wheels: rank 3 for generic angles
    steer = [SteerableWheel((0.3, 0.0), 0.0, 0.05), SteerableWheel((-0.2, 0.2), 0.0, 0.05), SteerableWheel((-0.2, -0.2), 0.0, 0.05)]
    with pytest.raises(ValueError, match="linkage"):
        WheeledRobot(body, steer)
    # with the third axle through the meeting point B of the other two, the robot turns about B
    p = (0.4, 0.3)
    turning = WheeledRobot(body, wheels[:2] + [FixedWheel(p, np.arctan2(p[1], p[0]) + np.pi / 2, 0.05)])
    assert turning.type == (1, 0)
    np.testing.assert_allclose(np.abs(turning.mobility_matrix()[:, 0]), [0.0, 0.0, 1.0], atol=1e-12)


def test_bad_construction():
    body = wmrdyn.RigidBody(5.0, 0.3)
    with pytest.raises(TypeError, match="chassis"):
        WheeledRobot(1.0, [FixedWheel((0, 0), 0, 1)])
    with pytest.raises(ValueError, match="wheels"):
        WheeledRobot(body, [])
    with pytest.raises(TypeError, match=r"wheels\[1\]"):
        WheeledRobot(body, [FixedWheel((0, 0), 0, 1), "wheel"])
    with pytest.raises(ValueError, match="linkage"):
        WheeledRobot(body, [SteerableWheel((0, 0), 0, 1)], linkage=wmrdyn.AckermannSteering(0.5, 0.2))
    robot = make("differential-drive", body)
    with pytest.raises(ValueError, match="steering: this robot has no steerable wheels"):
        robot.forward_dynamics([1.0, 0.0, 0.0], [0.0, 0.0], steering=[0.1])
    with pytest.raises(ValueError, match="wheel_torques"):
        robot.forward_dynamics([1.0, 0.0, 0.0], [0.0, 0.0, 0.0])
    with pytest.raises(AttributeError, match="immutable"):
        robot.wheels = ()


# -- the constrained dynamics ------------------------------------------------------------------------


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_constraints_hold_at_the_acceleration_level(data):
    robot = data.draw(robots())
    xi, w, s, s_dot, tau = data.draw(states(robot))
    xi_dot = robot.forward_dynamics(xi, w, steering=s, steering_rates=s_dot, tau=tau)
    if s is None:
        A_dot = np.zeros((robot.n_constraints, 3))
    else:  # A_dot by central differences of A along the steering motion
        h = 1e-6
        A_dot = (robot.constraint_matrix(s + h * s_dot) - robot.constraint_matrix(s - h * s_dot)) / (2 * h)
        np.testing.assert_allclose(robot.constraint_matrix_rate(s, s_dot), A_dot, atol=1e-7)
    scale = 1 + np.abs(xi_dot).max() + np.abs(xi).max() ** 2
    np.testing.assert_allclose(robot.constraint_matrix(s) @ xi_dot + A_dot @ xi, 0.0, atol=1e-7 * scale)


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_constraint_forces_do_no_work(data):
    robot = data.draw(robots())
    xi, w, s, s_dot, tau = data.draw(states(robot))
    lam = robot.constraint_forces(xi, w, steering=s, steering_rates=s_dot, tau=tau)
    assert lam.shape == (robot.n_constraints,)
    # each lateral force lambda_j n_j acts at its wheel, which moves with v_p: power lambda_j n_j . v_p
    power = sum(
        lam[j] * unit(_theta(robot, i, s) + np.pi / 2) @ point_velocity(xi, robot.wheels[i].position)
        for j, i in enumerate(robot.constrained_wheels)
    )
    assert power == pytest.approx(0.0, abs=1e-9 * (1 + np.abs(lam).sum()) * (1 + np.abs(xi).sum()))


@settings(max_examples=40, deadline=None)
@given(data=st.data())
def test_power_balance_dT_dt_equals_the_power_of_the_wheel_torques(data):
    robot = data.draw(robots())
    xi, w, s, s_dot, tau = data.draw(states(robot))
    xi_dot = robot.forward_dynamics(xi, w, steering=s, steering_rates=s_dot, tau=tau)
    # dT/dt along the motion (xi, s) by central differences, T including the wheel spins
    h = 1e-5
    step = (lambda sign: None) if s is None else (lambda sign: s + sign * h * s_dot)
    # T also holds the steered wheels' yaw, sum_i I_yaw,i (r beta_dot_i + 1/2 beta_dot_i^2) (at s_ddot = 0)
    rates = None if s is None else s_dot
    dT = (robot.kinetic_energy(xi + h * xi_dot, step(1), rates) - robot.kinetic_energy(xi - h * xi_dot, step(-1), rates)) / (2 * h)
    phi_dot = robot.wheel_rates(xi, s)[list(robot.driven_wheels)]
    power = w @ phi_dot + tau @ xi
    if s is not None:  # and the steering actuators deliver tau_steer,i beta_dot_i, tau_steer,i = I_yaw,i (r_dot + beta_ddot_i)
        beta_dot = robot.linkage.jacobian(s) @ s_dot
        power += (_yaw_inertias(robot) * (xi_dot[2] + _beta_ddot(robot, s, s_dot))) @ beta_dot
    assert dT == pytest.approx(power, rel=1e-6, abs=1e-6 * (1 + abs(power)))


@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_lateral_ground_forces_give_the_centroid_its_acceleration(data):
    # Newton for the whole robot of the "differential-drive" and "castor-drive" kinds, wheels without
    # spin inertia: the ground's lateral forces are the only lateral forces, F_y = m a_cy.
    body = data.draw(chassis())
    robot = make(
        data.draw(st.sampled_from(["differential-drive", "castor-drive"])),
        body,
        0.06,
        dict(wheel_mass=data.draw(st.floats(0, 2, **finite))),
    )
    xi, w, _, _, _ = data.draw(states(robot))
    xi_dot = robot.forward_dynamics(xi, w)
    lam = robot.constraint_forces(xi, w)
    a_c = robot.body.centroid_acceleration(xi, xi_dot)
    assert lam.sum() == pytest.approx(robot.body.mass * a_c[1], rel=1e-9, abs=1e-9)
    # the coaxial wheels' lateral forces are statically indeterminate: least norm splits them evenly
    assert lam[0] == pytest.approx(lam[1], rel=1e-9, abs=1e-9)


@settings(max_examples=30, deadline=None)
@given(data=st.data())
def test_inverse_dynamics_inverts_forward_dynamics(data):
    robot = data.draw(robots())
    xi, w, s, s_dot, tau = data.draw(states(robot))
    xi_dot = robot.forward_dynamics(xi, w, steering=s, steering_rates=s_dot, tau=tau)
    w_back = robot.inverse_dynamics(xi, xi_dot, steering=s, steering_rates=s_dot, tau=tau)
    np.testing.assert_allclose(
        robot.forward_dynamics(xi, w_back, steering=s, steering_rates=s_dot, tau=tau), xi_dot, atol=1e-8 * (1 + np.abs(xi_dot).max())
    )
    # least norm: w_back has no component in the torques that produce no admissible force
    SB = robot.mobility_matrix(s).T @ robot.input_matrix(s)
    _, sv, Vt = np.linalg.svd(SB)
    null = Vt[np.sum(sv > 1e-9 * sv.max()) :]
    np.testing.assert_allclose(null @ w_back, 0.0, atol=1e-8 * (1 + np.abs(w).max()))
    if robot.n_inputs == robot.degree_of_mobility:
        np.testing.assert_allclose(w_back, w, rtol=1e-8, atol=1e-8)


def test_everything_batches_over_states():
    robot = make("car-like", wmrdyn.RigidBody(12.0, 0.6, (0.2, 0.03)), opts=dict(wheel_spin_inertia=0.01, wheel_mass=0.5))
    rng = np.random.default_rng(1)
    s = rng.uniform(-0.5, 0.5, (4, 5, 1))
    s_dot = rng.uniform(-1, 1, (4, 5, 1))
    xi = (robot.mobility_matrix(s) @ rng.uniform(-1, 1, (4, 5, 1, 1)))[..., 0]
    w = rng.uniform(-1, 1, (4, 5, 2))
    xi_dot = robot.forward_dynamics(xi, w, steering=s, steering_rates=s_dot)
    lam = robot.constraint_forces(xi, w, steering=s, steering_rates=s_dot)
    assert xi_dot.shape == (4, 5, 3) and lam.shape == (4, 5, 4)
    for idx in [(0, 0), (3, 4), (2, 1)]:
        np.testing.assert_allclose(
            xi_dot[idx], robot.forward_dynamics(xi[idx], w[idx], steering=s[idx], steering_rates=s_dot[idx]), rtol=1e-12, atol=1e-12
        )
        np.testing.assert_allclose(
            lam[idx], robot.constraint_forces(xi[idx], w[idx], steering=s[idx], steering_rates=s_dot[idx]), rtol=1e-12, atol=1e-12
        )
    assert robot.inverse_dynamics(xi, xi_dot, steering=s, steering_rates=s_dot).shape == (4, 5, 2)
    assert robot.kinetic_energy(xi, s).shape == (4, 5)
    assert robot.wheel_rates(xi, s).shape == (4, 5, 4)


def test_batched_chassis_parameters_give_one_robot_each():
    masses = np.array([5.0, 10.0, 20.0])
    robots_ = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(masses, 0.4, (0.1, 0.0)), 0.05, 0.2, wheel_spin_inertia=0.01)
    xi = np.array([0.5, 0.0, 0.3])
    xi_dot = robots_.forward_dynamics(xi, [0.2, 0.4])
    for k, m in enumerate(masses):
        one = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(m, 0.4, (0.1, 0.0)), 0.05, 0.2, wheel_spin_inertia=0.01)
        np.testing.assert_allclose(xi_dot[k], one.forward_dynamics(xi, [0.2, 0.4]), rtol=1e-12)


def test_draw_footprint_draws_the_outline_and_every_wheel():
    from matplotlib.figure import Figure

    for kind in ALL:
        robot = make(kind, wmrdyn.RigidBody(10.0, 0.5, (0.05, 0.0)))
        ax = Figure().subplots()
        artists = robot.draw_footprint(ax, (1.0, 2.0, 0.5), steering=[0.2] * robot.steering_size or None)
        assert len(ax.patches) == 1 + robot.n_wheels  # outline + one rectangle per wheel
        assert len(artists) >= 2 + robot.n_wheels
        # the outline surrounds every wheel centre, placed in I by the pose
        outline = ax.patches[0].get_path().vertices
        c, s = np.cos(0.5), np.sin(0.5)
        for w in robot.wheels:
            x, y = 1.0 + c * w.position[0] - s * w.position[1], 2.0 + s * w.position[0] + c * w.position[1]
            assert outline[:, 0].min() - 1e-9 <= x <= outline[:, 0].max() + 1e-9
            assert outline[:, 1].min() - 1e-9 <= y <= outline[:, 1].max() + 1e-9


@settings(max_examples=30, deadline=None)
def _beta_ddot(robot, s, s_dot, h=1e-6):
    """The steered wheels' beta_ddot = (d^2 beta/ds^2)[s_dot, s_dot] at s_ddot = 0, by differences."""
    return (robot.linkage.jacobian(s + h * s_dot) - robot.linkage.jacobian(s - h * s_dot)) @ s_dot / (2 * h)


def _yaw_inertias(robot):
    return np.array([w.yaw_inertia for w in robot.wheels if w.kind == "steerable"])


def _steering_reaction(robot, s, s_dot):
    """(0, 0, sum_i I_yaw,i beta_ddot_i): the steering actuators' reaction on the chassis."""
    if s is None:
        return np.zeros(3)
    return np.array([0.0, 0.0, _yaw_inertias(robot) @ _beta_ddot(robot, s, s_dot)])


@given(data=st.data())
def test_spin_inertias_add_no_velocity_terms_on_admissible_motions(data):
    # n_w = n + H^T I_w H_dot xi; H_dot = 0 for fixed wheels, and for steered ones H_dot xi is
    # (beta_dot / R) times the no-slip row times xi, which vanishes when A xi = 0.
    robot = data.draw(robots())
    xi, _, s, s_dot, _ = data.draw(states(robot))
    # (besides the steered wheels' yaw: the steering actuators' reaction, sum_i I_yaw,i beta_ddot_i on r)
    n = robot.body.nonlinear_forces(xi) + _steering_reaction(robot, s, s_dot)
    np.testing.assert_allclose(robot.nonlinear_forces(xi, s, s_dot), n, atol=1e-7 * (1 + np.abs(n).max()))
    if s is not None:  # the term itself is computed: off the admissible set it does not vanish
        h = 1e-6
        H_dot = (robot.wheel_rate_matrix(s + h * s_dot) - robot.wheel_rate_matrix(s - h * s_dot)) / (2 * h)
        I_w = np.array([w.spin_inertia for w in robot.wheels])
        off = xi + np.array([0.0, 0.3, 0.0])
        expected = (
            robot.body.nonlinear_forces(off) + robot.wheel_rate_matrix(s).T @ (I_w * (H_dot @ off)) + _steering_reaction(robot, s, s_dot)
        )
        np.testing.assert_allclose(robot.nonlinear_forces(off, s, s_dot), expected, rtol=1e-6, atol=1e-6)
