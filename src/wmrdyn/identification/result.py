"""What :func:`~wmrdyn.identification.identify` returns: the estimate, its uncertainty and the fit."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import numpy as np

from .. import _validate as check
from ..model.body import RigidBody
from .logs import _VELOCITY_COLUMNS

__all__ = ["Identification", "IdentificationWarning", "POOR_EXCITATION"]

POOR_EXCITATION = 1e3
"""The condition number of the column-scaled regressor above which :func:`identify` warns."""

_RESOLUTION = 1e-3  # share of a force's rms that its residuals may reach without noise to explain them (Identification.misfit)


class IdentificationWarning(UserWarning):
    """The log determines the parameters poorly (weak excitation, or a window too short for its noise)."""


_UNITS = {"mass": "kg", "x_bc": "m", "y_bc": "m", "inertia": "kg m^2", "inertia_about_body": "kg m^2", "wheel_spin_inertia": "kg m^2",
          "wheel_radius": "m", "track": "m", "torque_constant": "N m/A", "viscous_friction": "N m s/rad", "coulomb_friction": "N m",
          "resistance": "ohm", "back_emf_constant": "V s/rad"}  # fmt: skip
_WORDS = {
    "mass": "m",
    "x_bc": "x_bc",
    "y_bc": "y_bc",
    "inertia": "I_cz (about C)",
    "inertia_about_body": "I_bz (about B)",
    "wheel_spin_inertia": "I_s (each wheel)",
    "wheel_radius": "R (effective, kinematics)",
    "track": "2 L (effective, kinematics)",
    "torque_constant": "k_t (motors)",
    "viscous_friction": "b (motors, at the shaft)",
    "coulomb_friction": "tau_c (motors, at the shaft)",
    "resistance": "R (motors, electrical)",
    "back_emf_constant": "k_e (motors, electrical)",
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
        ``wheel_spin_inertia`` (I_s of each wheel about its axle, the rotors' N^2 J_r included) [kg m^2];
        with motors (:attr:`motors`) ``torque_constant`` [N m/A], ``viscous_friction`` [N m s/rad],
        ``coulomb_friction`` [N m] (at the shaft) and, where the log has voltages, ``resistance`` [ohm] and
        ``back_emf_constant`` [V s/rad].
    stderr : mapping of str to float
        Their standard errors, same names and units (0 for a parameter given as known), from
        :attr:`covariance` by the delta method (x_bc = theta_1 / theta_0, I_cz = theta_3 -
        (theta_1^2 + theta_2^2) / theta_0).
    theta : ndarray, shape (p,)
        The linear parameters (m, m x_bc, m y_bc, I_B[, I_s][, k_t, b, tau_c]), named by :attr:`theta_names`.
    theta_names : tuple of str
        ``("m", "m_x_bc", "m_y_bc", "I_B")``, and ``"I_s"`` for a wheeled robot, and ``"k_t", "b", "tau_c"``
        where the motors' currents drive the fit.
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
        a window too long for the signal), which the standard errors do not cover (a warning above
        2). Where the log has next to no noise (a simulated log), the prediction is below 0.1 % of the
        row's force rms (squared), and that is what the residuals are compared with instead
        (:attr:`misfit_basis`): the filters' own error there is small against the forces, and a ratio
        against rounding-level noise would be meaningless; a model error of more than 0.14 % of the
        force still shows.
    misfit_row : str
        The row of :attr:`misfit`.
    misfit_basis : str
        What :attr:`misfit` compares the residuals with: ``"noise"`` (the noise model's prediction) or
        ``"resolution"`` (0.1 % of the force's rms, for a log with less noise than that).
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
        The logged generalized force, by :attr:`rows` (with motors: the one their currents give at the
        estimated k_t, b, tau_c).
    tau_fit : ndarray, shape (K, R)
        Y(xi, xi_dot) theta: the force the estimate predicts (of the inertial parameters).
    source : str
        Where the log came from (its path, or ``"log"`` for a Trajectory).
    wheel_geometry : WheelGeometry or None
        For a :class:`~wmrdyn.Log` of a differential drive with wheel rates (or angles): the effective
        wheel radius and track from its kinematics (:func:`wheel_geometry`), also in :attr:`parameters`
        as ``wheel_radius`` and ``track`` [m].
    motors : MotorEstimate or None
        Where the log's currents drove the fit through the robot's DC motors: their constants and friction
        against the nominal values, the electrical step's covariance and residuals, the currents' noise
        (:class:`~wmrdyn.identification.motors.MotorEstimate`).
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
    wheel_geometry: object = None  # a WheelGeometry (its module imports this one)
    misfit_basis: str = "noise"
    motors: object = None  # a MotorEstimate (its module imports this one)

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
        if self.motors is not None:
            m = self.motors
            lines.append(f"  motors: eta = {', '.join(f'{e:.6g}' for e in m.efficiency)} and N = {', '.join(f'{n:.6g}' for n in m.gear_ratio)} "
                         "taken as the robot's; currents' noise (std, estimated) "
                         + ", ".join(f"{v:.2g}" for v in m.current_noise) + " A"
                         + ("" if m.electrical_residual is None else "; electrical rms residual "
                            + ", ".join(f"{v:.3g}" for v in m.electrical_residual) + " V"))  # fmt: skip
        rms = np.sqrt(np.mean(self.residuals**2, axis=0))
        lines.append("  rms residual: " + ", ".join(f"{k} {v:.3g} {u}" for k, v, u in zip(self.rows, rms, self.units))
                     + (f" ({math.sqrt(self.misfit):.3g} times what the noise explains, in {self.misfit_row})" if self.misfit_basis == "noise"
                        else f" ({math.sqrt(self.misfit):.3g} times {_RESOLUTION:.1%} of the force's rms, in {self.misfit_row}: a log with no noise to speak of)"))  # fmt: skip
        return "\n".join(lines)

    def __repr__(self) -> str:
        parts = ", ".join(f"{k}={v:.6g}+-{self.stderr[k]:.2g}" for k, v in self.parameters.items())
        return f"Identification({parts}, condition_number={self.condition_number:.3g})"
