"""The state equations as generated code: x_dot = f(x, u) and its Jacobians A = df/dx, B = df/du.

From a straight-line program of SymPy expressions (the lines ``t_k = expr`` of a traced rate,
:mod:`wmrdyn.control._trace`, or the common subexpressions of the rigid body's derivation), this
module

- differentiates the program line by line in forward mode: with the gradient g(t_j) of every earlier
  line, dt_k/dz = sum_j (d expr_k / d t_j) g(t_j) + d expr_k / dz for each z of (x, u), each
  gradient a line of its own, so the Jacobian program grows with the program and not with the size of
  the expanded expressions; a ``Piecewise`` line (a max, a min, an abs) takes the gradient of the
  branch it selects, so that an infinite unselected branch (a tyre law without a friction cap,
  mu = inf) never meets a zero factor;
- prints a program as Python source over named functions (``_sin``, ``_where``, ...) and compiles it
  twice over: with NumPy's functions (arrays of any batch shape) and with CasADi's (SX symbols);
- keeps the compiled programs per model structure (:func:`generated`), so that robots of one layout
  and kind share them.
"""

from __future__ import annotations

import linecache
from dataclasses import dataclass, field
from itertools import count

import numpy as np
import sympy as sp

__all__ = [
    "Program",
    "GeneratedEquations",
    "jacobian_program",
    "python_source",
    "compile_source",
    "generated",
    "NUMPY_FUNCTIONS",
    "casadi_functions",
]

_serial = count()
_CACHE: dict = {}


@dataclass(frozen=True)
class Program:
    """A straight-line program: ``defs`` (symbol, expression) in order, and the ``outputs`` it returns."""

    defs: tuple
    outputs: tuple


def _gradient(expr, G) -> dict:
    """{z: d expr / dz} from the gradients ``G`` {symbol: {z: d symbol / dz}} of the symbols in expr."""
    if isinstance(expr, sp.Piecewise):  # the derivative of the branch selected; the conditions are locally constant
        parts = [(_gradient(branch, G), cond) for branch, cond in expr.args]
        keys = set().union(*(g for g, _ in parts))
        return {z: sp.Piecewise(*[(g.get(z, sp.S.Zero), cond) for g, cond in parts]) for z in keys}
    out: dict = {}
    for a in expr.free_symbols:
        ga = G.get(a)
        if not ga:
            continue
        d = sp.diff(expr, a)
        if d == 0:
            continue
        for z, dz in ga.items():
            out[z] = out.get(z, sp.S.Zero) + d * dz
    return out


def jacobian_program(defs, outputs, wrt) -> tuple[list, list]:
    """Forward-mode differentiation of a straight-line program (see the module).

    Parameters
    ----------
    defs : sequence of (sympy.Symbol, sympy.Expr)
        The program's lines, in order.
    outputs : sequence of sympy.Expr
        The program's results f_i (expressions of its symbols).
    wrt : sequence of sympy.Symbol
        The variables z to differentiate by.

    Returns
    -------
    lines : list of (sympy.Symbol, sympy.Expr)
        ``defs`` with the gradient lines after each line they differentiate.
    jacobian : list of lists of sympy.Expr
        d f_i / d z_j (symbols of ``lines`` or numbers).
    """
    G = {z: {z: sp.S.One} for z in wrt}
    lines = []
    serial = count()
    for symbol, expr in defs:
        lines.append((symbol, expr))
        grad = {}
        for z, d in _gradient(expr, G).items():
            if d == 0:
                continue
            if not d.is_Atom:
                name = sp.Symbol(f"d{next(serial)}", real=True)
                lines.append((name, d))
                d = name
            grad[z] = d
        if grad:
            G[symbol] = grad
    jacobian = []
    for f in outputs:
        g = _gradient(sp.sympify(f), G)
        jacobian.append([g.get(z, sp.S.Zero) for z in wrt])
    return lines, jacobian


def _needed(lines, outputs) -> list:
    """The lines that the outputs depend on, in order (dead lines dropped)."""
    want = set()
    for o in outputs:
        want |= sp.sympify(o).free_symbols
    kept = []
    for symbol, expr in reversed(lines):
        if symbol in want:
            kept.append((symbol, expr))
            want |= expr.free_symbols
    return kept[::-1]


# -- printing ---------------------------------------------------------------------------------------

_FUNCTIONS = {sp.sin: "_sin", sp.cos: "_cos", sp.tan: "_tan", sp.asin: "_asin", sp.acos: "_acos", sp.atan: "_atan",
              sp.atan2: "_atan2", sp.exp: "_exp", sp.log: "_log", sp.sign: "_sign", sp.Abs: "_abs"}  # fmt: skip
_RELATIONS = {sp.GreaterThan: ">=", sp.StrictGreaterThan: ">", sp.LessThan: "<=", sp.StrictLessThan: "<"}


def _print(e) -> str:
    """Python source of a SymPy expression over the names of :data:`NUMPY_FUNCTIONS`."""
    if e.is_Symbol:
        return e.name
    if e.is_Integer:
        return f"({int(e)})" if e < 0 else str(int(e))
    if e.is_Number:
        if not e.is_finite:
            raise NotImplementedError(f"a constant {e} in the generated code")
        x = float(e)
        return f"({x!r})" if x < 0 else repr(x)
    if e is sp.true:
        return "True"
    if e is sp.false:
        return "False"
    if e.is_Add:
        return "(" + " + ".join(_print(a) for a in e.args) + ")"
    if e.is_Mul:
        num, den = [], []
        for a in e.args:
            if a.is_Pow and a.exp == -1:
                den.append(_print(a.base))
            elif a == -1:
                num.insert(0, "-1.0")
            else:
                num.append(_print(a))
        top = "*".join(num) if num else "1.0"
        if num == ["-1.0"] and not den:
            return "(-1.0)"
        if num and num[0] == "-1.0" and len(num) > 1:
            top = "-" + "*".join(num[1:])
        return f"({top}/({'*'.join(den)}))" if den else f"({top})"
    if e.is_Pow:
        b, x = _print(e.base), e.exp
        if x == -1:
            return f"(1.0/{b})"
        if x == sp.S.Half:
            return f"_sqrt({b})"
        if x == -sp.S.Half:
            return f"(1.0/_sqrt({b}))"
        if x == 2:
            return f"({b}*{b})"
        return f"({b}**{_print(x)})"
    if isinstance(e, sp.Piecewise):
        (branch, cond), rest = e.args[0], e.args[1:]
        if cond is sp.true or not rest:
            return _print(branch)
        return f"_where({_print(cond)}, {_print(branch)}, {_print(sp.Piecewise(*rest))})"
    if type(e) in _RELATIONS:
        return f"({_print(e.lhs)} {_RELATIONS[type(e)]} {_print(e.rhs)})"
    if isinstance(e, sp.And):
        return "_and(" + ", ".join(_print(a) for a in e.args) + ")"
    if isinstance(e, sp.Or):
        return "_or(" + ", ".join(_print(a) for a in e.args) + ")"
    if isinstance(e, sp.Not):
        return f"_not({_print(e.args[0])})"
    name = _FUNCTIONS.get(type(e))
    if name is None:
        raise NotImplementedError(f"no code for {type(e).__name__} in the generated code")
    return f"{name}(" + ", ".join(_print(a) for a in e.args) + ")"


def python_source(name: str, lines, outputs, *, P, x, u, doc: str) -> str:
    """``def name(P, x, u): ... return (outputs...)``: the needed lines of a program as Python source.

    Parameters
    ----------
    name : str
        The function's name.
    lines : sequence of (sympy.Symbol, sympy.Expr)
        The program.
    outputs : sequence of sympy.Expr
        What it returns, as one tuple.
    P, x, u : sequence of sympy.Symbol
        The symbols read from the arguments ``P[j]``, ``x[j]``, ``u[j]``.
    doc : str
        The function's docstring (one line).
    """
    kept = _needed(lines, outputs)
    used = set()
    for o in outputs:
        used |= sp.sympify(o).free_symbols
    for _, expr in kept:
        used |= expr.free_symbols
    src = [f"def {name}(P, x, u):", f'    """{doc} Generated by wmrdyn.control from SymPy: do not edit."""']
    for arg, symbols in (("P", P), ("x", x), ("u", u)):
        src += [f"    {s.name} = {arg}[{j}]" for j, s in enumerate(symbols) if s in used]
    src += [f"    {s.name} = {_print(e)}" for s, e in kept]
    src.append("    return (" + "".join(_print(sp.sympify(o)) + ", " for o in outputs) + ")")
    return "\n".join(src) + "\n"


def _bool_where(where):
    def select(c, a, b):
        if isinstance(c, (bool, np.bool_)):
            return a if c else b
        return where(c, a, b)

    return select


NUMPY_FUNCTIONS = {
    "_sin": np.sin, "_cos": np.cos, "_tan": np.tan, "_asin": np.arcsin, "_acos": np.arccos, "_atan": np.arctan,
    "_atan2": np.arctan2, "_exp": np.exp, "_log": np.log, "_sign": np.sign, "_abs": np.abs, "_sqrt": np.sqrt,
    "_where": np.where, "_and": np.logical_and, "_or": np.logical_or, "_not": np.logical_not,
}  # fmt: skip
"""The generated code's functions on NumPy arrays."""


def casadi_functions() -> dict:
    """The generated code's functions on CasADi SX expressions (imports CasADi)."""
    import casadi

    def fold(op):
        def f(*args):
            out = args[0]
            for a in args[1:]:
                out = op(out, a)
            return out

        return f

    return {
        "_sin": casadi.sin, "_cos": casadi.cos, "_tan": casadi.tan, "_asin": casadi.asin, "_acos": casadi.acos,
        "_atan": casadi.atan, "_atan2": casadi.atan2, "_exp": casadi.exp, "_log": casadi.log, "_sign": casadi.sign,
        "_abs": casadi.fabs, "_sqrt": casadi.sqrt, "_where": _bool_where(casadi.if_else),
        "_and": fold(casadi.logic_and), "_or": fold(casadi.logic_or), "_not": casadi.logic_not,
    }  # fmt: skip


def compile_source(source: str, name: str, functions: dict):
    """The function ``name`` defined by ``source``, compiled with ``functions`` as its globals (its
    lines registered with linecache, so that tracebacks show them)."""
    filename = f"<wmrdyn.control generated {name} #{next(_serial)}>"
    linecache.cache[filename] = (len(source), None, source.splitlines(True), filename)
    namespace = dict(functions)
    exec(compile(source, filename, "exec"), namespace)
    fn = namespace[name]
    fn.source = source
    return fn


@dataclass(frozen=True, eq=False)
class GeneratedEquations:
    """x_dot = f(x, u) of one model structure, and A, B, as generated code (see the module).

    Attributes
    ----------
    rate_source, jacobian_source : str
        Python source of ``rate(P, x, u) -> tuple of n values`` and ``jacobian(P, x, u) -> tuple of
        the nonzero entries of A then of B`` (in the order of ``A_entries``, ``B_entries``).
    A_entries, B_entries : tuple of (int, int)
        The (row, column) of each entry the jacobian returns (every other entry is 0).
    n, m, p : int
        Sizes of x, u and the parameter row P.
    operations : int
        Lines of the traced program (0 for an expression derived in closed form).
    """

    rate_source: str
    jacobian_source: str
    A_entries: tuple
    B_entries: tuple
    n: int
    m: int
    p: int
    operations: int = 0
    _compiled: dict = field(default_factory=dict, repr=False)

    def _function(self, which: str, backend: str):
        key = (which, backend)
        fn = self._compiled.get(key)
        if fn is None:
            functions = NUMPY_FUNCTIONS if backend == "numpy" else casadi_functions()
            fn = compile_source(self.rate_source if which == "rate" else self.jacobian_source, which, functions)
            self._compiled[key] = fn
        return fn

    def rate(self, P, x, u, backend: str = "numpy"):
        """f(x, u) as a tuple of n values: P, x, u sequences of floats, arrays or CasADi SX entries."""
        return self._function("rate", backend)(P, x, u)

    def jacobian(self, P, x, u):
        """The nonzero entries of A then B (NumPy), a tuple: see ``A_entries``, ``B_entries``."""
        return self._function("jacobian", "numpy")(P, x, u)


def build(defs, outputs, P, x, u, *, name: str, operations: int = 0) -> GeneratedEquations:
    """The :class:`GeneratedEquations` of the program ``defs`` whose results are ``outputs`` = f(x, u).

    Parameters
    ----------
    defs : sequence of (sympy.Symbol, sympy.Expr)
        The program's lines.
    outputs : sequence of sympy.Expr
        f, one per state.
    P, x, u : sequence of sympy.Symbol
        The parameters, states and inputs.
    name : str
        What the equations are, for the docstrings of the generated functions.
    operations : int
        The traced program's length, for the record.
    """
    lines, jac = jacobian_program(defs, outputs, list(x) + list(u))
    n = len(x)
    A_entries = tuple((i, j) for i in range(len(outputs)) for j in range(n) if jac[i][j] != 0)
    B_entries = tuple((i, j) for i in range(len(outputs)) for j in range(len(u)) if jac[i][n + j] != 0)
    rate_src = python_source("rate", list(defs), outputs, P=P, x=x, u=u, doc=f"x_dot = f(x, u) of {name}.")
    values = [jac[i][j] for i, j in A_entries] + [jac[i][n + j] for i, j in B_entries]
    jac_src = python_source("jacobian", lines, values, P=P, x=x, u=u,
                            doc=f"The nonzero entries of A = df/dx, then of B = df/du, of {name}.")  # fmt: skip
    return GeneratedEquations(rate_src, jac_src, A_entries, B_entries, n, len(u), len(P), operations)


def generated(key, make) -> GeneratedEquations:
    """The generated equations of ``key`` (a model structure), made by ``make()`` once per process."""
    found = _CACHE.get(key)
    if found is None:
        found = _CACHE[key] = make()
    return found
