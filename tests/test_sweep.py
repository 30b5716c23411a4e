"""Sweeps (wmrdyn.sweep, wmrdyn sweep): the design forms and their errors, the store equal to one
simulate_batch bit for bit, a worker killed mid-sweep, an interrupted sweep resumed, the lock, a changed
file refused, bad input leaving nothing, and the command line."""

import copy
import os
import re
import signal
import socket
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("distributed")
xr = pytest.importorskip("xarray")
pytest.importorskip("zarr")

import wmrdyn  # noqa: E402
from wmrdyn.io.scenario import template, tomllib  # noqa: E402
from wmrdyn.io.sweep import SweepError, parse_sweep, sweep  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
BASE = tomllib.loads(template("rigid-body"))
BASE["simulation"].update(duration=0.2, dt=1e-3)


def file(sweep_table, base=BASE, **simulation):
    data = copy.deepcopy(base)
    data["simulation"].update(simulation)
    data["sweep"] = sweep_table
    return data


def reference(design, **options):
    """The one simulate_batch over the whole design (one group): final pose and velocity."""
    model, kwargs = design.batch(0, backend="numba", progress=False, **options)
    traj = wmrdyn.simulate_batch(model, **kwargs)
    return traj


@pytest.fixture(scope="module")
def client():
    distributed = pytest.importorskip("distributed")
    import logging

    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                       silence_logs=logging.CRITICAL)  # fmt: skip
    c = distributed.Client(cluster)
    yield c
    c.close()
    cluster.close()


# -- the design ---------------------------------------------------------------------------------------


def test_grid_values_and_ranges_in_file_order():
    d = parse_sweep(file({"robot.mass": [8, 10, 12], "initial.velocity[0]": {"linspace": [0.0, 1.0, 5]},
                          "robot.inertia": {"geomspace": [0.1, 1.0, 2]}}))  # fmt: skip
    assert d.n_samples == 30 and len(d.groups) == 1
    assert d.values["robot.mass"][:10].tolist() == [8.0] * 10  # the first key varies slowest
    assert d.values["initial.velocity[0]"][:5].tolist() == [0.0, 0.0, 0.25, 0.25, 0.5]
    assert d.values["robot.inertia"][:2].tolist() == [0.1, 1.0]
    model, kwargs = d.batch(0)
    assert np.shape(kwargs["velocity"]) == (30, 3) and kwargs["velocity"][2].tolist() == [0.25, -0.3, 2.0]
    assert model.mass.shape == (30,)
    assert d.chunk_size % wmrdyn.engine.kernel.BLOCK == 0  # the default chunk: whole blocks of the kernels


def test_random_design_is_the_seeds_and_vectors_draw_entry_by_entry():
    table = {"design": "random", "samples": 500, "seed": 4, "robot.centroid": {"uniform": [[-0.1, 0.0], [0.1, 0.05]]},
             "robot.mass": {"normal": [10.0, 0.5]}, "input.tau": [[1, 0, 0], [0, 1, 0]]}  # fmt: skip
    a, b = parse_sweep(file(table)), parse_sweep(file(table))
    c = a.values["robot.centroid"]
    assert c.shape == (500, 2) and np.array_equal(c, b.values["robot.centroid"]) and a.digest == b.digest
    assert c[:, 0].min() >= -0.1 and c[:, 0].max() <= 0.1 and c[:, 1].min() >= 0 and c[:, 1].max() <= 0.05
    assert abs(a.values["robot.mass"].mean() - 10.0) < 0.1
    assert set(map(tuple, a.values["input.tau"].tolist())) == {(1, 0, 0), (0, 1, 0)}
    assert parse_sweep(file(dict(table, seed=5))).digest != a.digest


def test_keys_that_change_the_time_grid_group_the_samples():
    d = parse_sweep(file({"robot.mass": [8, 12], "simulation.dt": [1e-3, 2e-3], "simulation.method": ["rk4", "euler"]}, duration=0.1))
    assert d.n_samples == 8 and [(G.start, G.stop) for G in d.groups] == [(0, 2), (2, 4), (4, 6), (6, 8)]
    assert d.groups[1].values == {"simulation.dt": 1e-3, "simulation.method": "euler"}
    assert [G.n_steps for G in d.groups] == [100, 100, 50, 50]
    assert d.segments(1, 5) == [(0, 1, 2), (1, 2, 4), (2, 4, 5)]


@pytest.mark.parametrize("table, message", [
    ({"robot.mass": [8, -1]}, '"robot.mass": expected numbers from 1e-12 to 1e+12 (SI units), got -1.0 at value 1'),
    ({"robot.mas": [8]}, '"robot.mas" = 8: [robot] mas: unknown key'),
    ({"robot.centroid": [[0.1, 0.2, 0.3]]}, '[robot] centroid: expected a list of 2 numbers, got [0.1, 0.2, 0.3]'),
    ({"robot.mass": {"uniform": [8, 9]}}, 'needs design = "random"'),
    ({"robot.mass": {"linspace": [8, 9]}}, "{ linspace = [start, stop, num] }: expected three entries, got [8, 9]"),
    ({"robot.mass": {"beta": [1, 2]}}, "unknown form { 'beta' = ... }"),
    ({"design": "random", "samples": 50, "robot.mass": {"normal": [1.0, 5.0]}}, "(drawn from {normal = [1.0, 5.0]})"),
    ({"design": "random", "samples": 5, "simulation.dt": {"uniform": [1e-3, 2e-3]}}, "it takes a list or a range, not a distribution"),
    ({"design": "random", "robot.mass": [8]}, "[sweep] samples: missing key"),
    ({"samples": 3, "robot.mass": [8]}, '[sweep] samples: only design = "random" takes samples'),
    ({"design": "latin", "robot.mass": [8]}, "[sweep] design: expected one of 'grid', 'random', got 'latin'"),
    ({"simulation.dt": [1e-3, 5.0]}, '"simulation.dt" = 5.0: [simulation] dt: expected a step no longer than duration=0.2, got 5.0'),
    ({"simulation.method": ["rk45"]}, "a sweep runs simulate_batch, which takes 'auto', 'euler', 'rk4', 'ros2', got 'rk45'"),
    ({"robot": {"mass": [8]}}, '[sweep] robot: a scenario key goes in quotes'),
    ({"chunks": 3}, "[sweep] 'chunks': unknown setting"),
    ({}, "[sweep]: no key to sweep"),
    ({"initial.velocity": [[0, 0, 0]], "initial.velocity[1]": [0.2]}, 'overlaps "initial.velocity"'),
    ({"robot.mass": [8], "save_every": 0}, "[sweep] save_every: expected an integer from 1"),
    ({"simulation.save_every": [2]}, "cannot be swept"),
])  # fmt: skip
def test_errors_name_the_key_and_the_value(table, message):
    with pytest.raises(SweepError) as info:
        parse_sweep(file(table))
    assert message in str(info.value), str(info.value)


def test_wheeled_errors_in_the_models_words():
    dd = tomllib.loads(template("differential-drive"))
    with pytest.raises(SweepError, match=r'"input.wheel_torques": varies per robot only as a constant input'):
        parse_sweep(file({"input.wheel_torques": [[0.1, 0.1]]}, base=dd))
    with pytest.raises(SweepError, match=r'\[sweep\] "initial.velocity": sample 1\'s initial velocity .* breaks the no-slip'):
        parse_sweep(file({"initial.velocity": [[0.1, 0, 0], [0.2, 0.1, 0]]}, base=dd))


# -- running ------------------------------------------------------------------------------------------


def test_the_workers_import_this_checkout(client):
    files = client.run(lambda: __import__("wmrdyn").__file__)
    assert all(f == wmrdyn.__file__ for f in files.values()), files


def test_sweep_equals_one_simulate_batch_bit_for_bit(client, tmp_path):
    # 2000 robots in chunks of 300 (not whole blocks of 32: the lanes do not change a robot's bits)
    table = {"design": "random", "samples": 2000, "seed": 1, "chunk_size": 300, "robot.mass": {"uniform": [8.0, 12.0]},
             "robot.centroid": {"uniform": [[-0.1, -0.1], [0.1, 0.1]]}, "initial.velocity": {"uniform": [[-1, -1, -2], [1, 1, 2]]}}  # fmt: skip
    d = parse_sweep(file(table))
    run = sweep(d, tmp_path / "r.zarr", client=client)
    assert (run.n_chunks, run.skipped) == (7, 0)
    ds = xr.open_zarr(tmp_path / "r.zarr")
    ref = reference(d, threads=2)
    assert np.array_equal(ds.final_pose.values, ref.pose[:, -1]) and np.array_equal(ds.final_velocity.values, ref.velocity[:, -1])
    assert np.array_equal(ds.final_kinetic_energy.values, ref.kinetic_energy[:, -1])
    step = np.diff(ref.pose[:, :, :2], axis=1)
    assert np.array_equal(ds.path_length.values, np.hypot(step[..., 0], step[..., 1]).sum(axis=1))
    assert ds.final_pose.dims == ("sample", "pose_component") and list(ds.pose_component.values) == ["x", "y", "psi"]
    assert ds["robot.centroid"].dims == ("sample", "centroid_component") and ds["robot.mass"].attrs["units"] == "kg"
    assert np.array_equal(ds["robot.mass"].values, d.values["robot.mass"])
    assert ds.final_pose.attrs["units"] == "m, m, rad" and ds.path_length.attrs["units"] == "m"
    assert ds.done.values.tolist() == [1] * 7 and not (tmp_path / "r.zarr.lock").exists()


def test_a_sweep_on_the_numpy_twin_is_one_simulate_batch_on_it(tmp_path):
    """backend="numpy" runs the chunks on the kernels' NumPy twin (nothing compiles): a small sweep on a
    cluster inside this process, as the gallery's example runs one; a backend of another name is refused
    before anything is written."""
    distributed = pytest.importorskip("distributed")
    d = parse_sweep(file({"robot.mass": [8.0, 10.0, 12.0], "initial.velocity[0]": [0.0, 1.0], "chunk_size": 4}))
    with distributed.Client(processes=False, n_workers=1, threads_per_worker=1, dashboard_address=None) as c:
        run = sweep(d, tmp_path / "twin.zarr", client=c, backend="numpy")
        with pytest.raises(SweepError, match="backend: expected 'numba' or 'numpy', got 'cuda'"):
            sweep(d, tmp_path / "bad.zarr", client=c, backend="cuda")
    assert (run.n_samples, run.n_chunks) == (6, 2) and not (tmp_path / "bad.zarr").exists()
    model, kwargs = d.batch(0, backend="numpy", progress=False)
    ref = wmrdyn.simulate_batch(model, **kwargs)
    ds = xr.open_zarr(tmp_path / "twin.zarr")
    assert np.array_equal(ds.final_pose.values, ref.pose[:, -1]) and np.array_equal(ds.final_velocity.values, ref.velocity[:, -1])


def test_trajectories_on_request_with_save_every(client, tmp_path):
    d = parse_sweep(file({"robot.mass": [8, 10, 12], "save_every": 50, "chunk_size": 2}))
    sweep(d, tmp_path / "t.zarr", client=client)
    ds = xr.open_zarr(tmp_path / "t.zarr")
    ref = reference(d)
    assert ds.pose.dims == ("sample", "time", "pose_component") and ds.time.values.tolist() == ref.t.tolist()
    assert np.array_equal(ds.pose.values, ref.pose) and np.array_equal(ds.velocity.values, ref.velocity)
    assert ds.time.attrs["units"] == "s"


def test_grouped_samples_run_in_batches_of_their_own(client, tmp_path):
    d = parse_sweep(file({"simulation.dt": [1e-3, 2e-3], "robot.mass": [8, 10, 12], "chunk_size": 4}))
    sweep(d, tmp_path / "g.zarr", client=client)
    ds = xr.open_zarr(tmp_path / "g.zarr")
    for g, G in enumerate(d.groups):
        ref = reference_group(d, g)
        assert np.array_equal(ds.final_pose.values[G.start : G.stop], ref)
    assert ds["simulation.dt"].values.tolist() == [1e-3] * 3 + [2e-3] * 3 and ds["simulation.dt"].attrs["units"] == "s"


def reference_group(d, g):
    model, kwargs = d.batch(g, backend="numba", progress=False)
    return wmrdyn.simulate_batch(model, **kwargs).pose[:, -1]


LONG = {"design": "random", "samples": 4000, "seed": 2, "chunk_size": 250, "robot.mass": {"uniform": [8.0, 12.0]},
        "initial.velocity": {"uniform": [[-1, -1, -2], [1, 1, 2]]}}  # fmt: skip


def test_a_worker_killed_mid_sweep_loses_nothing(client, tmp_path):
    d = parse_sweep(file(LONG, duration=20.0))  # 16 chunks of 250 robots x 20000 steps
    pids = list(client.run(os.getpid).values())
    killed = []

    def kill_one(k):
        if not killed:
            os.kill(pids[0], signal.SIGKILL)  # the nanny starts a new worker; its chunk runs again
            killed.append(k)

    done = []
    sweep(d, tmp_path / "k.zarr", client=client, on_chunk=lambda k: (kill_one(k), done.append(k)))
    assert killed and sorted(done) == list(range(16))  # every chunk once
    ds = xr.open_zarr(tmp_path / "k.zarr")
    ref = reference(d, threads=2)
    assert ds.done.values.tolist() == [1] * 16
    assert np.array_equal(ds.final_pose.values, ref.pose[:, -1]) and np.array_equal(ds.final_velocity.values, ref.velocity[:, -1])
    client.wait_for_workers(2, timeout=60)


def test_an_interrupted_sweep_resumes_with_the_same_call(client, tmp_path):
    d = parse_sweep(file(LONG, duration=2.0))
    store = tmp_path / "i.zarr"

    def stop_after_two(k, seen=[]):
        seen.append(k)
        if len(seen) == 2:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        sweep(d, store, client=client, on_chunk=stop_after_two)
    assert not (tmp_path / "i.zarr.lock").exists()
    # a cancelled task already running on a worker finishes (a thread is not stopped) and writes its chunk:
    # the scheduler forgets it at once, so ask the workers, whose count holds it until its thread returns
    end = time.monotonic() + 120
    while any(client.run(lambda dask_worker: dask_worker.state.executing_count).values()):
        assert time.monotonic() < end, "a cancelled task never finished"
        time.sleep(0.05)
    first = np.flatnonzero(xr.open_zarr(store).done.values == 1).tolist()
    assert len(first) >= 2
    again = []
    run = sweep(parse_sweep(file(LONG, duration=2.0)), store, client=client, on_chunk=again.append)
    assert run.skipped == len(first) and not set(again) & set(first) and sorted(again + first) == list(range(16))
    whole = tmp_path / "whole.zarr"
    sweep(d, whole, client=client)
    a, b = xr.open_zarr(store), xr.open_zarr(whole)
    for name in ("final_pose", "final_velocity", "final_kinetic_energy", "path_length", "done"):
        assert np.array_equal(a[name].values, b[name].values), name


def test_the_lock(tmp_path):
    d = parse_sweep(file({"robot.mass": [8, 9]}))
    store = tmp_path / "l.zarr"
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / "l.zarr.lock").write_text(f"{socket.gethostname()} {holder.pid}\n")
        with pytest.raises(
            SweepError, match=rf"another sweep is writing into it .* held by pid {holder.pid} on host {re.escape(socket.gethostname())}"
        ):
            sweep(d, store, workers=1)
        assert not store.exists()
    finally:
        holder.kill()
        holder.wait()
    # the holder is gone: its lock is stale, broken by the next sweep (the done store proves it ran)
    from wmrdyn.io._store import locked

    with locked(store) as lock:
        assert lock.read_text().split() == [socket.gethostname(), str(os.getpid())]
    assert not lock.exists()
    (tmp_path / "l.zarr.lock").write_text(f"{socket.gethostname()} {holder.pid}\n")
    with locked(store):
        pass


def test_a_changed_file_is_refused_and_bad_input_writes_nothing(client, tmp_path):
    store = tmp_path / "c.zarr"
    sweep(parse_sweep(file({"robot.mass": [8, 9]})), store, client=client)
    before = sorted(p.name for p in store.rglob("*"))
    with pytest.raises(SweepError, match=r'holds the results of another sweep \(\[sweep\] "robot.mass" was \[8, 9\], is now \[8, 10\]\)'):
        sweep(file({"robot.mass": [8, 10]}), store, client=client)
    with pytest.raises(SweepError, match=r"\[simulation\] dt was 0.001, is now 0.002"):
        sweep(file({"robot.mass": [8, 9]}, dt=2e-3), store, client=client)
    assert sorted(p.name for p in store.rglob("*")) == before
    with pytest.raises(SweepError):
        sweep(file({"robot.mass": [8, -9]}), tmp_path / "bad.zarr", client=client)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["c.zarr"]
    (tmp_path / "plain").mkdir()
    with pytest.raises(SweepError, match="exists and is not a wmrdyn sweep store"):
        sweep(file({"robot.mass": [8, 9]}), tmp_path / "plain", client=client)


def test_import_wmrdyn_loads_no_dask():
    code = "import sys, wmrdyn; print(sorted(m for m in sys.modules if m.split('.')[0] in ('dask', 'distributed', 'xarray', 'zarr')))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=_env(), timeout=60)
    assert out.stdout.strip() == "[]", out.stderr


# -- the command line ---------------------------------------------------------------------------------


def _env():
    return dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))


def _toml(path, extra):
    text = template("rigid-body").replace("duration = 10.0", "duration = 0.2")
    path.write_text(text + "\n[sweep]\n" + extra, encoding="utf-8")
    return path


def test_cli_help():
    from wmrdyn.io.cli import main

    with pytest.raises(SystemExit) as info:
        main(["sweep", "--help"])
    assert info.value.code == 0


def test_cli_end_to_end(tmp_path, capsys):
    sweep_file = _toml(tmp_path / "s.toml", '"robot.mass" = [8, 10, 12]\n"initial.velocity[0]" = { linspace = [0.0, 1.0, 4] }\n')
    run = subprocess.run([sys.executable, "-m", "wmrdyn", "sweep", str(sweep_file), "--out", str(tmp_path / "r.zarr"), "--workers", "1"],
                         capture_output=True, text=True, env=_env(), timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "12 samples in 1 chunks" in run.stdout and "Completed" in run.stdout
    ds = xr.open_zarr(tmp_path / "r.zarr")
    assert ds.final_pose.shape == (12, 3) and np.all(np.isfinite(ds.final_pose.values))
    from wmrdyn.io.cli import main

    assert main(["sweep", str(sweep_file), "--out", str(tmp_path / "r.zarr"), "-q"]) == 0  # all done: nothing runs
    assert capsys.readouterr().out == ""
    bad = _toml(tmp_path / "bad.toml", '"robot.mass" = { uniform = [8, 10] }\n')
    assert main(["sweep", str(bad), "--out", str(tmp_path / "b.zarr")]) == 2
    err = capsys.readouterr().err
    assert (
        err.startswith(f'wmrdyn sweep: error: {bad}: [sweep] "robot.mass": {{ uniform = ... }} is a distribution') and err.count("\n") == 1
    )
    assert not (tmp_path / "b.zarr").exists()


def test_the_docs_heat_map_example_runs(tmp_path, monkeypatch):
    text = (ROOT / "docs" / "sweeps.md").read_text(encoding="utf-8")
    (example,) = [b for b in re.findall(r"```python\n(.*?)```", text, flags=re.S) if "savefig" in b]
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("PYTHONPATH", _env()["PYTHONPATH"])
    exec(compile(example.replace("workers=2", "workers=1"), "docs/sweeps.md", "exec"), {"__name__": "__main__"})
    assert (tmp_path / "sweep_heatmap.png").stat().st_size > 1000
    assert xr.open_zarr(tmp_path / "heatmap.zarr").final_pose.shape == (143, 3)


_HOLD = """
# loaded at start-up by every process of the held sweep (its client and its workers): the chunks after
# the first wait for the file RELEASE, so that a signal sent once chunk 0 is done always finds the sweep
# mid-way, however fast or loaded the machine. The client makes RELEASE when it closes its cluster (after
# the interrupt has cancelled the chunks not started), so that the held chunk ends and the workers close
# as they would after any real chunk: at most that one chunk more is done.
import os, pathlib, time
import wmrdyn.io.sweep as _sweep

_run_chunk, _close = _sweep.run_chunk, _sweep._close


def run_chunk(design, k, store=None, **kw):
    while k > 0 and not os.path.exists(os.environ["WMRDYN_TEST_RELEASE"]):
        time.sleep(0.02)
    return _run_chunk(design, k, store, **kw)


def close(client, cluster):
    pathlib.Path(os.environ["WMRDYN_TEST_RELEASE"]).touch()
    return _close(client, cluster)


run_chunk.__module__, run_chunk.__qualname__ = _sweep.__name__, "run_chunk"
_sweep.run_chunk, _sweep._close = run_chunk, close
"""


def test_cli_sigint_mid_sweep_then_the_same_command_finishes_it(tmp_path):
    # a real Ctrl-C on the command: exit 130, one line, the lock released; the same command again
    # runs only the chunks not done, and the store equals one made without interruption. The sweep is
    # held after its first chunk until the interrupt closes the cluster (no timing luck: see _HOLD)
    import zarr

    extra = ('design = "random"\nsamples = 256\nseed = 3\nchunk_size = 64\n'
             '"robot.mass" = { uniform = [8.0, 12.0] }\n')  # fmt: skip
    sweep_file = _toml(tmp_path / "s.toml", extra)  # 4 chunks of 64 robots
    store = tmp_path / "r.zarr"
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(_HOLD)
    release = tmp_path / "release"
    held = dict(_env(), WMRDYN_TEST_RELEASE=str(release))
    held["PYTHONPATH"] = os.pathsep.join([str(hook), held["PYTHONPATH"]])
    cmd = [sys.executable, "-m", "wmrdyn", "sweep", str(sweep_file), "--out", str(store), "--workers", "1", "-q"]
    # the command takes SIGINT as a terminal's user sends it, even where the tests run in the background
    # (a background job of a shell starts with SIGINT ignored, and the command keeps what it was given)
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=held,
                            preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL))  # fmt: skip

    def done():
        try:
            return int(np.sum(zarr.open_group(str(store), mode="r")["done"][:]))
        except Exception:  # not made yet
            return 0

    end = time.monotonic() + 300
    while done() == 0 and proc.poll() is None and time.monotonic() < end:
        time.sleep(0.05)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(signal.SIGINT)
    _, err = proc.communicate(timeout=300)
    assert release.exists()  # the client closed its cluster, and ended the hold then
    assert proc.returncode == 130 and err.strip().splitlines()[-1] == "wmrdyn sweep: interrupted (SIGINT)", err
    assert not (tmp_path / "r.zarr.lock").exists()
    assert done() in (1, 2)  # chunk 0, and the held chunk 1 where it finished while the workers closed
    again = subprocess.run(cmd, capture_output=True, text=True, env=_env(), timeout=300)
    assert again.returncode == 0, again.stderr
    assert done() == 4
    whole = tmp_path / "whole.zarr"
    sweep(sweep_file, whole, workers=1)
    a, b = xr.open_zarr(store), xr.open_zarr(whole)
    for name in ("final_pose", "final_velocity", "final_kinetic_energy", "path_length", "done"):
        assert np.array_equal(a[name].values, b[name].values), name


def test_a_controllers_tracking_error_is_recorded(client, tmp_path):
    # robustness of a tracking law to the payload: the nominal controller on plants of other masses
    base = {"robot": {"type": "differential-drive", "mass": 10.0, "inertia": 0.5, "centroid": [0.1, 0.0], "wheel_radius": 0.07,
                      "half_track": 0.21, "wheel_mass": 0.5, "wheel_spin_inertia": 0.01},
            "initial": {"pose": [0.5, 0.0, 0.0]}, "simulation": {"duration": 2.0, "dt": 2e-3},
            "controller": {"type": "tracking", "reference": {"type": "figure-eight", "size": 2.0, "period": 20.0}}}  # fmt: skip
    # one chunk: one worker compiles the closed-loop kernel
    d = parse_sweep(file({"robot.mass": [8.0, 10.0, 12.0, 14.0], "chunk_size": 4, "path_samples": 50}, base=base))
    assert d.tracks
    sweep(d, tmp_path / "t.zarr", client=client)
    ds = xr.open_zarr(tmp_path / "t.zarr")
    model, kwargs = d.batch(0, backend="numpy", progress=False)  # the twin: no closed-loop kernel to compile here
    controller = kwargs["wheel_torques"]
    traj = wmrdyn.simulate_batch(model, **kwargs)
    error = controller.tracking_error(traj.t, traj.pose)
    np.testing.assert_allclose(ds.final_tracking_error.values, error[:, -1], rtol=0, atol=1e-12)
    np.testing.assert_allclose(ds.rms_tracking_error.values, np.sqrt(np.mean(error**2, axis=1)), rtol=0, atol=1e-12)
    assert ds.final_tracking_error.attrs["units"] == "m" and "reference point" in ds.attrs["tracking_error"]
    assert np.all(ds.final_tracking_error.values < 0.5)
    plain = parse_sweep(file({"robot.mass": [8.0, 9.0]}))
    assert not plain.tracks
