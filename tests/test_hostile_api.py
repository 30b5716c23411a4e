"""Hostile inputs to the public API (issue 8): each gives one clear line, never a traceback from deep
inside, a NaN passed on as a result, a RuntimeWarning on stderr or a machine out of memory."""

import datetime
import re
import tracemalloc
import warnings

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import wmrdyn
from wmrdyn import _validate
from wmrdyn.engine import kernel as kernels
from wmrdyn.engine import simulate as batch  # the one engine of every model: its chunking and progress bar
from wmrdyn._validate import ArgumentTypeError
from wmrdyn.engine.inputs import InputTable, RunInput
from wmrdyn.engine.protocol import HAVE_NUMBA
from wmrdyn.engine.simulate import _saved_steps, time_grid
from wmrdyn.model import body_dynamics

BODY = wmrdyn.RigidBody(12, 0.7, (0.15, -0.08))
XI0, TAU0 = (0.8, -0.3, 2.0), (1.0, 0.0, 0.2)  # the default scenario's velocity and tau
BACKENDS = ["numpy"] + (["numba"] if HAVE_NUMBA else [])
TABLE = InputTable([0, 5, 10], [[1, 0, 0.2], [0, 0.5, 0], [0, 0, 0]])


def chassis(mass=8.0, inertia=0.25):
    return wmrdyn.RigidBody(mass, inertia, (0.08, 0.0))


def diff_drive(body=None, **kw):
    kw = dict(dict(wheel_radius=0.06, half_track=0.2, wheel_mass=0.4, wheel_spin_inertia=7.2e-4), **kw)
    return wmrdyn.DifferentialDrive(chassis() if body is None else body, **kw)


def car(body=None):
    return wmrdyn.CarLike(chassis() if body is None else body, 0.05, 0.5, 0.2, wheel_mass=0.4, wheel_spin_inertia=7.2e-4)


def one_line(exc_info) -> str:
    text = str(exc_info.value)
    assert "\n" not in text and len(text) < 600, text
    return text


@pytest.fixture
def small_memory(monkeypatch):
    monkeypatch.setenv("WMRDYN_MEMORY_LIMIT", "1G")


# -- 1. runs too big are refused before allocating ---------------------------------------------------


@pytest.mark.parametrize(
    "run",
    [
        lambda: wmrdyn.simulate(BODY, duration=1e6, dt=1e-3),  # 1e9 samples
        lambda: wmrdyn.simulate(BODY, duration=10, dt=1e-9),  # 1e10 samples
        lambda: wmrdyn.simulate(BODY, duration=1e6, dt=1e-3, tau=lambda t, p, v: np.zeros(3)),  # the Python path
        lambda: wmrdyn.simulate_batch(wmrdyn.RigidBody(np.full(100_000, 12.0), 0.7), duration=10, dt=1e-3),
        lambda: wmrdyn.simulate_batch(diff_drive(wmrdyn.RigidBody(np.full(100_000, 8.0), 0.25)), duration=10, dt=1e-3),
        lambda: wmrdyn.simulate(car(), duration=1e6, dt=1e-3),  # a steered robot
        lambda: time_grid(10, 1e-9),
    ],
)
def test_a_run_too_big_is_refused_before_allocating(small_memory, run):
    tracemalloc.start()
    try:
        with pytest.raises(ValueError) as err:
            run()
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    text = one_line(err)
    assert text.startswith("duration, dt: ") and "GiB" in text and "more than the 1 GiB" in text
    assert "larger dt" in text and "shorter duration" in text and "save_every" in text
    assert peak < 50e6


def test_the_suggested_save_every_fits(monkeypatch):
    monkeypatch.setenv("WMRDYN_MEMORY_LIMIT", "64M")
    with pytest.raises(ValueError, match=r"e\.g\. save_every = (\d+)\)$") as err:
        wmrdyn.simulate_batch(BODY, duration=2e3, dt=1e-3, save_every=1)  # 2e6 samples, 368 MB as the engine counts them
    every = int(re.search(r"save_every = (\d+)\)$", str(err.value)).group(1))
    # the engine counts 23 float64 per sample (the kernel's 7 saved values and the trajectory's 16), so
    # 368 MB against 64 MB: a save_every of about 6 to 16
    assert 2 <= every <= 16
    if HAVE_NUMBA:
        run = wmrdyn.simulate_batch(BODY, duration=2e3, dt=1e-3, save_every=every)
        assert run.t[-1] == 2e3


def test_memory_limit_reads_the_environment_and_the_system(monkeypatch):
    monkeypatch.setenv("WMRDYN_MEMORY_LIMIT", "512M")
    assert _validate.memory_limit() == 512 * 2**20
    monkeypatch.setenv("WMRDYN_MEMORY_LIMIT", "12345")
    assert _validate.memory_limit() == 12345
    monkeypatch.setenv("WMRDYN_MEMORY_LIMIT", "lots")
    with pytest.raises(ValueError, match="WMRDYN_MEMORY_LIMIT"):
        _validate.memory_limit()
    monkeypatch.delenv("WMRDYN_MEMORY_LIMIT")
    assert _validate.memory_limit() > 2**20


# -- 2. numbers that overflow the step count, the save count or a float -------------------------------


@pytest.mark.parametrize("duration, dt", [(1.0, 5e-324), (1e308, 1.0), (1.0, 1e-300), (1e20, 1e-3)])
@pytest.mark.parametrize("entry", ["simulate", "simulate_batch", "time_grid", "wheeled"])
def test_a_step_count_beyond_2_53_names_dt(entry, duration, dt):
    run = {
        "simulate": lambda: wmrdyn.simulate(BODY, duration=duration, dt=dt),
        "simulate_batch": lambda: wmrdyn.simulate_batch(BODY, duration=duration, dt=dt),
        "time_grid": lambda: time_grid(duration, dt),
        "wheeled": lambda: wmrdyn.simulate(car(), duration=duration, dt=dt),
    }[entry]
    with pytest.raises(ValueError, match=r"^dt: .*more than 2\*\*53.*larger dt or a shorter duration") as err:
        run()
    one_line(err)


@pytest.mark.parametrize("save_every", [10**20, 2**53 + 1, -1, 1.5, True, "2"])
def test_save_every_out_of_range_is_one_line(save_every):
    for run in (wmrdyn.simulate_batch, wmrdyn.simulate):
        with pytest.raises(ValueError, match=r"^save_every: expected an integer") as err:
            run(BODY, duration=1.0, dt=1e-3, save_every=save_every)
        one_line(err)


def test_save_every_longer_than_the_run_keeps_the_first_and_last_samples():
    for run in (
        wmrdyn.simulate_batch(BODY, duration=1.0, dt=1e-3, save_every=2**40),
        wmrdyn.simulate(BODY, duration=1.0, dt=1e-3, save_every=2**53),
    ):
        np.testing.assert_array_equal(run.t, [0.0, 1.0])


@pytest.mark.parametrize("kwargs, field", [(dict(mass=10**400, inertia=1), "mass"), (dict(mass=1, inertia=-(10**400)), "inertia")])
def test_integers_beyond_float64_name_the_field(kwargs, field):
    with pytest.raises(ValueError, match=rf"^{field}: expected a float64 number .*an integer of about 401 digits") as err:
        wmrdyn.RigidBody(**kwargs)
    one_line(err)


def test_a_huge_integer_in_a_message_does_not_fail():
    with pytest.raises(ValueError, match="^save_every: "):
        wmrdyn.simulate(BODY, duration=1.0, dt=0.1, save_every=10**5000)


# -- 3. rk45's failure path ---------------------------------------------------------------------------


def test_rk45_failure_names_the_time():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(FloatingPointError, match=r"rk45 .*at t = 0 s") as err:
            wmrdyn.simulate(wmrdyn.RigidBody(5e-324, 5e-324), duration=1, dt=1e-3, tau=(1, 0, 0), method="rk45")
    one_line(err)


def test_rk45_failure_without_infinities_is_a_runtime_error(monkeypatch):
    import scipy.integrate

    class Failed:
        success, status, message, t, y = False, -1, "gave up", [], np.zeros((6, 0))

    monkeypatch.setattr(scipy.integrate, "solve_ivp", lambda *a, **k: Failed())
    with pytest.raises(RuntimeError, match=r"^rk45 failed at t = .* s: gave up$"):
        wmrdyn.simulate(BODY, duration=1, dt=0.1, method="rk45")


# -- 4. non-finite results are never a success ----------------------------------------------------------


KERNEL_RUNS = [
    lambda b, **kw: wmrdyn.simulate(b, duration=10, dt=0.01, velocity=XI0, tau=TAU0, **kw),
    lambda b, **kw: wmrdyn.simulate(b, duration=10, dt=0.01, velocity=XI0, tau=TABLE, **kw),
] + [lambda b, be=be, **kw: wmrdyn.simulate_batch(b, duration=10, dt=0.01, velocity=XI0, tau=TAU0, backend=be, **kw) for be in BACKENDS]
PYTHON_RUNS = [
    lambda b, **kw: wmrdyn.simulate(b, duration=10, dt=0.01, velocity=XI0, tau=lambda t, p, v: np.array(TAU0), **kw),
    lambda b, **kw: wmrdyn.simulate(b, duration=10, dt=0.01, velocity=XI0, tau=TAU0, method="rk45", **kw),
    lambda b, **kw: wmrdyn.simulate(b, duration=10, dt=0.01, velocity=XI0, tau=TAU0, method=wmrdyn.RK4(), **kw),
]


@pytest.mark.parametrize("run", KERNEL_RUNS)
@pytest.mark.parametrize("save_every, first", [(1, "0.01"), (7, "0.07")])
def test_an_overflowing_kinetic_energy_is_a_divergence_at_its_first_sample(run, save_every, first):
    # the default scenario's velocity and tau on a body of 1e-300 kg: T = 1/2 m |v_C|^2 overflows
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(
            FloatingPointError,
            match=rf"^the simulation diverged: kinetic_energy is not finite at t = {first} s \(finite at t = 0 s\); try a smaller dt",
        ) as err:
            run(wmrdyn.RigidBody(mass=1e-300, inertia=1e-300), save_every=save_every)
    assert "robots" not in one_line(err)  # one robot


@pytest.mark.parametrize("run", KERNEL_RUNS + PYTHON_RUNS)
def test_an_initial_state_that_overflows_is_named(run):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(
            FloatingPointError,
            match=r"kinetic_energy is not finite at t = 0 s \(the initial state\); check the parameters and the initial state$",
        ) as err:
            run(wmrdyn.RigidBody(mass=12, inertia=1e308))
    one_line(err)


@pytest.mark.parametrize("run", [PYTHON_RUNS[0], PYTHON_RUNS[2]])  # rk45 would take ever smaller steps
def test_the_python_paths_report_a_state_that_blows_up(run):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(
            FloatingPointError, match=r"^the simulation diverged: \w+ is not finite at t = [\d.]+ s \(finite at t = [\d.]+ s\)"
        ) as err:
            run(wmrdyn.RigidBody(mass=1e-300, inertia=1e-300, centroid=(1.0, 0.0)), coordinates="body")
    one_line(err)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_batch_names_the_robots_that_diverged(backend):
    body = wmrdyn.RigidBody([12.0, 1e-300, 12.0, 1e-300], [0.7, 1e-300, 0.7, 1e-300])
    with pytest.raises(FloatingPointError, match=r"at t = 0\.01 s .* for robots \[1, 3\]"):
        wmrdyn.simulate_batch(body, duration=1, dt=0.01, velocity=XI0, tau=TAU0, backend=backend)
    with pytest.raises(FloatingPointError, match=r"by t = 1 s \(only the final state was kept.*\) for robots \[1, 3\]"):
        wmrdyn.simulate_batch(body, duration=1, dt=0.01, velocity=XI0, tau=TAU0, backend=backend, save_every=0)


def test_a_state_that_blows_up_is_reported_at_the_first_bad_sample():
    # explicit Euler on the body-frame state with a huge step blows up within a few steps
    with pytest.raises(
        FloatingPointError, match=r"diverged: (pose|velocity|kinetic_energy) is not finite at t = (\d+) s \(finite at t = (\d+) s\)"
    ) as err:
        wmrdyn.simulate_batch(
            BODY, duration=3000.0, dt=30.0, velocity=(50.0, 50.0, 50.0), tau=(1e3, 1e3, 1e3), method="euler", coordinates="body"
        )
    t_bad = float(re.search(r"at t = (\d+) s", str(err.value)).group(1))
    assert 0 < t_bad < 3000


WHEELED_BLOWUPS = [
    lambda r, be: wmrdyn.simulate_batch(r, duration=1, dt=0.01, wheel_torques=(1e4, 1e4), backend=be),
    lambda r, be: wmrdyn.simulate(r, duration=1, dt=0.01, wheel_torques=(1e4, 1e4), backend=be),
    lambda r, be: wmrdyn.simulate(r, duration=1, dt=0.01, wheel_torques=lambda t, p, v: np.array([1e4, 1e4])),
    lambda r, be: wmrdyn.simulate(r, duration=1, dt=0.01, wheel_torques=(1e4, 1e4), save_every=3, backend=be),
]


@pytest.mark.parametrize("run", WHEELED_BLOWUPS)
@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("make", [lambda b: wmrdyn.DifferentialDrive(b, 0.05, 0.2), lambda b: wmrdyn.CarLike(b, 0.05, 0.5, 0.2)])
def test_wheeled_paths_report_divergence(run, backend, make):
    robot = make(wmrdyn.RigidBody(1e-300, 1e-300))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(
            FloatingPointError, match=r"^the simulation diverged: \w+ is not finite at t = 0\.0\d s \(finite at t = 0\.0\d s\)"
        ) as err:
            run(robot, backend)
    assert "robots" not in one_line(err)


def test_a_wheeled_batch_names_the_robots():
    robot = wmrdyn.DifferentialDrive(wmrdyn.RigidBody([8.0, 1e-300], [0.25, 1e-300]), 0.05, 0.2)
    with pytest.raises(FloatingPointError, match=r"for robots \[1\]"):
        wmrdyn.simulate_batch(robot, duration=1, dt=0.01, wheel_torques=(1e4, 1e4))


# -- 5. huge wheel parameters name the parameter, at construction ---------------------------------------


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: diff_drive(half_track=1e308), r"^half_track: 1e\+308 is too large: .* overflows float64 for wheel 0 \(left\)$"),
        (lambda: diff_drive(wheel_radius=1e308), r"^wheel_radius: 1e\+308 is too large: "),
        (lambda: diff_drive(wheel_radius=1e-300), r"^wheel_radius: 1e-300 is too small: .*spin inertia"),
        (lambda: diff_drive(wheel_radius=5e-324, wheel_spin_inertia=0.0), r"^wheel_radius: 5e-324 is too small: the wheel-rate row"),
        (lambda: diff_drive(half_track=1e150, wheel_mass=1e10), r"^half_track: 1e\+150 is too large: the wheel's yaw inertia"),
        (lambda: diff_drive(wheel_mass=1e307, half_track=1e2), r"^wheel_mass: 1e\+307 is too large: the wheel's yaw inertia"),
        (lambda: wmrdyn.Mecanum(chassis(), 0.05, 0.2, 1e200), r"^half_width: 1e\+200 is too large"),
        (lambda: wmrdyn.Omni3(chassis(), 0.05, 1e200), r"^radius: 1e\+200 is too large"),
        (lambda: wmrdyn.CarLike(chassis(), 0.05, 1e200, 0.2), r"^wheelbase: 1e\+200 is too large"),
        (
            lambda: wmrdyn.WheeledRobot(chassis(), [wmrdyn.FixedWheel((0, 1e200), 0, 0.05), wmrdyn.FixedWheel((0, -1), 0, 0.05)]),
            r"^wheels\[0\]\.position\[1\]: 1e\+200 is too large",
        ),
        (
            lambda: wmrdyn.WheeledRobot(chassis(), [wmrdyn.FixedWheel((0, 1), 0, 0.05), wmrdyn.CastorWheel((1, 0), 0, 0.05, 1e-320)]),
            r"^wheels\[1\]\.offset: 1e-320 is too small",
        ),
        (lambda: diff_drive(wmrdyn.RigidBody(1e308, 1.0, (1e10, 0.0))), r"^chassis, wheels: .*overflows float64"),
    ],
)
def test_wheel_parameters_whose_derived_quantities_overflow_are_named(make, message):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(ValueError, match=message) as err:
            make()
    one_line(err)


def test_ordinary_wheel_parameters_still_build():
    assert diff_drive(half_track=1e100, wheel_mass=0.0, wheel_spin_inertia=0.0).half_track == 1e100
    assert diff_drive(wheel_radius=1e-100, wheel_spin_inertia=0.0).wheel_radius == 1e-100


# -- 6. strings, bools, dates, objects and complex values are not numbers -------------------------------

NOT_NUMBERS = [
    "12",
    b"1",
    True,
    np.bool_(False),
    np.datetime64("2020-01-01"),
    datetime.datetime(2020, 1, 1),
    np.timedelta64(1, "s"),
    np.array(["1", "2", "3"]),
    np.array([1.0, 2.0, 3.0], dtype=object),
    np.array([1 + 2j, 0, 0]),
    1 + 0j,
    None,
    [True, 0, 0],
    [1, "2", 3],
    [[0, 0, 0], [False, 0, 0]],
]


def _none_is_default(call):
    """Mark an entry point whose argument takes None as its default (simulate's tau=None)."""
    call.none_is_default = True
    return call


def _entry_points():
    dd, tab = diff_drive(), TABLE
    yield "mass", lambda x: wmrdyn.RigidBody(mass=x, inertia=1.0)
    yield "centroid", lambda x: wmrdyn.RigidBody(1.0, 1.0, centroid=x)
    yield "xi", lambda x: BODY.forward_dynamics(xi=x, tau=(0, 0, 0))
    yield "tau", lambda x: BODY.forward_dynamics(xi=(0, 0, 0), tau=x)
    yield "xi", lambda x: BODY.kinetic_energy(x)
    yield "psi", lambda x: wmrdyn.body_to_world(x)
    yield "velocity", lambda x: wmrdyn.simulate(BODY, duration=1, dt=0.1, velocity=x)
    yield "tau", _none_is_default(lambda x: wmrdyn.simulate(BODY, duration=1, dt=0.1, tau=x))
    yield "tau", lambda x: wmrdyn.simulate(BODY, duration=1, dt=0.1, tau=lambda t, p, v: x)  # what a callable returns
    yield "duration", lambda x: wmrdyn.simulate(BODY, duration=x, dt=0.1)
    yield "dt", lambda x: wmrdyn.simulate_batch(BODY, duration=1, dt=x)
    yield "pose", lambda x: wmrdyn.simulate_batch(BODY, duration=1, dt=0.1, pose=x)
    yield "tau times", lambda x: InputTable(x, [[0, 0, 0]] * 3)
    yield "t", lambda x: tab.sample(x)
    yield "wheel_radius", lambda x: wmrdyn.DifferentialDrive(chassis(), x, 0.2)
    yield "wheel_mass", lambda x: wmrdyn.DifferentialDrive(chassis(), 0.05, 0.2, wheel_mass=x)
    yield "radius", lambda x: wmrdyn.FixedWheel((0, 0.1), 0.0, x)
    yield "wheel_torques", lambda x: dd.forward_dynamics((1, 0, 0), x)
    yield "wheel_torques", lambda x: wmrdyn.simulate(dd, duration=1, dt=0.1, wheel_torques=x)
    yield "s", lambda x: wmrdyn.IndependentSteering(3).angles(x)
    yield "s", lambda x: wmrdyn.AckermannSteering(0.5, 0.2).angles(x)
    yield "rtol", lambda x: wmrdyn.simulate(BODY, duration=1, dt=0.1, method="rk45", rtol=x)
    yield "nu", lambda x: wmrdyn.SpatialRigidBody(1.0, np.eye(3)).kinetic_energy(x)


ENTRY_POINTS = list(_entry_points())


@pytest.mark.parametrize("value", NOT_NUMBERS, ids=[f"{type(v).__name__}:{str(v)[:12]}" for v in NOT_NUMBERS])
def test_what_is_not_a_number_is_a_type_error_naming_the_argument(value):
    for name, call in ENTRY_POINTS:
        if value is None and (name in ("wheel_torques", "rtol") or getattr(call, "none_is_default", False)):  # None: the default
            continue
        with pytest.raises(TypeError, match=rf"^{name}\b") as err:
            call(value)
        assert isinstance(err.value, ArgumentTypeError) and isinstance(err.value, ValueError)  # caught as either
        one_line(err)


def test_integer_and_float_arrays_are_still_numbers():
    for value in (12, np.int32(12), np.uint8(12), 12.0, np.float32(12.0), np.array(12, dtype=np.int64)):
        assert float(wmrdyn.RigidBody(mass=value, inertia=1).mass) == 12.0
    np.testing.assert_array_equal(wmrdyn.RigidBody([1, 2], 1).mass, [1.0, 2.0])


def test_a_complex_input_no_longer_loses_its_imaginary_part_silently():
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no ComplexWarning either
        with pytest.raises(TypeError, match=r"^tau: .*complex"):
            wmrdyn.simulate(BODY, duration=1, dt=0.1, tau=np.array([1 + 2j, 0, 0]))


def test_a_long_value_is_shown_short():
    with pytest.raises(TypeError) as err:
        wmrdyn.simulate_batch(BODY, duration=1, dt=0.1, pose=np.full((100_000, 3), "x"))
    assert len(one_line(err)) < 250


# -- 7. overflow inside the dynamics raises, never returns NaN, never warns -----------------------------

full_range = dict(allow_nan=False, allow_infinity=False)
positive = st.floats(min_value=5e-324, max_value=1.7976931348623157e308, **full_range)
anything = st.floats(**full_range)
triples = st.tuples(anything, anything, anything)


def _finite_or_floating_point_error(call):
    try:
        out = call()
    except FloatingPointError as exc:
        assert "\n" not in str(exc)
        return
    parts = out if isinstance(out, tuple) else (out,)
    for part in parts:
        assert np.all(np.isfinite(part)), out


@settings(max_examples=150, deadline=None)
@given(m=positive, inertia=positive, centroid=st.tuples(anything, anything), xi=triples, tau=triples, psi=anything)
def test_rigid_body_dynamics_over_the_full_float_range(m, inertia, centroid, xi, tau, psi):
    body = wmrdyn.RigidBody(m, inertia, centroid)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for call in (
            lambda: body.forward_dynamics(xi, tau),
            lambda: body.inverse_dynamics(xi, tau),
            lambda: body.nonlinear_forces(xi),
            lambda: body.kinetic_energy(xi),
            lambda: body.momentum(xi),
            lambda: body.power(xi, tau),
            lambda: body.solve_inertia(tau),
            lambda: body.inertia_matrix(),
            lambda: body.coriolis_matrix(xi),
            lambda: body.centroid_acceleration(xi, tau),
            lambda: body.centroid_acceleration_terms(xi, tau),
            lambda: body.inertial_mass_matrix(psi),
            lambda: body.inertial_coriolis_matrix(psi, xi[2]),
            lambda: body.inertial_forward_dynamics((0.0, 0.0, psi), xi, tau),
        ):
            _finite_or_floating_point_error(call)


@settings(max_examples=100, deadline=None)
@given(m=positive, inertia=positive, R=positive, L=positive, spin=st.floats(0, 1e300), xi=triples, w=st.tuples(anything, anything))
def test_wheeled_dynamics_over_the_full_float_range(m, inertia, R, L, spin, xi, w):
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            robot = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(m, inertia, (0.1, 0.0)), R, L, wheel_mass=0.5, wheel_spin_inertia=spin)
        except ValueError as exc:  # refused at construction, naming the parameter
            assert str(exc).split(":")[0] in ("wheel_radius", "half_track", "wheel_mass", "wheel_spin_inertia", "chassis, wheels")
            return
        for call in (
            lambda: robot.forward_dynamics(xi, w),
            lambda: robot.constraint_forces(xi, w),
            lambda: robot.kinetic_energy(xi),
            lambda: robot.wheel_rates(xi),
            lambda: robot.nonlinear_forces(xi),
        ):
            _finite_or_floating_point_error(call)


def test_an_overflow_names_the_function_and_the_arguments():
    with pytest.raises(
        FloatingPointError,
        match=r"^forward_dynamics: the result overflows float64 .* xi = \[1e\+300, 1e\+300, 1e\+300\], tau = \[0, 0, 0\] of RigidBody",
    ) as err:
        wmrdyn.RigidBody(1e10, 1.0, (1.0, 1.0)).forward_dynamics([1e300] * 3, [0, 0, 0])
    one_line(err)
    with pytest.raises(FloatingPointError, match=r"^kinetic_energy: "):
        wmrdyn.RigidBody(1e10, 1.0).kinetic_energy([1e300, 0, 0])
    with pytest.raises(FloatingPointError, match=r"^forward_dynamics: .*DifferentialDrive"):
        diff_drive().forward_dynamics((1e300, 0, 1e300), (0, 0))


# -- 8. table inputs are evaluated chunk by chunk -----------------------------------------------------


def _peak(run, duration) -> float:
    """The most memory that ``run(duration)`` allocates [B] (NumPy's arrays included)."""
    run(0.05)  # warm-up: Numba compiles outside the measurement
    tracemalloc.start()
    try:
        run(duration)
        return tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()


@pytest.mark.skipif(not HAVE_NUMBA, reason="2e6 steps take minutes on the NumPy path")
def test_a_long_run_under_a_table_keeps_its_memory_flat():
    # 2e6 steps: sampling the table over every step took 176 MB (rigid) and 208 MB (wheeled)
    rigid = _peak(lambda d: wmrdyn.simulate_batch(wmrdyn.RigidBody(12, 0.7), duration=d, dt=1e-3, tau=TABLE, save_every=0), 2e3)
    torques = InputTable([0, 5, 10], [[1, 1], [0.5, -0.5], [0, 0]], name="wheel_torques")
    wheeled = _peak(lambda d: wmrdyn.simulate_batch(diff_drive(), duration=d, dt=1e-3, wheel_torques=torques, save_every=0), 2e3)
    assert rigid < 16e6 and wheeled < 16e6, (rigid, wheeled)


def test_the_memory_of_a_table_input_follows_the_chunk_not_the_run(monkeypatch):
    monkeypatch.setattr(batch, "_CHUNK_TABLE_STEPS", 64)
    steer = InputTable([0, 10], [[0.1], [-0.1]], name="steering_rates")
    be = BACKENDS[-1]
    runs = [  # the tables of the whole run took 1.7 MB and 2.3 MB
        (lambda d: wmrdyn.simulate_batch(wmrdyn.RigidBody(12, 0.7), duration=d, dt=1e-3, tau=TABLE, save_every=0, backend=be), 20, 0.3e6),
        (lambda d: wmrdyn.simulate_batch(diff_drive(), duration=d, dt=1e-3, tau=TABLE, save_every=0, backend=be), 20, 0.3e6),
    ]
    for run, duration, most in runs:
        assert _peak(run, duration) < most
    # a steered robot (the constrained model) asks for its inputs 64 steps at a time too
    asked = []
    nodes = RunInput.nodes
    monkeypatch.setattr(RunInput, "nodes", lambda self, k0, n: asked.append(n) or nodes(self, k0, n))
    wmrdyn.simulate_batch(car(), duration=1, dt=1e-3, tau=TABLE, steering_rates=steer, save_every=0)
    assert max(asked) == 64 and sum(asked) == 3 * 1000


def _old_rigid_run(body, duration, dt, table, method, coords, backend):
    """The run as it was: the table sampled at every step time and half step, then one kernel call."""
    t = time_grid(duration, dt)
    nodes = np.ascontiguousarray(table.sample(t)[:, None, :])
    mids = np.ascontiguousarray(table.sample(t[:-1] + 0.5 * np.diff(t))[:, None, :])
    m, I, xb, yb = float(body.mass), float(body.inertia), float(body.x_bc), float(body.y_bc)
    params = np.array([[m, 1.0 / m, 1.0 / I, xb, yb, I]])  # the rigid body's row (wmrdyn.model.body_dynamics)
    y = body_dynamics.centroidal_state(xb, yb, 0.0, 0.0, 0.0, *XI0) if coords == "centroidal" else (0.0, 0.0, 0.0, *XI0)
    state = np.array([y], dtype=float)
    n = len(t) - 1
    out = np.empty((1, n + 1, 7))  # x, y, psi, u, v, r, T
    dyn = body.dynamics(coords)
    args = (params, state, np.zeros_like(state), nodes, mids, method, n, dt, duration - (n - 1) * dt, 1, 1, out, 1)
    if backend == "numba":
        kernels.compiled(dyn)(*args, 0, dt, np.zeros(args[1].shape[0]))
    else:
        kernels.advance_numpy(dyn, *args, k0=0, dt=dt)
    return out[0, 1:, 0:3], out[0, 1:, 3:6], out[0, 1:, 6]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("method, coordinates", [("rk4", "centroidal"), ("rk4", "body"), ("euler", "body")])
def test_chunked_tables_give_the_numbers_of_the_whole_table_to_the_bit(monkeypatch, backend, method, coordinates):
    monkeypatch.setattr(batch, "_CHUNK_TABLE_STEPS", 37)
    run = wmrdyn.simulate_batch(
        BODY, duration=12.3, dt=1e-2, velocity=XI0, tau=TABLE, method=method, coordinates=coordinates, backend=backend
    )
    old = _old_rigid_run(BODY, 12.3, 1e-2, TABLE, kernels.METHODS[method], coordinates, backend)
    for new, ref in zip((run.pose[0, 1:], run.velocity[0, 1:], run.kinetic_energy[0, 1:]), old):
        np.testing.assert_array_equal(new, ref)
    np.testing.assert_array_equal(run.tau[0], TABLE.sample(run.t))  # tau at the saved times


@pytest.mark.parametrize("save_every", [0, 1, 5, 100, 1000])
def test_chunk_sizes_do_not_change_wheeled_runs(monkeypatch, save_every):
    torques = InputTable([0, 1, 3], [[1, 1], [0.5, -0.5], [0, 0]], name="wheel_torques")
    steer = InputTable([0, 3], [[0.1], [-0.1]], name="steering_rates")
    runs = {
        "dd": lambda: wmrdyn.simulate_batch(diff_drive(), duration=3.05, dt=1e-2, wheel_torques=torques, tau=TABLE, velocity=(0.5, 0, 0.2),
                                            save_every=save_every, backend=BACKENDS[-1]),
        "car": lambda: wmrdyn.simulate_batch(car(), duration=3.05, dt=1e-2, wheel_torques=torques, steering_rates=steer, save_every=save_every),
    }  # fmt: skip
    whole = {k: run() for k, run in runs.items()}
    for name, value in (("_CHUNK_TABLE_STEPS", 7), ("_CHUNK_ROBOT_STEPS", 11)):
        monkeypatch.setattr(batch, name, value)
    for k, run in runs.items():
        cut = run()
        for field in ("t", "pose", "velocity", "tau", "kinetic_energy"):
            np.testing.assert_array_equal(getattr(cut, field), getattr(whole[k], field))
        for field in whole[k].extra:
            np.testing.assert_array_equal(cut.extra[field], whole[k].extra[field])


@pytest.mark.parametrize("save_every", [1, 3, 64, 65, 200, 10**6])
@pytest.mark.parametrize("backend", BACKENDS)
def test_save_periods_longer_than_a_chunk_give_the_same_samples(monkeypatch, save_every, backend):
    full = wmrdyn.simulate_batch(BODY, duration=5.0, dt=1e-2, velocity=XI0, tau=TABLE, backend=backend)
    monkeypatch.setattr(batch, "_CHUNK_TABLE_STEPS", 64)
    cut = wmrdyn.simulate_batch(BODY, duration=5.0, dt=1e-2, velocity=XI0, tau=TABLE, backend=backend, save_every=save_every)
    index = _saved_steps(500, save_every)
    np.testing.assert_array_equal(cut.t, full.t[index])
    for field in ("pose", "velocity", "tau", "kinetic_energy"):
        np.testing.assert_array_equal(getattr(cut, field), getattr(full, field)[:, index])


# -- 9. callbacks get copies ----------------------------------------------------------------------------


def _vandal(size):
    def fn(t, pose, velocity):
        pose[:] = 99.0
        velocity[:] = 99.0
        return np.zeros(size)

    return fn


def _polite(size):
    return lambda t, pose, velocity: np.zeros(size)


@pytest.mark.parametrize("method", ["rk4", "euler", "rk45"])
@pytest.mark.parametrize("coordinates", ["centroidal", "body"])
def test_a_callable_that_writes_into_its_arguments_changes_nothing(method, coordinates):
    kw = dict(duration=1.0, dt=0.05, velocity=XI0, method=method, coordinates=coordinates)
    vandalized = wmrdyn.simulate(BODY, tau=_vandal(3), **kw)
    free = wmrdyn.simulate(BODY, tau=_polite(3), **kw)
    for field in ("pose", "velocity", "tau", "kinetic_energy"):
        np.testing.assert_array_equal(getattr(vandalized, field), getattr(free, field))
    assert np.all(vandalized.pose != 99.0)


@pytest.mark.parametrize("method", ["rk4", "rk45"])
def test_wheeled_callables_get_copies_too(method):
    dd, cl = diff_drive(), car()
    for robot, kw in ((dd, dict(wheel_torques=_vandal(2))), (cl, dict(wheel_torques=_vandal(2), steering_rates=_vandal(1)))):
        polite = {k: _polite(2 if k == "wheel_torques" else 1) for k in kw}
        runs = [wmrdyn.simulate(robot, duration=1.0, dt=0.05, velocity=(0.5, 0, 0), method=method, **args) for args in (kw, polite)]
        for field in ("pose", "velocity", "tau", "kinetic_energy"):
            np.testing.assert_array_equal(getattr(runs[0], field), getattr(runs[1], field))
        for name in runs[1].extra:
            np.testing.assert_array_equal(runs[0].extra[name], runs[1].extra[name])


# -- 10. simulate's save_every ------------------------------------------------------------------------


def _decimated(full, index):
    return {f: getattr(full, f)[index] for f in ("t", "pose", "velocity", "tau", "kinetic_energy")} | {
        f"extra/{k}": v[index] for k, v in full.extra.items()
    }


def _fields(traj):
    return {f: getattr(traj, f) for f in ("t", "pose", "velocity", "tau", "kinetic_energy")} | {
        f"extra/{k}": v for k, v in traj.extra.items()
    }


SAVE_CASES = {
    "kernels": lambda **kw: wmrdyn.simulate(BODY, velocity=XI0, tau=TABLE, **kw),
    "python": lambda **kw: wmrdyn.simulate(BODY, velocity=XI0, tau=lambda t, p, v: np.array([np.sin(t), 0.0, 0.1]), **kw),
    "euler": lambda **kw: wmrdyn.simulate(BODY, velocity=XI0, tau=TAU0, method=wmrdyn.Euler(), **kw),
    "wheeled kernels": lambda **kw: wmrdyn.simulate(diff_drive(), velocity=(0.5, 0, 0.2), wheel_torques=(0.3, 0.1), **kw),
    "wheeled steered": lambda **kw: wmrdyn.simulate(car(), velocity=(0.5, 0, 0), wheel_torques=(0.3, 0.3), steering_rates=(0.2,), **kw),
}


@pytest.mark.parametrize("case", sorted(SAVE_CASES))
@pytest.mark.parametrize("save_every", [1, 4, 7, 1000])
def test_simulate_save_every_keeps_every_nth_step_and_the_last(case, save_every):
    run = SAVE_CASES[case]
    full = run(duration=2.05, dt=0.01)
    cut = run(duration=2.05, dt=0.01, save_every=save_every)
    index = _saved_steps(len(full.t) - 1, save_every)
    assert cut.t[0] == 0.0 and cut.t[-1] == 2.05
    got, want = _fields(cut), _decimated(full, index)
    assert got.keys() == want.keys()
    for name in want:
        np.testing.assert_array_equal(got[name], want[name], err_msg=name)


def test_rk45_is_sampled_at_the_saved_times():
    full = wmrdyn.simulate(BODY, duration=2.0, dt=0.01, velocity=XI0, tau=TAU0, method="rk45")
    cut = wmrdyn.simulate(BODY, duration=2.0, dt=0.01, velocity=XI0, tau=TAU0, method="rk45", save_every=10)
    np.testing.assert_array_equal(cut.t, full.t[::10])
    np.testing.assert_allclose(cut.pose, full.pose[::10], rtol=1e-12, atol=1e-12)


def test_simulate_save_every_must_be_at_least_one():
    with pytest.raises(ValueError, match=r"^save_every: expected an integer from 1 to 2\*\*53, got 0$"):
        wmrdyn.simulate(BODY, duration=1, dt=0.1, save_every=0)


# -- 11. short summaries ------------------------------------------------------------------------------


def test_trajectories_print_a_short_summary(capsys):
    traj = wmrdyn.simulate(BODY, duration=100.0, dt=1e-3, velocity=XI0, tau=TAU0)  # 1e5 samples, 5 MB of arrays
    print(traj)
    text = capsys.readouterr().out.strip()
    assert text == repr(traj) == str(traj)
    assert text.startswith("Trajectory(100001 samples, t = 0 .. 100 s, dt = 0.001 s, final pose (")
    assert "final velocity (" in text and text.endswith("extra: none)") and len(text) < 300 and "\n" not in text
    wheeled = wmrdyn.simulate(diff_drive(), duration=1.0, dt=0.01, wheel_torques=(0.1, 0.1))
    assert "extra: wheel_torques, wheel_rates, constraint_forces" in repr(wheeled)


def test_batches_print_a_short_summary():
    N = 1000
    run = wmrdyn.simulate_batch(wmrdyn.RigidBody(np.linspace(1, 2, N), 0.7), duration=1.0, dt=1e-3, velocity=XI0, tau=TAU0)
    text = repr(run)
    assert text.startswith("BatchTrajectory(1000 robots, 1001 samples, t = 0 .. 1 s, dt = 0.001 s, final pose of robot 0 (")
    assert "final poses from (" in text and text.endswith("extra: none)") and len(text) < 400 and "\n" not in text
    one = repr(wmrdyn.simulate_batch(diff_drive(), duration=0.1, dt=0.01, save_every=0))
    assert one.startswith("BatchTrajectory(1 robot, 1 sample, t = 0.1 .. 0.1 s, final pose (") and "wheel_rates" in one


# -- 12. the progress bar's label ---------------------------------------------------------------------


def test_the_progress_label_counts_robots_in_the_singular_too(monkeypatch):
    labels = []

    class Recorder:
        def __init__(self, total, enabled=None, *, label="simulating", **kw):
            labels.append(label)

        def update(self, done):
            pass

        def close(self):
            pass

    monkeypatch.setattr(batch, "Progress", Recorder)
    wmrdyn.simulate_batch(BODY, duration=0.1, dt=0.01)
    wmrdyn.simulate_batch(wmrdyn.RigidBody([1.0, 2.0], 1.0), duration=0.1, dt=0.01)
    wmrdyn.simulate_batch(diff_drive(), duration=0.1, dt=0.01)
    wmrdyn.simulate_batch(car(), duration=0.1, dt=0.01)
    assert labels == ["simulating 1 robot", "simulating 2 robots", "simulating 1 robot", "simulating 1 robot"]


# -- 13. the no-slip message of an inadmissible initial velocity --------------------------------------


@pytest.mark.parametrize("run", [wmrdyn.simulate, wmrdyn.simulate_batch])
def test_an_inadmissible_velocity_names_the_wheels_and_the_nearest_admissible_one(run):
    with pytest.raises(ValueError) as err:
        run(diff_drive(), duration=1.0, dt=0.1, velocity=(0.5, 0.1, 0.2))
    text = one_line(err)
    assert text == (
        "velocity: (0.5, 0.1, 0.2) breaks the no-slip constraints of wheel 0 (left), wheel 1 (right): no-slip rows "
        "n . v_p = 0.1, 0.1 m/s, expected 0 (the wheels would slide sideways); the nearest admissible velocity is [0.5, 0.0, 0.2]"
    )
    assert "robot" not in text


def test_an_inadmissible_velocity_of_a_car_names_its_wheels():
    with pytest.raises(ValueError, match=r"^velocity: \(0\.5, 0, 0\) breaks the no-slip constraints of wheel 2 \(front_left\), wheel 3 \(front_right\): "
                                         r".*nearest admissible velocity is \[0\.361597, 0\.0, 0\.22371\]$"):  # fmt: skip
        wmrdyn.simulate(car(), duration=1.0, dt=0.1, velocity=(0.5, 0.0, 0.0), steering=(0.3,))


def test_in_a_batch_the_message_names_the_first_robot_that_breaks_them():
    robots = diff_drive(wmrdyn.RigidBody([8.0, 8.0, 8.0], 0.25))
    with pytest.raises(ValueError) as err:
        wmrdyn.simulate_batch(robots, duration=1.0, dt=0.1, velocity=[(0.5, 0.0, 0.2), (0.5, 0.1, 0.2), (0.0, 0.3, 0.0)])
    text = one_line(err)
    assert text.startswith(
        "velocity: robot 1's initial velocity (0.5, 0.1, 0.2) breaks the no-slip constraints of wheel 0 (left), wheel 1 (right)"
    )
    assert text.endswith("the nearest admissible velocity is [0.5, 0.0, 0.2] (2 of the 3 robots break it: [1, 2])")


# -- found by an audit after the first round --------------------------------------------------------


def test_a_stiff_rk45_run_stops_with_one_line_instead_of_running_for_hours():
    body = wmrdyn.RigidBody(1e-12, 1e-12, (0.15, -0.08))
    with pytest.raises(RuntimeError, match=r"rk45 stopped at t = .* evaluations .*too stiff.*radau.*rk4") as exc:
        wmrdyn.simulate(body, duration=10.0, dt=1e-3, velocity=(0.8, -0.3, 2.0), tau=(1e12, 0.0, 1e12), method="rk45")
    assert "\n" not in str(exc.value)


def test_rk45_on_an_ordinary_run_keeps_well_inside_its_budget():
    traj = wmrdyn.simulate(wmrdyn.RigidBody(12.0, 0.7, (0.15, -0.08)), duration=10.0, dt=1e-3,
                           velocity=(0.8, -0.3, 2.0), tau=(1.0, 0.0, 0.2), method="rk45")  # fmt: skip
    assert len(traj) == 10001 and np.all(np.isfinite(traj.pose))


def test_an_object_array_of_python_ints_is_numbers_and_of_anything_else_a_type_error():
    body = wmrdyn.RigidBody(mass=np.array([1, 2], dtype=object), inertia=1.0)
    np.testing.assert_array_equal(body.mass, [1.0, 2.0])
    xi_dot = wmrdyn.RigidBody(12.0, 0.7).forward_dynamics(np.array([1, 2, 3], dtype=object), [1, 0, 0])
    assert xi_dot.shape == (3,)
    with pytest.raises(TypeError, match="^mass: expected a number"):
        wmrdyn.RigidBody(mass=np.array([None, 2], dtype=object), inertia=1.0)


def test_a_final_state_only_divergence_says_it_does_not_know_when():
    bodies = wmrdyn.RigidBody([5e-324, 12.0], [5e-324, 1.0])
    with pytest.raises(
        FloatingPointError, match=r"not finite by t = 1 s \(only the final state was kept: save_every > 0 shows when\) for robots \[0\]"
    ):
        wmrdyn.simulate_batch(bodies, duration=1.0, dt=1e-2, tau=(1.0, 0.0, 0.0), save_every=0)
    with pytest.raises(FloatingPointError, match=r"at t = 0.01 s \(finite at t = 0 s\)"):
        wmrdyn.simulate_batch(bodies, duration=1.0, dt=1e-2, tau=(1.0, 0.0, 0.0), save_every=1)


def test_writing_into_a_missing_folder_names_the_file_not_its_temporary(tmp_path):
    traj = wmrdyn.simulate(wmrdyn.RigidBody(12.0, 0.7), duration=0.01, dt=1e-3)
    target = tmp_path / "missing" / "a.csv"
    with pytest.raises(FileNotFoundError) as exc:
        traj.to_csv(target)
    assert exc.value.filename == str(target)


def test_a_chassis_whose_own_mass_matrix_overflows_is_refused_at_construction():
    # found by the full-range hypothesis test: D of the chassis alone overflows (m x_bc^2 + I near 1.8e308)
    with pytest.raises(ValueError, match=r"^chassis, wheels: the robot's mass matrix D_w .* overflows float64"):
        wmrdyn.DifferentialDrive(wmrdyn.RigidBody(4.152591894820322e307, 1.7935405429674955e308, (0.1, 0.0)), 1.0, 1.0,
                                 wheel_mass=0.5, wheel_spin_inertia=0.0)  # fmt: skip


def test_the_divergence_message_tells_the_two_times_apart():
    # at dt = 5e-3 s and t ~ 1443.74 s, six digits print both times the same
    from wmrdyn._validate import _distinct_numbers

    assert _distinct_numbers(1443.745, 1443.74) == ("1443.745", "1443.74")
    assert _distinct_numbers(0.01, 0.0) == ("0.01", "0")
