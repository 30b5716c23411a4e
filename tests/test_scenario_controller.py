"""[controller] tables in scenario files: the controller a file builds is the one the API builds (the
same trajectory, bit for bit), its states reach the CSV, and every mistake is one error naming the
table and key."""

from __future__ import annotations

import copy

import numpy as np
import pytest

import wmrdyn
from wmrdyn.engine.protocol import HAVE_NUMBA
from wmrdyn.io.scenario import ScenarioError, parse_scenario

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="the controllers compile with Numba")

DRIVE = {"type": "differential-drive", "mass": 10.0, "inertia": 0.5, "centroid": [0.1, 0.0], "wheel_radius": 0.07,
         "half_track": 0.21, "wheel_mass": 0.5, "wheel_spin_inertia": 0.01}  # fmt: skip
TRACKING = {
    "robot": DRIVE, "initial": {"pose": [0.5, 0.0, 0.0]}, "simulation": {"duration": 2.0, "dt": 2e-3},
    "controller": {"type": "tracking", "k": [2.0, 8.0, 4.0], "kv": 12.0,
                   "reference": {"type": "figure-eight", "size": 2.0, "period": 20.0, "centre": [0.0, 0.1]}},
}  # fmt: skip


def with_(base=TRACKING, **tables):
    data = copy.deepcopy(base)
    for name, table in tables.items():
        if table is None:
            data.pop(name, None)
        else:
            data[name] = table
    return data


def test_the_files_tracking_controller_is_the_apis():
    from wmrdyn.control import FigureEight, Tracking

    scenario = parse_scenario(copy.deepcopy(TRACKING))
    ctrl = scenario.controller
    assert isinstance(ctrl, Tracking) and ctrl.input_name == "wheel_torques"
    assert parse_scenario(copy.deepcopy(TRACKING)).controller is ctrl  # one object: its kernel compiles once
    # on the NumPy twin (the same arithmetic, without compiling a closed-loop kernel per controller)
    from_file = wmrdyn.simulate(scenario.robot, **scenario.simulation_options(), progress=False, backend="numpy")
    api = Tracking(scenario.robot, FigureEight((0.0, 0.1), 2.0, 20.0), k=(2.0, 8.0, 4.0), kv=12.0)
    by_hand = wmrdyn.simulate(scenario.robot, duration=2.0, dt=2e-3, pose=(0.5, 0.0, 0.0), wheel_torques=api, progress=False,
                              backend="numpy")  # fmt: skip
    np.testing.assert_array_equal(from_file.pose, by_hand.pose)
    error = ctrl.tracking_error(from_file.t, from_file.pose)
    assert error[0] == pytest.approx(np.hypot(0.5, 0.1)) and error[-1] < error[0]


def test_a_velocity_pid_from_a_file_writes_its_states_to_the_csv(tmp_path):
    from wmrdyn.io.cli import main

    data = with_(controller={"type": "velocity-pid", "kp": [30.0, 0.0, 6.0], "ki": [60.0, 0.0, 12.0], "velocity": [0.5, 0.0, 0.4]})
    scenario = parse_scenario(copy.deepcopy(data))
    assert scenario.controller.n_states == 3
    toml = "\n".join(["[robot]", *(f"{k} = {v!r}".replace("'", '"') for k, v in DRIVE.items()),
                      "[controller]", 'type = "velocity-pid"', "kp = [30.0, 0.0, 6.0]", "ki = [60.0, 0.0, 12.0]", "velocity = [0.5, 0.0, 0.4]",
                      "[simulation]", "duration = 1.0", "dt = 0.002"])  # fmt: skip
    (tmp_path / "s.toml").write_text(toml + "\n")
    assert main(["simulate", str(tmp_path / "s.toml"), "--out", str(tmp_path / "o"), "--no-plot", "-q"]) == 0
    back = wmrdyn.Trajectory.from_csv(tmp_path / "o" / "trajectory.csv")
    from wmrdyn.io.scenario import load_scenario

    written = load_scenario(tmp_path / "s.toml")
    run = wmrdyn.simulate(written.robot, **written.simulation_options(), progress=False)
    np.testing.assert_allclose(back.extra["controller_state"], run.extra["controller_state"], rtol=1e-15, atol=1e-15)


@pytest.mark.parametrize("controller, message", [
    ({"type": "pid"}, r"\[controller\] type: expected one of"),
    ({"kv": 1.0}, r"\[controller\] type: missing key"),
    ({"type": "tracking"}, r"\[controller.reference\]: missing table \(a tracking controller follows a path"),
    ({"type": "tracking", "gain": 1.0, "reference": {"type": "line"}}, r"\[controller\] gain: unknown key"),
    ({"type": "tracking", "reference": {"type": "spiral"}}, r"\[controller.reference\] type: expected one of"),
    ({"type": "tracking", "reference": {"type": "circle", "radius": -1.0}}, r"\[controller.reference\] radius"),
    ({"type": "tracking", "reference": {"type": "line", "size": 1.0}}, r"\[controller.reference\] size: unknown key"),
    ({"type": "tracking", "kv": -2.0, "reference": {"type": "line"}}, r"\[controller\] kv"),
    ({"type": "velocity-pid", "velocity": [1.0, 0.0, 0.0], "reference": {"type": "line"}}, r"\[controller\] velocity: give a constant velocity or"),
    ({"type": "velocity-pid", "feedforward": 1}, r"\[controller\] feedforward: expected true or false"),
    ({"type": "computed-torque", "reference": {"type": "line"}}, r"\[controller\] model: computed torque on the pose needs every velocity admissible"),
], ids=lambda x: str(x)[:40])  # fmt: skip
def test_controller_errors_name_the_table_and_key(controller, message):
    with pytest.raises(ScenarioError, match=message):
        parse_scenario(with_(controller=controller))


def test_a_controller_and_the_input_it_computes_are_not_both_given():
    with pytest.raises(ScenarioError, match=r"\[input\] wheel_torques: the \[controller\] computes wheel_torques; remove one"):
        parse_scenario(with_(input={"wheel_torques": [0.1, 0.1]}))
    rigid = {"type": "rigid-body", "mass": 4.0, "inertia": 0.5, "centroid": [0.0, 0.0]}
    with pytest.raises(ScenarioError, match=r"\[controller\] model: tracking takes a differential drive"):
        parse_scenario(with_(robot=rigid))
