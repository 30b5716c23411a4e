"""Input checks shared by every public function: one place that names the offending field."""

from __future__ import annotations

import numpy as np


def _show(value) -> str:
    arr = np.asarray(value)
    if arr.ndim == 0:
        return repr(arr.item())
    text = np.array2string(arr, threshold=8, edgeitems=2, separator=", ")
    return f"{text} (shape {arr.shape})"


def as_float_array(name: str, value) -> np.ndarray:
    """Convert ``value`` to a float64 array, or raise a ``ValueError`` naming ``name``."""
    try:
        arr = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError):
        raise ValueError(f"{name}: expected a number or an array of numbers, got {value!r}") from None
    return arr


def finite(name: str, value) -> np.ndarray:
    """``value`` as a float64 array whose entries are all finite."""
    arr = as_float_array(name, value)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values, got {_show(arr)}")
    return arr


def positive(name: str, value) -> np.ndarray:
    """``value`` as a finite float64 array whose entries are all > 0."""
    arr = finite(name, value)
    if not np.all(arr > 0):
        raise ValueError(f"{name}: expected a value > 0, got {_show(arr)}")
    return arr


def vector(name: str, value, size: int, *, check_finite: bool = True) -> np.ndarray:
    """``value`` as a float64 array of shape ``(..., size)``."""
    arr = finite(name, value) if check_finite else as_float_array(name, value)
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise ValueError(f"{name}: expected an array of shape (..., {size}), got shape {arr.shape}")
    return arr


def frozen(arr: np.ndarray) -> np.ndarray:
    """A read-only copy of ``arr``, so that parameter objects stay immutable."""
    out = np.array(arr, dtype=np.float64, copy=True)
    out.setflags(write=False)
    return out
