"""Input signals for a simulation: constant, a table of times and values, or any callable.

Every input is called as ``signal(t, pose, velocity)`` and returns a vector of its size (3 for
tau = (F_x [N], F_y [N], M_z [N m]) in B axes).
"""

from __future__ import annotations

import inspect
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .. import _validate as check
from . import scalar

__all__ = ["Constant", "InputTable", "Compiled", "Law", "as_input", "is_compiled_function", "RunInput", "run_input"]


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
            raise ValueError(f"{name} values: expected shape ({times.size}, n) to match {times.size} times, got {values.shape}")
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


def is_compiled_function(fn) -> bool:
    """Whether ``fn`` is a Numba-compiled function (``numba.njit``), which the kernels can call."""
    return hasattr(fn, "py_func") and hasattr(fn, "overloads") and callable(fn)


class Compiled:
    """A closed-loop input ``fn(t, pose, velocity)`` or ``fn(t, pose, velocity, i)`` compiled by Numba.

    The kernels call it at every stage with the stage's time t [s], pose (x [m], y [m], psi [rad]) in
    I and body velocity (u [m/s], v [m/s], r [rad/s]) in B, as arrays of 3 (reused between calls:
    copy them to keep them), and with the robot's index i in the batch when it takes four arguments.
    It returns the input's values, an array or tuple of its size. The NumPy path and the samples call
    the same function.

    A controller with ``states`` states of its own (an integrator, a filter) is
    ``fn(t, pose, velocity, z)`` or ``fn(t, pose, velocity, z, i)``, z the array of its states, and
    returns the input's values followed by z's time derivative (size + states values). The engine
    integrates z with the model's state by the run's method, from ``initial`` (default 0).
    """

    def __init__(self, fn, name: str, size: int, *, states: int = 0, initial=None):
        self.fn, self.name, self.size, self.states = fn, name, size, int(states)
        try:
            n_args = len(inspect.signature(fn.py_func).parameters)
        except (TypeError, ValueError):
            n_args = 3 + (self.states > 0)
        plain = 3 + (self.states > 0)
        if n_args not in (plain, plain + 1):
            takes = (
                "(t, pose, velocity, z) or (t, pose, velocity, z, i)" if self.states else "(t, pose, velocity) or (t, pose, velocity, i)"
            )
            raise ValueError(f"{name}: a compiled input takes {takes}, got {n_args} arguments")
        self.indexed = n_args == plain + 1
        z0 = np.zeros(self.states) if initial is None else check.finite(f"{name} initial state", initial)
        if z0.shape != (self.states,):
            raise ValueError(f"{name} initial state: expected shape ({self.states},), got {z0.shape}")
        self.initial = check.frozen(np.array(z0, dtype=float))

    def __call__(self, t, pose=None, velocity=None, i=0, z=None, *, python: bool = False) -> np.ndarray:
        """The input (size,) at time t, or, for a controller with states z (default: the initial
        ones), the input followed by z_dot (size + states,); ``python``: by the function's Python
        source (``py_func``), which compiles nothing."""
        args = (t, np.array(pose, dtype=float), np.array(velocity, dtype=float))
        if self.states:
            args += (np.array(self.initial if z is None else z, dtype=float),)
        fn = getattr(self.fn, "py_func", self.fn) if python else self.fn
        got = fn(*args, i) if self.indexed else fn(*args)
        out = check.as_float_array(f"{self.name} (the value the compiled function returned at t={t})", got)
        if out.shape != (self.size + self.states,):
            raise ValueError(
                f"{self.name}: the compiled function returned shape {out.shape} at t={t}, expected ({self.size + self.states},)"
            )
        return out

    def check(self, pose, velocity) -> None:
        """Call it once at t = 0 for the first robot: a wrong shape or a non-finite value is a ValueError here."""
        out = self(0.0, pose, velocity, 0, python=True)  # the kernel compiles it (and may load it from the disk cache)
        if not np.all(np.isfinite(out)):
            raise ValueError(f"{self.name}: the compiled function returned non-finite values {out.tolist()} at t=0")


class Law:
    """A closed-loop input given as data: a law of a kind and its parameters, one row per robot.

    ``law(t, pose, velocity, z, C, out)`` is a ``register_jitable`` function at the top level of an
    importable module (the kernels import it by name, so that its kernel is cached on disk whatever the
    parameters); it writes the input's ``size`` values into ``out``, followed by the time derivative
    of its ``states`` states z. ``params`` (rows, p): the row C of each robot (rows = 1: shared). The
    kernels call it at every stage with the stage's time t [s], pose (x [m], y [m], psi [rad]) in I and
    body velocity (u [m/s], v [m/s], r [rad/s]) in B. ``initial`` (rows or 1, states): z at t = 0.
    """

    indexed = True  # for the NumPy twin: its Python function takes the robot's index

    def __init__(self, law, params, name: str, size: int, *, states: int = 0, initial=None):
        self.law, self.name, self.size, self.states = law, name, int(size), int(states)
        params = kernel_array(np.atleast_2d(np.asarray(params, dtype=float)))
        if params.ndim != 2 or params.shape[0] < 1:
            raise ValueError(f"{name}: a law's parameters must be one row per robot, got shape {params.shape}")
        self.params = params
        z0 = np.zeros((1, self.states)) if initial is None else np.atleast_2d(check.finite(f"{name} initial state", initial))
        if z0.ndim != 2 or z0.shape[1] != self.states:
            raise ValueError(f"{name} initial state: expected shape ({self.states},) or (N, {self.states}), got {np.shape(initial)}")
        self.initial = check.frozen(np.array(z0, dtype=float))
        self.width = max(params.shape[0], z0.shape[0])
        self._floats = None  # (the law on floats, the rows as lists), made by on_floats
        if params.shape[0] not in (1, self.width) or z0.shape[0] not in (1, self.width):
            raise ValueError(f"{name}: {params.shape[0]} rows of parameters and {z0.shape[0]} initial states do not agree")

    def fn(self, t, pose, velocity, *rest):
        """The law in Python for robot i: ``fn(t, pose, velocity[, z], i)`` -> (size + states,)."""
        i = int(rest[-1])
        z = rest[0] if self.states else ()
        out = np.empty(self.size + self.states)
        self.law(float(t), np.asarray(pose, dtype=float), np.asarray(velocity, dtype=float), np.asarray(z, dtype=float),
                 self.params[min(i, self.params.shape[0] - 1)], out)  # fmt: skip
        return out

    def on_floats(self, t: float, pose: list, velocity: list, z: list, i: int) -> list:
        """:meth:`fn` on Python floats (the NumPy twin's one robot): lists in, the list of size + states values out."""
        if self._floats is None:
            self._floats = (scalar.on_floats(self.law), [row.tolist() for row in self.params])
        law, rows = self._floats
        out = [0.0] * (self.size + self.states)
        law(t, pose, velocity, z, rows[min(i, len(rows) - 1)], out)
        return out

    def __call__(self, t, pose=None, velocity=None, i=0, z=None) -> np.ndarray:
        """The input (size,) at time t, or, with states z (default: the initial ones), the input followed by z_dot."""
        if self.states:
            zz = self.initial[min(i, self.initial.shape[0] - 1)] if z is None else z
            return self.fn(t, pose, velocity, zz, i)
        return self.fn(t, pose, velocity, i)

    def check(self, pose, velocity) -> None:
        """Call it once at t = 0 for the first robot: a non-finite value is a ValueError here."""
        out = self(0.0, pose, velocity, 0)
        if not np.all(np.isfinite(out)):
            raise ValueError(f"{self.name}: the controller gives non-finite values {out.tolist()} at t=0")


def _law_input(value, name: str, size: int) -> Law:
    """A controller object (``as_law()``), or a list of controllers of one kind, one per robot, as a :class:`Law`."""
    many = isinstance(value, (list, tuple))
    items = list(value) if many else [value]
    laws = [item.as_law() for item in items]
    kinds = {(law, getattr(item, "size", size), int(getattr(item, "n_states", 0))) for item, (law, _) in zip(items, laws)}
    if len(kinds) > 1:
        raise ValueError(
            f"{name}: a batch of controllers must be of one kind (the same law, input size and states), got {len(kinds)} kinds"
        )
    law = laws[0][0]
    rows = [np.asarray(row, dtype=float).reshape(-1) for _, row in laws]
    width = max(row.size for row in rows)
    params = np.zeros((len(rows), width))
    for r, row in enumerate(rows):  # rows of other lengths (reference tables) padded: each row says its own lengths
        params[r, : row.size] = row
    states = int(getattr(items[0], "n_states", 0))
    initial = None
    if states:
        initial = np.stack([np.asarray(getattr(item, "initial_state", np.zeros(states)), dtype=float).reshape(states) for item in items])
    if getattr(items[0], "size", size) != size:
        raise ValueError(f"{name}: the controller drives {items[0].size} inputs, the model takes {size}")
    return Law(law, params, name, size, states=states, initial=initial)


def _is_law(value) -> bool:
    if hasattr(value, "as_law"):
        return True
    return isinstance(value, (list, tuple)) and len(value) > 0 and all(hasattr(v, "as_law") for v in value)


# -- an input as one run serves it to the engine, chunk by chunk ------------------------------------------


class RunInput:
    """An input of a run (tau, the wheel torques, the steering rates...), as the engine needs it.

    Its ``path`` says where it can run: ``"kernel"`` (a constant or a table, which the compiled
    kernels and their NumPy twin sample), ``"closed"`` (a compiled function, called inside the kernels)
    or ``"python"`` (a plain Python callable: the NumPy path only, one robot). ``width`` is 1 (shared
    by every robot) or N; ``size`` the length of the input vector. An :class:`InputTable` is evaluated
    at the step times of each chunk only, so that a long run never holds its values over every step;
    a constant is one row; a user's table (T, Nt, size) is sliced.
    """

    def __init__(self, name, size, *, values=None, signal=None, function=None, plan=None):
        self.name, self.size = name, size
        self.signal = signal  # an InputTable, or None
        self.values = values  # (1, Nt, size) constant or (T, Nt, size) table
        self.function = function  # a Compiled or _Checked callable
        self.plan = plan  # (n_steps, dt, duration)
        self.sampled = signal is not None
        if function is not None:
            self.path = "closed" if isinstance(function, (Compiled, Law)) else "python"
        else:
            self.path = "kernel"
        self.constant = function is None and not self.sampled and values.shape[0] == 1
        self.width = values.shape[1] if values is not None else getattr(function, "width", 1)

    def _times(self, k0: int, n: int) -> np.ndarray:
        n_steps, dt, duration = self.plan
        t = np.arange(k0, k0 + n + 1) * dt
        t[np.arange(k0, k0 + n + 1) == n_steps] = duration
        return t

    def nodes(self, k0: int, n: int) -> np.ndarray:
        """The input at the step times t_k0 .. t_(k0+n), shape (n + 1, Nt, size); (1, Nt, size) if constant
        (zeros for a function, which the kernels evaluate themselves)."""
        if self.function is not None:
            return np.zeros((1, 1, self.size))
        if self.sampled:
            return kernel_array(self.signal.sample(self._times(k0, n))[:, None, :])
        if self.constant:
            return self.values
        return kernel_array(self.values[k0 : k0 + n + 1])

    def mids(self, k0: int, n: int):
        """The input at the half steps of steps k0 .. k0+n-1, shape (n, Nt, size), or None where the
        kernels take the mean of the two nodes (a constant, a user's table, a function)."""
        if not self.sampled:
            return None
        t = self._times(k0, n)
        return kernel_array(self.signal.sample(t[:-1] + 0.5 * np.diff(t))[:, None, :])

    def at(self, index: np.ndarray, times: np.ndarray) -> np.ndarray:
        """The input at the saved steps ``index`` (times ``times`` [s]), shape (K, Nt, size) (not for functions)."""
        if self.sampled:
            return self.signal.sample(times)[:, None, :]
        if self.constant:
            return np.broadcast_to(self.values, (len(times),) + self.values.shape[1:])
        return self.values[index]

    def slope(self, index: np.ndarray, n_steps: int, dt: float, duration: float) -> np.ndarray:
        """The input's rate over the step that starts at each saved step (the last: the step that ends
        there), shape (K or 1, Nt, size): 0 for a constant or a function."""
        if self.constant or self.function is not None:
            return np.zeros((1, self.width, self.size))
        a = np.minimum(index, n_steps - 1)
        ta, tb = a * dt, (a + 1) * dt
        tb = np.where(a + 1 == n_steps, duration, tb)
        return (self.at(a + 1, tb) - self.at(a, ta)) / (tb - ta)[:, None, None]

    def slope_at(self, t: float) -> np.ndarray:
        """The input's rate at time ``t`` [s] (the Python path): a table's segment slope, else 0."""
        if isinstance(self.signal, InputTable) and self.signal.times.size > 1:
            times = self.signal.times
            if t < times[0] or t >= times[-1]:
                return np.zeros(self.size)
            j = int(np.searchsorted(times, t, side="right") - 1)
            return (self.signal.values[j + 1] - self.signal.values[j]) / (times[j + 1] - times[j])
        if self.values is not None and self.values.shape[0] > 1:
            n_steps, dt, duration = self.plan
            k = min(int(t / dt), n_steps - 1)
            tb = duration if k + 1 == n_steps else (k + 1) * dt
            return (self.values[k + 1, 0] - self.values[k, 0]) / (tb - k * dt)
        return np.zeros(self.size)

    def value_at(self, t: float, pose, velocity) -> np.ndarray:
        """The input of the first robot at time ``t`` [s] and state (pose, velocity): the Python path."""
        if self.function is not None:
            return self.function(t, pose, velocity)
        if self.sampled:
            return self.signal(t)
        if self.constant:
            return self.values[0, 0]
        n_steps, dt, duration = self.plan
        k = min(int(np.floor(t / dt + 1e-9)), n_steps - 1)
        tb = duration if k + 1 == n_steps else (k + 1) * dt
        w = min(max((t - k * dt) / (tb - k * dt), 0.0), 1.0)
        return (1.0 - w) * self.values[k, 0] + w * self.values[k + 1, 0]


def run_input(name: str, value, size: int, n_steps: int, dt: float, duration: float) -> RunInput:
    """The input ``value`` of a run as a :class:`RunInput`, or a ``ValueError`` naming ``name``.

    ``value``: shape (size,) or (N, size), constant in time; a table (T, N|1, size) at the T = steps + 1
    step times; an :class:`InputTable` or ``(times, values)`` pair; a compiled function; an object with
    ``as_law()`` (a controller of :mod:`wmrdyn.control`: a law and its data) or a list of such controllers
    of one kind, one per robot; an object with ``as_compiled()`` returning a compiled function; a callable.
    """
    plan = (n_steps, float(dt), float(duration))
    if isinstance(value, tuple) and len(value) == 2 and np.ndim(value[0]) == 1 and np.ndim(value[1]) == 2:
        value = InputTable(value[0], value[1], name=name)
    if isinstance(value, Constant):
        value = value.value
    if isinstance(value, InputTable):
        if value.values.shape[-1] != size:
            raise ValueError(f"{name} values: expected {size} values per sample, got {value.values.shape[-1]}")
        return RunInput(name, size, signal=value, plan=plan)
    if isinstance(value, (Compiled, _Checked)):
        return RunInput(name, size, function=value, plan=plan)
    if _is_law(value):  # a controller of wmrdyn.control (or a list of them, one per robot): a law and its data
        function = _law_input(value, name, size)
        return RunInput(name, size, function=function, plan=plan)
    if hasattr(value, "as_compiled"):  # a controller object: its compiled law (and its states, if it has any)
        function = Compiled(
            value.as_compiled(), name, size, states=getattr(value, "n_states", 0), initial=getattr(value, "initial_state", None)
        )
        return RunInput(name, size, function=function, plan=plan)
    if is_compiled_function(value):
        return RunInput(name, size, function=Compiled(value, name, size), plan=plan)
    if callable(value):
        return RunInput(name, size, function=_Checked(value, name, size), plan=plan)
    arr = check.vector(name, value, size)
    if arr.ndim == 1:
        arr = arr[None, None, :]
    elif arr.ndim == 2:
        arr = arr[None, :, :]
    elif arr.ndim == 3:
        if arr.shape[0] != n_steps + 1:
            raise ValueError(
                f"{name}: a table needs one row per step time, {n_steps + 1} for duration={float(duration)} and "
                f"dt={float(dt)}, got shape {arr.shape}"
            )
    else:
        raise ValueError(f"{name}: expected shape ({size},), (N, {size}) or (T, N, {size}), got {arr.shape}")
    return RunInput(name, size, values=kernel_array(arr), plan=plan)


def kernel_array(arr) -> np.ndarray:
    """A writeable, C-contiguous float64 array: the one layout the compiled kernels are built for."""
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    return arr if arr.flags.writeable else arr.copy()
