"""simulate_batch and BatchTrajectory: per-robot results equal single simulations, saving, inputs,
threads, progress, errors; and simulate's use of the same kernels."""

import os
import subprocess
import sys

import numpy as np
import pytest

import wmrdyn
from wmrdyn.engine import kernel as K
from wmrdyn.engine import simulate as batch_module  # the engine: simulate, simulate_batch, their chunking
from wmrdyn.engine.protocol import HAVE_NUMBA
from wmrdyn.model.closed_form import torque_free_motion

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="Numba is not installed or is disabled")
BACKENDS = ["numpy"] + (["numba"] if HAVE_NUMBA else [])


def _watch_kernels(monkeypatch, record, watch_threads=False):
    """Make every kernel call of the engine, compiled or NumPy, call ``record(n_steps)`` first (with
    ``watch_threads``, a compiled call ``record(n_steps, threads=...)``: the threads the run gives it)."""
    compiled, numpy_twin = K.compiled, K.advance_numpy

    def watched_compiled(*a, **kw):
        kernel = compiled(*a, **kw)
        return lambda *args, threads=None: (
            (record(args[6], threads=threads) if watch_threads else record(args[6])) or kernel(*args, threads=threads)
        )

    monkeypatch.setattr(K, "compiled", watched_compiled)
    monkeypatch.setattr(K, "advance_numpy", lambda dyn, *args, **kw: record(args[6]) or numpy_twin(dyn, *args, **kw))


BODY = wmrdyn.RigidBody(12.0, 0.7, (0.15, -0.08))
XI0 = np.array([0.8, -0.3, 2.0])


def _fleet(N, seed=0):
    rng = np.random.default_rng(seed)
    model = wmrdyn.RigidBody(rng.uniform(5, 20, N), rng.uniform(0.2, 2, N), rng.uniform(-0.2, 0.2, (N, 2)))
    pose = np.column_stack([rng.normal(size=(N, 2)), rng.uniform(-3, 3, N)])
    velocity = np.column_stack([rng.normal(size=(N, 2)), rng.uniform(-3, 3, N)])
    tau = rng.normal(size=(N, 3))
    return rng, model, pose, velocity, tau


def _one(model, i):
    return wmrdyn.RigidBody(model.mass[i], model.inertia[i], model.centroid[i])


# -- per robot, the batch is the single simulation ------------------------------------------------


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("coordinates", ["centroidal", "body"])
def test_batch_equals_one_by_one(backend, coordinates):
    N = 5
    _, model, pose, velocity, tau = _fleet(N)
    run = wmrdyn.simulate_batch(model, duration=0.3, dt=1e-2, pose=pose, velocity=velocity, tau=tau,
                                coordinates=coordinates, backend=backend)  # fmt: skip
    assert run.t.shape == (31,) and run.pose.shape == (N, 31, 3) and run.kinetic_energy.shape == (N, 31)
    for i in range(N):
        one = wmrdyn.simulate(_one(model, i), duration=0.3, dt=1e-2, pose=pose[i], velocity=velocity[i], tau=tau[i],
                              coordinates=coordinates, backend=backend)  # fmt: skip
        np.testing.assert_allclose(run.pose[i], one.pose, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(run.velocity[i], one.velocity, rtol=1e-12, atol=1e-12)
        np.testing.assert_allclose(run.kinetic_energy[i], one.kinetic_energy, rtol=1e-12)
        np.testing.assert_allclose(run.kinetic_energy[i], _one(model, i).kinetic_energy(run.velocity[i]), rtol=1e-12)
        np.testing.assert_array_equal(run.tau[i], one.tau)
        np.testing.assert_array_equal(run.t, one.t)


@needs_numba
@pytest.mark.parametrize("save_every", [1, 4, 0])
def test_fast_path_equals_numpy_path(save_every):
    N = 45
    rng, model, pose, velocity, _ = _fleet(N, seed=1)
    table = rng.normal(size=(52, N, 3))  # 0.51 s at dt = 1e-2: 51 steps, 52 step times
    kw = dict(duration=0.51, dt=1e-2, pose=pose, velocity=velocity, tau=table, save_every=save_every)
    fast = wmrdyn.simulate_batch(model, backend="numba", **kw)
    ref = wmrdyn.simulate_batch(model, backend="numpy", **kw)
    np.testing.assert_allclose(fast.pose, ref.pose, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(fast.velocity, ref.velocity, rtol=1e-12, atol=1e-12)
    np.testing.assert_array_equal(fast.t, ref.t)


def test_saving_every_s_steps_keeps_those_samples_and_the_last():
    _, model, pose, velocity, tau = _fleet(3, seed=2)
    kw = dict(duration=0.25, dt=1e-2, pose=pose, velocity=velocity, tau=tau)
    full = wmrdyn.simulate_batch(model, **kw)
    every4 = wmrdyn.simulate_batch(model, save_every=4, **kw)
    final = wmrdyn.simulate_batch(model, save_every=0, **kw)
    index = [0, 4, 8, 12, 16, 20, 24, 25]
    np.testing.assert_array_equal(every4.t, full.t[index])
    np.testing.assert_allclose(every4.pose, full.pose[:, index], rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(every4.velocity, full.velocity[:, index], rtol=1e-13, atol=1e-13)
    sparse = wmrdyn.simulate_batch(model, save_every=100, **kw)
    np.testing.assert_array_equal(sparse.t, [0.0, 0.25])
    np.testing.assert_allclose(sparse.pose, full.pose[:, [0, -1]], rtol=1e-13, atol=1e-13)
    assert final.t.tolist() == [0.25]
    np.testing.assert_allclose(final.pose[:, 0], full.final_pose, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(final.final_velocity, full.final_velocity, rtol=1e-13, atol=1e-13)


@pytest.mark.parametrize("backend", BACKENDS)
def test_results_do_not_depend_on_how_the_run_is_cut(monkeypatch, backend):
    _, model, pose, velocity, tau = _fleet(7, seed=4)
    kw = dict(duration=0.4, dt=1e-2, pose=pose, velocity=velocity, tau=tau, save_every=3, backend=backend)
    whole = wmrdyn.simulate_batch(model, **kw)
    monkeypatch.setattr(batch_module, "_CHUNK_ROBOT_STEPS", 7 * 5)  # chunks of 5 -> 6 steps (multiples of 3)
    cut = wmrdyn.simulate_batch(model, **kw)
    np.testing.assert_array_equal(whole.pose, cut.pose)
    np.testing.assert_array_equal(whole.velocity, cut.velocity)


def test_last_step_may_be_shorter():
    run = wmrdyn.simulate_batch(BODY, duration=0.105, dt=1e-2, velocity=XI0, save_every=5)
    np.testing.assert_allclose(run.t, [0.0, 0.05, 0.1, 0.105], rtol=0, atol=1e-15)
    exact, _ = torque_free_motion(BODY, run.t, (0, 0, 0), XI0)
    np.testing.assert_allclose(run.pose[0], exact, rtol=0, atol=1e-14)
    assert np.array_equal(run.t, wmrdyn.simulate(BODY, duration=0.105, dt=1e-2, velocity=XI0).t[[0, 5, 10, 11]])


# -- inputs ---------------------------------------------------------------------------------------


def test_table_of_equal_rows_is_the_constant():
    _, model, pose, velocity, tau = _fleet(4, seed=5)
    const = wmrdyn.simulate_batch(model, duration=0.2, dt=1e-2, pose=pose, velocity=velocity, tau=tau)
    table = wmrdyn.simulate_batch(model, duration=0.2, dt=1e-2, pose=pose, velocity=velocity,
                                  tau=np.broadcast_to(tau, (21, 4, 3)))  # fmt: skip
    np.testing.assert_array_equal(const.pose, table.pose)
    np.testing.assert_array_equal(table.tau, const.tau)


@pytest.mark.parametrize("coordinates", ["centroidal", "body"])
def test_table_is_piecewise_linear_like_input_table(coordinates):
    # a per-step table and the InputTable through the same nodes give the same motion, and both
    # equal simulate with a callable that interpolates linearly (the Python RK4 path)
    rng = np.random.default_rng(6)
    t = wmrdyn.simulate(BODY, duration=0.3, dt=1e-2).t
    values = rng.normal(size=(t.size, 3))
    table = wmrdyn.InputTable(t, values)
    a = wmrdyn.simulate_batch(BODY, duration=0.3, dt=1e-2, velocity=XI0, tau=values[:, None, :], coordinates=coordinates)
    b = wmrdyn.simulate_batch(BODY, duration=0.3, dt=1e-2, velocity=XI0, tau=table, coordinates=coordinates)
    c = wmrdyn.simulate(BODY, duration=0.3, dt=1e-2, velocity=XI0, tau=lambda tt, p, v: table(tt), coordinates=coordinates)
    np.testing.assert_allclose(a.pose, b.pose, rtol=1e-13, atol=1e-13)
    np.testing.assert_allclose(a.pose[0], c.pose, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a.velocity[0], c.velocity, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(a.tau[0], values, rtol=0, atol=1e-15)


def test_scalar_parameters_and_shared_state_broadcast():
    rng = np.random.default_rng(7)
    tau = rng.normal(size=(6, 3))
    run = wmrdyn.simulate_batch(BODY, duration=0.1, dt=1e-2, velocity=XI0, tau=tau)
    assert run.n_robots == 6
    for i in range(6):
        one = wmrdyn.simulate(BODY, duration=0.1, dt=1e-2, velocity=XI0, tau=tau[i])
        np.testing.assert_allclose(run.pose[i], one.pose, rtol=1e-13, atol=1e-13)


# -- simulate uses the kernels --------------------------------------------------------------------


@pytest.mark.parametrize("coordinates", ["centroidal", "body"])
@pytest.mark.parametrize("method", ["rk4", "euler"])
def test_simulate_constant_input_equals_the_callable_path(coordinates, method):
    tau = np.array([1.0, 0.5, 0.2])
    fast = wmrdyn.simulate(BODY, duration=1.0, dt=1e-3, velocity=XI0, tau=tau, method=method, coordinates=coordinates)
    slow = wmrdyn.simulate(BODY, duration=1.0, dt=1e-3, velocity=XI0, tau=lambda t, p, v: tau, method=method,
                           coordinates=coordinates)  # fmt: skip
    assert isinstance(fast, wmrdyn.Trajectory) and fast.pose.shape == slow.pose.shape
    np.testing.assert_allclose(fast.pose, slow.pose, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.velocity, slow.velocity, rtol=0, atol=1e-12)
    np.testing.assert_array_equal(fast.t, slow.t)
    np.testing.assert_allclose(fast.kinetic_energy, slow.kinetic_energy, rtol=1e-12)
    np.testing.assert_array_equal(fast.tau, slow.tau)


def test_simulate_rk45_in_either_coordinates_meets_its_tolerance():
    exact, _ = torque_free_motion(BODY, [10.0], (0, 0, 0), XI0)
    for coordinates in ("centroidal", "body"):
        run = wmrdyn.simulate(BODY, duration=10.0, dt=1e-2, velocity=XI0, method="rk45", rtol=1e-10, coordinates=coordinates)
        assert np.linalg.norm(run.pose[-1, :2] - exact[0, :2]) < 1e-7


@pytest.mark.parametrize("method, order", [("euler", 1), ("rk4", 4)])
def test_body_coordinates_converge_at_the_method_order(method, order):
    # the lecture's state: the error falls as dt^order (torque-free, against the closed form)
    errors = []
    for dt in (2e-2, 1e-2):
        run = wmrdyn.simulate(BODY, duration=2.0, dt=dt, velocity=XI0, method=method, coordinates="body")
        exact, _ = torque_free_motion(BODY, run.t[-1:], (0, 0, 0), XI0)
        errors.append(np.linalg.norm(run.pose[-1, :2] - exact[0, :2]))
    assert errors[0] / errors[1] == pytest.approx(2.0**order, rel=0.15)


@pytest.mark.parametrize("method", ["euler", "rk4"])
def test_centroidal_coordinates_make_torque_free_motion_exact(method):
    run = wmrdyn.simulate(BODY, duration=10.0, dt=1e-2, velocity=XI0, method=method)
    exact, exact_xi = torque_free_motion(BODY, run.t, (0, 0, 0), XI0)
    np.testing.assert_allclose(run.pose, exact, rtol=0, atol=1e-13)
    np.testing.assert_allclose(run.velocity, exact_xi, rtol=0, atol=1e-13)


def test_energy_is_constant_without_forces_in_centroidal_coordinates():
    run = wmrdyn.simulate_batch(BODY, duration=20.0, dt=1e-3, velocity=XI0, save_every=500)
    T0 = BODY.kinetic_energy(XI0)
    assert np.max(np.abs(run.kinetic_energy[0] - T0)) / T0 < 1e-14


def test_single_simulation_of_ten_thousand_steps_is_one_kernel_call(monkeypatch):
    calls = []
    _watch_kernels(monkeypatch, calls.append)
    run = wmrdyn.simulate(BODY, duration=10.0, dt=1e-3, velocity=XI0, tau=(1.0, 0.0, 0.1))
    assert len(run) == 10_001 and calls == [10_000]


# -- threads, progress, backends ------------------------------------------------------------------


@needs_numba
def test_threads_reach_the_kernel_and_leave_numbas_setting_alone(monkeypatch):
    import numba

    seen = []
    _watch_kernels(monkeypatch, lambda n, threads=None: seen.append(threads), watch_threads=True)
    before = numba.get_num_threads()
    wmrdyn.simulate_batch(BODY, duration=0.05, dt=1e-2, velocity=XI0, tau=np.zeros((40, 3)), threads=1, backend="numba")
    assert seen == [1] and numba.get_num_threads() == before
    wmrdyn.simulate_batch(BODY, duration=0.05, dt=1e-2, velocity=XI0, threads=K.max_threads(), backend="numba")
    assert seen[-1] == K.max_threads()
    wmrdyn.simulate_batch(BODY, duration=0.05, dt=1e-2, velocity=XI0, backend="numba")
    assert seen[-1] is None  # the kernel's default: numba.get_num_threads()


def _ranges_kernel(n_units, *, together=1, fail_at=None):
    """A Kernel over a Python stand-in for a compiled function: it records (u0, u1, thread) of each call;
    with ``together`` > 1 each call waits until that many calls run at once (a barrier)."""
    import threading

    calls, barrier = [], threading.Barrier(together)

    def dispatcher(u0, u1, marker):
        if together > 1:
            barrier.wait(timeout=60)  # raises BrokenBarrierError unless the ranges run concurrently
        calls.append((u0, u1, threading.get_ident()))
        if fail_at is not None and u0 == fail_at:
            raise KeyboardInterrupt

    return K.Kernel(dispatcher, lambda args: n_units), calls


def test_a_kernel_shares_its_blocks_out_in_contiguous_ranges_one_per_thread():
    import threading

    kernel, calls = _ranges_kernel(7, together=3)
    kernel("x", threads=3)  # the three ranges meet at the barrier: they run at the same time
    assert sorted(c[:2] for c in calls) == [(0, 2), (2, 4), (4, 7)]
    assert len({c[2] for c in calls}) == 3 and [c[2] for c in calls if c[0] == 0] == [threading.get_ident()]
    kernel, calls = _ranges_kernel(7)
    kernel("x", threads=1)
    assert calls == [(0, 7, threading.get_ident())]  # one thread: the calling thread alone
    kernel, calls = _ranges_kernel(2)
    kernel("x", threads=8)
    assert sorted(c[:2] for c in calls) == [(0, 1), (1, 2)]  # never more threads than blocks


def test_an_interrupt_in_a_kernel_call_waits_for_every_range_before_it_is_raised():
    import threading

    release = threading.Event()
    calls = []

    def dispatcher(u0, u1, marker):
        if u0 == 0:  # the calling thread: interrupted while the other range still runs
            calls.append((u0, u1, "interrupted"))
            threading.Timer(0.2, release.set).start()
            raise KeyboardInterrupt
        assert release.wait(timeout=60)
        calls.append((u0, u1, "done"))

    with pytest.raises(KeyboardInterrupt):
        K.Kernel(dispatcher, lambda args: 4)("x", threads=2)
    assert calls == [(0, 2, "interrupted"), (2, 4, "done")]  # raised only once the other range finished


@pytest.mark.parametrize("threads", [0, -1, 1.5, True, "2"] + ([10_000] if HAVE_NUMBA else []))
def test_bad_threads(threads):
    with pytest.raises(ValueError, match="threads"):
        wmrdyn.simulate_batch(BODY, duration=0.1, dt=1e-2, threads=threads)


def test_progress_advances_between_chunks(monkeypatch):
    updates = []

    class Recorder:
        def __init__(self, total, enabled, **kw):
            self.total, self.enabled = total, enabled

        def update(self, done):
            updates.append(done)

        def close(self):
            updates.append("closed")

    monkeypatch.setattr(batch_module, "Progress", Recorder)
    monkeypatch.setattr(batch_module, "_CHUNK_ROBOT_STEPS", 10 * 25)
    wmrdyn.simulate_batch(BODY, duration=1.0, dt=1e-2, velocity=XI0, tau=np.zeros((10, 3)), save_every=0, progress=True)
    assert updates == [25, 50, 75, 100, "closed"]


def test_progress_false_draws_nothing(capsys):
    wmrdyn.simulate_batch(BODY, duration=0.1, dt=1e-2, velocity=XI0, progress=False)
    assert capsys.readouterr().err == ""


def test_numba_can_be_disabled_by_the_environment():
    code = (
        "import wmrdyn, wmrdyn.engine.protocol as K, sys, numpy as np;"
        "r = wmrdyn.simulate_batch(wmrdyn.RigidBody(12, 0.7, (0.15, -0.08)), duration=1, dt=1e-2, velocity=(0.8, -0.3, 2));"
        "print(K.HAVE_NUMBA, 'numba' in sys.modules, r.pose.shape)"
    )
    env = dict(os.environ, WMRDYN_DISABLE_NUMBA="1", PYTHONPATH=os.pathsep.join(["src", os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True, cwd=_root())
    assert out.stdout.split() == ["False", "False", "(1,", "101,", "3)"]
    code = "import wmrdyn; wmrdyn.simulate_batch(wmrdyn.RigidBody(1, 1), duration=1, dt=0.5, backend='numba')"
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=_root())
    assert out.returncode != 0 and "backend: 'numba'" in out.stderr


def _root():
    return os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


# -- BatchTrajectory ------------------------------------------------------------------------------


def test_batch_trajectory_robot_and_files(tmp_path):
    _, model, pose, velocity, tau = _fleet(3, seed=8)
    run = wmrdyn.simulate_batch(model, duration=0.1, dt=1e-2, pose=pose, velocity=velocity, tau=tau)
    one = run.robot(1)
    assert isinstance(one, wmrdyn.Trajectory)
    np.testing.assert_array_equal(one.pose, run.pose[1])
    np.testing.assert_allclose(run.power, np.sum(run.velocity * run.tau, axis=-1))
    back = wmrdyn.BatchTrajectory.from_npz(run.to_npz(tmp_path / "run.npz"))
    for name in ("t", "pose", "velocity", "tau", "kinetic_energy"):
        np.testing.assert_array_equal(getattr(back, name), getattr(run, name))
    with pytest.raises(ValueError, match="robot index"):
        run.robot(3)
    with pytest.raises(ValueError, match="velocity"):
        wmrdyn.BatchTrajectory(t=run.t, pose=run.pose, velocity=run.velocity[:, :-1], tau=run.tau,
                               kinetic_energy=run.kinetic_energy)  # fmt: skip


# -- bad input ------------------------------------------------------------------------------------


@pytest.mark.parametrize(
    "kwargs, field",
    [
        (dict(pose=(0.0, 0.0)), "pose"),
        (dict(pose=np.zeros((2, 2, 3))), "pose"),
        (dict(velocity=(0.0, np.nan, 0.0)), "velocity"),
        (dict(tau=(np.inf, 0.0, 0.0)), "tau"),
        (dict(tau=np.zeros((5, 1, 3))), "tau"),  # 11 step times expected
        (dict(tau=np.zeros((11, 2, 3)), pose=np.zeros((3, 3))), "robots"),
        (dict(tau=np.zeros((2, 2, 11, 3))), "tau"),
        (dict(tau=lambda t, p, v: np.zeros(3)), "tau"),
        (dict(method="rk45"), "method"),
        (dict(coordinates="world"), "coordinates"),
        (dict(backend="gpu"), "backend"),
        (dict(save_every=-1), "save_every"),
        (dict(save_every=1.5), "save_every"),
        (dict(save_every=True), "save_every"),
        (dict(duration=0.0), "duration"),
        (dict(dt=0.5), "dt"),
        (dict(dt=np.nan), "dt"),
        (dict(pose=np.zeros((0, 3))), "at least one robot"),
    ],
)
def test_bad_input_names_the_field(kwargs, field):
    args = dict(duration=0.1, dt=1e-2)
    args.update(kwargs)
    with pytest.raises(ValueError, match=field):
        wmrdyn.simulate_batch(BODY, **args)


def test_bad_models():
    with pytest.raises(TypeError, match="model"):
        wmrdyn.simulate_batch("robot", duration=0.1, dt=1e-2)
    with pytest.raises(ValueError, match="model"):
        wmrdyn.simulate_batch(wmrdyn.RigidBody(np.ones((2, 2)), 1.0), duration=0.1, dt=1e-2)
    with pytest.raises(ValueError, match="robots"):
        wmrdyn.simulate_batch(wmrdyn.RigidBody(np.ones(3), 1.0), duration=0.1, dt=1e-2, pose=np.zeros((2, 3)))


def test_simulate_rejects_unknown_coordinates_and_backend():
    with pytest.raises(ValueError, match="coordinates"):
        wmrdyn.simulate(BODY, duration=0.1, dt=1e-2, coordinates="world")
    with pytest.raises(ValueError, match="backend"):
        wmrdyn.simulate(BODY, duration=0.1, dt=1e-2, backend="gpu")
    with pytest.raises(ValueError, match="backend"):
        wmrdyn.simulate(BODY, duration=0.1, dt=1e-2, tau=lambda t, p, v: np.zeros(3), backend="gpu")


def test_divergence_is_reported():
    # explicit Euler on the body-frame state with a huge step blows up in finite steps
    with pytest.raises(FloatingPointError, match="diverged"):
        wmrdyn.simulate_batch(BODY, duration=3000.0, dt=30.0, velocity=(50.0, 50.0, 50.0), tau=(1e3, 1e3, 1e3),
                              method="euler", coordinates="body")  # fmt: skip
