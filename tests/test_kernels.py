"""The fused kernels: the compiled path against its NumPy twin, the coordinate maps, the stage rotations,
and the body-frame kernel against the textbook RK4 of wmrdyn.engine.integrators."""

import math
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wmrdyn
from wmrdyn.engine import kernel as K
from wmrdyn.engine.integrators import RK4, Euler
from wmrdyn.engine.protocol import HAVE_NUMBA
from wmrdyn.model import body_dynamics as BD

needs_numba = pytest.mark.skipif(not HAVE_NUMBA, reason="Numba is not installed or is disabled")

BODY = wmrdyn.RigidBody(12.0, 0.7, (0.15, -0.08))
XI0 = np.array([0.8, -0.3, 2.0])


def _robots(N, seed=0):
    """(rng, params, state): per-robot rigid-body parameters in the model's row layout
    (m, 1/m, 1/I_cz, x_bc, y_bc, I_cz) and random states."""
    rng = np.random.default_rng(seed)
    m, I, xb, yb = rng.uniform(1, 20, N), rng.uniform(0.1, 2, N), rng.uniform(-0.3, 0.3, N), rng.uniform(-0.3, 0.3, N)
    params = np.column_stack([m, 1.0 / m, 1.0 / I, xb, yb, I])
    state = np.column_stack([rng.normal(size=(N, 2)), rng.uniform(-3, 3, N), rng.normal(size=(N, 2)), rng.uniform(-3, 3, N)])
    return rng, params, state


def _advance(backend, coords):
    """The kernel of the rigid body in ``coords`` as ``advance(params, state, comp, nodes, mids, method,
    n_steps, h, h_last, save_every, save_final, out, s0, k0, dt)``: compiled or its NumPy twin (each
    robot's sum of its saved values, the kernels' last argument, is kept aside)."""
    dyn = BODY.dynamics(coords)
    if backend == "numba":
        kernel = K.compiled(dyn)
        return lambda *a: kernel(*a, np.zeros(a[1].shape[0]))
    return lambda *a: K.advance_numpy(dyn, *a[:13], k0=a[13], dt=a[14])


def _run(backend, params, state, tau_nodes, tau_mids, method, coords, n_steps, h, h_last, save_every, chunks=1):
    """Run the kernel over n_steps in ``chunks`` pieces as the engine does; returns (state, pose, vel)."""
    advance = _advance(backend, coords)
    N = state.shape[0]
    K_slots = n_steps // save_every + (n_steps % save_every != 0)
    s, c = state.copy(), np.zeros_like(state)
    out = np.full((N, K_slots, 7), np.nan)  # x, y, psi, u, v, r, T
    bounds = np.linspace(0, n_steps, chunks + 1).astype(int)
    for k0, k1 in zip(bounds[:-1], bounds[1:]):
        n = k1 - k0
        last = k1 == n_steps
        nodes = tau_nodes if tau_nodes.shape[0] == 1 else np.ascontiguousarray(tau_nodes[k0 : k1 + 1])
        mids = tau_mids if tau_mids.shape[0] == 0 else np.ascontiguousarray(tau_mids[k0:k1])
        advance(params, s, c, nodes, mids, method, n, h, h_last if last else h,
                save_every, 1 if last else 0, out, k0 // save_every, k0, h)  # fmt: skip
    assert not np.isnan(out[:, :, 6]).any()
    return s, out[:, :, 0:3], out[:, :, 3:6]


CASES = [(method, coords) for method in (K.EULER, K.RK4) for coords in ("body", "centroidal")]


@needs_numba
@pytest.mark.parametrize("method, coords", CASES)
@pytest.mark.parametrize("tau_kind", ["constant-shared", "constant", "table", "table-mids"])
def test_compiled_path_equals_numpy_path(method, coords, tau_kind):
    # 70 robots: two full blocks and a partial one; per-robot parameters and states
    N, n_steps, h = 70, 60, 7e-3
    rng, params, state = _robots(N)
    if tau_kind == "constant-shared":
        nodes, mids = rng.normal(size=(1, 1, 3)), np.empty((0, 1, 3))
    elif tau_kind == "constant":
        nodes, mids = rng.normal(size=(1, N, 3)), np.empty((0, N, 3))
    elif tau_kind == "table":
        nodes, mids = rng.normal(size=(n_steps + 1, N, 3)), np.empty((0, N, 3))
    else:
        nodes, mids = rng.normal(size=(n_steps + 1, N, 3)), rng.normal(size=(n_steps, N, 3))
    args = (params, state, nodes, mids, method, coords, n_steps, h, 0.4 * h, 7)
    s1, p1, v1 = _run("numba", *args)
    s2, p2, v2 = _run("numpy", *args)
    assert not np.isnan(p1).any() and not np.isnan(v1).any()
    np.testing.assert_allclose(s1, s2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(p1, p2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(v1, v2, rtol=1e-12, atol=1e-12)


@needs_numba
@pytest.mark.parametrize("backend", ["numba", "numpy"])
def test_chunked_runs_equal_one_run(backend):
    # the Kahan corrections travel with the state, so cutting a run into pieces changes nothing
    N, n_steps, h = 40, 84, 1e-2
    rng, params, state = _robots(N, seed=3)
    nodes = rng.normal(size=(n_steps + 1, N, 3))
    args = (params, state, nodes, np.empty((0, N, 3)), K.RK4, "centroidal", n_steps, h, h, 4)
    s1, p1, v1 = _run(backend, *args, chunks=1)
    s3, p3, v3 = _run(backend, *args, chunks=3)
    np.testing.assert_array_equal(s1, s3)
    np.testing.assert_array_equal(p1, p3)
    np.testing.assert_array_equal(v1, v3)


@needs_numba
@pytest.mark.parametrize("coords", ["body", "centroidal"])
def test_fast_spin_takes_the_exact_step_in_both_paths(coords):
    # yaw rates of 40-200 rad/s at h = 1e-2 turn a stage by more than 1/4 rad: those robots take
    # the step with cos and sin of every stage's psi; robots that turn slowly keep the series
    N, n_steps, h = 36, 30, 1e-2
    rng, params, state = _robots(N, seed=5)
    state[::2, 5] = rng.uniform(40, 200, N // 2) * rng.choice([-1, 1], N // 2)
    nodes = rng.normal(size=(1, N, 3))
    args = (params, state, nodes, np.empty((0, N, 3)), K.RK4, coords, n_steps, h, h, 1)
    s1, p1, v1 = _run("numba", *args)
    s2, p2, v2 = _run("numpy", *args)
    np.testing.assert_allclose(p1, p2, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(v1, v2, rtol=1e-12, atol=1e-12)


@pytest.mark.parametrize("coords", ["body", "centroidal"])
@pytest.mark.parametrize("spin", [2.0, 150.0])
def test_kernel_rk4_equals_the_textbook_rk4(coords, spin):
    # wmrdyn.engine.integrators.RK4 steps y + h/6 (k1 + 2 k2 + 2 k3 + k4) with cos and sin of every stage's
    # psi and no compensation; the kernel (series-turned stages, Kahan sums) must give the same
    # numbers to rounding, in both coordinates, at a slow and at a fast (exact-step) spin
    xi0 = np.array([0.8, -0.3, spin])
    tau = np.array([1.0, 0.5, 0.2])
    fast = wmrdyn.simulate(BODY, duration=0.5, dt=2e-3, velocity=xi0, tau=tau, coordinates=coords)
    slow = wmrdyn.simulate(BODY, duration=0.5, dt=2e-3, velocity=xi0, tau=lambda t, p, v: tau, coordinates=coords, method=RK4())
    np.testing.assert_allclose(fast.pose, slow.pose, rtol=0, atol=1e-12 * max(1.0, spin))
    np.testing.assert_allclose(fast.velocity, slow.velocity, rtol=0, atol=1e-12 * max(1.0, spin))


@pytest.mark.parametrize("coords", ["body", "centroidal"])
def test_kernel_euler_equals_the_textbook_euler(coords):
    tau = np.array([1.0, 0.5, 0.2])
    fast = wmrdyn.simulate(BODY, duration=0.5, dt=2e-3, velocity=XI0, tau=tau, coordinates=coords, method="euler")
    slow = wmrdyn.simulate(BODY, duration=0.5, dt=2e-3, velocity=XI0, tau=lambda t, p, v: tau, coordinates=coords, method=Euler())
    np.testing.assert_allclose(fast.pose, slow.pose, rtol=0, atol=1e-12)
    np.testing.assert_allclose(fast.velocity, slow.velocity, rtol=0, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(
    st.floats(-0.3, 0.3), st.floats(-0.3, 0.3),
    st.lists(st.floats(-10, 10), min_size=6, max_size=6),
)  # fmt: skip
def test_centroidal_and_body_states_are_inverse(xb, yb, y):
    there = BD.centroidal_state(xb, yb, *y)
    back = BD.body_state(xb, yb, *there)
    np.testing.assert_allclose(back, y, rtol=1e-13, atol=1e-12)


@settings(max_examples=40, deadline=None)
@given(st.floats(-0.3, 0.3), st.floats(-0.3, 0.3), st.lists(st.floats(-5, 5), min_size=6, max_size=6))
def test_centroidal_state_is_position_and_velocity_of_C(xb, yb, y):
    # P_C = P_B + R(psi) P, and v_C = d/dt P_C with eta_dot = J(psi) xi (forward difference of the map)
    x, yy, psi, u, v, r = y
    X, Y, _, vx, vy, _ = BD.centroidal_state(xb, yb, x, yy, psi, u, v, r)
    c, s = math.cos(psi), math.sin(psi)
    assert X == pytest.approx(x + c * xb - s * yb, abs=1e-12)
    assert Y == pytest.approx(yy + s * xb + c * yb, abs=1e-12)
    eps = 1e-6
    eta_dot = wmrdyn.pose_rate([x, yy, psi], [u, v, r])
    ahead = BD.centroidal_state(xb, yb, *(np.array([x, yy, psi]) + eps * eta_dot), u, v, r)
    behind = BD.centroidal_state(xb, yb, *(np.array([x, yy, psi]) - eps * eta_dot), u, v, r)
    assert (ahead[0] - behind[0]) / (2 * eps) == pytest.approx(vx, abs=1e-6)
    assert (ahead[1] - behind[1]) / (2 * eps) == pytest.approx(vy, abs=1e-6)


@settings(max_examples=30, deadline=None)
@given(st.floats(0.5, 30), st.floats(0.05, 3), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3),
       st.lists(st.floats(-3, 3), min_size=6, max_size=6), st.lists(st.floats(-5, 5), min_size=3, max_size=3))  # fmt: skip
def test_centroidal_rate_is_the_body_rate_mapped(m, I, xb, yb, y, tau):
    # d/dt of the centroidal state, by the chain rule from the body-frame rate, equals the centroidal
    # rate: the two coordinates describe the same motion D xi_dot + n(xi) = tau
    P = (m, 1.0 / m, 1.0 / I, xb, yb, I)
    zero = (0.0, 0.0, 0.0)
    body_rate = np.array(BD.body_rate((), P, tuple(y), tuple(tau), zero, math.cos(y[2]), math.sin(y[2])))
    eps = 1e-6
    plus = np.array(BD.centroidal_state(xb, yb, *(np.array(y) + eps * body_rate)))
    minus = np.array(BD.centroidal_state(xb, yb, *(np.array(y) - eps * body_rate)))
    expected = (plus - minus) / (2 * eps)
    yc = BD.centroidal_state(xb, yb, *y)
    got = np.array(BD.centroidal_rate((), P, yc, tuple(tau), zero, math.cos(yc[2]), math.sin(yc[2])))
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-6)


def test_stage_series_is_cos_and_sin_to_rounding():
    d = np.linspace(-K._SMALL, K._SMALL, 20001)
    cm1, sn = K._series(d)
    # cos d - 1 computed stably as -2 sin^2(d/2)
    np.testing.assert_allclose(cm1, -2.0 * np.sin(0.5 * d) ** 2, rtol=0, atol=1e-16)
    np.testing.assert_allclose(sn, np.sin(d), rtol=0, atol=1e-16)
    c, s = K._turned(np.cos(1.3), np.sin(1.3), d)
    np.testing.assert_allclose(c, np.cos(1.3 + d), rtol=0, atol=4e-16)
    np.testing.assert_allclose(s, np.sin(1.3 + d), rtol=0, atol=4e-16)


def test_kahan_sum_keeps_what_plain_sums_lose():
    # 10^5 additions of 1e-3 to 20: the plain sum drifts by ~1e-11, the compensated one stays exact to an ulp
    y, c = 20.0, 0.0
    plain = 20.0
    for _ in range(100_000):
        y, c = K._kahan(y, c, 1e-3)
        plain += 1e-3
    assert abs(y - 120.0) <= 1.5e-14
    assert abs(plain - 120.0) > 1e-12


def test_generated_modules_belong_to_one_version_of_the_library(tmp_path, monkeypatch):
    """Numba's disk cache checks only the file of the function it compiled, not the library code that
    function calls (a tyre law, a wheel's rows): so the generated modules, whose functions are cached,
    carry a hash of the whole library, and a changed library writes and compiles modules of its own
    instead of loading kernels that run the old arithmetic."""
    from wmrdyn.engine import protocol

    monkeypatch.setenv("WMRDYN_KERNEL_DIR", str(tmp_path))
    source = "VALUE = 1\n"
    stamp = protocol.library_stamp()
    assert len(stamp) == 16 and stamp == protocol.library_stamp()
    first = protocol.generated_module("wmrdyn_test_stamp", source)
    assert first.VALUE == 1 and Path(first.__file__).read_text().startswith(f"# wmrdyn library {stamp}\n")
    assert protocol.generated_module("wmrdyn_test_stamp", source) is first
    monkeypatch.setattr(protocol, "_LIBRARY_STAMP", ["another-version"])
    second = protocol.generated_module("wmrdyn_test_stamp", source)
    assert second.__name__ != first.__name__ and second.VALUE == 1
    assert sorted(p.name for p in tmp_path.glob("wmrdyn_test_stamp_*.py")) == sorted(
        [Path(first.__file__).name, Path(second.__file__).name]
    )


def test_the_kernel_folder_drops_other_versions_modules_after_a_week(tmp_path, monkeypatch):
    """Upgrades do not pile kernels up: the first module a process writes removes the generated modules
    of other library versions (or of none, before the stamp) untouched for a week, with their caches;
    the current version's modules, and recent ones of any version, stay."""
    import os
    import time

    from wmrdyn.engine import protocol

    monkeypatch.setenv("WMRDYN_KERNEL_DIR", str(tmp_path))
    monkeypatch.setattr(protocol, "_PRUNED", [])
    cache = tmp_path / "__pycache__"
    cache.mkdir()
    old = time.time() - protocol.PRUNE_AFTER_SECONDS - 3600
    mine = f"# wmrdyn library {protocol.library_stamp()}\n"
    files = {"wmrdyn_kernel_old": "# wmrdyn library 0000000000000000\nX = 1\n", "wmrdyn_slip_unstamped": "X = 1\n",
             "wmrdyn_kernel_recent": "# wmrdyn library 0000000000000000\nX = 1\n", "wmrdyn_kernel_mine": mine + "X = 1\n"}  # fmt: skip
    for name, text in files.items():
        (tmp_path / f"{name}.py").write_text(text)
        (cache / f"{name}.run-12.py311.nbi").write_bytes(b"")
        (cache / f"{name}.cpython-311.pyc").write_bytes(b"")
        if name != "wmrdyn_kernel_recent":
            os.utime(tmp_path / f"{name}.py", (old, old))
    (tmp_path / "notes.py").write_text("kept")
    os.utime(tmp_path / "notes.py", (old, old))
    protocol.generated_module("wmrdyn_test_prune", f"VALUE = {time.time()!r}\n")  # a new module: the folder is pruned
    left = sorted(p.stem for p in tmp_path.glob("*.py"))
    assert "wmrdyn_kernel_old" not in left and "wmrdyn_slip_unstamped" not in left
    assert {"wmrdyn_kernel_recent", "wmrdyn_kernel_mine", "notes"} <= set(left)
    assert sorted({p.name.split(".")[0] for p in cache.iterdir()} & set(files)) == ["wmrdyn_kernel_mine", "wmrdyn_kernel_recent"]
    assert protocol.prune_kernel_folder(tmp_path, older_than=0.0) == []  # once per process


@needs_numba
@pytest.mark.parametrize("robot", ["car-like", "tyres"])
def test_the_compiled_records_equal_the_numpy_records(robot, monkeypatch):
    # a small compiled run evaluates its records on NumPy (no compile of record_all): the kernel
    # module's record_all, which larger runs take, gives the same values
    body = wmrdyn.RigidBody(8.0, 0.25, (0.2, 0.0))
    w = dict(wheel_mass=0.4, wheel_spin_inertia=7.2e-4, wheel_yaw_inertia=3.6e-4)
    if robot == "car-like":
        model, inputs = wmrdyn.CarLike(body, 0.06, 0.5, 0.2, **w), dict(wheel_torques=[0.2, 0.3], steering_rates=[0.3])
    else:
        model, inputs = (
            wmrdyn.Mecanum(body, 0.06, 0.25, 0.2, ground=wmrdyn.LinearTyre(2e3, 2e3), **w),
            dict(wheel_torques=[0.2, 0.3, -0.1, 0.1]),
        )
    velocity = [[0.2, 0.0, 0.0], [0.5, 0.0, 0.0]] if robot == "car-like" else [[0.2, 0.0, 0.1], [0.5, 0.0, -0.2]]
    run = dict(duration=0.05, dt=1e-3, backend="numba", progress=False, method="ros2", velocity=velocity, **inputs)
    small = wmrdyn.simulate_batch(model, **run)
    monkeypatch.setattr(K, "NUMPY_RECORDS", 0)
    compiled = wmrdyn.simulate_batch(model, **run)
    assert set(small.extra) == set(compiled.extra) and len(small.extra) > 2
    for name in small.extra:
        np.testing.assert_allclose(compiled.extra[name], small.extra[name], rtol=1e-12, atol=1e-12, err_msg=name)
    np.testing.assert_allclose(compiled.tau, small.tau, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(compiled.kinetic_energy, small.kinetic_energy, rtol=1e-12, atol=1e-12)


_LEVELS_CHILD = """
import sys, warnings
import numpy as np
import numba, wmrdyn
warnings.simplefilter("ignore")
body = wmrdyn.RigidBody(12.0, 0.6, (0.1, -0.05))
v = np.column_stack([np.linspace(0.2, 2.0, 40), np.zeros(40), np.linspace(-70.0, 70.0, 40)])
tau = wmrdyn.InputTable([0.0, 0.1, 0.3], [[1.0, -2.0, 0.5], [3.0, 1.0, -1.0], [0.0, 0.5, 2.0]])
runs = [wmrdyn.simulate_batch(body, duration=0.3, dt=1e-2, velocity=v, tau=tau, method=m, backend="numba", progress=False)
        for m in ("rk4", "ros2")]
np.save(sys.argv[1], np.concatenate([x for run in runs for x in (run.pose.ravel(), run.velocity.ravel())]))
print(int(numba.config.OPT))
"""


@needs_numba
@pytest.mark.parametrize("level", ["3"])
def test_the_kernels_at_numbas_default_optimization_level_give_the_suites_numbers_to_the_bit(level, tmp_path):
    # the suite compiles at NUMBA_OPT=1 (tests/conftest.py); users' kernels are compiled at Numba's
    # default 3. The same kernels at both levels, in fresh processes, give identical bits: the rigid
    # body's under RK4 (its stages in SIMD lanes at level 3, which level 1 does not vectorize; cos and
    # sin of the heading, the series-turned stages and, at yaw rates up to 70 rad/s, the exact-heading
    # fallback; a table's slopes) and under ROS2 (the Jacobian by forward differences, the pivoted LU).
    # Level 1's are in the suite's kernel folder already (test_ros2.py, test_batch.py): only level 3's
    # compile here, the cheapest kernels that hold these paths (a tyre law's adds its arithmetic, which
    # no level vectorizes, for several times the compile)
    import os
    import subprocess
    import sys

    out = {}
    for opt in ("1", level):
        env = dict(os.environ, NUMBA_OPT=opt)
        done = subprocess.run([sys.executable, "-c", _LEVELS_CHILD, str(tmp_path / f"o{opt}.npy")], capture_output=True, text=True,
                              env=env, timeout=600)  # fmt: skip
        assert done.returncode == 0, done.stderr
        assert done.stdout.strip() == opt
        out[opt] = np.load(tmp_path / f"o{opt}.npy")
    assert np.all(np.isfinite(out["1"])) and out["1"].size > 1000
    assert np.array_equal(out["1"], out[level])


def test_the_kernels_thread_pool_lets_its_old_threads_go_and_leaves_signals_to_the_main_thread():
    import signal
    import threading

    from wmrdyn.engine import kernel as K

    small = K._pool(1)
    assert small.submit(threading.get_ident).result() != threading.get_ident()
    big = K._pool(max(2, K._POOL[0][1] + 1))
    assert big is not small and small._shutdown  # the smaller pool's threads end once idle
    assert K._pool(1) is big  # a pool large enough serves
    if hasattr(signal, "pthread_sigmask"):
        blocked = big.submit(signal.pthread_sigmask, signal.SIG_BLOCK, []).result()
        assert {signal.SIGINT, signal.SIGTERM} <= set(blocked)
