"""Scenario files (TOML): a robot, its initial state, its input and the simulation settings.

Every error names the table and key at fault and says what was expected, as a :class:`ScenarioError`;
the values it quotes are shortened (:func:`short`), so that a huge list is never echoed whole.

Limits, so that a scenario's arithmetic stays finite and its reading bounded:

- a scenario file is a regular file of at most :data:`MAX_SCENARIO_BYTES` (16 MiB) of UTF-8 text;
- every number is finite and at most :data:`LARGEST` (1e12) in magnitude, in SI units;
- the sizes that the model divides by (masses, inertias, wheel radii and castor offsets, the presets'
  lengths, ``[robot] gravity``, and every ``[ground]`` coefficient but the curvature factor ``E``:
  stiffnesses, ``B``, ``C``, ``D``, ``friction``, ``min_speed``, ``slip_speed``) are at least
  :data:`SMALLEST` (1e-12);
- a run has at most :data:`MAX_STEPS` (1e12) steps of ``dt``.

A ``[ground]`` table puts a wheeled robot on a tyre law (``model = "ideal" | "linear" |
"magic-formula" | "coulomb"`` and the law's parameters, :mod:`wmrdyn.wheeled.tyres`), and ``[robot]
cg_height`` [m] gives the centroid's height for its load transfer (``[robot] gravity`` [m/s^2], default
9.81, the weight the wheels carry). A differential drive's ``[robot] castor = [x, y]`` (a pivot [m] in B,
or a list of them, with ``castor_radius`` and ``castor_offset`` [m] optional) adds castors
(:class:`~wmrdyn.wheeled.drives.DifferentialDrive`), so that its centroid may sit off the axle on a tyre
law. On ideal rolling
(the default) a wheeled robot's initial velocity must satisfy its wheels' no-slip constraints
(``[initial] velocity``). A centre of mass outside the wheels' support polygon is accepted with a warning
(:attr:`Scenario.warnings`). A ``[controller]`` table closes the loop with a controller of
:mod:`wmrdyn.control` (``type = "computed-torque" | "tracking" | "velocity-pid" | "pure-pursuit" |
"pose-regulation" | "turn-in-place"``, its gains, and a ``[controller.reference]`` path or, for the
velocity law, a constant ``velocity``; the last two a ``goal`` pose or a ``heading`` instead), built on
the file's robot as its model; it drives the input its type computes (``tau`` or ``wheel_torques``; a
car-like robot's pure pursuit its steering input, and its speed PI, ``kp``, ``ki``, ``position_gain``,
``limit``, the wheel torques), which ``[input]`` then must not set. The commented templates that ``wmrdyn scenario --robot NAME`` prints,
one per robot type, are the package's example scenarios (:data:`TEMPLATES`, :func:`template`).
A robot may come from its description file instead: ``[robot] urdf = "robot.urdf"`` (a path relative to
the scenario file, or ``package://wmrdyn/...`` for a shipped one; :func:`wmrdyn.io.urdf_robot.from_urdf`),
with ``base_link``, ``cg_height``, ``gravity``, ``coupled`` (groups of joint names) and a wheel's fields
changed by its joint's name in ``[robot.wheels.JOINT]`` tables (``kind``, ``radius``, ``driven``, ...).
An ``[actuators]`` table puts one DC motor and gearbox (:class:`~wmrdyn.wheeled.motors.DCMotor`) on every
driven wheel: its constants (``torque_constant``, ``resistance``, ``voltage_limit``, optionally
``back_emf_constant``) or its datasheet (``voltage``, ``stall_torque``, ``no_load_speed`` [rad/s], optionally
``stall_current`` and ``output = true`` for figures at the gear's output), and ``gear_ratio``,
``efficiency``, ``rotor_inertia``, ``viscous_friction``, ``coulomb_friction``, ``friction_speed``,
``current_limit``, ``inductance`` [H] (> 0: each motor's current a state), ``input = "voltage" | "duty"``;
``[input]`` then gives ``wheel_voltages`` [V] or ``duty`` instead of ``wheel_torques``. Motors that differ
wheel by wheel are ``[[actuators.motors]]`` tables of the same keys, one per driven wheel in the robot's
order of its driven wheels (left, right for a differential drive). Its
``[actuators.servo]`` subtable (``time_constant`` [s], or ``natural_frequency`` [rad/s] and ``damping`` for a
second-order servo, and optionally ``rate_limit`` [rad/s] and ``angle_limit`` [rad]) puts a steering servo
(:class:`~wmrdyn.wheeled.servo.SteeringServo`) on every steering state of a robot with steering; ``[input]``
then gives ``steering_commands`` [rad] instead of ``steering_rates``.
"""

from __future__ import annotations

import math
import os
import stat
import sys
from dataclasses import dataclass, field
from importlib import resources
from pathlib import Path
from typing import Any, Callable

import numpy as np

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

from .._suggest import did_you_mean
from .._validate import LARGEST as _LARGEST, SMALLEST as _SMALLEST
from ..model.body import RigidBody
from ..wheeled.drives import CarLike, DifferentialDrive, Mecanum, Omni3, SkidSteer
from ..engine.inputs import Constant, InputTable
from ..engine.integrators import INTEGRATORS
from ..engine.simulate import describe
from ..wheeled.robot import WheeledRobot
from ..wheeled.motors import DCMotor
from ..wheeled.servo import SteeringServo
from ..wheeled.tyres import Coulomb, LinearTyre, MagicFormula
from ..wheeled.wheels import WHEEL_KINDS
from .urdf_robot import WHEEL_OVERRIDES, UrdfRobot, from_urdf

__all__ = [
    "Scenario", "ScenarioError", "load_scenario", "parse_scenario", "default_scenario", "DEFAULT_SCENARIO_TOML",
    "TEMPLATES", "template", "short", "build_robot", "read_scenario_text", "n_steps", "MAX_SCENARIO_BYTES", "LARGEST", "SMALLEST", "MAX_STEPS",
]  # fmt: skip

MAX_SCENARIO_BYTES = 16 * 2**20
"""The largest scenario file read [bytes]."""
LARGEST = _LARGEST
"""No number in a scenario is larger in magnitude (SI units): the library's bound (``_validate``)."""
SMALLEST = _SMALLEST
"""The sizes the model divides by (mass, inertia, wheel radius, castor offset, preset lengths) are at least this."""
MAX_STEPS = 10**12
"""The most steps of ``dt`` in one run (``duration / dt``)."""

TEMPLATES: dict[str, str] = {
    "rigid-body": "the lecture's planar rigid body, its centroid away from its body frame (the default)",
    "differential-drive": "two coaxial driven wheels, the centroid ahead of the axle",
    "mecanum": "four mecanum wheels: driving sideways while turning",
    "omni3": "three omni wheels 120 deg apart",
    "car-like": "rear-wheel drive with Ackermann steering",
    "skid-steer": "four wheels, each side's two geared together, turning by slipping (on Coulomb friction)",
    "custom": "a [[wheels]] list: two driven wheels and a castor",
    "turtlebot3": "a TurtleBot3-Burger-like differential drive read from its URDF ([robot] urdf, needs wmrdyn[urdf])",
    "husky": "a Husky-like four-wheel skid-steer read from its xacro, on Coulomb friction (needs wmrdyn[urdf])",
}
"""The commented scenario templates, one per robot type: name -> what it shows.

Each is the package data file ``wmrdyn/data/examples/NAME.toml``; :func:`template` reads it.
"""


def template(name: str = "rigid-body") -> str:
    """The commented scenario template ``name`` (a key of :data:`TEMPLATES`), as TOML text.

    Parameters
    ----------
    name : str
        One of :data:`TEMPLATES`: ``"rigid-body"`` (default), ``"differential-drive"``,
        ``"mecanum"``, ``"omni3"``, ``"car-like"``, ``"skid-steer"``, ``"custom"``, ``"turtlebot3"`` or ``"husky"``.

    Returns
    -------
    str
        The template, which runs as it is: ``wmrdyn scenario --robot NAME > my.toml``.
    """
    if name not in TEMPLATES:
        raise ValueError(f"name: expected one of {', '.join(TEMPLATES)}, got {short(name)}")
    return resources.files("wmrdyn").joinpath(f"data/examples/{name}.toml").read_text(encoding="utf-8")


DEFAULT_SCENARIO_TOML = template("rigid-body")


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
        Initial eta (x [m], y [m], psi [rad]) in I and xi (u, v [m/s], r [rad/s]) in B; for a wheeled
        robot xi satisfies the wheels' no-slip constraints at the initial steering.
    tau : Constant or InputTable
        The applied force (F_x, F_y [N] in B, M_z [N m]); for a wheeled robot, a force besides the wheels.
    duration, dt : float
        Simulated time and step [s].
    method : str
        Integrator name; ``"auto"`` (the default) is RK4, or ROS2 for a robot on tyres stiffer than
        RK4's stable step at ``dt`` (:func:`wmrdyn.engine.simulate.resolve_method`).
    rtol, atol : float or None
        Tolerances for ``rk45``.
    source : str
        Where the scenario came from (a path, or ``"<default>"``).
    wheel_torques, steering_rates : Constant, InputTable or None
        For a wheeled robot: the driven wheels' torques [N m] and the steering-rate input [rad/s].
    steering_commands : Constant, InputTable or None
        For a robot with ``[actuators.servo]``: the commanded steering states [rad].
    wheel_voltages, duty : Constant, InputTable or None
        For a robot with ``[actuators]``: its motors' voltages [V] or duties in [-1, 1], the one its
        motors take.
    steering : ndarray or None
        For a robot with steerable wheels: the initial steering states [rad].
    coordinates : str or None
        For a rigid body: the integrated state, ``"centroidal"`` or ``"body"`` (None: simulate's default).
    save_every : int or None
        ``[simulation] save_every``: keep every ``save_every``-th step in the output (and the last);
        None where the file does not say (every step).
    inputs : tuple of str
        The ``[input]`` keys the file gives (``"tau"``, ``"wheel_torques"``, ``"wheel_voltages"``, ``"duty"``, ``"steering_rates"``);
        the others are zero (but the one a controller drives).
    controller : object or None
        The ``[controller]`` (a controller of :mod:`wmrdyn.control` on the file's robot), which
        gives the input named by its ``input_name``; None without the table.
    drive : object or None
        A pure-pursuit ``[controller]``'s speed PI (:class:`wmrdyn.control.SpeedPI`), which gives the
        driven wheels' input; None otherwise.
    warnings : tuple of str
        Things that the run accepts but the user should know, each one line naming its table and
        key (e.g. a centre of mass outside the wheels' support polygon).
    """

    robot: Any
    pose: np.ndarray
    velocity: np.ndarray
    tau: Any
    duration: float
    dt: float
    method: str = "auto"
    rtol: float | None = None
    atol: float | None = None
    source: str = "<string>"
    wheel_torques: Any = None
    wheel_voltages: Any = None
    duty: Any = None
    steering: Any = None
    steering_rates: Any = None
    steering_commands: Any = None
    coordinates: str | None = None
    save_every: int | None = None
    inputs: tuple = ()
    warnings: tuple = field(default=())
    controller: Any = None
    drive: Any = None

    def simulation_options(self) -> dict:
        """Keyword arguments for :func:`wmrdyn.simulate` (all but the model).

        ``save_every`` is among them only where the scenario sets it.
        """
        options = dict(
            duration=self.duration,
            dt=self.dt,
            pose=self.pose,
            velocity=self.velocity,
            tau=self.tau,
            method=self.method,
            rtol=self.rtol,
            atol=self.atol,
        )
        for name in (
            "wheel_torques",
            "wheel_voltages",
            "duty",
            "steering",
            "steering_rates",
            "steering_commands",
            "coordinates",
            "save_every",
        ):
            if getattr(self, name) is not None:
                options[name] = getattr(self, name)
        for computed in (self.controller, self.drive):
            if computed is not None:
                options[computed.input_name] = computed
        return options

    @property
    def n_steps(self) -> int:
        """The number of steps of ``dt`` to ``duration`` (the last one may be shorter), as ``time_grid`` lays them out."""
        return n_steps(self.duration, self.dt)


def n_steps(duration: float, dt: float) -> int:
    """The number of steps of ``dt`` from 0 to ``duration``, counted without building the time grid.

    The same count as :func:`wmrdyn.engine.simulate.time_grid`: steps at 0, dt, 2 dt, ... and a last, shorter
    one where ``duration`` is not a multiple of ``dt``.

    Parameters
    ----------
    duration, dt : float
        Simulated time and step [s], > 0, with ``duration / dt`` at most :data:`MAX_STEPS`.
    """
    n = int(math.floor(duration / dt * (1 + 1e-12)))
    return n + 1 if duration - n * dt > 1e-9 * dt else max(n, 1)


# -- short values in messages ------------------------------------------------------------------------


def short(value, limit: int = 60) -> str:
    """``value`` as a message quotes it: TOML-like, at most about ``limit`` characters.

    A long list shows its first and last entries and its length, a long string its start; so a
    message about a list of a million numbers stays one short line.

    Parameters
    ----------
    value : object
        What to show (numbers, strings, lists, tables, arrays).
    limit : int
        About the longest text returned.
    """
    return _short(value, limit, 0)


def _short(value, limit: int, depth: int) -> str:
    if isinstance(value, np.ndarray):
        value = value.tolist()
    if isinstance(value, (list, tuple)):
        if depth >= 3:
            return "[...]"
        n = len(value)
        shown = [_short(v, 20, depth + 1) for v in (value if n <= 6 else list(value[:3]) + list(value[-1:]))]
        inner = ", ".join(shown) if n <= 6 else ", ".join(shown[:3]) + ", ..., " + shown[-1]
        text = f"[{inner}]" + ("" if n <= 6 else f" ({n} entries)")
    elif isinstance(value, dict):
        if depth >= 3:
            return "{...}"
        items = list(value.items())
        inner = ", ".join(f"{_key(k, 20)} = {_short(v, 20, depth + 1)}" for k, v in items[:3])
        text = "{" + inner + (", ..." if len(items) > 3 else "") + "}"
    elif isinstance(value, bool):
        text = "true" if value else "false"
    elif isinstance(value, (float, np.floating)):
        text = repr(float(value))  # the shortest text that reads back the same float, or a shorter one
        if len(text) > 10 and float(f"{float(value):g}") == float(value):
            text = f"{float(value):g}"
    elif isinstance(value, str):
        text = repr(value) if len(value) <= limit else repr(value[: max(limit - 20, 8)]) + f"... ({len(value)} characters)"
        return text
    else:
        text = repr(value)
    if len(text) > limit + 30:
        text = text[:limit] + "..."
    return text


def _key(name, limit: int = 40) -> str:
    """A key or table name as a message shows it: bare where short, else cut."""
    name = str(name)
    return name if len(name) <= limit else name[: limit - 3] + "..."


# -- field readers: each names "[table] key" in its error -------------------------------------------


def _where(table: str, key: str) -> str:
    return f"[{table}] {_key(key)}"


def _number(table: str, key: str, value, *, positive: bool = False, size: bool = False) -> float:
    """A finite number of magnitude <= LARGEST; ``positive``: > 0; ``size``: > 0 and >= SMALLEST."""
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ScenarioError(f"{_where(table, key)}: expected a number, got {short(value)} ({type(value).__name__})")
    try:
        value = float(value)
    except OverflowError:  # a TOML integer beyond the float range
        value = math.inf if value > 0 else -math.inf
    if not np.isfinite(value):
        raise ScenarioError(f"{_where(table, key)}: expected a finite number, got {short(value)}")
    if (positive or size) and value <= 0:
        raise ScenarioError(f"{_where(table, key)}: expected a number > 0, got {short(value)}")
    if abs(value) > LARGEST or (size and value < SMALLEST):
        low = f"from {SMALLEST:g} to" if size else "of magnitude at most"
        raise ScenarioError(f"{_where(table, key)}: expected a number {low} {LARGEST:g} (SI units), got {short(value)}")
    return value


def _numbers(table: str, key: str, value, size: int) -> np.ndarray:
    if not isinstance(value, list) or len(value) != size:
        raise ScenarioError(f"{_where(table, key)}: expected a list of {size} numbers, got {short(value)}")
    return np.array([_number(table, f"{key}[{i}]", x) for i, x in enumerate(value)], dtype=float).reshape(size)


def _matrix(table: str, key: str, value, width: int) -> np.ndarray:
    if not isinstance(value, list) or not value or not all(isinstance(row, list) for row in value):
        raise ScenarioError(f"{_where(table, key)}: expected a list of rows of {width} numbers, got {short(value)}")
    return np.array([_numbers(table, f"{key}[{i}]", row, width) for i, row in enumerate(value)], dtype=float).reshape(len(value), width)


def _string(table: str, key: str, value, choices) -> str:
    if not isinstance(value, str) or value not in choices:
        raise ScenarioError(
            f"{_where(table, key)}: expected one of {', '.join(map(repr, choices))}, got {short(value)}{did_you_mean(value, choices)}"
        )
    return value


def _integer(table: str, key: str, value, *, minimum: int, maximum: int = 2**53) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not minimum <= value <= maximum:
        top = "2**53" if maximum == 2**53 else maximum
        raise ScenarioError(f"{_where(table, key)}: expected an integer from {minimum} to {top}, got {short(value)}")
    return value


def _table(data: dict, name: str, *, required: bool = True) -> dict:
    if name not in data:
        if required:
            raise ScenarioError(f"[{name}]: missing table")
        return {}
    value = data[name]
    if not isinstance(value, dict):
        raise ScenarioError(f"[{name}]: expected a table, got {short(value)}")
    return value


def _keys(table: str, data: dict, required: set, optional: set = frozenset()) -> None:
    unknown = sorted(set(data) - required - set(optional))
    if unknown:
        allowed = ", ".join(sorted(required | set(optional)))
        hint = did_you_mean(unknown[0], required | set(optional))
        raise ScenarioError(f"{_where(table, unknown[0])}: unknown key (expected one of: {allowed}){hint}")
    missing = sorted(required - set(data))
    if missing:
        raise ScenarioError(f"{_where(table, missing[0])}: missing key")


# -- robot types: each reads its [robot] table -------------------------------------------------------


# Each parser reads its [robot] table and the [[wheels]] list (None when the file has none).

_CHASSIS = {"mass", "inertia", "centroid"}
_WHEEL_PARAMETERS = {"wheel_mass", "wheel_spin_inertia", "wheel_yaw_inertia"}


def _chassis(robot: dict) -> RigidBody:
    return RigidBody(
        mass=_number("robot", "mass", robot["mass"], size=True),
        inertia=_number("robot", "inertia", robot["inertia"], size=True),
        centroid=_numbers("robot", "centroid", robot["centroid"], 2),
    )


def _rigid_body(robot: dict, wheels: list | None = None, ground=None, chassis=None, actuators=None, servo=None):
    """A rigid body; with a [[wheels]] list, that body (the chassis) on those wheels (on ``ground``)."""
    _keys("robot", robot, _CHASSIS, {"type", "cg_height", "gravity"} if wheels is not None else {"type"})
    chassis = _chassis(robot) if chassis is None else chassis
    if wheels is None:
        return chassis
    parsed = [_wheel(i, entry) for i, entry in enumerate(wheels)]
    try:
        return WheeledRobot(chassis, parsed, ground=ground, actuators=actuators, servo=servo, **_support(robot))
    except ValueError as exc:
        raise ScenarioError(f"[[wheels]] {exc}") from None


_WHEEL_KEYS = {
    "fixed": ({"position", "radius"}, {"orientation", "mass", "spin_inertia", "yaw_inertia", "driven"}),
    "steerable": ({"position", "radius"}, {"orientation", "mass", "spin_inertia", "yaw_inertia", "driven"}),
    "swedish": ({"position", "radius", "roller_angle"}, {"orientation", "mass", "spin_inertia", "yaw_inertia", "driven"}),
    "castor": ({"position", "radius", "offset"}, {"orientation"}),
}
_WHEEL_SIZES = {"radius", "offset"}  # divided by: at least SMALLEST where > 0 (the wheel itself refuses <= 0)


def _wheel(index: int, entry):
    table = f"wheels[{index}]"
    if not isinstance(entry, dict):
        raise ScenarioError(f"[{table}]: expected a table, got {short(entry)}")
    kind = _string(table, "kind", entry.get("kind"), tuple(_WHEEL_KEYS))
    required, optional = _WHEEL_KEYS[kind]
    _keys(table, entry, required | {"kind"}, optional)
    args = {
        key: _number(table, key, entry[key]) for key in sorted(required | optional) if key in entry and key not in ("position", "driven")
    }
    for key in _WHEEL_SIZES & set(args):
        if 0 < args[key] < SMALLEST:
            raise ScenarioError(f"[{table}] {key}: expected a number from {SMALLEST:g} to {LARGEST:g} (SI units), got {short(args[key])}")
    args["position"] = _numbers(table, "position", entry["position"], 2)
    args.setdefault("orientation", 0.0)
    if "driven" in entry:
        if not isinstance(entry["driven"], bool):
            raise ScenarioError(f"[{table}] driven: expected true or false, got {short(entry['driven'])}")
        args["driven"] = entry["driven"]
    try:
        return WHEEL_KINDS[kind](**args)
    except ValueError as exc:
        raise ScenarioError(f"[{table}] {exc}") from None


def _support(robot: dict) -> dict:
    """[robot] cg_height [m] and gravity [m/s^2], where the file gives them: the normal loads on a tyre law."""
    out = {"cg_height": _cg_height(robot)}
    if "gravity" in robot:
        out["gravity"] = _number("robot", "gravity", robot["gravity"], size=True)
    return out


def _cg_height(robot: dict) -> float:
    """[robot] cg_height [m] (default 0): the centroid's height, for the load transfer on a tyre law."""
    if "cg_height" not in robot:
        return 0.0
    h = _number("robot", "cg_height", robot["cg_height"])
    if h < 0:
        raise ScenarioError(f"[robot] cg_height: expected a height >= 0 m, got {short(h)}")
    return h


_CASTOR_KEYS = {"castor", "castor_radius", "castor_offset"}


def _castors(robot: dict) -> dict:
    """A differential drive's [robot] castor = [x, y] or [[x, y], ...] (pivots [m] in B), castor_radius and
    castor_offset [m], where the file gives them (their combinations are the preset's to check)."""
    out = {key: _number("robot", key, robot[key], size=True) for key in ("castor_radius", "castor_offset") if key in robot}
    if "castor" in robot:
        value = robot["castor"]
        if isinstance(value, list) and value and all(isinstance(row, list) for row in value):
            out["castor"] = [tuple(_numbers("robot", f"castor[{i}]", row, 2).tolist()) for i, row in enumerate(value)]
        elif isinstance(value, list) and len(value) == 2 and not any(isinstance(x, list) for x in value):
            out["castor"] = tuple(_numbers("robot", "castor", value, 2).tolist())
        else:
            raise ScenarioError(f"[robot] castor: expected a pivot [x, y] in B [m] or a list of them [[x, y], ...], got {short(value)}")
    return out


def _preset(cls, geometry: tuple[str, ...], extra: tuple[set, Callable[[dict], dict]] | None = None):
    """The parser of a preset's [robot] table: its geometry keys, the wheel parameters and, where given,
    ``extra``: further optional keys and the function that reads them into keywords of ``cls``."""
    keys, read = extra if extra is not None else (set(), lambda robot: {})

    def parse(robot: dict, wheels: list | None = None, ground=None, chassis=None, actuators=None, servo=None):
        if wheels is not None:
            raise ScenarioError(f'[[wheels]]: a wheel list goes with [robot] type = "rigid-body", not {short(robot["type"])}')
        _keys("robot", robot, _CHASSIS | {"type", "wheel_radius"} | set(geometry), _WHEEL_PARAMETERS | {"cg_height", "gravity"} | keys)
        sizes = [_number("robot", key, robot[key], size=True) for key in ("wheel_radius",) + geometry]
        options = {key: _number("robot", key, robot[key]) for key in sorted(_WHEEL_PARAMETERS) if key in robot}
        if servo is not None:  # (only a preset with steering takes one)
            options["servo"] = servo
        return cls(
            _chassis(robot) if chassis is None else chassis,
            *sizes,
            **options,
            **read(robot),
            ground=ground,
            actuators=actuators,
            **_support(robot),
        )

    parse.__doc__ = f"[robot] type = {cls.__name__}: chassis, wheel_radius, {', '.join(geometry)}."
    return parse


ROBOT_TYPES: dict[str, Callable[..., Any]] = {
    "rigid-body": _rigid_body,
    "differential-drive": _preset(DifferentialDrive, ("half_track",), (_CASTOR_KEYS, _castors)),
    "mecanum": _preset(Mecanum, ("half_length", "half_width")),
    "omni3": _preset(Omni3, ("radius",)),
    "car-like": _preset(CarLike, ("wheelbase", "half_track")),
    "skid-steer": _preset(SkidSteer, ("half_length", "half_track")),
}


_GROUND_KEYS = {
    "ideal": (set(), set()),
    "linear": ({"longitudinal_stiffness", "cornering_stiffness"}, {"friction", "min_speed"}),
    "magic-formula": ({"B", "C", "D", "E"}, {"lateral", "min_speed"}),
    "coulomb": ({"friction"}, {"slip_speed", "combined"}),
}


def _ground(data: dict):
    """The [ground] table: None (ideal rolling, also without the table) or a tyre law."""
    table = _table(data, "ground", required=False)
    if not table:
        return None
    model = _string("ground", "model", table.get("model"), tuple(_GROUND_KEYS))
    required, optional = _GROUND_KEYS[model]
    _keys("ground", table, required | {"model"}, optional)
    if model == "ideal":
        return None
    # every coefficient but the curvature E is a positive size (a stiffness, a peak, a speed divided by)
    args = {key: _number("ground", key, table[key], size=key != "E")
            for key in sorted(required | optional) if key in table and key not in ("lateral", "combined")}  # fmt: skip
    if "combined" in table:
        if not isinstance(table["combined"], bool):
            raise ScenarioError(f"[ground] combined: expected true or false, got {short(table['combined'])}")
        args["combined"] = table["combined"]
    if "lateral" in table:
        lateral = _numbers("ground", "lateral", table["lateral"], 4)
        for i, name in enumerate("BCD"):  # sizes, as the longitudinal ones
            _number("ground", f"lateral[{i}] ({name})", float(lateral[i]), size=True)
        args["lateral"] = tuple(lateral.tolist())
    law = {"linear": LinearTyre, "magic-formula": MagicFormula, "coulomb": Coulomb}[model]
    try:
        return law(**args)
    except ValueError as exc:
        raise ScenarioError(f"[ground] {exc}") from None


def _robot_type(data: dict) -> str:
    return data["robot"].get("type", "rigid-body")


_OVERRIDE_FLAGS = {"driven"}
_OVERRIDE_TEXT = {"kind"}


def _urdf_robot(robot: dict, wheels: list | None, ground, chassis=None, actuators=None):
    """[robot] urdf = "FILE": the robot its description file gives (:func:`wmrdyn.io.urdf_robot.from_urdf`),
    with ``base_link``, ``cg_height``, ``gravity``, ``coupled`` (groups of joint names) and overrides by
    joint name, ``[robot.wheels.JOINT]`` tables of the keys of :data:`wmrdyn.io.urdf_robot.WHEEL_OVERRIDES`."""
    _keys("robot", robot, {"urdf"}, {"base_link", "wheels", "cg_height", "gravity", "coupled"})
    if wheels is not None:
        raise ScenarioError(
            "[[wheels]]: a wheel list does not go with [robot] urdf; change a wheel by its joint name, [robot.wheels.JOINT]"
        )
    source = robot["urdf"]
    if not isinstance(source, str) or not source.strip():
        raise ScenarioError(f"[robot] urdf: expected the path of a URDF or xacro file, got {short(source)}")
    options = _support(robot)
    if "base_link" in robot:
        if not isinstance(robot["base_link"], str):
            raise ScenarioError(f"[robot] base_link: expected a link name, got {short(robot['base_link'])}")
        options["base_link"] = robot["base_link"]
    if "coupled" in robot:
        groups = robot["coupled"]
        if not isinstance(groups, list) or not all(isinstance(g, list) and all(isinstance(n, str) for n in g) for g in groups):
            raise ScenarioError(f"[robot] coupled: expected a list of lists of joint names, got {short(groups)}")
        options["coupled"] = groups
    overrides = {}
    table = robot.get("wheels", {})
    if not isinstance(table, dict):
        raise ScenarioError(f"[robot] wheels: expected tables [robot.wheels.JOINT] of a wheel's fields, got {short(table)}")
    for joint, entry in table.items():
        where = f"robot.wheels.{_key(joint)}"
        if not isinstance(entry, dict):
            raise ScenarioError(f"[{where}]: expected a table of the wheel's fields, got {short(entry)}")
        spec = {}
        for key, value in entry.items():
            if key in _OVERRIDE_TEXT:
                spec[key] = _string(where, key, value, tuple(WHEEL_OVERRIDES))
            elif key in _OVERRIDE_FLAGS:
                if not isinstance(value, bool):
                    raise ScenarioError(f"[{where}] {key}: expected true or false, got {short(value)}")
                spec[key] = value
            elif key == "position":
                spec[key] = tuple(_numbers(where, key, value, 2).tolist())
            else:
                spec[key] = _number(where, key, value, size=key in _WHEEL_SIZES)
        overrides[joint] = spec
    try:
        built = from_urdf(source, wheels=overrides, ground=ground, actuators=actuators, **options)
    except ImportError as exc:
        raise ScenarioError(f"[robot] urdf: {exc}") from None
    except (ValueError, TypeError) as exc:
        raise ScenarioError(f"[robot] urdf: {' '.join(str(exc).split())}") from None
    if chassis is None:
        return built
    return UrdfRobot(chassis, built.wheels, joints=built.joints, supports=built.supports, ignored=built.ignored, source=built.source,
                     linkage=built.linkage, ground=built.ground, gravity=built.gravity, cg_height=built.cg_height, coupled=built.coupled,
                     actuators=built.actuators)  # fmt: skip


def _robot(data: dict, chassis=None):
    robot = _table(data, "robot")
    actuators, servo = _actuators(data), _servo(data)
    if servo is not None and ("urdf" in robot or robot.get("type", "rigid-body") not in ("car-like", "rigid-body")):
        raise ScenarioError(
            '[actuators.servo]: a steering servo needs a robot with steering ([robot] type = "car-like", or steerable [[wheels]])'
        )
    if servo is not None and "urdf" not in robot and robot.get("type", "rigid-body") == "rigid-body" and data.get("wheels") is None:
        raise ScenarioError("[actuators.servo]: a steering servo turns steerable wheels ([[wheels]] under a rigid body)")
    if "urdf" in robot:
        return _urdf_robot(robot, data.get("wheels"), _ground(data), chassis=chassis, actuators=actuators)
    kind = _string("robot", "type", robot.get("type", "rigid-body"), tuple(ROBOT_TYPES))
    wheels = data.get("wheels")
    if wheels is not None and (not isinstance(wheels, list) or not wheels):
        raise ScenarioError(f"[[wheels]]: expected a list of wheel tables ([[wheels]] ...), got {short(wheels)}")
    ground = _ground(data)
    if ground is not None and kind == "rigid-body" and wheels is None:
        raise ScenarioError("[ground] model: a tyre law needs wheels (a preset [robot] type, or [[wheels]] under a rigid body)")
    if actuators is not None and kind == "rigid-body" and wheels is None:
        raise ScenarioError("[actuators]: motors drive wheels (a preset [robot] type, or [[wheels]] under a rigid body)")
    try:
        return ROBOT_TYPES[kind](
            robot, wheels, ground, chassis=chassis, actuators=actuators, **({"servo": servo} if servo is not None else {})
        )
    except ScenarioError as exc:
        if servo is not None and str(exc).startswith("[[wheels]] servo: "):
            raise ScenarioError(f"[actuators.servo] {str(exc)[len('[[wheels]] servo: ') :]}") from None
        raise
    except NotImplementedError as exc:
        raise ScenarioError(f"[actuators] {exc}") from None


_ACTUATOR_CONSTANTS = {"torque_constant", "resistance", "voltage_limit"}
_ACTUATOR_DATASHEET = {"voltage", "stall_torque", "no_load_speed"}
_ACTUATOR_OPTIONS = {"back_emf_constant", "inductance", "gear_ratio", "efficiency", "rotor_inertia", "viscous_friction",
                     "coulomb_friction", "friction_speed", "current_limit", "input"}  # fmt: skip
_ACTUATOR_SIZES = {"torque_constant", "resistance", "voltage_limit", "voltage", "stall_torque", "no_load_speed", "stall_current",
                   "back_emf_constant", "gear_ratio", "efficiency", "friction_speed", "current_limit"}  # fmt: skip


def _actuators(data: dict):
    """The [actuators] table: None, one DCMotor for every driven wheel (its constants or its datasheet), or,
    with ``[[actuators.motors]]``, one DCMotor per driven wheel, in the robot's order of its driven wheels."""
    table = {key: value for key, value in _table(data, "actuators", required=False).items() if key != "servo"}
    if not table:
        return None
    if "motors" not in table:
        return _motor("actuators", table)
    motors = table["motors"]
    if set(table) != {"motors"}:
        other = sorted(set(table) - {"motors"})
        raise ScenarioError(f"[actuators] {other[0]}: give each motor's keys in its own [[actuators.motors]] table, not beside them")
    if not isinstance(motors, list) or not motors or not all(isinstance(m, dict) for m in motors):
        raise ScenarioError(f"[actuators] motors: expected [[actuators.motors]] tables, one per driven wheel, got {short(motors)}")
    return [_motor(f"actuators.motors[{k}]", m) for k, m in enumerate(motors)]


def _motor(label: str, table: dict):
    """One DCMotor from a table of its constants or its datasheet; errors say ``[label] key: ...``."""
    datasheet = bool(_ACTUATOR_DATASHEET & set(table))
    if datasheet:
        _keys(label, table, _ACTUATOR_DATASHEET, _ACTUATOR_OPTIONS | {"stall_current", "output", "voltage_limit"})
    else:
        _keys(label, table, _ACTUATOR_CONSTANTS, _ACTUATOR_OPTIONS)
    args = {}
    for key, value in table.items():
        if key == "input":
            args[key] = _string(label, key, value, ("voltage", "duty"))
        elif key == "output":
            if not isinstance(value, bool):
                raise ScenarioError(f"[{label}] output: expected true or false, got {short(value)}")
            args[key] = value
        else:
            args[key] = _number(label, key, value, size=key in _ACTUATOR_SIZES)
    try:
        if datasheet:
            return DCMotor.from_datasheet(args.pop("voltage"), args.pop("stall_torque"), args.pop("no_load_speed"), **args)
        return DCMotor(args.pop("torque_constant"), args.pop("resistance"), args.pop("voltage_limit"), **args)
    except (ValueError, NotImplementedError) as exc:
        raise ScenarioError(f"[{label}] {exc}") from None


_SERVO_KEYS = {"time_constant": "[s]", "natural_frequency": "[rad/s]", "damping": "", "rate_limit": "[rad/s]", "angle_limit": "[rad]"}


def _servo(data: dict):
    """The [actuators.servo] table: None, or one SteeringServo for every steering state."""
    table = _table(data, "actuators", required=False).get("servo")
    if table is None:
        return None
    if not isinstance(table, dict):
        raise ScenarioError(
            f"[actuators] servo: expected a table [actuators.servo] of time_constant (or natural_frequency and damping), rate_limit, "
            f"angle_limit, got {short(table)}"
        )
    # a first-order lag (time_constant) or a second-order servo (natural_frequency and damping)
    second = bool({"natural_frequency", "damping"} & set(table)) and "time_constant" not in table
    lag = {"natural_frequency", "damping"} if second else {"time_constant"}
    _keys("actuators.servo", table, lag, {"time_constant", "natural_frequency", "damping", "rate_limit", "angle_limit"} - lag)
    args = {key: _number("actuators.servo", key, value, size=True) for key, value in table.items()}
    try:
        return SteeringServo(**args)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"[actuators.servo] {exc}") from None


def build_robot(data: dict, *, chassis) -> Any:
    """The robot of a scenario whose own validation has passed, on a chassis given as a RigidBody.

    The sweeps' way to run many robots of one scenario in one batch: ``chassis`` carries (N,) arrays of
    masses, inertias and centroids, and the rest of the robot (its type, wheels, ground) is the
    scenario's.

    Parameters
    ----------
    data : dict
        A scenario, as ``tomllib`` reads it, that :func:`parse_scenario` accepts.
    chassis : RigidBody
        Replaces ``[robot] mass`` [kg], ``inertia`` [kg m^2] and ``centroid`` [m] (in B); batched
        parameters give one robot per entry.

    Returns
    -------
    RigidBody or WheeledRobot
        ``chassis`` itself for a rigid body without wheels, else the scenario's robot on it.
    """
    return _robot(data, chassis=chassis)


def _input(data: dict, robot) -> dict:
    """The input signals: tau, and for a wheeled robot wheel_torques and steering_rates (the robot's inputs,
    by the kinds its description names: its wheels' command, wheel_torques or its motors', and its steering's)."""
    table = _table(data, "input", required=False)
    sizes = {"tau": 3, **{name: size for name, size in describe(robot).inputs if name != "tau"}}
    command = next((key for key in ("wheel_torques", "wheel_voltages", "duty") if key in sizes), None)
    steer = next((key for key in ("steering_rates", "steering_commands") if key in sizes), None)
    if steer is not None:
        other = "steering_commands" if steer == "steering_rates" else "steering_rates"
        if other in table:
            why = ("its steering follows the [actuators.servo], whose input is steering_commands [rad]" if steer == "steering_commands"
                   else "it has no [actuators.servo], its steering input is steering_rates [rad/s]")  # fmt: skip
            raise ScenarioError(f"[input] {other}: this robot does not take {other}: {why}")
    if command is not None:
        for key in ("wheel_torques", "wheel_voltages", "duty"):
            if key in table and key != command:
                why = (f"its wheels are driven by the [actuators] motors, whose input is {command}" if command != "wheel_torques"
                       else "it has no [actuators] motors, its input is wheel_torques")  # fmt: skip
                raise ScenarioError(f"[input] {key}: this robot does not take {key}: {why}")
    command = command or "wheel_torques"
    for key, what in (
        ("wheel_torques", "a robot on wheels (a preset type, or [[wheels]] under a rigid body)"),
        ("steering_rates", "a robot with steerable wheels"),
    ):
        if key in table and key not in sizes:
            raise ScenarioError(f"[input] {key}: only {what} takes {key}; this [robot] type = {short(_robot_type(data))} has none")
    _keys("input", table, set(), set(sizes) | {"times"})
    if "times" not in table:
        signals = {key: Constant(_numbers("input", key, table[key], size)) for key, size in sizes.items() if key in table}
        signals.setdefault("tau", Constant(np.zeros(3)))
        return signals
    times = table["times"]
    if not isinstance(times, list) or not times:
        raise ScenarioError(f"[input] times: expected a non-empty list of numbers, got {short(times)}")
    times = np.array([_number("input", f"times[{i}]", x) for i, x in enumerate(times)])
    if not any(key in table for key in sizes):
        first = command if command in sizes else "tau"
        raise ScenarioError(f"[input] {first}: missing key (a table needs one row of {' or '.join(sizes)} per time)")
    if np.any(np.diff(times) <= 0):
        k = int(np.argmax(np.diff(times) <= 0)) + 1
        raise ScenarioError(
            f"[input] times: expected strictly increasing times, got times[{k}] = {short(times[k])} after times[{k - 1}] = {short(times[k - 1])}"
        )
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


# -- [controller]: a controller of wmrdyn.control on the file's robot --------------------------------

_REFERENCE_KEYS = {  # type -> (the Reference's class name, its keys: name -> vector size, 0 a number)
    "line": ("Line", {"start": 2, "heading": 0, "speed": 0}),
    "circle": ("Circle", {"centre": 2, "radius": 0, "speed": 0, "phase": 0}),
    "figure-eight": ("FigureEight", {"centre": 2, "size": 0, "period": 0}),
}
_CONTROLLER_KEYS = {  # type -> (class name, gains: name -> vector size (0 a number), takes a constant velocity)
    "computed-torque": ("ComputedTorque", {"kp": 3, "kd": 3}, False),
    "tracking": ("Tracking", {"k": 3, "kv": 0}, False),
    "velocity-pid": ("VelocityPID", {"kp": 3, "ki": 3, "kd": 3, "derivative_bandwidth": 0}, True),
    "pure-pursuit": ("PurePursuit", {"lookahead_time": 0, "steering_gain": 0, "lock": 0}, False),
    "pose-regulation": ("PoseRegulation", {"goal": 3, "gamma": 0, "k": 0, "h": 0, "kv": 0}, False),
    "turn-in-place": ("TurnInPlace", {"heading": 0, "position": 2, "k_psi": 0, "max_rate": 0, "kp": 0, "ki": 0, "kx": 0, "ku": 0}, False),
}
_GOALS = {"pose-regulation": "goal", "turn-in-place": "heading"}
"""The controllers that go to a goal of their own (a key of theirs, required) instead of following a reference."""
_DRIVE_KEYS = {"kp": 0, "ki": 0, "position_gain": 0, "limit": 0}
"""A pure-pursuit [controller]'s speed PI on the driven wheels (:class:`wmrdyn.control.SpeedPI`): its keys."""
_BUILT: dict = {}
"""The controllers built from [controller] tables, by their file's robot and table: one object (and so
one compiled closed-loop kernel) per process for each, however often a scenario is parsed (a sweep
parses its scenario once per chunk)."""


def _gain(table: str, key: str, value, size: int):
    if size and not isinstance(value, (int, float)):
        return _numbers(table, key, value, size)
    return _number(table, key, value)


def _reference(table: dict):
    from .. import control

    _keys("controller.reference", table, {"type"}, set().union(*(keys for _, keys in _REFERENCE_KEYS.values())))
    kind = _string("controller.reference", "type", table["type"], tuple(_REFERENCE_KEYS))
    name, keys = _REFERENCE_KEYS[kind]
    _keys("controller.reference", table, {"type"}, set(keys))
    args = {key: (_numbers("controller.reference", key, table[key], size) if size else _number("controller.reference", key, table[key]))
            for key, size in keys.items() if key in table}  # fmt: skip
    try:
        return getattr(control, name)(**{k: tuple(v) if np.ndim(v) else v for k, v in args.items()})
    except ValueError as exc:
        raise ScenarioError(f"[controller.reference] {exc}") from None


def _controller(data: dict):
    """The [controller] table: (a controller of :mod:`wmrdyn.control` whose model is the file's robot, and
    for ``type = "pure-pursuit"`` the :class:`~wmrdyn.control.SpeedPI` on its driven wheels, else None)."""
    import json

    from .. import control

    table = _table(data, "controller")
    if "type" not in table:
        raise ScenarioError(f"[controller] type: missing key (expected one of {', '.join(map(repr, _CONTROLLER_KEYS))})")
    kind = _string("controller", "type", table["type"], tuple(_CONTROLLER_KEYS))
    name, gains, constant = _CONTROLLER_KEYS[kind]
    drive = _DRIVE_KEYS if kind == "pure-pursuit" else {}
    optional = (
        set(gains) | set(drive) | ({"reference"} if kind not in _GOALS else set()) | ({"velocity", "feedforward"} if constant else set())
    )
    _keys("controller", table, {"type"}, optional)
    key = json.dumps([data.get("robot"), data.get("wheels"), data.get("ground"), table], sort_keys=True, default=str)
    if key in _BUILT:
        return _BUILT[key]
    args = {g: _gain("controller", g, table[g], size) for g, size in gains.items() if g in table}
    if kind in _GOALS:
        if _GOALS[kind] not in table:
            raise ScenarioError(f"[controller] {_GOALS[kind]}: missing key (a {kind} controller goes to it)")
    elif "reference" in table:
        if constant and "velocity" in table:
            raise ScenarioError("[controller] velocity: give a constant velocity or a [controller.reference] path, not both")
        reference = table["reference"]
        if not isinstance(reference, dict):
            raise ScenarioError(f"[controller] reference: expected a table [controller.reference] with a type, got {short(reference)}")
        args["reference"] = _reference(reference)
    elif constant:
        args["reference"] = tuple(_numbers("controller", "velocity", table.get("velocity", [0.0, 0.0, 0.0]), 3))
    else:
        raise ScenarioError(
            f"[controller.reference]: missing table (a {kind} controller follows a path: type = {', '.join(map(repr, _REFERENCE_KEYS))})"
        )
    if "feedforward" in table:
        if not isinstance(table["feedforward"], bool):
            raise ScenarioError(f"[controller] feedforward: expected true or false, got {short(table['feedforward'])}")
        args["feedforward"] = table["feedforward"]
    drive_gains = {g: _number("controller", g, table[g]) for g in drive if g in table}
    try:
        built = getattr(control, name)(_robot(data), **args)
        if drive:  # the speed along the same reference
            built = (built, control.SpeedPI(_robot(data), args["reference"], **drive_gains))
        else:
            built = (built, None)
    except (TypeError, ValueError) as exc:
        raise ScenarioError(f"[controller] {' '.join(str(exc).split())}") from None
    _BUILT[key] = built
    return built


# -- checks of the whole: admissible initial velocity, support polygon --------------------------------


def _vector(values) -> str:
    return short([float(f"{v:.6g}") + 0.0 for v in np.asarray(values, dtype=float).ravel()])


def _check_admissible(robot, pose: np.ndarray, velocity: np.ndarray, steering) -> None:
    """``[initial] velocity`` must be one the robot admits (on ideal rolling: the no-slip constraints A xi = 0
    at the initial steering).

    The robot's own check, its description's ``start`` (the one :func:`wmrdyn.simulate` runs), in the
    scenario's words.
    """
    values = {"pose": pose, "velocity": velocity} | ({} if steering is None else {"steering": steering})
    try:
        describe(robot).start(values)
    except ValueError as exc:
        raise ScenarioError(f"[initial] {exc}") from None


def _outside(polygon: np.ndarray, point: np.ndarray, tol: float) -> bool:
    """Whether ``point`` lies outside the convex counter-clockwise ``polygon`` by more than ``tol``."""
    edges = np.roll(polygon, -1, axis=0) - polygon
    lengths = np.hypot(edges[:, 0], edges[:, 1])
    rel = point - polygon
    # the signed distance of the point to the left of each edge: all >= -tol inside
    distance = (edges[:, 0] * rel[:, 1] - edges[:, 1] * rel[:, 0]) / lengths
    return bool(np.any(distance < -tol))


def _tipping(robot) -> list[str]:
    """A warning where the centre of mass lies outside the wheels' support polygon.

    Only for layouts of 3 or more wheels whose contacts span a polygon: a robot on 2 wheels (a
    differential drive without its castor) has a segment for support and is assumed balanced by a
    support the model leaves out (a castor, a skid), so it gets no warning.
    """
    support = getattr(robot, "support_polygon", None)  # a robot on wheels: their contacts' convex hull
    if not callable(support) or len(robot.wheels) < 3:
        return []
    polygon = support()
    if len(polygon) < 3:
        return []
    com = np.broadcast_to(np.asarray(robot.body.centroid, dtype=float), (2,))
    scale = float(np.max(np.abs(polygon))) or 1.0
    com = np.where(np.abs(com) < 1e-12 * max(scale, float(np.max(np.abs(com)))), 0.0, com)  # no 1e-19 noise
    if not _outside(polygon, com, 1e-9 * scale):
        return []
    given = np.broadcast_to(np.asarray(robot.chassis.centroid, dtype=float), (2,))
    corners = ", ".join(f"({x:.4g}, {y:.4g})" for x, y in polygon[:8]) + (", ..." if len(polygon) > 8 else "")
    return [
        f"[robot] centroid = {_vector(given)}: the centre of mass (with the wheels) at {_vector(com)} m "
        f"lies outside the support polygon of the wheels' contacts [{corners}] m: the robot would tip over "
        f"(the planar model simulates it as if it stayed upright)"
    ]


def parse_scenario(data: dict, *, source: str = "<string>") -> Scenario:
    """Validate a scenario given as the dict that ``tomllib`` reads.

    Parameters
    ----------
    data : dict
        The tables ``robot``, ``wheels``, ``initial``, ``input`` and ``simulation``.
    source : str
        Where it came from, kept as :attr:`Scenario.source`.

    Raises
    ------
    ScenarioError
        Naming the table and key at fault and what was expected.
    """
    if not isinstance(data, dict):
        raise ScenarioError(f"expected the tables of a scenario, got {short(data)}")
    tables = ("robot", "wheels", "ground", "actuators", "initial", "input", "simulation", "controller")
    unknown = sorted(set(data) - set(tables))
    if unknown:
        raise ScenarioError(f"[{_key(unknown[0])}]: unknown table (expected {', '.join(tables)}){did_you_mean(unknown[0], tables)}")
    try:
        robot = _robot(data)
    except ScenarioError:
        raise
    except np.linalg.LinAlgError:  # (a ValueError) the inertia matrix D + H^T I_w H, numerically singular
        where = "[[wheels]] radius, spin_inertia" if data.get("wheels") is not None else "[robot] wheel_radius, wheel_spin_inertia"
        raise ScenarioError(
            f"{where}: the robot's inertia matrix cannot be inverted (singular to machine precision): the wheels' "
            f"spin inertia over radius squared is too large against [robot] mass and inertia"
        ) from None
    except ValueError as exc:  # a model's own validation names its field
        where = "[actuators]" if str(exc).startswith("actuators") else "[robot]"
        count = "actuators: expected one DCMotor per driven wheel "
        motors = _table(data, "actuators", required=False).get("motors")
        if motors is not None and str(exc).startswith(count):  # in the file's words
            raise ScenarioError(
                f"[actuators] motors: expected one [[actuators.motors]] table per driven wheel {str(exc)[len(count) :]}"
            ) from None
        raise ScenarioError(f"{where} {exc}") from None

    initial = _table(data, "initial", required=False)
    n_steer = dict(describe(robot).initial).get("steering", 0)  # the steering states the robot takes
    if "steering" in initial and not n_steer:
        raise ScenarioError(
            f"[initial] steering: only a robot with steerable wheels takes a steering state; this [robot] type = {short(_robot_type(data))} has none"
        )
    _keys("initial", initial, set(), {"pose", "velocity"} | ({"steering"} if n_steer else set()))
    pose = _numbers("initial", "pose", initial.get("pose", [0.0, 0.0, 0.0]), 3)
    velocity = _numbers("initial", "velocity", initial.get("velocity", [0.0, 0.0, 0.0]), 3)
    steering = _numbers("initial", "steering", initial["steering"], n_steer) if "steering" in initial else None
    _check_admissible(robot, pose, velocity, steering)  # (on a tyre law, and for a body, every velocity is)

    sim = _table(data, "simulation")
    _keys("simulation", sim, {"duration", "dt"}, {"method", "rtol", "atol", "coordinates", "save_every"})
    duration = _number("simulation", "duration", sim["duration"], positive=True)
    dt = _number("simulation", "dt", sim["dt"], positive=True)
    if dt > duration:
        raise ScenarioError(f"[simulation] dt: expected a step no longer than duration={short(duration)}, got {short(dt)}")
    if duration / dt > MAX_STEPS:
        raise ScenarioError(
            f"[simulation] dt: expected a step of at least duration / {MAX_STEPS:.0e} = {short(duration / MAX_STEPS)} s "
            f"(at most {MAX_STEPS:.0e} steps), got {short(dt)}"
        )
    method = _string("simulation", "method", sim.get("method", "auto"), ("auto", *INTEGRATORS))
    tol = {k: _number("simulation", k, sim[k], positive=True) for k in ("rtol", "atol") if k in sim}
    if tol and method not in ("rk45", "radau"):
        raise ScenarioError(
            f'[simulation] {next(iter(tol))}: only method = "rk45" or "radau" takes tolerances, got method = {short(method)}'
        )
    save_every = _integer("simulation", "save_every", sim["save_every"], minimum=1) if "save_every" in sim else None
    coordinates = None
    if "coordinates" in sim:
        from ..model.body_dynamics import COORDINATES

        coordinates = _string("simulation", "coordinates", sim["coordinates"], tuple(COORDINATES))
        if describe(robot).chassis is not robot:  # a model that is its own chassis: a rigid body
            raise ScenarioError(
                "[simulation] coordinates: only a rigid-body robot takes coordinates (a wheeled robot integrates eta and xi)"
            )
    signals = _input(data, robot)
    inputs = tuple(
        key
        for key in ("tau", "wheel_torques", "wheel_voltages", "duty", "steering_rates", "steering_commands")
        if key in _table(data, "input", required=False)
    )
    controller, drive = _controller(data) if "controller" in data else (None, None)
    for computed in (controller, drive):
        if computed is not None and computed.input_name in inputs:
            raise ScenarioError(f"[input] {computed.input_name}: the [controller] computes {computed.input_name}; remove one of the two")
    return Scenario(
        robot=robot,
        pose=pose,
        velocity=velocity,
        tau=signals["tau"],
        duration=duration,
        dt=dt,
        method=method,
        rtol=tol.get("rtol"),
        atol=tol.get("atol"),
        source=source,
        wheel_torques=signals.get("wheel_torques"),
        wheel_voltages=signals.get("wheel_voltages"),
        duty=signals.get("duty"),
        steering=steering,
        steering_rates=signals.get("steering_rates"),
        steering_commands=signals.get("steering_commands"),
        coordinates=coordinates,
        save_every=save_every,
        inputs=inputs,
        warnings=tuple(_tipping(robot)),
        controller=controller,
        drive=drive,
    )


# -- reading a file, bounded -------------------------------------------------------------------------


def _kind_of(mode: int) -> str:
    for test, name in ((stat.S_ISDIR, "a folder"), (stat.S_ISFIFO, "a FIFO (named pipe)"), (stat.S_ISCHR, "a character device"),
                       (stat.S_ISBLK, "a block device"), (stat.S_ISSOCK, "a socket")):  # fmt: skip
        if test(mode):
            return name
    return "not a regular file"


def _check_file(path: Path, info: os.stat_result) -> None:
    if not stat.S_ISREG(info.st_mode):
        raise ScenarioError(f"{path}: not a scenario file: expected a regular file, got {_kind_of(info.st_mode)}")
    if info.st_size > MAX_SCENARIO_BYTES:
        raise ScenarioError(
            f"{path}: too large for a scenario file ({info.st_size / 2**20:.1f} MiB; at most {MAX_SCENARIO_BYTES // 2**20} MiB)"
        )


def read_scenario_text(path) -> str:
    """The text of a scenario file, read with bounds: a regular file of at most 16 MiB of UTF-8.

    The file is checked before it is opened (a FIFO or a device such as ``/dev/zero`` is never read)
    and opened without blocking.

    Parameters
    ----------
    path : str or Path
        The file.

    Raises
    ------
    ScenarioError
        Naming the file: it cannot be read, is not a regular file, is over :data:`MAX_SCENARIO_BYTES`,
        or is not UTF-8 text.
    """
    path = Path(path)
    try:
        _check_file(path, os.stat(path))
        fd = os.open(path, os.O_RDONLY | getattr(os, "O_NONBLOCK", 0) | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the scenario file ({exc.strerror or exc})") from None
    try:
        _check_file(path, os.fstat(fd))  # the file opened is the one checked (not swapped meanwhile)
        with os.fdopen(fd, "rb", closefd=False) as fh:
            raw = fh.read(MAX_SCENARIO_BYTES + 1)
    except OSError as exc:
        raise ScenarioError(f"{path}: cannot read the scenario file ({exc.strerror or exc})") from None
    finally:
        os.close(fd)
    if len(raw) > MAX_SCENARIO_BYTES:
        raise ScenarioError(f"{path}: too large for a scenario file (over {MAX_SCENARIO_BYTES // 2**20} MiB)")
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise ScenarioError(
            f"{path}: not UTF-8 text (byte 0x{raw[exc.start]:02x} at offset {exc.start}): a scenario file is TOML text"
        ) from None


def load_scenario(path) -> Scenario:
    """Read and validate a scenario file (TOML).

    Parameters
    ----------
    path : str or Path
        The file: a regular file of at most :data:`MAX_SCENARIO_BYTES` of UTF-8 text.

    Raises
    ------
    ScenarioError
        If the file cannot be read, is not valid TOML, or its content is not a valid scenario; the
        message starts with the file's name.
    """
    path = Path(path)
    data = read_toml(path)
    try:
        return parse_scenario(data, source=str(path))
    except ScenarioError as exc:
        raise ScenarioError(f"{path}: {exc}") from None


def read_toml(path: Path) -> dict:
    """The TOML table of the file ``path`` (read as :func:`read_scenario_text` reads it), or a
    :class:`ScenarioError` that starts with the file's name. A relative ``[robot] urdf`` path is made
    the path relative to the scenario file's folder, so that the scenario runs from any directory."""
    text = read_scenario_text(path)
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exc:
        raise ScenarioError(f"{path}: not valid TOML ({exc})") from None
    except RecursionError:
        raise ScenarioError(f"{path}: not valid TOML (nested too deeply)") from None
    except ValueError as exc:  # e.g. an integer of more digits than Python converts
        raise ScenarioError(f"{path}: not valid TOML ({str(exc)[:120]})") from None
    robot = data.get("robot")
    if isinstance(robot, dict) and isinstance(robot.get("urdf"), str) and robot["urdf"].strip():
        source = robot["urdf"]
        if not source.startswith("package://") and not Path(source).expanduser().is_absolute():
            robot["urdf"] = str(Path(path).parent / source)
    return data


def default_scenario() -> Scenario:
    """The built-in default scenario (the lecture's robot, as ``wmrdyn scenario`` prints it)."""
    return parse_scenario(tomllib.loads(DEFAULT_SCENARIO_TOML), source="<default>")
