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
    rich = wmrdyn.Trajectory(
        traj.t,
        traj.pose,
        traj.velocity,
        traj.tau,
        traj.kinetic_energy,
        extra={"wheel_rate": np.random.default_rng(0).normal(size=(T, 4)), "beta": np.linspace(0, 1, T) / 3},
    )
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


# -- names of the entries, pandas, xarray, notebooks ------------------------------------------------------


def _skid_steer():
    body = wmrdyn.RigidBody(10.0, 0.5, (0.05, 0.0))
    return wmrdyn.SkidSteer(body, 0.08, 0.2, 0.2, wheel_spin_inertia=1e-3, ground=wmrdyn.Coulomb(0.6))


@pytest.fixture(scope="module")
def named():
    """A skid-steer's run named by its wheels: entries with underscores (front_left) and without (left)."""
    robot = _skid_steer()
    run = wmrdyn.simulate(robot, duration=0.03, dt=1e-3, wheel_torques=(1.0, 2.0), backend="numpy", progress=False)
    return robot, run.labelled(robot)


def assert_same_names(a, b):
    assert_same(a, b)
    assert a.labels == b.labels and a.units == b.units


def test_a_run_is_named_by_its_robot(named):
    robot, traj = named
    assert traj.labels["wheel_torques"] == ("left", "right")  # each torque drives one side's pair
    assert traj.labels["wheel_rates"] == ("front_left", "front_right", "rear_left", "rear_right")
    assert traj.units["wheel_rates"] == "rad/s" and traj.units["slip_ratios"] == "1" and traj.units["input_power"] == "W"
    assert "input_power" not in traj.labels  # one value per sample: nothing to name
    body = wmrdyn.RigidBody(2.0, 0.1, (0.1, 0.0))
    plain = wmrdyn.simulate(body, duration=0.1, dt=0.01, velocity=(1.0, 0.0, 0.5), backend="numpy", progress=False)
    assert plain.labelled(body).labels == {} and plain.labelled(body).units == {}


def test_named_csv_columns_and_their_round_trip(named, tmp_path):
    _, traj = named
    path = traj.to_csv(tmp_path / "named.csv")
    header = path.read_text().splitlines()[0].split(",")
    assert header[11:13] == ["wheel_torques_left", "wheel_torques_right"]
    # an entry's underscores become hyphens: the last underscore separates the signal from its entry
    assert header[13:17] == ["wheel_rates_front-left", "wheel_rates_front-right", "wheel_rates_rear-left", "wheel_rates_rear-right"]
    assert header[-1] == "input_power"
    back = wmrdyn.Trajectory.from_csv(path)
    assert_same(traj, back)
    assert back.labels == traj.labels and back.units == {}  # a CSV holds no units


def test_old_numbered_files_read_as_before(tmp_path):
    T = 5
    cols = "t,x,y,psi,u,v,r,Fx,Fy,Mz,kinetic_energy,wheel_torques_0,wheel_torques_1,wheel_rates_0,wheel_rates_1,steering_0,input_power"
    path = tmp_path / "old.csv"
    np.savetxt(path, np.arange(T * 17, dtype=float).reshape(T, 17), delimiter=",", header=cols, comments="", fmt="%.17g")
    back = wmrdyn.Trajectory.from_csv(path)
    assert {k: v.shape for k, v in back.extra.items()} == {
        "wheel_torques": (T, 2),
        "wheel_rates": (T, 2),
        "steering": (T, 1),
        "input_power": (T,),
    }
    assert back.labels == {}
    np.testing.assert_array_equal(back.extra["wheel_rates"][:, 1], np.arange(T) * 17 + 14)


def test_a_signal_of_one_entry_keeps_its_number(tmp_path):
    t = np.linspace(0.0, 1.0, 4)
    z = np.zeros((4, 3))
    traj = wmrdyn.Trajectory(t, z, z, z, t, extra={"castor_angles": t[:, None], "wheel_rates": np.ones((4, 2))},
                             labels={"castor_angles": ("castor",), "wheel_rates": ("left", "right")})  # fmt: skip
    names, _ = traj.columns()
    assert names[11:] == [
        "castor_angles_0",
        "wheel_rates_left",
        "wheel_rates_right",
    ]  # castor_angles_castor would read as one value per sample
    back = wmrdyn.Trajectory.from_csv(traj.to_csv(tmp_path / "c.csv"))
    assert back.extra["castor_angles"].shape == (4, 1) and back.labels == {"wheel_rates": ("left", "right")}


@pytest.mark.parametrize(
    "labels, message",
    [
        ({"nope": ("a", "b")}, "labels\\['nope'\\]: no extra of that name"),
        ({"w": ("a",)}, "1 names for the 2 entries"),
        ({"w": ("a", "a")}, "repeat one"),
        ({"w": ("a", "front left")}, "'front left' is not a name"),
        ({"w": ("a", "0")}, "'0' is not a name"),
        ({"s": ("a",)}, "one value per sample"),
    ],
)
def test_labels_are_checked(labels, message):
    t = np.linspace(0.0, 1.0, 3)
    z = np.zeros((3, 3))
    with pytest.raises(ValueError, match=message):
        wmrdyn.Trajectory(t, z, z, z, t, extra={"w": np.ones((3, 2)), "s": t}, labels=labels)


def test_npz_keeps_the_names_and_units(named, tmp_path):
    _, traj = named
    assert_same_names(traj, wmrdyn.Trajectory.from_npz(traj.to_npz(tmp_path / "n.npz")))


def test_xarray_round_trip_is_exact_with_units_and_names(named):
    xr = pytest.importorskip("xarray")
    _, traj = named
    ds = traj.to_xarray()
    assert isinstance(ds, xr.Dataset) and ds.sizes["time"] == len(traj)
    assert ds["pose"].dims == ("time", "pose_component") and list(ds["pose_component"].values) == ["x", "y", "psi"]
    assert ds["pose"].attrs["units"] == "m, m, rad" and ds["pose"].attrs["frame"] == "I"
    assert ds["velocity"].attrs["frame"] == "B" and ds["tau"].attrs["units"] == "N, N, N m"
    assert ds["time"].attrs["units"] == "s" and ds["kinetic_energy"].attrs["units"] == "J"
    assert ds["wheel_rates"].dims == ("time", "wheel_rates_component") and ds["wheel_rates"].attrs["units"] == "rad/s"
    assert list(ds["wheel_torques_component"].values) == ["left", "right"]
    np.testing.assert_array_equal(ds["wheel_rates"].sel(wheel_rates_component="rear_left").values, traj.extra["wheel_rates"][:, 2])
    back = wmrdyn.Trajectory.from_xarray(ds)
    assert_same_names(traj, back)
    for name in ("t", "pose", "velocity", "tau", "kinetic_energy"):  # bit for bit, dtype included
        assert (
            getattr(back, name).dtype == getattr(traj, name).dtype
            and getattr(back, name).tobytes() == np.ascontiguousarray(getattr(traj, name)).tobytes()
        )
    for name, arr in traj.extra.items():
        assert back.extra[name].tobytes() == np.ascontiguousarray(arr).tobytes(), name
    # dimensions in another order read the same; a batch is not one robot
    assert_same_names(traj, wmrdyn.Trajectory.from_xarray(ds.transpose("pose_component", "time", ...)))
    with pytest.raises(ValueError, match="no variable pose"):
        wmrdyn.Trajectory.from_xarray(ds.drop_vars("pose"))


def test_an_unnamed_extra_round_trips_through_xarray_numbered(traj):
    pytest.importorskip("xarray")
    T = len(traj)
    rich = wmrdyn.Trajectory(traj.t, traj.pose, traj.velocity, traj.tau, traj.kinetic_energy,
                             extra={"wheel_rate": np.random.default_rng(0).normal(size=(T, 4)), "beta": np.linspace(0, 1, T) / 3},
                             units={"beta": "rad"})  # fmt: skip
    ds = rich.to_xarray()
    assert list(ds["wheel_rate_component"].values) == [0, 1, 2, 3] and ds["beta"].attrs["units"] == "rad"
    assert_same_names(rich, wmrdyn.Trajectory.from_xarray(ds))


def test_a_batch_round_trips_through_xarray():
    pytest.importorskip("xarray")
    robot = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.05, 0.0)), 0.05, 0.2)
    batch = wmrdyn.simulate_batch(robot, duration=0.05, dt=1e-3, wheel_torques=[[1.0, 2.0], [2.0, 1.0], [0.0, 0.0]],
                                  backend="numpy", progress=False).labelled(robot)  # fmt: skip
    ds = batch.to_xarray()
    assert ds["pose"].dims == ("robot", "time", "pose_component") and list(ds["robot"].values) == [0, 1, 2]
    assert ds["wheel_torques"].dims == ("robot", "time", "wheel_torques_component")
    back = wmrdyn.BatchTrajectory.from_xarray(ds)
    for name in ("t", "pose", "velocity", "tau", "kinetic_energy"):
        np.testing.assert_array_equal(getattr(back, name), getattr(batch, name), err_msg=name)
    for name in batch.extra:
        np.testing.assert_array_equal(back.extra[name], batch.extra[name], err_msg=name)
    assert back.labels == batch.labels == {"wheel_torques": ("left", "right"), "wheel_rates": ("left", "right")}
    assert back.units == batch.units
    assert batch.robot(1).labels == batch.labels  # a robot of the batch keeps the names
    assert_same_names(batch.robot(2), wmrdyn.Trajectory.from_xarray(ds.isel(robot=2)))
    with pytest.raises(ValueError, match="robot dimension"):
        wmrdyn.Trajectory.from_xarray(ds)
    with pytest.raises(ValueError, match="no robot dimension"):
        wmrdyn.BatchTrajectory.from_xarray(ds.isel(robot=0))


def test_to_dataframe_has_the_csv_columns_indexed_by_time(named):
    pd = pytest.importorskip("pandas")
    _, traj = named
    frame = traj.to_dataframe()
    names, table = traj.columns()
    assert isinstance(frame, pd.DataFrame) and frame.index.name == "t" and list(frame.columns) == names[1:]
    np.testing.assert_array_equal(frame.to_numpy(), table[:, 1:])
    np.testing.assert_array_equal(frame.index.to_numpy(), traj.t)
    assert frame.attrs["units"]["psi"] == "rad" and frame.attrs["units"]["wheel_rates_front-left"] == "rad/s"


def test_pandas_and_xarray_are_asked_for_by_name_when_absent(traj, monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas raises ImportError
    monkeypatch.setitem(sys.modules, "xarray", None)
    with pytest.raises(ImportError, match=r"Trajectory.to_dataframe needs pandas: pip install 'wmrdyn\[analysis\]'"):
        traj.to_dataframe()
    with pytest.raises(ImportError, match=r"Trajectory.to_xarray needs xarray"):
        traj.to_xarray()


def test_import_wmrdyn_loads_neither_pandas_nor_xarray_nor_matplotlib():
    import subprocess
    import sys

    code = "import sys, wmrdyn; print(sorted({m.split('.')[0] for m in sys.modules} & {'pandas', 'xarray', 'matplotlib'}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert out.stdout.strip() == "[]", out.stderr


def test_a_notebook_shows_a_table(named):
    _, traj = named
    page = traj._repr_html_()
    assert page.startswith("<div>") and "<table>" in page
    assert "samples</th><td style='text-align:left' colspan='3'>31<" in page and "0 .. 0.03 s" in page
    assert "extra[&#x27;wheel_rates&#x27;]" in page and "(31, 4)" in page and "rad/s" in page and "front_left, front_right" in page
    robot = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.05, 0.0)), 0.05, 0.2)
    batch = wmrdyn.simulate_batch(robot, duration=0.01, dt=1e-3, wheel_torques=[[1.0, 2.0], [2.0, 1.0]], backend="numpy", progress=False)
    page = batch._repr_html_()
    assert "robots</th><td style='text-align:left' colspan='3'>2<" in page and "(2, 11, 3)" in page and "(2, 11, 2)" in page
    assert "left, right" in page  # simulate_batch gives the model's names of the wheels


def test_the_guides_example_runs():
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "batch.md").read_text(encoding="utf-8")
    (code,) = [block for block in re.findall(r"```python\n(.*?)```", text, flags=re.S) if "to_xarray" in block]
    fast = code.replace("wheel_torques=(1.0, 2.0))", 'wheel_torques=(1.0, 2.0), backend="numpy", progress=False)')
    assert fast != code
    namespace = {}
    exec(compile(fast, "docs/batch.md", "exec"), namespace)
    assert namespace["frame"].columns[10] == "wheel_torques_left" and namespace["ds"]["wheel_rates"].attrs["units"] == "rad/s"
