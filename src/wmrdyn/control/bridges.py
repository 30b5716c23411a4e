"""Bridges to the controls ecosystem: a model as a python-control ``NonlinearIOSystem`` and as a CasADi ``Function``.

- :func:`to_nlsys`: python-control's nonlinear I/O system (Fuller et al. 2021) with the model's named
  states, inputs, outputs (the full state by default) and parameters; its update function is the
  model's own numeric rate (the arithmetic the engine runs, on Python floats), so that python-control's
  ``linearize``, ``input_output_response``, ``interconnect`` and optimal-control tools run the model
  as :func:`wmrdyn.simulate` does.
- :func:`to_casadi`: a CasADi ``Function`` ``f(x, u) -> x_dot`` (Andersson et al. 2019) of the state
  equations, printed from the SymPy expressions of :mod:`wmrdyn.control.state_space` onto CasADi's SX
  operations (a max or an abs of a tyre law becomes ``if_else``), for CasADi's integrators, its
  automatic differentiation and the optimal-control tools built on it (acados, do-mpc).

Both need the optional dependencies of ``wmrdyn[control]`` (python-control and CasADi), imported
when called; ``import wmrdyn`` does not need them.

References: S. Fuller, B. Greiner, J. Moore, R. Murray, R. van Paassen, R. Yorke, "The Python Control
Systems Library (python-control)", 60th IEEE Conference on Decision and Control (2021); J. A. E.
Andersson, J. Gillis, G. Horn, J. B. Rawlings, M. Diehl, "CasADi: a software framework for nonlinear
optimization and optimal control", Mathematical Programming Computation 11 (2019) 1-36.
"""

from __future__ import annotations

import math

import numpy as np

from .. import _validate as check
from ..engine.simulate import describe
from ..model.body import RigidBody
from .state_space import StateEquations, state_equations

__all__ = ["to_nlsys", "to_casadi", "parameters"]

_OUTPUTS = ("state", "pose_velocity")


def _require(module: str, what: str):
    import importlib

    try:
        return importlib.import_module(module)
    except ImportError:
        raise ImportError(f"{what} needs {module} (python -m pip install 'wmrdyn[control]')") from None


def _one_robot(eq: StateEquations, what: str) -> None:
    if eq.batch_shape:
        raise ValueError(f"model: {what} takes one robot (parameters of shape ()), got a batch of shape {eq.batch_shape}")


def parameters(model) -> dict:
    """The named parameters of ``model`` that :func:`to_nlsys` exposes, with their values.

    A RigidBody: ``m`` [kg], ``I_cz`` [kg m^2], ``x_bc``, ``y_bc`` [m]. A WheeledRobot: the same of its
    chassis (the robot is rebuilt on a changed chassis: the composite body, the wheel-spin inertia
    in the mobility coordinates, the normal loads all follow). So any model whose description states
    its chassis (``Dynamics.chassis``, :mod:`wmrdyn.engine.protocol`) and that can be rebuilt on
    another (``model.with_chassis(chassis)``). Any other model: its parameter row, ``P[0]``, ``P[1]``, ...

    Parameters
    ----------
    model : RigidBody, WheeledRobot or a model
        One robot.
    """
    body = _chassis(model)
    if body is not None:
        if body.batch_shape:
            raise ValueError(f"model: expected one robot (parameters of shape ()), got a batch of shape {body.batch_shape}")
        return {"m": float(body.mass), "I_cz": float(body.inertia), "x_bc": float(body.x_bc), "y_bc": float(body.y_bc)}
    P = np.asarray(describe(model).parameters(), dtype=float)
    if P.shape[0] != 1:
        raise ValueError(f"model: expected one robot (one parameter row), got {P.shape[0]}")
    return {f"P[{j}]": float(v) for j, v in enumerate(P[0])}


def _chassis(model):
    """The chassis of the model's description, where a changed chassis can be followed: the model is its
    own chassis (a rigid body), or it has ``with_chassis``; else None."""
    body = describe(model).chassis
    if body is None or (body is not model and not callable(getattr(model, "with_chassis", None))):
        return None
    return body


def _parameter_map(model):
    """values of :func:`parameters` (a tuple, in its order) -> the model's parameter row (a tuple of floats)."""
    body = _chassis(model)
    if body is model:  # a rigid body: its row (m, 1/m, 1/I_cz, x_bc, y_bc, I_cz) directly

        def row(v):
            m, I, xb, yb = v
            check.positive("m", m)
            check.positive("I_cz", I)
            return (m, 1.0 / m, 1.0 / I, xb, yb, I)

        return row
    if body is not None:  # rebuilt on the changed chassis

        def row(v):
            m, I, xb, yb = v
            try:
                chassis = RigidBody(m, I, (xb, yb))
            except ValueError as exc:  # name the parameter as to_nlsys does
                raise ValueError(str(exc).replace("mass:", "m:").replace("inertia:", "I_cz:").replace("centroid:", "x_bc, y_bc:")) from None
            P = np.asarray(describe(model.with_chassis(chassis)).parameters(), dtype=float)
            return tuple(P[0].tolist())

        return row
    return lambda v: tuple(float(a) for a in v)


def _float_rate(dyn, keep):
    """y_dot[keep] of the model's own functions on Python floats (one robot): P a tuple, x and u sequences."""
    size, heading, Z = dyn.size, dyn.heading, dyn.layout

    def rate(P, x, u):
        y = [0.0] * size
        for j, i in enumerate(keep):
            y[i] = x[j]
        y = tuple(y)
        uu = tuple(dyn.project(Z, P, tuple(u))) if dyn.project is not None else tuple(u)
        du = (0.0,) * len(uu)
        c, s = (math.cos(y[heading]), math.sin(y[heading])) if heading >= 0 else (0.0, 0.0)
        out = tuple(dyn.rate(Z, P, y, uu, du, c, s))
        out += tuple(dyn.aux_rate(Z, P, y, uu, du, c, s, i) for i in range(dyn.core, size))
        return np.array([out[i] for i in keep], dtype=float)

    return rate


def to_nlsys(model, *, outputs="state", name=None):
    """``model`` as a python-control ``NonlinearIOSystem``: x_dot = f(x, u) by the model's own numeric rate.

    States, inputs and parameters are named as :func:`~wmrdyn.control.state_space.state_equations` and
    :func:`parameters` name them; ``updfcn(t, x, u, params)`` evaluates the model's ``rate`` (the
    arithmetic :func:`wmrdyn.simulate` integrates) on Python floats, with the model rebuilt when
    ``params`` change its chassis (kept for the last values).

    Parameters
    ----------
    model : RigidBody, WheeledRobot or a model
        One robot.
    outputs : {"state", "pose_velocity"}
        What the system outputs: the full state (default; the outputs are named as the states), or
        the pose and body velocity (x, y, psi, u, v, r) of the model's ``observe`` (for a fixed layout,
        xi = S z rather than the mobility coordinates z).
    name : str, optional
        The system's name in python-control, a non-empty string (default: python-control's).

    Returns
    -------
    control.NonlinearIOSystem
        With ``params`` the model's named parameters.

    Raises
    ------
    ImportError
        Without python-control (``pip install wmrdyn[control]``).
    """
    ct = _require("control", "wmrdyn.control.to_nlsys")
    if name is not None and not isinstance(name, str):
        raise TypeError(
            f"name: expected a string (the system's name in python-control) or None, got {check._show(name)} ({type(name).__name__})"
        )
    if name is not None and not name.strip():
        raise ValueError(f"name: expected a non-empty name, got {name!r}")
    if not isinstance(outputs, str) or outputs not in _OUTPUTS:
        raise ValueError(f"outputs: expected one of {list(_OUTPUTS)}, got {check._show(outputs)}")
    eq = state_equations(model)
    _one_robot(eq, "to_nlsys")
    dyn, keep = eq._dynamics, eq._keep
    defaults = parameters(model)
    names = tuple(defaults)
    to_row = _parameter_map(model)
    rate = _float_rate(dyn, keep)
    last = {}

    def row(params):
        values = tuple(float(params.get(k, defaults[k])) if params else defaults[k] for k in names)
        if last.get("values") != values:
            last["values"], last["row"] = values, to_row(values)
        return last["row"]

    def updfcn(t, x, u, params):
        return rate(row(params), np.asarray(x, dtype=float).reshape(-1).tolist(), np.asarray(u, dtype=float).reshape(-1).tolist())

    outfcn, out_names = None, eq.states
    if outputs == "pose_velocity":
        size, heading, Z = dyn.size, dyn.heading, dyn.layout

        def outfcn(t, x, u, params):
            y = [0.0] * size
            for j, i in enumerate(keep):
                y[i] = float(x[j])
            c, s = (math.cos(y[heading]), math.sin(y[heading])) if heading >= 0 else (0.0, 0.0)
            return np.array(dyn.observe(Z, row(params), tuple(y), c, s)[:6], dtype=float)

        out_names = ("x", "y", "psi", "u", "v", "r")
    kwargs = {} if name is None else {"name": name}
    return ct.nlsys(updfcn, outfcn, states=list(eq.states), inputs=list(eq.inputs), outputs=list(out_names),
                    params=dict(defaults), **kwargs)  # fmt: skip


def to_casadi(model, *, name="f"):
    """A CasADi ``Function`` ``name(x, u) -> x_dot`` of ``model``'s state equations, in CasADi's SX.

    Printed from the SymPy expressions of :mod:`wmrdyn.control.state_space` (the rigid body's
    derivation, or the model's rate traced): the same f as :func:`~wmrdyn.control.linearize`
    differentiates, equal to the model's numeric rate to rounding. Inputs ``x`` (n) and ``u`` (m), in
    the order of ``state_equations(model).states`` and ``.inputs``; output ``x_dot`` (n).

    Parameters
    ----------
    model : RigidBody, WheeledRobot or a model
        One robot (its parameters enter as constants).
    name : str
        The Function's name (default ``"f"``).

    Returns
    -------
    casadi.Function

    Raises
    ------
    ImportError
        Without CasADi (``pip install wmrdyn[control]``).
    NotImplementedError
        For a model whose rate cannot be traced.
    """
    casadi = _require("casadi", "wmrdyn.control.to_casadi")
    if not isinstance(name, str) or not name.isidentifier():
        raise ValueError(f"name: expected an identifier, got {check._show(name)}")
    eq = state_equations(model)
    _one_robot(eq, "to_casadi")
    x = casadi.SX.sym("x", eq.n)
    u = casadi.SX.sym("u", eq.m)
    P = tuple(float(v) for v in np.asarray(eq._P).reshape(-1))
    out = eq._code.rate(P, [x[i] for i in range(eq.n)], [u[j] for j in range(eq.m)], backend="casadi")
    x_dot = casadi.vertcat(*[casadi.SX(v) if not isinstance(v, casadi.SX) else v for v in out])
    return casadi.Function(name, [x, u], [x_dot], ["x", "u"], ["x_dot"])
