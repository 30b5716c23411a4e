"""Castors on the differential-drive preset, ``DifferentialDrive(..., castor=...)`` (issue 21).

Against something independent: the custom WheeledRobot on the same wheels; the castor-less drive (a
castor is massless and constrains nothing, so the body moves as without it, and on a tyre law a castor
that carries no load changes nothing); the statics of three supports solved by hand for the normal
loads; and a castor's no-slip kinematics, which make it trail the motion."""

import numpy as np
import pytest

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

import wmrdyn
from wmrdyn import CastorWheel, DifferentialDrive, FixedWheel, LinearTyre, RigidBody, WheeledRobot
from wmrdyn.io.scenario import ScenarioError, parse_scenario

BACKEND = "numpy"  # a tyre kernel takes 20-30 s to compile: these short runs go on the NumPy twin
R, L, MW, IW, IYAW = 0.06, 0.2, 0.4, 2e-3, 1e-3
OPTS = dict(wheel_mass=MW, wheel_spin_inertia=IW, wheel_yaw_inertia=IYAW)
CHASSIS = RigidBody(10.0, 0.5, (0.1, 0.02))  # ahead of the axle and a little to the left
TYRE = LinearTyre(12.0, 9.0)


def custom(chassis, pivots, radius, offset, **kw):
    """The WheeledRobot that the preset with castors at ``pivots`` should be, built wheel by wheel."""
    w = dict(mass=MW, spin_inertia=IW, yaw_inertia=IYAW)
    wheels = [FixedWheel((0.0, L), 0.0, R, **w), FixedWheel((0.0, -L), 0.0, R, **w)]
    return WheeledRobot(chassis, wheels + [CastorWheel(p, 0.0, radius, offset) for p in pivots], **kw)


def run(robot, **kw):
    options = dict(duration=0.4, dt=2e-3, velocity=(0.4, 0.0, 0.3), wheel_torques=(0.3, 0.1), backend=BACKEND, progress=False)
    return wmrdyn.simulate(robot, **{**options, **kw})


def test_the_preset_is_the_custom_layout_on_ideal_rolling():
    pivots = [(0.3, 0.0), (-0.25, 0.05)]
    preset = DifferentialDrive(CHASSIS, R, L, **OPTS, castor=pivots, castor_radius=0.025, castor_offset=0.02)
    ref = custom(CHASSIS, pivots, 0.025, 0.02)
    assert preset.type == ref.type == (2, 0) and preset.n_castors == 2 and preset.n_inputs == 2
    xi = np.array([0.4, 0.0, 0.3])
    np.testing.assert_array_equal(preset.inertia_matrix(), ref.inertia_matrix())
    np.testing.assert_array_equal(preset.wheel_rates(xi, castor=[0.2, -0.1]), ref.wheel_rates(xi, castor=[0.2, -0.1]))
    a, b = run(preset), run(ref)
    np.testing.assert_allclose(a.pose, b.pose, rtol=0, atol=1e-14)
    np.testing.assert_allclose(a.velocity, b.velocity, rtol=0, atol=1e-14)
    np.testing.assert_allclose(a.extra["castor_angles"], b.extra["castor_angles"], rtol=0, atol=1e-14)
    assert a.extra["wheel_rates"].shape == (len(a), 4)
    # independent: massless castors that constrain nothing leave D and the body's motion as without them
    bare = DifferentialDrive(CHASSIS, R, L, **OPTS)
    np.testing.assert_allclose(preset.inertia_matrix(), bare.inertia_matrix(), rtol=1e-15, atol=0)
    c = run(bare)
    assert "castor_angles" not in c.extra
    np.testing.assert_allclose(a.pose, c.pose, rtol=0, atol=1e-10)
    np.testing.assert_allclose(a.velocity, c.velocity, rtol=0, atol=1e-10)
    assert np.ptp(a.extra["castor_angles"], axis=0).min() > 0.01  # the castors have swung: their own states


def test_the_preset_is_the_custom_layout_on_a_tyre_law():
    preset = DifferentialDrive(CHASSIS, R, L, **OPTS, castor=(0.3, 0.0), ground=TYRE)
    ref = custom(CHASSIS, [(0.3, 0.0)], R / 2, R / 2, ground=TYRE)  # the documented defaults
    assert (preset.castor, preset.castor_radius, preset.castor_offset) == (((0.3, 0.0),), R / 2, R / 2)
    a, b = run(preset), run(ref)
    for name in ("pose", "velocity", "kinetic_energy"):
        np.testing.assert_allclose(getattr(a, name), getattr(b, name), rtol=0, atol=1e-14)
    for name in ("wheel_rates", "normal_loads", "longitudinal_forces", "lateral_forces"):
        np.testing.assert_allclose(a.extra[name], b.extra[name], rtol=0, atol=1e-12)


def test_a_castor_that_carries_no_load_changes_nothing_on_a_tyre_law():
    # the centroid on the axle: the castor's static load W x_b / x_c is 0, so the robot is the bare drive
    body = RigidBody(10.0, 0.5, (0.0, 0.0))
    with_castor = run(DifferentialDrive(body, R, L, **OPTS, castor=(0.3, 0.0), ground=TYRE))
    bare = run(DifferentialDrive(body, R, L, **OPTS, ground=TYRE))
    np.testing.assert_allclose(with_castor.extra["normal_loads"], 10.8 * 9.81 / 2, rtol=1e-12)
    np.testing.assert_allclose(with_castor.pose, bare.pose, rtol=0, atol=1e-12)
    # the loads agree to rounding (a 3 x 3 least-norm solve against a 2 x 3 one), which the stiff spins amplify
    np.testing.assert_allclose(with_castor.extra["wheel_rates"], bare.extra["wheel_rates"], rtol=1e-9, atol=0)


def test_a_centroid_ahead_of_the_axle_goes_on_a_tyre_law_with_a_castor():
    xc, yc = 0.3, 0.05
    with pytest.raises(ValueError, match=r"^ground: the wheels cannot carry the centroid.*castor=\(x, y\)"):
        DifferentialDrive(CHASSIS, R, L, **OPTS, ground=TYRE)
    robot = DifferentialDrive(CHASSIS, R, L, **OPTS, castor=(xc, yc), ground=TYRE)
    traj = run(robot, velocity=(0.0, 0.0, 0.0), wheel_torques=(0.2, 0.2))
    assert traj.velocity[-1, 0] > 0.05 and np.all(np.isfinite(traj.velocity))
    assert "castor_angles" not in traj.extra and traj.extra["normal_loads"].shape == (len(traj), 2)
    # the composite body by hand: chassis plus the two wheel masses at (0, +-L)
    m = 10.0 + 2 * MW
    W = m * 9.81
    xb, yb = 10.0 * 0.1 / m, 10.0 * 0.02 / m
    # the three supports' statics by hand: moments about the axle give the castor's load, then the rest
    Fc = W * xb / xc
    diff = (W * yb - yc * Fc) / L
    F_left, F_right = (W - Fc + diff) / 2, (W - Fc - diff) / 2
    Fz = traj.extra["normal_loads"]
    np.testing.assert_allclose(Fz, np.broadcast_to([F_left, F_right], Fz.shape), rtol=1e-12)
    # and what the recorded loads leave to the castor balances the weight and its moment about B
    castor = W - Fz.sum(axis=1)
    assert np.all(castor > 0.3 * W)
    np.testing.assert_allclose(castor * xc, W * xb, rtol=1e-12)
    np.testing.assert_allclose(L * (Fz[:, 0] - Fz[:, 1]) + yc * castor, W * yb, rtol=1e-10, atol=1e-12 * W)


def test_the_castor_trails_once_the_motion_straightens():
    # a centroid ahead of the axle and no torque: the yaw rate dies out (r_dot = -m x_b u r / I_B) and
    # the robot ends driving straight ahead; the castor swings during the turn, then trails its pivot
    body = RigidBody(10.0, 0.5, (0.1, 0.0))
    robot = DifferentialDrive(body, R, L, **OPTS, castor=(0.3, 0.0), castor_offset=0.03)
    traj = wmrdyn.simulate(robot, duration=8.0, dt=2e-3, velocity=(0.5, 0.0, 1.5), backend=BACKEND, progress=False)
    beta = traj.extra["castor_angles"][:, 0]
    u, r = traj.velocity[-1, 0], traj.velocity[-1, 2]
    assert u > 0.5 and abs(r) < 0.02
    assert np.abs(beta).max() > 0.3  # it swung while turning
    e = np.array([np.cos(beta[-1]), np.sin(beta[-1])])
    v_pivot = np.array([u - r * 0.0, traj.velocity[-1, 1] + r * 0.3])
    # trailing: its rolling direction along the pivot's velocity, so the contact (pivot - d e) lies behind
    assert np.cos(beta[-1]) > 0.999 and e @ v_pivot > 0.999 * np.linalg.norm(v_pivot)


def test_repr_and_ideal_rolling_keep_the_castors():
    robot = DifferentialDrive(CHASSIS, R, L, **OPTS, castor=(0.3, 0.0), castor_offset=0.02, ground=TYRE)
    text = repr(robot)
    assert "castor=((0.3, 0.0),), castor_radius=0.03, castor_offset=0.02, ground=LinearTyre(" in text
    ideal = robot.ideal_rolling()
    assert isinstance(ideal, DifferentialDrive) and ideal.ground is None and ideal.n_castors == 1
    assert repr(ideal) == text.split(", ground=")[0] + ")"
    assert "castor" not in repr(DifferentialDrive(CHASSIS, R, L))


@pytest.mark.parametrize(
    "kw, message",
    [
        (dict(castor="front"), r"^castor: expected a number"),
        (dict(castor=(0.3, 0.0, 0.1)), r"^castor: expected a pivot \(x, y\) \[m\] in B or a list of them, .*got shape \(3,\)"),
        (dict(castor=[]), r"^castor: expected a pivot .*got shape \(0,\)"),
        (dict(castor=[(0.3, 0.0), (0.2,)]), r"^castor: "),
        (dict(castor=(float("nan"), 0.0)), r"^castor: expected finite values"),
        (dict(castor=(1e13, 0.0)), r"^castor: expected a value of magnitude at most 1e\+12 m"),
        (dict(castor=True), r"^castor: expected a number, got a bool"),
        (dict(castor_radius=0.02), r"^castor_radius: 0.02 given without castor"),
        (dict(castor_offset=0.02), r"^castor_offset: 0.02 given without castor"),
        (dict(castor=(0.3, 0.0), castor_radius=-0.02), r"^castor_radius: expected a value > 0"),
        (dict(castor=(0.3, 0.0), castor_offset=0.0), r"^castor_offset: expected a value > 0"),
        (dict(castor=(0.3, 0.0), castor_offset=1e-320), r"^castor_offset: 1e-320 is too small: .* for wheel 2 \(castor\)$"),
        (
            dict(castor=(-0.3, 0.0), ground=TYRE),
            r"^ground: the centroid lies outside the support polygon; wheel 2 \(castor\) would carry -",
        ),
    ],
)
def test_bad_castor_arguments_are_refused_in_one_line(kw, message):
    with pytest.raises(ValueError) as info:
        DifferentialDrive(CHASSIS, R, L, **OPTS, **kw)
    assert "\n" not in str(info.value)
    assert info.match(message)


SCENARIO = """
[robot]
type = "differential-drive"
mass = 10.0
inertia = 0.5
centroid = [0.1, 0.02]
wheel_radius = 0.06
half_track = 0.2
wheel_spin_inertia = 2e-3
{robot}
[ground]
model = "linear"
longitudinal_stiffness = 12.0
cornering_stiffness = 9.0

[simulation]
duration = 0.1
dt = 0.001
"""


def test_a_scenario_file_takes_castors_on_a_differential_drive():
    one = parse_scenario(tomllib.loads(SCENARIO.format(robot="castor = [0.3, 0.05]\ncastor_offset = 0.02"))).robot
    assert repr(one) == repr(DifferentialDrive(CHASSIS, R, L, wheel_spin_inertia=2e-3, castor=(0.3, 0.05), castor_offset=0.02, ground=TYRE))
    two = parse_scenario(tomllib.loads(SCENARIO.format(robot="castor = [[0.3, 0.05], [0.3, -0.05]]\ncastor_radius = 0.02"))).robot
    assert two.castor == ((0.3, 0.05), (0.3, -0.05)) and (two.castor_radius, two.castor_offset) == (0.02, 0.02)


@pytest.mark.parametrize(
    "robot, message",
    [
        ("", r"^\[robot\] ground: the wheels cannot carry the centroid .*castor=\(x, y\)"),
        ("castor = 0.3", r"^\[robot\] castor: expected a pivot \[x, y\] in B \[m\] or a list of them"),
        ("castor = []", r"^\[robot\] castor: expected a pivot"),
        ('castor = [0.3, "a"]', r"^\[robot\] castor\[1\]: expected a number"),
        ("castor = [[0.3, 0.0], [0.3]]", r"^\[robot\] castor\[1\]: expected a list of 2 numbers"),
        ("castor = [0.3, 0.0]\ncastor_offset = -1.0", r"^\[robot\] castor_offset: expected a number > 0"),
        ("castor_radius = 0.02", r"^\[robot\] castor_radius: 0.02 given without castor"),
        ("castor = [0.3, 0.0]\ncastor_angle = 0.1", r"^\[robot\] castor_angle: unknown key"),
    ],
)
def test_scenario_castor_errors_name_the_key(robot, message):
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(tomllib.loads(SCENARIO.format(robot=robot)))


def test_other_presets_refuse_a_castor_key():
    text = SCENARIO.replace('"differential-drive"', '"car-like"').replace("half_track = 0.2", "wheelbase = 0.5\nhalf_track = 0.2")
    with pytest.raises(ScenarioError, match=r"^\[robot\] castor: unknown key"):
        parse_scenario(tomllib.loads(text.format(robot="castor = [0.3, 0.0]")))
