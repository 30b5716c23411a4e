"""A model's arithmetic on Python floats: the NumPy twin's path for one robot.

The model's ``register_jitable`` functions are written once, for Numba and for NumPy arrays, and call
``np.sqrt``, ``np.maximum``, ``np.arctan`` and the like. On Python floats each such call costs about a
microsecond (a ufunc on a 0-d value), twenty times the arithmetic around it. :func:`on_floats` gives a
copy of such a function that runs the same code with ``np`` bound to :data:`FLOAT_NUMPY`, whose functions
take floats through ``math`` with NumPy's semantics on special values (NaN propagates through
``maximum`` and ``minimum``, ``sqrt`` of a negative number and ``sin`` of an infinity are NaN, ``exp``
overflows to infinity), and hand anything that is not a float to NumPy itself. The functions it calls
are copied the same way, so a whole rate runs on floats. ``math`` calls the platform's libm, as the
compiled kernels do; NumPy's own SIMD ``arctan``, ``tan`` and ``tanh`` can differ from it in the last bit.

:func:`on_floats_model` wraps a :class:`~wmrdyn.engine.protocol.Dynamics` so that its rate, saved
values, observation and projection are such copies; :func:`lu` and :func:`lu_solve` are the engine's
pivoted LU (``kernel._lu``, ``kernel._lu_solve``) on lists of floats, the same operations in the same
order.
"""

from __future__ import annotations

import math
import types

import numpy as np

from .protocol import selector

__all__ = ["FLOAT_NUMPY", "on_floats", "on_floats_model", "lu", "lu_solve"]

_NAN = math.nan
_INF = math.inf


def _unary(fast, slow):
    """A function of one float by ``fast`` (math), NaN where math refuses the value (NumPy's result
    there: ``sqrt`` of a negative number, ``sin`` of an infinity), anything else by ``slow`` (NumPy)."""

    def f(x):
        if isinstance(x, float):
            try:
                return fast(x)
            except ValueError:
                return _NAN
        return slow(x)

    f.__name__ = slow.__name__
    return f


def _exp(x):
    if isinstance(x, float):
        try:
            return math.exp(x)
        except OverflowError:
            return _INF
    return np.exp(x)


def _maximum(a, b):
    if isinstance(a, float) and isinstance(b, float):
        return a if (a > b or a != a) else b  # NumPy's maximum: NaN wins; a tie (0.0, -0.0) gives b
    return np.maximum(a, b)


def _minimum(a, b):
    if isinstance(a, float) and isinstance(b, float):
        return a if (a < b or a != a) else b
    return np.minimum(a, b)


def _arctan2(y, x):
    if isinstance(y, float) and isinstance(x, float):
        return math.atan2(y, x)
    return np.arctan2(y, x)


def _where(c, a, b):
    if isinstance(c, bool) and isinstance(a, float) and isinstance(b, float):
        return a if c else b
    return np.where(c, a, b)


def _sign(x):
    if isinstance(x, float):
        return 1.0 if x > 0.0 else (-1.0 if x < 0.0 else (x if x != x else 0.0))  # NaN gives NaN, -0.0 gives 0.0
    return np.sign(x)


def _selector(value) -> int:
    """:func:`~wmrdyn.engine.protocol.selector` on floats: the same integer, without its look-ups."""
    if isinstance(value, (int, float)):
        return int(value)
    return selector(value)


def _numpy_name(name):
    return getattr(np, name)


# A module rather than an object of a class with __getattr__: its names are found by a dictionary look-up,
# which the interpreter caches per call site, where a class's __getattr__ slows every look-up.
FLOAT_NUMPY = types.ModuleType("FLOAT_NUMPY", "``np`` for :func:`on_floats`: float functions through ``math`` with NumPy's "
                                               "semantics, and NumPy itself for every other name.")  # fmt: skip
FLOAT_NUMPY.__dict__.update(
    pi=math.pi, e=math.e, inf=math.inf, nan=math.nan,
    sin=_unary(math.sin, np.sin), cos=_unary(math.cos, np.cos), tan=_unary(math.tan, np.tan),
    arctan=_unary(math.atan, np.arctan), tanh=_unary(math.tanh, np.tanh), sqrt=_unary(math.sqrt, np.sqrt),
    exp=_exp, arctan2=_arctan2, maximum=_maximum, minimum=_minimum,
    abs=abs, absolute=abs,  # the builtin: the same for floats and arrays
    sign=_sign, where=_where, __getattr__=_numpy_name,
)  # fmt: skip
"""The ``np`` that :func:`on_floats` gives a function."""

_COPIES: dict = {selector: _selector}  # function -> its copy on floats (or a version of its own)
_MODULES: dict = {}  # id of a module's globals -> (the globals, their copy with np = FLOAT_NUMPY)


def _names(code) -> set:
    """The global names a code object and the code objects inside it may load."""
    names = set(code.co_names)
    for const in code.co_consts:
        if isinstance(const, types.CodeType):
            names |= _names(const)
    return names


def _own(fn) -> bool:
    """Whether ``fn`` is plain Python arithmetic to copy (not NumPy's, the standard library's or compiled)."""
    module = getattr(fn, "__module__", None) or ""
    return isinstance(fn, types.FunctionType) and not module.startswith(("numpy", "math", "numba"))


def on_floats(fn):
    """A copy of the plain-Python function ``fn`` (a model's ``register_jitable`` arithmetic) that runs
    on Python floats fast: its ``np`` is :data:`FLOAT_NUMPY`, and the functions it calls are copied the
    same way. Anything else (a compiled function, a builtin) is returned as it is."""
    if not _own(fn):
        return fn
    got = _COPIES.get(fn)
    if got is not None:
        return got
    key = id(fn.__globals__)
    if key not in _MODULES:
        _MODULES[key] = (fn.__globals__, dict(fn.__globals__))  # the original held: its id stays its own
    space = _MODULES[key][1]
    if "np" in space and space["np"] is np:
        space["np"] = FLOAT_NUMPY
    copy = types.FunctionType(fn.__code__, space, fn.__name__, fn.__defaults__, fn.__closure__)
    copy.__kwdefaults__, copy.__qualname__, copy.__doc__ = fn.__kwdefaults__, fn.__qualname__, fn.__doc__
    copy.__module__ = fn.__module__
    _COPIES[fn] = copy
    for name in _names(fn.__code__):
        value = fn.__globals__.get(name)
        if value is not fn and _own(value):
            space[name] = on_floats(value)
    return copy


class _OnFloats:
    """A model's :class:`~wmrdyn.engine.protocol.Dynamics` with its arithmetic on floats (see the module)."""

    _FUNCTIONS = ("rate", "aux_rate", "saved", "aux_saved", "observe", "project", "records")

    def __init__(self, dyn):
        self._dyn = dyn
        for name in self._FUNCTIONS:
            fn = getattr(dyn, name)
            setattr(self, name, None if fn is None else on_floats(fn))

    def __getattr__(self, name):  # the model's other attributes, kept once looked up (Dynamics is frozen)
        value = getattr(self._dyn, name)
        setattr(self, name, value)
        return value


def on_floats_model(dyn):
    """``dyn`` with its rate, saved values, observation, projection and records on Python floats."""
    return _OnFloats(dyn)


def lu(M: list, ms: int) -> list:
    """``kernel._lu`` on the rows M (a list of ms lists of ms floats), in place; returns the pivots."""
    piv = [0] * ms
    for k in range(ms):
        p = k
        best = abs(M[k][k])
        for i in range(k + 1, ms):
            a = abs(M[i][k])
            if a > best:
                best = a
                p = i
        piv[k] = p
        if p != k:
            M[k], M[p] = M[p], M[k]
        row = M[k]
        inv = 1.0 / row[k]
        for i in range(k + 1, ms):
            Mi = M[i]
            lk = Mi[k] * inv
            Mi[k] = lk
            for j in range(k + 1, ms):
                Mi[j] = Mi[j] - lk * row[j]
    return piv


def lu_solve(M: list, piv: list, b: list) -> list:
    """``kernel._lu_solve`` with the factors of :func:`lu`: returns x of M x = b (b: ms floats)."""
    ms = len(piv)
    x = list(b)
    for k in range(ms):
        p = piv[k]
        if p != k:
            x[k], x[p] = x[p], x[k]
    for i in range(ms):
        acc = x[i]
        Mi = M[i]
        for j in range(i):
            acc = acc - Mi[j] * x[j]
        x[i] = acc
    for i in range(ms - 1, -1, -1):
        acc = x[i]
        Mi = M[i]
        for j in range(i + 1, ms):
            acc = acc - Mi[j] * x[j]
        x[i] = acc / Mi[i]
    return x
