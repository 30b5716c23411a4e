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
from .drives import CarLike, DifferentialDrive, Mecanum, Omni3
from .inputs import Constant, InputTable
from .integrators import INTEGRATORS
from .robot import WheeledRobot
from .wheels import WHEEL_KINDS

__all__ = ["Scenario", "ScenarioError", "load_scenario", "parse_scenario", "default_scenario", "DEFAULT_SCENARIO_TOML"]

DEFAULT_SCENARIO_TOML = resources.files("wmrdyn").joinpath("data/default.toml").read_text(encoding="utf-8")


class ScenarioError(ValueError):
    """A scenario that cannot be run; the message names the table, the key and what was expected."""


@dataclass(frozen=True)
class Scenario:
    """A parsed, validated scenario: everything :func:`wmrdyn.simulate` needs.

    Attributes
    ----------
    robot : RigidBody or WheeledRobot
        The model.
    pose, velocity : ndarray, shape (3,)
        Initial eta (x [m], y [m], psi [rad]) in I and xi (u, v [m/s], r [rad/s]) in B.
    tau : Constant or InputTable
        The applied force (F_x, F_y [N] in B, M_z [N m]); for a wheeled robot, a force besides the wheels.
    duration, dt : float
        Simulated time and step [s].
    method : str
        Integrator name.
    rtol, atol : float or None
        Tolerances for ``rk45``.
    source : str
        Where the scenario came from (a path, or ``"<default>"``).
    wheel_torques, steering_rates : Constant, InputTable or None
        For a wheeled robot: the driven wheels' torques [N m] and the steering-rate input [rad/s].
    steering : ndarray or None
        For a robot with steerable wheels: the initial steering states [rad].
    coordinates : str or None
        For a rigid body: the integrated state, ``"centroidal"`` or ``"body"`` (None: simulate's default).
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
    wheel_torques: Any = None
    steering: Any = None
    steering_rates: Any = None
    coordinates: str | None = None

    def simulation_options(self) -> dict:
        """Keyword arguments for :func:`wmrdyn.simulate` (all but the model)."""
        options = dict(
            duration=self.duration, dt=self.dt, pose=self.pose, velocity=self.velocity, tau=self.tau,
            method=self.method, rtol=self.rtol, atol=self.atol,
        )
        for name in ("wheel_torques", "steering", "steering_rates", "coordinates"):
            if getattr(self, name) is not None:
                options[name] = getattr(self, name)
        return options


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


# Each parser reads its [robot] table and the [[wheels]] list (None when the file has none).

_CHASSIS = {"mass", "inertia", "centroid"}
_WHEEL_PARAMETERS = {"wheel_mass", "wheel_spin_inertia", "wheel_yaw_inertia"}


def _chassis(robot: dict) -> RigidBody:
    return RigidBody(
        mass=_number("robot", "mass", robot["mass"], positive=True),
        inertia=_number("robot", "inertia", robot["inertia"], positive=True),
        centroid=_numbers("robot", "centroid", robot["centroid"], 2),
    )


def _rigid_body(robot: dict, wheels: list | None = None):
    """A rigid body; with a [[wheels]] list, that body (the chassis) on those wheels."""
    _keys("robot", robot, _CHASSIS, {"type"})
    chassis = _chassis(robot)
    if wheels is None:
        return chassis
    parsed = [_wheel(i, entry) for i, entry in enumerate(wheels)]
    try:
        return WheeledRobot(chassis, parsed)
    except ValueError as exc:
        raise ScenarioError(f"[[wheels]] {exc}") from None


_WHEEL_KEYS = {
    "fixed": ({"position", "radius"}, {"orientation", "mass", "spin_inertia", "yaw_inertia", "driven"}),
    "steerable": ({"position", "radius"}, {"orientation", "mass", "spin_inertia", "yaw_inertia", "driven"}),
    "swedish": ({"position", "radius", "roller_angle"}, {"orientation", "mass", "spin_inertia", "yaw_inertia", "driven"}),
    "castor": ({"position", "radius", "offset"}, {"orientation"}),
}


def _wheel(index: int, entry):
    table = f"wheels[{index}]"
    if not isinstance(entry, dict):
        raise ScenarioError(f"[{table}]: expected a table, got {entry!r}")
    kind = _string(table, "kind", entry.get("kind"), tuple(_WHEEL_KEYS))
    required, optional = _WHEEL_KEYS[kind]
    _keys(table, entry, required | {"kind"}, optional)
    args = {key: _number(table, key, entry[key]) for key in required | optional if key in entry and key not in ("position", "driven")}
    args["position"] = _numbers(table, "position", entry["position"], 2)
    args.setdefault("orientation", 0.0)
    if "driven" in entry:
        if not isinstance(entry["driven"], bool):
            raise ScenarioError(f"[{table}] driven: expected true or false, got {entry['driven']!r}")
        args["driven"] = entry["driven"]
    try:
        return WHEEL_KINDS[kind](**args)
    except ValueError as exc:
        raise ScenarioError(f"[{table}] {exc}") from None


def _preset(cls, geometry: tuple[str, ...]):
    def parse(robot: dict, wheels: list | None = None):
        if wheels is not None:
            raise ScenarioError(f"[[wheels]]: a wheel list goes with [robot] type = \"rigid-body\", not {robot['type']!r}")
        _keys("robot", robot, _CHASSIS | {"type", "wheel_radius"} | set(geometry), _WHEEL_PARAMETERS)
        sizes = [_number("robot", key, robot[key], positive=True) for key in ("wheel_radius",) + geometry]
        options = {key: _number("robot", key, robot[key]) for key in _WHEEL_PARAMETERS if key in robot}
        return cls(_chassis(robot), *sizes, **options)

    parse.__doc__ = f"[robot] type = {cls.__name__}: chassis, wheel_radius, {', '.join(geometry)}."
    return parse


ROBOT_TYPES: dict[str, Callable[..., Any]] = {
    "rigid-body": _rigid_body,
    "differential-drive": _preset(DifferentialDrive, ("half_track",)),
    "mecanum": _preset(Mecanum, ("half_length", "half_width")),
    "omni3": _preset(Omni3, ("radius",)),
    "car-like": _preset(CarLike, ("wheelbase", "half_track")),
}


def _robot_type(data: dict) -> str:
    return data["robot"].get("type", "rigid-body")


def _robot(data: dict):
    robot = _table(data, "robot")
    kind = _string("robot", "type", robot.get("type", "rigid-body"), tuple(ROBOT_TYPES))
    wheels = data.get("wheels")
    if wheels is not None and (not isinstance(wheels, list) or not wheels):
        raise ScenarioError(f"[[wheels]]: expected a list of wheel tables ([[wheels]] ...), got {wheels!r}")
    return ROBOT_TYPES[kind](robot, wheels)


def _input(data: dict, robot) -> dict:
    """The input signals: tau, and for a wheeled robot wheel_torques and steering_rates."""
    table = _table(data, "input", required=False)
    sizes = {"tau": 3}
    if isinstance(robot, WheeledRobot):
        sizes["wheel_torques"] = robot.n_inputs
        if robot.steering_size:
            sizes["steering_rates"] = robot.steering_size
    for key, what in (("wheel_torques", "a robot on wheels (a preset type, or [[wheels]] under a rigid body)"), ("steering_rates", "a robot with steerable wheels")):
        if key in table and key not in sizes:
            raise ScenarioError(f"[input] {key}: only {what} takes {key}; this [robot] type = {_robot_type(data)!r} has none")
    _keys("input", table, set(), set(sizes) | {"times"})
    if "times" not in table:
        signals = {key: Constant(_numbers("input", key, table[key], size)) for key, size in sizes.items() if key in table}
        signals.setdefault("tau", Constant(np.zeros(3)))
        return signals
    times = table["times"]
    if not isinstance(times, list) or not times:
        raise ScenarioError(f"[input] times: expected a non-empty list of numbers, got {times!r}")
    times = np.array([_number("input", f"times[{i}]", x) for i, x in enumerate(times)])
    if not any(key in table for key in sizes):
        first = "wheel_torques" if "wheel_torques" in sizes else "tau"
        raise ScenarioError(f"[input] {first}: missing key (a table needs one row of {' or '.join(sizes)} per time)")
    if np.any(np.diff(times) <= 0):
        raise ScenarioError(f"[input] times: expected strictly increasing times, got {times.tolist()}")
    signals = {}
    for key, size in sizes.items():
        if key not in table:
            continue
        values = _matrix("input", key, table[key], size)
        if len(values) != len(times):
            raise ScenarioError(f"[input] {key}: expected {len(times)} rows to match [input] times, got {len(values)}")
        signals[key] = InputTable(times, values, name=key)
    signals.setdefault("tau", Constant(np.zeros(3)))
    return signals


def parse_scenario(data: dict, *, source: str = "<string>") -> Scenario:
    """Validate a scenario given as the dict that ``tomllib`` reads.

    Raises
    ------
    ScenarioError
        Naming the table and key at fault and what was expected.
    """
    unknown = sorted(set(data) - {"robot", "wheels", "initial", "input", "simulation"})
    if unknown:
        raise ScenarioError(f"[{unknown[0]}]: unknown table (expected robot, wheels, initial, input, simulation)")
    try:
        robot = _robot(data)
    except ScenarioError:
        raise
    except ValueError as exc:  # a model's own validation names its field
        raise ScenarioError(f"[robot] {exc}") from None

    initial = _table(data, "initial", required=False)
    n_steer = robot.steering_size if isinstance(robot, WheeledRobot) else 0
    if "steering" in initial and not n_steer:
        raise ScenarioError(f"[initial] steering: only a robot with steerable wheels takes a steering state; this [robot] type = {_robot_type(data)!r} has none")
    _keys("initial", initial, set(), {"pose", "velocity"} | ({"steering"} if n_steer else set()))
    pose = _numbers("initial", "pose", initial.get("pose", [0.0, 0.0, 0.0]), 3)
    velocity = _numbers("initial", "velocity", initial.get("velocity", [0.0, 0.0, 0.0]), 3)
    steering = _numbers("initial", "steering", initial["steering"], n_steer) if "steering" in initial else None

    sim = _table(data, "simulation")
    _keys("simulation", sim, {"duration", "dt"}, {"method", "rtol", "atol", "coordinates"})
    duration = _number("simulation", "duration", sim["duration"], positive=True)
    dt = _number("simulation", "dt", sim["dt"], positive=True)
    if dt > duration:
        raise ScenarioError(f"[simulation] dt: expected a step no longer than duration={duration}, got {dt}")
    method = _string("simulation", "method", sim.get("method", "rk4"), tuple(INTEGRATORS))
    tol = {k: _number("simulation", k, sim[k], positive=True) for k in ("rtol", "atol") if k in sim}
    if tol and method != "rk45":
        raise ScenarioError(f"[simulation] {next(iter(tol))}: only method = \"rk45\" takes tolerances, got method = {method!r}")
    coordinates = None
    if "coordinates" in sim:
        from .kernels import COORDINATES

        coordinates = _string("simulation", "coordinates", sim["coordinates"], tuple(COORDINATES))
        if not isinstance(robot, RigidBody):
            raise ScenarioError("[simulation] coordinates: only a rigid-body robot takes coordinates (a wheeled robot integrates eta and xi)")
    signals = _input(data, robot)
    return Scenario(
        robot=robot, pose=pose, velocity=velocity, tau=signals["tau"], duration=duration, dt=dt,
        method=method, rtol=tol.get("rtol"), atol=tol.get("atol"), source=source,
        wheel_torques=signals.get("wheel_torques"), steering=steering, steering_rates=signals.get("steering_rates"),
        coordinates=coordinates,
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
