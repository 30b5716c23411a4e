"""A differential drive's effective wheel radius and track, from a log's kinematics alone."""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from .. import _validate as check
from .filters import _noise_variance
from .logs import _is_log
from .result import _WORDS

__all__ = ["wheel_geometry", "WheelGeometry"]

# -- the wheels' effective geometry, from the kinematics --------------------------------------------------
#
# A separate least-squares step, on the kinematics alone (no forces, no derivatives). A differential drive
# rolls by R phi_dot = [u - L r, u + L r] ([left, right]), so with s = phi_L + phi_R, d = phi_R - phi_L:
#
#     u = a s,   r = b d,   a = R / 2,   b = R / (2 L)
#
# two regressions through the origin on the log's samples, which odometry (or an IMU's r) and the wheel
# rates give independently when they come from different sensors; R = 2 a and the track 2 L = 2 a / b.
# The wheel rates' own noise (variance from their fourth differences) biases a and b towards zero by
# K sigma_s^2 / sum s^2: it is removed (corrected least squares, as identify does for its own). The covariance of (a, b) is the
# sandwich sum_l sum_k x_k x_{k+l} gamma(l) / (sum x^2)^2 with the residuals' auto- and cross-covariances
# gamma up to _GEOMETRY_LAGS samples (resampling onto the grid correlates neighbouring samples), and the
# delta method carries it to (R, 2 L).

_GEOMETRY_LAGS = 4


@dataclass(frozen=True, eq=False)
class WheelGeometry:
    """A differential drive's effective wheel radius and track from a log's velocities and wheel rates.

    Attributes
    ----------
    radius, track : float
        The effective wheel radius R [m] and track 2 L [m] (the distance between the wheels' contacts).
    stderr : mapping of str to float
        Their standard errors [m], by ``"wheel_radius"`` and ``"track"``.
    covariance : ndarray, shape (2, 2)
        Cov(R, 2 L) [m^2].
    nominal : mapping of str to float
        The robot's own values [m], by the same names.
    residual : ndarray, shape (2,)
        The rms of u - R s / 2 [m/s] and of r - R d / (2 L) [rad/s] over the samples.
    samples : int
        The number of samples used.
    """

    radius: float
    track: float
    stderr: Mapping[str, float]
    covariance: np.ndarray
    nominal: Mapping[str, float]
    residual: np.ndarray
    samples: int

    def summary(self) -> str:
        """Two lines: each estimate with its standard error, against the nominal value."""
        out = []
        for name, value in (("wheel_radius", self.radius), ("track", self.track)):
            se, nom = self.stderr[name], self.nominal[name]
            z = (value - nom) / se if se > 0 else math.inf
            out.append(f"  {_WORDS[name]} = {value:.6g} +- {se:.2g} m (nominal {nom:.6g} m, {z:+.2g} sigma)")
        return "\n".join(out)


def _coaxial(robot) -> bool:
    """Two wheels on one axle through B, both rolling along x_B (a differential drive's layout)."""
    wheels = [w for w in getattr(robot, "wheels", ()) if getattr(w, "kind", "") != "castor"]
    if len(wheels) != 2 or any(getattr(w, "kind", "") != "fixed" for w in wheels):
        return False
    (x0, y0), (x1, y1) = (tuple(np.asarray(w.position, dtype=float)) for w in wheels)
    same = abs(wheels[0].radius - wheels[1].radius) <= 1e-12 * wheels[0].radius
    return (
        same
        and abs(x0) < 1e-12
        and abs(x1) < 1e-12
        and y0 > 0
        and abs(y0 + y1) < 1e-12
        and all(abs(math.sin(float(w.orientation))) < 1e-12 and math.cos(float(w.orientation)) > 0 for w in wheels)
    )


def _lagged(x: np.ndarray, y: np.ndarray, ex: np.ndarray, ey: np.ndarray, lags: int) -> float:
    """sum_l sum_k x_k y_{k+l} gamma_{ex,ey}(l) for |l| <= lags: the covariance of sum x e_x and sum y e_y."""
    K = x.size
    total = 0.0
    for j in range(-lags, lags + 1):  # the lag l of the docstring
        if j >= 0:
            g = float(ex[: K - j] @ ey[j:]) / K
            total += float(x[: K - j] @ y[j:]) * g
        else:
            g = float(ex[-j:] @ ey[: K + j]) / K
            total += float(x[-j:] @ y[: K + j]) * g
    return total


def wheel_geometry(log, robot) -> WheelGeometry:
    """The effective wheel radius and track of a differential drive, from a log's body velocity and wheel rates.

    A least-squares step on the kinematics alone, apart from :func:`identify`'s on the dynamics (which
    uses the robot's nominal geometry): u = (R / 2)(phi_L + phi_R) and r = (R / 2 L)(phi_R - phi_L) over
    the log's samples, the bias of the wheel rates' noise removed, with standard errors that allow for
    the residuals' correlation over a few samples (see the comment above the code). It finds where
    odometry (or an IMU's yaw rate) and the wheel encoders disagree with the nominal values: a worn
    or soft tyre's rolling radius, the contact points' spread. Where the odometry is itself computed
    from the same wheel rates with the nominal values, they agree by construction: the estimate is the
    nominal one with a standard error near 0, and says nothing about the real wheels.

    Parameters
    ----------
    log : Log
        With ``velocity`` (u and r in B) and ``wheel_rates`` [rad/s] (or ``wheel_angles`` [rad],
        differentiated by central differences) of the two wheels, [left, right].
    robot : WheeledRobot
        A differential drive (two fixed wheels on one axle through B, rolling along x_B): its nominal
        radius and track.

    Raises
    ------
    ValueError
        A robot of another layout, a log without velocity or wheel rates, or wheel rates that never change
        sign between the wheels (no turning: the track is not determined) or never move.
    """
    if not _coaxial(robot):
        raise ValueError(f"robot: wheel_geometry takes a differential drive (two fixed wheels on one axle through B), got {robot!r}")
    if not _is_log(log) or log.velocity is None:
        raise ValueError("log: expected a Log with a body velocity (odometry) and wheel rates")
    if log.wheel_rates is not None:
        rates = log.wheel_rates
    elif log.wheel_angles is not None:
        rates = np.gradient(log.wheel_angles, log.t, axis=0)
    else:
        raise ValueError(f"{log.source}: wheel_rates: the log has neither wheel rates nor wheel angles")
    if rates.shape[1] != 2:
        raise ValueError(f"{log.source}: wheel_rates: {rates.shape[1]} wheels in the log, a differential drive has 2")
    wheels = [w for w in robot.wheels if w.kind != "castor"]
    R0, L0 = float(wheels[0].radius), float(wheels[0].position[1])
    s, d = rates[:, 0] + rates[:, 1], rates[:, 1] - rates[:, 0]
    u, r = log.velocity[:, 0], log.velocity[:, 2]
    K = s.size
    noise = _noise_variance(rates)
    Hs = float(s @ s) - K * float(noise.sum())  # the wheel rates' noise removed (errors in variables)
    Hd = float(d @ d) - K * float(noise.sum())
    if not (Hs > 0 and Hd > 0) or not np.any(np.abs(d) > 10 * math.sqrt(noise.sum())):
        raise ValueError(f"{log.source}: wheel_rates: the wheels do not {'turn' if Hs <= 0 else 'turn at different rates'} beyond their "
                         "noise: the log cannot determine the radius and the track (drive and turn the robot)")  # fmt: skip
    a, b = float(s @ u) / Hs, float(d @ r) / Hd
    eu, er = u - a * s, r - b * d
    lags = min(_GEOMETRY_LAGS, K - 1)
    cov_ab = np.array([[_lagged(s, s, eu, eu, lags) / Hs**2, _lagged(s, d, eu, er, lags) / (Hs * Hd)],
                       [_lagged(d, s, er, eu, lags) / (Hd * Hs), _lagged(d, d, er, er, lags) / Hd**2]])  # fmt: skip
    cov_ab = 0.5 * (cov_ab + cov_ab.T)
    # R = 2 a, 2 L = 2 a / b
    J = np.array([[2.0, 0.0], [2.0 / b, -2.0 * a / b**2]])
    cov = J @ cov_ab @ J.T
    radius, track = 2.0 * a, 2.0 * a / b
    se = np.sqrt(np.maximum(np.diag(cov), 0.0))
    return WheelGeometry(
        radius=radius, track=track, stderr=MappingProxyType({"wheel_radius": float(se[0]), "track": float(se[1])}),
        covariance=check.frozen(cov), nominal=MappingProxyType({"wheel_radius": R0, "track": 2.0 * L0}),
        residual=check.frozen(np.array([math.sqrt(float(eu @ eu) / K), math.sqrt(float(er @ er) / K)])), samples=K,
    )  # fmt: skip
