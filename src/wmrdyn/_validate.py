"""Input checks shared by every public function: one place that names the offending field.

Three concerns, each in one function:

- what counts as a number (:func:`as_float_array`): integers and floats, never a bool, a string,
  a complex value, a date or a Python object;
- how big a run may be (:func:`check_run_size`, :func:`memory_limit`, :data:`MAX_STEPS`): refused
  before anything is allocated;
- that results are numbers (:func:`finite_result` for the dynamics' methods,
  :func:`check_saved` for a simulation's samples): a non-finite value becomes one clear
  ``FloatingPointError`` rather than a NaN passed on, or a NumPy ``RuntimeWarning`` on stderr.

Every message is one line that starts with the argument's name and shows values short
(:func:`_show`), so that a 5 MB array is never echoed whole.
"""

from __future__ import annotations

import functools
import inspect
import math
import os
import threading
from typing import Mapping

import numpy as np

__all__ = [
    "ArgumentTypeError",
    "MAX_STEPS",
    "as_float_array",
    "finite",
    "positive",
    "bounded",
    "bounded_size",
    "LARGEST",
    "SMALLEST",
    "vector",
    "frozen",
    "memory_limit",
    "check_run_size",
    "finite_result",
    "check_saved",
]

MAX_STEPS = 2**53
"""The most time steps of one run: beyond it k dt is no longer exact, and no run could finish."""

LARGEST = 1e12
"""No physical parameter is larger in magnitude (SI units): the robot's, its ground's, a scenario's."""
SMALLEST = 1e-12
"""The sizes that the model divides by, or scales a force with, are at least this (SI units)."""

_SHOW_CHARS = 100  # the longest value a message shows


class ArgumentTypeError(TypeError, ValueError):
    """An argument of the wrong kind (a string, a bool, a complex number, ...) where numbers go.

    A ``TypeError``, and also a ``ValueError``, so that callers who catch ``ValueError`` for bad
    input (as the scenario reader does) keep catching it.
    """


def _show(value) -> str:
    """``value`` in at most about :data:`_SHOW_CHARS` characters, on one line."""
    try:
        arr = np.asarray(value)
    except Exception:  # noqa: BLE001 - anything at all may be shown
        arr = None
    try:
        if arr is None or arr.dtype.kind in "OUSV":
            text = repr(value)
        elif arr.ndim == 0:
            text = repr(arr.item())
        else:
            text = np.array2string(
                arr, threshold=6, edgeitems=2, separator=", ", max_line_width=10**9, formatter={"float_kind": lambda x: f"{x:.6g}"}
            )
            if arr.ndim > 1 or arr.size > 6:
                text = f"{text} (shape {arr.shape})"
    except Exception:  # noqa: BLE001 - a repr that fails (an int of 5000 digits) still gives a message
        text = f"a {type(value).__name__}"
    return _clip(text)


def _clip(text: str) -> str:
    """``text`` on one line, cut to about :data:`_SHOW_CHARS` characters."""
    text = " ".join(text.split())
    return text if len(text) <= _SHOW_CHARS else text[: _SHOW_CHARS - 4] + " ..."


def _short_number(x: float) -> str:
    return f"{x:.6g}"


def _distinct_numbers(a: float, b: float) -> tuple[str, str]:
    """``a`` and ``b`` with the fewest significant digits (6 at least) that tell them apart."""
    for digits in range(6, 18):
        sa, sb = f"{a:.{digits}g}", f"{b:.{digits}g}"
        if sa != sb:
            break
    return sa, sb


# -- what counts as a number ------------------------------------------------------------------------

_KIND_NAMES = {
    "b": "a bool",
    "c": "a complex value",
    "U": "a string",
    "S": "a byte string",
    "M": "a date (datetime64)",
    "m": "a time span (timedelta64)",
    "V": "a structured value",
}


def _has_bool(value) -> bool:
    """Whether a list or tuple holds a Python or NumPy bool at any depth (NumPy would cast it to 0 or 1)."""
    stack = [value]
    while stack:
        item = stack.pop()
        if isinstance(item, (bool, np.bool_)):
            return True
        if isinstance(item, (list, tuple)):
            stack.extend(item)
        elif isinstance(item, np.ndarray) and item.dtype.kind == "b":
            return True
    return False


def _big_integers(arr: np.ndarray):
    """For an object array of Python ints only: the largest magnitude (beyond int64); else None."""
    flat = arr.ravel()
    if flat.size == 0 or not all(isinstance(x, int) and not isinstance(x, bool) for x in flat):
        return None
    return max((abs(x) for x in flat), default=0)


def as_float_array(name: str, value) -> np.ndarray:
    """``value`` as a float64 array: integers and floats only.

    Raises :class:`ArgumentTypeError` (a ``TypeError``) naming ``name`` for bools, strings and
    bytes, complex values (whose imaginary part would be dropped), dates and time spans, and object
    arrays (``None``, ``Decimal``, ``datetime``...); a ``ValueError`` for what is not an array at all
    (ragged lists) and for integers beyond the float64 range.

    Parameters
    ----------
    name : str
        The argument's name, which every message starts with.
    value : array_like
        The user's value.
    """
    if isinstance(value, (bool, np.bool_)):
        raise ArgumentTypeError(f"{name}: expected a number, got a bool ({value!r})")
    if isinstance(value, (str, bytes, bytearray, memoryview)):
        raise ArgumentTypeError(
            f"{name}: expected a number or an array of numbers, got {_KIND_NAMES['U' if isinstance(value, str) else 'S']} {_show(value)}"
        )
    try:
        arr = np.asarray(value)
    except (TypeError, ValueError, OverflowError):
        raise ValueError(f"{name}: expected a number or an array of numbers, got {_show(value)}") from None
    kind = arr.dtype.kind
    if kind == "O":
        big = _big_integers(arr)
        if big is not None:  # Python ints: numbers, as long as float64 holds them
            try:
                float(big)
            except OverflowError:
                digits = int(big.bit_length() * math.log10(2)) + 1
                raise ValueError(
                    f"{name}: expected a float64 number (at most about 1.8e308), got an integer of about {digits} digits"
                ) from None
            return arr.astype(np.float64)
        raise ArgumentTypeError(f"{name}: expected a number or an array of numbers, got {_show(value)} ({type(value).__name__})")
    if kind not in "iuf":
        raise ArgumentTypeError(
            f"{name}: expected a number or an array of numbers, got {_KIND_NAMES.get(kind, arr.dtype.name)} {_show(value)}"
        )
    if isinstance(value, (list, tuple)) and _has_bool(value):
        raise ArgumentTypeError(f"{name}: expected numbers, got a bool among them: {_clip(repr(value))}")
    return np.asarray(arr, dtype=np.float64)


def finite(name: str, value) -> np.ndarray:
    """``value`` as a float64 array whose entries are all finite.

    Parameters
    ----------
    name : str
        The argument's name in messages.
    value : array_like
        The user's value.
    """
    arr = as_float_array(name, value)
    if not np.all(np.isfinite(arr)):
        raise ValueError(f"{name}: expected finite values, got {_show(arr)}")
    return arr


def positive(name: str, value) -> np.ndarray:
    """``value`` as a finite float64 array whose entries are all > 0.

    Parameters
    ----------
    name : str
        The argument's name in messages.
    value : array_like
        The user's value.
    """
    arr = finite(name, value)
    if not np.all(arr > 0):
        raise ValueError(f"{name}: expected a value > 0, got {_show(arr)}")
    return arr


def one_each(name: str, value, cls: type, count: int, per: str) -> tuple:
    """``value`` as a tuple of ``count`` instances of ``cls``: one instance given for all, or a list or
    tuple of one each (one motor per driven wheel, one servo per steering state). A TypeError or
    ValueError names ``name`` (and the entry) otherwise.

    Parameters
    ----------
    name : str
        The argument's name in messages.
    value : object
        The user's value (not None).
    cls : type
        What each entry must be.
    count : int
        How many entries.
    per : str
        What each entry stands for, for the message ("driven wheel").
    """
    if isinstance(value, cls):
        return (value,) * count
    if isinstance(value, (list, tuple)):
        items = tuple(value)
        if len(items) != count:
            raise ValueError(f"{name}: expected one {cls.__name__} per {per} ({count}), got {len(items)}")
        for j, item in enumerate(items):
            if not isinstance(item, cls):
                raise TypeError(f"{name}[{j}]: expected a {cls.__name__}, got {_show(item)}")
        return items
    raise TypeError(f"{name}: expected None, a {cls.__name__} or one per {per}, got {_show(value)}")


def bounded(name: str, value, unit: str = "") -> np.ndarray:
    """``value`` as a finite float64 array whose entries are at most :data:`LARGEST` in magnitude.

    Parameters
    ----------
    name : str
        The argument's name in messages.
    value : array_like
        The user's value.
    unit : str
        Its unit for the message, e.g. ``"m"`` (default: none).
    """
    arr = finite(name, value)
    if np.any(np.abs(arr) > LARGEST):
        raise ValueError(f"{name}: expected a value of magnitude at most {LARGEST:g}{_unit(unit)}, got {_show(arr)}")
    return arr


def bounded_size(name: str, value, unit: str = "") -> np.ndarray:
    """``value`` as a float64 array whose entries are all from :data:`SMALLEST` to :data:`LARGEST`:
    a positive size, stiffness or coefficient that the arithmetic divides by or scales with.

    Parameters
    ----------
    name : str
        The argument's name in messages.
    value : array_like
        The user's value.
    unit : str
        Its unit for the message, e.g. ``"m/s"`` (default: none).
    """
    arr = positive(name, value)
    if np.any(arr < SMALLEST) or np.any(arr > LARGEST):
        raise ValueError(f"{name}: expected a value from {SMALLEST:g} to {LARGEST:g}{_unit(unit)}, got {_show(arr)}")
    return arr


def _unit(unit: str) -> str:
    return f" {unit}" if unit else ""


def vector(name: str, value, size: int, *, check_finite: bool = True) -> np.ndarray:
    """``value`` as a float64 array of shape ``(..., size)``.

    Parameters
    ----------
    name : str
        The argument's name in messages.
    value : array_like
        The user's value.
    size : int
        The length of the last axis.
    check_finite : bool
        Also require finite entries (default True).
    """
    arr = finite(name, value) if check_finite else as_float_array(name, value)
    if arr.ndim == 0 or arr.shape[-1] != size:
        raise ValueError(f"{name}: expected an array of shape (..., {size}), got shape {arr.shape}")
    return arr


def frozen(arr: np.ndarray) -> np.ndarray:
    """A read-only copy of ``arr``, so that parameter objects stay immutable.

    Parameters
    ----------
    arr : ndarray
        The array to copy.
    """
    out = np.array(arr, dtype=np.float64, copy=True)
    out.setflags(write=False)
    return out


# -- how big a run may be -----------------------------------------------------------------------------

_FALLBACK_BYTES = 16 * 2**30  # where the machine does not say how much memory it has


_ALWAYS_FITS = 32 * 2**20
"""Runs that save at most this many bytes [B] skip the system's memory query (unless
``WMRDYN_MEMORY_LIMIT`` is set): any machine that runs Python has 32 MiB to spare."""


def memory_limit() -> int:
    """The most bytes a run may save [B]: the memory available now, as the system reports it.

    In order: the environment variable ``WMRDYN_MEMORY_LIMIT`` (bytes, or with a suffix K, M, G, T
    for powers of 1024) where set; ``MemAvailable`` of ``/proc/meminfo`` (Linux: free memory plus
    what the kernel can reclaim); the physical memory, ``sysconf(SC_PHYS_PAGES) * SC_PAGE_SIZE``;
    16 GiB where none of these is known.
    """
    text = os.environ.get("WMRDYN_MEMORY_LIMIT", "").strip().upper().removesuffix("B")
    if text:
        scale = {"K": 2**10, "M": 2**20, "G": 2**30, "T": 2**40}.get(text[-1:], 1)
        try:
            return int(float(text[:-1] if scale > 1 else text) * scale)
        except ValueError:
            raise ValueError(f"WMRDYN_MEMORY_LIMIT: expected a number of bytes such as 8G, got {text!r}") from None
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return int(line.split()[1]) * 1024
    except (OSError, ValueError, IndexError):
        pass
    try:
        return int(os.sysconf("SC_PHYS_PAGES")) * int(os.sysconf("SC_PAGE_SIZE"))
    except (AttributeError, ValueError, OSError):
        return _FALLBACK_BYTES


def _gib(nbytes: float) -> str:
    return f"{nbytes / 2**30:.3g} GiB"


def check_run_size(n_samples: int, n_robots: int, values_per_sample: int, *, duration: float, dt: float, save_every: int) -> None:
    """Refuse a run whose saved samples would not fit in memory, before anything is allocated.

    The run saves ``n_samples`` samples of ``n_robots`` robots, ``values_per_sample`` float64 values
    each (pose 3, velocity 3, tau 3, kinetic energy 1, and the extras), plus the sample times. The
    rule: their bytes may not exceed :func:`memory_limit`. The ``ValueError`` names ``duration``,
    ``dt`` and ``save_every``, says how many GiB the run would need and how to shrink it.

    Parameters
    ----------
    n_samples : int
        Samples saved per robot.
    n_robots : int
        Robots.
    values_per_sample : int
        float64 values saved per robot and sample.
    duration, dt : float
        The run's length and step [s], for the message.
    save_every : int
        Its decimation (0: the final state only), for the message.
    """
    nbytes = 8.0 * n_samples * (n_robots * values_per_sample + 1)
    if nbytes <= _ALWAYS_FITS and not os.environ.get("WMRDYN_MEMORY_LIMIT", "").strip():
        return  # a small run fits anywhere: no need to ask the system
    limit = memory_limit()
    if nbytes <= limit:
        return
    if n_robots:
        what = f"saves {n_samples} samples of {n_robots} robot{'s' if n_robots != 1 else ''} ({values_per_sample} values each)"
    else:
        what = f"makes a grid of {n_samples} times"
    shrink = max(2, math.ceil(nbytes / (0.5 * limit)))
    hint = f"save_every = {shrink * max(save_every, 1)}" if save_every > 0 else "fewer robots"
    raise ValueError(
        f"duration, dt: duration = {_short_number(duration)} s at dt = {_short_number(dt)} s with save_every = {save_every} "
        f"{what}, {_gib(nbytes)}, more than the {_gib(limit)} of memory available; "
        f"use a larger dt, a shorter duration or a larger save_every (e.g. {hint})"
    )


# -- that results are numbers -----------------------------------------------------------------------


def _nonfinite(out) -> bool:
    if isinstance(out, tuple):
        return any(_nonfinite(part) for part in out)
    return not np.all(np.isfinite(out))


_calls = threading.local()  # whether a checked method is running, in this thread


def finite_result(*shown: str):
    """Decorator of a dynamics method: a result that is not finite raises ``FloatingPointError``.

    The method runs under ``np.errstate(all="ignore")``, so that no NumPy ``RuntimeWarning`` reaches
    the user; if its result (an array, or a tuple of arrays) holds an inf or a NaN although the
    inputs were finite (the method validates them), the error names the method, the arguments in
    ``shown`` with their values and the model. (A ``LinAlgError`` on the way, which a matrix of
    infinities gives, counts as such a result.)

    Parameters
    ----------
    *shown : str
        The names of the arguments to show in the message.
    """

    def wrap(fn):
        signature = inspect.signature(fn)

        @functools.wraps(fn)
        def method(self, *args, **kwargs):
            if getattr(_calls, "depth", 0):  # called by another checked method: that one checks
                return fn(self, *args, **kwargs)
            _calls.depth = 1
            try:
                with np.errstate(all="ignore"):
                    out = fn(self, *args, **kwargs)
            except np.linalg.LinAlgError:  # a solve or an SVD met an inf or a NaN on the way
                out = np.nan
            finally:
                _calls.depth = 0
            if _nonfinite(out):
                bound = signature.bind(self, *args, **kwargs)
                parts = [f"{k} = {_show(bound.arguments[k])}" for k in shown if bound.arguments.get(k) is not None]
                where = f" for {', '.join(parts)}" if parts else ""
                raise FloatingPointError(f"{fn.__name__}: the result overflows float64 (inf or nan){where} of {self!r}")
            return out

        return method

    return wrap


def _compact(arr: np.ndarray) -> np.ndarray:
    """``arr`` without the repetitions of a broadcast view (its zero-stride axes cut to length 1)."""
    index = tuple(slice(0, 1) if (s == 0 and n > 1) else slice(None) for s, n in zip(arr.strides, arr.shape))
    return arr[index]


def check_saved(t: np.ndarray, fields: Mapping[str, np.ndarray], *, batch: bool, certified=(), hint: str | None = None) -> None:
    """Raise ``FloatingPointError`` if any saved value of a simulation is not finite.

    One pass of sums over the samples finds whether anything is wrong (a sum is finite only if every
    term is); only then are the first non-finite sample, its quantity and, for a batch, its robots
    located. The message names the quantity, the first sample time t_k at which it is not finite and
    the last time before it at which everything was.

    ``certified`` names fields that the caller knows to be finite without reading them: the samples
    of an integrated state whose final value is finite (an inf or a NaN in a state stays one in every
    later step, Kahan-compensated sums included), so that the check costs a pass over the other
    fields only (the kinetic energy, which overflows first when the states grow huge, and what is
    computed after the run). Pass ``certified=()`` when the final state is not finite: every field is
    then searched for the first bad sample.

    Parameters
    ----------
    t : ndarray, shape (K,)
        The sample times [s].
    fields : mapping of str to ndarray
        The saved quantities, shape (K, ...) for one robot or (N, K, ...) for a batch.
    batch : bool
        Whether the arrays have a leading robot axis.
    certified : iterable of str
        Fields known to be finite, not read.
    hint : str, optional
        The advice the message ends with, in place of the default (a smaller dt, the parameters and
        inputs); not for a divergence in the initial state, which the step cannot cause.
    """
    with np.errstate(all="ignore"):
        suspects = {
            name: arr for name, arr in fields.items()
            if name not in certified and np.size(arr) and not np.isfinite(np.sum(_compact(np.asarray(arr))))
        }  # fmt: skip
        if not suspects:
            return
        first = None  # (k, name, robots)
        for name, arr in suspects.items():
            arr = np.asarray(arr)
            axis = 1 if batch else 0
            bad = ~np.isfinite(_compact(arr))
            # any non-finite value per sample (and robot), on the compact array, then broadcast back
            per_sample = np.any(bad.reshape(bad.shape[: axis + 1] + (-1,)), axis=-1)
            per_sample = np.broadcast_to(per_sample, arr.shape[: axis + 1])
            over_robots = np.any(per_sample, axis=0) if batch else per_sample
            if not np.any(over_robots):
                continue
            k = int(np.argmax(over_robots))
            if first is None or k < first[0]:
                robots = np.flatnonzero(per_sample[:, k]) if batch and per_sample.shape[0] > 1 else None
                first = (k, name, robots)
    if first is None:  # the sums overflowed, the values are finite
        return
    k, name, robots = first
    t = np.asarray(t)
    when = f"at t = {_short_number(float(t[k]))} s"
    hint = hint or "try a smaller dt, or check the parameters and inputs"
    if k > 0:
        bad_t, good_t = _distinct_numbers(float(t[k]), float(t[k - 1]))
        when = f"at t = {bad_t} s (finite at t = {good_t} s)"
    elif float(t[0]) == 0.0:
        when += " (the initial state)"
        hint = "check the parameters and the initial state"
    elif t.size == 1:  # only the final state was kept: when it went wrong is not known
        when = f"by t = {_short_number(float(t[0]))} s (only the final state was kept: save_every > 0 shows when)"
    who = ""
    if robots is not None:
        who = f" for robots {robots[:10].tolist()}" + (f" and {robots.size - 10} more" if robots.size > 10 else "")
    raise FloatingPointError(f"the simulation diverged: {name} is not finite {when}{who}; {hint}")
