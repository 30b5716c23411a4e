"""Drive presets against published reduced models and textbook kinematics, written out by hand here.

- Differential drive: Dhaouadi and Hatab (2013), the reduced model in (v, omega).
- Mecanum: the equations of the issue with the centroid at the centre; inverse kinematics of
  Lynch and Park, Modern Robotics (2017), eq. 13.10.
- Omni3 and differential drive: the standard wheel-speed formulas.
- Car-like: the bicycle kinematics, Ackermann geometry, and the one-degree-of-freedom reduced model
  M(delta) u_dot + 1/2 M'(delta) delta_dot u = (generalized force), with M from the kinetic energy of
  every part (body and the four wheel spins) written out by hand.
"""

import numpy as np
import sympy
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wmrdyn
from wheeled_cases import finite, point_velocity, unit

pos = lambda lo, hi: st.floats(lo, hi, **finite)  # noqa: E731


@settings(max_examples=50, deadline=None)
@given(
    m_c=pos(1, 40),
    I_c=pos(0.05, 3),
    d=pos(-0.3, 0.3),
    R=pos(0.03, 0.2),
    L=pos(0.1, 0.5),
    m_w=pos(0, 3),
    I_w=pos(0, 0.05),
    I_yaw=pos(0, 0.02),
    v=pos(-2, 2),
    omega=pos(-3, 3),
    tau_L=pos(-5, 5),
    tau_R=pos(-5, 5),
)
def test_differential_drive_reduces_to_the_dhaouadi_hatab_model(m_c, I_c, d, R, L, m_w, I_w, I_yaw, v, omega, tau_L, tau_R):
    robot = wmrdyn.DifferentialDrive(
        wmrdyn.RigidBody(m_c, I_c, (d, 0.0)), R, L, wheel_mass=m_w, wheel_spin_inertia=I_w, wheel_yaw_inertia=I_yaw
    )
    # Dhaouadi & Hatab (2013): m total mass, I yaw inertia about the axle centre
    m = m_c + 2 * m_w
    I = I_c + m_c * d**2 + 2 * m_w * L**2 + 2 * I_yaw
    v_dot = ((tau_R + tau_L) / R + m_c * d * omega**2) / (m + 2 * I_w / R**2)
    omega_dot = ((L / R) * (tau_R - tau_L) - m_c * d * omega * v) / (I + 2 * L**2 * I_w / R**2)
    xi_dot = robot.forward_dynamics([v, 0.0, omega], [tau_L, tau_R])
    np.testing.assert_allclose(xi_dot, [v_dot, 0.0, omega_dot], rtol=1e-10, atol=1e-10)


@settings(max_examples=50, deadline=None)
@given(
    m_c=pos(1, 40),
    I_c=pos(0.05, 3),
    R=pos(0.03, 0.2),
    a=pos(0.1, 0.5),
    b=pos(0.1, 0.5),
    m_w=pos(0, 3),
    I_w=pos(0, 0.05),
    I_yaw=pos(0, 0.02),
    u=pos(-2, 2),
    v=pos(-2, 2),
    r=pos(-3, 3),
    tau=st.lists(pos(-5, 5), min_size=4, max_size=4),
)
def test_mecanum_with_its_centroid_at_the_centre(m_c, I_c, R, a, b, m_w, I_w, I_yaw, u, v, r, tau):
    robot = wmrdyn.Mecanum(wmrdyn.RigidBody(m_c, I_c), R, a, b, wheel_mass=m_w, wheel_spin_inertia=I_w, wheel_yaw_inertia=I_yaw)
    t1, t2, t3, t4 = tau  # front_left, front_right, rear_left, rear_right
    l = a + b
    m = m_c + 4 * m_w
    I = I_c + 4 * m_w * (a**2 + b**2) + 4 * I_yaw
    M = m + 4 * I_w / R**2
    # (m + 4 I_w/R^2) u_dot - m r v = sum(tau)/R, and its two companions
    u_dot = ((t1 + t2 + t3 + t4) / R + m * r * v) / M
    v_dot = ((-t1 + t2 + t3 - t4) / R - m * r * u) / M
    r_dot = (l / R) * (-t1 + t2 - t3 + t4) / (I + 4 * l**2 * I_w / R**2)
    np.testing.assert_allclose(robot.forward_dynamics([u, v, r], tau), [u_dot, v_dot, r_dot], rtol=1e-10, atol=1e-10)


def test_mecanum_inverse_kinematics():
    R, a, b = 0.05, 0.2, 0.15
    robot = wmrdyn.Mecanum(wmrdyn.RigidBody(10.0, 0.5), R, a, b)
    l = a + b
    rng = np.random.default_rng(0)
    for u, v, r in rng.uniform(-2, 2, (10, 3)):
        phi = robot.wheel_rates([u, v, r])
        # the layout: R phi_dot = [u - v - l r, u + v + l r, u + v - l r, u - v + l r]
        np.testing.assert_allclose(R * phi, [u - v - l * r, u + v + l * r, u + v - l * r, u - v + l * r], atol=1e-13)
        # Modern Robotics eq. 13.10, V_b = (omega, v_x, v_y), wheels 1..4 = FL, FR, RR, RL
        H0 = np.array([[-l, 1, -1], [l, 1, 1], [l, 1, -1], [-l, 1, 1]]) / R
        np.testing.assert_allclose(phi[[0, 1, 3, 2]], H0 @ [r, u, v], atol=1e-12)


def test_omni3_wheel_speeds():
    R, rho = 0.04, 0.15
    robot = wmrdyn.Omni3(wmrdyn.RigidBody(6.0, 0.2), R, rho)
    theta = 2 * np.pi * np.arange(3) / 3
    for xi in np.random.default_rng(1).uniform(-2, 2, (10, 3)):
        u, v, r = xi
        phi = robot.wheel_rates(xi)
        # R phi_i = -sin(theta_i) u + cos(theta_i) v + rho r
        np.testing.assert_allclose(R * phi, -np.sin(theta) * u + np.cos(theta) * v + rho * r, atol=1e-13)
        # and the speed of each wheel centre along its counter-clockwise tangent
        for i in range(3):
            p = rho * unit(theta[i])
            assert R * phi[i] == pytest.approx(point_velocity(xi, p) @ unit(theta[i] + np.pi / 2), abs=1e-13)


def test_differential_drive_kinematics():
    R, L = 0.06, 0.2
    robot = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(8.0, 0.3, (0.1, 0.05)), R, L)
    for u, r in np.random.default_rng(2).uniform(-2, 2, (10, 2)):
        phi_L, phi_R = robot.wheel_rates([u, 0.0, r])
        assert R * (phi_R + phi_L) / 2 == pytest.approx(u, abs=1e-13)
        assert R * (phi_R - phi_L) / (2 * L) == pytest.approx(r, abs=1e-13)
    np.testing.assert_allclose(robot.constraint_matrix(), [[0, 1, 0], [0, 1, 0]], atol=0)


@pytest.mark.parametrize("delta", [-0.9, -0.3, 0.0, 0.2, 0.7])
def test_car_like_bicycle_kinematics_and_ackermann_geometry(delta):
    R, Lb, t = 0.08, 0.6, 0.22
    robot = wmrdyn.CarLike(wmrdyn.RigidBody(25.0, 1.2, (0.3, 0.0)), R, Lb, t)
    S = robot.mobility_matrix([delta])
    assert S.shape == (3, 1)
    # admissible motion: xi = u (1, 0, tan(delta) / L)
    np.testing.assert_allclose(S[:, 0] / S[0, 0], [1.0, 0.0, np.tan(delta) / Lb], atol=1e-12)
    xi = 1.7 * S[:, 0] / S[0, 0]
    u, r = xi[0], xi[2]
    phi = robot.wheel_rates(xi, [delta])
    np.testing.assert_allclose(R * phi[:2], [u - t * r, u + t * r], atol=1e-12)
    # each front wheel rolls with its centre's speed, in the direction it is steered
    beta_L, beta_R = robot.steering_angles([delta])
    for rate, p, beta in ((phi[2], (Lb, t), beta_L), (phi[3], (Lb, -t), beta_R)):
        vp = point_velocity(xi, p)
        assert R * rate == pytest.approx(vp @ unit(beta), abs=1e-12)
        assert abs(R * rate) == pytest.approx(np.linalg.norm(vp), abs=1e-12)
    # Ackermann: the front axles pass through the centre of rotation on the rear axle's line
    if delta != 0.0:
        icr = np.array([0.0, Lb / np.tan(delta)])
        for p, beta in (((Lb, t), beta_L), ((Lb, -t), beta_R)):
            assert (icr - p) @ unit(beta) == pytest.approx(0.0, abs=1e-12)


@settings(max_examples=50, deadline=None)
@given(
    m_c=pos(5, 40),
    I_c=pos(0.2, 3),
    x_c=pos(0, 0.6),
    y_c=pos(-0.1, 0.1),
    R=pos(0.04, 0.15),
    Lb=pos(0.3, 1.0),
    t=pos(0.1, 0.4),
    m_w=pos(0, 3),
    I_w=pos(0, 0.05),
    I_yaw=pos(0, 0.02),
    delta=pos(-0.6, 0.6),
    delta_dot=pos(-1, 1),
    u=pos(-2, 2),
    tau_L=pos(-3, 3),
    tau_R=pos(-3, 3),
)
def test_car_like_reduces_to_its_one_degree_of_freedom_model(
    m_c, I_c, x_c, y_c, R, Lb, t, m_w, I_w, I_yaw, delta, delta_dot, u, tau_L, tau_R
):
    robot = wmrdyn.CarLike(
        wmrdyn.RigidBody(m_c, I_c, (x_c, y_c)), R, Lb, t, wheel_mass=m_w, wheel_spin_inertia=I_w, wheel_yaw_inertia=I_yaw
    )
    k = np.tan(delta) / Lb  # r = k u
    dk = 1 / (Lb * np.cos(delta) ** 2)
    # T = 1/2 M(delta) u^2: body (about the rear axle centre B) plus the four wheel spins, whose centre
    # speeds are |u| (1 -+ t k) at the rear and |u| sqrt((1 -+ t k)^2 + (L k)^2) at the front
    m = m_c + 4 * m_w
    I_B = I_c + m_c * (x_c**2 + y_c**2) + 2 * m_w * t**2 + 2 * m_w * (Lb**2 + t**2) + 4 * I_yaw
    M = m - 2 * m_c * y_c * k + I_B * k**2 + (I_w / R**2) * (4 * (1 + t**2 * k**2) + 2 * Lb**2 * k**2)
    dM = (-2 * m_c * y_c + 2 * I_B * k + (I_w / R**2) * (8 * t**2 * k + 4 * Lb**2 * k)) * dk
    force = (tau_L * (1 - t * k) + tau_R * (1 + t * k)) / R  # power / u of the rear wheel torques
    # The front wheels also yaw at beta_dot_i about their steering axes: T gains
    # sum_i I_yaw (r beta_dot_i + 1/2 beta_dot_i^2), and the steering actuators' torques
    # I_yaw (r_dot + beta_ddot_i) do work at beta_dot_i. The power balance dT/dt = F u + sum_i tau_i beta_dot_i
    # then leaves M u_dot = F - 1/2 dM/dt u - sum_i I_yaw k beta_ddot_i, with beta_i(delta) the
    # Ackermann angles and beta_ddot_i = beta_i''(delta) delta_dot^2 (delta_ddot = 0).
    d = sympy.Symbol("delta")
    beta_ddot = 0.0
    for side in (1, -1):
        beta = sympy.atan2(Lb * sympy.sin(d), Lb * sympy.cos(d) - side * t * sympy.sin(d))
        beta_ddot += float(sympy.diff(beta, d, 2).subs(d, delta)) * delta_dot**2
    u_dot = (force - 0.5 * dM * delta_dot * u - I_yaw * k * beta_ddot) / M
    xi_dot = robot.forward_dynamics([u, 0.0, k * u], [tau_L, tau_R], steering=[delta], steering_rates=[delta_dot])
    np.testing.assert_allclose(xi_dot, [u_dot, 0.0, k * u_dot + dk * delta_dot * u], rtol=1e-9, atol=1e-9)


def test_presets_validate_their_own_parameters():
    body = wmrdyn.RigidBody(5.0, 0.3)
    cases = [
        (lambda: wmrdyn.DifferentialDrive(body, 0.0, 0.2), "wheel_radius"),
        (lambda: wmrdyn.DifferentialDrive(body, 0.05, -0.2), "half_track"),
        (lambda: wmrdyn.Mecanum(body, 0.05, 0.2, float("inf")), "half_width"),
        (lambda: wmrdyn.Omni3(body, 0.05, 0.2, wheel_mass=-1.0), "wheel_mass"),
        (lambda: wmrdyn.CarLike(body, 0.05, 0.0, 0.2), "wheelbase"),
        (lambda: wmrdyn.CarLike(body, 0.05, 0.5, 0.2, wheel_spin_inertia=-1e-3), "wheel_spin_inertia"),
    ]
    for make, field in cases:
        with pytest.raises(ValueError, match=rf"^{field}: "):
            make()


def test_presets_are_wheeled_robots_with_their_parameters():
    body = wmrdyn.RigidBody(5.0, 0.3, (0.05, 0.0))
    car = wmrdyn.CarLike(body, 0.05, 0.5, 0.2, wheel_mass=0.4)
    assert isinstance(car, wmrdyn.WheeledRobot)
    assert (car.wheelbase, car.half_track, car.wheel_mass) == (0.5, 0.2, 0.4)
    assert car.n_inputs == 2 and car.driven_wheels == (0, 1) and car.steering_size == 1
    assert "CarLike(chassis=RigidBody(mass=5.0" in repr(car) and "wheelbase=0.5" in repr(car)
    with pytest.raises(AttributeError):
        car.wheelbase = 1.0


# -- the names of a preset's signals ---------------------------------------------------------------------


def test_the_presets_name_their_signals_and_states_by_their_wheels():
    body = wmrdyn.RigidBody(10.0, 0.5, (0.05, 0.0))
    dd = wmrdyn.DifferentialDrive(body, 0.05, 0.2).dynamics(batch=False)
    assert dd.labels == {"wheel_torques": ("left", "right"), "wheel_rates": ("left", "right"), "constraint_forces": ("left", "right")}
    assert dd.units["wheel_torques"] == "N m" and dd.units["constraint_forces"] == "N"
    castor = wmrdyn.DifferentialDrive(body, 0.05, 0.2, castor=(0.15, 0.0)).dynamics(batch=False)
    assert castor.state[6:] == ("castor",) and castor.labels["wheel_rates"] == ("left", "right", "castor")
    two = wmrdyn.DifferentialDrive(body, 0.05, 0.2, castor=[(0.15, 0.0), (-0.15, 0.0)]).dynamics(batch=False)
    assert two.state[6:] == ("castor_0", "castor_1") and two.labels["castor_angles"] == ("castor_0", "castor_1")
    car = wmrdyn.CarLike(body, 0.08, 0.6, 0.22, wheel_spin_inertia=2.6e-3).dynamics(batch=False)
    assert car.labels["wheel_torques"] == ("rear_left", "rear_right")
    assert car.labels["steering_angles"] == ("front_left", "front_right")
    assert "steering" not in car.labels and car.state[6:] == ("s_0",)  # the linkage's one state is no wheel's
    steered = wmrdyn.WheeledRobot(body, [wmrdyn.SteerableWheel((0.3, 0.0), 0.0, 0.05, driven=True), wmrdyn.FixedWheel((0.0, 0.2), 0.0, 0.05),
                                         wmrdyn.FixedWheel((0.0, -0.2), 0.0, 0.05)]).dynamics(batch=False)  # fmt: skip
    assert steered.labels == {} and steered.state[6:] == ("s_0",)  # a robot of the user's: numbered
    skid = wmrdyn.SkidSteer(body, 0.08, 0.2, 0.2, wheel_spin_inertia=1e-3, ground=wmrdyn.Coulomb(0.6)).dynamics(batch=False)
    assert skid.labels["wheel_torques"] == ("left", "right")  # each drives one side's pair
    assert skid.labels["slip_ratios"] == ("front_left", "front_right", "rear_left", "rear_right")
    assert skid.state[6:] == ("omega_left", "omega_right")  # one spin per side: the pairs are geared together
    assert skid.units["slip_ratios"] == "1" and skid.units["tyre_dissipation"] == "W"
    assert wmrdyn.Omni3(body, 0.05, 0.2).dynamics(batch=False).labels == {}  # its wheels have no names
