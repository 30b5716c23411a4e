"""A model's scalar rate run on SymPy symbols: the straight-line program of x_dot = f(x, u), one operation a line.

A model's arithmetic (``rate(Z, P, y, u, du, c, s)``, :mod:`wmrdyn.engine.protocol`) is plain scalar
code, branch-free on values: called with :class:`Traced` values in place of floats it records each
operation as a line ``t_k = op(...)`` of a :class:`Tape`, whose right sides are small SymPy expressions
of the earlier lines, the state x_j, the input u_j and the parameters P_j. The tape is the model's
rate, written once by the model and read here, so its Jacobian (:mod:`wmrdyn.control._codegen`) is
exact and costs a few lines per operation, where a SymPy expression tree of the whole rate would
repeat every shared subexpression (a steered layout's KKT solve would not fit in memory).

NumPy's functions reach a :class:`Traced` value through ``__array_ufunc__`` (``np.sin``, ``np.sqrt``,
``np.maximum``, ...): ``np.maximum``, ``np.minimum``, ``np.abs`` and ``np.sign`` become ``Piecewise`` selections,
whose derivative is the selected branch's (a tyre law's friction cap, its reference speed). What the
tape cannot hold raises :class:`Untraceable`: a branch on a value (``if x > 0``), ``float(x)``,
``math.sin(x)``, array functions such as ``np.stack`` (a rate written on arrays, like a steering
linkage of the user's), a NumPy function with no SymPy counterpart.
"""

from __future__ import annotations

import numpy as np
import sympy as sp

__all__ = ["Untraceable", "Tape", "Traced", "trace_rate"]


class Untraceable(Exception):
    """The rate did something that a straight-line program of SymPy expressions cannot record."""


class Tape:
    """The lines ``t_k = expr`` of a traced program, in order (``defs``: (symbol, expression) pairs)."""

    def __init__(self):
        self.defs: list[tuple[sp.Symbol, sp.Expr]] = []

    def push(self, expr) -> sp.Expr:
        """A new line ``t_k = expr``, or ``expr`` itself when it is a symbol or a number already."""
        if isinstance(expr, sp.Basic) and (expr.is_Atom or expr.is_Relational):
            return expr
        if not isinstance(expr, sp.Expr):
            raise Untraceable(f"a value that is not a number ({type(expr).__name__})")
        symbol = sp.Symbol(f"t{len(self.defs)}", real=True)
        self.defs.append((symbol, expr))
        return symbol


def _number(value) -> sp.Expr:
    x = float(value)
    if x.is_integer() and abs(x) < 2.0**53:
        return sp.Integer(int(x))
    if not np.isfinite(x):
        raise Untraceable(f"a constant {x} in the arithmetic")
    return sp.Float(x)


def _expr(value) -> sp.Expr:
    if isinstance(value, Traced):
        return value.expr
    if isinstance(value, (bool, np.bool_)):
        raise Untraceable("a bool among the values")
    if isinstance(value, (int, float, np.integer, np.floating)):
        return _number(value)
    raise Untraceable(f"a {type(value).__name__} among the values")


def _select_max(a, b):
    return sp.Piecewise((a, a >= b), (b, True))


def _select_min(a, b):
    return sp.Piecewise((a, a <= b), (b, True))


def _select_abs(a):
    return sp.Piecewise((a, a >= 0), (-a, True))


def _select_sign(a):  # (a step's derivative is 0 on either side: a servo's switch, wmrdyn.wheeled.servo)
    return sp.Piecewise((sp.Integer(1), a > 0), (sp.Integer(-1), a < 0), (sp.Integer(0), True))


# NumPy's ufuncs as SymPy operations (the ones a branch-free rate uses)
_UFUNCS = {
    np.add: lambda a, b: a + b,
    np.subtract: lambda a, b: a - b,
    np.multiply: lambda a, b: a * b,
    np.true_divide: lambda a, b: a / b,
    np.negative: lambda a: -a,
    np.positive: lambda a: a,
    np.power: lambda a, b: a**b,
    np.square: lambda a: a**2,
    np.reciprocal: lambda a: 1 / a,
    np.sqrt: sp.sqrt,
    np.exp: sp.exp,
    np.log: sp.log,
    np.sin: sp.sin,
    np.cos: sp.cos,
    np.tan: sp.tan,
    np.arcsin: sp.asin,
    np.arccos: sp.acos,
    np.arctan: sp.atan,
    np.arctan2: sp.atan2,
    np.hypot: lambda a, b: sp.sqrt(a**2 + b**2),
    np.absolute: _select_abs,
    np.fabs: _select_abs,
    np.maximum: _select_max,
    np.minimum: _select_min,
    np.sign: _select_sign,
    np.fmax: _select_max,
    np.fmin: _select_min,
}


class Traced:
    """A value of the traced program: a SymPy symbol or number (or a relation, for ``np.where``).

    Arithmetic with numbers and other traced values records a line on the tape; see the module.
    """

    __slots__ = ("expr", "tape")
    __array_priority__ = 1000

    def __init__(self, expr, tape: Tape):
        self.expr = expr
        self.tape = tape

    def _new(self, expr) -> "Traced":
        return Traced(self.tape.push(expr), self.tape)

    def __add__(self, other):
        return self._new(self.expr + _expr(other))

    def __radd__(self, other):
        return self._new(_expr(other) + self.expr)

    def __sub__(self, other):
        return self._new(self.expr - _expr(other))

    def __rsub__(self, other):
        return self._new(_expr(other) - self.expr)

    def __mul__(self, other):
        return self._new(self.expr * _expr(other))

    def __rmul__(self, other):
        return self._new(_expr(other) * self.expr)

    def __truediv__(self, other):
        return self._new(self.expr / _expr(other))

    def __rtruediv__(self, other):
        return self._new(_expr(other) / self.expr)

    def __pow__(self, other):
        return self._new(self.expr ** _expr(other))

    def __rpow__(self, other):
        return self._new(_expr(other) ** self.expr)

    def __neg__(self):
        return self._new(-self.expr)

    def __pos__(self):
        return self

    def __abs__(self):
        return self._new(_select_abs(self.expr))

    # comparisons give relations for np.where; using one as a Python bool is a branch on a value
    def __lt__(self, other):
        return Traced(sp.StrictLessThan(self.expr, _expr(other)), self.tape)

    def __le__(self, other):
        return Traced(sp.LessThan(self.expr, _expr(other)), self.tape)

    def __gt__(self, other):
        return Traced(sp.StrictGreaterThan(self.expr, _expr(other)), self.tape)

    def __ge__(self, other):
        return Traced(sp.GreaterThan(self.expr, _expr(other)), self.tape)

    def __bool__(self):
        raise Untraceable("a branch on a value (if/while, and/or, or a comparison used as a bool)")

    def __float__(self):
        raise Untraceable("a conversion to float (float(x), or a function of the math module)")

    def __int__(self):
        raise Untraceable("a conversion to int")

    def __index__(self):
        raise Untraceable("a value used as an index")

    def __array_ufunc__(self, ufunc, method, *inputs, **kwargs):
        op = _UFUNCS.get(ufunc)
        if method != "__call__" or kwargs or op is None:
            raise Untraceable(f"np.{ufunc.__name__}" + (f".{method}" if method != "__call__" else "") + " (no SymPy counterpart here)")
        return self._new(op(*(_expr(a) for a in inputs)))

    def __array_function__(self, func, types, args, kwargs):
        if func is np.where and len(args) == 3 and not kwargs:
            cond = args[0].expr if isinstance(args[0], Traced) else None
            if cond is None or not cond.is_Relational:
                raise Untraceable("np.where on a condition that is not a comparison of traced values")
            return self._new(sp.Piecewise((_expr(args[1]), cond), (_expr(args[2]), True)))
        raise Untraceable(f"np.{func.__name__} (an array function: the rate must be scalar arithmetic)")

    def __repr__(self) -> str:
        return f"Traced({self.expr})"


def trace_rate(dyn, keep, selectors=None):
    """Run ``dyn``'s rate on symbols: (tape, f, P, x, u).

    Parameters
    ----------
    dyn : Dynamics
        The model's description (:mod:`wmrdyn.engine.protocol`).
    keep : tuple of int
        The state entries that are states of x (the others are held at exactly 0: the padding
        mobility coordinates of a fixed layout).
    selectors : dict, optional
        {index: value} of P's selector entries (``Dynamics.options["selectors"]``, a tyre law's kind):
        the rate sees these values, not symbols (their symbols P_j stay in the returned P, unused).

    Returns
    -------
    tape : Tape
        The program's lines.
    f : list of sympy expressions
        The rate of each kept entry (symbols of the tape, or numbers).
    P, x, u : tuple of sympy.Symbol
        The parameters P_j (one per entry of the model's parameter row), the kept states x_j and the
        user's inputs u_j (all of ``dyn.inputs``, in order, before ``project``). The input's rate du
        is 0 (as for a constant input or a controller).

    Raises
    ------
    Untraceable
        Where the rate is not scalar arithmetic (see the module).
    """
    tape = Tape()
    p = dyn.parameter_shape[1]
    P_sym = sp.symbols(f"P_0:{p}", real=True) if p else ()
    x_sym = sp.symbols(f"x_0:{len(keep)}", real=True) if keep else ()
    u_sym = sp.symbols(f"u_0:{dyn.input_size}", real=True) if dyn.input_size else ()
    chosen = selectors or {}
    P = tuple(chosen[j] if j in chosen else Traced(s, tape) for j, s in enumerate(P_sym))
    at = {i: Traced(s, tape) for i, s in zip(keep, x_sym)}
    y = tuple(at.get(i, 0.0) for i in range(dyn.size))
    u = tuple(Traced(s, tape) for s in u_sym)
    Z = dyn.layout
    try:
        if dyn.project is not None:
            u = tuple(dyn.project(Z, P, u))
        du = tuple(0.0 for _ in u)
        if dyn.heading >= 0 and isinstance(y[dyn.heading], Traced):
            h = y[dyn.heading].expr
            c, s = Traced(tape.push(sp.cos(h)), tape), Traced(tape.push(sp.sin(h)), tape)
        else:
            c = s = 0.0
        out = list(dyn.rate(Z, P, y, u, du, c, s))
        if len(out) != dyn.core:
            raise Untraceable(f"rate returned {len(out)} values, the model declares {dyn.core}")
        out += [dyn.aux_rate(Z, P, y, u, du, c, s, i) for i in range(dyn.core, dyn.size)]
        f = [_expr(out[i]) for i in keep]
    except Untraceable:
        raise
    except (TypeError, ValueError, AttributeError, IndexError, ZeroDivisionError) as exc:
        raise Untraceable(f"{type(exc).__name__}: {exc}") from exc
    if any(isinstance(e, sp.Basic) and e.is_Relational for e in f):
        raise Untraceable("a rate that is a comparison")
    return tape, f, P_sym, x_sym, u_sym
