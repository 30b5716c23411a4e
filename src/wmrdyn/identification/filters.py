"""The Savitzky-Golay filters (Savitzky and Golay 1964) that smooth and differentiate a log's velocity,
their window, and the white noise in a log estimated from fourth differences."""

from __future__ import annotations

import numpy as np

from .. import _validate as check

__all__ = ["DEFAULT_WINDOW", "DEFAULT_POLYORDER"]

DEFAULT_WINDOW = 0.25
"""The Savitzky-Golay window [s] when none is given (at least 2 polyorder + 1 samples)."""

DEFAULT_POLYORDER = 5
"""The Savitzky-Golay polynomial order when none is given."""

_Z4 = 70.0  # var of the fourth difference of white noise = 70 sigma^2 (binomial coefficients of order 8)
_MAD = 1.482602218505602  # sigma of a normal distribution = 1.4826 x its median absolute deviation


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


def _lag_sum(c1: np.ndarray, K: int) -> float:
    """L = sum over lags j of (K - |j|) (c1 * c1)_j^2: Var(sum_k delta_k^2) = 2 L sigma^4 for the derivative noise delta."""
    lags = np.arange(-(c1.size - 1), c1.size)
    return float(np.sum((K - np.abs(lags)) * np.correlate(c1, c1, "full") ** 2))
