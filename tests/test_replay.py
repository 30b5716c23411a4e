"""wmrdyn.replay: the true model drifts by no more than the noise, one 20 % off measurably more; the CLI's table and overlay."""

import dataclasses
import subprocess
import sys

import numpy as np
import pytest

import wmrdyn

import bag_fixtures as bf

pytest.importorskip("rosbags")

NOISE = 1e-3  # the fixtures' velocity noise [m/s, rad/s]


@pytest.fixture(scope="module")
def log(tmp_path_factory):
    path = bf.write(tmp_path_factory.mktemp("bag") / "run", bf.record(bf.simulate(6.0)), kind="mcap")
    return wmrdyn.Log.from_bag(path, frames={"base_footprint": bf.b_in_footprint()}, robot=bf.robot())


def test_the_true_model_drifts_by_the_noise_and_one_20_percent_off_by_more(log):
    true = wmrdyn.replay(log, bf.robot(), horizons=(1.0, None), max_step=5e-3, backend="numpy")
    off = wmrdyn.replay(log, bf.robot(1.2), horizons=(1.0, None), max_step=5e-3, backend="numpy")
    assert [d.horizon for d in true.drift] == [pytest.approx(1.0, rel=1e-4), pytest.approx(log.duration)]
    for d in true.drift:
        # the errors are the log's noise: |(u, v)| of two noisy channels, r of one, and the initial state's
        # noise carried over the horizon (a few sigma times the horizon in position and heading)
        assert d.velocity_rms < 2 * np.sqrt(2) * NOISE and d.yaw_rate_rms < 3 * NOISE
        assert d.position_max < 5 * NOISE * d.horizon**1.5 + 3 * NOISE and d.heading_max < 5 * NOISE * d.horizon + 3 * NOISE
    for a, b in zip(true.drift, off.drift):
        assert b.velocity_rms > 5 * a.velocity_rms and b.position_rms > 5 * a.position_rms and b.heading_rms > 5 * a.heading_rms
    assert "| 1 | 5 |" in true.table()


def test_a_log_without_the_inputs_is_refused(log):
    bare = wmrdyn.Log.from_arrays(log.t, pose=log.pose, velocity=log.velocity)
    with pytest.raises(ValueError, match="wheel_torques: the robot is replayed under the logged wheel torques"):
        wmrdyn.replay(bare, bf.robot(), backend="numpy")


@pytest.mark.slow
def test_the_cli_prints_the_table_and_draws_the_overlay(tmp_path):
    path = bf.write(tmp_path / "run", bf.record(bf.simulate(3.0)), kind="mcap")
    (tmp_path / "dd.toml").write_text('[robot]\ntype = "differential-drive"\nmass = 10.0\ninertia = 0.3\ncentroid = [0.06, 0.02]\n'
                                      "wheel_radius = 0.08\nhalf_track = 0.2\nwheel_mass = 0.6\nwheel_spin_inertia = 0.004\n"
                                      "wheel_yaw_inertia = 0.002\n")  # fmt: skip
    x, y, yaw = bf.b_in_footprint()
    out = subprocess.run([sys.executable, "-m", "wmrdyn", "replay", str(path), "--robot", str(tmp_path / "dd.toml"),
                          "--frames", f"base_footprint={x},{y},{yaw}", "--out", str(tmp_path / "out")],
                         capture_output=True, text=True)  # fmt: skip
    assert out.returncode == 0, out.stderr
    assert "| horizon [s] |" in out.stdout and (tmp_path / "out" / "replay.png").stat().st_size > 1000
    table = np.loadtxt(tmp_path / "out" / "drift.csv", delimiter=",", skiprows=1, ndmin=2)
    assert table.shape == (2, 8) and np.all(table[:, 6] < 3 * NOISE)


# -- by commands, through a velocity controller ------------------------------------------------------------


def _logged(run, noise, seed=0, every=10, **streams):
    """A 100 Hz log of a 1 ms run: its pose, its velocity with white noise, its commands, and ``streams`` (extra's keys)."""
    rng = np.random.default_rng(seed)
    k = slice(None, None, every)
    xi = run.velocity[k] + noise * rng.standard_normal(run.velocity[k].shape)
    more = {name: run.extra[key][k] for name, key in streams.items()}
    return wmrdyn.Log.from_arrays(run.t[k], pose=run.pose[k], velocity=xi, command=run.command[k], **more)


@pytest.fixture(scope="module")
def controlled():
    return bf.simulate_controlled(6.0)


def test_replay_by_commands_drifts_by_the_noise_and_a_20_percent_mass_error_by_more(controlled):
    pid = bf.velocity_pid()
    clean = wmrdyn.replay(_logged(controlled, 0.0), bf.robot(), inputs="command", controller=pid, horizons=(1.0, None),
                          max_step=5e-3, backend="numpy")  # fmt: skip
    # the same closed loop: a stretch per command, the controller's states carried (and rebuilt from the log per window)
    assert clean.inputs == "command" and clean.controller is pid and "through VelocityPID" in clean.summary()
    assert clean.drift[-1].velocity_rms < 1e-7 and clean.drift[-1].position_max < 1e-8
    assert max(d.velocity_rms for d in clean.drift) < 2e-5
    log = _logged(controlled, NOISE)
    true = wmrdyn.replay(log, bf.robot(), controller=pid, horizons=(1.0, None), max_step=5e-3, backend="numpy")
    off = wmrdyn.replay(log, bf.robot(1.2), controller=pid, horizons=(1.0, None), max_step=5e-3, backend="numpy")
    for a, b in zip(true.drift, off.drift):
        assert a.velocity_rms < 2 * np.sqrt(2) * NOISE and a.yaw_rate_rms < 2 * NOISE
        assert a.position_max < 5 * NOISE * a.horizon**1.5 + 3 * NOISE and a.heading_max < 5 * NOISE * a.horizon + 3 * NOISE
        assert b.velocity_rms > 5 * a.velocity_rms and b.yaw_rate_rms > 5 * a.yaw_rate_rms and b.position_rms > 5 * a.position_rms


def _motor_robot(scale=1.0):
    motor = wmrdyn.DCMotor(0.05, 1.0, 24.0, gear_ratio=20.0, efficiency=0.9, viscous_friction=1e-4, coulomb_friction=5e-3)
    return wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0 * scale, 0.3 * scale, (0.06, 0.02)), 0.08, 0.2, wheel_mass=0.6,
                                    wheel_spin_inertia=0.004, wheel_yaw_inertia=0.002, actuators=motor)  # fmt: skip


def test_on_dc_motors_the_controller_outputs_their_voltages_and_replays_by_commands():
    pid = bf.velocity_pid(_motor_robot())
    assert pid.input_name == "wheel_voltages"
    run = bf.simulate_controlled(4.0, dd=_motor_robot(), controller=pid)
    clean = wmrdyn.replay(_logged(run, 0.0), _motor_robot(), controller=pid, horizons=(None,), max_step=5e-3, backend="numpy")
    assert clean.drift[-1].velocity_rms < 1e-7
    log = _logged(run, NOISE)
    true = wmrdyn.replay(log, _motor_robot(), controller=pid, horizons=(1.0,), max_step=5e-3, backend="numpy")
    off = wmrdyn.replay(log, _motor_robot(1.2), controller=pid, horizons=(1.0,), max_step=5e-3, backend="numpy")
    assert true.drift[0].velocity_rms < 2 * np.sqrt(2) * NOISE and off.drift[0].velocity_rms > 5 * true.drift[0].velocity_rms
    with pytest.raises(ValueError, match="controller: it computes wheel_torques, but the robot takes wheel_voltages"):
        wmrdyn.replay(log, _motor_robot(), controller=bf.velocity_pid(), backend="numpy")


def test_a_robot_with_dc_motors_is_replayed_open_loop_under_the_logged_voltages():
    from wmrdyn.identification import multisine

    voltages = multisine(4.0, [4.0, 4.0], offset=[3.0, 3.0], name="wheel_voltages", seed=4)
    traj = wmrdyn.simulate(_motor_robot(), duration=4.0, dt=1e-3, save_every=10, wheel_voltages=voltages, backend="numpy", progress=False)
    log = wmrdyn.Log.from_trajectory(traj)
    assert log.voltages is not None and log.currents is not None
    np.testing.assert_array_equal(log.voltages, traj.extra["motor_voltages"])  # the applied voltages
    true = wmrdyn.replay(log, _motor_robot(), horizons=(1.0, None), max_step=5e-3, backend="numpy")
    off = wmrdyn.replay(log, _motor_robot(1.2), horizons=(1.0, None), max_step=5e-3, backend="numpy")
    assert true.inputs == "wheel_voltages" and true.controller is None
    # noise-free: what is left is the logged voltages' linear interpolation between the 100 Hz samples
    assert true.drift[-1].velocity_rms < 1e-4 and off.drift[-1].velocity_rms > 20 * true.drift[-1].velocity_rms
    with pytest.raises(ValueError, match="voltages: the robot has DC motors, replayed under the logged voltages"):
        wmrdyn.replay(dataclasses.replace(log, voltages=None), _motor_robot(), backend="numpy")


def test_replay_by_commands_refuses_what_it_cannot_do(controlled):
    log = _logged(controlled, NOISE)
    pid = bf.velocity_pid()
    cases = [
        (dict(inputs="command"), ValueError, "controller: inputs='command' replays the logged commands through the velocity controller"),
        (dict(inputs="commands"), ValueError, "inputs: expected one of 'tau', 'wheel_torques', 'wheel_voltages', 'command'"),
        (dict(inputs="wheel_torques", controller=pid), ValueError, "controller: given with inputs='wheel_torques'"),
        (dict(inputs="wheel_voltages"), ValueError, "inputs: 'wheel_voltages' does not drive this robot open loop"),
        (dict(controller=object()), TypeError, "controller: expected a wmrdyn.control.VelocityPID"),
    ]
    for options, error, message in cases:
        with pytest.raises(error, match=message) as info:
            wmrdyn.replay(log, bf.robot(), backend="numpy", **options)
        assert "\n" not in str(info.value)
    with pytest.raises(ValueError, match="command: inputs='command' replays the logged commands .cmd_vel., which the log lacks"):
        wmrdyn.replay(dataclasses.replace(log, command=None), bf.robot(), controller=pid, backend="numpy")


def test_the_cli_replays_by_commands_through_the_files_controller(controlled, tmp_path, capsys):
    from wmrdyn.io.cli import main

    log = _logged(controlled, NOISE)
    path = tmp_path / "run.csv"
    columns = {"t": log.t, "x": log.pose[:, 0], "y": log.pose[:, 1], "psi": log.pose[:, 2], "u": log.velocity[:, 0],
               "v": log.velocity[:, 1], "r": log.velocity[:, 2], "cmd_u": log.command[:, 0], "cmd_v": log.command[:, 1],
               "cmd_r": log.command[:, 2]}  # fmt: skip
    np.savetxt(path, np.column_stack(list(columns.values())), delimiter=",", header=",".join(columns), comments="", fmt="%.17g")
    gains = bf.GAINS
    robot = ('[robot]\ntype = "differential-drive"\nmass = 10.0\ninertia = 0.3\ncentroid = [0.06, 0.02]\nwheel_radius = 0.08\n'
             "half_track = 0.2\nwheel_mass = 0.6\nwheel_spin_inertia = 0.004\nwheel_yaw_inertia = 0.002\n")  # fmt: skip
    controller = ('[controller]\ntype = "velocity-pid"\n'
                  + "".join(f"{k} = {list(gains[k])}\n" for k in ("kp", "ki", "kd"))
                  + f"derivative_bandwidth = {gains['derivative_bandwidth']}\n")  # fmt: skip
    (tmp_path / "dd.toml").write_text(robot + controller)
    assert main(["replay", str(path), "--robot", str(tmp_path / "dd.toml"), "--inputs", "command", "--horizons", "1"]) == 0
    out = capsys.readouterr().out
    assert "under the logged command through VelocityPID" in out and "| 1 | 6 |" in out
    (tmp_path / "bare.toml").write_text(robot)
    assert main(["replay", str(path), "--robot", str(tmp_path / "bare.toml"), "--inputs", "command"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "[controller]" in err


def test_the_cli_checks_its_output_folder_before_replaying(tmp_path, capsys):
    # a folder that cannot take the files fails at once, before the log is read or the model run
    from wmrdyn.io.cli import main

    log = tmp_path / "run.csv"
    log.write_text("not read: the output is checked first\n")
    (tmp_path / "dd.toml").write_text('[robot]\ntype = "differential-drive"\nmass = 10.0\ninertia = 0.3\ncentroid = [0.06, 0.02]\n'
                                      "wheel_radius = 0.08\nhalf_track = 0.2\n")  # fmt: skip
    (tmp_path / "file").write_text("x")
    args = ["replay", str(log), "--robot", str(tmp_path / "dd.toml"), "--out"]
    assert main(args + [str(tmp_path / "file")]) == 2
    assert "--out " in capsys.readouterr().err
    taken = tmp_path / "taken"
    (taken / "drift.csv").mkdir(parents=True)
    assert main(args + [str(taken)]) == 2
    err = capsys.readouterr().err
    assert "drift.csv is a folder" in err and sorted(p.name for p in taken.iterdir()) == ["drift.csv"]
