"""Hostile tyre and ground parameters (issue 20): bounded like the robot's, no NumPy warning on any path,
a divergence that a parameter causes blamed on it, and shapes that do not broadcast named.

- ``[ground]`` values and the tyre laws' constructors take the scenario's limits (finite, at most 1e12 in
  magnitude, the positive coefficients at least 1e-12), as do ``cg_height`` and ``gravity`` in the API;
- the issue's reproductions (``slip_speed = 5e-324``, ``B = 5e-324``, ``D = 1e12``, a linear stiffness of
  1e6 under RK4) on the CLI and the API: a one-line refusal naming the field, or a divergence that names
  the stiff parameter and suggests ros2 or a smaller value, and never a warning or a traceback on stderr;
- ``LinearTyre.forces``, ``MagicFormula.__call__`` and ``lateral_curve`` name the argument whose shape does
  not broadcast.

Runs are short and on the NumPy twin (``backend="numpy"``), so that nothing compiles.
"""

from __future__ import annotations

import os
import re
import subprocess
import sys
import tomllib
import warnings
from pathlib import Path

import numpy as np
import pytest

import wmrdyn
from wmrdyn.engine.simulate import divergence_advice
from wmrdyn.io.scenario import ScenarioError, parse_scenario
from wmrdyn.wheeled import slip_dynamics as sl
from wmrdyn.wheeled.tyres import Coulomb, LinearTyre, MagicFormula

SRC = Path(__file__).resolve().parents[1] / "src"
CHASSIS = wmrdyn.RigidBody(mass=10.0, inertia=0.5)

SCENARIO = """
[robot]
type = "differential-drive"
mass = 10.0
inertia = 0.5
centroid = [0.0, 0.0]
wheel_radius = 0.06
half_track = 0.2
wheel_spin_inertia = 0.002

[ground]
{ground}

[input]
wheel_torques = [0.3, 0.2]

[simulation]
duration = 0.05
dt = 1e-3
{simulation}
"""

SKID = """
[robot]
type = "skid-steer"
mass = 20.0
inertia = 1.0
centroid = [0.0, 0.0]
wheel_radius = 0.1
half_length = 0.25
half_track = 0.3
wheel_mass = 0.5
wheel_spin_inertia = 0.01
cg_height = 0.15

[ground]
{ground}

[input]
wheel_torques = [3.0, 3.0]

[simulation]
duration = 0.01
dt = 1e-3
{simulation}
"""

LINEAR = 'model = "linear"\nlongitudinal_stiffness = 12.0\ncornering_stiffness = 9.0'
MAGIC = 'model = "magic-formula"\nB = 10.0\nC = 1.9\nD = 1.0\nE = 0.97'
COULOMB = 'model = "coulomb"\nfriction = 0.7'


def scenario_text(ground: str, simulation: str = "", robot: str = "differential-drive") -> str:
    return (SKID if robot == "skid-steer" else SCENARIO).format(ground=ground, simulation=simulation)


def parse(ground: str, simulation: str = "", robot: str = ""):
    text = scenario_text(ground, simulation).replace("wheel_spin_inertia = 0.002", "wheel_spin_inertia = 0.002\n" + robot)
    return parse_scenario(tomllib.loads(text))


def run_cli(tmp_path, text: str):
    path = tmp_path / "s.toml"
    path.write_text(text)
    env = {**os.environ, "PYTHONPATH": str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", ""), "WMRDYN_BACKGROUND_COMPILE": "0"}
    proc = subprocess.run([sys.executable, "-m", "wmrdyn", "simulate", str(path), "--out", str(tmp_path / "o"), "--no-plot"],
                          capture_output=True, text=True, env=env, timeout=120)  # fmt: skip
    return proc, path


def quiet_line(stderr: str) -> str:
    """The one line on stderr, which holds no warning and no traceback."""
    assert "Traceback" not in stderr and "Warning" not in stderr and "warning" not in stderr.lower(), stderr
    lines = stderr.strip().splitlines()
    assert len(lines) == 1, stderr
    return lines[0]


def diff_drive(law, **options):
    return wmrdyn.DifferentialDrive(CHASSIS, 0.06, 0.2, wheel_spin_inertia=0.002, ground=law, **options)


def skid_steer(law):  # SKID's robot
    chassis = wmrdyn.RigidBody(mass=20.0, inertia=1.0)
    return wmrdyn.SkidSteer(chassis, 0.1, 0.25, 0.3, wheel_mass=0.5, wheel_spin_inertia=0.01, cg_height=0.15, ground=law)


# -- bounds: the API ------------------------------------------------------------------------------------

SUPPORT = [
    (dict(cg_height=1e308), r"^cg_height: expected a value of magnitude at most 1e\+12 \[m\], got 1e\+308$"),
    (dict(cg_height=-1.0), r"^cg_height: expected one number >= 0 \[m\], got -1"),
    (dict(gravity=1e308), r"^gravity: expected a value from 1e-12 to 1e\+12 \[m/s\^2\], got 1e\+308$"),
    (dict(gravity=5e-324), r"^gravity: expected a value from 1e-12 to 1e\+12 \[m/s\^2\], got 5e-324$"),
]


@pytest.mark.parametrize("options, message", SUPPORT, ids=[next(iter(o)) + "=" + repr(next(iter(o.values()))) for o, _ in SUPPORT])
def test_the_presets_bound_cg_height_and_gravity(options, message):
    presets = [
        lambda **g: wmrdyn.SkidSteer(CHASSIS, 0.05, 0.2, 0.15, wheel_spin_inertia=0.002, ground=LinearTyre(12.0, 9.0), **g),
        lambda **g: wmrdyn.DifferentialDrive(CHASSIS, 0.06, 0.2, wheel_spin_inertia=0.002, ground=LinearTyre(12.0, 9.0), **g),
        lambda **g: wmrdyn.CarLike(CHASSIS, 0.05, 0.4, 0.15, wheel_spin_inertia=0.002, **g),  # also on ideal rolling
    ]
    for make in presets:
        with pytest.raises(ValueError, match=message):
            make(**options)


def test_the_bounds_are_inclusive():
    robot = wmrdyn.SkidSteer(
        CHASSIS, 0.05, 0.2, 0.15, wheel_spin_inertia=0.002, ground=LinearTyre(12.0, 9.0), cg_height=1e12, gravity=1e-12
    )
    assert robot.cg_height == 1e12 and robot.gravity == 1e-12
    assert LinearTyre(1e12, 1e-12, 1e12, min_speed=1e-12).longitudinal_stiffness == 1e12
    assert MagicFormula(1e-12, 1e-12, 1e12, -1e12, lateral=(1e12, 1.9, 1e-12, 1.0)).E == -1e12
    assert Coulomb(1e-12, 1e12).slip_speed == 1e12


LAWS = [
    (lambda: LinearTyre(1e13, 9.0), r"^longitudinal_stiffness: expected a value from 1e-12 to 1e\+12, got 10000000000000\.0$"),
    (lambda: LinearTyre(12.0, 5e-324), r"^cornering_stiffness: expected a value from 1e-12 to 1e\+12 \[1/rad\], got 5e-324$"),
    (lambda: LinearTyre(12.0, 9.0, 1e308), r"^friction: expected a value from 1e-12 to 1e\+12, got 1e\+308$"),
    (lambda: LinearTyre(12.0, 9.0, min_speed=5e-324), r"^min_speed: expected a value from 1e-12 to 1e\+12 \[m/s\], got 5e-324$"),
    (lambda: LinearTyre(12.0, [9.0, np.inf]), r"^cornering_stiffness: expected finite values"),
    (lambda: MagicFormula(5e-324, 1.9, 1.0, 0.97), r"^B: expected a value from 1e-12 to 1e\+12, got 5e-324$"),
    (lambda: MagicFormula(10.0, 5e-324, 1.0, 0.97), r"^C: expected a value from 1e-12 to 1e\+12, got 5e-324$"),
    (lambda: MagicFormula(10.0, 1.9, 1e13, 0.97), r"^D: expected a value from 1e-12 to 1e\+12, got 10000000000000\.0$"),
    (lambda: MagicFormula(10.0, 1.9, 1.0, -1e13), r"^E: expected a value of magnitude at most 1e\+12, got -10000000000000\.0$"),
    (lambda: MagicFormula(10.0, 1.9, 1.0, 0.97, lateral=(5e-324, 1.3, 0.9, -0.5)), r"^lateral B: expected a value from 1e-12"),
    (lambda: MagicFormula(10.0, 1.9, 1.0, 0.97, lateral=(8.0, 1.3, 1e300, -0.5)), r"^lateral D: expected a value from 1e-12"),
    (lambda: MagicFormula(10.0, 1.9, 1.0, 0.97, min_speed=1e-300), r"^min_speed: expected a value from 1e-12"),
    (lambda: Coulomb(0.7, slip_speed=5e-324), r"^slip_speed: expected a value from 1e-12 to 1e\+12 \[m/s\], got 5e-324$"),
    (lambda: Coulomb(1e13), r"^friction: expected a value from 1e-12 to 1e\+12, got 10000000000000\.0$"),
    (lambda: Coulomb([0.7, 5e-324]), r"^friction: expected a value from 1e-12 to 1e\+12, got \[0\.7, 4\.94066e-324\]$"),
]


@pytest.mark.parametrize("make, message", LAWS, ids=[m.split(":")[0].strip("^") + str(i) for i, (_, m) in enumerate(LAWS)])
def test_the_tyre_laws_refuse_coefficients_past_the_limits_naming_them(make, message):
    with pytest.raises(ValueError, match=message):
        make()


# -- bounds: the scenario ---------------------------------------------------------------------------------

GROUNDS = [
    (COULOMB + "\nslip_speed = 5e-324", r"^\[ground\] slip_speed: expected a number from 1e-12 to 1e\+12 \(SI units\), got 5e-324$"),
    (MAGIC.replace("B = 10.0", "B = 5e-324"), r"^\[ground\] B: expected a number from 1e-12 to 1e\+12 \(SI units\), got 5e-324$"),
    (MAGIC.replace("D = 1.0", "D = 1e13"), r"^\[ground\] D: expected a number from 1e-12 to 1e\+12 \(SI units\), got 1e\+13$"),
    (MAGIC.replace("E = 0.97", "E = -1e13"), r"^\[ground\] E: expected a number of magnitude at most 1e\+12 \(SI units\), got -1e\+13$"),
    (MAGIC + "\nlateral = [8.0, 1.3, 5e-324, -0.5]", r"^\[ground\] lateral\[2\] \(D\): expected a number from 1e-12"),
    (MAGIC + "\nlateral = [8.0, 1.3, 0.9, 1e300]", r"^\[ground\] lateral\[3\]: expected a number of magnitude at most 1e\+12"),
    (MAGIC + "\nmin_speed = 1e-300", r"^\[ground\] min_speed: expected a number from 1e-12"),
    (LINEAR.replace("= 9.0", "= 1e300"), r"^\[ground\] cornering_stiffness: expected a number from 1e-12 to 1e\+12"),
    (LINEAR + "\nfriction = 5e-324", r"^\[ground\] friction: expected a number from 1e-12"),
    (COULOMB.replace("0.7", "0.0"), r"^\[ground\] friction: expected a number > 0, got 0"),
]


@pytest.mark.parametrize("ground, message", GROUNDS, ids=[m.split(":")[0][2:].replace("\\", "") for _, m in GROUNDS])
def test_ground_values_take_the_robots_limits(ground, message):
    with pytest.raises(ScenarioError, match=message):
        parse(ground)


@pytest.mark.parametrize("robot, message", [
    ("cg_height = 1e13", r"^\[robot\] cg_height: expected a number of magnitude at most 1e\+12"),
    ("gravity = 5e-324", r"^\[robot\] gravity: expected a number from 1e-12 to 1e\+12"),
    ("gravity = 1e300", r"^\[robot\] gravity: expected a number from 1e-12 to 1e\+12"),
])  # fmt: skip
def test_the_support_values_of_a_scenario_are_bounded(robot, message):
    with pytest.raises(ScenarioError, match=message):
        parse(LINEAR, robot=robot)


def test_a_scenario_on_the_limits_is_read():
    law = parse(COULOMB.replace("0.7", "1e12") + "\nslip_speed = 1e-12").robot.ground
    assert float(law.friction) == 1e12 and float(law.slip_speed) == 1e-12
    law = parse(MAGIC.replace("B = 10.0", "B = 1e-12") + "\nlateral = [1e12, 1e-12, 1e12, -1e12]").robot.ground
    assert float(law.B) == 1e-12 and law.lateral[3] == -1e12


# -- the stable step on the limits: no warning, a number ------------------------------------------------------


@pytest.mark.parametrize("law", [Coulomb(1e12, 1e-12), MagicFormula(1e12, 1.99, 1e12, 1.0, min_speed=1e-12),
                                 LinearTyre(1e12, 1e12, min_speed=1e-12), LinearTyre(1e-12, 1e-12, min_speed=1e12)])  # fmt: skip
def test_the_stable_step_of_a_law_on_its_limits_is_a_number_without_a_warning(law):
    robot = diff_drive(law, cg_height=1e12 if law.kind == 0 else 0.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        step = sl.stable_step(robot, sl.parameters(robot))
        options = robot.dynamics(None, batch=False).options
    assert step >= 0 and not np.isnan(step)
    stiff = float(law.parameters()[..., 0]) >= 1.0
    assert step < 1e-12 if stiff else step > 1.0
    assert (options["stiffness"] is not None) == stiff


@pytest.mark.parametrize("law, parameter, change", [
    (LinearTyre(12.0, 1e6), "cornering_stiffness", "smaller"),
    (LinearTyre(1e6, 9.0), "longitudinal_stiffness", "smaller"),
    (LinearTyre(12.0, 9.0, min_speed=1e-6), "min_speed", "larger"),
    (MagicFormula(10.0, 1.9, 1e12, 0.97), "D", "smaller"),
    (MagicFormula(10.0, 1.9, 1.0, 0.97, lateral=(1e5, 1.3, 0.9, -0.5)), "lateral B", "smaller"),
    (Coulomb(0.7, 1e-9), "slip_speed", "larger"),
    (LinearTyre(12.0, 9.0), None, None),  # a tyre of a dry road: nothing out of the ordinary to name
])  # fmt: skip
def test_the_model_names_the_coefficient_that_makes_it_stiff(law, parameter, change):
    culprit = diff_drive(law).dynamics(None, batch=False).options["stiffness"]
    if parameter is None:
        assert culprit is None
    else:
        assert culprit["parameter"] == parameter and culprit["change"] == change


# -- the issue's reproductions through the CLI: one line, the field named, nothing leaked -----------------------


REPRODUCTIONS = [
    ("slip_speed", COULOMB + "\nslip_speed = 5e-324", "", "skid-steer", 2, r"\[ground\] slip_speed: expected a number from 1e-12"),
    ("B", MAGIC.replace("B = 10.0", "B = 5e-324"), "", "differential-drive", 2, r"\[ground\] B: expected a number from 1e-12"),
    # the skid-steer on a peak factor of 1e12: ROS2's matrix has a zero pivot in the first step (it divided by
    # zero under the CLI's floating-point traps, and was blamed on dt)
    (
        "D",
        MAGIC.replace("D = 1.0", "D = 1e12"),
        "",
        "skid-steer",
        1,
        r": the simulation diverged: pose is not finite at t = 0\.001 s \(finite at t = 0 s\); \[ground\] D = 1e\+12 makes the model "
        r"stiff \(a stable explicit step of \S+ s against \[simulation\] dt = 0\.001 s\), beyond what \[simulation\] method = \"ros2\" "
        r"follows here: use a smaller \[ground\] D, or a \[simulation\] dt nearer \S+ s$",
    ),
    (
        "stiffness-rk4",
        LINEAR.replace("= 9.0", "= 1e6"),
        'method = "rk4"',
        "differential-drive",
        2,
        r"\[simulation\] dt = 0\.001 s is longer than \S+ s, the stable step of an explicit method on the stiffness that "
        r"\[ground\] cornering_stiffness = 1e\+06 gives: use \[simulation\] method = \"ros2\", a \[simulation\] dt below \S+ s "
        r"or a smaller \[ground\] cornering_stiffness$",
    ),
]


@pytest.mark.parametrize("ground, simulation, robot, code, message", [r[1:] for r in REPRODUCTIONS], ids=[r[0] for r in REPRODUCTIONS])
def test_the_issues_reproductions_on_the_cli(tmp_path, ground, simulation, robot, code, message):
    proc, path = run_cli(tmp_path, scenario_text(ground, simulation, robot))
    line = quiet_line(proc.stderr)
    assert proc.returncode == code, line
    assert line.startswith(f"wmrdyn simulate: {'error' if code == 2 else 'failed'}: {path}: "), line
    assert re.search(message, line), line
    assert "may help" not in line  # the step is not blamed for what a parameter does
    assert not (tmp_path / "o" / "trajectory.csv").exists()


# -- the issue's reproductions through the API --------------------------------------------------------------


def test_a_stiff_tyre_under_rk4_is_warned_of_naming_the_stiffness():
    robot = diff_drive(LinearTyre(12.0, 1e6))
    stable = robot.dynamics(None, batch=False).options["stable_step"]
    with pytest.warns(RuntimeWarning) as caught:  # run as asked: RK4 settles on wrong, finite slips
        wmrdyn.simulate(robot, duration=0.01, dt=1e-3, wheel_torques=[0.3, 0.2], method="rk4", backend="numpy")
    (caution,) = [w.message for w in caught]
    assert str(caution) == (
        f"dt: a step of 0.001 s is longer than {stable:.3g} s, the stable step of an explicit method on the fastest mode of "
        "a wheeled robot on a tyre law (made stiff by cornering_stiffness = 1e+06); the run may give wrong (if finite) "
        "results: use a smaller dt, method='ros2' or method='radau', or a smaller cornering_stiffness")  # fmt: skip
    assert caution.diagnosis["parameter"] == "cornering_stiffness" and caution.diagnosis["stepping"] == "explicit"


def test_a_step_past_the_stable_step_that_diverges_is_blamed_with_the_stiffness(monkeypatch):
    import wmrdyn.engine.simulate as engine

    robot = diff_drive(LinearTyre(12.0, 1e6))

    check_saved = engine.check.check_saved

    def diverge(t, fields, *, batch, certified=(), hint=None):  # RK4 past its stable step whose state overflows
        pose = np.zeros((1, 3, 3))  # (as a larger torque would): the engine's own check on a pose gone to inf
        pose[0, 2, 0] = np.inf
        check_saved(np.array([0.0, 0.001, 0.002]), {"pose": pose}, batch=True, hint=hint)

    monkeypatch.setattr(engine.check, "check_saved", diverge)
    with pytest.warns(RuntimeWarning, match="made stiff by cornering_stiffness"):
        with pytest.raises(FloatingPointError) as err:
            wmrdyn.simulate(robot, duration=0.01, dt=1e-3, wheel_torques=[0.3, 0.2], method="rk4", backend="numpy")
    stable = err.value.diagnosis["stable_step"]
    assert str(err.value) == (
        "the simulation diverged: pose is not finite at t = 0.002 s (finite at t = 0.001 s); dt = 0.001 s is longer than "
        f"{stable:.3g} s, the stable step of an explicit method on the stiffness that cornering_stiffness = 1e+06 gives: "
        f"use method='ros2', a dt below {stable:.3g} s or a smaller cornering_stiffness")  # fmt: skip


def test_a_peak_factor_of_1e12_is_blamed_for_the_divergence_not_the_step():
    robot = skid_steer(MagicFormula(10.0, 1.9, 1e12, 0.97))
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # auto takes ros2 here: no warning of the step, and none from NumPy (a zero pivot)
        with np.errstate(all="raise"):  # the CLI's traps: the engine's own arithmetic raises nothing
            with pytest.raises(FloatingPointError) as err:
                wmrdyn.simulate(robot, duration=0.01, dt=1e-3, wheel_torques=[3.0, 3.0], backend="numpy")
    text = str(err.value)
    assert text.startswith("the simulation diverged: ") and "D = 1e+12 makes the model stiff" in text, text
    assert text.endswith(f"use a smaller D, or a dt nearer {err.value.diagnosis['stable_step']:.3g} s"), text
    assert err.value.diagnosis["stepping"] == "implicit" and err.value.diagnosis["parameter"] == "D"


@pytest.mark.parametrize("make", [diff_drive, skid_steer])
def test_the_smallest_slip_speed_runs_without_a_warning(make):
    robot = make(Coulomb(0.7, 1e-12))  # the old 5e-324 leaked an overflow from the stable step estimate
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(all="raise"):
            traj = wmrdyn.simulate(robot, duration=0.01, dt=1e-3, wheel_torques=[0.3, 0.2], backend="numpy")
    assert np.all(np.isfinite(traj.pose)) and traj.pose[-1, 0] > 0  # it pulls forward


def test_a_division_by_zero_on_one_robots_floats_is_a_divergence_not_a_crash():
    # one robot steps on Python floats, which raise ZeroDivisionError where NumPy gives inf: here the load
    # transfer's 2 x 2 determinant of a centroid 1e12 m high; the chunk is run again on arrays
    robot = diff_drive(Coulomb(1e12, 1e-12), cg_height=1e12)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with np.errstate(all="raise"):
            with pytest.raises(FloatingPointError, match=r"^the simulation diverged: \w+ is not finite at t = 0\.001 s \(finite at t = 0 s\); "
                                                         r"friction = 1e\+12 makes the model stiff"):  # fmt: skip
                wmrdyn.simulate(robot, duration=0.003, dt=1e-3, wheel_torques=[0.3, 0.15], method="ros2", backend="numpy")


# -- the advice, branch by branch ----------------------------------------------------------------------------


def diagnosis(**changes):
    out = {"dt": 1e-3, "stable_step": 1e-5, "stepping": "explicit", "parameter": "cornering_stiffness", "value": 1e6, "change": "smaller"}
    return {**out, **changes}


def test_a_step_below_the_stable_step_is_not_blamed():
    text = divergence_advice(diagnosis(stable_step=0.05))
    assert (
        text
        == "dt = 0.001 s is already below the 0.05 s stable explicit step of the model, so a smaller dt is unlikely to help: check the parameters and inputs"
    )
    assert divergence_advice(diagnosis(stable_step=0.05, stepping="implicit")) == text


def test_the_advice_names_the_stiffness_or_the_step():
    assert (
        divergence_advice(diagnosis(parameter=None))
        == "dt = 0.001 s is longer than 1e-05 s, the stable step of an explicit method on this model: use method='ros2' or a dt below 1e-05 s"
    )
    assert divergence_advice(diagnosis(stepping="implicit", parameter="slip_speed", value=1e-12, change="larger")) == (
        "slip_speed = 1e-12 makes the model stiff (a stable explicit step of 1e-05 s against dt = 0.001 s), beyond what "
        "method='ros2' follows here: use a larger slip_speed, or a dt nearer 1e-05 s")  # fmt: skip
    assert (
        divergence_advice(diagnosis(stepping="adaptive"))
        == "cornering_stiffness = 1e+06 makes the model stiff (its stable explicit step is 1e-05 s): use a smaller cornering_stiffness"
    )
    assert divergence_advice(diagnosis(stepping="adaptive", parameter=None)) is None
    assert divergence_advice(diagnosis(stable_step=None)) is None  # a model without an estimate: the old advice


# -- shapes that do not broadcast ------------------------------------------------------------------------------


@pytest.mark.parametrize("call, message", [
    (lambda: LinearTyre(12.0, 9.0).forces(np.zeros(3), np.zeros(4), 100.0), r"^alpha: shape \(4,\) does not broadcast with kappa, shape \(3,\)$"),
    (lambda: LinearTyre([12.0, 13.0], 9.0).forces(np.zeros(3), 0.0, 100.0), r"^kappa: shape \(3,\) does not broadcast with the law's parameters, shape \(2,\)$"),
    (lambda: LinearTyre(12.0, 9.0).forces(0.0, 0.0, np.ones((2, 3))), None),
    (lambda: Coulomb(0.7).forces(np.zeros((2, 1)), np.zeros(3), 100.0, speed=np.ones(4)), r"^speed: shape \(4,\) does not broadcast with"),
    (lambda: MagicFormula([10.0, 11.0], 1.9, 1.0, 0.97)(np.zeros(3)), r"^slip_ratio: shape \(3,\) does not broadcast with the law's parameters, shape \(2,\)$"),
    (lambda: MagicFormula([10.0, 11.0], 1.9, 1.0, 0.97).lateral_curve(np.zeros((4, 3))), r"^slip_angle: shape \(4, 3\) does not broadcast"),
])  # fmt: skip
def test_shapes_that_do_not_broadcast_are_named(call, message):
    if message is None:  # shapes that do broadcast still work
        fx, fy = call()
        assert fx.shape == fy.shape == (2, 3)
        return
    with pytest.raises(ValueError, match=message):
        call()


def test_a_force_beyond_float64_is_an_error_not_a_warning():
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        with pytest.raises(FloatingPointError, match=r"^forces: the result overflows float64 \(inf or nan\) for kappa = 1e\+300"):
            LinearTyre(1e12, 1e12).forces(1e300, 0.0, 1e300)
        fx, fy = LinearTyre(1e12, 1e12, 1.0).forces(1.0, 0.5, 1e3)  # capped on the friction circle: finite
    assert np.hypot(fx, fy) == pytest.approx(1e3)
