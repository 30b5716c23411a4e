"""Identification: a robot's inertial parameters from a log, by least squares on D xi_dot + n(xi) = tau.

The equations of motion of the rigid body (:class:`~wmrdyn.model.body.RigidBody`) are linear in the
inertial parameters theta = (m, m x_bc, m y_bc, I_B), with I_B = I_cz + m (x_bc^2 + y_bc^2) the yaw
inertia about B (Atkeson, An and Hollerbach 1986 for the idea on manipulators):

    tau = Y(xi, xi_dot) theta

    F_x = m (u_dot - r v) - (m x_bc) r^2      - (m y_bc) r_dot
    F_y = m (v_dot + r u) + (m x_bc) r_dot    - (m y_bc) r^2
    M_z = I_B r_dot + (m x_bc)(v_dot + r u)   - (m y_bc)(u_dot - r v)

(:func:`regressor`; the same numbers as :meth:`RigidBody.inverse_dynamics`). A log gives xi at
evenly spaced times and tau; :func:`identify` smooths xi and differentiates it with Savitzky-Golay
filters (Savitzky and Golay 1964), stacks Y over the samples and solves for theta. For a wheeled robot
on ideal rolling with a fixed wheel layout the equations are the admissible projections Sigma^T of
D_w xi_dot + n_w = B w + tau, linear in (theta, I_s) with I_s the wheels' spin inertia.

**The noise model and the estimator.** Each velocity channel c carries white noise of variance
sigma_c^2, and each force row white noise of variance sigma_tau^2 (zero for a commanded input); both
are estimated from the log, from the fourth differences of each channel (var 70 sigma^2 for white
noise), which a smooth signal sampled well above its bandwidth hardly changes: their mean square over
those within five robust standard deviations, so that isolated jumps (a step input) do not count.
The smoothed velocity and its derivative are then xi_s = c0 * xi and xi_dot_s = c1 * xi (the
filters' central coefficients), and the noise enters the regressor itself: least squares on
Y(xi_s, xi_dot_s) is biased towards zero (errors in variables), by E[dY^T dY] theta, which for the
derivative noise (variance sigma^2 |c1|^2, large for short windows) amounts to several standard errors.
:func:`identify` removes that bias in closed form (corrected least squares):

    (Y^T Y - E[dY^T dY] - sum_k (Y_k^T E[dY_k] + E[dY_k]^T Y_k)) theta = Y^T tau - sum_k E[dY_k]^T tau_k

with the expectations from the filters' coefficients and the estimated sigma_c^2. Its covariance
follows the noise through the whole chain instead of treating the residuals as independent (they are
not: the smoothing correlates them over a window, and their own noise is in the regressor): to first
order, theta_hat - theta = -H^-1 sum_m G_m e_m with e_m the raw velocity noise at sample m and G_m its
weight through both filters and the regressor,

    Cov(theta_hat) = H^-1 (sum_m G_m S G_m^T + sum_k Y_k^T S_tau Y_k + M_2) H^-1,

where S = diag(sigma_c^2), H the corrected Y^T Y, and M_2 the variance of the leading second-order term
(the derivative noise times itself, 2 L tr(P_a S P_b S), L the sum of the squared autocorrelations of
c1). The naive sigma^2 (Y^T Y)^-1 is wrong here: the residuals' variance is that of the derivative
noise, but Y^T projects most of it away (the derivative filter's noise is at high frequencies, the
regressor at low ones), so it overstates the spread 2 to 12 times, while ignoring the bias would
leave intervals centred up to 4 standard errors off. A Newey-West (1987) estimate with a Bartlett
kernel over two windows also overstates it (about twice), and a truncated kernel scatters by 45 % from
log to log. ``docs/identification.md`` has the measurements and the coverage test (95 % intervals
over 1000 noisy logs: 94 to 96 % hold the truth).

What the standard errors leave out: the Savitzky-Golay filters' own error on the noise-free signal
(their polynomial does not follow a signal that changes too fast within the window), which shrinks
as the window does; model error (friction, a tyre that slips: :attr:`Identification.misfit` compares
the residuals with what the noise explains); noise that is not white. At noise well above 1e-3 the
expansion's next terms make the standard errors err on the large side (7 to 35 % at 3 to 100
times the noise, measured). Choose the
window short enough for the signal and long enough for the noise: the share of noise in the
regressor (:attr:`Identification.regressor_noise`) grows as the window shortens, and :func:`identify`
warns above 10 %, since the correction is then large and the result rests on the noise model.

**Physical consistency.** A body needs m > 0 and I_cz = I_B - ((m x_bc)^2 + (m y_bc)^2) / m > 0
(D positive definite), and a wheel I_s >= 0. When the unconstrained estimate meets these, it is also
the constrained least-squares estimate (the constraint is not active); when it does not, the
constrained optimum lies on the boundary, where no body exists (m = 0 or I_cz = 0), so
:func:`identify` refuses the log with a ``ValueError`` that shows the estimate, rather than
returning a degenerate body with meaningless standard errors.
"""

from __future__ import annotations

import dataclasses
import math
import warnings
from dataclasses import dataclass
from pathlib import Path
from types import MappingProxyType
from typing import Mapping

import numpy as np

from . import _validate as check
from .engine.inputs import InputTable
from .engine.trajectory import Trajectory
from .model.body import RigidBody

__all__ = [
    "identify",
    "Identification",
    "IdentificationWarning",
    "regressor",
    "inertial_parameters",
    "multisine",
    "wheel_geometry",
    "WheelGeometry",
    "MULTISINE_FREQUENCIES",
    "THETA",
    "DEFAULT_WINDOW",
    "DEFAULT_POLYORDER",
    "POOR_EXCITATION",
]

THETA = ("m", "m_x_bc", "m_y_bc", "I_B")
"""The names of the linear parameters theta = (m [kg], m x_bc [kg m], m y_bc [kg m], I_B [kg m^2])."""

DEFAULT_WINDOW = 0.25
"""The Savitzky-Golay window [s] when none is given (at least 2 polyorder + 1 samples)."""

DEFAULT_POLYORDER = 5
"""The Savitzky-Golay polynomial order when none is given."""

POOR_EXCITATION = 1e3
"""The condition number of the column-scaled regressor above which :func:`identify` warns."""

_RANK_DEFICIENT = 1e8  # condition number above which theta is not determined at all: refused
_NOISY_REGRESSOR = 0.1  # share of noise in the regressor (Identification.regressor_noise) above which it warns
_MISFIT = 2.0  # residuals' mean square over the predicted one above which it warns
_LARGE_STDERR = 0.3  # relative standard error of m, I_cz, I_B, I_s above which it warns
_UNEVEN = 1e-3  # relative spread of the time steps above which a log is refused
_MAX_HEADER_BYTES = 65536  # a CSV log's header line, read in at most this many bytes before anything else
_MAX_COLUMNS = 1024  # and at most this many columns in it
_UNIDENTIFIED = 4.0  # a column whose energy is within this many standard deviations of its noise's: refused
_SLIP_SIGMAS = 6.0  # a no-slip row broken by more than this many times its noise (plus _SLIP_SHARE |xi|): refused
_SLIP_SHARE = 1e-3
_FORCE_COLUMNS = ("Fx", "Fy", "Mz")
_VELOCITY_COLUMNS = ("u", "v", "r")
_ROW_NAMES = ("F_x", "F_y", "M_z")
_ROW_UNITS = ("N", "N", "N m")
_Z4 = 70.0  # var of the fourth difference of white noise = 70 sigma^2 (binomial coefficients of order 8)
_MAD = 1.482602218505602  # sigma of a normal distribution = 1.4826 x its median absolute deviation


class IdentificationWarning(UserWarning):
    """The log determines the parameters poorly (weak excitation, or a window too short for its noise)."""


# -- an input that excites every parameter ---------------------------------------------------------------

MULTISINE_FREQUENCIES = (0.1, 0.23, 0.37, 0.61, 0.83, 1.17)  # [Hz]: no one a multiple of another below 1.2 Hz


def multisine(duration, amplitude, *, offset=0.0, frequencies=MULTISINE_FREQUENCIES, dt=1e-3, seed=0, name="tau") -> InputTable:
    """A rich input for identification: on each channel a sum of sinusoids with random phases, as a table.

    Channel c is offset_c + amplitude_c / sqrt(n) sum_i sin(2 pi f_i t + phi_ci), with the phases phi
    drawn uniformly from ``seed``: its root-mean-square is amplitude_c / sqrt(2). Several incommensurate
    frequencies on every channel make the columns of the regressor (accelerations, r^2, r u, ...)
    independent, so that the log determines every parameter (a small condition number).

    Parameters
    ----------
    duration : float
        The span of the table [s], > 0 (the input is held at its last value beyond it).
    amplitude : array_like, shape (n_channels,)
        The amplitude of each channel (for tau: F_x [N], F_y [N], M_z [N m]; for wheel torques [N m]).
    offset : float or array_like, shape (n_channels,)
        A constant added to each channel (default 0), in the same units.
    frequencies : sequence of float
        The frequencies f_i [Hz], > 0 (default :data:`MULTISINE_FREQUENCIES`, 0.1 to 1.17 Hz).
    dt : float
        The table's row spacing [s] (default 1 ms: a piecewise-linear table this fine is smooth to
        the Savitzky-Golay filters of a log sampled at 10 ms).
    seed : int
        Seeds the phases.
    name : str
        The input's name in error messages (``"tau"`` or ``"wheel_torques"``).
    """
    duration = float(check.positive("duration", duration))
    dt = float(check.positive("dt", dt))
    amp = check.finite("amplitude", amplitude)
    if amp.ndim != 1 or amp.size < 1:
        raise ValueError(f"amplitude: expected one amplitude per channel, shape (n,), got shape {amp.shape}")
    f = check.positive("frequencies", frequencies)
    if f.ndim != 1 or f.size < 1:
        raise ValueError(f"frequencies: expected a sequence of frequencies [Hz], got shape {f.shape}")
    off = np.broadcast_to(check.finite("offset", offset), amp.shape)
    t = np.linspace(0.0, duration, int(round(duration / dt)) + 1)
    phases = np.random.default_rng(seed).uniform(0.0, 2 * np.pi, (amp.size, f.size))
    # u_c(t) = offset_c + amplitude_c / sqrt(n) sum_i sin(2 pi f_i t + phi_ci)
    waves = np.sin(2 * np.pi * f[None, :, None] * t[None, None, :] + phases[:, :, None]).sum(axis=1)
    values = off[:, None] + amp[:, None] * waves / np.sqrt(f.size)
    return InputTable(t, values.T, name=name)


# -- the regressor --------------------------------------------------------------------------------------


def inertial_parameters(body: RigidBody) -> np.ndarray:
    """theta = (m [kg], m x_bc [kg m], m y_bc [kg m], I_B [kg m^2]) of ``body``, shape ``batch_shape + (4,)``.

    I_B = I_cz + m (x_bc^2 + y_bc^2) is the yaw inertia about B (:attr:`RigidBody.inertia_about_body`).

    Parameters
    ----------
    body : RigidBody
        The body (batched parameters give one theta per robot).
    """
    m, xb, yb, IB = np.broadcast_arrays(body.mass, body.x_bc, body.y_bc, body.inertia_about_body)
    return np.stack([m, m * xb, m * yb, IB], axis=-1)


def regressor(xi, xi_dot) -> np.ndarray:
    """Y(xi, xi_dot), shape ``(..., 3, 4)``, with tau = Y theta for theta = (m, m x_bc, m y_bc, I_B).

    Rows (F_x [N], F_y [N], M_z [N m]) in B, columns the entries of :data:`THETA`:

        Y = [[u_dot - r v,   -r^2,            -r_dot,            0    ],
             [v_dot + r u,    r_dot,          -r^2,              0    ],
             [0,              v_dot + r u,    -(u_dot - r v),    r_dot]]

    so that ``regressor(xi, xi_dot) @ inertial_parameters(body)`` equals
    ``body.inverse_dynamics(xi, xi_dot)``: D xi_dot + n(xi).

    Parameters
    ----------
    xi : array_like, shape (..., 3)
        Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
    xi_dot : array_like, shape (..., 3)
        Its time derivative (u_dot, v_dot [m/s^2], r_dot [rad/s^2]), B-frame components.
    """
    xi = check.vector("xi", xi, 3)
    xi_dot = check.vector("xi_dot", xi_dot, 3)
    xi, xi_dot = np.broadcast_arrays(xi, xi_dot)
    return _body_regressor(xi, xi_dot)


def _body_regressor(xi: np.ndarray, xi_dot: np.ndarray) -> np.ndarray:
    u, v, r = xi[..., 0], xi[..., 1], xi[..., 2]
    ud, vd, rd = xi_dot[..., 0], xi_dot[..., 1], xi_dot[..., 2]
    ax = ud - r * v  # the centroid's acceleration in B, without the terms of the offset P
    ay = vd + r * u
    Y = np.zeros(xi.shape[:-1] + (3, 4))
    # F_x = m (u_dot - r v) - (m x_bc) r^2 - (m y_bc) r_dot
    Y[..., 0, 0], Y[..., 0, 1], Y[..., 0, 2] = ax, -(r**2), -rd
    # F_y = m (v_dot + r u) + (m x_bc) r_dot - (m y_bc) r^2
    Y[..., 1, 0], Y[..., 1, 1], Y[..., 1, 2] = ay, rd, -(r**2)
    # M_z = I_B r_dot + (m x_bc)(v_dot + r u) - (m y_bc)(u_dot - r v)
    Y[..., 2, 1], Y[..., 2, 2], Y[..., 2, 3] = ay, -ax, rd
    return Y


def _body_jacobians(xi: np.ndarray) -> np.ndarray:
    """dY/d xi_c, shape (K, 3 channels, 3 rows, 4): Y is quadratic in xi, so these are linear in xi."""
    u, v, r = xi[:, 0], xi[:, 1], xi[:, 2]
    J = np.zeros((xi.shape[0], 3, 3, 4))
    J[:, 0, 1, 0] = J[:, 0, 2, 1] = r  # d/du: (v_dot + r u) -> r
    J[:, 1, 0, 0] = -r  # d/dv: (u_dot - r v) -> -r
    J[:, 1, 2, 2] = r
    J[:, 2, 0, 0], J[:, 2, 0, 1] = -v, -2 * r  # d/dr
    J[:, 2, 1, 0], J[:, 2, 1, 2] = u, -2 * r
    J[:, 2, 2, 1], J[:, 2, 2, 2] = u, v
    return J


def _body_rate_jacobians() -> np.ndarray:
    """dY/d xi_dot_c, shape (3 channels, 3 rows, 4): constant, Y is linear in xi_dot."""
    J = np.zeros((3, 3, 4))
    J[0, 0, 0], J[0, 2, 2] = 1.0, -1.0  # u_dot
    J[1, 1, 0], J[1, 2, 1] = 1.0, 1.0  # v_dot
    J[2, 0, 2], J[2, 1, 1], J[2, 2, 3] = -1.0, 1.0, 1.0  # r_dot
    return J


def _body_curvatures() -> np.ndarray:
    """d^2 Y / d xi_c^2, shape (3 channels, 3 rows, 4): only -r^2 has one (the mixed terms r v, r u
    pair two independent channels, whose noise products average to zero)."""
    C = np.zeros((3, 3, 4))
    C[2, 0, 1] = C[2, 1, 2] = -2.0
    return C


@dataclass(frozen=True)
class _Equations:
    """The equations a log is fitted to: rows P^T (Y(xi, xi_dot) theta_body [+ H^T H xi_dot I_s]) = P^T tau.

    ``project`` (3, R) selects the rows (the identity for a rigid body, the mobility basis Sigma of a
    wheeled robot), ``spin`` (3, 3) is H^T H (None without wheels).
    """

    project: np.ndarray
    rows: tuple[str, ...]
    units: tuple[str, ...]
    spin: np.ndarray | None = None

    @property
    def names(self) -> tuple[str, ...]:
        return THETA + (("I_s",) if self.spin is not None else ())

    def regressor(self, xi, xi_dot) -> np.ndarray:
        Y = _body_regressor(xi, xi_dot)
        if self.spin is not None:  # D_w = D + I_s H^T H: the column of I_s is H^T H xi_dot
            Y = np.concatenate([Y, (xi_dot @ self.spin.T)[..., :, None]], axis=-1)
        return np.einsum("ir,...ip->...rp", self.project, Y)

    def jacobians(self, xi) -> np.ndarray:
        J = _body_jacobians(xi)
        if self.spin is not None:
            J = np.concatenate([J, np.zeros(J.shape[:-1] + (1,))], axis=-1)
        return np.einsum("ir,kcip->kcrp", self.project, J)

    def rate_jacobians(self) -> np.ndarray:
        J = _body_rate_jacobians()
        if self.spin is not None:
            J = np.concatenate([J, self.spin.T[:, :, None]], axis=-1)  # d(H^T H xi_dot)_i / d xi_dot_c
        return np.einsum("ir,cip->crp", self.project, J)

    def curvatures(self) -> np.ndarray:
        C = _body_curvatures()
        if self.spin is not None:
            C = np.concatenate([C, np.zeros(C.shape[:-1] + (1,))], axis=-1)
        return np.einsum("ir,cip->crp", self.project, C)


_RIGID = _Equations(project=np.eye(3), rows=_ROW_NAMES, units=_ROW_UNITS)


def _wheeled_equations(robot) -> _Equations:
    """The admissible rows of a fixed-layout robot on ideal rolling, and its H^T H."""
    from .wheeled.robot import WheeledRobot

    if not isinstance(robot, WheeledRobot):
        raise TypeError(f"robot: expected a WheeledRobot (e.g. a DifferentialDrive) or None, got {check._show(robot)}")
    if robot.ground is not None or robot.steering_size or robot.n_castors:
        raise ValueError(
            "robot: identification takes a robot on ideal rolling (ground=None) with fixed wheels or Swedish "
            f"wheels only, got {robot!r}"
        )
    if robot.chassis.batch_shape:
        raise ValueError(f"robot: expected one robot, got a batch of shape {robot.chassis.batch_shape}")
    H = np.asarray(robot.wheel_rate_matrix(), dtype=float)
    S = np.asarray(robot.mobility_matrix(), dtype=float)
    # where the admissible directions are axes of B (a differential drive: u and r), keep the rows'
    # own names and units; otherwise the rows are the components of Sigma^T tau
    axes = np.abs(S) > 1 - 1e-12
    if np.all(np.sum(axes, axis=0) == 1) and np.allclose(np.abs(S)[~axes], 0.0, atol=1e-12):
        index = [int(np.argmax(axes[:, j])) for j in range(S.shape[1])]
        order = np.argsort(index)
        S = np.abs(S[:, order])
        rows = tuple(_ROW_NAMES[index[j]] for j in order)
        units = tuple(_ROW_UNITS[index[j]] for j in order)
    else:
        rows = tuple(f"(Sigma^T tau)_{j}" for j in range(S.shape[1]))
        units = ("-",) * S.shape[1]
    return _Equations(project=S, rows=rows, units=units, spin=H.T @ H)


# -- the log ------------------------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Log:
    t: np.ndarray
    xi: np.ndarray  # (T, 3)
    tau: np.ndarray  # (T, 3): F_x, F_y, M_z in B (a wheeled robot's B w + tau)
    source: str
    csv: bool = False  # read from a CSV file: its fields are columns, its samples rows (counted from 1)
    has_v: bool = True  # v was logged (a wheeled robot's CSV may leave it out: 0)
    forces: str = "tau"  # the field(s) that gave tau, as the messages name them


def _read_log(log, robot) -> _Log:
    if isinstance(log, Trajectory):
        if robot is None and "wheel_torques" in log.extra:
            raise ValueError("log: it records wheel_torques, a wheeled robot's log: give robot= (its lateral "
                             "constraint forces are not in tau, so the rigid body's equations do not hold)")
        return _checked_log(log.t, log.velocity, log.tau, "log")
    if isinstance(log, (str, Path)):
        return _read_csv(Path(log), robot)
    if _is_log(log):
        return _read_recorded(log, robot)
    raise TypeError(f"log: expected a Trajectory or the path of a CSV file (or a wmrdyn.Log), got {check._show(log)} ({type(log).__name__})")


def _is_log(log) -> bool:
    """A :class:`wmrdyn.Log` (recognised by its fields: this layer does not import ``io``)."""
    return all(hasattr(log, name) for name in ("t", "velocity", "tau", "wheel_torques", "wheel_rates", "streams", "source"))


def _read_recorded(log, robot) -> _Log:
    """A Log's velocity and forces: its tau, or for a wheeled robot its wheel torques through B (tau = B w)."""
    if log.velocity is None:
        raise ValueError(f"{log.source}: velocity: the log has no body velocity (odometry), which identification needs")
    if robot is not None and log.wheel_torques is not None:
        B = np.asarray(robot.input_matrix(), dtype=float)
        if log.wheel_torques.shape[1] != B.shape[1]:
            raise ValueError(f"{log.source}: wheel_torques: {log.wheel_torques.shape[1]} wheels in the log ({', '.join(log.wheel_names)}), "
                             f"but the robot has {B.shape[1]} driven wheels")  # fmt: skip
        data = _checked_log(log.t, log.velocity, log.wheel_torques @ B.T, log.source)
        return dataclasses.replace(data, forces="wheel_torques")
    if log.tau is None:
        what = "wheel_torques (with robot=)" if robot is None and log.wheel_torques is not None else "tau or wheel_torques"
        if robot is None and log.wheel_torques is not None:
            raise ValueError(f"{log.source}: the log records wheel_torques, a wheeled robot's log: give robot=")
        raise ValueError(f"{log.source}: the log has no forces ({what}), which identification needs")
    return _checked_log(log.t, log.velocity, log.tau, log.source)


def _read_header(path: Path) -> list[str]:
    """The names in the first line of a CSV log, read in at most :data:`_MAX_HEADER_BYTES` bytes (a
    header of megabytes is refused before it is read), UTF-8 with or without a byte-order mark."""
    try:
        with open(path, "rb") as fh:
            first = fh.readline(_MAX_HEADER_BYTES + 1)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the log ({exc.strerror or exc})") from None
    if len(first) > _MAX_HEADER_BYTES:
        raise ValueError(f"{path}: the header line is longer than {_MAX_HEADER_BYTES} bytes (a log's header names at most "
                         f"{_MAX_COLUMNS} columns, e.g. t,u,v,r,Fx,Fy,Mz): not a CSV log")  # fmt: skip
    try:
        text = first.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text file (expected a CSV log)") from None
    header = [name.strip() for name in text.strip().split(",")]
    if len(header) > _MAX_COLUMNS:
        raise ValueError(f"{path}: {len(header)} columns in the header, more than a log has (at most {_MAX_COLUMNS})")
    return header


def _read_csv(path: Path, robot) -> _Log:
    header = _read_header(path)
    where = {name: j for j, name in enumerate(header)}
    torques = sorted((n for n in header if n.startswith("wheel_torques_")), key=lambda n: int(n.rsplit("_", 1)[1]) if n.rsplit("_", 1)[1].isdigit() else -1)
    used = {"t", *_VELOCITY_COLUMNS, *_FORCE_COLUMNS, *torques}
    for name in header:  # the first name used twice: which column would be meant is not for us to guess
        at = [j + 1 for j, other in enumerate(header) if other == name]
        if name in used and len(at) > 1:
            raise ValueError(f"{path}: column {name} appears {len(at)} times in the header (columns {', '.join(map(str, at[:5]))}); "
                             "name each column once")  # fmt: skip
    if robot is None and torques:
        raise ValueError(f"{path}: it has wheel_torques columns, a wheeled robot's log: give robot= (its lateral "
                         "constraint forces are not in Fx, Fy, Mz, so the rigid body's equations do not hold)")
    needed = ["t", "u", "r"] + (["v"] if robot is None else [])
    if robot is None or not torques:
        needed += list(_FORCE_COLUMNS)
    missing = [name for name in needed if name not in where]
    if missing:
        what = "t, u, v, r, Fx, Fy, Mz" + ("" if robot is None else " (or t, u, r and wheel_torques_0, ... for a wheeled robot)")
        raise ValueError(f"{path}: missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)} (the log needs {what}); "
                         f"its header is {','.join(header)[:200]}")  # fmt: skip
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: not a table of numbers ({check._clip(str(exc))})") from None
    if table.shape[0] == 0:
        raise ValueError(f"{path}: the file has a header ({len(header)} columns) but no rows: a log needs its samples, one a row")
    if table.shape[1] != len(header):
        raise ValueError(f"{path}: {len(header)} columns in the header but {table.shape[1]} in the rows")

    def col(name):
        return table[:, where[name]] if name in where else np.zeros(table.shape[0])

    xi = np.stack([col(n) for n in _VELOCITY_COLUMNS], axis=-1)
    if all(n in where for n in _FORCE_COLUMNS):
        tau = np.stack([col(n) for n in _FORCE_COLUMNS], axis=-1)
    else:  # a wheeled robot's log of wheel torques: tau = B w
        w = np.stack([col(n) for n in torques], axis=-1)
        B = np.asarray(robot.input_matrix(), dtype=float)
        if w.shape[1] != B.shape[1]:
            raise ValueError(f"{path}: {w.shape[1]} wheel_torques columns, but the robot has {B.shape[1]} driven wheels")
        _check_columns(path, {f"wheel_torques_{j}": w[:, j] for j in range(w.shape[1])}, col("t"), bounded=True)
        tau = w @ B.T
        log = _checked_log(col("t"), xi, tau, str(path), csv=True, bound_forces=False)  # (the torques are bounded)
        return dataclasses.replace(log, has_v="v" in where, forces="columns " + ", ".join(torques))
    log = _checked_log(col("t"), xi, tau, str(path), csv=True)
    return dataclasses.replace(log, has_v="v" in where, forces="columns Fx, Fy, Mz")


def _check_columns(where, columns: Mapping[str, np.ndarray], t, bounded: bool = False) -> None:
    for name, values in columns.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            at = f" (t = {t[k]:.6g} s)" if np.isfinite(t[k]) else ""
            raise ValueError(f"{where}: column {name}: non-finite value {float(values[k])!r} in row {k + 1}{at}, {bad.size} such in all")
        if bounded:
            _check_bound(f"{where}: column {name}", values, t, "row", 1)


def _check_bound(label: str, values: np.ndarray, t, unit: str, first: int) -> None:
    """A velocity or force beyond :data:`~wmrdyn._validate.LARGEST`, as the robot's parameters are bounded
    (its squares and products would overflow the least squares)."""
    big = np.flatnonzero(np.abs(values) > check.LARGEST)
    if big.size:
        k = int(big[0])
        at = f" (t = {t[k]:.6g} s)" if np.isfinite(t[k]) else ""
        raise ValueError(f"{label}: value {float(values[k]):.6g} in {unit} {k + first}{at} is out of bounds (expected a finite value "
                         f"of magnitude at most {check.LARGEST:g}), {big.size} such in all")  # fmt: skip


def _checked_log(t, xi, tau, source: str, csv: bool = False, bound_forces: bool = True) -> _Log:
    t = np.asarray(t, dtype=float)
    xi = np.asarray(xi, dtype=float)
    tau = np.asarray(tau, dtype=float)
    if csv:
        names = {"t": t, **{n: xi[:, j] for j, n in enumerate(_VELOCITY_COLUMNS)}, **{n: tau[:, j] for j, n in enumerate(_FORCE_COLUMNS)}}
    else:
        names = {"t": t, **{f"velocity[:, {j}] ({n})": xi[:, j] for j, n in enumerate(_VELOCITY_COLUMNS)},
                 **{f"tau[:, {j}] ({n})": tau[:, j] for j, n in enumerate(_FORCE_COLUMNS)}}  # fmt: skip
    label = "column " if csv else ""
    if csv:
        _check_columns(source, names, t)
    else:
        _check_fields(source, names, t)
    forces = set(list(names)[4:])  # after t, u, v, r
    for name, values in names.items():  # t itself may be large (a clock's time stamps); its steps are checked below
        if name != "t" and (bound_forces or name not in forces):
            _check_bound(f"{source}: column {name}" if csv else f"{source}.{name}", values, t, "row" if csv else "sample", 1 if csv else 0)
    if t.size >= 2:
        dt = np.diff(t)
        if np.any(dt <= 0):
            k = int(np.flatnonzero(dt <= 0)[0])
            raise ValueError(f"{source}: {label}t: expected increasing times, got t = {t[k]:.9g} then {t[k + 1]:.9g} s in rows {k + 1}, {k + 2}")
        step = float(np.median(dt))
        if np.max(np.abs(dt - step)) > _UNEVEN * step:
            raise ValueError(
                f"{source}: {label}t: the samples are not evenly spaced (steps from {dt.min():.6g} to {dt.max():.6g} s); "
                "the Savitzky-Golay filters need a uniform grid: resample the log"
            )
    return _Log(t=t, xi=xi, tau=tau, source=source, csv=csv)


def _check_fields(source, fields, t) -> None:
    for name, values in fields.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            raise ValueError(f"{source}.{name}: non-finite value {float(values[k])!r} at sample {k}, {bad.size} such in all")


# -- the result -----------------------------------------------------------------------------------------------


_UNITS = {"mass": "kg", "x_bc": "m", "y_bc": "m", "inertia": "kg m^2", "inertia_about_body": "kg m^2", "wheel_spin_inertia": "kg m^2",
          "wheel_radius": "m", "track": "m"}  # fmt: skip
_WORDS = {
    "mass": "m",
    "x_bc": "x_bc",
    "y_bc": "y_bc",
    "inertia": "I_cz (about C)",
    "inertia_about_body": "I_bz (about B)",
    "wheel_spin_inertia": "I_s (each wheel)",
    "wheel_radius": "R (effective, kinematics)",
    "track": "2 L (effective, kinematics)",
}


@dataclass(frozen=True, eq=False)
class Identification:
    """The parameters :func:`identify` estimated from a log, their uncertainty and the fit.

    Immutable: its arrays are read-only and its mappings read-only views.

    Attributes
    ----------
    body : RigidBody
        The estimated body: mass [kg], yaw inertia I_cz about its centroid C [kg m^2], centroid
        (x_bc, y_bc) [m] in B. For a wheeled robot, the composite body (chassis and wheels, as
        :attr:`WheeledRobot.body`).
    parameters : mapping of str to float
        The estimates by name: ``mass`` [kg], ``x_bc``, ``y_bc`` [m], ``inertia`` (I_cz, about C)
        and ``inertia_about_body`` (I_bz = I_B, about B) [kg m^2], and for a wheeled robot
        ``wheel_spin_inertia`` (I_s of each wheel about its axle) [kg m^2].
    stderr : mapping of str to float
        Their standard errors, same names and units (0 for a parameter given as known), from
        :attr:`covariance` by the delta method (x_bc = theta_1 / theta_0, I_cz = theta_3 -
        (theta_1^2 + theta_2^2) / theta_0).
    theta : ndarray, shape (p,)
        The linear parameters (m, m x_bc, m y_bc, I_B[, I_s]), named by :attr:`theta_names`.
    theta_names : tuple of str
        ``("m", "m_x_bc", "m_y_bc", "I_B")``, and ``"I_s"`` for a wheeled robot.
    covariance : ndarray, shape (p, p)
        Cov(theta), first order in the noise plus the leading second-order term (see the module
        docstring); rows and columns of known parameters are zero.
    condition_number : float
        Of the regressor with its columns scaled to unit length (so that units do not count): 1 for
        orthogonal columns; above :data:`POOR_EXCITATION` the input excites the robot poorly.
    noise : mapping of str to float
        The estimated white-noise standard deviations of the velocity channels ``u``, ``v`` [m/s],
        ``r`` [rad/s] and of the force rows (by :attr:`rows`).
    second_order : float
        The largest share, over the parameters, of the variance that the second-order term makes: near
        0 for a window long for the noise, up to about 0.75 for a short one (the variance of the
        derivative noise times itself then dominates).
    regressor_noise : float
        The share of the regressor that is noise in its worst direction: the largest eigenvalue of
        E[dY^T dY] against Y^T Y (scale-free). About 5e-4 for the docs' example; above 0.1
        :func:`identify` warns, since the correction is then large and the result rests on the
        noise model.
    misfit : float
        The residuals' mean square over the one the noise model predicts for them, in the worst row
        (:attr:`misfit_row`): about 1 when velocity and force noise explain the residuals; much more
        when the model or the filters miss something (an input with kinks or steps, friction, slip,
        a window too long for the signal, or a noise-free log), which the standard errors do not
        cover (a warning above 2).
    misfit_row : str
        The row of :attr:`misfit`.
    bias_correction : ndarray, shape (p,)
        What the errors-in-variables correction changed: theta minus the plain least-squares theta.
    window : float
        The Savitzky-Golay window [s] (``window_samples`` samples at the log's step).
    window_samples : int
        The window in samples (odd).
    polyorder : int
        The Savitzky-Golay polynomial order.
    known : mapping of str to float
        The parameters that were given rather than estimated (``mass``, ``wheel_spin_inertia``).
    rows : tuple of str
        The equations fitted, e.g. ``("F_x", "F_y", "M_z")`` (a differential drive: ``("F_x", "M_z")``).
    units : tuple of str
        Their units.
    t : ndarray, shape (K,)
        The times of the samples used [s] (the log without half a window at each end).
    xi : ndarray, shape (K, 3)
        The smoothed body velocity (u, v [m/s], r [rad/s]) in B.
    xi_dot : ndarray, shape (K, 3)
        Its Savitzky-Golay derivative (u_dot, v_dot [m/s^2], r_dot [rad/s^2]).
    tau : ndarray, shape (K, R)
        The logged generalized force, by :attr:`rows`.
    tau_fit : ndarray, shape (K, R)
        Y(xi, xi_dot) theta: the force the estimate predicts.
    source : str
        Where the log came from (its path, or ``"log"`` for a Trajectory).
    wheel_geometry : WheelGeometry or None
        For a :class:`~wmrdyn.Log` of a differential drive with wheel rates (or angles): the effective
        wheel radius and track from its kinematics (:func:`wheel_geometry`), also in :attr:`parameters`
        as ``wheel_radius`` and ``track`` [m].
    """

    body: RigidBody
    parameters: Mapping[str, float]
    stderr: Mapping[str, float]
    theta: np.ndarray
    theta_names: tuple[str, ...]
    covariance: np.ndarray
    condition_number: float
    noise: Mapping[str, float]
    second_order: float
    regressor_noise: float
    misfit: float
    misfit_row: str
    bias_correction: np.ndarray
    window: float
    window_samples: int
    polyorder: int
    known: Mapping[str, float]
    rows: tuple[str, ...]
    units: tuple[str, ...]
    t: np.ndarray
    xi: np.ndarray
    xi_dot: np.ndarray
    tau: np.ndarray
    tau_fit: np.ndarray
    source: str = "log"
    wheel_geometry: "WheelGeometry | None" = None

    @property
    def residuals(self) -> np.ndarray:
        """tau - tau_fit, shape (K, R), in the units of :attr:`units`."""
        return self.tau - self.tau_fit

    def interval(self, level: float = 0.95) -> dict[str, tuple[float, float]]:
        """Normal confidence intervals (estimate -+ z stderr) by parameter name.

        Parameters
        ----------
        level : float
            The coverage, in (0, 1) (default 0.95: z = 1.96).
        """
        level = float(check.finite("level", level))
        if not 0 < level < 1:
            raise ValueError(f"level: expected a coverage in (0, 1), got {level!r}")
        from scipy.stats import norm

        z = float(norm.ppf(0.5 + level / 2))
        return {k: (v - z * self.stderr[k], v + z * self.stderr[k]) for k, v in self.parameters.items()}

    def summary(self) -> str:
        """A few lines: each parameter as value +- stderr with its unit, the condition number, the noise."""
        width = max(len(_WORDS[k]) for k in self.parameters)
        lines = [f"identified from {self.source}: {self.t.size} samples over {self.t[-1] - self.t[0]:.6g} s "
                 f"(Savitzky-Golay window {self.window:.6g} s = {self.window_samples} samples, order {self.polyorder})"]  # fmt: skip
        for name in self.parameters:
            value, se = self.parameters[name], self.stderr[name]
            given = "  (given)" if name in self.known else ""
            lines.append(f"  {_WORDS[name]:<{width}}  = {value:.6g} +- {se:.2g} {_UNITS[name]}{given}")
        lines.append(f"  condition number of the regressor (columns scaled): {self.condition_number:.3g}"
                     + ("  (poor excitation)" if self.condition_number > POOR_EXCITATION else ""))  # fmt: skip
        vel = ", ".join(f"{k} {self.noise[k]:.2g}" for k in _VELOCITY_COLUMNS)
        force = ", ".join(f"{k} {self.noise[k]:.2g}" for k in self.rows)
        lines.append(f"  noise (std, estimated): velocity {vel} [m/s, m/s, rad/s]; force {force}")
        rms = np.sqrt(np.mean(self.residuals**2, axis=0))
        lines.append("  rms residual: " + ", ".join(f"{k} {v:.3g} {u}" for k, v, u in zip(self.rows, rms, self.units))
                     + f" ({math.sqrt(self.misfit):.3g} times what the noise explains, in {self.misfit_row})")  # fmt: skip
        return "\n".join(lines)

    def __repr__(self) -> str:
        parts = ", ".join(f"{k}={v:.6g}+-{self.stderr[k]:.2g}" for k, v in self.parameters.items())
        return f"Identification({parts}, condition_number={self.condition_number:.3g})"


# -- the estimate ---------------------------------------------------------------------------------------------


def _window_samples(window, polyorder: int, dt: float) -> int:
    if window is None:
        w = 2 * int(round((DEFAULT_WINDOW / dt - 1) / 2)) + 1
        return max(w, 2 * polyorder + 1)
    seconds = float(check.positive("window", window))
    w = 2 * int(round((seconds / dt - 1) / 2)) + 1 if seconds / dt < 1e9 else 10**9 + 1
    if w < polyorder + 2:
        raise ValueError(
            f"window: {seconds:.6g} s is {max(w, 1)} sample{'s' if w > 1 else ''} at the log's step of {dt:.6g} s, "
            f"fewer than polyorder + 2 = {polyorder + 2}; use a window of at least {(polyorder + 2) * dt:.6g} s"
        )
    return w


def _noise_variance(x: np.ndarray) -> np.ndarray:
    """sigma^2 of white noise on each column of ``x`` (T, n), from the fourth differences d (var 70 sigma^2):
    the mean of d^2 / 70 over the d within 5 robust standard deviations (1.4826 MAD) of zero, so that a
    few jumps (a step input) do not count; a smooth signal's fourth differences are O(dt^4)."""
    d4 = np.diff(x, 4, axis=0)
    robust = _MAD * np.median(np.abs(d4), axis=0)
    kept = np.abs(d4) <= 5.0 * robust
    n = np.maximum(np.sum(kept, axis=0), 1)
    return np.sum(np.where(kept, d4**2, 0.0), axis=0) / n / _Z4


def _known_values(mass, wheel_spin_inertia, eqs: _Equations) -> dict[int, float]:
    known = {}
    if mass is not None:
        known[0] = float(check.bounded_size("mass", mass, "kg"))
    if wheel_spin_inertia is not None:
        if eqs.spin is None:
            raise ValueError("wheel_spin_inertia: a rigid body has no wheels; give robot= for a wheeled robot's log")
        value = float(check.bounded("wheel_spin_inertia", wheel_spin_inertia, "kg m^2"))
        if value < 0:
            raise ValueError(f"wheel_spin_inertia: expected a value >= 0, got {value!r}")
        known[len(THETA)] = value
    return known


def identify(log, *, window=None, polyorder: int = DEFAULT_POLYORDER, robot=None, mass=None, wheel_spin_inertia=None) -> Identification:
    """Estimate m, the centroid (x_bc, y_bc) and the yaw inertia (and a wheel's spin inertia) from a log.

    Least squares on tau = Y(xi, xi_dot) theta (:func:`regressor`) over the log's samples, with the
    velocity smoothed and differentiated by Savitzky-Golay filters, the errors-in-variables bias of
    their noise removed, and a covariance that follows the noise through the filters (see the module
    docstring for the model, the estimator and what its standard errors leave out).

    Parameters
    ----------
    log : Log, Trajectory, str or Path
        The log: a :class:`~wmrdyn.Log` (its ``velocity`` and ``tau``, or with ``robot`` its
        ``wheel_torques``; a differential drive's log with wheel rates also gives the effective wheel
        radius and track, :func:`wheel_geometry`), a :class:`~wmrdyn.engine.trajectory.Trajectory` (e.g. ``Trajectory.from_csv(...)``)
        or the path of a CSV file with a header naming its columns: ``t`` [s], ``u``, ``v`` [m/s],
        ``r`` [rad/s] (xi in B) and ``Fx``, ``Fy`` [N], ``Mz`` [N m] (tau in B: for a wheeled robot
        B w + tau, as wmrdyn records it), in any order, other columns ignored. With ``robot``, the
        columns ``wheel_torques_0, ...`` [N m] may stand for the forces, and ``v`` may be left out
        (0). The samples must be evenly spaced in time, and the velocity noise white.
    window : float, optional
        The Savitzky-Golay window [s], rounded to an odd number of samples (>= polyorder + 2).
        Default :data:`DEFAULT_WINDOW` (0.25 s), and at least 2 polyorder + 1 samples. Shorter:
        less smoothing error on fast signals, more noise in the regressor (a larger
        :attr:`Identification.bias_correction`); longer: the reverse.
    polyorder : int
        The filters' polynomial order, 2 to 10 (default :data:`DEFAULT_POLYORDER`, 5).
    robot : WheeledRobot, optional
        For a wheeled robot's log: the robot (a preset such as ``DifferentialDrive``, or a
        ``WheeledRobot``) on ideal rolling with fixed or Swedish wheels, whose geometry (the wheel
        rows H, the admissible directions Sigma, the driven wheels) is used; its masses and inertias
        are not. The equations are Sigma^T (D_w xi_dot + n_w) = Sigma^T tau with D_w = D + I_s H^T H,
        linear in (theta, I_s) with one spin inertia I_s for every wheel.
    mass : float, optional
        The total mass [kg] where it is known (weighed): fixed rather than estimated. A
        differential drive needs it (or ``wheel_spin_inertia``): its log determines only
        m + 2 I_s / R^2 and I_B + 2 L^2 I_s / R^2, since it cannot move sideways.
    wheel_spin_inertia : float, optional
        I_s [kg m^2] of each wheel about its axle, where known (with ``robot``).

    Returns
    -------
    Identification
        ``.body``, ``.parameters``, ``.stderr``, ``.theta``, ``.covariance``, ``.condition_number``,
        the smoothed signals and the fit.

    Raises
    ------
    ValueError
        Naming the field: a log too short for the window, a missing column or one named twice, a
        header over 64 KiB or 1024 columns, a file with no rows, a non-finite value or one over 1e12,
        uneven times, a known mass outside 1e-12 to 1e12 kg, a wheeled robot's log that breaks its
        no-slip constraints by more than its noise allows, forces that are zero throughout, an input
        that does not excite the robot (the regressor's rank falls short: the message says which
        parameters are not determined; or a parameter's column carries no more than its noise: the
        message names it and the motion that would excite it), or an estimate that is not a physical
        body (m <= 0 or I_cz <= 0, or I_s < 0).

    Warns
    -----
    IdentificationWarning
        When the residuals exceed what the noise explains (:attr:`Identification.misfit` > 2:
        something the standard errors do not cover, e.g. on a noise-free log the filters' own
        error); when the condition number exceeds :data:`POOR_EXCITATION`; when more than 10 % of the
        regressor is noise (:attr:`Identification.regressor_noise`: the window is short for the
        noise, or a parameter hardly excited, and the result rests on the noise model); when the
        standard error of m, I_cz, I_B or I_s exceeds 30 % of its value.
    """
    if isinstance(polyorder, (bool, np.bool_)) or not isinstance(polyorder, (int, np.integer)) or not 2 <= polyorder <= 10:
        raise ValueError(f"polyorder: expected an integer from 2 to 10, got {check._show(polyorder)}")
    polyorder = int(polyorder)
    eqs = _RIGID if robot is None else _wheeled_equations(robot)
    data = _read_log(log, robot)
    known = _known_values(mass, wheel_spin_inertia, eqs)
    T = data.t.size
    if T < 2:
        raise ValueError(f"{data.source}: t: the log has {T} sample{'s' if T != 1 else ''}; it needs a few windows of them")
    dt = float(np.median(np.diff(data.t)))
    w = _window_samples(window, polyorder, dt)
    if T < 2 * w:
        raise ValueError(
            f"{data.source}: t: the log has {T} samples ({data.t[-1] - data.t[0]:.6g} s), fewer than twice the "
            f"Savitzky-Golay window of {w} samples ({w * dt:.6g} s, window = {window if window is not None else DEFAULT_WINDOW!r}); "
            "give a longer log or a shorter window"
        )
    if robot is not None:
        _check_rolling(data, robot)
    _check_excitation(data, eqs)
    result = _estimate(data, eqs, w, polyorder, dt, known)
    if robot is not None and _is_log(log) and (log.wheel_rates is not None or log.wheel_angles is not None) and _coaxial(robot):
        result = _with_geometry(result, wheel_geometry(log, robot))
    return result


def _check_excitation(data: _Log, eqs: _Equations) -> None:
    """A log whose velocity never changes, or that no force moves, determines no inertia: say so in the log's words."""
    xi = data.xi @ eqs.project  # the admissible velocity components
    if np.all(np.ptp(xi, axis=0) == 0):
        what = "constant" if np.all(np.ptp(data.tau, axis=0) == 0) else "varying"
        raise ValueError(
            f"{data.source}: velocity: constant throughout (the input tau is {what}): nothing accelerates, so the log "
            "determines no inertia; log a motion under a varying input (e.g. a sum of sinusoids on each of F_x, F_y, M_z)"
        )
    if not np.any(data.tau @ eqs.project):
        along = "" if eqs.spin is None or np.any(data.tau) else " along the directions the robot can move (the rest the wheels hold)"
        raise ValueError(
            f"{data.source}: {data.forces}: zero throughout{along}, while the velocity changes: no force excites the robot, so "
            "the log determines no inertia (zero parameters fit it exactly); log the forces that moved it (F_x, F_y, M_z "
            "in B, or the wheel torques)"
        )


def _check_rolling(data: _Log, robot) -> None:
    """A wheeled robot's log must roll without slipping, A xi = 0 (as :func:`~wmrdyn.engine.simulate.simulate`
    refuses an initial velocity that breaks it), to within the log's noise: else its velocities are not the
    robot's (a rigid body's log, one of the wrong robot, or wheels that slide), and the projected equations
    would fit them all the same."""
    if not data.has_v or not robot.n_constraints:  # v not logged (0): what A xi would say is not in the log
        return
    A = np.asarray(robot.constraint_matrix(), dtype=float)  # (n_c, 3): the no-slip rows of the fixed wheels
    with np.errstate(all="ignore"):
        residual = data.xi @ A.T  # (T, n_c): each constrained wheel's sideways speed [m/s]
        noise = np.sqrt(_noise_variance(data.xi) @ (A**2).T)  # (n_c,): the rows' noise, from the channels'
        scale = np.maximum(1.0, np.max(np.abs(data.xi), axis=-1))
        tol = _SLIP_SIGMAS * noise[None, :] + _SLIP_SHARE * scale[:, None]
        excess = np.abs(residual) / tol
    broken = np.any(excess > 1, axis=-1)
    if not np.any(broken):
        return
    k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
    rows = np.flatnonzero(excess[k] > 1)
    wheels = ", ".join(robot._wheel_label(robot.constrained_wheels[i]) for i in rows[:4]) + (f" and {rows.size - 4} more" if rows.size > 4 else "")
    plural = "s" if rows.size > 1 else ""
    slips = ", ".join(f"{residual[k, i]:.3g}" for i in rows[:4])
    field, where = ("columns u, v, r", f"row {k + 1}") if data.csv else (f"{data.source}.velocity", f"sample {k}")
    S = np.asarray(robot.mobility_matrix(), dtype=float)
    nearest = [round(float(v), 6) + 0.0 for v in S @ (S.T @ data.xi[k])]
    source = f"{data.source}: " if data.csv else ""
    raise ValueError(
        f"{source}{field}: the velocity ({', '.join(f'{v:.6g}' for v in data.xi[k])}) in {where} (t = {data.t[k]:.6g} s) breaks "
        f"the no-slip constraint{plural} of {wheels}: n . v_p = {slips} m/s, more than the log's noise allows ({tol[k, j]:.2g} "
        f"m/s: {_SLIP_SIGMAS:g} sigma + {_SLIP_SHARE:g} |xi|), the largest violation among the {int(np.sum(broken))} of "
        f"{data.t.size} samples that break it (the wheel{plural} would slide sideways; the nearest admissible velocity is "
        f"{nearest}): not a log of this robot rolling without slipping (a rigid body's log is identified without robot=)"
    )


def _estimate(data: _Log, eqs: _Equations, w: int, p: int, dt: float, known: dict[int, float]) -> Identification:
    from scipy.signal import savgol_coeffs, savgol_filter

    h = w // 2
    used = slice(h, data.t.size - h)  # every sample used sees the same (central) filters
    xs = savgol_filter(data.xi, w, p, axis=0)[used]
    xd = savgol_filter(data.xi, w, p, deriv=1, delta=dt, axis=0)[used]
    c0 = savgol_coeffs(w, p, use="dot")  # xs_k = sum_j c0_j xi_{k-h+j}
    c1 = savgol_coeffs(w, p, deriv=1, delta=dt, use="dot")
    s00, s11 = float(c0 @ c0), float(c1 @ c1)
    tau = data.tau[used] @ eqs.project
    S = _noise_variance(data.xi)  # (3,) velocity noise variances
    S_tau = _noise_variance(data.tau @ eqs.project)
    Y = eqs.regressor(xs, xd)  # (K, R, P)
    Jx, Jd, Cq = eqs.jacobians(xs), eqs.rate_jacobians(), eqs.curvatures()
    K, R, P = Y.shape
    names = eqs.names

    # the errors-in-variables terms: E[dY^T dY] and E[dY] (the curvature of -r^2 under noise)
    EdY = 0.5 * np.einsum("c,crp->rp", S * s00, Cq)
    C2 = np.einsum("c,cra,crb->ab", S * s11 * K, Jd, Jd) + np.einsum("c,kcra,kcrb->ab", S * s00, Jx, Jx)
    Ysum = Y.sum(axis=0)
    C2 += Ysum.T @ EdY + EdY.T @ Ysum
    C1 = EdY.T @ tau.sum(axis=0)
    A = Y.reshape(-1, P)
    H0, g0 = A.T @ A, A.T @ tau.reshape(-1)
    Hc, gc = H0 - C2, g0 - C1

    free = np.array([i for i in range(P) if i not in known], dtype=int)
    fixed = np.array(sorted(known), dtype=int)
    theta_known = np.array([known[i] for i in fixed])
    cond, null = _conditioning(A[:, free])
    if cond > _RANK_DEFICIENT:
        _refuse_rank(data, eqs, cond, [names[i] for i in free], null)
    _check_identifiable(data, names, free, Y, Jx, Jd, S, c0, c1)

    def solve(Hm, gv):
        th = np.zeros(P)
        th[fixed] = theta_known
        th[free] = np.linalg.solve(Hm[np.ix_(free, free)], gv[free] - Hm[np.ix_(free, fixed)] @ theta_known)
        return th

    theta = solve(Hc, gc)
    theta_ols = solve(H0, g0)
    # the share of the regressor that is noise, in its worst direction: lambda_max(H0^-1/2 C2 H0^-1/2)
    Lc = np.linalg.cholesky(H0[np.ix_(free, free)])
    Li = np.linalg.inv(Lc)
    regressor_noise = float(np.max(np.linalg.eigvalsh(Li @ C2[np.ix_(free, free)] @ Li.T)))

    # -- the covariance: the noise followed through the filters and the regressor ------------------
    Yf = Y[:, :, free]
    N = np.einsum("kcrp,p->krc", Jx, theta)  # d(Y theta)/d xi_c: dn/dxi (and the rest of Y's xi terms)
    Dm = np.einsum("crp,p->rc", Jd, theta)  # d(Y theta)/d xi_dot = D (D_w projected)
    A0 = np.einsum("kra,krc->kac", Yf, N)
    A1 = np.einsum("kra,rc->kac", Yf, Dm)
    G = np.zeros((data.t.size, free.size, 3))  # the weight of the raw noise e_m in -H theta_hat
    for j in range(w):
        G[j : j + K] += c0[j] * A0 + c1[j] * A1
    M1 = np.einsum("mac,c,mbc->ab", G, S, G) + np.einsum("kra,r,krb->ab", Yf, S_tau, Yf)
    # the leading second-order term: q_a = sum_k delta1_k^T P_a delta1_k, delta1 the derivative noise
    Pq = np.einsum("cra,rd->acd", Jd[:, :, free], Dm)
    Pq = 0.5 * (Pq + np.swapaxes(Pq, 1, 2))
    L = _lag_sum(c1, K)
    M2 = 2.0 * L * np.einsum("acd,d,bde,e->ab", Pq, S, Pq, S)
    Hi = np.linalg.inv(Hc[np.ix_(free, free)])
    cov1, cov2 = Hi @ M1 @ Hi, Hi @ M2 @ Hi
    cov_f = 0.5 * ((cov1 + cov2) + (cov1 + cov2).T)
    covariance = np.zeros((P, P))
    covariance[np.ix_(free, free)] = cov_f
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(np.diag(cov_f) > 0, np.diag(cov2) / np.diag(cov_f), 0.0)
    second_order = float(np.max(share, initial=0.0))

    # the residuals the noise model predicts: Var(r_k) = sum_c S_c (N_kc^2 |c0|^2 + D_c^2 |c1|^2) + S_tau
    expected = np.mean(np.einsum("krc,c->kr", N**2, S * s00), axis=0) + (Dm**2) @ (S * s11) + S_tau
    observed = np.mean((tau - Y @ theta) ** 2, axis=0)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(observed > 0, observed / expected, 1.0)
    worst = int(np.argmax(ratio))
    misfit = (float(ratio[worst]), eqs.rows[worst])

    with np.errstate(all="ignore"):  # m = 0 gives NaN here: refused just below, with the estimate
        values, grad = _derived(theta, eqs)
    params = {name: float(v) for name, v in values.items()}
    _check_physical(data, eqs, params, theta, names, known)
    var = np.einsum("ia,ab,ib->i", grad, covariance, grad)
    stderr = np.sqrt(np.maximum(var, 0.0))
    order = tuple(values)
    errs = dict(zip(order, (float(s) for s in stderr)))

    body = RigidBody(params["mass"], params["inertia"], (params["x_bc"], params["y_bc"]))
    known_named = {("mass" if i == 0 else "wheel_spin_inertia"): v for i, v in known.items()}
    noise = {n: float(np.sqrt(s)) for n, s in zip(_VELOCITY_COLUMNS, S)}
    noise.update({n: float(np.sqrt(s)) for n, s in zip(eqs.rows, S_tau)})
    result = Identification(
        body=body,
        parameters=MappingProxyType(params),
        stderr=MappingProxyType(errs),
        theta=check.frozen(theta),
        theta_names=names,
        covariance=check.frozen(covariance),
        condition_number=float(cond),
        noise=MappingProxyType(noise),
        second_order=second_order,
        regressor_noise=regressor_noise,
        misfit=misfit[0],
        misfit_row=misfit[1],
        bias_correction=check.frozen(theta - theta_ols),
        window=w * dt,
        window_samples=w,
        polyorder=p,
        known=MappingProxyType(known_named),
        rows=eqs.rows,
        units=eqs.units,
        t=check.frozen(data.t[used]),
        xi=check.frozen(xs),
        xi_dot=check.frozen(xd),
        tau=check.frozen(tau),
        tau_fit=check.frozen(Y @ theta),
        source=data.source,
    )
    _warn(result)
    return result


def _conditioning(A: np.ndarray) -> tuple[float, np.ndarray]:
    """The condition number of A with unit-length columns, and its least-determined direction."""
    norms = np.linalg.norm(A, axis=0)
    if np.any(norms == 0):
        null = (norms == 0).astype(float)
        return math.inf, null / np.linalg.norm(null)
    _, s, Vt = np.linalg.svd(A / norms, full_matrices=False)
    return (float(s[0] / s[-1]) if s[-1] > 0 else math.inf), Vt[-1]


def _lag_sum(c1: np.ndarray, K: int) -> float:
    """L = sum over lags j of (K - |j|) (c1 * c1)_j^2: Var(sum_k delta_k^2) = 2 L sigma^4 for the derivative noise delta."""
    lags = np.arange(-(c1.size - 1), c1.size)
    return float(np.sum((K - np.abs(lags)) * np.correlate(c1, c1, "full") ** 2))


# what each parameter's column of the regressor is made of, and the motion that excites it
_COLUMNS = {
    "m": ("the mass m", "u_dot - r v, v_dot + r u", "the log has no linear acceleration: speed the robot up and slow it down "
          "(a varying F_x or F_y), or give mass= (weighed)"),
    "m_x_bc": ("m x_bc (the centroid's x)", "-r^2, r_dot, v_dot + r u", "the log has no yaw motion to show the centroid: turn the "
               "robot at a varying rate (a varying M_z) while it accelerates"),
    "m_y_bc": ("m y_bc (the centroid's y)", "-r_dot, -r^2, -(u_dot - r v)", "the log has no yaw motion to show the centroid: turn "
               "the robot at a varying rate (a varying M_z) while it accelerates"),
    "I_B": ("I_B (the yaw inertia about B)", "r_dot", "the log has no yaw acceleration: turn the robot, at a varying rate "
            "(a varying M_z, or the wheels driven apart)"),
    "I_s": ("I_s (the wheels' spin inertia)", "H^T H xi_dot", "the wheels' spin never accelerates: speed the robot up and slow it "
            "down, or give wheel_spin_inertia="),
}  # fmt: skip


def _column_evidence(Y, Jx, Jd, S, c0, c1, a: int, T: int, smooth: bool = True) -> tuple[float, float, float]:
    """What column a of the regressor carries against its noise: (its energy, the energy the velocity noise
    alone would put there, the standard deviation of the latter).

    The column, averaged over one window (``smooth``: the signal the filters follow is slow against the
    window, while most of the derivative noise is fast), has the energy sum_k sum_r col_kr^2. Noise alone
    (a column that carries no signal) gives it the mean K' |g1|^2 tr(M_a S) + |g0|^2 sum_k,c S_c |Jx_kca|^2
    (g1, g0 the derivative and value filters followed by the average, M_a = sum_r Jd_ra Jd_ra^T) and the
    variance of a sum of squares of filtered Gaussian noise, 2 L tr((M_a S)^2) (L from g1's
    autocorrelation), plus the error of the noise estimate itself (fourth differences: 2 x 2.63 / T in
    relative variance).
    """
    K = Y.shape[0]
    w = c1.size
    box = np.full(w if smooth else 1, 1.0 / (w if smooth else 1))
    g1, g0 = np.convolve(box, c1), np.convolve(box, c0)
    col = Y[:, :, a]
    if smooth:
        csum = np.cumsum(np.vstack([np.zeros((1, col.shape[1])), col]), axis=0)
        col = (csum[w:] - csum[:-w]) / w
    n = col.shape[0]
    M = np.einsum("cr,dr->cd", Jd[:, :, a], Jd[:, :, a])
    MS = M * S[None, :]
    mean = n * float(g1 @ g1) * float(np.trace(MS)) + float(g0 @ g0) * float(np.einsum("c,kcr->", S, Jx[:, :, :, a] ** 2)) * n / K
    lags = np.arange(-(g1.size - 1), g1.size)
    L = float(np.sum(np.maximum(n - np.abs(lags), 0) * np.correlate(g1, g1, "full") ** 2))
    spread = math.sqrt(2.0 * L * float(np.trace(MS @ MS)) + mean * mean * 2 * 2.63 / max(T - 4, 1))
    return float(np.sum(col**2)), mean, spread


def _check_identifiable(data: _Log, names, free, Y, Jx, Jd, S, c0, c1) -> None:
    """Refuse a parameter whose column of the regressor carries no more than its noise (see
    :func:`_column_evidence`): the condition number misses it, since a column of noise is nearly
    orthogonal to the others. A column whose energy is within :data:`_UNIDENTIFIED` standard
    deviations of what the noise alone gives is not identified by the log: named, with the motion that
    would excite it. (A column of zeros is the rank check's; a noise-free log's columns are all signal.)
    """
    for a in free:
        energy, noise, spread = _column_evidence(Y, Jx, Jd, S, c0, c1, a, data.t.size)
        if not energy > 0 or spread == 0 or energy - noise > _UNIDENTIFIED * spread:
            continue
        word, column, motion = _COLUMNS[names[a]]
        raise ValueError(
            f"{data.source}: {names[a]}: the log cannot identify {word}: its column of the regressor ({column}) carries no more "
            f"than the velocity noise puts there (energy {energy / noise:.3g} times the noise's, within {_UNIDENTIFIED:g} standard "
            f"deviations of it); {motion}"
        )


def _refuse_rank(data: _Log, eqs: _Equations, cond: float, names: list[str], null: np.ndarray) -> None:
    involved = [n for n, v in zip(names, null) if abs(v) > 0.1]
    hint = ""
    if "I_s" in involved and "m" in involved:
        HH = eqs.spin
        hint = (f"; a robot that cannot move sideways (a differential drive) determines only m + {HH[0, 0]:.6g} I_s and "
                f"I_B + {HH[2, 2]:.6g} I_s (H^T H = {np.round(HH, 6).tolist()} [1/m^2, 1/m, 1]): give mass= (weighed) "
                "or wheel_spin_inertia=")  # fmt: skip
    elif np.all(np.ptp(data.tau, axis=0) == 0):
        hint = "; the input tau is constant throughout: log a motion under a varying input"
    raise ValueError(
        f"{data.source}: tau: the log does not excite the robot enough to determine theta: the regressor's condition "
        f"number is {cond:.3g} (columns scaled; above {_RANK_DEFICIENT:g}), and {', '.join(involved)} enter only in a "
        f"combination the log cannot separate{hint}"
    )


def _derived(theta: np.ndarray, eqs: _Equations) -> tuple[dict[str, float], np.ndarray]:
    """The named parameters and their gradients with respect to theta (the delta method)."""
    m, mx, my, IB = theta[:4]
    P = theta.size
    x, y = mx / m, my / m
    Ic = IB - (mx**2 + my**2) / m
    values = {"mass": m, "x_bc": x, "y_bc": y, "inertia": Ic, "inertia_about_body": IB}
    rows = [
        [1.0, 0.0, 0.0, 0.0],
        [-mx / m**2, 1.0 / m, 0.0, 0.0],
        [-my / m**2, 0.0, 1.0 / m, 0.0],
        [(mx**2 + my**2) / m**2, -2 * mx / m, -2 * my / m, 1.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
    grad = np.zeros((len(rows) + (P > 4), P))
    grad[: len(rows), :4] = rows
    if P > 4:
        values["wheel_spin_inertia"] = theta[4]
        grad[-1, 4] = 1.0
    return values, grad


def _check_physical(data: _Log, eqs: _Equations, params, theta, names, known) -> None:
    shown = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, theta))
    bad = []
    if not params["mass"] > 0:
        bad.append(f"m = {params['mass']:.6g} kg")
    elif not params["inertia"] > 0:
        bad.append(f"I_cz = I_B - ((m x_bc)^2 + (m y_bc)^2) / m = {params['inertia']:.6g} kg m^2")
    if bad:
        raise ValueError(
            f"{data.source}: tau: the least-squares estimate is not a physical body ({'; '.join(bad)}, from theta: {shown}); "
            "the constrained optimum would lie where no body exists (m = 0 or I_cz = 0): the log does not determine the "
            "parameters (too little excitation, too much noise, or forces the model lacks)"
            + (f"; the mass is given (m = {params['mass']:.6g} kg): check mass=" if 0 in known else "")
        )
    if "wheel_spin_inertia" in params and params["wheel_spin_inertia"] < 0:
        I_s = params["wheel_spin_inertia"]
        given = " with the mass given" if 0 in known else ""
        raise ValueError(
            f"{data.source}: tau: the estimate has a negative wheel spin inertia I_s = {I_s:.6g} kg m^2{given} (theta: {shown}): "
            f"the log's inertia along u is m + {eqs.spin[0, 0]:.6g} I_s = {theta[0] + eqs.spin[0, 0] * I_s:.6g} kg, "
            "less than the mass" + (": check mass=" if 0 in known else "")
        )


def _warn(result: Identification) -> None:
    if result.condition_number > POOR_EXCITATION:
        warnings.warn(
            f"the regressor's condition number is {result.condition_number:.3g} (columns scaled; above "
            f"{POOR_EXCITATION:g}): the input excites the robot poorly, and the standard errors are large", IdentificationWarning, stacklevel=3)  # fmt: skip
    if result.misfit > _MISFIT:
        warnings.warn(
            f"the {result.misfit_row} residuals are {math.sqrt(result.misfit):.3g} times as large (rms) as the noise "
            "estimated in the log explains: the model or the filters miss something (an input with kinks or steps, "
            "friction, slip, a window too long for the signal), and the standard errors do not cover it",
            IdentificationWarning, stacklevel=3)  # fmt: skip
    if result.regressor_noise > _NOISY_REGRESSOR:
        warnings.warn(
            f"the noise in the regressor is large: {result.regressor_noise:.0%} of it in its worst direction (above "
            f"{_NOISY_REGRESSOR:.0%}), so its errors-in-variables correction is large and the estimate rests on the noise "
            "model (white velocity noise of the size estimated); a wider window, or more excitation, lowers it",
            IdentificationWarning, stacklevel=3)  # fmt: skip
    for name in ("mass", "inertia", "inertia_about_body", "wheel_spin_inertia"):
        if name in result.parameters and name not in result.known and result.stderr[name] > _LARGE_STDERR * abs(result.parameters[name]):
            warnings.warn(
                f"{_WORDS[name]} = {result.parameters[name]:.6g} +- {result.stderr[name]:.2g} {_UNITS[name]}: the log hardly "
                f"determines it (a standard error over {_LARGE_STDERR:.0%} of the value, where the normal intervals are no "
                "longer to be trusted)", IdentificationWarning, stacklevel=3)  # fmt: skip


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
# K sigma_s^2 / sum s^2: it is removed (corrected least squares, as above). The covariance of (a, b) is the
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
    return same and abs(x0) < 1e-12 and abs(x1) < 1e-12 and y0 > 0 and abs(y0 + y1) < 1e-12 and all(
        abs(math.sin(float(w.orientation))) < 1e-12 and math.cos(float(w.orientation)) > 0 for w in wheels)


def _lagged(x: np.ndarray, y: np.ndarray, ex: np.ndarray, ey: np.ndarray, lags: int) -> float:
    """sum_l sum_k x_k y_{k+l} gamma_{ex,ey}(l) for |l| <= lags: the covariance of sum x e_x and sum y e_y."""
    K = x.size
    total = 0.0
    for l in range(-lags, lags + 1):
        if l >= 0:
            g = float(ex[: K - l] @ ey[l:]) / K
            total += float(x[: K - l] @ y[l:]) * g
        else:
            g = float(ex[-l:] @ ey[: K + l]) / K
            total += float(x[-l:] @ y[: K + l]) * g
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


def _with_geometry(result: Identification, geo: WheelGeometry) -> Identification:
    params = {**result.parameters, "wheel_radius": geo.radius, "track": geo.track}
    errs = {**result.stderr, **geo.stderr}
    return dataclasses.replace(result, parameters=MappingProxyType(params), stderr=MappingProxyType(errs), wheel_geometry=geo)
