"""A steering servo between the user's commanded steering angle and a robot's steering state (``servo=``).

A :class:`SteeringServo` is a small immutable parameter object (batched: array parameters describe one
robot per entry), the steering's counterpart of :class:`~wmrdyn.wheeled.motors.DCMotor`. The robot's
input is then ``steering_commands`` s_cmd [rad], one per steering state (a car's delta, the angle of
the virtual front wheel on the centre line), instead of ``steering_rates``, and each steering state s
follows its command through a first-order lag with a rate limit:

    c     = clip(s_cmd, -s_max, s_max)                 the command within the steering lock [rad]
    s_dot = clip((c - s) / T, -r_max, r_max)           [rad/s]

so a step steer is one number: s(t) = c (1 - exp(-t / T)) while |c - s| / T < r_max, and a ramp at
exactly r_max where the limit binds. The steering reaction on the chassis needs s_ddot too: d/dt of the
clip, (c_dot - s_dot) / T where neither clip binds and 0 where one does (c_dot the command's own rate,
the slope of a table of commands).

The arithmetic, :func:`servo_rate`, is plain scalar code that the kernels compile and NumPy runs on
arrays (:mod:`wmrdyn.engine.protocol`), branch-free: the clips are ``np.minimum`` / ``np.maximum`` and
the switch of s_ddot a step made of ``np.sign``. Its parameters are :data:`SERVO_PARAMETERS` entries of
a robot's P per steering state (:meth:`SteeringServo.parameters`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validate as check
from ..engine.protocol import register_jitable
from .motors import _NO_LIMIT  # a limit that is not given (the clip's bound)

__all__ = ["SteeringServo", "SERVO_PARAMETERS", "servo_rate", "INPUT"]

SERVO_PARAMETERS = 3
"""Entries of P per steering state: T, r_max, s_max."""

INPUT = "steering_commands"
"""The name of a robot's input with a servo (one entry per steering state) [rad]."""


@register_jitable(inline="always")
def servo_rate(P, b, command, command_rate, s):
    """(s_dot [rad/s], s_ddot [rad/s^2]) of the steering state ``s`` [rad] whose servo's parameters start at
    P[b], under the ``command`` [rad] changing at ``command_rate`` [rad/s] (see the module)."""
    T, rmax, smax = P[b], P[b + 1], P[b + 2]
    c = np.minimum(np.maximum(command, -smax), smax)
    e = (c - s) / T
    s_dot = np.minimum(np.maximum(e, -rmax), rmax)
    # d/dt clip(x, -a, a) = x_dot where |x| < a, else 0: the step 1/2 (1 + sign(a - |x|)), for both clips
    c_dot = command_rate * (0.5 + 0.5 * np.sign(smax - np.abs(command)))
    return s_dot, (c_dot - s_dot) / T * (0.5 + 0.5 * np.sign(rmax - np.abs(e)))


def _field(name, value, unit):
    return check.bounded_size(name, value, unit)


@dataclass(frozen=True, init=False, eq=False, repr=False)
class SteeringServo:
    """A steering servo: a first-order lag with a rate limit from the commanded angle to the steering state
    (see the module for the equations).

    Parameters
    ----------
    time_constant : float or array_like
        T [s] from 1e-12 to 1e12: the lag's time constant, s_dot = (c - s) / T below the rate limit.
    rate_limit : float, array_like or None
        r_max [rad/s] from 1e-12 to 1e12: the largest |s_dot| (None: no limit).
    angle_limit : float, array_like or None
        s_max [rad] from 1e-12 to 1e12: the steering lock; the command is clipped to [-s_max, s_max]
        (None, the default: no lock).

    Attributes
    ----------
    time_constant, rate_limit, angle_limit : ndarray or None
        As given (read-only arrays).

    Notes
    -----
    Only the first-order lag is modelled; a second-order servo (a natural frequency and damping) is not.
    RK4 follows the lag for steps up to about 2.78 T.
    """

    time_constant: np.ndarray
    rate_limit: np.ndarray | None
    angle_limit: np.ndarray | None

    def __init__(self, time_constant, rate_limit=None, *, angle_limit=None):
        values = {"time_constant": _field("time_constant", time_constant, "[s]")}
        if rate_limit is not None:
            values["rate_limit"] = _field("rate_limit", rate_limit, "[rad/s]")
        if angle_limit is not None:
            values["angle_limit"] = _field("angle_limit", angle_limit, "[rad]")
        try:
            np.broadcast_shapes(*(a.shape for a in values.values()))
        except ValueError:
            shapes = ", ".join(f"{n} {a.shape}" for n, a in values.items())
            raise ValueError(f"SteeringServo: the parameters' batch shapes do not broadcast: {shapes}") from None
        for name in ("time_constant", "rate_limit", "angle_limit"):
            object.__setattr__(self, name, check.frozen(values[name]) if name in values else None)

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The broadcast shape of the parameters (``()`` for one servo)."""
        return self.parameters().shape[:-1]

    def parameters(self) -> np.ndarray:
        """The servo's entries of P, shape (..., :data:`SERVO_PARAMETERS`): T, r_max, s_max (see :func:`servo_rate`)."""
        cols = np.broadcast_arrays(self.time_constant, _NO_LIMIT if self.rate_limit is None else self.rate_limit,
                                   _NO_LIMIT if self.angle_limit is None else self.angle_limit)  # fmt: skip
        return check.frozen(np.stack([np.asarray(c, dtype=float) for c in cols], axis=-1))

    def evaluate(self, command, steering, command_rate=0.0):
        """(s_dot [rad/s], s_ddot [rad/s^2]) under ``command`` [rad] at the steering state ``steering`` [rad],
        the command changing at ``command_rate`` [rad/s]; arrays broadcast against each other and the
        servo's batch shape."""
        c, s, cd = (check.finite(n, v) for n, v in (("command", command), ("steering", steering), ("command_rate", command_rate)))
        P = self.parameters()
        return tuple(np.asarray(x, dtype=float) for x in servo_rate(tuple(P[..., j] for j in range(SERVO_PARAMETERS)), 0, c, cd, s))

    def __repr__(self) -> str:
        def show(v):
            return repr(v.item()) if v.ndim == 0 else repr(v.tolist())

        parts = [show(self.time_constant)]
        if self.rate_limit is not None:
            parts.append(show(self.rate_limit))
        if self.angle_limit is not None:
            parts.append(f"angle_limit={show(self.angle_limit)}")
        return f"SteeringServo({', '.join(parts)})"


def check_servo(robot, servo) -> tuple | None:
    """``servo`` as one :class:`SteeringServo` per steering state (None: none), or a TypeError / ValueError
    naming it."""
    if servo is None:
        return None
    k = robot.steering_size
    servos = check.one_each("servo", servo, SteeringServo, k, "steering state")
    if k == 0:
        raise ValueError("servo: the robot has no steering state to put a servo on")
    if type(robot.linkage).__name__ not in ("IndependentSteering", "AckermannSteering"):
        raise NotImplementedError(f"servo: a steering servo on a linkage of the user's ({type(robot.linkage).__name__}) is not implemented")
    chassis = tuple(robot.body.batch_shape)
    for j, s in enumerate(servos):
        if s.batch_shape and s.batch_shape != chassis:
            label = "servo" if isinstance(servo, SteeringServo) else f"servo[{j}]"
            raise ValueError(f"{label}: a batch of servos must match the chassis' batch shape {chassis}, got {s.batch_shape}")
    return servos


def servo_parameters(servos, N: int) -> np.ndarray:
    """The servos' entries of P, shape (N, k * :data:`SERVO_PARAMETERS`)."""
    blocks = [np.broadcast_to(s.parameters().reshape(-1, SERVO_PARAMETERS), (N, SERVO_PARAMETERS)) for s in servos]
    return np.concatenate(blocks, axis=-1) if blocks else np.zeros((N, 0))


def servo_steering_rates(P_servos: np.ndarray, commands: np.ndarray, steering: np.ndarray) -> np.ndarray:
    """s_dot [rad/s] at the samples, shape (N, K, k), from the servos' P (N, k * SERVO_PARAMETERS), the
    commands and the steering states (both (N or 1, K, k))."""
    N, K, k = steering.shape
    commands = np.broadcast_to(commands, (N, K, k))
    out = np.empty((N, K, k))
    for j in range(k):
        Pj = P_servos[:, SERVO_PARAMETERS * j : SERVO_PARAMETERS * (j + 1)]
        out[:, :, j] = servo_rate(tuple(Pj[:, q : q + 1] for q in range(SERVO_PARAMETERS)), 0, commands[:, :, j], 0.0, steering[:, :, j])[0]
    return out


def servo_stable_step(servos, N: int) -> float:
    """The longest RK4 step [s] that follows the servos' lag: 2.78 min T."""
    T = min(float(np.min(s.time_constant)) for s in servos)
    return 2.78 * T
