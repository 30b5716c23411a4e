"""Time integrators: small, swappable solvers for y_dot = f(t, y).

Each solver says its order and its step, nothing else. ``integrate(f, t, y0)`` returns the
solution sampled at every time of the grid ``t``; fixed-step solvers step from one grid time to the
next, the adaptive one steps freely and interpolates onto the grid.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, ClassVar

import numpy as np

from .. import _validate as check

__all__ = ["Integrator", "FixedStep", "Euler", "RK4", "ROS2", "RK45", "Radau", "INTEGRATORS", "get_integrator"]

VectorField = Callable[[float, np.ndarray], np.ndarray]


class Integrator:
    """Base class: ``integrate(f, t, y0, on_step=None) -> Y`` with ``Y.shape == (len(t),) + y0.shape``."""

    name: ClassVar[str]
    order: ClassVar[int]

    def integrate(self, f: VectorField, t: np.ndarray, y0: np.ndarray, on_step=None) -> np.ndarray:
        """Solve y_dot = f(t, y), y(t[0]) = y0, and return y at every time of ``t``.

        Parameters
        ----------
        f : callable
            The vector field ``f(t, y) -> y_dot`` (same shape as ``y``).
        t : ndarray, shape (T,)
            Increasing output times [s]; the first is the initial time.
        y0 : ndarray
            The initial state.
        on_step : callable, optional
            Called as ``on_step(k)`` when the solution has reached ``t[k]`` (for progress bars).

        Returns
        -------
        ndarray, shape ``(T,) + y0.shape``
        """
        raise NotImplementedError


class FixedStep(Integrator):
    """A one-step method with a fixed step: subclasses define ``step(f, t, y, h)``."""

    def step(self, f: VectorField, t: float, y: np.ndarray, h: float) -> np.ndarray:
        """One step: the state at ``t + h`` from the state ``y`` at ``t``.

        Parameters
        ----------
        f : callable
            The vector field ``f(t, y) -> y_dot``.
        t : float
            Time at the start of the step [s].
        y : ndarray
            State at ``t``.
        h : float
            Step length [s].
        """
        raise NotImplementedError

    def integrate(self, f, t, y0, on_step=None):
        Y = np.empty((len(t),) + np.shape(y0))
        Y[0] = y0
        for k in range(len(t) - 1):
            Y[k + 1] = self.step(f, t[k], Y[k], t[k + 1] - t[k])
            if on_step is not None:
                on_step(k + 1)
        return Y


@dataclass(frozen=True)
class Euler(FixedStep):
    """Explicit Euler, order 1, one stage: y+ = y + h f(t, y)."""

    name: ClassVar[str] = "euler"
    order: ClassVar[int] = 1

    def step(self, f, t, y, h):
        # y+ = y + h f(t, y)
        return y + h * f(t, y)


@dataclass(frozen=True)
class RK4(FixedStep):
    """The classical Runge-Kutta method, order 4, four stages."""

    name: ClassVar[str] = "rk4"
    order: ClassVar[int] = 4

    def step(self, f, t, y, h):
        k1 = f(t, y)
        k2 = f(t + 0.5 * h, y + 0.5 * h * k1)
        k3 = f(t + 0.5 * h, y + 0.5 * h * k2)
        k4 = f(t + h, y + h * k3)
        return y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


ROS2_GAMMA = 1.0 + 1.0 / np.sqrt(2.0)
"""gamma of ROS2: 1 + 1/sqrt(2), which makes the method L-stable."""

ROS2_EPS = 1.4901161193847656e-08
"""The relative increment of the Jacobian's forward differences: sqrt of the float64 epsilon."""

ROS2_REFRESH = 10
"""How often the kernels' ROS2 forms its Jacobian anew: at the steps k with k % ROS2_REFRESH == 0 of a
run, the factors of W = I - gamma h J carried over the steps between (ROS2 is a W-method: of order 2
for any W, Verwer et al. 1999; docs/slip.md has the accuracy and the cost)."""


@dataclass(frozen=True)
class ROS2(FixedStep):
    """The linearly implicit Rosenbrock method ROS2 (Verwer, Spee, Blom and Hundsdorfer 1999), order 2,
    two stages, one Jacobian and one LU factorization per step, L-stable: for stiff models (wheels on
    stiff tyres) at a step far longer than an explicit method's stable step.

        (I - gamma h W) k1 = f(t, y) + gamma h f_t
        (I - gamma h W) k2 = f(t + h, y + h k1) - 2 k1 - gamma h f_t
        y+ = y + h (3/2 k1 + 1/2 k2),   gamma = 1 + 1/sqrt(2)

    (the autonomous form on (y, t), whose Jacobian has the column f_t = df/dt). ROS2 is a W-method: it
    is of order 2 whatever the matrix W, and stable when W holds the stiff part of the Jacobian df/dy;
    f_t keeps the order of a stiff component driven by a time-dependent force (without it, the
    Prothero-Robinson equation loses an order). Here W = df/dy and f_t by forward differences
    (increments sqrt(eps) max(1, |y_q|) and sqrt(eps) max(1, |t|)).
    The engine's fused step (``method="ros2"``) forms W only on the states a model marks stiff
    (``Dynamics.options["stiff"]``, every state by default), only at every :data:`ROS2_REFRESH`-th
    step, and solves with its pivoted LU's factors until the next; this integrator forms W at every step.
    """

    name: ClassVar[str] = "ros2"
    order: ClassVar[int] = 2

    def step(self, f, t, y, h):
        k1 = f(t, y)
        n = y.size
        W = np.empty((n, n))
        flat = y.reshape(-1)
        for q in range(n):
            yq = flat.copy()
            e = ROS2_EPS * max(1.0, abs(flat[q]))
            yq[q] += e
            e = yq[q] - flat[q]
            W[:, q] = (f(t, yq.reshape(y.shape)).reshape(-1) - k1.reshape(-1)) / e
        e = ROS2_EPS * max(1.0, abs(t))
        e = (t + e) - t
        ft = ROS2_GAMMA * h * (f(t + e, y).reshape(-1) - k1.reshape(-1)) / e  # gamma h df/dt
        M = np.eye(n) - ROS2_GAMMA * h * W
        a = np.linalg.solve(M, k1.reshape(-1) + ft)
        b = np.linalg.solve(M, f(t + h, y + h * a.reshape(y.shape)).reshape(-1) - 2.0 * a - ft)
        return y + h * (1.5 * a + 0.5 * b).reshape(y.shape)


@dataclass(frozen=True)
class RK45(Integrator):
    """Adaptive Dormand-Prince 5(4) through SciPy's ``solve_ivp``, sampled on the grid by its dense output.

    Parameters
    ----------
    rtol, atol : float
        Relative and absolute tolerances of the local error.

    Notes
    -----
    A run that needs more than 1000 evaluations of f per output interval it has reached (after a
    start-up allowance of 10^4) stops with a ``RuntimeError`` that says where: the problem is then too
    stiff for an explicit method, which would otherwise run for hours.
    """

    rtol: float = 1e-9
    atol: float = 1e-12
    name: ClassVar[str] = "rk45"
    order: ClassVar[int] = 5
    # the most evaluations of f per output interval reached (plus a start-up allowance): past that the
    # problem is too stiff for an explicit method (it would run for hours) and the run stops
    max_evaluations_per_sample: ClassVar[int] = 1000
    scipy_method: ClassVar[str] = "RK45"

    def integrate(self, f, t, y0, on_step=None):
        from scipy.integrate import solve_ivp

        shape = np.shape(y0)
        t_end = t[-1]
        reached = [float(t[0])]  # the latest time the solver evaluated f at
        blew_up = []  # the first time f was not finite
        calls = [0]
        allowance = self.max_evaluations_per_sample

        def budget() -> int:  # evaluations allowed so far, by the output intervals reached
            return allowance * (int(np.searchsorted(t, reached[0])) + 10)

        def rhs(tt, yy):
            if on_step is not None:
                on_step(int(np.searchsorted(t, tt)))
            reached[0] = max(reached[0], float(tt))
            calls[0] += 1
            if calls[0] % 1000 == 0 and calls[0] > budget():
                raise _TooStiff(reached[0], calls[0])
            out = np.ravel(f(tt, yy.reshape(shape)))
            if not blew_up and not np.all(np.isfinite(out)):
                blew_up.append(float(tt))
            return out

        with np.errstate(all="ignore"):  # a failure is reported below, in one message
            try:
                sol = solve_ivp(rhs, (t[0], t_end), np.ravel(y0), method=self.scipy_method, t_eval=t, rtol=self.rtol, atol=self.atol)
            except _TooStiff as stop:
                raise RuntimeError(
                    f"{self.name} stopped at t = {stop.args[0]:.6g} s of {float(t_end):.6g} s after {stop.args[1]} evaluations "
                    f"(more than {allowance} per output interval): the problem is too stiff for an explicit adaptive "
                    "method at these tolerances; use method = 'radau', rk4 with a small dt, or looser rtol and atol"
                ) from None
        if not sol.success or np.size(sol.t) != len(t):
            if blew_up:
                raise FloatingPointError(
                    f"the simulation diverged: {self.name} met a non-finite state rate at t = {blew_up[0]:.6g} s "
                    f"and stopped ({sol.message})"
                )
            raise RuntimeError(f"{self.name} failed at t = {reached[0]:.6g} s: {sol.message}")
        return sol.y.T.reshape((len(t),) + shape)


@dataclass(frozen=True)
class Radau(RK45):
    """Implicit Radau IIA of order 5 through SciPy's ``solve_ivp`` (its Jacobian by finite differences),
    sampled on the grid by its dense output: for stiff models, such as wheels on stiff tyres
    (:mod:`wmrdyn.wheeled.slip_dynamics`), whose fastest time constants are far below the output step.

    Parameters
    ----------
    rtol, atol : float
        Relative and absolute tolerances of the local error.

    Notes
    -----
    It runs on the model's NumPy arithmetic, one robot (``wmrdyn.simulate``). A run that needs more
    than 1000 evaluations of f per output interval stops with a ``RuntimeError``, as for ``rk45``.
    """

    rtol: float = 1e-8
    atol: float = 1e-10
    name: ClassVar[str] = "radau"
    order: ClassVar[int] = 5
    scipy_method: ClassVar[str] = "Radau"


class _TooStiff(Exception):
    """Raised inside SciPy's loop when RK45 has used its budget of evaluations."""


INTEGRATORS: dict[str, type[Integrator]] = {cls.name: cls for cls in (Euler, RK4, ROS2, RK45, Radau)}


def get_integrator(method: str | Integrator, **options) -> Integrator:
    """The integrator called ``method`` (``"euler"``, ``"rk4"``, ``"ros2"``, ``"rk45"``, ``"radau"``), built with ``options``.

    An :class:`Integrator` instance is returned as it is. Only ``rk45`` and ``radau`` take options
    (rtol, atol); ``None`` values are ignored.
    """
    if isinstance(method, Integrator):
        return method
    try:
        cls = INTEGRATORS[method]
    except (KeyError, TypeError):
        raise ValueError(f"method: expected one of {sorted(INTEGRATORS)}, got {check._show(method)}") from None
    options = {k: v for k, v in options.items() if v is not None}
    if not issubclass(cls, RK45) and options:
        raise ValueError(f"method {method!r} takes no options, got {sorted(options)}")
    for key, value in options.items():
        arr = check.positive(key, value)
        if arr.ndim != 0:
            raise ValueError(f"{key}: expected one number > 0, got shape {arr.shape}")
        if key == "rtol" and arr < _SMALLEST_RTOL:  # SciPy's solvers would warn and raise it to this
            raise ValueError(
                f"rtol: expected a value >= {_SMALLEST_RTOL:.3g} (100 machine epsilons: no solver resolves less), got {float(arr)!r}"
            )
        options[key] = float(arr)
    return cls(**options)


_SMALLEST_RTOL = 100 * float(np.finfo(float).eps)
