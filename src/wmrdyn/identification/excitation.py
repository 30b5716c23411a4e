"""An input that excites every inertial parameter: a multisine on each channel, as an input table."""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ..engine.inputs import InputTable

__all__ = ["multisine", "MULTISINE_FREQUENCIES"]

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
