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

A second-order servo (``natural_frequency`` w_n and ``damping`` zeta instead of ``time_constant``) adds
the steering rate s_dot as a state of the robot, one per steering state, and follows

    s_ddot = w_n^2 (c - s) - 2 zeta w_n s_dot

written as the cascade of a servo's position and rate loops: the position loop asks for the rate
w_n (c - s) / (2 zeta), clipped to the rate limit, and the rate loop follows it with the bandwidth
2 zeta w_n,

    s_ddot = 2 zeta w_n (clip(w_n (c - s) / (2 zeta), -r_max, r_max) - s_dot)

which is the line above where the rate limit does not bind, and keeps |s_dot| <= r_max (a first-order
lag towards a rate within the limit) where it does. A step command c from rest gives the damped
second-order step response (under-, critically or over-damped by zeta < 1, = 1, > 1). The angle limit
clips the command: an under-damped servo overshoots it by exp(-pi zeta / sqrt(1 - zeta^2)) of the step,
as it overshoots any command (the lock is the command's, not an end stop).

The arithmetic, :func:`servo_rate` and :func:`servo_acceleration`, is plain scalar code that the kernels
compile and NumPy runs on arrays (:mod:`wmrdyn.engine.protocol`), branch-free: the clips are
``np.minimum`` / ``np.maximum`` and the switch of s_ddot a step made of ``np.sign``. Its parameters are
:data:`SERVO_PARAMETERS` entries of a robot's P per steering state (:meth:`SteeringServo.parameters`), or
:data:`SECOND_ORDER_PARAMETERS` for a second-order servo.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validate as check
from ..engine.protocol import register_jitable
from .motors import _NO_LIMIT, rk4_stable_step  # _NO_LIMIT: a limit that is not given (the clip's bound)

__all__ = ["SteeringServo", "SERVO_PARAMETERS", "SECOND_ORDER_PARAMETERS", "servo_rate", "servo_acceleration", "INPUT"]

SERVO_PARAMETERS = 3
"""Entries of P per steering state: T, r_max, s_max."""

SECOND_ORDER_PARAMETERS = 4
"""Entries of P per steering state of a second-order servo: w_n, r_max, s_max, zeta."""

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


@register_jitable(inline="always")
def servo_acceleration(P, b, command, s, s_dot):
    """s_ddot [rad/s^2] of the steering state ``s`` [rad] moving at ``s_dot`` [rad/s] (its state), whose
    second-order servo's parameters start at P[b], under the ``command`` [rad] (see the module)."""
    wn, rmax, smax, zeta = P[b], P[b + 1], P[b + 2], P[b + 3]
    c = np.minimum(np.maximum(command, -smax), smax)
    band = 2.0 * zeta * wn  # the rate loop's bandwidth [1/s]
    # the position loop's rate w_n (c - s) / (2 zeta), within the rate limit, followed by the rate loop
    wanted = np.minimum(np.maximum(wn * (c - s) / (2.0 * zeta), -rmax), rmax)
    return band * (wanted - s_dot)


def _field(name, value, unit):
    return check.bounded_size(name, value, unit)


@dataclass(frozen=True, init=False, eq=False, repr=False)
class SteeringServo:
    """A steering servo from the commanded angle to the steering state: a rate-limited first-order lag
    (``time_constant``) or second-order system (``natural_frequency`` and ``damping``); see the module for
    the equations.

    Parameters
    ----------
    time_constant : float, array_like or None
        T [s] from 1e-12 to 1e12: the first-order lag's time constant, s_dot = (c - s) / T below the rate
        limit. None for a second-order servo.
    rate_limit : float, array_like or None
        r_max [rad/s] from 1e-12 to 1e12: the largest |s_dot| (None: no limit).
    angle_limit : float, array_like or None
        s_max [rad] from 1e-12 to 1e12: the steering lock; the command is clipped to [-s_max, s_max]
        (None, the default: no lock).
    natural_frequency : float, array_like or None
        w_n [rad/s] from 1e-12 to 1e12: a second-order servo's natural frequency (with ``damping``, instead
        of ``time_constant``); s_ddot = w_n^2 (c - s) - 2 zeta w_n s_dot below the rate limit.
    damping : float, array_like or None
        zeta from 1e-12 to 1e12: a second-order servo's damping ratio (< 1 under-damped, 1 critically
        damped, > 1 over-damped).

    Attributes
    ----------
    time_constant, rate_limit, angle_limit, natural_frequency, damping : ndarray or None
        As given (read-only arrays).
    order : int
        1 for the first-order lag, 2 for the second-order servo (its steering rate a state of the robot).

    Notes
    -----
    RK4 follows the first-order lag for steps up to about 2.78 T, and the second-order servo for steps
    up to the bound of its modes w_n (-zeta +- sqrt(zeta^2 - 1)) and, where the rate limit binds,
    -2 zeta w_n (:func:`servo_stable_step`): 2.83 / w_n for a small zeta, 2.785 / (2 zeta w_n) for a large one.
    """

    time_constant: np.ndarray | None
    rate_limit: np.ndarray | None
    angle_limit: np.ndarray | None
    natural_frequency: np.ndarray | None
    damping: np.ndarray | None

    def __init__(self, time_constant=None, rate_limit=None, *, angle_limit=None, natural_frequency=None, damping=None):
        second = natural_frequency is not None or damping is not None
        if time_constant is not None and second:
            given = "natural_frequency" if natural_frequency is not None else "damping"
            raise ValueError(
                f"time_constant: a servo is a first-order lag (time_constant) or a second-order system (natural_frequency "
                f"and damping), got time_constant and {given}"
            )
        if time_constant is None and not second:
            raise TypeError("time_constant: missing (a first-order servo's T [s]; or natural_frequency and damping for a second-order one)")
        if second and (natural_frequency is None or damping is None):
            missing = "damping" if damping is None else "natural_frequency"
            raise TypeError(f"{missing}: missing (a second-order servo takes natural_frequency [rad/s] and damping)")
        values = {}
        if time_constant is not None:
            values["time_constant"] = _field("time_constant", time_constant, "[s]")
        else:
            values["natural_frequency"] = _field("natural_frequency", natural_frequency, "[rad/s]")
            values["damping"] = _field("damping", damping, "")
        if rate_limit is not None:
            values["rate_limit"] = _field("rate_limit", rate_limit, "[rad/s]")
        if angle_limit is not None:
            values["angle_limit"] = _field("angle_limit", angle_limit, "[rad]")
        try:
            np.broadcast_shapes(*(a.shape for a in values.values()))
        except ValueError:
            shapes = ", ".join(f"{n} {a.shape}" for n, a in values.items())
            raise ValueError(f"SteeringServo: the parameters' batch shapes do not broadcast: {shapes}") from None
        for name in ("time_constant", "rate_limit", "angle_limit", "natural_frequency", "damping"):
            object.__setattr__(self, name, check.frozen(values[name]) if name in values else None)

    @property
    def order(self) -> int:
        return 1 if self.time_constant is not None else 2

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The broadcast shape of the parameters (``()`` for one servo)."""
        return self.parameters().shape[:-1]

    def parameters(self) -> np.ndarray:
        """The servo's entries of P, shape (..., :data:`SERVO_PARAMETERS`): T, r_max, s_max (see :func:`servo_rate`);
        for a second-order servo (..., :data:`SECOND_ORDER_PARAMETERS`): w_n, r_max, s_max, zeta
        (see :func:`servo_acceleration`)."""
        limits = (_NO_LIMIT if self.rate_limit is None else self.rate_limit, _NO_LIMIT if self.angle_limit is None else self.angle_limit)
        if self.order == 1:
            cols = np.broadcast_arrays(self.time_constant, *limits)
        else:
            cols = np.broadcast_arrays(self.natural_frequency, *limits, self.damping)
        return check.frozen(np.stack([np.asarray(c, dtype=float) for c in cols], axis=-1))

    def evaluate(self, command, steering, command_rate=0.0, *, steering_rate=0.0):
        """(s_dot [rad/s], s_ddot [rad/s^2]) under ``command`` [rad] at the steering state ``steering`` [rad],
        the command changing at ``command_rate`` [rad/s] (first order); a second-order servo's s_dot is its
        state ``steering_rate`` [rad/s], given back with its s_ddot. Arrays broadcast against each other and
        the servo's batch shape."""
        named = (("command", command), ("steering", steering), ("command_rate", command_rate), ("steering_rate", steering_rate))
        c, s, cd, sd = (check.finite(n, v) for n, v in named)
        P = self.parameters()
        P = tuple(P[..., j] for j in range(P.shape[-1]))
        if self.order == 1:
            return tuple(np.asarray(x, dtype=float) for x in servo_rate(P, 0, c, cd, s))
        return np.asarray(sd + 0.0 * c * s, dtype=float), np.asarray(servo_acceleration(P, 0, c, s, sd), dtype=float)

    def __repr__(self) -> str:
        def show(v):
            return repr(v.item()) if v.ndim == 0 else repr(v.tolist())

        if self.order == 1:
            parts = [show(self.time_constant)]
            if self.rate_limit is not None:
                parts.append(show(self.rate_limit))
        else:
            parts = [f"natural_frequency={show(self.natural_frequency)}", f"damping={show(self.damping)}"]
            if self.rate_limit is not None:
                parts.append(f"rate_limit={show(self.rate_limit)}")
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
    if len({s.order for s in servos}) > 1:
        raise ValueError("servo: the servos of a robot are all first-order (time_constant) or all second-order (natural_frequency "
                         "and damping)")  # fmt: skip
    chassis = tuple(robot.body.batch_shape)
    for j, s in enumerate(servos):
        if s.batch_shape and s.batch_shape != chassis:
            label = "servo" if isinstance(servo, SteeringServo) else f"servo[{j}]"
            raise ValueError(f"{label}: a batch of servos must match the chassis' batch shape {chassis}, got {s.batch_shape}")
    return servos


def servo_order(servos) -> int:
    """The servos' entry of a robot's layout Z: 0 without servos, 1 first-order, 2 second-order (a steering rate state each)."""
    return 0 if servos is None else servos[0].order


def servo_width(servos) -> int:
    """Entries of P per steering state: :data:`SERVO_PARAMETERS`, or :data:`SECOND_ORDER_PARAMETERS` (0 without servos)."""
    return (0, SERVO_PARAMETERS, SECOND_ORDER_PARAMETERS)[servo_order(servos)]


def servo_parameters(servos, N: int) -> np.ndarray:
    """The servos' entries of P, shape (N, k * :func:`servo_width`)."""
    w = servo_width(servos)
    blocks = [np.broadcast_to(s.parameters().reshape(-1, w), (N, w)) for s in servos]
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
    """The longest RK4 step [s] that follows the servos' lag: 2.78 min T; for second-order servos the bound
    of RK4 (:func:`~wmrdyn.wheeled.motors.rk4_stable_step`) on the modes w_n (-zeta +- sqrt(zeta^2 - 1)) of
    each servo and, with a rate limit, on -2 zeta w_n, the rate loop's own where the limit binds."""
    if servos[0].order == 1:
        T = min(float(np.min(s.time_constant)) for s in servos)
        return 2.78 * T
    modes = []
    for s in servos:
        wn, zeta = (np.ravel(np.broadcast_arrays(s.natural_frequency, s.damping)[q]).astype(complex) for q in (0, 1))
        root = np.sqrt(zeta * zeta - 1.0)
        modes += [wn * (-zeta + root), wn * (-zeta - root)] + ([] if s.rate_limit is None else [-2.0 * zeta * wn])
    return rk4_stable_step(np.concatenate(modes))
