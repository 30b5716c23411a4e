"""wmrdyn.Log: its constructors, ROS bags written from simulations read back, their bad cases, and identification from them."""

import dataclasses
import subprocess
import sys
import warnings

import numpy as np
import pytest

import wmrdyn
from wmrdyn.identification import identify, wheel_geometry

import bag_fixtures as bf

pytest.importorskip("rosbags")

FRAMES = {"base_footprint": bf.b_in_footprint()}


@pytest.fixture(scope="module")
def run():
    return bf.simulate(6.0)


@pytest.fixture(scope="module")
def bag(run, tmp_path_factory):
    return bf.write(tmp_path_factory.mktemp("bag") / "run", bf.record(run), kind="mcap")


def truth_at(run, log):
    k = np.rint((log.t + log.start - 1_700_000_000.0) * 1000).astype(int)
    return run.pose[k], run.velocity[k], run.extra["wheel_torques"][k]


# -- arrays, CSV, DataFrame --------------------------------------------------------------------------


def test_from_arrays_needs_no_placeholders_and_is_immutable():
    body = wmrdyn.RigidBody(5.0, 0.2, (0.05, 0.01))
    from wmrdyn.identification import multisine

    traj = wmrdyn.simulate(body, duration=4.0, dt=1e-3, save_every=10, tau=multisine(4.0, [1.0, 1.0, 0.3]), backend="numpy", progress=False)
    log = wmrdyn.Log.from_arrays(traj.t, velocity=traj.velocity, tau=traj.tau)
    assert log.streams() == ("velocity", "tau") and log.pose is None
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        np.testing.assert_allclose(identify(log).theta, identify(traj).theta, rtol=1e-12)
    with pytest.raises(ValueError):
        log.velocity[0, 0] = 1.0
    with pytest.raises(AttributeError):
        log.t = log.t
    with pytest.raises(ValueError, match=r"velocity: expected shape \(401, 3\)"):
        wmrdyn.Log.from_arrays(traj.t, velocity=traj.velocity[:-1])
    with pytest.raises(TypeError, match="unknown field 'speed'"):
        wmrdyn.Log.from_arrays(traj.t, speed=traj.velocity)


def test_csv_and_dataframe_read_the_same_log(run, tmp_path):
    traj = bf.simulate(2.0)
    log = wmrdyn.Log.from_csv(traj.to_csv(tmp_path / "run.csv"))
    ref = wmrdyn.Log.from_trajectory(traj)
    for name in ("pose", "velocity", "wheel_torques", "wheel_rates"):
        np.testing.assert_allclose(getattr(log, name), getattr(ref, name), rtol=1e-12, err_msg=name)
    pd = pytest.importorskip("pandas")
    frame = pd.read_csv(tmp_path / "run.csv")
    np.testing.assert_array_equal(wmrdyn.Log.from_dataframe(frame).wheel_torques, log.wheel_torques)


def test_a_csv_whose_columns_name_the_wheels_reads_as_the_numbered_one(tmp_path):
    robot = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.05, 0.0)), 0.05, 0.2, wheel_spin_inertia=1e-3)
    traj = wmrdyn.simulate(robot, duration=0.2, dt=1e-3, wheel_torques=(0.2, 0.3), backend="numpy", progress=False)
    assert traj.labels["wheel_rates"] == ("left", "right")  # simulate names the wheels
    numbered = wmrdyn.Log.from_csv(dataclasses.replace(traj, labels={}).to_csv(tmp_path / "numbered.csv"))
    named = traj.labelled(robot)
    header = named.to_csv(tmp_path / "named.csv").read_text().splitlines()[0]
    assert "wheel_torques_left,wheel_torques_right,wheel_rates_left,wheel_rates_right" in header
    log = wmrdyn.Log.from_csv(tmp_path / "named.csv")
    assert log.wheel_names == ("left", "right") and numbered.wheel_names == ("wheel_0", "wheel_1")
    for name in ("pose", "velocity", "wheel_torques", "wheel_rates"):
        np.testing.assert_array_equal(getattr(log, name), getattr(numbered, name), err_msg=name)
    assert wmrdyn.Log.from_trajectory(named).wheel_names == ("left", "right")


# -- bags ------------------------------------------------------------------------------------------------


@pytest.mark.parametrize("kind", ["mcap", "sqlite3", "ros1"])
def test_a_bag_reads_back_the_simulation_in_b(run, tmp_path, kind):
    rec = bf.record(run, drop=0.02, seed=3)
    path = bf.write(tmp_path / ("run.bag" if kind == "ros1" else "run"), rec, kind=kind)
    log = wmrdyn.Log.from_bag(path, frames=FRAMES, robot=bf.robot())
    pose, xi, w = truth_at(run, log)
    assert log.wheel_names == bf.WHEEL_JOINTS  # matched to the robot's left and right by name
    assert np.all(np.diff(log.t) == pytest.approx(0.01))
    # the odometry moved from base_footprint to B: the noise (1e-3) is all that is left
    assert np.std(log.velocity - xi, axis=0) == pytest.approx([1e-3] * 3, rel=0.2)
    assert np.max(np.abs(log.pose - pose)) < 1e-3
    # efforts stamped 4 ms off the odometry, linearly interpolated onto its stamps
    assert np.max(np.abs(log.wheel_torques - w)) < 1e-3
    assert log.command is not None and log.yaw_rate is not None and "linear interpolation" in log.method
    dropped = {g.topic for g in log.gaps}
    assert dropped <= {"/odom", "/joint_states", "/imu"} and len(log.gaps) > 5


def test_the_odometry_in_its_own_frame_is_not_the_robots(bag):
    log = wmrdyn.Log.from_bag(bag, robot=bf.robot())  # no frames=: the child frame taken as B
    with pytest.raises(ValueError, match="breaks the no-slip constraint"):
        identify(log, robot=bf.robot(), mass=11.2)


def test_the_imu_yaw_rate_can_stand_for_the_odometrys(bag):
    log = wmrdyn.Log.from_bag(bag, frames=FRAMES, yaw_rate="imu")
    np.testing.assert_array_equal(log.velocity[:, 2], log.yaw_rate)


def _malformed(tmp_path, run, case):
    rec = bf.record(run, drop=0.0)
    options, read = {}, {"frames": FRAMES}
    if case == "missing topic":
        read["topics"] = {"joints": "/wheels"}
    elif case == "empty topic":
        rec.joints = {}
        options["empty"] = [("/joint_states", "sensor_msgs/msg/JointState")]
        read["topics"] = {"joints": "/joint_states"}
    elif case == "jump back in time":
        rec.odom["recorded"] = rec.odom["t"].copy()  # recorded in order, stamped half a second back
        rec.odom["t"] = rec.odom["t"].copy()
        rec.odom["t"][300] -= 0.5
    elif case == "unknown frame":
        read["frames"] = {"base_link": (0.0, 0.0, 0.0)}
    elif case == "wrong type":
        read["topics"] = {"odometry": "/imu"}
    elif case == "unmatched wheel":
        read["wheels"] = ["front_left", "front_right"]
    path = bf.write(tmp_path / "bad", rec, **options)
    return path, read


CASES = {"missing topic": "topic /wheels: not in the bag", "empty topic": "topic /joint_states: no messages",
         "jump back in time": r"topic /odom: time goes back in time at t = 2\.5 s \(message 300", "unknown frame": "topic /odom: at t = 0 s .*'base_footprint' is not in frames=",
         "wrong type": "topic /imu: its messages are sensor_msgs/msg/Imu", "unmatched wheel": "topic /joint_states: at t = 0 s .*no joint matches the wheel 'front_left'"}  # fmt: skip


@pytest.mark.parametrize("case", list(CASES))
def test_a_malformed_bag_gets_one_line_naming_the_topic(run, tmp_path, case):
    path, read = _malformed(tmp_path, run, case)
    with pytest.raises(ValueError, match=CASES[case]) as info:
        wmrdyn.Log.from_bag(path, **read)
    assert "\n" not in str(info.value)


def test_the_cli_says_it_in_one_line(run, tmp_path):
    path, _ = _malformed(tmp_path, run, "jump back in time")
    (tmp_path / "dd.toml").write_text('[robot]\ntype = "differential-drive"\nmass = 10.0\ninertia = 0.3\ncentroid = [0.06, 0.02]\n'
                                      "wheel_radius = 0.08\nhalf_track = 0.2\n")  # fmt: skip
    out = subprocess.run([sys.executable, "-m", "wmrdyn", "identify", str(path), "--robot", str(tmp_path / "dd.toml")],
                         capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 2 and "Traceback" not in out.stderr
    assert out.stderr.count("\n") == 1 and "topic /odom: time goes back" in out.stderr


def test_import_wmrdyn_imports_no_ros_package():
    code = ("import sys, wmrdyn; wmrdyn.Log; wmrdyn.replay; import wmrdyn.io.cli; "
            "print(sorted(m for m in sys.modules if m.split('.')[0] in ('rosbags', 'rclpy', 'rosbag', 'mcap')))")  # fmt: skip
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"


# -- identification from a bag ---------------------------------------------------------------------------


TRUE = {"x_bc": 0.06 * 10 / 11.2, "y_bc": 0.02 * 10 / 11.2, "wheel_spin_inertia": 0.004, "wheel_radius": 0.08, "track": 0.4}


def test_identify_reads_a_bag_and_estimates_the_wheels_geometry(bag):
    dd = bf.robot()
    log = wmrdyn.Log.from_bag(bag, frames=FRAMES, robot=dd)
    fit = identify(log, robot=dd, mass=float(dd.body.mass))
    TRUE["inertia"] = float(dd.body.inertia)
    for name, value in TRUE.items():
        assert abs(fit.parameters[name] - value) < 4 * fit.stderr[name], name
    assert "R (effective, kinematics)" in fit.summary() and fit.wheel_geometry.samples == log.t.size


def test_the_kinematic_step_finds_a_wrong_nominal_radius(bag):
    worn = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.3, (0.06, 0.02)), 0.084, 0.2)  # nominal 5 % off
    geo = wheel_geometry(wmrdyn.Log.from_bag(bag, frames=FRAMES, robot=worn), worn)
    assert geo.nominal["wheel_radius"] == 0.084
    assert abs(geo.radius - 0.08) < 4 * geo.stderr["wheel_radius"] and abs(geo.radius - 0.084) > 100 * geo.stderr["wheel_radius"]
    assert "nominal 0.084 m" in geo.summary()


@pytest.mark.slow
def test_identify_from_bags_is_calibrated_over_noise_draws(run, tmp_path):
    # 20 bags of the same run, each with its own noise and dropped messages: every parameter's 95 % interval
    # holds the truth in about 95 % of them (at least 16 of 20: the binomial law's 1.6 % quantile), and
    # over all parameters together in at least 88 % (the 0.2 % quantile of 120 draws)
    dd = bf.robot()
    true = {**TRUE, "inertia": float(dd.body.inertia)}
    hits = {name: 0 for name in true}
    for i in range(20):
        path = bf.write(tmp_path / f"run{i}", bf.record(run, seed=100 + i), kind="mcap")
        fit = identify(wmrdyn.Log.from_bag(path, frames=FRAMES, robot=dd), robot=dd, mass=float(dd.body.mass))
        low_high = fit.interval(0.95)
        for name, value in true.items():
            hits[name] += low_high[name][0] <= value <= low_high[name][1]
    assert all(h >= 16 for h in hits.values()), hits
    assert sum(hits.values()) >= 0.88 * 20 * len(hits), hits


# -- the example bag that ships with the package -----------------------------------------------------------


def _example_script():
    import importlib.util
    from pathlib import Path

    path = Path(__file__).resolve().parents[1] / "tools" / "make_example_bag.py"
    spec = importlib.util.spec_from_file_location("make_example_bag", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_example_bag_ships_reads_and_is_what_its_script_writes(tmp_path):
    from wmrdyn.io.log import EXAMPLE_FRAMES, example_bag

    path = example_bag()
    assert sum(f.stat().st_size for f in path.iterdir()) < 300_000
    script = _example_script()
    assert script.FRAMES == EXAMPLE_FRAMES and script.TARGET == path
    dd = bf.robot()
    log = wmrdyn.Log.from_bag(path, frames=EXAMPLE_FRAMES, robot=dd)
    assert log.streams() == ("pose", "velocity", "wheel_angles", "wheel_rates", "wheel_torques", "yaw_rate")
    assert log.wheel_names == bf.WHEEL_JOINTS and log.duration == pytest.approx(8.0, abs=0.05)
    # its content is the seeded simulation's: the odometry's twist within its noise of the run's, B's pose to 1 mm
    run = bf.simulate(script.DURATION, seed=1)
    pose, xi, w = truth_at(run, log)
    assert np.std(log.velocity - xi, axis=0) == pytest.approx([1e-3] * 3, rel=0.2) and np.max(np.abs(log.pose - pose)) < 1e-3
    assert np.max(np.abs(log.wheel_torques - w)) < 1e-3
    # and the script writes it again: the same log (the same bytes for the same rosbags and zstd)
    again = wmrdyn.Log.from_bag(script.write(tmp_path / "example"), frames=EXAMPLE_FRAMES, robot=dd)
    for name in log.streams():
        np.testing.assert_allclose(getattr(again, name), getattr(log, name), rtol=1e-12, atol=1e-12, err_msg=name)
    fit = identify(log, robot=dd, mass=float(dd.body.mass))
    for name, value in {**TRUE, "inertia": float(dd.body.inertia)}.items():
        assert abs(fit.parameters[name] - value) < 4 * fit.stderr[name], name
