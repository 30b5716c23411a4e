"""Scenario files (TOML): a robot, its initial state, its input and the simulation settings.

Every error names the table and key at fault and says what was expected, as a :class:`ScenarioError`.
"""

from __future__ import annotations

import sys
from dataclasses import dataclass
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from .body import RigidBody
from .inputs import Constant, InputTable
from .integrators import INTEGRATORS

__all__ = ["Scenario", "ScenarioError", "load_scenario", "parse_scenario", "default_scenario", "DEFAULT_SCENARIO_TOML"]

DEFAULT_SCENARIO_TOML = resources.files("wmrdyn").joinpath("data/default.toml").read_text(encoding="utf-8")


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message names the table, the key and what was expected."""


@dataclass(frozen=True)
class Scenario:
    """A parsed, validated scenario: everything :func:`wmrdyn.simulate` needs.

    Attributes
    ----------
    robot : RigidBody
        The model.
    pose, velocity : ndarray, shape (3,)
        Initial eta (x [m], y [m], psi [rad]) in I and xi (u, v [m/s], r [rad/s]) in B.
    tau : Constant or InputTable
        The applied force (F_x, F_y [N] in B, M_z [N m]).
    duration, dt : float
        Simulated time and step [s].
    method : str
        Integrator name.
    rtol, atol : float or None
        Tolerances for ``rk45``.
    source : str
        Where the scenario came from (a path, or ``"<default>"``).
    """

    robot: Any
    pose: np.ndarray
    velocity: np.ndarray
    tau: Any
    duration: float
    dt: float
    method: str = "rk4"
    rtol: float | None = None
    atol: float | None = None
    source: str = "<string>"

    def simulation_options(self) -> dict:
        """Keyword arguments for :func:`wmrdyn.simulate` (all but the model)."""
        return dict(
            duration=self.duration, dt=self.dt, pose=self.pose, velocity=self.velocity, tau=self.tau,
            method=self.method, rtol=self.rtol, atol=self.atol,
        )


# -- field readers: each names "[table] key" in its error -------------------------------------------


def _where(table: str, key: str) -> str:
    return f"[{table}] {key}"


def _number(table: str, key: str, value, *, positive: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{_where(table, key)}: expected a number, got {value!r} ({type(value).__name__})")
    value = float(value)
    if not np.isfinite(value):
        raise ScenarioError(f"{_where(table, key)}: expected a finite number, got {value!r}")
    if positive and value <= 0:
        raise ScenarioError(f"{_where(table, key)}: expected a number > 0, got {value!r}")
    return value


def _numbers(table: str, key: str, value, size: int) -> np.ndarray:
    if not isinstance(value, list) or len(value) != size:
        raise ScenarioError(f"{_where(table, key)}: expected a list of {size} numbers, got {value!r}")
    return np.array([_number(table, f"{key}[{i}]", x) for i, x in enumerate(value)])


def _matrix(table: str, key: str, value, width: int) -> np.ndarray:
    if not isinstance(value, list) or not value or not all(isinstance(row, list) for row in value):
        raise ScenarioError(f"{_where(table, key)}: expected a list of rows of {width} numbers, got {value!r}")
    return np.array([_numbers(table, f"{key}[{i}]", row, width) for i, row in enumerate(value)])


def _string(table: str, key: str, value, choices) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ScenarioError(f"{_where(table, key)}: expected one of {', '.join(map(repr, choices))}, got {value!r}")
    return value


def _table(data: dict, name: str, *, required: bool = True) -> dict:
    if name not in data:
        if required:
            raise ScenarioError(f"[{name}]: missing table")
        return {}
    value = data[name]
    if not isinstance(value, dict):
        raise ScenarioError(f"[{name}]: expected a table, got {value!r}")
    return value


def _keys(table: str, data: dict, required: set, optional: set = frozenset()) -> None:
    unknown = sorted(set(data) - required - set(optional))
    if unknown:
        allowed = ", ".join(sorted(required | set(optional)))
        raise ScenarioError(f"{_where(table, unknown[0])}: unknown key (expected one of: {allowed})")
    missing = sorted(required - set(data))
    if missing:
        raise ScenarioError(f"{_where(table, missing[0])}: missing key")


# -- robot types: each reads its [robot] table -------------------------------------------------------


def _rigid_body(robot: dict) -> RigidBody:
    _keys("robot", robot, {"mass", "inertia", "centroid"}, {"type"})
    return RigidBody(
        mass=_number("robot", "mass", robot["mass"], positive=True),
        inertia=_number("robot", "inertia", robot["inertia"], positive=True),
        centroid=_numbers("robot", "centroid", robot["centroid"], 2),
    )


ROBOT_TYPES: dict[str, Callable[[dict], Any]] = {"rigid-body": _rigid_body}


def _robot(data: dict):
    robot = _table(data, "robot")
    kind = _string("robot", "type", robot.get("type", "rigid-body"), tuple(ROBOT_TYPES))
    return ROBOT_TYPES[kind](robot)


def _input(data: dict):
    table = _table(data, "input", required=False)
    _keys("input", table, set(), {"tau", "times"})
    if "times" not in table:
        return Constant(_numbers("input", "tau", table.get("tau", [0.0, 0.0, 0.0]), 3))
    times = table["times"]
    if not isinstance(times, list) or not times:
        raise ScenarioError(f"[input] times: expected a non-empty list of numbers, got {times!r}")
    times = np.array([_number("input", f"times[{i}]", x) for i, x in enumerate(times)])
    if "tau" not in table:
        raise ScenarioError("[input] tau: missing key (a table needs one row of tau per time)")
    values = _matrix("input", "tau", table["tau"], 3)
    if len(values) != len(times):
        raise ScenarioError(f"[input] tau: expected {len(times)} rows to match [input] times, got {len(values)}")
    if np.any(np.diff(times) <= 0):
        raise ScenarioError(f"[input] times: expected strictly increasing times, got {times.tolist()}")
    return InputTable(times, values)


def parse_scenario(data: dict, *, source: str = "<string>") -> Scenario:
    """Validate a scenario given as the dict that ``tomllib`` reads.

    Raises
    ------
    ScenarioError
        Naming the table and key at fault and what was expected.
    """
    unknown = sorted(set(data) - {"robot", "initial", "input", "simulation"})
    if unknown:
        raise ScenarioError(f"[{unknown[0]}]: unknown table (expected robot, initial, input, simulation)")
    try:
        robot = _robot(data)
    except ScenarioError:
        raise
    except ValueError as exc:  # a model's own validation names its field
        raise ScenarioError(f"[robot] {exc}") from None

    initial = _table(data, "initial", required=False)
    _keys("initial", initial, set(), {"pose", "velocity"})
    pose = _numbers("initial", "pose", initial.get("pose", [0.0, 0.0, 0.0]), 3)
    velocity = _numbers("initial", "velocity", initial.get("velocity", [0.0, 0.0, 0.0]), 3)

    sim = _table(data, "simulation")
    _keys("simulation", sim, {"duration", "dt"}, {"method", "rtol", "atol"})
    duration = _number("simulation", "duration", sim["duration"], positive=True)
    dt = _number("simulation", "dt", sim["dt"], positive=True)
    if dt > duration:
        raise ScenarioError(f"[simulation] dt: expected a step no longer than duration={duration}, got {dt}")
    method = _string("simulation", "method", sim.get("method", "rk4"), tuple(INTEGRATORS))
    tol = {k: _number("simulation", k, sim[k], positive=True) for k in ("rtol", "atol") if k in sim}
    if tol and method != "rk45":
        raise ScenarioError(f"[simulation] {next(iter(tol))}: only method = \"rk45\" takes tolerances, got method = {method!r}")
    return Scenario(
        robot=robot, pose=pose, velocity=velocity, tau=_input(data), duration=duration, dt=dt,
        method=method, rtol=tol.get("rtol"), atol=tol.get("atol"), source=source,
    )


def load_scenario(path) -> Scenario:
    """Read and validate a scenario file (TOML).

    Raises
    ------
    ScenarioError
        If the file cannot be read, is not valid TOML, or its content is not a valid scenario.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the scenario file ({exc.strerror or exc})") from None
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
    try:
        return parse_scenario(data, source=str(path))
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


def default_scenario() -> Scenario:
    """The built-in default scenario (the lecture's robot, as ``wmrdyn scenario`` prints it)."""
    return parse_scenario(tomllib.loads(DEFAULT_SCENARIO_TOML), source="<default>")
