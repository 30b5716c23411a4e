"""The result of a derivation: D xi_dot + n(xi) = tau in SymPy, with its steps, proofs, renderings and code."""

from __future__ import annotations

from dataclasses import dataclass, field, replace

import sympy as sp

from . import _algebra as alg
from .symbols import SymbolSet

__all__ = ["Step", "EquationsOfMotion", "to_latex"]

METHOD_NAMES = {"newton-euler": "Newton-Euler", "lagrange-euler": "Lagrange-Euler"}


def to_latex(expr) -> str:
    """LaTeX of ``expr`` in the lecture's notation: ``u_dot`` as \\dot{u}, ``psi`` as \\psi, ``x_bc`` as x_{bc}.

    Parameters
    ----------
    expr : sympy expression or Matrix
        What to typeset; matrices come out as ``\\left[\\begin{matrix}...\\end{matrix}\\right]``.
    """
    expr = sp.sympify(expr) if not isinstance(expr, sp.MatrixBase) else expr
    names = {}
    for s in getattr(expr, "free_symbols", ()):
        for suffix, accent in (("_ddot", r"\ddot"), ("_dot", r"\dot")):
            if s.name.endswith(suffix):
                base = sp.latex(sp.Symbol(s.name[: -len(suffix)]))
                names[s] = f"{accent}{{{base}}}"
                break
    return sp.latex(expr, symbol_names=names, mat_delim="[", mat_str="matrix")


def _text(expr) -> str:
    return sp.sstr(expr)


@dataclass(frozen=True)
class Step:
    """One step of a derivation, named as in the lecture: ``lhs = rhs``.

    Attributes
    ----------
    name : str
        The lecture's name for the step ("acceleration of C in B", "Euler's axiom", ...).
    lhs : str
        The left side in plain text (``"a_C"``).
    rhs : sympy expression or Matrix
        What it equals, in the symbols of :mod:`wmrdyn.symbolic.symbols` (time functions replaced).
    lhs_latex : str
        The left side in LaTeX (defaults to ``lhs``).
    note : str
        One line: where the step comes from.
    rhs_latex : str
        The right side in LaTeX, for operator expressions SymPy cannot typeset (defaults to ``rhs``).
    """

    name: str
    lhs: str
    rhs: object
    lhs_latex: str = ""
    note: str = ""
    rhs_latex: str = ""

    def text(self) -> str:
        """``name: lhs = rhs`` in plain text (one line per entry for long matrices)."""
        head = f"{self.name}: {self.lhs} ="
        return f"{head} {_render_text(self.rhs)}" + (f"\n    ({self.note})" if self.note else "")

    def latex(self) -> str:
        """One ``align*`` row: ``\\text{name:}\\quad lhs &= rhs``."""
        name = self.name.replace("_", r"\_")
        rhs = self.rhs_latex or to_latex(self.rhs)
        return rf"\text{{{name}:}}\quad {self.lhs_latex or self.lhs} &= {rhs}"


def _render_text(value) -> str:
    if isinstance(value, sp.MatrixBase):
        entries = [_text(e) for e in value]
        flat = _text(value.tolist() if value.shape[1] > 1 else list(value))
        if len(flat) <= 100:
            return flat
        if value.shape[1] == 1:
            return "".join(f"\n    [{i}] {e}" for i, e in enumerate(entries))
        cols = value.shape[1]
        return "".join(f"\n    [{k // cols},{k % cols}] {e}" for k, e in enumerate(entries) if e != "0")
    return _text(value)


@dataclass(frozen=True, eq=False)
class EquationsOfMotion:
    """D xi_dot + n(xi) = tau, derived symbolically, with the steps that led to it.

    Attributes
    ----------
    D : sympy.ImmutableMatrix, shape (k, k)
        The mass matrix (k = 3 planar, 6 spatial), constant in the body velocities.
    n : sympy.ImmutableMatrix, shape (k, 1)
        n(xi), the velocity-dependent (Coriolis and centripetal) forces.
    symbols : SymbolSet
        The parameter, velocity (xi or nu), acceleration, force (tau) and pose symbols.
    method : str
        ``"newton-euler"`` or ``"lagrange-euler"``.
    spatial : bool
        True for the 6-DOF body (nu = (u, v, w, p, q, r)), False for the planar model (xi = (u, v, r)).
    steps : tuple of Step
        The intermediate results, in order, named as in the lecture.
    seconds : float
        How long the derivation took [s] (wall clock).
    """

    D: sp.ImmutableMatrix
    n: sp.ImmutableMatrix
    symbols: SymbolSet
    method: str
    spatial: bool
    steps: tuple[Step, ...] = ()
    seconds: float = field(default=0.0, compare=False)

    def __post_init__(self):
        k = len(self.symbols.velocity)
        D, n = sp.ImmutableMatrix(self.D), sp.ImmutableMatrix(self.n)
        if D.shape != (k, k) or n.shape != (k, 1):
            raise ValueError(f"D, n: expected shapes ({k}, {k}) and ({k}, 1), got {D.shape} and {n.shape}")
        object.__setattr__(self, "D", D)
        object.__setattr__(self, "n", n)

    # -- the lecture's names -------------------------------------------------------------------------

    @property
    def parameters(self) -> tuple[sp.Symbol, ...]:
        """The physical parameters (m, I_cz, x_bc, y_bc planar), in the order of the generated code."""
        return self.symbols.parameters

    @property
    def velocity(self) -> tuple[sp.Symbol, ...]:
        """xi = (u, v, r) or nu = (u, v, w, p, q, r): body velocity in B axes."""
        return self.symbols.velocity

    @property
    def acceleration(self) -> tuple[sp.Symbol, ...]:
        """xi_dot or nu_dot: the time derivatives of the body-velocity components."""
        return self.symbols.acceleration

    @property
    def force(self) -> tuple[sp.Symbol, ...]:
        """tau = (F_x, F_y, M_z) or (F_x, F_y, F_z, M_x, M_y, M_z): force along B's axes, moment about B."""
        return self.symbols.force

    @property
    def mass_matrix(self) -> sp.ImmutableMatrix:
        """D (alias)."""
        return self.D

    @property
    def nonlinear_forces(self) -> sp.ImmutableMatrix:
        """n(xi) (alias)."""
        return self.n

    def symbol(self, name: str) -> sp.Symbol:
        """The symbol called ``name``, for substitutions.

        Parameters
        ----------
        name : str
            A documented symbol name: a parameter (``"x_bc"``), velocity (``"u"``), rate (``"u_dot"``),
            force (``"F_x"``) or pose (``"psi"``) symbol.
        """
        s = self.symbols
        for sym in (*s.parameters, *s.velocity, *s.acceleration, *s.force, *s.pose):
            if sym.name == name:
                return sym
        raise ValueError(f"name: no symbol {name!r} in these equations")

    @property
    def title(self) -> str:
        """E.g. ``"Newton-Euler, planar"``."""
        return f"{METHOD_NAMES.get(self.method, self.method)}, {'spatial (6-DOF)' if self.spatial else 'planar'}"

    # -- algebra --------------------------------------------------------------------------------------

    def equations(self) -> sp.ImmutableMatrix:
        """D xi_dot + n(xi), the left side of the equations of motion (it equals tau)."""
        return sp.ImmutableMatrix(self.D * sp.Matrix(self.acceleration) + self.n)

    def kinetic_energy(self) -> sp.Expr:
        """T = 1/2 xi^T D xi, expanded."""
        xi = sp.Matrix(self.velocity)
        return sp.expand((xi.T * self.D * xi)[0, 0] / 2)

    def power_of_n(self) -> sp.Expr:
        """xi^T n(xi), expanded: 0 identically (n does no work, the power principle)."""
        return sp.expand((sp.Matrix(self.velocity).T * self.n)[0, 0])

    def simplify(self) -> EquationsOfMotion:
        """The same equations with each entry in a tidy canonical form: expanded, collected in m, common factors out."""
        m = self.symbols.mass

        def tidy(e):
            e = sp.expand(e)
            return sp.factor_terms(sp.collect(e, m)) if e != 0 else e

        return replace(self, D=self.D.applyfunc(tidy), n=self.n.applyfunc(tidy))

    def difference(self, other: EquationsOfMotion) -> tuple[sp.ImmutableMatrix, sp.ImmutableMatrix]:
        """(D - D_other, n - n_other), expanded; both zero matrices when the equations agree.

        Parameters
        ----------
        other : EquationsOfMotion
            Equations in the same velocity and acceleration symbols.
        """
        self._check_same_variables(other)
        return alg.expand_matrix(self.D - other.D), alg.expand_matrix(self.n - other.n)

    def equals(self, other: EquationsOfMotion) -> bool:
        """True when D and n agree identically: a symbolic proof, the difference expands to the zero matrix.

        The entries are polynomials in the parameters and velocities, for which the expanded form is
        canonical: a zero expansion proves the identity for every value, not at sample points.

        Parameters
        ----------
        other : EquationsOfMotion
            The equations to compare with; equations in other velocities are not equal.
        """
        if not isinstance(other, EquationsOfMotion):
            raise TypeError(f"other: expected EquationsOfMotion, got {type(other).__name__}")
        if self.velocity != other.velocity or self.force != other.force:
            return False
        dD, dn = self.difference(other)
        return dD.is_zero_matrix is True and dn.is_zero_matrix is True

    def _check_same_variables(self, other):
        if self.velocity != other.velocity or self.acceleration != other.acceleration:
            raise ValueError(f"other: expected equations in {self.velocity}, got equations in {other.velocity}")

    def subs(self, values: dict) -> EquationsOfMotion:
        """The equations with parameters replaced, e.g. ``{x_bc: 0, y_bc: 0}`` (steps substituted too).

        Parameters
        ----------
        values : dict
            Symbol (or symbol name) -> value or expression. Only parameters may be substituted.
        """
        values = {self.symbol(k) if isinstance(k, str) else k: sp.sympify(v) for k, v in values.items()}
        for k in values:
            if k not in self.parameters:
                raise ValueError(f"values: {k} is not a parameter of these equations ({self.parameters})")
        params = tuple(p for p in self.parameters if p not in values)
        steps = tuple(replace(s, rhs=_subs(s.rhs, values)) for s in self.steps)
        return replace(
            self,
            D=self.D.subs(values).applyfunc(sp.expand),
            n=self.n.subs(values).applyfunc(sp.expand),
            symbols=self.symbols._replace(parameters=params),
            steps=steps,
        )

    def centroid_at_body_origin(self) -> EquationsOfMotion:
        """The special case C = B: x_bc = y_bc (= z_bc) = 0.

        Planar, it gives the lecture's F_x = m (u_dot - v r), F_y = m (v_dot + u r), M_z = I_cz r_dot.
        """
        names = ("x_bc", "y_bc", "z_bc") if self.spatial else ("x_bc", "y_bc")
        return self.subs({n: 0 for n in names if any(p.name == n for p in self.parameters)})

    def planar(self) -> EquationsOfMotion:
        """The planar restriction of the 6-DOF equations: w = p = q = 0, rows and columns (u, v, r).

        The rows F_x, F_y, M_z of the 6-DOF model, with the body moving in its x-y plane, are exactly the
        planar model D xi_dot + n(xi) = tau in (m, I_cz, x_bc, y_bc): z_bc and the other entries of I_C
        drop out (they only load the constraint forces F_z, M_x, M_y). Raises ValueError if they do not.
        """
        from .symbols import planar_symbols

        if not self.spatial:
            return self
        planar = planar_symbols()
        planar = planar._replace(parameters=tuple(p for p in planar.parameters if p in self.parameters))
        nu = self.velocity
        keep = [nu.index(s) for s in planar.velocity]
        still = {s: 0 for s in nu if s not in planar.velocity}
        D = self.D.extract(keep, keep).subs(still).applyfunc(sp.expand)
        n = self.n.extract(keep, [0]).subs(still).applyfunc(sp.expand)
        extra = (D.free_symbols | n.free_symbols) - set(planar.parameters) - set(planar.velocity)
        if extra:
            raise ValueError(f"planar restriction still depends on {sorted(map(str, extra))}")
        restriction = Step(
            "planar restriction",
            "(w, p, q)",
            sp.ImmutableMatrix([0, 0, 0]),
            r"(w, p, q)",
            "rows and columns (u, v, r) of the 6-DOF equations; z_bc, I_cx, I_cy, I_cxy, I_cxz, I_cyz drop out",
        )
        return EquationsOfMotion(D, n, planar, self.method, False, (*self.steps, restriction), self.seconds)

    # -- renderings -----------------------------------------------------------------------------------

    def _header(self) -> tuple[str, str]:
        xi = "nu" if self.spatial else "xi"
        return xi, f"{self.title}: D {xi}_dot + n({xi}) = tau"

    def text(self, steps: bool = False) -> str:
        """Plain text: the variables, D and n (and with ``steps=True`` every named step before them).

        Parameters
        ----------
        steps : bool
            Also list the intermediate steps, numbered, with the lecture's names.
        """
        xi, head = self._header()
        s = self.symbols
        lines = [
            head,
            f"  {xi} = ({', '.join(map(str, s.velocity))}),  tau = ({', '.join(map(str, s.force))})",
            f"  parameters: {', '.join(map(str, s.parameters))}",
        ]
        if steps:
            lines.append("")
            lines += [f"{i}. {st.text()}" for i, st in enumerate(self.steps, 1)]
        lines += ["", f"D = {_render_text(self.D)}", f"n({xi}) = {_render_text(self.n)}"]
        return "\n".join(lines) + "\n"

    def latex(self, steps: bool = False) -> str:
        """A LaTeX math block (``align*``, needs amsmath): D and n, with ``steps=True`` every step first.

        Parameters
        ----------
        steps : bool
            Also typeset the intermediate steps, one row each, labelled with the lecture's names.
        """
        xi = r"\nu" if self.spatial else r"\xi"
        rows = [st.latex() for st in self.steps] if steps else []
        rows += [rf"D &= {to_latex(self.D)}", rf"n({xi}) &= {to_latex(self.n)}"]
        body = " \\\\\n".join(rows)
        return f"\\begin{{align*}}\n{body}\n\\end{{align*}}\n"

    # -- code generation ------------------------------------------------------------------------------

    def default_function_name(self) -> str:
        """E.g. ``"newton_euler_planar"``."""
        return f"{self.method.replace('-', '_')}_{'spatial' if self.spatial else 'planar'}"

    def to_python(self, name: str | None = None) -> str:
        """Python source of a NumPy function ``name(*parameters, *velocity) -> (D, n)`` (CSE applied).

        Parameters
        ----------
        name : str, optional
            The function's name (default :meth:`default_function_name`).
        """
        from .codegen import numpy_source

        return numpy_source(self, name or self.default_function_name())

    def to_numpy(self, name: str | None = None):
        """The generated NumPy function ``f(*parameters, *velocity) -> (D, n)``, batched over leading dims.

        Arguments broadcast against each other (e.g. ``m`` of shape (N,) with ``u`` of shape (N,));
        D has shape ``batch + (k, k)`` and n ``batch + (k,)``. The source is ``f.source``.

        Parameters
        ----------
        name : str, optional
            The function's name (default :meth:`default_function_name`).
        """
        from .codegen import compile_numpy

        return compile_numpy(self, name or self.default_function_name())

    def __repr__(self) -> str:
        return f"<EquationsOfMotion {self.title}, {len(self.steps)} steps, parameters {self.parameters}>"


def _subs(value, values):
    try:
        return value.subs(values)
    except AttributeError:
        return value
