"""Wheels: where each one sits on the body and the constraints it puts on the body velocity xi.

The standard formulation of Campion, Bastin and d'Andrea-Novel (1996), as Siegwart and Nourbakhsh
teach it, written in body velocities xi = (u, v, r) [m/s, m/s, rad/s] in B axes.

Conventions (every wheel):

- ``position`` p = (x, y) [m] in B: the wheel centre (for a castor, its steering pivot).
- ``orientation`` alpha [rad]: angle from x_B to the wheel's rolling direction e; a steering angle
  beta [rad] adds to it, theta = alpha + beta. e = (cos theta, sin theta) is where the wheel centre
  moves when its spin rate phi_dot [rad/s] is positive; the axle direction n = (-sin theta, cos theta)
  points to the wheel's left.
- ``radius`` R [m]. The wheel centre moves with v_p = (u - r y, v + r x) in B.

Rows, one per wheel (each a vector of length 3 that multiplies xi):

    rolling:  e . v_p = R phi_dot   <=>  [cos theta, sin theta, x sin theta - y cos theta] xi = R phi_dot
    no slip:  n . v_p = 0           <=>  [-sin theta, cos theta, x cos theta + y sin theta] xi = 0

d(rolling row)/dtheta is the no-slip row and d(no-slip row)/dtheta is minus the rolling row.

- Fixed and steerable standard wheels give both rows; their no-slip rows are the rows of the robot's
  constraint matrix A (A xi = 0).
- A Swedish wheel's free rollers let its contact point slide along the rollers, so it gives no no-slip
  row; its rolling row is taken along the roller axis rho = (cos(theta + gamma), sin(theta + gamma)):
  rho . v_p = R cos(gamma) phi_dot.
- An off-centred castor's contact trails its pivot by the offset d along -e. Its no-slip equation
  n . v_p = d (r + beta_dot) fixes its own steering rate beta_dot and does not constrain xi.

Every wheel gives its wheel-rate row h, phi_dot = h . xi (the rows of H in phi_dot = H xi), which
carries its spin inertia into the robot's dynamics.
"""

from __future__ import annotations

from dataclasses import KW_ONLY, dataclass
from typing import ClassVar, Union

import numpy as np

from .. import _validate as check

__all__ = ["FixedWheel", "SteerableWheel", "CastorWheel", "SwedishWheel", "Wheel", "WHEEL_KINDS"]


# -- the rows as functions of the wheel's heading theta (batched over theta) -----------------------


def _rolling(x: float, y: float, theta) -> np.ndarray:
    # e . v_p = [cos theta, sin theta, x sin theta - y cos theta] xi
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([c, s, x * s - y * c], axis=-1)


def _no_slip(x: float, y: float, theta) -> np.ndarray:
    # n . v_p = [-sin theta, cos theta, x cos theta + y sin theta] xi
    c, s = np.cos(theta), np.sin(theta)
    return np.stack([-s, c, x * c + y * s], axis=-1)


def _angle(name: str, value) -> np.ndarray:
    return check.finite(name, value)


# -- validation of the wheel parameters --------------------------------------------------------------


def _number(name: str, value) -> float:
    arr = check.finite(name, value)  # a bool, a string, ... is an ArgumentTypeError
    if arr.ndim != 0:
        raise ValueError(f"{name}: expected one number, got shape {arr.shape}")
    return float(arr)


def _nonnegative(name: str, value) -> float:
    x = _number(name, value)
    if x < 0:
        raise ValueError(f"{name}: expected a value >= 0, got {x!r}")
    return x


def _positive(name: str, value) -> float:
    x = _number(name, value)
    if x <= 0:
        raise ValueError(f"{name}: expected a value > 0, got {x!r}")
    return x


def _position(value) -> tuple[float, float]:
    arr = check.finite("position", value)
    if arr.shape != (2,):
        raise ValueError(f"position: expected (x, y) in B [m], shape (2,), got shape {arr.shape}")
    return (float(arr[0]), float(arr[1]))


def _flag(name: str, value) -> bool:
    if not isinstance(value, (bool, np.bool_)):
        raise ValueError(f"{name}: expected True or False, got {check._show(value)}")
    return bool(value)


class _StandardWheel:
    """Shared validation and rows of the wheels that carry mass and spin inertia (not castors)."""

    def __post_init__(self):
        object.__setattr__(self, "position", _position(self.position))
        object.__setattr__(self, "orientation", _number("orientation", self.orientation))
        object.__setattr__(self, "radius", _positive("radius", self.radius))
        for name in ("mass", "spin_inertia", "yaw_inertia"):
            object.__setattr__(self, name, _nonnegative(name, getattr(self, name)))
        object.__setattr__(self, "driven", _flag("driven", self.driven))

    @property
    def x(self) -> float:
        """x [m] of the wheel centre in B."""
        return self.position[0]

    @property
    def y(self) -> float:
        """y [m] of the wheel centre in B."""
        return self.position[1]

    # phi_dot = rolling(x, y, theta + _rate_offset) / _rate_scale: the wheel-rate row of every kind
    _rate_offset = 0.0

    @property
    def _rate_scale(self) -> float:
        return self.radius


@dataclass(frozen=True)
class FixedWheel(_StandardWheel):
    """A fixed standard wheel: its rolling direction alpha is fixed in B.

    Parameters
    ----------
    position : (float, float)
        Wheel centre (x, y) [m] in B.
    orientation : float
        alpha [rad], angle from x_B to the rolling direction e.
    radius : float
        R [m], > 0.
    mass : float
        [kg], >= 0, at the wheel centre (default 0).
    spin_inertia : float
        [kg m^2] about the axle, >= 0 (default 0).
    yaw_inertia : float
        [kg m^2] about the vertical diameter, >= 0 (default 0); the wheel yaws with the body.
    driven : bool
        Whether a motor applies a torque about the axle (default True).
    """

    position: tuple[float, float]
    orientation: float
    radius: float
    _: KW_ONLY
    mass: float = 0.0
    spin_inertia: float = 0.0
    yaw_inertia: float = 0.0
    driven: bool = True

    kind: ClassVar[str] = "fixed"
    steerable: ClassVar[bool] = False
    is_castor: ClassVar[bool] = False
    constrains_body: ClassVar[bool] = True

    def rolling_row(self) -> np.ndarray:
        """[cos alpha, sin alpha, x sin alpha - y cos alpha], shape (3,): rolling_row . xi = R phi_dot [m/s]."""
        return _rolling(self.x, self.y, self.orientation)

    def no_slip_row(self) -> np.ndarray:
        """[-sin alpha, cos alpha, x cos alpha + y sin alpha], shape (3,): no slip, no_slip_row . xi = 0."""
        return _no_slip(self.x, self.y, self.orientation)

    def wheel_rate_row(self) -> np.ndarray:
        """h = rolling_row / R [rad/m], shape (3,): the wheel spin rate phi_dot = h . xi [rad/s]."""
        return self.rolling_row() / self.radius


@dataclass(frozen=True)
class SteerableWheel(_StandardWheel):
    """A centred steerable standard wheel: it turns about the vertical axis through its centre.

    Its rolling direction is theta = alpha + beta, beta the steering angle [rad], a state of the robot
    whose rate is an input. Its mass sits on the steering axis, so steering does not move it.

    Parameters
    ----------
    position : (float, float)
        Wheel centre (x, y) [m] in B, on the steering axis.
    orientation : float
        alpha [rad], the rolling direction at beta = 0, from x_B.
    radius : float
        R [m], > 0.
    mass, spin_inertia, yaw_inertia : float
        As for :class:`FixedWheel` [kg, kg m^2, kg m^2], >= 0. The robot counts the yaw inertia as
        yawing with the body at r; the steering actuator's own reaction (yaw_inertia * beta_ddot) is
        not modelled (exact while beta_dot is constant).
    driven : bool
        Whether a motor applies a torque about the axle (default True).
    """

    position: tuple[float, float]
    orientation: float
    radius: float
    _: KW_ONLY
    mass: float = 0.0
    spin_inertia: float = 0.0
    yaw_inertia: float = 0.0
    driven: bool = True

    kind: ClassVar[str] = "steerable"
    steerable: ClassVar[bool] = True
    is_castor: ClassVar[bool] = False
    constrains_body: ClassVar[bool] = True

    def heading(self, beta=0.0) -> np.ndarray:
        """theta = alpha + beta [rad], shape of ``beta``: the rolling direction in B.

        Parameters
        ----------
        beta : array_like, shape (...)
            Steering angle [rad].
        """
        return self.orientation + _angle("beta", beta)

    def rolling_row(self, beta=0.0) -> np.ndarray:
        """[cos theta, sin theta, x sin theta - y cos theta], shape (..., 3): rolling_row . xi = R phi_dot.

        Parameters
        ----------
        beta : array_like, shape (...)
            Steering angle [rad].
        """
        return _rolling(self.x, self.y, self.heading(beta))

    def no_slip_row(self, beta=0.0) -> np.ndarray:
        """[-sin theta, cos theta, x cos theta + y sin theta], shape (..., 3): no_slip_row . xi = 0.

        Parameters
        ----------
        beta : array_like, shape (...)
            Steering angle [rad].
        """
        return _no_slip(self.x, self.y, self.heading(beta))

    def no_slip_row_derivative(self, beta=0.0) -> np.ndarray:
        """d(no_slip_row)/dbeta = -rolling_row, shape (..., 3) [1/rad, m/rad].

        Parameters
        ----------
        beta : array_like, shape (...)
            Steering angle [rad].
        """
        return -self.rolling_row(beta)

    def wheel_rate_row(self, beta=0.0) -> np.ndarray:
        """h = rolling_row / R, shape (..., 3) [rad/m, rad/m, rad]: phi_dot = h . xi [rad/s].

        Parameters
        ----------
        beta : array_like, shape (...)
            Steering angle [rad].
        """
        return self.rolling_row(beta) / self.radius

    def wheel_rate_row_derivative(self, beta=0.0) -> np.ndarray:
        """dh/dbeta = no_slip_row / R, shape (..., 3): the rate of H is (dh/dbeta) beta_dot.

        Parameters
        ----------
        beta : array_like, shape (...)
            Steering angle [rad].
        """
        return self.no_slip_row(beta) / self.radius


@dataclass(frozen=True)
class CastorWheel:
    """An off-centred castor: a passive wheel whose contact trails its steering pivot by ``offset``.

    It constrains nothing: its no-slip equation n . v_p = d (r + beta_dot) sets its own steering rate
    beta_dot. It is massless (no mass, no spin or yaw inertia), so it adds nothing to the dynamics;
    the robot tracks its angle beta and its wheel rate. beta is measured from ``orientation``.

    Parameters
    ----------
    position : (float, float)
        Steering pivot (x, y) [m] in B.
    orientation : float
        alpha [rad]: the castor's rolling direction at beta = 0 (where a simulation starts it).
    radius : float
        R [m], > 0.
    offset : float
        d [m], > 0: the distance by which the contact point trails the pivot, along -e.
    """

    position: tuple[float, float]
    orientation: float
    radius: float
    offset: float

    kind: ClassVar[str] = "castor"
    steerable: ClassVar[bool] = False
    is_castor: ClassVar[bool] = True
    constrains_body: ClassVar[bool] = False
    mass: ClassVar[float] = 0.0
    spin_inertia: ClassVar[float] = 0.0
    yaw_inertia: ClassVar[float] = 0.0
    driven: ClassVar[bool] = False

    _rate_offset = 0.0

    def __post_init__(self):
        object.__setattr__(self, "position", _position(self.position))
        object.__setattr__(self, "orientation", _number("orientation", self.orientation))
        object.__setattr__(self, "radius", _positive("radius", self.radius))
        object.__setattr__(self, "offset", _positive("offset", self.offset))

    @property
    def _rate_scale(self) -> float:
        return self.radius

    @property
    def x(self) -> float:
        """x [m] of the pivot in B."""
        return self.position[0]

    @property
    def y(self) -> float:
        """y [m] of the pivot in B."""
        return self.position[1]

    def heading(self, beta=0.0) -> np.ndarray:
        """theta = alpha + beta [rad], shape of ``beta``: the castor's rolling direction in B.

        Parameters
        ----------
        beta : array_like, shape (...)
            Castor angle [rad].
        """
        return self.orientation + _angle("beta", beta)

    def rolling_row(self, beta=0.0) -> np.ndarray:
        """[cos theta, sin theta, x sin theta - y cos theta], shape (..., 3): rolling_row . xi = R phi_dot.

        The contact trails the pivot along e, so e . v_contact = e . v_pivot.

        Parameters
        ----------
        beta : array_like, shape (...)
            Castor angle [rad].
        """
        return _rolling(self.x, self.y, self.heading(beta))

    def no_slip_row(self, beta=0.0) -> np.ndarray:
        """[-sin theta, cos theta, x cos theta + y sin theta], shape (..., 3): no_slip_row . xi = d (r + beta_dot).

        Parameters
        ----------
        beta : array_like, shape (...)
            Castor angle [rad].
        """
        return _no_slip(self.x, self.y, self.heading(beta))

    def steering_rate_row(self, beta=0.0) -> np.ndarray:
        """c = no_slip_row / d - (0, 0, 1), shape (..., 3): the castor's own rate beta_dot = c . xi [rad/s].

        Parameters
        ----------
        beta : array_like, shape (...)
            Castor angle [rad].
        """
        return self.no_slip_row(beta) / self.offset - np.array([0.0, 0.0, 1.0])

    def wheel_rate_row(self, beta=0.0) -> np.ndarray:
        """h = rolling_row / R, shape (..., 3): phi_dot = h . xi [rad/s].

        Parameters
        ----------
        beta : array_like, shape (...)
            Castor angle [rad].
        """
        return self.rolling_row(beta) / self.radius


@dataclass(frozen=True)
class SwedishWheel(_StandardWheel):
    """A Swedish wheel: free rollers on its rim, their axes at ``roller_angle`` gamma to the wheel plane.

    gamma = 0 is an omni wheel (free to slide along its axle); gamma = +-pi/4 a mecanum wheel. gamma is
    the angle, seen from above and counter-clockwise, from e to the axis of the roller that touches the
    ground. The ground force on the wheel acts along that axis only, so the wheel gives no no-slip row.

    Parameters
    ----------
    position : (float, float)
        Wheel centre (x, y) [m] in B.
    orientation : float
        alpha [rad], angle from x_B to the wheel's rolling direction e.
    radius : float
        R [m], > 0.
    roller_angle : float
        gamma [rad], |gamma| < pi/2 (a roller axis along the axle could not pass on the wheel's spin).
    mass, spin_inertia, yaw_inertia : float
        As for :class:`FixedWheel` [kg, kg m^2, kg m^2], >= 0; the rollers are massless.
    driven : bool
        Whether a motor applies a torque about the axle (default True).
    """

    position: tuple[float, float]
    orientation: float
    radius: float
    roller_angle: float
    _: KW_ONLY
    mass: float = 0.0
    spin_inertia: float = 0.0
    yaw_inertia: float = 0.0
    driven: bool = True

    kind: ClassVar[str] = "swedish"
    steerable: ClassVar[bool] = False
    is_castor: ClassVar[bool] = False
    constrains_body: ClassVar[bool] = False

    def __post_init__(self):
        super().__post_init__()
        gamma = _number("roller_angle", self.roller_angle)
        if not abs(gamma) < np.pi / 2 or np.cos(gamma) < 1e-9:
            raise ValueError(f"roller_angle: expected |gamma| < pi/2 rad, got {gamma!r}")
        object.__setattr__(self, "roller_angle", gamma)

    @property
    def _rate_offset(self) -> float:
        return self.roller_angle

    @property
    def _rate_scale(self) -> float:
        return self.radius * np.cos(self.roller_angle)

    def rolling_row(self) -> np.ndarray:
        """[cos(alpha+gamma), sin(alpha+gamma), x sin(alpha+gamma) - y cos(alpha+gamma)], shape (3,).

        rolling_row . xi = R cos(gamma) phi_dot [m/s]: the velocity of the wheel centre along the
        roller axis, which the wheel's spin alone carries.
        """
        return _rolling(self.x, self.y, self.orientation + self.roller_angle)

    def wheel_rate_row(self) -> np.ndarray:
        """h = rolling_row / (R cos gamma), shape (3,): phi_dot = h . xi [rad/s]."""
        return self.rolling_row() / self._rate_scale


Wheel = Union[FixedWheel, SteerableWheel, CastorWheel, SwedishWheel]

WHEEL_KINDS: dict[str, type] = {cls.kind: cls for cls in (FixedWheel, SteerableWheel, CastorWheel, SwedishWheel)}
