"""What a wheeled robot's signals are: the unit of each, and the names of its entries.

A signal of several values (an input such as ``wheel_torques``, an extra such as ``wheel_rates``) has
one entry per wheel of some kind: every wheel, the driven wheels, the wheels with a no-slip row, the
steerable wheels, the castors, the wheels on the ground, or one per steering state or spin state. A
robot whose wheels have names (a preset's ``left``, ``right``, ``front_left``, ...; a URDF robot's
joints) names the entries by them, and the description it gives the engine
(:class:`~wmrdyn.engine.protocol.Dynamics`) carries them as ``labels``, with the units as ``units``.
A robot whose wheels have no names (a ``WheeledRobot`` of the user's), or a signal whose entries are
not one per wheel (an Ackermann linkage's one steering state), keeps the numbers 0, 1, ...
"""

from __future__ import annotations

import re

from .motors import MOTOR_EXTRAS
from .servo import INPUT as SERVO_INPUT
from .steering import IndependentSteering

__all__ = ["UNITS", "labels", "units", "state_names", "wheel_labels", "spin_labels", "identifier"]

UNITS = {
    "wheel_torques": "N m",
    "wheel_voltages": "V",
    "duty": "1",
    "wheel_rates": "rad/s",
    "constraint_forces": "N",
    "steering": "rad",
    "steering_rates": "rad/s",
    SERVO_INPUT: "rad",
    "steering_angles": "rad",
    "steering_torques": "N m",
    "castor_angles": "rad",
    "slip_ratios": "1",
    "slip_angles": "rad",
    "longitudinal_forces": "N",
    "lateral_forces": "N",
    "normal_loads": "N",
    "tyre_dissipation": "W",
    "input_power": "W",
    "motor_voltages": "V",
    "motor_currents": "A",
    "motor_torques": "N m",
    "electrical_power": "W",
    "copper_losses": "W",
    "friction_losses": "W",
    "magnetic_energy": "J",
}
"""The unit of each signal a wheeled robot takes or records (``"1"``: a ratio)."""

_IDENTIFIER = re.compile(r"[A-Za-z][A-Za-z0-9_]*")


def identifier(name: str) -> str | None:
    """``name`` as an identifier (runs of other characters made one ``_``: ``"castor 0"`` -> ``castor_0``),
    or None where nothing of it is left or it does not start with a letter."""
    text = re.sub(r"[^A-Za-z0-9_]+", "_", str(name)).strip("_")
    return text if _IDENTIFIER.fullmatch(text) else None


def _names(names) -> tuple[str, ...] | None:
    """The names as identifiers, or None where one is missing or two are the same."""
    out = tuple(identifier(n) for n in names)
    if not out or None in out or len(set(out)) != len(out):
        return None
    return out


def wheel_labels(robot, indices) -> tuple[str, ...] | None:
    """The names of the wheels ``indices`` of ``robot`` (None: it has none for some of them)."""
    known = tuple(getattr(robot, "_wheel_names", ()))
    if any(i >= len(known) for i in indices):
        return None
    return _names(known[i] for i in indices)


def _driven_labels(robot) -> tuple[str, ...] | None:
    given = tuple(getattr(robot, "_input_names", ()))  # a preset that drives pairs of wheels names its inputs
    if len(given) == robot.n_inputs:
        return _names(given)
    return wheel_labels(robot, robot._driven)


def spin_labels(robot, groups, ground) -> tuple[str, ...] | None:
    """The names of the spin states on a tyre law: a wheel's own, or for wheels geared together the
    words their names share (a skid-steer's ``front_left`` and ``rear_left``: ``left``), else the name
    of the input that drives them, else their names joined."""
    names = wheel_labels(robot, ground)
    if names is None:
        return None
    driven = {i: label for i, label in zip(robot._driven, _driven_labels(robot) or ())}
    out = []
    for members in groups:
        if len(members) == 1:
            out.append(names[members[0]])
            continue
        words = [names[j].split("_") for j in members]
        common = [w for w in words[0] if all(w in other for other in words[1:])]
        inputs = [driven[ground[j]] for j in members if ground[j] in driven]
        out.append("_".join(common) or (inputs[0] if len(inputs) == 1 else "_".join(names[j] for j in members)))
    return _names(out)


def _steering_labels(robot) -> tuple[str, ...] | None:
    if not isinstance(robot.linkage, IndependentSteering):  # one state per steered wheel only there
        return None
    return wheel_labels(robot, robot._steerable)


def labels(robot, signals, *, command: str = "wheel_torques", wheels=None) -> dict[str, tuple[str, ...]]:
    """The entry names of ``signals`` ((name, size) pairs: the description's inputs and extras) where
    the robot knows them; ``wheels`` are the wheel indices of the per-wheel signals (default: every wheel)."""
    per_input = _driven_labels(robot)
    per_wheel = wheel_labels(robot, range(robot.n_wheels) if wheels is None else wheels)
    steering = _steering_labels(robot)
    known = {
        command: per_input,
        "wheel_torques": per_input,
        **{name: per_input for name in MOTOR_EXTRAS + ("magnetic_energy",)},
        "wheel_rates": per_wheel,
        "constraint_forces": wheel_labels(robot, robot._constrained),
        "steering": steering,
        "steering_rates": steering,
        SERVO_INPUT: steering,
        "steering_angles": wheel_labels(robot, robot._steerable),
        "steering_torques": wheel_labels(robot, robot._steerable),
        "castor_angles": wheel_labels(robot, robot._castors),
        **{
            name: per_wheel
            for name in ("slip_ratios", "slip_angles", "longitudinal_forces", "lateral_forces", "normal_loads", "tyre_dissipation")
        },
    }
    out = {}
    for name, size in signals:
        names = known.get(name)
        if names is not None and len(names) == size and size > 0:
            out[name] = names
    return out


def units(signals) -> dict[str, str]:
    """The units of ``signals`` ((name, size) pairs) that :data:`UNITS` knows."""
    return {name: UNITS[name] for name, _ in signals if name in UNITS}


def state_names(prefix: str, names, size: int) -> tuple[str, ...]:
    """``prefix_name`` for each of ``size`` entries: by ``names`` where given (a name that starts with the
    prefix as it is: a castor named ``castor``), else numbered."""
    if names is None or len(names) != size:
        return tuple(f"{prefix}_{j}" for j in range(size))
    return tuple(n if n == prefix or n.startswith(prefix + "_") else f"{prefix}_{n}" for n in names)
