"""Controllers for steered robots: :class:`wmrdyn.control.PurePursuit` on the steering input and
:class:`wmrdyn.control.SpeedPI` on the driven wheels, run inside the kernels as data like the others.

Proven against what holds independently of the code:

- the law's steering angle is that of the circle through B, tangent to the heading, through the target
  (its centre found on B's normal, another construction than the law's chord formula);
- on ideal rolling a car-like robot started off a circle reference converges onto it: the arc from B
  tangent to the heading through a point of the circle is the circle itself, so that pure pursuit has
  no steady error on a circle, and the speed loop holds the reference's speed and turn rate;
- the compiled kernel gives the NumPy twin's numbers to the bit, and new gains or another reference
  compile nothing;
- on tyres, behind a steering servo (the car of ``wmrdyn/PathTracking-v0``), it follows a circle and a
  figure eight within centimetres;
- the speed PI's clip stops its integral (no wind-up), and bad arguments are refused by name.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import wmrdyn
from wmrdyn.control import Circle, FigureEight, Line, PurePursuit, SpeedPI
from wmrdyn.engine.protocol import HAVE_NUMBA

CAR = wmrdyn.CarLike(wmrdyn.RigidBody(10.0, 0.4, (0.25, 0.0)), 0.08, 0.5, 0.2, wheel_mass=0.3, wheel_spin_inertia=1e-2)
CIRCLE = Circle((0.0, 3.0), 3.0, 1.5, phase=-math.pi / 2)  # through the origin, heading +x there, counter-clockwise


def _arc_steering(pose, target, L):
    """The bicycle's steering angle on the circle through B tangent to the heading and through ``target``:
    its centre is B + rho n (n the left normal), with |B + rho n - target| = |rho|."""
    n = np.array([-math.sin(pose[2]), math.cos(pose[2])])
    d = np.asarray(target) - np.asarray(pose[:2])
    rho = d @ d / (2.0 * (d @ n))  # |d - rho n|^2 = rho^2
    return math.atan(L / rho)


@pytest.mark.parametrize("seed", range(5))
def test_the_steering_angle_is_the_arcs_through_the_target(seed):
    rng = np.random.default_rng(seed)
    ref = FigureEight(size=4.0, period=20.0)
    pp = PurePursuit(CAR, ref, lookahead_time=float(rng.uniform(0.2, 1.0)))
    t = float(rng.uniform(0.0, 20.0))
    pose = np.array([*ref.at(t)[:2], 0.0]) + rng.normal(0.0, [0.3, 0.3, 0.4])
    target = ref.at(t + pp.lookahead_time)[:2]
    delta = _arc_steering(pose, target, 0.5)
    z = float(rng.uniform(-0.3, 0.3))
    rate, dz = pp(t, pose, [1.0, 0.0, 0.0], [z])  # steered by its rate: k (delta - z), twice (the input and z')
    assert rate == dz
    np.testing.assert_allclose(rate, 20.0 * (delta - z), rtol=1e-12, atol=1e-12)
    servo = wmrdyn.CarLike(wmrdyn.RigidBody(10.0, 0.4), 0.08, 0.5, 0.2, servo=wmrdyn.SteeringServo(0.05, 6.0, angle_limit=0.3))
    clipped = PurePursuit(servo, ref, lookahead_time=pp.lookahead_time)
    assert clipped.lock == 0.3 and clipped.n_states == 0
    np.testing.assert_allclose(clipped(t, pose, [1.0, 0.0, 0.0]), [np.clip(delta, -0.3, 0.3)], rtol=1e-12, atol=1e-12)


def test_on_ideal_rolling_a_car_converges_onto_a_circle_at_its_speed():
    pp = PurePursuit(CAR, CIRCLE, lookahead_time=0.6)
    sp = SpeedPI(CAR, CIRCLE, kp=20.0, ki=10.0, position_gain=1.0)
    tr = wmrdyn.simulate(CAR, duration=20.0, dt=2e-3, pose=(0.0, -0.3, 0.2), velocity=(1.0, 0.0, 0.0), wheel_torques=sp,
                         steering_rates=pp, backend="numpy", progress=False)  # fmt: skip
    radius = np.hypot(tr.pose[:, 0], tr.pose[:, 1] - 3.0)
    assert abs(radius[0] - 3.3) < 1e-12 and np.ptp(radius[tr.t > 15.0]) < 1e-7
    np.testing.assert_allclose(radius[-1], 3.0, atol=1e-7)
    assert pp.tracking_error(tr.t[-1:], tr.pose[-1:])[0] < 1e-5  # at the reference point, not only on its circle
    np.testing.assert_allclose(tr.velocity[-1], [1.5, 0.0, 0.5], atol=1e-6)
    # the law's state is the angle its rates add up to: the robot's own steering angle, integrated alike
    np.testing.assert_allclose(tr.extra["controller_state"][:, 1], tr.extra["steering"][:, 0], atol=1e-12)  # after the PI's z
    np.testing.assert_allclose(tr.extra["steering"][-1, 0], math.atan(0.5 / 3.0), atol=1e-7)


@pytest.mark.skipif(not HAVE_NUMBA, reason="the compiled kernels need Numba")
def test_compiled_equals_the_twin_and_new_gains_compile_nothing():
    from test_controller_data import _compiles

    run = dict(duration=0.5, dt=2e-3, pose=(0.0, -0.2, 0.1), velocity=(1.0, 0.0, 0.0), progress=False)
    pp, sp = PurePursuit(CAR, CIRCLE, lookahead_time=0.6), SpeedPI(CAR, CIRCLE, kp=20.0, ki=10.0, limit=3.0)
    a = wmrdyn.simulate(CAR, wheel_torques=sp, steering_rates=pp, backend="numba", **run)
    b = wmrdyn.simulate(CAR, wheel_torques=sp, steering_rates=pp, backend="numpy", **run)
    for name in ("pose", "velocity"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name))
    np.testing.assert_array_equal(a.extra["controller_state"], b.extra["controller_state"])
    other = Line((0.0, -0.5), 0.2, 2.0)
    pp2, sp2 = PurePursuit(CAR, other, lookahead_time=0.3, steering_gain=8.0), SpeedPI(CAR, other, kp=5.0, ki=1.0, position_gain=2.0)
    assert _compiles(lambda: wmrdyn.simulate(CAR, wheel_torques=sp2, steering_rates=pp2, backend="numba", **run)) == 0


def test_on_tyres_behind_a_servo_it_follows_a_circle_and_a_figure_eight():
    from wmrdyn.envs.path_tracking import PathTrackingTask

    task = PathTrackingTask()
    car = task.robot({k: np.float64(v) for k, v in task.parameters.items()})  # LinearTyre, a servo of 0.05 s
    for ref, duration, pose, bound in ((Circle((0.0, 4.0), 4.0, 2.5, phase=-math.pi / 2), 12.0, (0.0, 0.0, 0.0), 0.03),
                                       (FigureEight(size=6.0, period=30.0), 20.0, None, 0.03)):  # fmt: skip
        pose = pose or (0.0, 0.0, ref.at(0.0)[8])
        pp, sp = PurePursuit(car, ref, lookahead_time=0.4), SpeedPI(car, ref, kp=5.0, ki=5.0, limit=2.0)
        tr = wmrdyn.simulate(car, duration=duration, dt=2.5e-3, pose=pose, velocity=(2.0, 0.0, 0.0), wheel_torques=sp,
                             steering_commands=pp, method="rk4", backend="numpy", progress=False)  # fmt: skip
        e = pp.tracking_error(tr.t, tr.pose)
        assert e[tr.t > 5.0].max() < bound, (ref, e[tr.t > 5.0].max())
        assert np.abs(tr.extra["steering"]).max() <= 0.5 + 1e-12  # the servo's lock


def test_the_speed_pis_clip_stops_its_integral():
    sp = SpeedPI(CAR, 2.0, kp=4.0, ki=2.0, limit=3.0)
    assert sp.n_states == 1 and sp.size == 2 and sp.input_name == "wheel_torques"
    np.testing.assert_allclose(sp(0.0, [0, 0, 0], [1.5, 0, 0], [0.25]), [2.5, 2.5, 0.5])  # 4 * 0.5 + 2 * 0.25, e = 0.5
    np.testing.assert_allclose(sp(0.0, [0, 0, 0], [1.0, 0, 0], [1.0]), [3.0, 3.0, 0.0])  # 6 clipped to 3: z stops
    np.testing.assert_allclose(sp(0.0, [0, 0, 0], [2.5, 0, 0], [2.0]), [2.0, 2.0, -0.5])  # under the clip it unwinds
    np.testing.assert_allclose(SpeedPI(CAR, 2.0, kp=4.0)(0.0, [0, 0, 0], [1.5, 0, 0]), [2.0, 2.0])  # no integral, no state


def test_bad_arguments_are_refused_by_name():
    drive = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5), 0.1, 0.3)
    with pytest.raises(TypeError, match="model: pure pursuit steers a robot with one steering input"):
        PurePursuit(drive, CIRCLE)
    with pytest.raises(TypeError, match="reference"):
        PurePursuit(CAR, (1.0, 2.0))
    for bad in (0.0, -1.0, math.nan, math.inf):
        with pytest.raises(ValueError, match="lookahead_time"):
            PurePursuit(CAR, CIRCLE, lookahead_time=bad)
    with pytest.raises(ValueError, match="wheelbase"):
        PurePursuit(CAR, CIRCLE, wheelbase=-0.5)
    with pytest.raises(ValueError, match="lookahead_time: expected one"):
        PurePursuit(CAR, CIRCLE, lookahead_time=[0.5, 0.6])
    with pytest.raises(TypeError, match="model: the speed PI drives a wheeled robot's wheels"):
        SpeedPI(wmrdyn.RigidBody(2.0, 0.5), 1.0)
    with pytest.raises(ValueError, match="kp"):
        SpeedPI(CAR, 1.0, kp=0.0)
    with pytest.raises(ValueError, match="ki"):
        SpeedPI(CAR, 1.0, ki=-1.0)
    with pytest.raises(ValueError, match="reference"):
        SpeedPI(CAR, math.nan)
    with pytest.raises(ValueError, match="the controller drives 1 inputs, the model takes 2"):
        wmrdyn.simulate(CAR, duration=0.01, dt=1e-3, wheel_torques=PurePursuit(CAR, CIRCLE), progress=False)


_SCENARIO = """
[robot]
type = "car-like"
mass = 10.0
inertia = 0.4
centroid = [0.25, 0.0]
wheel_radius = 0.08
wheelbase = 0.5
half_track = 0.2
wheel_mass = 0.3
wheel_spin_inertia = 0.01

[initial]
pose = [0.0, -0.3, 0.2]
velocity = [1.0, 0.0, 0.0]
steering = [0.0]
{input}
[controller]
type = "pure-pursuit"
lookahead_time = 0.6
kp = 20.0
ki = 10.0
{extra}
[controller.reference]
type = "circle"
centre = [0.0, 3.0]
radius = 3.0
speed = 1.5
phase = -1.5707963267948966

[simulation]
duration = 2.0
dt = 0.002
method = "rk4"
"""


def test_a_scenarios_pure_pursuit_steers_and_its_speed_pi_drives():
    import tomllib

    from wmrdyn.io.scenario import ScenarioError, parse_scenario

    scenario = parse_scenario(tomllib.loads(_SCENARIO.format(input="", extra="")))
    assert isinstance(scenario.controller, PurePursuit) and isinstance(scenario.drive, SpeedPI)
    assert (scenario.controller.lookahead_time, scenario.drive.kp, scenario.drive.ki) == (0.6, 20.0, 10.0)
    options = scenario.simulation_options()
    assert options["steering_rates"] is scenario.controller and options["wheel_torques"] is scenario.drive
    got = wmrdyn.simulate(scenario.robot, **options, backend="numpy", progress=False)
    pp, sp = PurePursuit(CAR, CIRCLE, lookahead_time=0.6), SpeedPI(CAR, CIRCLE, kp=20.0, ki=10.0)
    want = wmrdyn.simulate(CAR, duration=2.0, dt=2e-3, pose=(0.0, -0.3, 0.2), velocity=(1.0, 0.0, 0.0), wheel_torques=sp,
                           steering_rates=pp, method="rk4", backend="numpy", progress=False)  # fmt: skip
    np.testing.assert_array_equal(got.pose, want.pose)
    bad = {("[input]\nsteering_rates = [0.1]\n", ""): r"\[input\] steering_rates: the \[controller\] computes steering_rates",
           ("[input]\nwheel_torques = [0.1, 0.1]\n", ""): r"\[input\] wheel_torques: the \[controller\] computes wheel_torques",
           ("", "kv = 3.0"): r"\[controller\] kv: unknown key", ("", "lookahead_time = -1.0"): r"\[controller\]",
           ("", 'limit = "fast"'): r"\[controller\] limit"}  # fmt: skip
    for (given, extra), message in bad.items():
        text = _SCENARIO.format(input=given, extra=extra).replace("lookahead_time = 0.6\n", "") if "lookahead" in extra else None
        with pytest.raises(ScenarioError, match=message):
            parse_scenario(tomllib.loads(text or _SCENARIO.format(input=given, extra=extra)))
