"""wmrdyn.replay: the true model drifts by no more than the noise, one 20 % off measurably more; the CLI's table and overlay."""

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
