"""Scenario files: the default template, and errors that name the table and key."""

import sys

import numpy as np
import pytest

import wmrdyn
from wmrdyn.io.scenario import DEFAULT_SCENARIO_TOML, ScenarioError, default_scenario, load_scenario, parse_scenario

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

GOOD = """
[robot]
mass = 12.0
inertia = 0.7
centroid = [0.15, -0.08]
[initial]
pose = [0.0, 0.0, 0.0]
velocity = [0.8, -0.3, 2.0]
[input]
tau = [1.0, 0.0, 0.2]
[simulation]
duration = 10.0
dt = 0.001
method = "rk4"
"""


def test_default_is_the_lecture_robot():
    s = default_scenario()
    assert isinstance(s.robot, wmrdyn.RigidBody)
    assert float(s.robot.mass) == 12.0 and float(s.robot.inertia) == 0.7
    np.testing.assert_array_equal(s.robot.centroid, [0.15, -0.08])
    np.testing.assert_array_equal(s.velocity, [0.8, -0.3, 2.0])
    assert (s.duration, s.dt, s.method) == (10.0, 0.001, "rk4")


def test_issue_example_parses(tmp_path):
    path = tmp_path / "s.toml"
    path.write_text(GOOD)
    s = load_scenario(path)
    np.testing.assert_array_equal(s.tau(0.0), [1.0, 0.0, 0.2])
    assert s.source == str(path)


def test_table_input():
    data = tomllib.loads(GOOD.replace("tau = [1.0, 0.0, 0.2]", "times = [0.0, 2.0]\ntau = [[0, 0, 0], [2, 0, 0]]"))
    s = parse_scenario(data)
    np.testing.assert_allclose(s.tau(1.0), [1.0, 0, 0])


def test_optional_tables_default_to_rest():
    data = tomllib.loads(GOOD)
    del data["initial"], data["input"]
    s = parse_scenario(data)
    np.testing.assert_array_equal(s.pose, 0) and np.testing.assert_array_equal(s.velocity, 0)


def test_coordinates():
    s = parse_scenario(tomllib.loads(GOOD.replace('method = "rk4"', 'method = "rk4"\ncoordinates = "body"')))
    assert s.simulation_options()["coordinates"] == "body"
    assert "coordinates" not in parse_scenario(tomllib.loads(GOOD)).simulation_options()
    with pytest.raises(
        ScenarioError,
        match=r"\[simulation\] coordinates: expected one of 'body', 'centroidal'|\[simulation\] coordinates: expected one of 'centroidal', 'body'",
    ):
        parse_scenario(tomllib.loads(GOOD.replace('method = "rk4"', 'coordinates = "polar"')))


def test_rk45_takes_tolerances():
    s = parse_scenario(tomllib.loads(GOOD.replace('method = "rk4"', 'method = "rk45"\nrtol = 1e-8\natol = 1e-10')))
    assert (s.rtol, s.atol) == (1e-8, 1e-10)


BAD = [
    # (replace this, with that, the message must contain)
    ("mass = 12.0", "mass = -1.0", "[robot] mass: expected a number > 0, got -1.0"),
    ("mass = 12.0", 'mass = "12"', "[robot] mass: expected a number"),
    ("mass = 12.0", "mass = nan", "[robot] mass: expected a finite number"),
    ("mass = 12.0\n", "", "[robot] mass: missing key"),
    ("inertia = 0.7", "inertia = 0", "[robot] inertia: expected a number > 0"),
    ("centroid = [0.15, -0.08]", "centroid = [0.15]", "[robot] centroid: expected a list of 2 numbers"),
    ("centroid = [0.15, -0.08]", "centroid = [0.15, true]", "[robot] centroid[1]: expected a number"),
    ("mass = 12.0", "mass = 12.0\ncolour = 'red'", "[robot] colour: unknown key"),
    ("[robot]", '[robot]\ntype = "hovercraft"', "[robot] type: expected one of"),
    ("pose = [0.0, 0.0, 0.0]", "pose = [0.0, 0.0]", "[initial] pose: expected a list of 3 numbers"),
    ("velocity = [0.8, -0.3, 2.0]", "velocity = [0.8, -0.3, inf]", "[initial] velocity[2]: expected a finite number"),
    ("velocity = [0.8, -0.3, 2.0]", "speed = 1.0", "[initial] speed: unknown key"),
    ("tau = [1.0, 0.0, 0.2]", "tau = [1.0, 0.0]", "[input] tau: expected a list of 3 numbers"),
    ("tau = [1.0, 0.0, 0.2]", "times = [0.0, 1.0]\ntau = [[0, 0, 0]]", "[input] tau: expected 2 rows"),
    ("tau = [1.0, 0.0, 0.2]", "times = [1.0, 0.0]\ntau = [[0, 0, 0], [0, 0, 0]]", "[input] times: expected strictly increasing"),
    ("duration = 10.0", "duration = 0.0", "[simulation] duration: expected a number > 0"),
    ("duration = 10.0\n", "", "[simulation] duration: missing key"),
    ("dt = 0.001", "dt = 20.0", "[simulation] dt: expected a step no longer than duration"),
    ('method = "rk4"', 'method = "verlet"', "[simulation] method: expected one of"),
    ('method = "rk4"', 'method = "rk4"\nrtol = 1e-6', '[simulation] rtol: only method = "rk45" or "radau" takes tolerances'),
    ("[simulation]", "[extras]\nx = 1\n[simulation]", "[extras]: unknown table"),
]


@pytest.mark.parametrize("old, new, message", BAD)
def test_bad_scenarios_name_the_key(old, new, message):
    assert old in GOOD
    with pytest.raises(ScenarioError) as info:
        parse_scenario(tomllib.loads(GOOD.replace(old, new, 1)))
    assert message in str(info.value)


def test_missing_tables():
    with pytest.raises(ScenarioError, match=r"\[robot\]: missing table"):
        parse_scenario({"simulation": {"duration": 1.0, "dt": 0.1}})
    with pytest.raises(ScenarioError, match=r"\[simulation\]: missing table"):
        parse_scenario({"robot": {"mass": 1.0, "inertia": 1.0, "centroid": [0, 0]}})


def test_file_errors(tmp_path):
    with pytest.raises(ScenarioError, match="cannot read"):
        load_scenario(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot\nmass = 1")
    with pytest.raises(ScenarioError, match="not valid TOML"):
        load_scenario(bad)


def test_template_is_the_default():
    assert "# kg" in DEFAULT_SCENARIO_TOML  # it is commented
    assert (
        parse_scenario(tomllib.loads(DEFAULT_SCENARIO_TOML)).simulation_options().keys() == default_scenario().simulation_options().keys()
    )


@pytest.mark.parametrize("duration, dt", [(10.0, 0.001), (1.0, 0.3), (0.5, 0.5), (6.0, 0.005), (1.0, 1e-3 / 3), (7.3, 0.1)])
def test_n_steps_is_the_time_grid_without_building_it(duration, dt):
    from wmrdyn.io.scenario import n_steps
    from wmrdyn.engine.simulate import time_grid

    assert n_steps(duration, dt) == len(time_grid(duration, dt)) - 1


def test_short_values_in_messages():
    from wmrdyn.io.scenario import short

    assert short(list(range(10**6))) == "[0, 1, 2, ..., 999999] (1000000 entries)"
    assert short("x" * 10**6).endswith("... (1000000 characters)") and len(short("x" * 10**6)) < 80
    assert short(-1.0) == "-1.0" and short(1e308) == "1e+308" and short(-1e12) == "-1e+12" and short(True) == "true"
    assert len(short([[[[[[1]]]]]] * 100)) < 80


def test_save_every_is_read_and_passed_on():
    s = parse_scenario(tomllib.loads(GOOD.replace('method = "rk4"', 'method = "rk4"\nsave_every = 10')))
    assert s.save_every == 10 and s.simulation_options()["save_every"] == 10
    assert "save_every" not in parse_scenario(tomllib.loads(GOOD)).simulation_options()
