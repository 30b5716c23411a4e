"""A misspelled name gets the nearest one it could have been (difflib's ratio, at least 0.6), wherever
names are refused: simulate's and simulate_batch's keywords, a scenario file's tables, keys and choices,
a sweep's settings and tables, and the command line's commands, options and choices. A name near none
gets no suggestion, and a keyword that is right but refused by the model is not "corrected" to itself."""

import tomllib

import pytest

import wmrdyn
from wmrdyn._suggest import did_you_mean
from wmrdyn.io._design import SweepError, parse_sweep
from wmrdyn.io.cli import main
from wmrdyn.io.scenario import ScenarioError, parse_scenario, template

BODY = wmrdyn.RigidBody(1.0, 1.0)
DRIVE = wmrdyn.DifferentialDrive(BODY, 0.1, 0.3)


def test_the_suggestion_is_the_nearest_name_or_none():
    assert did_you_mean("velocty", ["pose", "velocity", "tau"]) == "; did you mean velocity?"
    assert did_you_mean("xyz", ["pose", "velocity", "tau"]) == ""
    assert did_you_mean("tau", ["tau", "pose"]) == ""  # a name is not its own correction
    assert did_you_mean(3, ["tau"]) == ""


@pytest.mark.parametrize("run", [wmrdyn.simulate, wmrdyn.simulate_batch], ids=["simulate", "simulate_batch"])
@pytest.mark.parametrize("model, given, meant", [
    (BODY, "velocty", "velocity"), (DRIVE, "velocty", "velocity"), (DRIVE, "wheel_torque", "wheel_torques"),
    (BODY, "durations", "duration"), (DRIVE, "methd", "method"), (BODY, "save_evry", "save_every"),
])  # fmt: skip
def test_simulate_suggests_the_keyword_meant(run, model, given, meant):
    with pytest.raises(TypeError, match=rf"^{given}: .*; did you mean {meant}\?$"):
        run(model, duration=1.0, dt=0.1, backend="numpy", **{given: (1.0, 0.0, 0.0)})


def test_a_rigid_body_says_what_it_takes_and_a_right_keyword_is_not_corrected():
    with pytest.raises(
        TypeError, match=r"^velocty: a RigidBody takes no velocty \(it takes pose, velocity and tau\); did you mean velocity\?$"
    ):
        wmrdyn.simulate(BODY, duration=1.0, dt=0.1, velocty=(1.0, 0.0, 0.0))
    with pytest.raises(TypeError, match=r"^wheel_torques: only a WheeledRobot takes wheel_torques, got a RigidBody$"):
        wmrdyn.simulate(BODY, duration=1.0, dt=0.1, wheel_torques=(1.0,))
    with pytest.raises(TypeError, match=r"^threds: .*; did you mean threads\?$"):
        wmrdyn.simulate_batch(DRIVE, duration=1.0, dt=0.1, threds=2)


def scenario(name="differential-drive"):
    return tomllib.loads(template(name))


@pytest.mark.parametrize("edit, message", [
    (lambda d: d["robot"].update(wheel_radus=d["robot"].pop("wheel_radius")), r"\[robot\] wheel_radus: unknown key .*; did you mean wheel_radius\?$"),
    (lambda d: d.update(simulaton=d.pop("simulation")), r"\[simulaton\]: unknown table .*; did you mean simulation\?$"),
    (lambda d: d["robot"].update(type="diferential-drive"), r"\[robot\] type: expected one of .*; did you mean differential-drive\?$"),
    (lambda d: d["simulation"].update(method="rk5"), r"\[simulation\] method: expected one of .*; did you mean rk45\?$"),
])  # fmt: skip
def test_a_scenario_suggests_the_key_meant(edit, message):
    data = scenario()
    edit(data)
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(data)


def test_a_sweep_suggests_the_setting_and_the_table_meant():
    data = scenario()
    data["sweep"] = {"chunksize": 2, "robot.mass": [1.0, 2.0]}
    with pytest.raises(SweepError, match=r"\[sweep\] 'chunksize': unknown setting .*; did you mean chunk_size\?$"):
        parse_sweep(data)
    data["sweep"] = {"robt.mass": [1.0, 2.0]}
    with pytest.raises(SweepError, match=r"unknown table \[robt\] .*; did you mean robot\?$"):
        parse_sweep(data)


@pytest.mark.parametrize("args, message", [
    (["simulat", "dd.toml"], r"wmrdyn: error: argument COMMAND: invalid choice: 'simulat' .*; did you mean simulate\?"),
    (["scenario", "--robot", "diferential-drive"], r"wmrdyn scenario: error: argument --robot: invalid choice: .*; did you mean differential-drive\?"),
    (["scenario", "--lst"], r"wmrdyn scenario: error: unrecognized arguments: --lst; did you mean --list\?"),
    (["derive", "--method", "newton-eular"], r"did you mean newton-euler\?"),
])  # fmt: skip
def test_the_command_line_suggests_the_name_meant(args, message, capsys):
    with pytest.raises(SystemExit) as exit_:
        main(args)
    assert exit_.value.code == 2
    err = capsys.readouterr().err.strip().splitlines()[-1]
    assert __import__("re").search(message, err), err
