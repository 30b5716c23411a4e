"""A robot's DC motors from a log of their currents and voltages: the torque constant and the friction,
jointly with the inertial parameters, and the resistance and the back-EMF constant in a second step.

The motor is that of :mod:`wmrdyn.wheeled.motors` without inductance (L = 0). Driven wheel j turns at
omega_j = (B^T xi)_j on ideal rolling (B the input matrix), its motor at omega_m = N_j omega_j, and

    V_j = R i_j + k_e omega_m                                                        (electrical)
    w_j = eta_j N_j (k_t i_j - b omega_m - tau_c s(omega_m)),  s(x) = x / sqrt(x^2 + omega_eps^2)   (mechanical)

with one motor type on every driven wheel (one k_t, b, tau_c, R, k_e, as identification takes one spin
inertia for every wheel) and the gear ratios N_j, the efficiencies eta_j and the friction speeds
omega_eps of the robot's motors known (only eta k_t enters the rows: the gear's efficiency is not
separable from the torque constant, and is taken as the robot's).

**Mechanical: jointly with the inertial parameters.** The rows Sigma^T (D_w xi_dot + n_w) = Sigma^T B w
of :mod:`wmrdyn.identification` are linear in theta and, given the currents, in (k_t, b, tau_c):

    Sigma^T Y(xi, xi_dot) theta - A (eta N i) k_t + A (eta N^2 omega) b + A (eta N s(N omega)) tau_c = 0,   A = Sigma^T B

three more columns of the regressor, with the wheels' rates from the smoothed velocity (B^T xi_s: their
noise goes through the filters like the rest of the regressor's), the currents as logged. The system is
homogeneous: scaling k_t and every inertia together leaves it unchanged, so one of them must be given
(``mass=``, weighed, or ``wheel_spin_inertia=``). The currents' white noise (variance from their fourth
differences) enters the k_t column: its errors-in-variables bias K sum_j |a_j|^2 (eta_j N_j)^2 sigma_ij^2
is removed with the rest, and its share of the residuals, sum_j a_j a_j^T (eta_j N_j k_t)^2 sigma_ij^2 per
sample, enters the covariance. (The inertial and friction parameters estimated together, linearly, from
the motors' currents through their torque constants, is how manipulators are identified: Swevers,
Verdonck and De Schutter 2007, "Dynamic model identification for industrial robots", IEEE Control
Systems Magazine 27(5); the inertial part after Atkeson, An and Hollerbach 1986.)

**Electrical: a second least-squares step.** V_j = R i_j + k_e N_j omega_j over the samples and motors,
linear in (R, k_e): the bias of the currents' and the smoothed rates' noise removed (corrected least
squares), the covariance H^-1 (sum_m G_m S G_m^T + sum_k x_k x_k^T (sigma_V^2 + R^2 sigma_i^2)) H^-1 with
G_m the weight of the raw velocity noise e_m through the value filter, as for the dynamics.

Neither stage models a current limit that binds, a supply that clips (log the applied voltage), an
inductance, or wheels that slip.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import MappingProxyType
from typing import Mapping

import numpy as np

from .. import _validate as check
from .filters import _noise_variance
from .result import _RESOLUTION

_RANK_DEFICIENT = 1e8  # as checks._RANK_DEFICIENT (not imported: checks imports this module through regressor)

__all__ = ["MotorEstimate", "MOTOR_THETA"]

MOTOR_THETA = ("k_t", "b", "tau_c")
"""The motors' linear parameters in the regressor's theta: k_t [N m/A], b [N m s/rad], tau_c [N m] (at the shaft)."""

NAMES = {"k_t": "torque_constant", "b": "viscous_friction", "tau_c": "coulomb_friction"}
"""The motors' parameters of theta by their names in :attr:`Identification.parameters` (those of :class:`DCMotor`)."""


@dataclass(frozen=True)
class _Motors:
    """The driven wheels' motors for the rows: A = Sigma^T B (R, n), B^T (n, 3), eta N (n,), N (n,), omega_eps (n,)."""

    A: np.ndarray
    Bt: np.ndarray
    gain: np.ndarray
    ratio: np.ndarray
    eps: np.ndarray
    nominal: Mapping[str, float]
    inductance: float = 0.0  # the largest of the robot's motors' L [H] (the electrical step takes L = 0)

    def speeds(self, xi: np.ndarray) -> np.ndarray:
        """omega_m = N (B^T xi), (K, n) [rad/s at the shaft]."""
        return (xi @ self.Bt.T) * self.ratio

    def columns(self, xi: np.ndarray, currents: np.ndarray) -> np.ndarray:
        """The columns of (k_t, b, tau_c), (K, R, 3): -A (eta N i), A (eta N omega_m), A (eta N s(omega_m))."""
        wm = self.speeds(xi)
        s = wm / np.sqrt(wm**2 + self.eps**2)
        return np.stack([-(currents * self.gain) @ self.A.T, (wm * self.gain) @ self.A.T, (s * self.gain) @ self.A.T], axis=-1)

    def jacobians(self, xi: np.ndarray) -> np.ndarray:
        """Their derivatives along the velocity channels, (K, 3, R, 3): omega_m is linear in xi, s' = eps^2 / (x^2 + eps^2)^1.5."""
        wm = self.speeds(xi)
        ds = self.eps**2 / (wm**2 + self.eps**2) ** 1.5  # (K, n)
        dw = self.ratio[:, None] * self.Bt  # (n, 3): d omega_m / d xi_c
        J = np.zeros((xi.shape[0], 3, self.A.shape[0], 3))
        J[:, :, :, 1] = np.einsum("rj,j,jc->cr", self.A, self.gain, dw)[None]
        J[:, :, :, 2] = np.einsum("rj,j,kj,jc->kcr", self.A, self.gain, ds, dw)
        return J

    def curvatures(self, xi: np.ndarray) -> np.ndarray:
        """Their second derivatives along each channel, (K, 3, R, 3): only s's, s'' = -3 x eps^2 / (x^2 + eps^2)^2.5."""
        wm = self.speeds(xi)
        dds = -3.0 * wm * self.eps**2 / (wm**2 + self.eps**2) ** 2.5
        dw = self.ratio[:, None] * self.Bt
        C = np.zeros((xi.shape[0], 3, self.A.shape[0], 3))
        C[:, :, :, 2] = np.einsum("rj,j,kj,jc->kcr", self.A, self.gain, dds, dw**2)
        return C

    def current_terms(self, variance: np.ndarray, k_t: float) -> tuple[float, np.ndarray]:
        """The currents' noise (variance (n,) [A^2]) in the rows: E[d col_kt . d col_kt] per sample, and the rows'
        covariance (R, R) it makes at the torque constant k_t."""
        a = self.A * self.gain  # (R, n): column j is a_j eta_j N_j
        return float(np.sum(a**2 * variance)), (a * variance) @ a.T * k_t**2


def motor_terms(robot, project: np.ndarray):
    """The :class:`_Motors` of ``robot`` (one robot with DC motors, ``actuators=``) on the rows ``project``
    (3, R), or a ValueError naming ``robot``."""
    from ..wheeled.motors import MOTOR_PARAMETERS

    motors = getattr(robot, "actuators", None)
    if not motors:
        raise ValueError("robot: the log's currents are fitted to the robot's DC motors (actuators=), which it lacks: give it "
                         "DCMotor(...) with the gear ratio, efficiency and friction speed (its constants are estimated)")  # fmt: skip
    matrix = getattr(robot, "input_matrix", None)
    if not callable(matrix):
        raise ValueError(f"robot: {type(robot).__name__} states no input matrix B (input_matrix()) to put the motors' torques through")
    rows = []
    for j, m in enumerate(motors):
        p = np.asarray(m.parameters(), dtype=float)
        if p.size != MOTOR_PARAMETERS:
            raise ValueError(f"robot: actuators[{j}] is a batch of motors; identification takes the motors of one robot")
        rows.append(p.reshape(MOTOR_PARAMETERS))
    P = np.array(rows)  # the input's gain, V_s, i_max, k_t, k_e, R, N, eta, b, tau_c, omega_eps
    B = np.asarray(matrix(), dtype=float)
    nominal = {}
    for name, col in (("torque_constant", 3), ("viscous_friction", 8), ("coulomb_friction", 9), ("resistance", 5),
                      ("back_emf_constant", 4)):  # fmt: skip
        if np.all(P[:, col] == P[0, col]):  # one motor type: its nominal values
            nominal[name] = float(P[0, col])
    inductance = max(float(np.max(np.asarray(getattr(m, "inductance", 0.0), dtype=float))) for m in motors)
    return _Motors(A=project.T @ B, Bt=B.T, gain=P[:, 7] * P[:, 6], ratio=P[:, 6], eps=P[:, 10], nominal=MappingProxyType(nominal),
                   inductance=inductance)  # fmt: skip


# -- the electrical step ----------------------------------------------------------------------------------


@dataclass(frozen=True)
class _Electrical:
    theta: np.ndarray  # (R, k_e)
    covariance: np.ndarray  # (2, 2)
    residual: np.ndarray  # (n,) rms [V] per motor
    misfit: float
    condition_number: float
    voltage_noise: np.ndarray  # (n,) [V]


def electrical(currents, voltages, wm, S, s00, c0, G_size, motors: _Motors, source: str) -> _Electrical:
    """R and k_e from V = R i + k_e omega_m on the used samples (currents, voltages, omega_m (K, n) from the
    smoothed velocity), the noise's bias removed; the covariance through the value filter c0 (see the module)."""
    K, n = currents.shape
    var_i = _noise_variance(currents)
    var_v = _noise_variance(voltages)
    dw = motors.ratio[:, None] * motors.Bt  # (n, 3)
    var_w = (dw**2) @ (S * s00)  # (n,): E[d omega_m^2] of the smoothed rates
    X = np.stack([currents, wm], axis=-1)  # (K, n, 2)
    H = np.einsum("kja,kjb->ab", X, X) - K * np.diag([var_i.sum(), var_w.sum()])
    g = np.einsum("kja,kj->a", X, voltages)
    Xs = X.reshape(-1, 2)
    norms = np.linalg.norm(Xs, axis=0)
    sv = np.linalg.svd(Xs / np.where(norms > 0, norms, 1.0), compute_uv=False) if np.all(norms > 0) else np.array([1.0, 0.0])
    cond = float(sv[0] / sv[-1]) if sv[-1] > 0 else math.inf
    if cond > _RANK_DEFICIENT or not np.all(np.linalg.eigvalsh(H) > 0):
        raise ValueError(f"{source}: currents, voltages: the log cannot separate the motors' resistance R and back-EMF constant "
                         f"k_e (the condition number of (i, N omega) is {cond:.3g}): the current and the motor's speed move "
                         "together; drive the wheels at varying speed and load (accelerate and brake)")  # fmt: skip
    theta = np.linalg.solve(H, g)
    R, ke = float(theta[0]), float(theta[1])
    if not (R > 0 and ke > 0):
        raise ValueError(f"{source}: currents, voltages: the least-squares estimate is not a motor (R = {R:.6g} ohm, k_e = {ke:.6g} "
                         "V s/rad; both must be > 0): check that the voltages are the applied ones, the currents the windings', "
                         "and that no current limit binds")  # fmt: skip
    # first order: theta_hat - theta = H^-1 sum x (dV - R di - k_e d omega_m), d omega_m = N B^T (c0 * e) of the raw noise e
    white = np.einsum("kja,kjb,j->ab", X, X, var_v + R**2 * var_i)
    Ae = -ke * np.einsum("kja,jc->kac", X, dw)  # (K, 2, 3): the weight of the smoothed velocity noise
    w = c0.size
    G = np.zeros((G_size, 2, 3))
    for j in range(w):
        G[j : j + K] += c0[j] * Ae
    M = np.einsum("mac,c,mbc->ab", G, S, G) + white
    Hi = np.linalg.inv(H)
    cov = Hi @ M @ Hi
    cov = 0.5 * (cov + cov.T)
    r = voltages - R * currents - ke * wm
    expected = var_v + R**2 * var_i + ke**2 * var_w
    observed = np.mean(r**2, axis=0)
    floor = _RESOLUTION**2 * np.mean(voltages**2, axis=0)  # a log without noise: held to 0.1 % of the voltages' rms
    misfit = float(np.max(observed / np.maximum(expected, floor)))
    return _Electrical(theta=check.frozen(theta), covariance=check.frozen(cov), residual=check.frozen(np.sqrt(observed)), misfit=misfit,
                       condition_number=cond, voltage_noise=check.frozen(np.sqrt(var_v)))  # fmt: skip


# -- the result -------------------------------------------------------------------------------------------

_MOTOR_WORDS = {
    "torque_constant": ("k_t (torque constant)", "N m/A"),
    "viscous_friction": ("b (viscous friction, at the shaft)", "N m s/rad"),
    "coulomb_friction": ("tau_c (Coulomb friction, at the shaft)", "N m"),
    "resistance": ("R (winding resistance)", "ohm"),
    "back_emf_constant": ("k_e (back-EMF constant)", "V s/rad"),
}


@dataclass(frozen=True, eq=False)
class MotorEstimate:
    """The DC motors' constants and friction that :func:`~wmrdyn.identification.identify` estimated from a
    log's currents (and voltages): one motor type on every driven wheel (see :mod:`wmrdyn.identification.motors`).

    Attributes
    ----------
    parameters : mapping of str to float
        ``torque_constant`` k_t [N m/A], ``viscous_friction`` b [N m s/rad] and ``coulomb_friction`` tau_c [N m]
        (at the motor's shaft; from the dynamics, jointly with the inertial parameters), and where the log has
        voltages ``resistance`` R [ohm] and ``back_emf_constant`` k_e [V s/rad] (from the electrical equation).
        Also in :attr:`Identification.parameters`.
    stderr : mapping of str to float
        Their standard errors, same names and units.
    nominal : mapping of str to float
        The robot's motors' values, where every driven wheel has the same.
    efficiency, gear_ratio : tuple of float
        The robot's eta and N per motor, taken as known (eta k_t is what the rows determine).
    electrical_covariance : ndarray, shape (2, 2) or None
        Cov(R, k_e) [ohm^2, ohm V s/rad; V^2 s^2/rad^2] (None without voltages).
    electrical_residual : ndarray, shape (n,) or None
        The rms of V - R i - k_e N omega per motor [V].
    electrical_misfit : float
        The electrical residuals' mean square over what the noise explains (about 1; above 2 a warning).
    electrical_condition_number : float
        Of the electrical regressor (i, N omega) with its columns scaled.
    current_noise, voltage_noise : ndarray, shape (n,)
        The white noise estimated on each motor's current [A] and voltage [V] (std).
    """

    parameters: Mapping[str, float]
    stderr: Mapping[str, float]
    nominal: Mapping[str, float]
    efficiency: tuple
    gear_ratio: tuple
    electrical_covariance: np.ndarray | None
    electrical_residual: np.ndarray | None
    electrical_misfit: float
    electrical_condition_number: float
    current_noise: np.ndarray
    voltage_noise: np.ndarray | None

    def summary(self) -> str:
        """One line per estimate, value +- standard error, against the nominal value."""
        width = max(len(_MOTOR_WORDS[k][0]) for k in self.parameters)
        out = []
        for name, value in self.parameters.items():
            word, unit = _MOTOR_WORDS[name]
            se = self.stderr[name]
            nominal = ""
            if name in self.nominal:
                nom = self.nominal[name]
                z = (value - nom) / se if se > 0 else math.inf
                nominal = f"  (nominal {nom:.6g}, {z:+.2g} sigma)"
            out.append(f"  {word:<{width}}  = {value:.6g} +- {se:.2g} {unit}{nominal}")
        return "\n".join(out)
