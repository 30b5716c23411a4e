"""Trajectory files: exact CSV and NPZ round trips, and no half-written file on failure."""

import numpy as np
import pytest

import wmrdyn
from wmrdyn.engine.trajectory import BASE_COLUMNS


@pytest.fixture(scope="module")
def traj():
    body = wmrdyn.RigidBody(12.0, 0.7, (0.15, -0.08))
    return wmrdyn.simulate(body, duration=1.0, dt=1e-2, velocity=(0.8, -0.3, 2.0), tau=(1.0, 0.0, 0.2))


def assert_same(a, b):
    for name in ("t", "pose", "velocity", "tau", "kinetic_energy"):
        np.testing.assert_array_equal(getattr(a, name), getattr(b, name), err_msg=name)
    assert set(a.extra) == set(b.extra)
    for k in a.extra:
        np.testing.assert_array_equal(a.extra[k], b.extra[k], err_msg=k)


def test_csv_round_trip_is_exact(traj, tmp_path):
    path = traj.to_csv(tmp_path / "t.csv")
    assert path.read_text().splitlines()[0] == ",".join(BASE_COLUMNS) == "t,x,y,psi,u,v,r,Fx,Fy,Mz,kinetic_energy"
    assert_same(traj, wmrdyn.Trajectory.from_csv(path))


def test_extra_columns_round_trip(traj, tmp_path):
    T = len(traj)
    rich = wmrdyn.Trajectory(traj.t, traj.pose, traj.velocity, traj.tau, traj.kinetic_energy,
                             extra={"wheel_rate": np.random.default_rng(0).normal(size=(T, 4)), "beta": np.linspace(0, 1, T) / 3})
    path = rich.to_csv(tmp_path / "rich.csv")
    assert path.read_text().splitlines()[0].endswith("wheel_rate_0,wheel_rate_1,wheel_rate_2,wheel_rate_3,beta")
    assert_same(rich, wmrdyn.Trajectory.from_csv(path))
    assert_same(rich, wmrdyn.Trajectory.from_npz(rich.to_npz(tmp_path / "rich.npz")))


def test_npz_round_trip_is_exact(traj, tmp_path):
    assert_same(traj, wmrdyn.Trajectory.from_npz(traj.to_npz(tmp_path / "t.npz")))


def test_failed_write_leaves_nothing(traj, tmp_path, monkeypatch):
    def boom(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(np, "savetxt", boom)
    with pytest.raises(OSError, match="disk full"):
        traj.to_csv(tmp_path / "t.csv")
    assert list(tmp_path.iterdir()) == []


def test_failed_write_keeps_the_old_file(traj, tmp_path, monkeypatch):
    path = tmp_path / "t.csv"
    path.write_text("old")
    monkeypatch.setattr(np, "savetxt", lambda *a, **k: (_ for _ in ()).throw(OSError("disk full")))
    with pytest.raises(OSError):
        traj.to_csv(path)
    assert path.read_text() == "old" and list(tmp_path.iterdir()) == [path]


def test_from_csv_rejects_a_foreign_file(tmp_path):
    path = tmp_path / "x.csv"
    path.write_text("a,b\n1,2\n")
    with pytest.raises(ValueError, match="header"):
        wmrdyn.Trajectory.from_csv(path)


def test_shapes_are_checked(traj):
    with pytest.raises(ValueError, match="pose"):
        wmrdyn.Trajectory(traj.t, traj.pose[:-1], traj.velocity, traj.tau, traj.kinetic_energy)


def test_work_and_power(traj):
    np.testing.assert_allclose(traj.power, np.sum(traj.velocity * traj.tau, axis=1))
    assert traj.work[0] == 0 and traj.work.shape == traj.t.shape
