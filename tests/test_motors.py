"""DC motors and gearboxes (``actuators=``, wmrdyn.wheeled.motors) against what does not come from the code:

- the closed-form first-order spin-up of a differential drive under a constant voltage (the exponential,
  its time constant from the motor and the effective mass through the gear, by hand);
- a stalled motor (the robot held by a huge mass) draws V / R and gives eta N k_t V / R at the wheel, by
  hand; the current limit caps both;
- the energy balance: electrical energy = Delta T + copper and friction losses (+ tyre dissipation), the
  losses from their own formulas, T from the state;
- the shipped TurtleBot3-like template never exceeds the XL430's stall torque (1.4 N m);
- bad parameters refused, naming the field; a batch of stall torques = single runs;
- compiled kernels = the NumPy twin, once per family (ideal rolling, tyre law);
- a car-like robot (steering on ideal rolling, the KKT solve): the same energy balance, its motors' torques
  at the wheel rates that the body velocity and the steering angle set, and its castor-drive sibling runs;
- with an inductance L > 0 (the current a state): a differential drive driving straight under a constant
  voltage follows the matrix exponential of its two coupled linear ODEs (scipy's expm, not the integrator)
  to 1e-9; as L -> 0 the run converges to the L = 0 model's, in proportion to L; the energy balance counts
  the magnetic energy 1/2 L i^2; the stall current and the current limit hold at steady state, the limit at
  every sample; duty = voltage; ``[actuators] inductance``; a controller's quasi-static command holds its speed.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import wmrdyn
from wmrdyn import DCMotor, DifferentialDrive, LinearTyre, RigidBody
from wmrdyn.engine.protocol import HAVE_NUMBA
import tomllib

from wmrdyn.io.scenario import ScenarioError, parse_scenario, template
from wmrdyn.engine.simulate import describe

R_W, L_W = 0.05, 0.2
WHEEL = dict(wheel_mass=0.3, wheel_spin_inertia=1e-3)


def _motor(**options):
    kw = dict(gear_ratio=20.0, efficiency=0.8, rotor_inertia=2e-6, back_emf_constant=0.03)
    kw.update(options)
    return DCMotor(0.025, 1.5, 12.0, **kw)


def _trapezoid(t, y):
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def test_constant_voltage_spins_up_along_the_closed_form_exponential():
    """m_eff u_dot = n eta N k_t (V - k_e N u / R_w) / (R R_w): u = u_inf (1 - exp(-t / T)) with
    u_inf = R_w V / (k_e N) and T = m_eff R_w^2 R / (n eta N^2 k_t k_e), m_eff = m + n I_s / R_w^2,
    I_s = the wheel's spin inertia + N^2 J_r."""
    motor = _motor()
    chassis = RigidBody(4.0, 0.08, (0.05, 0.0))  # centroid ahead of the axle: straight motion all the same
    robot = DifferentialDrive(chassis, R_W, L_W, actuators=motor, **WHEEL)
    V, kt, ke, R, N, eta = 9.0, 0.025, 0.03, 1.5, 20.0, 0.8
    I_s = 1e-3 + N * N * 2e-6
    m_eff = 4.0 + 2 * 0.3 + 2 * I_s / R_W**2
    u_inf = R_W * V / (ke * N)
    T = m_eff * R_W**2 * R / (2 * eta * N * N * kt * ke)
    tr = wmrdyn.simulate(robot, duration=5 * T, dt=T / 200, wheel_voltages=[V, V], method="rk4", backend="numpy", progress=False)
    exact = u_inf * (1.0 - np.exp(-tr.t / T))
    np.testing.assert_allclose(tr.velocity[:, 0], exact, rtol=0, atol=1e-9 * u_inf)
    np.testing.assert_allclose(tr.velocity[:, 1:], 0.0, atol=1e-12)
    # the current decays with the back EMF: i = (V - k_e N u / R_w) / R
    np.testing.assert_allclose(tr.extra["motor_currents"][:, 0], (V - ke * N * exact / R_W) / R, atol=1e-8)


@pytest.mark.parametrize("limit", [None, 2.5])
def test_a_held_robot_draws_the_stall_current_and_gives_the_stall_torque(limit):
    """A robot of 1e12 kg barely moves: i = V / R (or the current limit) and w = eta N k_t i, by hand."""
    motor = _motor(current_limit=limit)
    robot = DifferentialDrive(RigidBody(1e12, 1e11), R_W, L_W, actuators=motor, **WHEEL)
    tr = wmrdyn.simulate(robot, duration=0.01, dt=1e-3, wheel_voltages=[12.0, -12.0], backend="numpy", progress=False)
    i_stall = 12.0 / 1.5 if limit is None else limit
    assert i_stall < 12.0 / 1.5 or limit is None
    np.testing.assert_allclose(tr.extra["motor_currents"], np.array([i_stall, -i_stall]) + 0 * tr.extra["motor_currents"], rtol=1e-9)
    w = 0.8 * 20.0 * 0.025 * i_stall
    np.testing.assert_allclose(tr.extra["motor_torques"], np.array([w, -w]) + 0 * tr.extra["motor_torques"], rtol=1e-9)
    np.testing.assert_allclose(motor.stall_torque, w, rtol=1e-15)
    np.testing.assert_allclose(tr.extra["electrical_power"], 12.0 * i_stall, rtol=1e-9)
    np.testing.assert_allclose(tr.extra["copper_losses"], 1.5 * i_stall**2, rtol=1e-9)


@pytest.mark.parametrize("ground", [None, LinearTyre(10.0, 8.0)], ids=["ideal rolling", "tyre law"])
def test_the_energy_balance_closes_to_the_quadrature_error(ground):
    """int V i dt = Delta T + int (R i^2 + P_f) dt + int P_tyre dt, with friction, a gear of eta < 1 and
    k_e != k_t, under voltages that turn and reverse; the residual shrinks as h^2 with the sampling."""
    motor = _motor(viscous_friction=1e-5, coulomb_friction=2e-3, friction_speed=5.0)
    robot = DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W, actuators=motor, ground=ground, **WHEEL)
    volts = wmrdyn.InputTable([0.0, 0.2, 0.4, 0.6], [[12.0, 6.0], [12.0, 6.0], [-8.0, 3.0], [-8.0, 3.0]])
    residuals = []
    for save_every in (8, 4):
        tr = wmrdyn.simulate(robot, duration=0.6, dt=1e-4, wheel_voltages=volts, save_every=save_every, backend="numpy", progress=False)
        e = tr.extra
        supplied = _trapezoid(tr.t, e["electrical_power"].sum(-1))
        lost = _trapezoid(tr.t, (e["copper_losses"] + e["friction_losses"]).sum(-1))
        tyres = _trapezoid(tr.t, e["tyre_dissipation"].sum(-1)) if ground is not None else 0.0
        dT = tr.kinetic_energy[-1] - tr.kinetic_energy[0]
        assert lost > 0 and supplied > 0
        residuals.append(abs(supplied - lost - tyres - dT) / supplied)
        # at every sample the motor's power splits: V i = R i^2 + P_f + w omega
        omega = e["wheel_rates"][:, :2]
        np.testing.assert_allclose(
            e["electrical_power"], e["copper_losses"] + e["friction_losses"] + e["motor_torques"] * omega, rtol=1e-10, atol=1e-12
        )
    assert residuals[1] < 1e-4 and residuals[1] < 0.4 * residuals[0]


def test_a_car_with_motors_on_ideal_rolling_closes_the_energy_balance():
    """Steering on ideal rolling: each rear wheel's motor at the rate h . xi of its rolling constraint, turning
    on a circle at a fixed steering angle (the constraint forces do no work): int V i dt = Delta T + losses,
    the residual shrinking as h^2; V i = R i^2 + P_f + w omega at every sample, omega the recorded wheel rate."""
    motor = _motor(viscous_friction=1e-5, coulomb_friction=2e-3, friction_speed=5.0)
    car = wmrdyn.CarLike(
        RigidBody(10.0, 0.5, (0.2, 0.0)), 0.06, 0.5, 0.2, wheel_mass=0.3, wheel_spin_inertia=1e-3, wheel_yaw_inertia=2e-4, actuators=motor
    )
    volts = wmrdyn.InputTable([0.0, 0.2, 0.4, 0.6], [[12.0, 6.0], [12.0, 6.0], [-8.0, 3.0], [-8.0, 3.0]])
    residuals = []
    for save_every in (8, 4):
        tr = wmrdyn.simulate(
            car, duration=0.6, dt=1e-4, wheel_voltages=volts, steering=[0.3], save_every=save_every, backend="numpy", progress=False
        )
        e = tr.extra
        supplied = _trapezoid(tr.t, e["electrical_power"].sum(-1))
        lost = _trapezoid(tr.t, (e["copper_losses"] + e["friction_losses"]).sum(-1))
        dT = tr.kinetic_energy[-1] - tr.kinetic_energy[0]
        residuals.append(abs(supplied - lost - dT) / dT)
        omega = e["wheel_rates"][:, :2]
        np.testing.assert_allclose(
            e["electrical_power"], e["copper_losses"] + e["friction_losses"] + e["motor_torques"] * omega, rtol=1e-10, atol=1e-12
        )
        # the rear wheels roll: R omega = u -+ t r
        np.testing.assert_allclose(0.06 * omega, tr.velocity[:, :1] + np.array([-0.2, 0.2]) * tr.velocity[:, 2:3], rtol=1e-9, atol=1e-12)
        np.testing.assert_array_equal(e["wheel_torques"], e["motor_torques"])
    assert abs(tr.velocity[-1, 2]) > 0.01  # it turned
    assert residuals[1] < 1e-3 and residuals[1] < 0.4 * residuals[0]
    # a castor drive on ideal rolling (the steered path) takes motors too
    castor = DifferentialDrive(
        RigidBody(4.0, 0.08, (0.1, 0.0)), R_W, L_W, castor=(0.2, 0.0), castor_radius=0.02, castor_offset=0.03, actuators=motor, **WHEEL
    )
    tr = wmrdyn.simulate(castor, duration=0.05, dt=1e-3, wheel_voltages=[12.0, 10.0], backend="numpy", progress=False)
    assert tr.velocity[-1, 0] > 0 and "motor_currents" in tr.extra


def test_the_turtlebot3_template_never_exceeds_the_real_stall_torque():
    pytest.importorskip("yourdfpy")
    scenario = parse_scenario(tomllib.loads(template("turtlebot3")), source="turtlebot3")
    motor = scenario.robot.actuators[0]
    np.testing.assert_allclose(motor.stall_torque, 1.4, rtol=1e-12)  # the XL430-W250 at 11.1 V
    np.testing.assert_allclose(motor.no_load_speed, 57 * 2 * np.pi / 60, rtol=1e-3)
    options = scenario.simulation_options()
    options.update(backend="numpy", progress=False)
    tr = wmrdyn.simulate(scenario.robot, **options)
    w = tr.extra["motor_torques"]
    assert np.max(np.abs(w)) <= 1.4 * (1 + 1e-12)
    assert np.max(np.abs(w)) > 1.39  # it starts at the stall and reverses against the motion
    assert np.max(np.abs(tr.velocity[:, 0])) <= 0.033 * motor.no_load_speed * (1 + 1e-9)


def test_duty_and_voltage_are_the_same_motor():
    robots = {
        kind: DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W, actuators=_motor(input=kind), **WHEEL) for kind in ("voltage", "duty")
    }
    kw = dict(duration=0.05, dt=1e-3, backend="numpy", progress=False)
    a = wmrdyn.simulate(robots["voltage"], wheel_voltages=[6.0, 30.0], **kw)  # 30 V is clipped to the 12 V supply
    b = wmrdyn.simulate(robots["duty"], duty=[0.5, 1.7], **kw)
    np.testing.assert_allclose(a.pose, b.pose, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(b.extra["motor_voltages"][-1], [6.0, 12.0], rtol=1e-15)
    with pytest.raises(ValueError, match="wheel_torques: this robot's wheels are driven by its DC motors"):
        wmrdyn.simulate(robots["voltage"], wheel_torques=[1.0, 1.0], **kw)


def test_a_batch_of_stall_torques_equals_single_runs():
    stall = np.array([0.5, 1.0, 2.0])
    chassis = RigidBody(np.full(3, 4.0), 0.08)
    motors = DCMotor.from_datasheet(12.0, stall, 30.0, gear_ratio=10.0, efficiency=0.9)
    batch = wmrdyn.simulate_batch(DifferentialDrive(chassis, R_W, L_W, actuators=motors, **WHEEL), duration=0.05, dt=1e-3,
                                  wheel_voltages=[12.0, 10.0], backend="numpy", progress=False)  # fmt: skip
    for j, s in enumerate(stall):
        one = DifferentialDrive(
            RigidBody(4.0, 0.08), R_W, L_W, actuators=DCMotor.from_datasheet(12.0, s, 30.0, gear_ratio=10.0, efficiency=0.9), **WHEEL
        )
        single = wmrdyn.simulate(one, duration=0.05, dt=1e-3, wheel_voltages=[12.0, 10.0], backend="numpy", progress=False)
        np.testing.assert_allclose(batch.pose[j], single.pose, rtol=1e-13, atol=1e-15)
        np.testing.assert_allclose(
            batch.extra["motor_torques"][j, 0, 0], 0.9 * 10.0 * s, rtol=1e-12
        )  # at rest: eta N times the shaft's stall torque


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(torque_constant=-1.0), "torque_constant: expected a value > 0"),
        (dict(resistance=0.0), "resistance: expected a value > 0"),
        (dict(voltage_limit=np.nan), "voltage_limit: expected finite values"),
        (dict(efficiency=1.2), r"efficiency: expected a value in \(0, 1\], got 1.2"),
        (dict(coulomb_friction=-0.1), "coulomb_friction: expected a value >= 0"),
        (dict(current_limit=0.0), "current_limit: expected a value > 0"),
        (dict(gear_ratio=[10.0, 20.0]), "gear_ratio: expected one number"),
        (dict(input="current"), "input: expected 'voltage' or 'duty'"),
        (dict(resistance="high"), "resistance: expected a number"),
    ],
)
def test_bad_motor_parameters_are_refused_naming_the_field(kwargs, message):
    args = dict(torque_constant=0.02, resistance=1.0, voltage_limit=12.0)
    args.update(kwargs)
    with pytest.raises((ValueError, TypeError), match=message):
        DCMotor(args.pop("torque_constant"), args.pop("resistance"), args.pop("voltage_limit"), **args)


def test_refusals_of_what_is_not_modelled_and_of_mismatched_motors():
    with pytest.raises(ValueError, match="inductance: expected a value >= 0, got -0.001"):
        DCMotor(0.02, 1.0, 12.0, inductance=-1e-3)
    with pytest.raises(ValueError, match=r"inductance: expected 0 .* or values from 1e-12 to 1e\+12 H .*, got \[0, 0.001\]"):
        DCMotor(0.02, 1.0, 12.0, inductance=[0.0, 1e-3])
    with pytest.raises(ValueError, match=r"actuators: the motors of a robot are all L = 0 or all L > 0 .*got inductance \[0.0, 0.001\] H"):
        DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W, actuators=[_motor(), _motor(inductance=1e-3)])
    with pytest.raises(ValueError, match=r"motor_currents: expected initial currents within the motors' current limits \[2.0, 2.0\] A"):
        inductive = DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W, actuators=_motor(inductance=1e-3, current_limit=2.0), **WHEEL)
        wmrdyn.simulate(
            inductive, duration=0.01, dt=1e-4, wheel_voltages=[1.0, 1.0], motor_currents=[3.0, 0.0], backend="numpy", progress=False
        )
    with pytest.raises(ValueError, match=r"actuators: expected one DCMotor per driven wheel \(2\), got 3"):
        DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W, actuators=[_motor()] * 3)
    with pytest.raises(TypeError, match=r"actuators\[1\]: expected a DCMotor"):
        DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W, actuators=[_motor(), 3.0])
    with pytest.raises(ValueError, match="actuators: every motor of a robot takes the same input"):
        DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W, actuators=[_motor(), _motor(input="duty")])
    with pytest.raises(ValueError, match=r"actuators: a batch of motors must match the chassis' batch shape \(\)"):
        DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W, actuators=DCMotor(np.array([0.02, 0.03]), 1.0, 12.0))
    with pytest.raises(ValueError, match="wheel_voltages: this robot has no DC motors"):
        wmrdyn.simulate(
            DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W),
            duration=0.01,
            dt=1e-3,
            wheel_voltages=[1.0, 1.0],
            backend="numpy",
            progress=False,
        )


_SCENARIO = """
[robot]
type = "differential-drive"
mass = 4.0
inertia = 0.08
centroid = [0.0, 0.0]
wheel_radius = 0.05
half_track = 0.2
wheel_mass = 0.3
wheel_spin_inertia = 0.001

[actuators]
{actuators}

[input]
{input}

[simulation]
duration = 0.01
dt = 0.001
"""


def test_the_actuators_table_of_a_scenario():
    text = _SCENARIO.format(
        actuators="voltage = 12.0\nstall_torque = 2.0\nno_load_speed = 20.0\ngear_ratio = 10.0", input="wheel_voltages = [12.0, 12.0]"
    )
    scenario = parse_scenario(tomllib.loads(text))
    np.testing.assert_allclose(scenario.robot.actuators[0].stall_torque, 10.0 * 2.0, rtol=1e-12)  # at the wheel: N times the shaft's
    assert scenario.simulation_options()["wheel_voltages"].value.tolist() == [12.0, 12.0]
    bad = {
        "voltage = 12.0\nstall_torque = 2.0\nno_load_speed = 20.0\nbrushes = 2": r"\[actuators\] brushes: unknown key",
        "torque_constant = 0.02\nresistance = 1.0": r"\[actuators\] voltage_limit: missing key",
        "torque_constant = 0.02\nresistance = 1.0\nvoltage_limit = 12.0\nefficiency = 2.0": r"\[actuators\] efficiency: expected a value in \(0, 1\]",
        'torque_constant = 0.02\nresistance = 1.0\nvoltage_limit = 12.0\ninput = "amps"': r"\[actuators\] input: expected one of",
    }
    for table, message in bad.items():
        with pytest.raises(ScenarioError, match=message):
            parse_scenario(tomllib.loads(_SCENARIO.format(actuators=table, input="wheel_voltages = [1.0, 1.0]")))
    with pytest.raises(ScenarioError, match=r"\[input\] wheel_torques: this robot does not take wheel_torques"):
        parse_scenario(
            tomllib.loads(
                _SCENARIO.format(actuators="voltage = 12.0\nstall_torque = 2.0\nno_load_speed = 20.0", input="wheel_torques = [1.0, 1.0]")
            )
        )


# -- the inductance: the current a state ----------------------------------------------------------------


def _straight(L, b=0.0):
    """The straight run of a differential drive as a linear system in (x, u, i, 1) (both motors alike): with
    omega = u / R_w and the wheel torque w = eta N (k_t i - b N omega),
    m_eff u_dot = 2 w / R_w and L di/dt = V - R i - k_e N u / R_w, by hand (m_eff as in the L = 0 test)."""
    V, kt, ke, R, N, eta = 9.0, 0.025, 0.03, 1.5, 20.0, 0.8
    m_eff = 4.0 + 2 * 0.3 + 2 * (1e-3 + N * N * 2e-6) / R_W**2
    A = np.zeros((4, 4))
    A[0, 1] = 1.0
    A[1, 1], A[1, 2] = -2 * eta * N * N * b / (R_W**2 * m_eff), 2 * eta * N * kt / (R_W * m_eff)
    A[2, 1], A[2, 2], A[2, 3] = -ke * N / (L * R_W), -R / L, V / L
    return A, V


@pytest.mark.parametrize("L", [5e-3, 5e-2], ids=["over-damped", "under-damped"])
def test_with_inductance_a_constant_voltage_follows_the_matrix_exponential(L):
    """Two coupled linear ODEs of constant coefficients: (x, u, i)(t) = expm(A t) (x, u, i, 1)(0), scipy's
    matrix exponential, independent of the integrator. L = 5e-2 H makes the spin-up oscillate (complex
    eigenvalues), 5e-3 H not; viscous friction at the shaft."""
    from scipy.linalg import expm

    b = 2e-5
    A, V = _straight(L, b)
    robot = DifferentialDrive(RigidBody(4.0, 0.08, (0.05, 0.0)), R_W, L_W, actuators=_motor(inductance=L, viscous_friction=b), **WHEEL)
    modes = np.linalg.eigvals(A[1:3, 1:3])
    assert (np.abs(modes.imag).max() > 1.0) == (L == 5e-2)
    tr = wmrdyn.simulate(robot, duration=0.25, dt=5e-5, wheel_voltages=[V, V], save_every=10, method="rk4", backend="numpy", progress=False)
    exact = np.array([expm(A * t) @ np.array([0.0, 0.0, 0.0, 1.0]) for t in tr.t])
    u_scale, i_scale = R_W * V / (0.03 * 20.0), V / 1.5
    np.testing.assert_allclose(tr.velocity[:, 0], exact[:, 1], rtol=0, atol=1e-9 * u_scale)
    np.testing.assert_allclose(tr.pose[:, 0], exact[:, 0], rtol=0, atol=1e-9 * u_scale * 0.25)
    np.testing.assert_allclose(tr.extra["motor_currents"], np.repeat(exact[:, 2:3], 2, axis=1), rtol=0, atol=1e-9 * i_scale)
    np.testing.assert_allclose(tr.velocity[:, 1:], 0.0, atol=1e-12)
    np.testing.assert_allclose(tr.extra["magnetic_energy"], 0.5 * L * tr.extra["motor_currents"] ** 2, rtol=1e-14)
    dyn = describe(robot)
    assert dyn.state[6:] == ("i_left", "i_right") and dyn.state_kinds[6:] == ("own", "own")
    # RK4's bound on the electromechanical modes, past which the default method is ROS2
    assert dyn.options["stable_step"] == pytest.approx(wmrdyn.wheeled.motors.rk4_stable_step(np.linalg.eigvals(A[1:3, 1:3])), rel=0.2)


def test_as_the_inductance_vanishes_the_run_converges_to_the_l0_model():
    """The current lags the L = 0 motor's by L / R: the difference in the motion and the current shrinks in
    proportion to L (a current limit that binds, friction, a table of voltages)."""
    kw = dict(current_limit=3.0, viscous_friction=1e-5, coulomb_friction=2e-3, friction_speed=5.0)
    volts = wmrdyn.InputTable([0.0, 0.01, 0.02], [[12.0, 6.0], [-8.0, 3.0], [-8.0, 3.0]])
    run = dict(duration=0.02, wheel_voltages=volts, method="rk4", backend="numpy", progress=False)
    ref = wmrdyn.simulate(DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W, actuators=_motor(**kw), **WHEEL), dt=1e-5, save_every=10, **run)
    errors = []
    for tau in (1e-4, 1e-5):  # L / R [s]
        robot = DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W, actuators=_motor(inductance=1.5 * tau, **kw), **WHEEL)
        tr = wmrdyn.simulate(robot, dt=tau / 10, save_every=round(1e-4 / (tau / 10)), **run)  # samples every 1e-4 s
        np.testing.assert_allclose(tr.t, ref.t, rtol=1e-12)
        errors.append(
            (np.max(np.abs(tr.velocity - ref.velocity)), np.max(np.abs(tr.extra["motor_currents"] - ref.extra["motor_currents"])[10:]))
        )
    assert errors[0][0] < 1e-2 * np.max(np.abs(ref.velocity))
    for coarse, fine in zip(*errors):
        assert fine < 0.15 * coarse  # about a tenth: in proportion to L


_REVERSING_VOLTS = wmrdyn.InputTable([0.0, 0.2, 0.4, 0.6], [[12.0, 6.0], [12.0, 6.0], [-8.0, 3.0], [-8.0, 3.0]])


def _magnetic_residuals(robot, **inputs):
    """The relative residuals of int V i dt = Delta T + Delta (1/2 L i^2) + int (R i^2 + P_f) dt (+ int P_tyre dt)
    at two sample spacings over 0.42 s of reversing voltages (ending just after the reversal, with large
    currents), and the last run's Delta E_L and supplied energy [J]."""
    residuals = []
    for save_every in (8, 4):
        tr = wmrdyn.simulate(robot, duration=0.42, dt=1e-4, wheel_voltages=_REVERSING_VOLTS, save_every=save_every, backend="numpy",
                             progress=False, **inputs)  # fmt: skip
        e = tr.extra
        supplied = _trapezoid(tr.t, e["electrical_power"].sum(-1))
        lost = _trapezoid(tr.t, (e["copper_losses"] + e["friction_losses"]).sum(-1))
        tyres = _trapezoid(tr.t, e["tyre_dissipation"].sum(-1)) if "tyre_dissipation" in e else 0.0
        dT = tr.kinetic_energy[-1] - tr.kinetic_energy[0]
        dE = e["magnetic_energy"][-1].sum() - e["magnetic_energy"][0].sum()
        residuals.append(abs(supplied - lost - tyres - dT - dE) / supplied)
    return residuals, dE, supplied


@pytest.mark.parametrize("ground", [None, LinearTyre(10.0, 8.0)], ids=["ideal rolling", "tyre law"])
def test_with_inductance_the_energy_balance_counts_the_magnetic_energy(ground):
    """int V i dt = Delta T + Delta (1/2 L i^2) + int (R i^2 + P_f) dt (+ int P_tyre dt): the magnetic energy
    left at the end is far above the quadrature's residual, which shrinks as h^2."""
    motor = _motor(inductance=2e-2, viscous_friction=1e-5, coulomb_friction=2e-3, friction_speed=5.0)
    robot = DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W, actuators=motor, ground=ground, **WHEEL)
    residuals, dE, supplied = _magnetic_residuals(robot)
    assert residuals[1] < 1e-4 and residuals[1] < 0.4 * residuals[0]
    assert abs(dE) / supplied > 20 * residuals[0]  # the magnetic energy counts


def test_with_inductance_the_car_closes_the_energy_balance():
    """Steering on ideal rolling: the motors' currents are states after the steering state (the KKT path)."""
    motor = _motor(inductance=2e-2, viscous_friction=1e-5)
    car = wmrdyn.CarLike(RigidBody(10.0, 0.5, (0.2, 0.0)), 0.06, 0.5, 0.2, wheel_mass=0.3, wheel_spin_inertia=1e-3, actuators=motor)
    residuals, dE, supplied = _magnetic_residuals(car, steering=[0.3])
    assert describe(car).state[-2:] == ("i_rear_left", "i_rear_right")
    assert residuals[1] < 1e-4 and residuals[1] < 0.4 * residuals[0]
    assert abs(dE) / supplied > 20 * residuals[0]


@pytest.mark.parametrize("limit", [None, 2.5])
def test_with_inductance_a_held_robot_settles_at_the_stall_current(limit):
    """After 30 L / R the current of a held robot is V / R (or the limit), and it never passes the limit."""
    motor = _motor(current_limit=limit, inductance=1e-3)
    robot = DifferentialDrive(RigidBody(1e12, 1e11), R_W, L_W, actuators=motor, **WHEEL)
    tr = wmrdyn.simulate(robot, duration=0.02, dt=1e-4, wheel_voltages=[12.0, -12.0], backend="numpy", progress=False)
    i_stall = 12.0 / 1.5 if limit is None else limit
    np.testing.assert_allclose(tr.extra["motor_currents"][-1], [i_stall, -i_stall], rtol=1e-9)
    np.testing.assert_allclose(tr.extra["motor_torques"][-1], [motor.stall_torque, -motor.stall_torque], rtol=1e-9)
    assert np.all(np.abs(tr.extra["motor_currents"]) <= i_stall * (1 + 1e-14))
    assert np.all(np.diff(tr.extra["motor_currents"][:, 0]) > 0)  # a lag: it rises to the stall current


def test_with_inductance_duty_and_voltage_are_the_same_motor():
    robots = {kind: DifferentialDrive(RigidBody(4.0, 0.08), R_W, L_W, actuators=_motor(input=kind, inductance=1e-3), **WHEEL)
              for kind in ("voltage", "duty")}  # fmt: skip
    kw = dict(duration=0.05, dt=1e-4, backend="numpy", progress=False)
    a = wmrdyn.simulate(robots["voltage"], wheel_voltages=[6.0, 30.0], **kw)
    b = wmrdyn.simulate(robots["duty"], duty=[0.5, 1.7], **kw)
    np.testing.assert_allclose(a.pose, b.pose, rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(a.extra["motor_currents"], b.extra["motor_currents"], rtol=1e-14, atol=1e-15)
    np.testing.assert_allclose(b.extra["motor_voltages"][-1], [6.0, 12.0], rtol=1e-15)


def test_the_actuators_table_takes_an_inductance():
    text = _SCENARIO.format(actuators="torque_constant = 0.025\nresistance = 1.5\nvoltage_limit = 12.0\ninductance = 1e-3",
                            input="wheel_voltages = [12.0, 12.0]")  # fmt: skip
    scenario = parse_scenario(tomllib.loads(text))
    assert float(scenario.robot.actuators[0].inductance) == 1e-3 and scenario.robot.actuators[0].inductive
    options = scenario.simulation_options()
    options.update(backend="numpy", progress=False)
    tr = wmrdyn.simulate(scenario.robot, **options)
    same = DifferentialDrive(RigidBody(4.0, 0.08), 0.05, 0.2, wheel_mass=0.3, wheel_spin_inertia=0.001,
                             actuators=DCMotor(0.025, 1.5, 12.0, inductance=1e-3))  # fmt: skip
    by_hand = wmrdyn.simulate(same, duration=0.01, dt=0.001, wheel_voltages=[12.0, 12.0], backend="numpy", progress=False)
    np.testing.assert_array_equal(tr.extra["motor_currents"], by_hand.extra["motor_currents"])
    assert 0 < tr.extra["motor_currents"][1, 0] < tr.extra["motor_currents"][-1, 0] < 12.0 / 1.5  # the lag
    with pytest.raises(ScenarioError, match=r"\[actuators\] inductance: expected a value >= 0"):
        parse_scenario(tomllib.loads(_SCENARIO.format(actuators="torque_constant = 0.025\nresistance = 1.5\nvoltage_limit = 12.0\n"
                                                                "inductance = -1.0", input="wheel_voltages = [1.0, 1.0]")))  # fmt: skip


@pytest.mark.slow
@pytest.mark.skipif(not HAVE_NUMBA, reason="needs Numba")
@pytest.mark.parametrize("ground", [None], ids=["ideal rolling"])
def test_compiled_equals_the_numpy_twin(ground):
    """The compiled kernel of the fixed family with motors: a table of voltages, friction, a current limit,
    an inductance (the currents states), two robots. (Motors on a tyre law are compiled, with a servo, in
    tests/test_servo.py: every new kernel structure costs the suite a compile.)"""
    motor = DCMotor(np.array([0.025, 0.03]), 1.5, 12.0, gear_ratio=20.0, efficiency=0.8, rotor_inertia=2e-6, viscous_friction=1e-5,
                    coulomb_friction=2e-3, current_limit=4.0, inductance=np.array([1e-3, 2e-3]))  # fmt: skip
    robot = DifferentialDrive(RigidBody(np.array([4.0, 5.0]), 0.08, (0.0, 0.0)), R_W, L_W, actuators=motor, ground=ground, **WHEEL)
    volts = wmrdyn.InputTable([0.0, 0.1, 0.2], [[12.0, 6.0], [-12.0, 3.0], [5.0, 5.0]])
    kw = dict(duration=0.2, dt=2e-4, wheel_voltages=volts, save_every=10, progress=False)
    a = wmrdyn.simulate_batch(robot, backend="numpy", **kw)
    b = wmrdyn.simulate_batch(robot, backend="numba", **kw)
    np.testing.assert_allclose(b.pose, a.pose, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(b.velocity, a.velocity, rtol=1e-12, atol=1e-12)
    for name in ("motor_currents", "motor_torques", "electrical_power", "magnetic_energy"):
        np.testing.assert_allclose(b.extra[name], a.extra[name], rtol=1e-12, atol=1e-12)


# -- controllers that drive the motors ----------------------------------------------------------------


def _driven_pair(**options):
    """A differential drive with motors and the same robot without them (the torques' reference)."""
    motor = _motor(viscous_friction=2e-5, coulomb_friction=1e-3, friction_speed=0.5, **options)
    chassis = RigidBody(4.0, 0.08, (0.05, 0.0))
    reflected = dict(WHEEL, wheel_spin_inertia=WHEEL["wheel_spin_inertia"] + 20.0**2 * 2e-6)  # + N^2 J_r: the same D_w
    return DifferentialDrive(chassis, R_W, L_W, actuators=motor, **WHEEL), DifferentialDrive(chassis, R_W, L_W, **reflected), motor


@pytest.mark.parametrize("input_kind", ["voltage", "duty"])
def test_a_controller_on_motors_commands_the_voltage_that_gives_its_wheel_torques(input_kind):
    # the law's command, put through the motor's own forward law (DCMotor.evaluate) at the wheel's rolling
    # rate, gives the torque the same law asks of the robot without motors: the inverse is exact
    from wmrdyn.control import Tracking, VelocityPID
    from wmrdyn.control.references import Circle

    with_motors, bare, motor = _driven_pair(input=input_kind)
    rng = np.random.default_rng(5)
    B = np.asarray(bare.input_matrix())
    for make in (lambda m: VelocityPID(m, (0.4, 0.0, 0.3), kp=[2.0, 0.0, 0.4], ki=[0.0, 0.0, 0.0]),
                 lambda m: Tracking(m, Circle((0.0, 1.0), 1.0, 0.3))):  # fmt: skip
        law, reference = make(with_motors), make(bare)
        assert law.input_name == ("wheel_voltages" if input_kind == "voltage" else "duty") and reference.input_name == "wheel_torques"
        exact = 0
        for _ in range(40):
            pose = rng.uniform(-0.3, 0.3, 3)
            xi = np.array([rng.uniform(-0.3, 0.3), 0.0, rng.uniform(-1.0, 1.0)])
            t = rng.uniform(0.0, 5.0)
            command, torque = law(t, pose, xi), reference(t, pose, xi)
            w, i, V = motor.evaluate(command, B.T @ xi)
            if np.all(np.abs(V) < 12.0):  # within the supply the inverse is exact
                np.testing.assert_allclose(w, torque, rtol=1e-12, atol=1e-12)
                exact += 1
            else:  # past it, the command is the supply's: the motor gives less than the law asks
                clipped = np.abs(V) == 12.0
                assert np.all(np.abs(w[clipped]) < np.abs(torque[clipped]))
        assert exact >= 10


def test_a_velocity_pid_on_motors_holds_its_speed_and_the_supply_caps_it():
    from wmrdyn.control import VelocityPID

    with_motors, _, motor = _driven_pair()
    # a proportional law alone reaches the speed: the motor's inverse takes the back EMF and the friction
    # out of the loop, and nothing else resists a robot on ideal rolling
    ctrl = VelocityPID(with_motors, (0.3, 0.0, 0.0), kp=[8.0, 0.0, 1.0])
    run = wmrdyn.simulate(with_motors, duration=5.0, dt=1e-3, wheel_voltages=ctrl, backend="numpy", progress=False)
    assert abs(run.velocity[-1, 0] - 0.3) < 1e-3 < abs(run.velocity[1000, 0] - 0.3) and abs(run.velocity[-1, 2]) < 1e-3
    # asked for more than the no-load speed R_w V_s / (k_e N), the law saturates at the supply
    fast = VelocityPID(with_motors, (2.0, 0.0, 0.0), kp=[8.0, 0.0, 1.0])
    run = wmrdyn.simulate(with_motors, duration=1.0, dt=1e-3, wheel_voltages=fast, backend="numpy", progress=False)
    assert np.max(np.abs(run.extra["motor_voltages"])) == pytest.approx(12.0, abs=1e-12)
    assert run.velocity[-1, 0] < R_W * 12.0 / (0.03 * 20.0)


def test_a_controller_refuses_a_batch_of_motors_naming_it():
    from wmrdyn.control import VelocityPID

    motors = DCMotor(np.array([0.025, 0.03]), 1.5, 12.0, gear_ratio=20.0)
    robot = DifferentialDrive(RigidBody(np.array([4.0, 5.0]), 0.08, (0.05, 0.0)), R_W, L_W, actuators=motors, **WHEEL)
    with pytest.raises(ValueError, match="model: a controller"):
        VelocityPID(robot, (0.3, 0.0, 0.0))


def test_a_velocity_pid_on_motors_with_inductance_holds_its_speed():
    """The law's command is the quasi-static inverse of the motor (the L = 0 law): with L > 0 the current
    reaches what it asks for after the lag L / R, a fraction of a millisecond, and the loop holds its speed."""
    from wmrdyn.control import VelocityPID

    motor = _motor(viscous_friction=2e-5, coulomb_friction=1e-3, friction_speed=0.5, inductance=1e-3)
    robot = DifferentialDrive(RigidBody(4.0, 0.08, (0.05, 0.0)), R_W, L_W, actuators=motor, **WHEEL)
    ctrl = VelocityPID(robot, (0.3, 0.0, 0.0), kp=[8.0, 0.0, 1.0])
    assert ctrl.input_name == "wheel_voltages"
    run = wmrdyn.simulate(robot, duration=5.0, dt=1e-3, wheel_voltages=ctrl, backend="numpy", progress=False)
    assert abs(run.velocity[-1, 0] - 0.3) < 1e-3 < abs(run.velocity[1000, 0] - 0.3) and abs(run.velocity[-1, 2]) < 1e-3


def test_the_command_lines_energy_line_counts_the_magnetic_energy(tmp_path, capsys):
    # wmrdyn simulate's balance: electrical energy = Delta T + Delta E_L + copper and friction losses
    from wmrdyn.io.cli import main

    text = _SCENARIO.format(actuators="torque_constant = 0.025\nresistance = 1.5\nvoltage_limit = 12.0\ninductance = 1e-3",
                            input="wheel_voltages = [12.0, 6.0]").replace("dt = 0.001", "dt = 5e-5")  # fmt: skip
    (tmp_path / "s.toml").write_text(text)
    assert main(["simulate", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--no-plot"]) == 0
    line = next(ln for ln in capsys.readouterr().out.splitlines() if ln.startswith("energy:"))
    numbers = dict(re.findall(r"(T\(end\) - T\(0\)|electrical energy|magnetic energy stored|difference)(?: =)? (-?[\d.e+-]+) J", line))
    stored, supplied = float(numbers["magnetic energy stored"]), float(numbers["electrical energy"])
    assert stored > 1e-3 * supplied > 0  # the windings hold a share of what the supply gave, 1/2 L i^2
    # with it counted, the line balances to the trapezoid rule's error on the 0.67 ms rise of the current
    assert abs(float(numbers["difference"])) < 0.01 * stored, line


def test_a_scenario_gives_each_driven_wheel_its_own_motor():
    one = "torque_constant = 0.025\nresistance = 1.5\nvoltage_limit = 12.0"
    two = one.replace("0.025", "0.03")
    text = _SCENARIO.format(actuators=f"[[actuators.motors]]\n{one}\n[[actuators.motors]]\n{two}", input="wheel_voltages = [12.0, 12.0]")
    robot = parse_scenario(tomllib.loads(text)).robot
    assert [float(m.torque_constant) for m in robot.actuators] == [0.025, 0.03]
    by_hand = DifferentialDrive(RigidBody(4.0, 0.08), 0.05, 0.2, wheel_mass=0.3, wheel_spin_inertia=0.001,
                                actuators=[DCMotor(0.025, 1.5, 12.0), DCMotor(0.03, 1.5, 12.0)])  # fmt: skip
    kw = dict(duration=0.05, dt=1e-3, wheel_voltages=[12.0, 12.0], backend="numpy", progress=False)
    a, b = wmrdyn.simulate(robot, **kw), wmrdyn.simulate(by_hand, **kw)
    np.testing.assert_array_equal(a.pose, b.pose)
    assert a.velocity[-1, 2] > 0  # the right wheel's stronger motor turns the robot to the left
    bad = [
        (f"[[actuators.motors]]\n{one}\n[[actuators.motors]]\n{two.replace('resistance = 1.5', 'resistance = -1.5')}",
         r"\[actuators.motors\[1\]\] resistance"),
        (f"gear_ratio = 2.0\n[[actuators.motors]]\n{one}", r"\[actuators\] gear_ratio: give each motor's keys in its own"),
        (f"[[actuators.motors]]\n{one}\nvoltag_limit = 1.0", r"\[actuators.motors\[0\]\] voltag_limit: unknown key"),
        (f"[[actuators.motors]]\n{one}", r"\[actuators\] motors: expected one \[\[actuators.motors\]\] table per driven wheel \(2\), got 1"),
    ]  # fmt: skip
    for actuators, message in bad:
        with pytest.raises(ScenarioError, match=message):
            parse_scenario(tomllib.loads(_SCENARIO.format(actuators=actuators, input="wheel_voltages = [12.0, 12.0]")))
