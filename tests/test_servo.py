"""Steering servos (``servo=``, wmrdyn.wheeled.servo) against what does not come from the code:

- a step steer follows the closed-form exponential s(t) = c (1 - exp(-t / T)) where the rate limit does
  not bind, and a ramp at exactly r_max then the exponential from where it stops binding, by hand (RK4,
  a fine step, to 1e-9), on ideal rolling and on a tyre law;
- the energy balance with the servo's work: int (B w + tau) . xi dt + int tau_steer . beta_dot dt = Delta T
  on a car with yawing front wheels under a table of commands (which checks s_ddot, the clips' switch
  included: the steering reaction on the chassis needs it);
- a second-order servo (``natural_frequency``, ``damping``; its steering rate a state): a step steer follows
  the closed-form step response of a damped second-order system, under-, critically and over-damped, to
  1e-9 where the rate limit does not bind; where it binds the rate rises along the rate loop's exponential
  to r_max and never passes it; its work balances the kinetic energy; the robot's other states unchanged;
- bad parameters and misplaced servos refused, naming the field; the ``[actuators.servo]`` table, both orders;
- compiled kernels = the NumPy twin, a car with motors of L > 0 and a servo (second-order on ideal rolling,
  first-order on a tyre law).
"""

from __future__ import annotations

import numpy as np
import pytest
import tomllib

import wmrdyn
from wmrdyn import CarLike, DCMotor, LinearTyre, RigidBody, SteeringServo
from wmrdyn.engine.protocol import HAVE_NUMBA
from wmrdyn.engine.simulate import describe
from wmrdyn.io.scenario import ScenarioError, parse_scenario

T, R_MAX = 0.05, 2.0
CHASSIS = RigidBody(10.0, 0.5, (0.2, 0.0))
WHEEL = dict(wheel_mass=0.3, wheel_spin_inertia=1e-3, wheel_yaw_inertia=2e-4)


def _car(servo=SteeringServo(T, R_MAX), **options):
    return CarLike(CHASSIS, 0.06, 0.5, 0.2, servo=servo, **WHEEL, **options)


def _trapezoid(t, y):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


@pytest.mark.parametrize("ground", [None, LinearTyre(10.0, 8.0)], ids=["ideal rolling", "tyre law"])
def test_a_step_steer_follows_the_closed_form_exponential(ground):
    """|c| / T = 1.6 rad/s < r_max: s = c (1 - exp(-t / T)), s_dot = c / T exp(-t / T)."""
    c = 0.08
    dt = T / 200 if ground is None else T / 500  # (the tyres' own modes want the shorter step)
    tr = wmrdyn.simulate(_car(ground=ground), duration=6 * T, dt=dt, wheel_torques=[1.0, 1.0], steering_commands=[c],
                         velocity=[1.0, 0.0, 0.0], method="rk4", backend="numpy", progress=False)  # fmt: skip
    np.testing.assert_allclose(tr.extra["steering"][:, 0], c * (1.0 - np.exp(-tr.t / T)), rtol=0, atol=1e-9 * c)
    np.testing.assert_allclose(tr.extra["steering_rates"][:, 0], c / T * np.exp(-tr.t / T), rtol=0, atol=1e-9 * c / T)
    np.testing.assert_array_equal(tr.extra["steering_commands"][:, 0], c)
    assert tr.velocity[-1, 2] > 0.05  # the car turns left


def test_a_large_step_ramps_at_the_rate_limit_then_lags():
    """|c| / T = 12 rad/s > r_max: s = r_max t until c - s = r_max T (t1 = c / r_max - T), then
    s = c - r_max T exp(-(t - t1) / T); t1 falls on a step, so RK4 sees no kink inside one."""
    c = 0.6
    t1 = c / R_MAX - T  # 0.25 s
    dt = T / 200
    tr = wmrdyn.simulate(_car(), duration=t1 + 5 * T, dt=dt, wheel_torques=[1.0, 1.0], steering_commands=[c],
                         velocity=[1.0, 0.0, 0.0], method="rk4", backend="numpy", progress=False)  # fmt: skip
    t, s = tr.t, tr.extra["steering"][:, 0]
    exact = np.where(t <= t1, R_MAX * t, c - R_MAX * T * np.exp(-(t - t1) / T))
    np.testing.assert_allclose(s, exact, rtol=0, atol=1e-9 * c)
    ramp = t < t1 - dt / 2
    np.testing.assert_allclose(tr.extra["steering_rates"][ramp, 0], R_MAX, rtol=1e-15)
    assert np.all(np.abs(tr.extra["steering_rates"]) <= R_MAX * (1 + 1e-15))


def test_the_angle_limit_clips_the_command():
    tr = wmrdyn.simulate(_car(SteeringServo(T, angle_limit=0.3)), duration=10 * T, dt=T / 100, wheel_torques=[1.0, 1.0],
                         steering_commands=[0.9], backend="numpy", progress=False)  # fmt: skip
    np.testing.assert_allclose(tr.extra["steering"][:, 0], 0.3 * (1.0 - np.exp(-tr.t / T)), rtol=0, atol=1e-8)


def _servo_work_residuals(servo, dt):
    """A car with yawing front wheels (I_yaw = 0.05 kg m^2) under a table of commands (the lag, the ramp, the
    lock and a moving command: c_dot in s_ddot), at two sample spacings: the relative residuals of
    (work of the wheel torques) + (work of the steering torques) = Delta T, and the run."""
    car = CarLike(CHASSIS, 0.06, 0.5, 0.2, wheel_mass=0.3, wheel_spin_inertia=1e-3, wheel_yaw_inertia=0.05, servo=servo)
    commands = wmrdyn.InputTable([0.0, 0.1, 0.3, 0.5], [[0.0], [0.4], [0.7], [-0.3]])
    residuals = []
    for save_every in (8, 4):
        tr = wmrdyn.simulate(car, duration=0.6, dt=dt, wheel_torques=[1.0, 0.5], steering_commands=commands, velocity=[1.0, 0.0, 0.0],
                             save_every=save_every, method="rk4", backend="numpy", progress=False)  # fmt: skip
        e = tr.extra
        beta_dot = car.steering_angle_rates(e["steering"], e["steering_rates"])
        wheels = _trapezoid(tr.t, np.sum(tr.tau * tr.velocity, axis=-1))
        steering = _trapezoid(tr.t, np.sum(e["steering_torques"] * beta_dot, axis=-1))
        dT = tr.kinetic_energy[-1] - tr.kinetic_energy[0]
        assert abs(steering) > 0.02 * dT  # the servo's work is not negligible
        residuals.append(abs(wheels + steering - dT) / dT)
    return residuals, tr


def test_the_energy_balance_counts_the_servos_work():
    """The first-order servo: the steering torques I_yaw (r_dot + beta_ddot), the work balances Delta T."""
    residuals, tr = _servo_work_residuals(SteeringServo(T, R_MAX, angle_limit=0.5), 2.5e-5)
    assert np.max(np.abs(tr.extra["steering_rates"])) == pytest.approx(R_MAX, rel=1e-12)  # the limit bound
    assert np.max(tr.extra["steering"]) <= 0.5
    assert residuals[1] < 1e-4 and residuals[1] < 0.5 * residuals[0]


# -- the second-order servo -------------------------------------------------------------------------------

W_N = 40.0  # [rad/s]


def _step_response(c, wn, zeta, t):
    """(s, s_dot) of s_ddot = wn^2 (c - s) - 2 zeta wn s_dot from rest, by hand."""
    if zeta < 1:
        wd = wn * np.sqrt(1 - zeta * zeta)
        e = np.exp(-zeta * wn * t)
        s = c * (1 - e * (np.cos(wd * t) + zeta / np.sqrt(1 - zeta * zeta) * np.sin(wd * t)))
        return s, c * wn * wn / wd * e * np.sin(wd * t)
    if zeta == 1:
        e = np.exp(-wn * t)
        return c * (1 - e * (1 + wn * t)), c * wn * wn * t * e
    r1, r2 = -wn * (zeta - np.sqrt(zeta * zeta - 1)), -wn * (zeta + np.sqrt(zeta * zeta - 1))
    s = c * (1 - (r2 * np.exp(r1 * t) - r1 * np.exp(r2 * t)) / (r2 - r1))
    return s, c * r1 * r2 / (r2 - r1) * (np.exp(r2 * t) - np.exp(r1 * t))


@pytest.mark.parametrize("zeta", [0.3, 1.0, 2.5], ids=["under-damped", "critically damped", "over-damped"])
def test_a_second_order_step_follows_the_closed_form_response(zeta):
    """w_n c / (2 zeta) < r_max (the position loop's rate within the limit): the damped step response."""
    c, r_max = 0.08, 10.0
    assert W_N * c / (2 * zeta) < r_max
    car = _car(SteeringServo(natural_frequency=W_N, damping=zeta, rate_limit=r_max))
    tr = wmrdyn.simulate(car, duration=0.3, dt=1e-4, wheel_torques=[1.0, 1.0], steering_commands=[c], velocity=[1.0, 0.0, 0.0],
                         method="rk4", backend="numpy", progress=False)  # fmt: skip
    s, s_dot = _step_response(c, W_N, zeta, tr.t)
    np.testing.assert_allclose(tr.extra["steering"][:, 0], s, rtol=0, atol=1e-9 * c)
    np.testing.assert_allclose(tr.extra["steering_rates"][:, 0], s_dot, rtol=0, atol=1e-9 * c * W_N)
    if zeta < 1:  # it overshoots the command by exp(-pi zeta / sqrt(1 - zeta^2))
        np.testing.assert_allclose(np.max(tr.extra["steering"]), c * (1 + np.exp(-np.pi * zeta / np.sqrt(1 - zeta**2))), rtol=1e-4)
    dyn = describe(car)
    assert dyn.state[-1] == "s_dot_0" and dyn.state_kinds[-1] == "own"
    assert tr.velocity[-1, 2] > 0.05


def test_a_second_order_step_on_a_tyre_law():
    c, zeta = 0.08, 0.5
    car = _car(SteeringServo(natural_frequency=W_N, damping=zeta, rate_limit=10.0), ground=LinearTyre(10.0, 8.0))
    tr = wmrdyn.simulate(car, duration=0.15, dt=1e-4, wheel_torques=[1.0, 1.0], steering_commands=[c], velocity=[1.0, 0.0, 0.0],
                         method="rk4", backend="numpy", progress=False)  # fmt: skip
    s, s_dot = _step_response(c, W_N, zeta, tr.t)
    np.testing.assert_allclose(tr.extra["steering"][:, 0], s, rtol=0, atol=1e-9 * c)
    np.testing.assert_allclose(tr.extra["steering_rates"][:, 0], s_dot, rtol=0, atol=1e-9 * c * W_N)
    assert describe(car).state[6:8] == ("s_0", "omega_rear_left") and describe(car).state[-1] == "s_dot_0"


def test_a_second_order_servo_holds_its_rate_limit():
    """c = 0.6 rad: the position loop asks for w_n (c - s) / (2 zeta) > r_max, so the rate loop follows r_max:
    s_dot = r_max (1 - exp(-b t)), s = r_max (t - (1 - exp(-b t)) / b), b = 2 zeta w_n, by hand, while
    s < c - 2 zeta r_max / w_n; |s_dot| <= r_max at every sample; then it settles on c."""
    c, zeta = 0.6, 0.7
    tr = wmrdyn.simulate(_car(SteeringServo(natural_frequency=W_N, damping=zeta, rate_limit=R_MAX)), duration=0.6, dt=1e-4,
                         wheel_torques=[1.0, 1.0], steering_commands=[c], velocity=[1.0, 0.0, 0.0], method="rk4", backend="numpy",
                         progress=False)  # fmt: skip
    t, s, s_dot = tr.t, tr.extra["steering"][:, 0], tr.extra["steering_rates"][:, 0]
    b = 2 * zeta * W_N
    binding = s < c - 2 * zeta * R_MAX / W_N - 1e-3  # (away from the switch, which a step straddles)
    assert binding.sum() > 1000
    np.testing.assert_allclose(s_dot[binding], R_MAX * (1 - np.exp(-b * t[binding])), rtol=0, atol=1e-9 * R_MAX)
    np.testing.assert_allclose(s[binding], R_MAX * (t[binding] - (1 - np.exp(-b * t[binding])) / b), rtol=0, atol=1e-9 * c)
    assert np.all(np.abs(s_dot) <= R_MAX * (1 + 1e-12)) and np.max(s_dot) > 0.999 * R_MAX
    assert abs(s[-1] - c) < 1e-4


def test_the_energy_balance_counts_a_second_order_servos_work():
    """As for the first-order servo: the steering torques I_yaw (r_dot + beta_ddot) with the servo's s_ddot."""
    servo = SteeringServo(natural_frequency=W_N, damping=0.5, rate_limit=R_MAX, angle_limit=0.5)
    residuals, tr = _servo_work_residuals(servo, 1e-4)
    assert np.max(np.abs(tr.extra["steering_rates"])) <= R_MAX * (1 + 1e-12)
    assert residuals[1] < 1e-4 and residuals[1] < 0.5 * residuals[0]


@pytest.mark.parametrize(
    "args, kwargs, message",
    [
        ((0.0, 1.0), {}, "time_constant: expected a value > 0"),
        ((np.nan,), {}, "time_constant: expected finite values"),
        ((0.1, -2.0), {}, "rate_limit: expected a value > 0"),
        ((0.1, "fast"), {}, "rate_limit: expected a number"),
        ((0.1,), {"angle_limit": 0.0}, "angle_limit: expected a value > 0"),
        ((np.array([0.1, 0.2]), np.array([1.0, 2.0, 3.0])), {}, "SteeringServo: the parameters' batch shapes do not broadcast"),
        ((), {"natural_frequency": 0.0, "damping": 0.7}, "natural_frequency: expected a value > 0"),
        ((), {"natural_frequency": 10.0, "damping": -1.0}, "damping: expected a value > 0"),
        ((), {"natural_frequency": 10.0}, r"damping: missing \(a second-order servo takes natural_frequency"),
        ((), {"damping": 0.7}, "natural_frequency: missing"),
        ((0.05,), {"natural_frequency": 10.0, "damping": 0.7}, "time_constant: a servo is a first-order lag .* or a second-order"),
        ((), {}, "time_constant: missing"),
    ],
)
def test_bad_servo_parameters_are_refused_naming_the_field(args, kwargs, message):
    with pytest.raises((ValueError, TypeError), match=message):
        SteeringServo(*args, **kwargs)


def test_misplaced_servos_and_inputs_are_refused():
    with pytest.raises(ValueError, match="servo: the robot has no steering state"):
        wmrdyn.WheeledRobot(CHASSIS, wmrdyn.DifferentialDrive(CHASSIS, 0.05, 0.2).wheels, servo=SteeringServo(T))
    with pytest.raises(TypeError, match=r"servo: expected None, a SteeringServo"):
        _car(servo=0.1)
    with pytest.raises(ValueError, match=r"servo: expected one SteeringServo per steering state \(1\), got 2"):
        _car(servo=[SteeringServo(T)] * 2)
    with pytest.raises(ValueError, match=r"servo: a batch of servos must match the chassis' batch shape \(\)"):
        _car(servo=SteeringServo(np.array([0.1, 0.2])))
    kw = dict(duration=0.01, dt=1e-3, backend="numpy", progress=False)
    with pytest.raises(ValueError, match="steering_rates: this robot's steering is driven by its servo"):
        wmrdyn.simulate(_car(), steering_rates=[0.1], **kw)
    with pytest.raises(ValueError, match="steering_commands: this robot has no steering servo"):
        wmrdyn.simulate(_car(servo=None), steering_commands=[0.1], **kw)
    assert "servo=SteeringServo(0.05, 2.0)" in repr(_car())
    second = SteeringServo(natural_frequency=10.0, damping=0.7, rate_limit=2.0)
    assert repr(second) == "SteeringServo(natural_frequency=10.0, damping=0.7, rate_limit=2.0)"
    two = [wmrdyn.SteerableWheel((0.4, 0.2), 0.0, 0.1), wmrdyn.SteerableWheel((0.4, -0.2), 0.0, 0.1), wmrdyn.FixedWheel((0.0, 0.2), 0.0, 0.1),
           wmrdyn.FixedWheel((0.0, -0.2), 0.0, 0.1)]  # fmt: skip
    with pytest.raises(ValueError, match="servo: the servos of a robot are all first-order"):
        wmrdyn.WheeledRobot(CHASSIS, two, servo=[SteeringServo(T), second])


_SCENARIO = """
[robot]
type = "{type}"
mass = 10.0
inertia = 0.5
centroid = [0.2, 0.0]
wheel_radius = 0.06
{geometry}

[actuators.servo]
{servo}

[input]
wheel_torques = [1.0, 1.0]
{input}

[simulation]
duration = 0.02
dt = 0.001
"""

_CAR = dict(type="car-like", geometry="wheelbase = 0.5\nhalf_track = 0.2")


def test_the_servo_table_of_a_scenario():
    text = _SCENARIO.format(**_CAR, servo="time_constant = 0.05\nrate_limit = 2.0\nangle_limit = 0.5", input="steering_commands = [0.08]")
    scenario = parse_scenario(tomllib.loads(text))
    servo = scenario.robot.servo[0]
    assert (float(servo.time_constant), float(servo.rate_limit), float(servo.angle_limit)) == (0.05, 2.0, 0.5)
    assert scenario.robot.actuators is None  # a servo alone: the wheels keep their torques
    options = scenario.simulation_options()
    options.update(backend="numpy", progress=False)
    tr = wmrdyn.simulate(scenario.robot, **options)
    np.testing.assert_allclose(tr.extra["steering"][:, 0], 0.08 * (1 - np.exp(-tr.t / 0.05)), atol=1e-9)
    bad = {
        (_CAR["type"], "time_constant = 0.05\nstiffness = 2.0", "steering_commands = [0.1]"): r"\[actuators.servo\] stiffness: unknown key",
        (_CAR["type"], "rate_limit = 2.0", "steering_commands = [0.1]"): r"\[actuators.servo\] time_constant: missing key",
        (_CAR["type"], "time_constant = -0.05", "steering_commands = [0.1]"): r"\[actuators.servo\] time_constant: expected",
        (
            _CAR["type"],
            "time_constant = 0.05",
            "steering_rates = [0.1]",
        ): r"\[input\] steering_rates: this robot does not take steering_rates",
        ("differential-drive", "time_constant = 0.05", ""): r"\[actuators.servo\]: a steering servo needs a robot with steering",
    }
    for (kind, table, inputs), message in bad.items():
        geometry = _CAR["geometry"] if kind == "car-like" else "half_track = 0.2"
        with pytest.raises(ScenarioError, match=message):
            parse_scenario(tomllib.loads(_SCENARIO.format(type=kind, geometry=geometry, servo=table, input=inputs)))


def test_the_servo_table_takes_a_second_order_servo():
    text = _SCENARIO.format(**_CAR, servo="natural_frequency = 40.0\ndamping = 0.3\nrate_limit = 10.0", input="steering_commands = [0.08]")
    scenario = parse_scenario(tomllib.loads(text))
    servo = scenario.robot.servo[0]
    assert servo.order == 2 and (float(servo.natural_frequency), float(servo.damping), float(servo.rate_limit)) == (40.0, 0.3, 10.0)
    options = scenario.simulation_options()
    options.update(backend="numpy", progress=False, dt=1e-4)
    tr = wmrdyn.simulate(scenario.robot, **options)
    np.testing.assert_allclose(tr.extra["steering"][:, 0], _step_response(0.08, 40.0, 0.3, tr.t)[0], atol=1e-9)
    bad = {
        "natural_frequency = 40.0": r"\[actuators.servo\] damping: missing key",
        "damping = 0.3\nrate_limit = 1.0": r"\[actuators.servo\] natural_frequency: missing key",
        "natural_frequency = 40.0\ndamping = 0.0": r"\[actuators.servo\] damping: expected a number > 0",
        "time_constant = 0.05\ndamping = 0.3": r"\[actuators.servo\] time_constant: a servo is a first-order lag",
        "natural_frequency = 40.0\ndamping = 0.3\nzeta = 1.0": r"\[actuators.servo\] zeta: unknown key",
    }
    for table, message in bad.items():
        with pytest.raises(ScenarioError, match=message):
            parse_scenario(tomllib.loads(_SCENARIO.format(**_CAR, servo=table, input="steering_commands = [0.1]")))


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_NUMBA, reason="needs Numba")
@pytest.mark.parametrize("ground", [None, LinearTyre(10.0, 8.0)], ids=["ideal rolling", "tyre law"])
def test_compiled_equals_the_numpy_twin(ground):
    """One kernel per family: a car with motors of L > 0 (their currents states) and a servo, two robots, a
    table of commands; the servo second-order on ideal rolling, first-order on the tyre law (each order's
    arithmetic and its states are compiled once)."""
    motor = DCMotor(0.025, 1.5, 12.0, gear_ratio=20.0, efficiency=0.8, rotor_inertia=2e-6, back_emf_constant=0.03, current_limit=4.0,
                    inductance=1e-3)  # fmt: skip
    if ground is None:
        servo = SteeringServo(natural_frequency=np.array([30.0, 40.0]), damping=0.6, rate_limit=R_MAX, angle_limit=0.5)
    else:
        servo = SteeringServo(np.array([0.05, 0.08]), R_MAX, angle_limit=0.5)
    car = CarLike(RigidBody(np.array([10.0, 12.0]), 0.5, (0.2, 0.0)), 0.06, 0.5, 0.2, **WHEEL, actuators=motor, ground=ground,
                  servo=servo)  # fmt: skip
    commands = wmrdyn.InputTable([0.0, 0.1, 0.2], [[0.0], [0.6], [-0.2]])
    kw = dict(
        duration=0.2,
        dt=1e-4,
        wheel_voltages=[12.0, 10.0],
        steering_commands=commands,
        velocity=[0.5, 0.0, 0.0],
        save_every=20,
        progress=False,
    )
    a = wmrdyn.simulate_batch(car, backend="numpy", **kw)
    b = wmrdyn.simulate_batch(car, backend="numba", **kw)
    np.testing.assert_allclose(b.pose, a.pose, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b.velocity, a.velocity, rtol=1e-12, atol=1e-12)
    for name in ("steering", "steering_rates", "steering_torques", "motor_currents", "motor_torques", "magnetic_energy"):
        np.testing.assert_allclose(b.extra[name], a.extra[name], rtol=1e-11, atol=1e-11)
