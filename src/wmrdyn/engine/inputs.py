"""Input signals for a simulation: constant, a table of times and values, or any callable.

Every input is called as ``signal(t, pose, velocity)`` and returns a vector of its size (3 for
tau = (F_x [N], F_y [N], M_z [N m]) in B axes).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import _validate as check

__all__ = ["Constant", "InputTable", "as_input"]


@dataclass(frozen=True, eq=False)
class Constant:
    """A constant input ``value``, shape ``(size,)``."""

    value: np.ndarray

    def __call__(self, t, pose=None, velocity=None) -> np.ndarray:
        return self.value


@dataclass(frozen=True, eq=False, init=False)
class InputTable:
    """A piecewise-linear input through ``(times[k], values[k])``, held constant outside the table.

    Parameters
    ----------
    times : array_like, shape (K,)
        Strictly increasing sample times [s].
    values : array_like, shape (K, size)
        The input at those times (for tau: F_x [N], F_y [N] in B axes, M_z [N m]).
    name : str
        What the input is called in error messages.
    """

    times: np.ndarray
    values: np.ndarray

    def __init__(self, times, values, *, name: str = "tau"):
        times = check.finite(f"{name} times", times)
        values = check.finite(f"{name} values", values)
        if times.ndim != 1 or times.size < 1:
            raise ValueError(f"{name} times: expected a 1-D array of at least one time, got shape {times.shape}")
        if np.any(np.diff(times) <= 0):
            raise ValueError(f"{name} times: expected strictly increasing times, got {times.tolist()}")
        if values.ndim != 2 or values.shape[0] != times.size:
            raise ValueError(
                f"{name} values: expected shape ({times.size}, n) to match {times.size} times, got {values.shape}"
            )
        object.__setattr__(self, "times", check.frozen(times))
        object.__setattr__(self, "values", check.frozen(values))

    def __call__(self, t, pose=None, velocity=None) -> np.ndarray:
        if self.times.size == 1:
            return self.values[0]
        k = int(np.clip(np.searchsorted(self.times, t, side="right") - 1, 0, self.times.size - 2))
        t0, t1 = self.times[k], self.times[k + 1]
        w = min(max((t - t0) / (t1 - t0), 0.0), 1.0)
        return (1.0 - w) * self.values[k] + w * self.values[k + 1]

    def sample(self, t) -> np.ndarray:
        """The input at each time of ``t`` (shape ``(T,)``), shape ``(T, size)``.

        Parameters
        ----------
        t : array_like, shape (T,)
            Times [s].
        """
        t = check.as_float_array("t", t)
        return np.stack([np.interp(t, self.times, col) for col in self.values.T], axis=-1)


class _Checked:
    """Wraps a user callable: hands it copies of the state and checks what it returns.

    The callable gets ``pose`` and ``velocity`` as arrays of its own, so that writing into them
    cannot change the simulation or its saved samples; it must return numbers (not strings, bools or
    complex values) of shape ``(size,)``, all finite.
    """

    def __init__(self, fn: Callable, name: str, size: int):
        self.fn, self.name, self.size = fn, name, size

    def __call__(self, t, pose=None, velocity=None) -> np.ndarray:
        pose = None if pose is None else np.array(pose, dtype=float)
        velocity = None if velocity is None else np.array(velocity, dtype=float)
        out = check.as_float_array(f"{self.name} (the value the callable returned at t={t})", self.fn(t, pose, velocity))
        if out.shape != (self.size,):
            raise ValueError(f"{self.name}: the callable returned shape {out.shape} at t={t}, expected ({self.size},)")
        if not np.all(np.isfinite(out)):
            raise ValueError(f"{self.name}: the callable returned non-finite values {out.tolist()} at t={t}")
        return out


def as_input(spec, *, name: str = "tau", size: int = 3):
    """Turn a user's input spec into a signal ``f(t, pose, velocity) -> (size,)``.

    Parameters
    ----------
    spec : array_like (size,), InputTable, (times, values) tuple, or callable
        A constant vector; a table (piecewise linear, held outside its range) given as an
        :class:`InputTable` or a pair ``(times (K,), values (K, size))``; or a callable
        ``spec(t [s], pose (3,), velocity (3,)) -> (size,)``.
    name : str
        The input's name in error messages.
    size : int
        The length of the input vector.
    """
    if isinstance(spec, _Checked):
        return spec
    if callable(spec) and not isinstance(spec, (Constant, InputTable)):
        return _Checked(spec, name, size)
    if isinstance(spec, tuple) and len(spec) == 2 and np.ndim(spec[0]) == 1 and np.ndim(spec[1]) == 2:
        spec = InputTable(spec[0], spec[1], name=name)
    if isinstance(spec, InputTable):
        if spec.values.shape[-1] != size:
            raise ValueError(f"{name} values: expected {size} values per sample, got {spec.values.shape[-1]}")
        return spec
    value = spec.value if isinstance(spec, Constant) else check.finite(name, spec)
    if value.shape != (size,):
        raise ValueError(f"{name}: expected a constant of shape ({size},), a table or a callable, got shape {value.shape}")
    return Constant(check.frozen(value))
