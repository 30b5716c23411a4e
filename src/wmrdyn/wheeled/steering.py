"""Steering linkages: how the robot's steering states s set the angles beta of its steerable wheels.

A linkage maps k steering states s [rad] to the n steering angles beta [rad] of the robot's steerable
wheels (in wheel order), beta = beta(s), and gives the Jacobian dbeta/ds, so that
beta_dot = (dbeta/ds) s_dot. The steering rates s_dot [rad/s] are the robot's steering inputs.

- :class:`IndependentSteering`: each steerable wheel has its own state, beta = s (the default).
- :class:`AckermannSteering`: one state, the angle delta of a virtual front wheel on the centre line,
  turns a left and a right front wheel so that all their axles meet the rear axle's line in one point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validate as check

__all__ = ["IndependentSteering", "AckermannSteering"]


@dataclass(frozen=True)
class IndependentSteering:
    """beta = s: one steering state per steerable wheel.

    Parameters
    ----------
    n_wheels : int
        Number of steerable wheels (and of steering states), >= 0.
    """

    n_wheels: int

    def __post_init__(self):
        if isinstance(self.n_wheels, bool) or not isinstance(self.n_wheels, (int, np.integer)) or self.n_wheels < 0:
            raise ValueError(f"n_wheels: expected an integer >= 0, got {check._show(self.n_wheels)}")

    @property
    def size(self) -> int:
        """k, the number of steering states."""
        return self.n_wheels

    def angles(self, s) -> np.ndarray:
        """beta = s [rad], shape (..., n).

        Parameters
        ----------
        s : array_like, shape (..., n)
            Steering states [rad].
        """
        return check.as_float_array("s", s)

    def jacobian(self, s) -> np.ndarray:
        """dbeta/ds = identity, shape (..., n, n).

        Parameters
        ----------
        s : array_like, shape (..., n)
            Steering states [rad].
        """
        s = check.as_float_array("s", s)
        return np.broadcast_to(np.eye(self.n_wheels), s.shape[:-1] + (self.n_wheels, self.n_wheels))

    def hessian(self, s) -> np.ndarray:
        """d2beta/ds2 = 0, shape (..., n, n, n).

        Parameters
        ----------
        s : array_like, shape (..., n)
            Steering states [rad].
        """
        s = check.as_float_array("s", s)
        return np.zeros(s.shape[:-1] + (self.n_wheels,) * 3)


@dataclass(frozen=True, init=False)
class AckermannSteering:
    """Ackermann steering of a front-left and a front-right wheel by one angle delta.

    The front wheels sit ``wheelbase`` L ahead of the rear axle and ``half_track`` t to the left and
    right of the centre line. A virtual wheel on the centre line at angle delta puts the instantaneous
    centre of rotation on the rear axle's line at distance L / tan(delta); each front wheel turns so
    that its axle passes through that point:

        beta_left  = atan2(L sin delta, L cos delta - t sin delta)
        beta_right = atan2(L sin delta, L cos delta + t sin delta)
        dbeta/ddelta = L^2 / Q,   Q = (L cos delta -+ t sin delta)^2 + (L sin delta)^2
        d2beta/ddelta2 = -L^2 (-+ 2 L t cos 2 delta + t^2 sin 2 delta) / Q^2

    The second derivative makes beta_ddot = beta'(delta) delta_ddot + beta''(delta) delta_dot^2 nonzero
    even at a constant steering rate (see the steering reaction in :mod:`wmrdyn.wheeled.robot`).

    Parameters
    ----------
    wheelbase : float
        L [m], > 0: from the rear axle to the front axle.
    half_track : float
        t [m], > 0: half the distance between the front wheels.
    """

    wheelbase: float
    half_track: float

    def __init__(self, wheelbase, half_track):
        for name, value in (("wheelbase", wheelbase), ("half_track", half_track)):
            arr = check.positive(name, value)
            if arr.ndim != 0:
                raise ValueError(f"{name}: expected one number, got shape {arr.shape}")
            object.__setattr__(self, name, float(arr))

    size = 1
    n_wheels = 2

    def _terms(self, s):
        delta = check.as_float_array("s", s)[..., 0]
        L, t = self.wheelbase, self.half_track
        Y = L * np.sin(delta)
        X = np.stack([L * np.cos(delta) - t * np.sin(delta), L * np.cos(delta) + t * np.sin(delta)], axis=-1)
        return Y[..., None], X

    def angles(self, s) -> np.ndarray:
        """(beta_left, beta_right) [rad], shape (..., 2).

        Parameters
        ----------
        s : array_like, shape (..., 1)
            The steering state delta [rad], the angle of the virtual centre-line wheel.
        """
        Y, X = self._terms(s)
        return np.arctan2(Y, X)

    def jacobian(self, s) -> np.ndarray:
        """dbeta/ddelta, shape (..., 2, 1) [rad/rad].

        Parameters
        ----------
        s : array_like, shape (..., 1)
            The steering state delta [rad].
        """
        Y, X = self._terms(s)
        return (self.wheelbase**2 / (X**2 + Y**2))[..., None]

    def hessian(self, s) -> np.ndarray:
        """d2beta/ddelta2, shape (..., 2, 1, 1) [rad/rad^2].

        Parameters
        ----------
        s : array_like, shape (..., 1)
            The steering state delta [rad].
        """
        Y, X = self._terms(s)
        delta = check.as_float_array("s", s)[..., 0:1]
        L, t = self.wheelbase, self.half_track
        sign = np.array([-1.0, 1.0])
        dQ = sign * 2 * L * t * np.cos(2 * delta) + t**2 * np.sin(2 * delta)
        return (-(L**2) * dQ / (X**2 + Y**2) ** 2)[..., None, None]
