"""Scenario files for wheeled robots, the example templates (package data), and ``wmrdyn simulate`` running them."""

import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wmrdyn
from wmrdyn.io.cli import main
from wmrdyn.io.scenario import ScenarioError, load_scenario, parse_scenario

try:
    import tomllib
except ModuleNotFoundError:  # pragma: no cover
    import tomli as tomllib

EXAMPLES = Path(__file__).resolve().parents[1] / "src" / "wmrdyn" / "data" / "examples"
EXPECTED = {
    "differential-drive.toml": wmrdyn.DifferentialDrive,
    "mecanum.toml": wmrdyn.Mecanum,
    "omni3.toml": wmrdyn.Omni3,
    "car-like.toml": wmrdyn.CarLike,
    "skid-steer.toml": wmrdyn.SkidSteer,
    "custom.toml": wmrdyn.WheeledRobot,
}

DD = """
[robot]
type = "differential-drive"
mass = 8.0
inertia = 0.25
centroid = [0.08, 0.0]
wheel_radius = 0.06
half_track = 0.18
{robot}
{rest}
[simulation]
duration = 0.5
dt = 0.01
"""


def _parse(text):
    return parse_scenario(tomllib.loads(text))


def _dd(robot="", rest=""):
    return _parse(DD.format(robot=robot, rest=rest))


ROBOT_FILES = ["turtlebot3.toml", "husky.toml"]  # robots from the shipped description files (tests/test_urdf.py)


def test_there_is_one_example_per_preset():
    assert sorted(p.name for p in EXAMPLES.glob("*.toml")) == sorted([*EXPECTED, "rigid-body.toml", *ROBOT_FILES])


@pytest.mark.parametrize("name", sorted(EXPECTED))
def test_each_example_runs_through_the_cli(name, tmp_path, capsys):
    scenario = load_scenario(EXAMPLES / name)
    assert isinstance(scenario.robot, EXPECTED[name])
    assert main(["simulate", str(EXAMPLES / name), "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "energy:" in out and (tmp_path / "trajectory.png").stat().st_size > 10_000
    traj = wmrdyn.Trajectory.from_csv(tmp_path / "trajectory.csv")
    robot = scenario.robot
    assert traj.extra["wheel_rates"].shape == (len(traj), robot.n_wheels)
    assert traj.extra["wheel_torques"].shape == (len(traj), robot.n_inputs)
    if robot.steering_size:
        assert traj.extra["steering"].shape == (len(traj), robot.steering_size)
    # the file's energy balance: T(end) - T(0) equals the work of the wheel torques (on a tyre law, the
    # work put in less what the tyres dissipate)
    dT = traj.kinetic_energy[-1] - traj.kinetic_energy[0]
    if robot.ground is None:
        assert abs(dT - traj.work[-1]) < 1e-4 * max(1.0, abs(dT))
    else:
        net = traj.extra["input_power"].reshape(len(traj)) - traj.extra["tyre_dissipation"].sum(axis=-1)
        work = np.sum(0.5 * (net[1:] + net[:-1]) * np.diff(traj.t))
        assert abs(dT - work) < 1e-4 * max(1.0, abs(dT))


def test_the_energy_line_of_a_steered_robot_counts_the_steering_work(tmp_path, capsys):
    """Steered wheels with yaw inertia take work from their steering actuators: the summary's balance
    is T(end) - T(0) = the work of the wheel torques and tau + the steering's, which it integrates from
    the recorded steering torques and beta_dot; here checked against beta_dot differenced from the
    recorded steering angles, and the balance closes where leaving the steering out would not."""
    text = (EXAMPLES / "car-like.toml").read_text()
    assert "wheel_yaw_inertia" in text
    text = "\n".join("wheel_yaw_inertia = 0.05" if line.startswith("wheel_yaw_inertia") else line for line in text.splitlines())
    path = tmp_path / "car.toml"
    path.write_text(text + "\n")
    assert main(["simulate", str(path), "--out", str(tmp_path), "--no-plot"]) == 0
    line = next(x for x in capsys.readouterr().out.splitlines() if x.startswith("energy:"))
    numbers = [
        float(w.rstrip(","))
        for w in line.replace("(difference", "").split()
        if w.rstrip(",)").replace(".", "").replace("e-", "").replace("-", "").isdigit()
    ]
    dT, work, steer, diff = numbers[-4:]
    traj = wmrdyn.Trajectory.from_csv(tmp_path / "trajectory.csv")
    beta_dot = np.gradient(traj.extra["steering_angles"], traj.t, axis=0)  # independent of the robot's linkage code
    power = np.sum(traj.extra["steering_torques"] * beta_dot, axis=-1)
    assert steer == pytest.approx(np.sum(0.5 * (power[1:] + power[:-1]) * np.diff(traj.t)), rel=1e-4)
    assert abs(steer) > 1e-2 and abs(diff) < 1e-2 * abs(steer)  # the steering's share is needed to close it
    assert dT == pytest.approx(work + steer + diff, abs=1e-6)
    robot = load_scenario(path).robot
    np.testing.assert_allclose(robot.steering_angle_rates(traj.extra["steering"], traj.extra["steering_rates"]), beta_dot, atol=0.03)
    with pytest.raises(ValueError, match=r"steering_rates: expected shape \(\.\.\., 1\)"):
        robot.steering_angle_rates(traj.extra["steering"], np.zeros((len(traj), 2)))
    with pytest.raises(ValueError, match="has no steerable wheels"):
        load_scenario(EXAMPLES / "differential-drive.toml").robot.steering_angle_rates([0.0], [0.0])


def test_an_example_runs_as_a_subprocess(tmp_path):
    done = subprocess.run(
        [sys.executable, "-m", "wmrdyn", "simulate", str(EXAMPLES / "car-like.toml"), "--out", str(tmp_path), "--no-plot", "-q"],
        capture_output=True,
        text=True,
        check=False,
    )
    assert done.returncode == 0, done.stderr
    header = (tmp_path / "trajectory.csv").read_text().splitlines()[0]
    assert "steering_angles_front-left" in header and "constraint_forces_front-right" in header


def test_every_preset_type_and_its_parameters():
    common = "mass = 10.0\ninertia = 0.5\ncentroid = [0.0, 0.0]\nwheel_radius = 0.05\nwheel_mass = 0.3\nwheel_spin_inertia = 1e-3\nwheel_yaw_inertia = 5e-4\n"
    sim = "[simulation]\nduration = 0.1\ndt = 0.01\n"
    cases = {
        "differential-drive": ("half_track = 0.2", wmrdyn.DifferentialDrive, dict(half_track=0.2)),
        "mecanum": ("half_length = 0.2\nhalf_width = 0.15", wmrdyn.Mecanum, dict(half_length=0.2, half_width=0.15)),
        "omni3": ("radius = 0.2", wmrdyn.Omni3, dict(radius=0.2)),
        "car-like": ("wheelbase = 0.5\nhalf_track = 0.2", wmrdyn.CarLike, dict(wheelbase=0.5, half_track=0.2)),
    }
    for kind, (geometry, cls, values) in cases.items():
        robot = _parse(f'[robot]\ntype = "{kind}"\n{common}{geometry}\n{sim}').robot
        assert type(robot) is cls
        assert (robot.wheel_radius, robot.wheel_mass, robot.wheel_spin_inertia, robot.wheel_yaw_inertia) == (0.05, 0.3, 1e-3, 5e-4)
        assert all(getattr(robot, k) == v for k, v in values.items())
    # a rigid body without [[wheels]] stays the lecture's body
    assert type(_parse(f"[robot]\nmass = 1.0\ninertia = 1.0\ncentroid = [0.0, 0.0]\n{sim}").robot) is wmrdyn.RigidBody


def test_a_custom_layout_from_a_wheels_list():
    text = """
[robot]
type = "rigid-body"
mass = 5.0
inertia = 0.2
centroid = [0.1, 0.0]
[[wheels]]
kind = "steerable"
position = [0.4, 0.0]
radius = 0.05
spin_inertia = 1e-3
[[wheels]]
kind = "swedish"
position = [-0.2, 0.2]
orientation = 0.4
radius = 0.04
roller_angle = 0.3
driven = false
[[wheels]]
kind = "swedish"
position = [-0.2, -0.2]
orientation = -0.4
radius = 0.04
roller_angle = 0.0
mass = 0.2
[initial]
steering = [0.2]
[input]
times = [0.0, 1.0]
wheel_torques = [[0.1, 0.0], [0.2, 0.1]]
steering_rates = [[0.1], [0.0]]
[simulation]
duration = 0.5
dt = 0.01
"""
    scenario = _parse(text)
    robot = scenario.robot
    assert isinstance(robot, wmrdyn.WheeledRobot) and robot.type == (2, 1)
    assert [w.kind for w in robot.wheels] == ["steerable", "swedish", "swedish"]
    assert robot.wheels[1].roller_angle == 0.3 and robot.driven_wheels == (0, 2)
    np.testing.assert_array_equal(scenario.steering, [0.2])
    np.testing.assert_allclose(scenario.wheel_torques(0.5), [0.15, 0.05])
    np.testing.assert_allclose(scenario.steering_rates(0.5), [0.05])
    traj = wmrdyn.simulate(robot, **scenario.simulation_options())
    assert traj.extra["steering"][0, 0] == 0.2


def test_constant_and_tabulated_wheel_torques():
    constant = _dd(rest="[input]\nwheel_torques = [0.1, 0.2]\n")
    np.testing.assert_array_equal(constant.wheel_torques(3.0), [0.1, 0.2])
    np.testing.assert_array_equal(constant.tau(0.0), [0.0, 0.0, 0.0])
    table = _dd(rest="[input]\ntimes = [0.0, 2.0]\nwheel_torques = [[0.0, 0.0], [0.2, 0.4]]\ntau = [[1.0, 0.0, 0.0], [1.0, 0.0, 0.0]]\n")
    np.testing.assert_allclose(table.wheel_torques(1.0), [0.1, 0.2])
    np.testing.assert_allclose(table.tau(1.0), [1.0, 0.0, 0.0])
    assert "steering" not in table.simulation_options()


@pytest.mark.parametrize(
    "robot, rest, message",
    [
        ("half_length = 0.2", "", r"^\[robot\] half_length: unknown key \(expected one of: .*half_track"),
        ("wheel_mass = -1.0", "", r"^\[robot\] wheel_mass: expected a value >= 0, got -1.0"),
        ('wheel_spin_inertia = "big"', "", r"^\[robot\] wheel_spin_inertia: expected a number"),
        ("", "[input]\nwheel_torques = [0.1, 0.2, 0.3]\n", r"^\[input\] wheel_torques: expected a list of 2 numbers"),
        ("", "[input]\nsteering_rates = [0.1]\n", r"^\[input\] steering_rates: only a robot with steerable wheels"),
        ("", "[initial]\nsteering = [0.1]\n", r"^\[initial\] steering: only a robot with steerable wheels"),
        ("", "[input]\ntimes = [0.0, 1.0]\nwheel_torques = [[0.1, 0.2]]\n", r"^\[input\] wheel_torques: expected 2 rows"),
        ("", "[input]\ntimes = [0.0, 1.0]\n", r"^\[input\] wheel_torques: missing key"),
        (
            "",
            '[[wheels]]\nkind = "fixed"\nposition = [0.0, 0.1]\nradius = 0.05\n',
            r"^\[\[wheels\]\]: a wheel list goes with \[robot\] type = \"rigid-body\"",
        ),
    ],
)
def test_errors_name_the_table_and_the_key(robot, rest, message):
    with pytest.raises(ScenarioError, match=message):
        _dd(robot, rest)


def test_missing_or_bad_preset_sizes():
    head = "[robot]\nmass = 1.0\ninertia = 1.0\ncentroid = [0.0, 0.0]\n"
    sim = "[simulation]\nduration = 1.0\ndt = 0.1\n"
    with pytest.raises(ScenarioError, match=r"^\[robot\] half_track: missing key"):
        _parse(head + 'type = "differential-drive"\nwheel_radius = 0.05\n' + sim)
    with pytest.raises(ScenarioError, match=r"^\[robot\] wheelbase: expected a number > 0, got -0.6"):
        _parse(head + 'type = "car-like"\nwheel_radius = 0.05\nwheelbase = -0.6\nhalf_track = 0.2\n' + sim)


BODY = "[robot]\nmass = 5.0\ninertia = 0.2\ncentroid = [0.0, 0.0]\n[simulation]\nduration = 1.0\ndt = 0.1\n"


@pytest.mark.parametrize(
    "wheels, message",
    [
        (
            '[[wheels]]\nkind = "rolling"\nposition = [0.0, 0.1]\nradius = 0.05\n',
            r"^\[wheels\[0\]\] kind: expected one of 'fixed', 'steerable', 'swedish', 'castor', got 'rolling'",
        ),
        (
            '[[wheels]]\nkind = "fixed"\nposition = [0.0, 0.1]\nradius = 0.05\n[[wheels]]\nkind = "castor"\nposition = [0.0, 0.1]\nradius = 0.05\n',
            r"^\[wheels\[1\]\] offset: missing key",
        ),
        (
            '[[wheels]]\nkind = "castor"\nposition = [0.0, 0.1]\nradius = 0.05\noffset = 0.02\nmass = 1.0\n',
            r"^\[wheels\[0\]\] mass: unknown key",
        ),
        ('[[wheels]]\nkind = "fixed"\nposition = [0.0, 0.1]\nradius = 0.0\n', r"^\[wheels\[0\]\] radius: expected a value > 0, got 0.0"),
        (
            '[[wheels]]\nkind = "swedish"\nposition = [0.0, 0.1]\nradius = 0.05\nroller_angle = 1.6\n',
            r"^\[wheels\[0\]\] roller_angle: expected \|gamma\| < pi/2",
        ),
        (
            '[[wheels]]\nkind = "fixed"\nposition = [0.0, 0.1]\nradius = 0.05\ndriven = 1\n',
            r"^\[wheels\[0\]\] driven: expected true or false",
        ),
        ('[[wheels]]\nkind = "fixed"\nposition = [0.0]\nradius = 0.05\n', r"^\[wheels\[0\]\] position: expected a list of 2 numbers"),
        (
            '[[wheels]]\nkind = "fixed"\nposition = [0.0, 0.2]\nradius = 0.05\n[[wheels]]\nkind = "fixed"\nposition = [0.4, 0.0]\norientation = 1.5707963\nradius = 0.05\n'
            '[[wheels]]\nkind = "fixed"\nposition = [-0.3, -0.3]\norientation = 0.785398\nradius = 0.05\n',
            r"^\[\[wheels\]\] wheels: this layout cannot move",
        ),
    ],
)
def test_wheel_list_errors_name_the_wheel_and_the_key(wheels, message):
    with pytest.raises(ScenarioError, match=message):
        _parse(BODY + wheels)


def test_the_cli_reports_a_bad_wheeled_scenario_in_one_line_and_writes_nothing(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text(DD.format(robot="", rest="[initial]\nvelocity = [0.5, 0.2, 0.0]\n"))
    out = tmp_path / "out"
    assert main(["simulate", str(bad), "--out", str(out)]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "velocity:" in err and "no-slip" in err
    assert not (out / "trajectory.csv").exists()
