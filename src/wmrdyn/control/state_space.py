"""A model's state equations x_dot = f(x, u), with exact Jacobians, in the state and input it is simulated in.

:func:`state_equations` turns any model (:mod:`wmrdyn.engine.protocol`) into a
:class:`StateEquations`: the names of x's and u's entries, f itself and its Jacobians A = df/dx and
B = df/du as generated NumPy code (batched over robots and operating points), the model's own numeric
rate beside it, and the maps between x and the pose eta = (x, y, psi) and body velocity xi = (u, v, r).

The state and the input
    x is the state the engine integrates, ``Dynamics.state``, and u every input the model takes, in
    the order of ``Dynamics.inputs``, as :func:`wmrdyn.simulate` takes them (constant over the step:
    the input's rate du, which only a steered wheel's yaw reaction reads, is 0, as it is in a run under
    a constant input or a controller):

    - :class:`~wmrdyn.RigidBody`: x = (x, y, psi, u, v, r), eta in I and xi in B (the lecture's
      ``"body"`` coordinates, whatever the default of ``simulate``), u = tau = (F_x, F_y, M_z) in B;
    - a :class:`~wmrdyn.WheeledRobot` of fixed geometry (differential drive, mecanum, omni):
      x = (x, y, psi, z_0 .. z_{k-1}) with xi = S z (S = ``robot.mobility_matrix()``, k its degree of
      mobility: the padding coordinates z_k .. z_2, which stay 0 and which the robot's description
      calls ``"unused"``, are left out), u = (wheel_torques, F_x, F_y, M_z);
    - a robot with steering or castors (car-like): x = (x, y, psi, u, v, r, s_0 .., castor_0 ..),
      u = (wheel_torques, F_x, F_y, M_z, steering_rates);
    - a robot on a tyre law (skid-steer): x = (x, y, psi, u, v, r, s_0 .., omega_0 ..), the wheel
      spin rates [rad/s] last, u = (wheel_torques, F_x, F_y, M_z, steering_rates);
    - where the robot names its wheels (a preset, a URDF robot) the entries say them rather than a
      number: ``omega_left``, ``s_front_left``, ``castor``, ``wheel_torques[left]`` (``Dynamics.labels``);
    - a model of one's own (:mod:`wmrdyn.engine.protocol`): x its ``Dynamics.state`` (less the entries its
      ``state_kinds`` call ``"unused"``), u its ``inputs``; a model whose description names it as its
      own chassis (``Dynamics.chassis is model``) is a rigid body, and gets the rigid body's derivation.

How f is generated
    For the rigid body, f comes from the Newton-Euler derivation (:func:`wmrdyn.symbolic.newton_euler`):
    eta_dot = J(psi) xi, xi_dot = D^-1 (tau - n(xi)), D^-1 solved in closed form by SymPy; A and B are
    its exact derivatives. For every other model, its own scalar rate ``rate(Z, P, y, u, du, c, s)`` is
    run on SymPy symbols (c = cos psi, s = sin psi; :mod:`wmrdyn.control._trace`), one line per
    operation, and differentiated line by line (:mod:`wmrdyn.control._codegen`): the model is
    described once, by itself, and its Jacobian is exact. A steered layout's KKT solve and a tyre law
    (its max, abs, atan, friction cap) trace like any other arithmetic: at a kink of a tyre law (equal
    |v_x| and |R omega| in its reference speed, the edge of its friction circle) the Jacobian is the
    one-sided one of the branch the law selects. A rate that is not scalar code (a steering linkage of
    the user's, written in NumPy) is refused with a ``NotImplementedError`` naming the model.

The generated code depends on the model's structure only (its kind and layout Z), with the parameters
P as arguments: it is made once per structure and process and shared by every robot of that structure;
a batch of robots (a chassis with parameters of shape (N,)) evaluates in one call.
"""

from __future__ import annotations

import weakref
from dataclasses import dataclass, field

import numpy as np

from .. import _validate as check
from ..engine.protocol import Dynamics
from ..engine.simulate import describe
from . import _codegen

__all__ = ["StateEquations", "state_equations"]

_TAU_NAMES = ("F_x", "F_y", "M_z")


@dataclass(frozen=True, eq=False, init=False)
class StateEquations:
    """x_dot = f(x, u) of a model (one robot or N robots of one structure), made by :func:`state_equations`
    (not constructed directly). Immutable.

    Attributes
    ----------
    name : str
        What the model is ("a rigid body", "a wheeled robot of fixed geometry ...").
    states : tuple of str
        The names of x's entries (n of them), e.g. ``("x", "y", "psi", "u", "v", "r")``.
    inputs : tuple of str
        The names of u's entries (m of them): ``"F_x", "F_y", "M_z"`` for tau, ``"NAME[entry]"`` for
        the entries of any other input, by the model's names for them (``"wheel_torques[left]"``: a
        preset's wheels, a URDF robot's joints; :attr:`Dynamics.labels
        <wmrdyn.engine.protocol.Dynamics.labels>`), else numbered (``"steering_rates[0]"``).
    groups : tuple of (str, int)
        The inputs as :func:`wmrdyn.simulate` takes them, (name, size), in the order of u.
    initial : tuple of (str, int)
        The initial values besides ``pose`` and ``velocity`` that :meth:`state` takes (``steering``,
        ``wheel_rates``).
    batch_shape : tuple of int
        ``()`` for one robot, ``(N,)`` for a batch of N robots.
    derived : str
        How f was generated: ``"newton-euler"`` (the rigid body's derivation) or ``"traced"`` (the
        model's own scalar rate run on SymPy symbols).
    """

    name: str
    states: tuple
    inputs: tuple
    groups: tuple
    initial: tuple
    batch_shape: tuple
    derived: str
    _dynamics: Dynamics = field(repr=False)
    _code: _codegen.GeneratedEquations = field(repr=False)
    _P: np.ndarray = field(repr=False)  # the generated code's parameters, batch_shape + (p,)
    _model_P: np.ndarray = field(repr=False)  # the model's own parameter rows, batch_shape + (p_model,)
    _keep: tuple = field(repr=False)  # the Dynamics' state entries kept in x

    @property
    def n(self) -> int:
        """The number of states."""
        return len(self.states)

    @property
    def m(self) -> int:
        """The number of inputs."""
        return len(self.inputs)

    @property
    def heading(self) -> int:
        """The index of psi in x (-1 if the model has no heading)."""
        return self._keep.index(self._dynamics.heading) if self._dynamics.heading in self._keep else -1

    @property
    def source(self) -> str:
        """The Python source of the generated f(x, u) (``def rate(P, x, u)``), then of its Jacobian."""
        return self._code.rate_source + "\n\n" + self._code.jacobian_source

    def input_slice(self, name: str) -> slice:
        """The columns of u (and of B) that hold the input ``name`` (``"tau"``, ``"wheel_torques"``, ...).

        Parameters
        ----------
        name : str
            One of the names of ``groups``.
        """
        at = 0
        for group, size in self.groups:
            if group == name:
                return slice(at, at + size)
            at += size
        raise ValueError(f"name: {self.name} takes the inputs {[g for g, _ in self.groups]}, got {check._show(name)}")

    # -- x and u from what simulate takes ----------------------------------------------------------------

    def state(self, pose=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), **initial) -> np.ndarray:
        """x, shape (..., n), from the pose and body velocity (and the model's other initial values).

        Built by the model's own ``start``, as :func:`wmrdyn.simulate` builds its initial state, so
        that an inadmissible velocity (one that violates a wheel's constraints) is refused the same way.

        Parameters
        ----------
        pose : array_like, shape (..., 3)
            eta = (x [m], y [m], psi [rad]) of B in I.
        velocity : array_like, shape (..., 3)
            xi = (u [m/s], v [m/s], r [rad/s]) in B axes.
        **initial
            The values of ``initial`` by name, each shape (..., size): ``steering`` [rad] (the steering
            states), ``wheel_rates`` [rad/s] (on a tyre law; default free rolling at ``velocity``).
        """
        sizes = dict(self.initial)
        for name in initial:
            if name not in sizes:
                raise _refusal(self, name, initial[name])
        values = {"pose": check.vector("pose", pose, 3), "velocity": check.vector("velocity", velocity, 3)}
        for name, value in initial.items():
            if value is not None:
                values[name] = check.vector(name, value, sizes[name])
        batch = _broadcast(values)
        flat = {k: np.broadcast_to(v, batch + v.shape[-1:]).reshape((-1, v.shape[-1]) if batch else v.shape[-1:])
                for k, v in values.items()}  # fmt: skip
        y = np.asarray(self._dynamics.start(flat), dtype=float)
        y = y.reshape(batch + (self._dynamics.size,)) if batch else y.reshape(self._dynamics.size)
        return np.ascontiguousarray(y[..., list(self._keep)])

    def input(self, **inputs) -> np.ndarray:
        """u, shape (..., m), from the inputs by name (each as :func:`wmrdyn.simulate` takes a constant).

        Parameters
        ----------
        **inputs
            ``tau`` = (F_x [N], F_y [N], M_z [N m]) in B, ``wheel_torques`` [N m], ``steering_rates``
            [rad/s]: each shape (..., size); a missing one is 0.
        """
        sizes = dict(self.groups)
        for name in inputs:
            if name not in sizes:
                raise _refusal(self, name, inputs[name])
        values = {name: check.vector(name, value, sizes[name]) for name, value in inputs.items() if value is not None}
        batch = _broadcast(values)
        parts = [np.broadcast_to(values[name], batch + (size,)) if name in values else np.zeros(batch + (size,))
                 for name, size in self.groups]  # fmt: skip
        return np.concatenate(parts, axis=-1) if parts else np.zeros(batch + (0,))

    def observe(self, x):
        """(eta, xi): the pose (x [m], y [m], psi [rad]) of B in I and the body velocity (u [m/s],
        v [m/s], r [rad/s]) in B, each shape (..., 3), of the states x (the model's ``observe``).

        Parameters
        ----------
        x : array_like, shape (..., n)
            States.
        """
        x = check.vector("x", x, self.n)
        dyn = self._dynamics
        y = self._padded(x)
        P = _columns(self._model_P)
        c, s = (np.cos(y[dyn.heading]), np.sin(y[dyn.heading])) if dyn.heading >= 0 else (0.0, 0.0)
        out = dyn.observe(dyn.layout, P, y, c, s)
        shape = np.broadcast_shapes(x.shape[:-1], self.batch_shape)
        o = [np.broadcast_to(np.asarray(v, dtype=float), shape) for v in out]
        return np.stack(o[:3], axis=-1), np.stack(o[3:6], axis=-1)

    # -- f, A, B ------------------------------------------------------------------------------------------

    def rate(self, x, u) -> np.ndarray:
        """f(x, u), shape (..., n): the generated code of the state equations.

        Parameters
        ----------
        x : array_like, shape (..., n)
            States (see ``states``).
        u : array_like, shape (..., m)
            Inputs (see ``inputs``).
        """
        x, u, shape = self._arguments(x, u)
        with np.errstate(all="ignore"):  # the branch a max or min does not select may overflow
            out = self._code.rate(_columns(self._P), _columns(x), _columns(u))
        return _finite("f(x, u)", np.stack([np.broadcast_to(np.asarray(v, float), shape) for v in out], axis=-1), self)

    def jacobians(self, x, u):
        """(A, B) = (df/dx, df/du) at (x, u), shapes (..., n, n) and (..., n, m): the generated code.

        Parameters
        ----------
        x : array_like, shape (..., n)
            States (see ``states``).
        u : array_like, shape (..., m)
            Inputs (see ``inputs``).
        """
        x, u, shape = self._arguments(x, u)
        with np.errstate(all="ignore"):
            values = self._code.jacobian(_columns(self._P), _columns(x), _columns(u))
        A = np.zeros(shape + (self.n, self.n))
        B = np.zeros(shape + (self.n, self.m))
        entries = self._code.A_entries + self._code.B_entries
        nA = len(self._code.A_entries)
        for k, ((i, j), v) in enumerate(zip(entries, values)):
            (A if k < nA else B)[..., i, j] = v
        return _finite("A", A, self), _finite("B", B, self)

    def model_rate(self, x, u) -> np.ndarray:
        """f(x, u), shape (..., n), by the model's own arithmetic (its ``rate``, the engine's NumPy path).

        Parameters
        ----------
        x : array_like, shape (..., n)
            States (see ``states``).
        u : array_like, shape (..., m)
            Inputs (see ``inputs``).
        """
        x, u, shape = self._arguments(x, u)
        dyn = self._dynamics
        with np.errstate(all="ignore"):
            out = _model_rate(dyn, _columns(self._model_P), self._padded(x), _columns(u))
        return np.stack([np.broadcast_to(np.asarray(out[i], float), shape) for i in self._keep], axis=-1)

    # -- helpers ---------------------------------------------------------------------------------------

    @classmethod
    def _make(cls, **fields) -> "StateEquations":
        eq = cls.__new__(cls)
        for name, value in fields.items():
            object.__setattr__(eq, name, value)
        return eq

    def _arguments(self, x, u):
        x = check.vector("x", x, self.n)
        u = check.vector("u", u, self.m) if self.m else np.zeros(x.shape[:-1] + (0,))
        try:
            shape = np.broadcast_shapes(x.shape[:-1], u.shape[:-1], self.batch_shape)
        except ValueError:
            raise ValueError(
                f"x, u: batch shapes {x.shape[:-1]} and {u.shape[:-1]} do not broadcast with the model's {self.batch_shape}"
            ) from None
        return x, u, shape

    def _padded(self, x):
        y = [0.0] * self._dynamics.size
        for j, i in enumerate(self._keep):
            y[i] = x[..., j]
        return tuple(y)


def _model_rate(dyn: Dynamics, P, y, u):
    """The model's y_dot (every entry) from its own functions: ``project``, ``rate``, ``aux_rate``."""
    Z = dyn.layout
    if dyn.project is not None:
        u = tuple(dyn.project(Z, P, tuple(u)))
    du = tuple(0.0 * np.asarray(a) for a in u)
    c, s = (np.cos(y[dyn.heading]), np.sin(y[dyn.heading])) if dyn.heading >= 0 else (0.0, 0.0)
    out = tuple(dyn.rate(Z, P, y, u, du, c, s))
    return out + tuple(dyn.aux_rate(Z, P, y, u, du, c, s, i) for i in range(dyn.core, dyn.size))


def _columns(a):
    return tuple(a[..., j] for j in range(a.shape[-1]))


def _broadcast(values: dict) -> tuple:
    try:
        return np.broadcast_shapes(*(v.shape[:-1] for v in values.values()))
    except ValueError:
        shapes = ", ".join(f"{k} {v.shape}" for k, v in values.items())
        raise ValueError(f"{', '.join(values)}: batch shapes do not broadcast ({shapes})") from None


def _finite(what, arr, eq):
    if not np.all(np.isfinite(arr)):
        raise FloatingPointError(f"{what} of {eq.name} is not finite (inf or nan) at the given state and input")
    return arr


def _refusal(eq, name, value) -> Exception:
    explain = eq._dynamics.options.get("refuse")
    if explain is not None:
        return explain(name, value)
    takes = [n for n, _ in eq.groups] + [n for n, _ in eq.initial]
    return TypeError(f"{name}: {eq.name} takes no {name} (it takes {', '.join(['pose', 'velocity'] + takes)})")


# -- building ---------------------------------------------------------------------------------------------

_EQUATIONS: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def state_equations(model) -> StateEquations:
    """The state equations x_dot = f(x, u) of ``model``, with their generated Jacobians (see the module).

    Parameters
    ----------
    model : RigidBody, WheeledRobot or a model
        One robot, or N robots of one structure (parameters of shape (N,)). Any object with a
        ``dynamics`` method (the model protocol, :mod:`wmrdyn.engine.protocol`) whose rate is
        branch-free scalar arithmetic.

    Returns
    -------
    StateEquations
        Kept per model object for the library's (immutable) models.

    Raises
    ------
    NotImplementedError
        For a model whose rate cannot be traced (it is not scalar arithmetic), naming the model.
    TypeError
        For an object that is not a model.
    """
    cacheable = getattr(type(model), "__module__", "").startswith("wmrdyn.")
    if cacheable:
        try:
            found = _EQUATIONS.get(model)
        except TypeError:
            found, cacheable = None, False
        if found is not None:
            return found
    dyn = describe(model)
    eq = _rigid_body(model) if dyn.chassis is model else _traced(model, dyn)  # a body that is its own chassis: a rigid body
    if cacheable:
        _EQUATIONS[model] = eq
    return eq


def _input_names(groups, labels=None) -> tuple:
    """u's names: F_x, F_y, M_z for tau, ``NAME[entry]`` for the others, by the model's names for them
    (``Dynamics.labels``: ``wheel_torques[left]``) or numbered (``wheel_torques[0]``)."""
    names = []
    for name, size in groups:
        entries = (labels or {}).get(name)
        entries = entries if entries is not None and len(entries) == size else range(size)
        names += list(_TAU_NAMES) if (name, size) == ("tau", 3) else [f"{name}[{j}]" for j in entries]
    return tuple(names)


def _rows(P: np.ndarray) -> np.ndarray:
    """A model's parameter rows (N or 1, p) as batch_shape + (p,): one row is one robot, shape (p,)."""
    P = np.asarray(P, dtype=float)
    return P[0] if P.shape[0] == 1 else P


def _rigid_body(body) -> StateEquations:
    dyn = describe(body, "body")
    code = _codegen.generated(("rigid body", "newton-euler"), _derived_rigid_body)
    m, I, xb, yb = np.broadcast_arrays(*(np.asarray(a, dtype=float) for a in (body.mass, body.inertia, body.x_bc, body.y_bc)))
    P = np.stack([m, I, xb, yb], axis=-1)
    model_P = _rows(dyn.parameters())
    if P.shape[:-1] != model_P.shape[:-1]:
        P = P.reshape(model_P.shape[:-1] + (4,))
    return StateEquations._make(
        name="a rigid body", states=dyn.state, inputs=_input_names(dyn.inputs, dyn.labels), groups=dyn.inputs, initial=dyn.initial,
        batch_shape=P.shape[:-1], derived="newton-euler", _dynamics=dyn, _code=code, _P=P, _model_P=model_P,
        _keep=tuple(range(6)),
    )  # fmt: skip


def _derived_rigid_body() -> _codegen.GeneratedEquations:
    """f of the rigid body from the Newton-Euler derivation: eta_dot = J(psi) xi, xi_dot = D^-1 (tau - n(xi))."""
    import sympy as sp

    from ..symbolic import newton_euler

    eom = newton_euler()
    sym = eom.symbols
    pose, xi, tau = sp.Matrix(sym.pose), sp.Matrix(sym.velocity), sp.Matrix(sym.force)
    psi = pose[2]
    J = sp.Matrix([[sp.cos(psi), -sp.sin(psi), 0], [sp.sin(psi), sp.cos(psi), 0], [0, 0, 1]])
    # eta_dot = J(psi) xi;   D xi_dot = tau - n(xi), solved in closed form
    xi_dot = eom.D.LUsolve(tau - eom.n).applyfunc(sp.cancel)
    f = list(J * xi) + list(xi_dot)
    P = sp.symbols("P_0:4", real=True)
    x = sp.symbols("x_0:6", real=True)
    u = sp.symbols("u_0:3", real=True)
    rename = dict(zip(tuple(sym.parameters) + tuple(sym.pose) + tuple(sym.velocity) + tuple(sym.force), P + x + u))
    f = [sp.sympify(e).xreplace(rename) for e in f]
    defs, reduced = sp.cse(f, symbols=sp.numbered_symbols("c", real=True))
    return _codegen.build(defs, reduced, P, x, u, name="the rigid body (Newton-Euler)")


def _kept_states(dyn: Dynamics) -> tuple:
    """The Dynamics' state entries that are states: all but those its ``state_kinds`` call ``"unused"`` (a
    fixed layout's padding mobility coordinates, which stay 0)."""
    return tuple(i for i in range(dyn.size) if not dyn.state_kinds or dyn.state_kinds[i] != "unused")


def _traced(model, dyn: Dynamics) -> StateEquations:
    from ._trace import Untraceable, trace_rate

    keep = _kept_states(dyn)
    model_P = _rows(dyn.parameters())
    # a selector of P (a tyre law's kind) is traced as its value: the equations are per value
    selectors = {int(q): float(model_P.reshape(-1, model_P.shape[-1])[0, q]) for q in dyn.options.get("selectors", ())}
    key = ("traced", dyn.rate, dyn.aux_rate, dyn.project, tuple(dyn.layout), dyn.size, dyn.core, dyn.heading,
           dyn.parameter_shape[1], tuple(dyn.inputs), keep, tuple(sorted(selectors.items())))  # fmt: skip

    def make():
        try:
            tape, f, P, x, u = trace_rate(dyn, keep, selectors)
        except Untraceable as exc:
            raise NotImplementedError(
                f"model: the rate of {type(model).__name__} ({dyn.name}) cannot be traced into SymPy: {exc}; "
                "wmrdyn.control needs a rate written as branch-free scalar arithmetic (wmrdyn.engine.protocol)"
            ) from None
        return _codegen.build(tape.defs, f, P, x, u, name=dyn.name, operations=len(tape.defs))

    code = _codegen.generated(key, make)
    return StateEquations._make(
        name=dyn.name, states=tuple(dyn.state[i] for i in keep), inputs=_input_names(dyn.inputs, dyn.labels), groups=dyn.inputs,
        initial=dyn.initial, batch_shape=model_P.shape[:-1], derived="traced", _dynamics=dyn, _code=code, _P=model_P,
        _model_P=model_P, _keep=keep,
    )  # fmt: skip
