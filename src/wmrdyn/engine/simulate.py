"""The engine: simulate one robot or N robots of any model that describes itself (:mod:`~wmrdyn.engine.protocol`).

:func:`simulate` and :func:`simulate_batch` ask the model for its :class:`~wmrdyn.engine.protocol.Dynamics`
and run it, whatever the model: there is no branch on the model's class here. Where a run goes is
settled by the method and by the inputs themselves (each input's ``path``, see
:class:`~wmrdyn.engine.inputs.RunInput`):

- ``method="auto"`` (the default) is ``rk4``, or ``ros2`` where ``dt`` is longer than the model's
  stable explicit step (``Dynamics.options["stable_step"]``: wheels on stiff tyres), see
  :func:`resolve_method`;
- ``euler``, ``rk4`` or ``ros2`` with constants, tables and compiled functions: the model's compiled kernel
  (:func:`wmrdyn.engine.kernel.compiled`) or its NumPy twin (:func:`wmrdyn.engine.kernel.advance_numpy`),
  as ``backend`` says; a compiled function runs inside the kernel (a closed loop);
- a plain Python callable input, or a model whose arithmetic is NumPy only: the NumPy twin, the same
  steps;
- ``rk45`` or an :class:`~wmrdyn.engine.integrators.Integrator` instance: the integrator on the
  model's NumPy arithmetic.

Every path saves the same samples (every ``save_every`` steps and the final state) and hands them to
the model's ``finish``, which makes the trajectory's fields; every saved quantity is then checked
finite (:func:`wmrdyn._validate.check_saved`).
"""

from __future__ import annotations

import math
import warnings
import weakref

import numpy as np

from .. import _validate as check
from .._suggest import did_you_mean
from . import _compile
from . import kernel as K
from ._progress import Progress
from .inputs import RunInput, kernel_array, run_input
from .integrators import RK4 as _RK4
from .integrators import ROS2 as _ROS2
from .integrators import Euler as _Euler
from .integrators import INTEGRATORS, Integrator, get_integrator
from .protocol import HAVE_NUMBA, Dynamics
from .trajectory import BatchTrajectory, Trajectory, described_signals

__all__ = ["simulate", "simulate_batch", "resolve_method", "time_grid", "BACKENDS"]

BACKENDS = ("auto", "numba", "numpy")
# Robot-steps per kernel call: small enough for the progress bar to move, large enough that the
# call overhead (tens of microseconds) does not show.
_CHUNK_ROBOT_STEPS = 1 << 20
# Steps per kernel call of a run under a table, which is sampled chunk by chunk: its values take a
# couple of MB whatever the length of the run.
_CHUNK_TABLE_STEPS = 1 << 16
_PYTHON_CHUNK = 1 << 14  # steps per call of an Integrator on the Python path (bounds its memory)


# -- the time grid ------------------------------------------------------------------------------------


def _scalar(name: str, value) -> float:
    if type(value) in (float, int) and 0 < value < math.inf:  # the common case, without an array
        return float(value)
    arr = check.positive(name, value)
    if arr.ndim != 0:
        raise ValueError(f"{name}: expected one number, got shape {arr.shape}")
    return float(arr)


def _step_plan(duration, dt) -> tuple[int, float, float]:
    """(number of steps, dt [s], duration [s]) of :func:`time_grid`, without the grid.

    The steps start at k dt, k = 0 .. n_steps - 1, and the last one ends exactly at ``duration`` (it
    may be shorter). A run of more than :data:`~wmrdyn._validate.MAX_STEPS` steps is refused with a
    ``ValueError`` naming ``dt`` and ``duration``.
    """
    duration = _scalar("duration", duration)
    dt = _scalar("dt", dt)
    if dt > duration:
        raise ValueError(f"dt: expected a step no longer than duration={duration}, got {dt}")
    ratio = duration / dt * (1 + 1e-12)  # Python floats: inf rather than an exception
    if not ratio < check.MAX_STEPS:
        raise ValueError(
            f"dt: a step of {dt:.6g} s over duration = {duration:.6g} s makes {ratio:.3g} steps, more than 2**53; "
            "use a larger dt or a shorter duration"
        )
    n = int(np.floor(ratio))
    n_steps = n + 1 if duration - n * dt > 1e-9 * dt else n
    return n_steps, dt, duration


def _saved_steps(n_steps: int, save_every: int) -> np.ndarray:
    """Indices of the saved steps: 0, s, 2 s, ... and the last; or the last alone for s = 0."""
    if save_every == 0:
        return np.array([n_steps])
    index = np.arange(0, n_steps + 1, min(save_every, n_steps))
    return index if index[-1] == n_steps else np.append(index, n_steps)


def _saved_count(n_steps: int, save_every: int) -> int:
    """len(_saved_steps(n_steps, save_every)), without the array."""
    if save_every == 0:
        return 1
    every = min(save_every, n_steps)
    return n_steps // every + 1 + (1 if n_steps % every else 0)


def _step_times(index: np.ndarray, dt: float, n_steps: int, duration: float) -> np.ndarray:
    """The times [s] of the step indices ``index``: k dt, and exactly ``duration`` for k = n_steps."""
    t = index * dt
    t[index == n_steps] = duration
    return t


def _save_every(save_every, *, least: int = 0) -> int:
    """``save_every`` as an int >= ``least``, or a ``ValueError`` naming it."""
    if (
        isinstance(save_every, (bool, np.bool_))
        or not isinstance(save_every, (int, np.integer))
        or not least <= save_every <= check.MAX_STEPS
    ):
        raise ValueError(f"save_every: expected an integer from {least} to 2**53, got {check._show(save_every)}")
    return int(save_every)


def time_grid(duration, dt) -> np.ndarray:
    """Sample times 0, dt, 2 dt, ..., ending exactly at ``duration`` [s] (the last step may be shorter).

    Parameters
    ----------
    duration : float
        The end time [s], > 0.
    dt : float
        The step [s], 0 < dt <= duration.
    """
    n_steps, dt, duration = _step_plan(duration, dt)
    check.check_run_size(n_steps + 1, 0, 0, duration=duration, dt=dt, save_every=1)
    return _step_times(np.arange(n_steps + 1), dt, n_steps, duration)


# -- the public entry points --------------------------------------------------------------------------


def simulate(
    model,
    *,
    duration: float,
    dt: float,
    pose=(0.0, 0.0, 0.0),
    velocity=(0.0, 0.0, 0.0),
    tau=None,
    method="auto",
    rtol: float | None = None,
    atol: float | None = None,
    progress: bool | None = None,
    coordinates: str | None = None,
    backend: str = "auto",
    wheel_torques=None,
    steering=None,
    steering_rates=None,
    save_every: int = 1,
    **values,
) -> Trajectory:
    """Simulate one robot of any model (a RigidBody, a WheeledRobot, or a model of your own).

    Parameters
    ----------
    model : RigidBody, WheeledRobot or a model
        One robot: scalar parameters. Any object with a ``dynamics`` method (the model protocol,
        :mod:`wmrdyn.engine.protocol`) is a model.
    duration : float
        Simulated time [s], > 0.
    dt : float
        Step of the fixed-step methods and sampling interval of the output [s], > 0 (``rk45`` steps
        freely and is sampled on the same grid).
    pose : array_like, shape (3,)
        Initial eta = (x [m], y [m], psi [rad]) of B in I.
    velocity : array_like, shape (3,)
        Initial xi = (u [m/s], v [m/s], r [rad/s]) in B axes (for a wheeled robot: admissible).
    tau : array_like (3,), InputTable, (times, values), compiled function or callable, optional
        Applied (F_x [N], F_y [N], M_z [N m]) in B (for a wheeled robot a further force besides the
        wheels): constant, piecewise linear through a table, a ``numba.njit`` function
        ``tau(t, pose, velocity)`` that runs inside the compiled kernels, or any callable
        ``tau(t, pose, velocity) -> (3,)`` (the NumPy path). Default 0.
    method : {"auto", "rk4", "euler", "ros2", "rk45", "radau"} or Integrator
        Fixed-step RK4 or Euler; for stiff models (wheels on stiff tyres) the fixed-step linearly
        implicit ROS2 (order 2, L-stable, in the kernels like RK4, see
        :class:`~wmrdyn.engine.integrators.ROS2`); or adaptive RK45 or implicit Radau (the NumPy path),
        both sampled every ``dt``. ``"auto"`` (default): RK4, or ROS2 where ``dt`` is longer than the
        model's stable explicit step (:func:`resolve_method`).
    rtol, atol : float, optional
        Tolerances of ``rk45`` (defaults 1e-9 and 1e-12) and ``radau`` (1e-8 and 1e-10).
    progress : bool or None
        Show a progress bar on stderr for runs longer than a couple of seconds; None (default)
        shows it only on a terminal.
    coordinates : str or None
        The state the method integrates, where the model offers a choice: a RigidBody takes
        ``"centroidal"`` (the default: the centroid's position and velocity in I with psi and r, in
        which torque-free motion is exact) or ``"body"`` (the lecture's eta and xi, eta_dot = J(psi) xi,
        xi_dot = D^-1 (tau - n(xi))); a WheeledRobot ``"body"`` (its pose and admissible velocity).
    backend : {"auto", "numba", "numpy"}
        Where ``euler``, ``rk4`` and ``ros2`` run: the compiled kernels (``"numba"``), their NumPy twin
        (``"numpy"``) or the first available (``"auto"``, default; while the kernel is not yet
        compiled on this machine, a small job runs on the NumPy twin, see :func:`simulate_batch`).
        A plain Python callable input, ``rk45`` and Integrator instances always take the NumPy path.
    wheel_torques, steering, steering_rates : optional
        For a :class:`~wmrdyn.WheeledRobot`: the driven wheels' torques [N m] (like ``tau``: constant,
        table, compiled function or callable), the initial steering states [rad] and the
        steering-rate input [rad/s] (constant, table or callable; its rate s_ddot, which the steering
        reaction needs, is a table's slope and 0 for a constant or a function).
    save_every : int
        Output decimation, >= 1 (default 1): keep the samples of every ``save_every``-th step, at
        t = 0, s dt, 2 s dt, ..., and always the final state at ``duration``. The integration itself
        still steps every ``dt``.
    **values
        The inputs and initial values of a model of your own, by the names its ``dynamics`` declares.

    Returns
    -------
    Trajectory
        Samples at every ``save_every * dt`` from 0, and the last one at ``duration``. For a
        WheeledRobot ``tau`` holds B w + tau, the force of the wheel torques (and of ``tau``) on the
        body, so that ``Trajectory.work`` is their work; ``kinetic_energy`` includes the wheel spins
        (and the steered wheels' yaw); ``extra`` holds ``wheel_torques`` (T, n_inputs) [N m],
        ``wheel_rates`` (T, n_wheels) [rad/s], ``constraint_forces`` (T, n_constraints) [N], and where
        the robot has them ``steering`` and ``steering_rates`` (T, k), ``steering_angles``
        (T, n_steerable) [rad], ``steering_torques`` (T, n_steerable) [N m], ``castor_angles``
        (T, n_castors) [rad].

    Raises
    ------
    ValueError
        For a bad argument (named in the message), and for a run whose samples would not fit in
        memory (:func:`wmrdyn._validate.check_run_size`: use a larger ``dt``, a shorter ``duration`` or
        a larger ``save_every``).
    TypeError
        For a model that does not describe itself, an input the model does not take, or an argument
        that is not numbers.
    FloatingPointError
        When a saved quantity is not finite: the message names it and the first sample time.
    """
    named = _named(tau=tau, wheel_torques=wheel_torques, steering=steering, steering_rates=steering_rates, **values)
    batch = _run(
        model, batch=False, duration=duration, dt=dt, pose=pose, velocity=velocity, method=method, rtol=rtol, atol=atol,
        coordinates=coordinates, save_every=_save_every(save_every, least=1), threads=None, progress=progress,
        backend=backend, values=named, options={},
    )  # fmt: skip
    return _only_robot(batch)


def simulate_batch(
    model,
    *,
    duration: float,
    dt: float,
    pose=(0.0, 0.0, 0.0),
    velocity=(0.0, 0.0, 0.0),
    tau=None,
    wheel_torques=None,
    steering=None,
    steering_rates=None,
    method: str = "auto",
    coordinates: str | None = None,
    save_every: int = 1,
    threads: int | None = None,
    progress: bool | None = None,
    backend: str = "auto",
    constraint_forces: bool = False,
    **values,
) -> BatchTrajectory:
    """Simulate N robots of one model at once with fixed steps, in compiled kernels (Numba) or their NumPy twin.

    Parameters
    ----------
    model : RigidBody, WheeledRobot or a model
        The robots: a RigidBody whose parameters are scalars (shared) or arrays of shape (N,) (one
        per robot); a WheeledRobot whose chassis is such a RigidBody (N robots of one wheel layout);
        or any model whose parameters have one row per robot (:mod:`wmrdyn.engine.protocol`).
    duration : float
        Simulated time [s], > 0.
    dt : float
        Step [s], > 0; the steps fall at 0, dt, 2 dt, ... and the last one ends exactly at
        ``duration`` (it may be shorter), as :func:`time_grid` lays them out.
    pose : array_like, shape (3,) or (N, 3)
        Initial eta = (x [m], y [m], psi [rad]) of B in I, shared or per robot.
    velocity : array_like, shape (3,) or (N, 3)
        Initial xi = (u [m/s], v [m/s], r [rad/s]) in B axes, shared or per robot.
    tau : array_like, InputTable or compiled function, optional
        Applied (F_x [N], F_y [N]) along B's axes and M_z [N m] about B:
        shape (3,) or (N, 3), constant in time; or a table of shape (T, N, 3) or (T, 1, 3) with
        T = number of steps + 1 (= ``len(time_grid(duration, dt))``), whose row k is tau at the step
        time t_k, piecewise linear in between (RK4's half-step stages take the mean of the two rows);
        or an :class:`~wmrdyn.engine.inputs.InputTable` (or ``(times, values)`` pair) shared by every
        robot; or a ``numba.njit`` function ``tau(t, pose, velocity)`` or ``tau(t, pose, velocity, i)``
        (i: the robot's index, for per-robot gains), called at every stage inside the kernels.
        For a WheeledRobot: a further force on the body besides the wheels. Default 0.
    wheel_torques : array_like, InputTable or compiled function, optional
        WheeledRobot only: the driven wheels' torques w [N m] about their axles, in the robot's order
        (positive drives the wheel along its rolling direction), with tau's conventions. Default 0.
    steering : array_like, shape (k,) or (N, k), optional
        WheeledRobot with steerable wheels only: the initial steering states s [rad] (default 0).
    steering_rates : array_like or InputTable, optional
        WheeledRobot with steerable wheels only: the steering input s_dot [rad/s], with tau's
        conventions (default 0).
    method : {"auto", "rk4", "euler", "ros2"}
        The classical Runge-Kutta method (order 4), explicit Euler (order 1) or, for stiff models
        (wheels on stiff tyres), the linearly implicit Rosenbrock method ROS2 (order 2, L-stable).
        ``"auto"`` (default): RK4, or ROS2 where ``dt`` is longer than the model's stable explicit
        step (:func:`resolve_method`).
    coordinates : str or None
        The state the method integrates where the model offers a choice (RigidBody: ``"centroidal"``,
        the default, or ``"body"``; see :func:`simulate`).
    save_every : int
        Save every ``save_every``-th step (1 to 2**53), from t = 0, and always the final state; or 0
        to keep only the final state (K = 1, ``t == [duration]``). Memory grows with K, not with the
        number of steps (a tabulated input is evaluated a chunk of steps at a time).
    threads : int, optional
        The most threads the compiled path may use (1 to ``NUMBA_NUM_THREADS``); default
        ``numba.get_num_threads()`` (all, unless ``numba.set_num_threads`` said fewer). The NumPy path
        runs in one thread and ignores it.
    progress : bool or None
        Show a progress bar on stderr for runs longer than a couple of seconds; None (default)
        shows it only on a terminal; False never.
    backend : {"auto", "numba", "numpy"}
        ``"numba"``: the compiled kernels (an error where Numba is missing or disabled by
        ``WMRDYN_DISABLE_NUMBA=1``); ``"numpy"``: the reference path, the same arithmetic on arrays;
        ``"auto"`` (default): Numba where it is available, except that while a kernel is not yet
        compiled on this machine a small job (a few seconds on the NumPy path) runs there and the
        kernel is compiled in the background, and a large one says on stderr that it waits for the
        compile (:mod:`wmrdyn.engine._compile`).
    constraint_forces : bool
        WheeledRobot only: also record the lateral ground forces lambda [N] at the samples, in
        ``extra["constraint_forces"]`` (N, K, n_constraints) (default False).
    **values
        The inputs and initial values of a model of your own, by the names its ``dynamics`` declares.

    Returns
    -------
    BatchTrajectory
        t (K,), pose and velocity (N, K, 3), tau (N, K, 3), kinetic_energy (N, K) and the model's
        ``extra`` signals (for a WheeledRobot those listed in :func:`simulate`, per robot).

    Raises
    ------
    ValueError
        For a bad argument, named first in the one-line message; for more than 2**53 steps (``dt``);
        for a run whose K samples of N robots would not fit in memory (``duration, dt``: see
        :func:`wmrdyn._validate.check_run_size`; a larger ``save_every`` shrinks it).
    TypeError
        For a model that does not describe itself, an input the model does not take, or an argument
        that is not numbers (a string, a bool, a complex value...).
    FloatingPointError
        When a saved quantity is not finite: the message names it, the first sample time at which
        it is not, and the robots.
    """
    if not isinstance(constraint_forces, (bool, np.bool_)):
        raise ValueError(f"constraint_forces: expected True or False, got {check._show(constraint_forces)}")
    options = {"constraint_forces": True} if constraint_forces else {}
    named = _named(tau=tau, wheel_torques=wheel_torques, steering=steering, steering_rates=steering_rates, **values)
    if isinstance(method, Integrator) or not isinstance(method, str) or method not in (AUTO, *K.METHODS):
        raise ValueError(f"method: expected one of {[AUTO, *sorted(K.METHODS)]}, got {check._show(method)}")
    return _run(
        model, batch=True, duration=duration, dt=dt, pose=pose, velocity=velocity, method=method, rtol=None, atol=None,
        coordinates=coordinates, save_every=_save_every(save_every), threads=threads, progress=progress,
        backend=backend, values=named, options=options,
    )  # fmt: skip


def _named(**values) -> dict:
    return {name: value for name, value in values.items() if value is not None}


# -- one run, any model --------------------------------------------------------------------------------


_DESCRIBED: "weakref.WeakKeyDictionary" = weakref.WeakKeyDictionary()


def describe(model, coordinates=None, *, batch=True, **options) -> Dynamics:
    """The model's :class:`~wmrdyn.engine.protocol.Dynamics`, or a TypeError for an object that is not a model.

    The library's models are immutable, so their descriptions are kept (per model object, coordinates
    and options) for the next run of the same model; a model of the user's is asked every time.
    """
    immutable = getattr(type(model), "__module__", "").startswith("wmrdyn.")
    key = (coordinates, bool(batch), tuple(sorted(options.items())))
    if immutable:
        try:
            dyn = _DESCRIBED.get(model, {}).get(key)
        except TypeError:  # not weakly referable
            dyn, immutable = None, False
        if dyn is not None:
            return dyn
    describe_ = getattr(model, "dynamics", None)
    if not callable(describe_):
        raise TypeError(
            f"model: expected a model (a RigidBody, a WheeledRobot, or an object with a dynamics() method), got {type(model).__name__}"
        )
    dyn = describe_(coordinates, batch=batch, **options)
    if not isinstance(dyn, Dynamics):
        raise TypeError(f"model: {type(model).__name__}.dynamics() returned {type(dyn).__name__}, expected a Dynamics")
    if immutable:
        _DESCRIBED.setdefault(model, {})[key] = dyn
    return dyn


AUTO = "auto"
"""The default method: RK4, or ROS2 where the step is longer than the model's stable explicit step."""


def resolve_method(model, dt, method=AUTO, *, coordinates: str | None = None) -> str:
    """The method a run of ``model`` at step ``dt`` [s] takes for ``method``: ``method`` itself, but
    for ``"auto"``, which is ``"rk4"``, or ``"ros2"`` where the model states a stable explicit step
    (``Dynamics.options["stable_step"]``, e.g. a robot on stiff tyres, :mod:`wmrdyn.wheeled.slip_dynamics`)
    and ``dt`` is longer: there RK4 would settle on wrong (if finite) slips, and the L-stable ROS2
    takes the fast modes in its stride (``docs/slip.md``).

    Parameters
    ----------
    model : RigidBody, WheeledRobot or a model
        The robot (or batch of robots: the shortest stable step of the batch counts).
    dt : float
        The step [s], > 0.
    method : str or Integrator
        ``"auto"`` (default), or a method's name or an Integrator, returned as its name.
    coordinates : str or None
        The state the run would integrate (see :func:`simulate`).
    """
    if not (isinstance(method, str) and method == AUTO):
        return method if isinstance(method, str) else method.name
    return _auto(describe(model, coordinates), _scalar("dt", dt))


def _auto(dyn: Dynamics, h: float) -> str:
    stable = dyn.options.get("stable_step")
    return "ros2" if stable is not None and h > stable else "rk4"


def _run(model, *, batch, duration, dt, pose, velocity, method, rtol, atol, coordinates, save_every, threads,
         progress, backend, values, options) -> BatchTrajectory:  # fmt: skip
    dyn = describe(model, coordinates, batch=batch, **options)
    integrator = None
    auto = isinstance(method, str) and method == AUTO
    if auto:
        if rtol is not None or atol is not None:
            given = sorted(k for k, v in (("atol", atol), ("rtol", rtol)) if v is not None)
            raise ValueError(f"method 'auto' takes no options (only 'rk45' and 'radau' take tolerances), got {given}")
        method_id = None  # settled by the step, below
    elif not isinstance(method, Integrator) and not (isinstance(method, str) and method in INTEGRATORS):
        raise ValueError(f"method: expected one of {[AUTO, *sorted(INTEGRATORS)]} or an Integrator, got {check._show(method)}")
    elif isinstance(method, Integrator) or method not in K.METHODS or rtol is not None or atol is not None:
        integrator = get_integrator(method, rtol=rtol, atol=atol)
        method_id = None
    else:
        method_id = K.METHODS[method]
    if not isinstance(backend, str) or backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {list(BACKENDS)}, got {check._show(backend)}")
    if progress is not None and not isinstance(progress, (bool, np.bool_)):
        raise TypeError(f"progress: expected True, False or None, got {check._show(progress)}")
    if backend == "numba" and not HAVE_NUMBA:
        raise ValueError("backend: 'numba' was asked for, but Numba is not installed or WMRDYN_DISABLE_NUMBA is set")
    threads = _threads(threads)
    n_steps, h, duration = _step_plan(duration, dt)
    dt = h
    h_last = duration - (n_steps - 1) * dt
    if auto:
        method_id = K.METHODS[_auto(dyn, h)]

    input_sizes, initial_sizes = dict(dyn.inputs), dict(dyn.initial)
    for name in values:
        if name not in input_sizes and name not in initial_sizes:
            raise _refusal(dyn, name, values[name], batch)
    initial = {"pose": _state_input("pose", pose, 3), "velocity": _state_input("velocity", velocity, 3)}
    for name, size in dyn.initial:
        if name in values:
            initial[name] = _state_input(name, values[name], size)
    inputs = [run_input(name, values.get(name, np.zeros(size)), size, n_steps, dt, duration) for name, size in dyn.inputs]
    python = [entry.name for entry in inputs if entry.path == "python"]
    if batch and python:
        raise ValueError(f"{python[0]}: simulate_batch takes a constant, a table or a numba.njit function; "
                         "use wmrdyn.simulate for a Python callable")  # fmt: skip
    N = _robot_count(dyn, initial, inputs)
    if not batch and N != 1:  # name what holds the robots: a batch of models, or an argument of several rows
        many = (["model"] if dyn.parameter_shape[0] > 1 else []) + [k for k, v in initial.items() if math.prod(v.shape[:-1]) > 1]
        many += [entry.name for entry in inputs if entry.width > 1]
        raise ValueError(f"{', '.join(many) or 'model'}: simulate takes one robot, got {N} robots (use simulate_batch)")

    # a controller with states of its own (an integrator, a filter): they follow the model's in the
    # state and in each sample
    z0 = np.concatenate([np.broadcast_to(np.reshape(entry.function.initial, (-1, _states(entry))), (N, _states(entry)))
                         for entry in inputs if _states(entry)] + [np.zeros((N, 0))], axis=1)  # fmt: skip
    n_out = (dyn.size if dyn.saves_state else 0) + dyn.n_saved + z0.shape[1]
    K_count = _saved_count(n_steps, save_every)
    check.check_run_size(K_count, N, dyn.values_per_sample + n_out, duration=duration, dt=dt, save_every=save_every)
    params = kernel_array(dyn.parameters())
    state0 = np.ascontiguousarray(np.concatenate([np.broadcast_to(dyn.start(initial), (N, dyn.size)),
                                                  z0], axis=1), dtype=np.float64)  # fmt: skip
    index = _saved_steps(n_steps, save_every)
    t = _step_times(index, dt, n_steps, duration)
    out = np.empty((N, index.size, n_out))
    first = np.concatenate([_first_sample(dyn, params, state0[:, : dyn.size]), state0[:, dyn.size :]], axis=1)
    if not np.isfinite(np.sum(first)):
        names = dyn.sample_names
        initial_values = {"pose": first[:, None, 0:3], "velocity": first[:, None, 3:6]}
        initial_values.update({names[j]: first[:, None, j] for j in range(6, len(names))})
        check.check_saved(np.zeros(1), initial_values, batch=True)
    if save_every > 0:
        out[:, 0] = first
    for entry in inputs:
        if entry.path == "closed":
            entry.function.check(first[0, :3], first[0, 3:6])

    if integrator is not None and type(integrator) in (_RK4, _Euler, _ROS2):  # RK4(), Euler(), ROS2(): the engine's own steps
        integrator, method_id = None, K.METHODS[integrator.name]
    stepping = "adaptive" if integrator is not None else ("implicit" if method_id == K.ROS2 else "explicit")
    diagnosis = _diagnosis(dyn, h, stepping)
    caution = _caution(dyn, diagnosis)
    if caution is not None:
        warnings.warn(caution, stacklevel=3)
    if integrator is not None:  # rk45, or an Integrator of the user's
        _integrate(dyn, integrator, params, state0, inputs, index, dt, n_steps, duration, progress, out)
        with np.errstate(all="ignore"):
            sums = np.sum(out, axis=(1, 2))
        ran_compiled = False
    else:
        sums, ran_compiled = _step(dyn, params, state0, inputs, method_id, n_steps, h, h_last, dt, save_every, out, N,
                                   threads, progress, backend, python_only=bool(python) or not dyn.compiled)  # fmt: skip
    advice = divergence_advice(diagnosis)  # a divergence's advice: the model's stable step, the stiff parameter
    try:
        return _finish(dyn, params, t, index, out, inputs, sums, N, n_steps, dt, duration, batch, ran_compiled, advice, threads)
    except FloatingPointError as exc:
        if advice is not None and str(exc).endswith(advice):
            exc.diagnosis = diagnosis  # for the CLI, which says it in the scenario's words
        raise


def _diagnosis(dyn: Dynamics, h: float, stepping: str) -> dict:
    """What the model's stable step estimate says of a run at step ``h`` [s]: the step, the estimate,
    the stepping (``"explicit"``, ``"implicit"``: ROS2, ``"adaptive"``) and the parameter the model
    names as what makes it stiff (``Dynamics.options["stiffness"]``: its ``parameter``, ``value`` and
    the ``change`` that makes the model less stiff; None where it names none)."""
    culprit = dyn.options.get("stiffness") or {}
    return {"dt": h, "stable_step": dyn.options.get("stable_step"), "stepping": stepping,
            "parameter": culprit.get("parameter"), "value": culprit.get("value"), "change": culprit.get("change")}  # fmt: skip


def _caution(dyn: Dynamics, diagnosis: dict) -> RuntimeWarning | None:
    """The warning of an explicit step longer than the model's stable step (None where it is not), with
    its ``diagnosis`` attached."""
    stable, h = diagnosis["stable_step"], diagnosis["dt"]
    if diagnosis["stepping"] != "explicit" or stable is None or not h > stable:
        return None
    culprit = diagnosis["parameter"]
    made = f" (made stiff by {culprit} = {diagnosis['value']:.3g})" if culprit else ""
    lower = f", or a {diagnosis['change']} {culprit}" if culprit else ""
    caution = RuntimeWarning(
        f"dt: a step of {h:.3g} s is longer than {stable:.3g} s, the stable step of an explicit method on the "
        f"fastest mode of {dyn.name}{made}; the run may give wrong (if finite) results: use a smaller dt, "
        f"method='ros2' or method='radau'{lower}"
    )  # fmt: skip
    caution.diagnosis = diagnosis  # for the CLI, which says it in the scenario's words
    return caution


def divergence_advice(diagnosis: dict, *, name=lambda n: n, method=lambda m: f"method={m!r}", dt: str = "dt",
                      others: str = "the parameters and inputs") -> str | None:  # fmt: skip
    """The advice for a run that diverged, one clause, from the ``diagnosis`` that the engine attaches to
    its ``FloatingPointError`` (and to the ``RuntimeWarning`` of an explicit step past the stable step):
    whether the step is past the model's stable explicit step, and which parameter the model names as
    what makes it stiff. None where the model states no stable step (then only the step or the inputs
    can be blamed, as before).

    Parameters
    ----------
    diagnosis : dict
        The exception's ``diagnosis`` attribute.
    name : callable
        A model parameter's name as the message shows it (the CLI: its scenario key).
    method : callable
        A method's name as the message shows it.
    dt : str
        The step's name.
    others : str
        What else to check.
    """
    stable, h = diagnosis.get("stable_step"), diagnosis["dt"]
    if stable is None or not math.isfinite(stable):  # no estimate, or no limit at all (tyres that never pull)
        return None
    culprit = diagnosis.get("parameter")
    what = f"{name(culprit)} = {diagnosis['value']:.3g}" if culprit else None
    fix = f"a {diagnosis['change']} {name(culprit)}" if culprit else None
    if diagnosis["stepping"] == "adaptive":
        if not culprit:
            return None
        return f"{what} makes the model stiff (its stable explicit step is {stable:.3g} s): use {fix}"
    if h <= stable:  # the estimate says the step is not the cause
        return f"{dt} = {h:.3g} s is already below the {stable:.3g} s stable explicit step of the model, so a smaller {dt} is unlikely to help: check {others}"
    if diagnosis["stepping"] == "explicit":
        if culprit:
            return (f"{dt} = {h:.3g} s is longer than {stable:.3g} s, the stable step of an explicit method on the stiffness "
                    f"that {what} gives: use {method('ros2')}, a {dt} below {stable:.3g} s or {fix}")  # fmt: skip
        return f"{dt} = {h:.3g} s is longer than {stable:.3g} s, the stable step of an explicit method on this model: use {method('ros2')} or a {dt} below {stable:.3g} s"
    if culprit:  # ROS2 past the explicit step: the stiffness itself, not the stability of the step
        return (f"{what} makes the model stiff (a stable explicit step of {stable:.3g} s against {dt} = {h:.3g} s), "
                f"beyond what {method('ros2')} follows here: use {fix}, or a {dt} nearer {stable:.3g} s")  # fmt: skip
    return f"the model is stiff (a stable explicit step of {stable:.3g} s against {dt} = {h:.3g} s): use a {dt} nearer {stable:.3g} s, or check {others}"


def _refusal(dyn: Dynamics, name, value, batch: bool = False) -> Exception:
    explain = dyn.options.get("refuse")
    takes = [n for n, _ in dyn.inputs] + [n for n, _ in dyn.initial]
    if explain is not None:
        exc = explain(name, value)
    else:
        exc = TypeError(f"{name}: {dyn.name} takes no {name} (it takes {', '.join(takes) or 'no inputs'})")
    # a misspelled keyword: the nearest the call takes (its own, and the inputs and initial values the model takes)
    import inspect

    run = inspect.signature(simulate_batch if batch else simulate).parameters
    own = [k for k, p in run.items() if p.kind == p.KEYWORD_ONLY and k not in ("tau", "wheel_torques", "steering", "steering_rates")]
    hint = did_you_mean(name, ["pose", "velocity", *takes, *own])
    if hint and exc.args and isinstance(exc.args[0], str):
        exc.args = (exc.args[0] + hint, *exc.args[1:])
    return exc


def _first_sample(dyn: Dynamics, params: np.ndarray, state0: np.ndarray) -> np.ndarray:
    """The saved values of the initial states, shape (N, n_out); one robot in Python floats (the same
    operations as on arrays of one entry, so the same numbers, several times faster)."""
    N = state0.shape[0]
    with np.errstate(all="ignore"):
        if N == 1 and params.shape[0] == 1:
            P = tuple(float(x) for x in params[0])
            y = tuple(float(x) for x in state0[0])
            cs = (np.cos(y[dyn.heading]), np.sin(y[dyn.heading])) if dyn.heading >= 0 else (0.0, 0.0)
            return np.array([K.saved_values(dyn, P, y, *cs)], dtype=np.float64).reshape(1, -1)
        P = tuple(params[:, j] for j in range(params.shape[1]))
        return np.stack(np.broadcast_arrays(*K.saved_values(dyn, P, tuple(state0.T), *_heading(dyn, state0)), np.empty(N))[:-1], -1)


def _heading(dyn: Dynamics, state: np.ndarray):
    if dyn.heading < 0:
        return 0.0, 0.0
    return np.cos(state[:, dyn.heading]), np.sin(state[:, dyn.heading])


def _step(dyn, params, state0, inputs, method_id, n_steps, h, h_last, dt, save_every, out, N, threads, progress, backend,
          *, python_only) -> np.ndarray:  # fmt: skip
    """The fixed-step run, a chunk of steps per kernel call; returns (each robot's sum of its saved
    values, whether the compiled kernel ran)."""
    state = state0.copy()
    comp = K.new_carry(dyn, state, method_id)
    sums = np.zeros(N)  # each robot's sum of its saved values: finite if they all are
    functions_at = list(_function_inputs(inputs))
    # the compiled functions, called inside the kernel: (first column, size, takes the robot's index)
    in_kernel = [(first, e, K.closed_source(e.function)) for first, e in functions_at if e.path == "closed"]
    closed = tuple((first, e.size, e.function.indexed, _states(e), src) for first, e, src in in_kernel)
    project_ahead = not functions_at  # open loop: the rate's inputs before the run
    chunk = max(1, _CHUNK_ROBOT_STEPS // N)
    if any(entry.sampled or (entry.values is not None and entry.values.shape[0] > 1) for entry in inputs):
        chunk = min(chunk, _CHUNK_TABLE_STEPS)
    width = max([entry.width for entry in inputs] + [1])
    P = tuple(params[:, j] for j in range(params.shape[1]))

    def chunk_inputs(k0, n):
        raw = [entry.nodes(k0, n) for entry in inputs]
        S = max([x.shape[0] for x in raw] + [1])
        nodes = np.concatenate([np.broadcast_to(x, (S, width, x.shape[2])) for x in raw] + [np.zeros((S, width, 0))], axis=2)
        mids = [entry.mids(k0, n) for entry in inputs]
        if any(x is not None for x in mids):
            # the given half-step values, else the mean of the two nodes (a constant is its own mean)
            full = [x if x is not None else (0.5 * (nd[:-1] + nd[1:]) if nd.shape[0] > 1 else np.broadcast_to(nd, (n,) + nd.shape[1:]))
                    for x, nd in zip(mids, raw)]  # fmt: skip
            mids = np.concatenate([np.broadcast_to(x, (n, width, x.shape[2])) for x in full] + [np.zeros((n, width, 0))], axis=2)
        else:
            mids = np.empty((0, width, nodes.shape[2]))
        if project_ahead and dyn.project is not None:
            nodes = _project_rows(dyn, P, nodes)
            mids = _project_rows(dyn, P, mids) if mids.shape[0] else np.empty((0, nodes.shape[1], nodes.shape[2]))
        return kernel_array(nodes), kernel_array(mids)

    constant = all(entry.constant or entry.function is not None for entry in inputs)
    if constant:
        fixed = chunk_inputs(0, n_steps)
    functions = tuple(K.closed_argument(e.function, src) for _, e, src in in_kernel)
    # every function for the NumPy twin: a compiled one by its own function (it takes the index), a
    # Python callable through its checks
    controllers = K.Controllers(
        (
            first,
            e.size,
            e.function.fn if getattr(e.function, "indexed", False) or _states(e) else e.function,
            getattr(e.function, "indexed", False),
            _states(e),
            getattr(e.function, "on_floats", None),
        )  # fmt: skip
        for first, e in functions_at
    )
    advance, ran_compiled = None, False
    bar = Progress(n_steps, progress, label=_label(N))
    try:
        for k0, n, every, final, slot in _kernel_calls(n_steps, save_every, chunk):
            last = k0 + n == n_steps
            nodes, mids = fixed if constant else chunk_inputs(k0, n)
            args = (params, state, comp, nodes, mids, method_id, n, h, h_last if last else h, every, final, out, slot, k0, dt, sums)
            if advance is None:
                advance, ran_compiled = _kernel(dyn, closed, backend, args, functions, n_steps=n_steps, n_robots=N, progress=progress,
                                                python_only=python_only, controllers=controllers, threads=threads)  # fmt: skip
            advance(*args)
            bar.update(k0 + n)
    finally:
        bar.close()
    return sums, ran_compiled


def _project_rows(dyn, P, rows):
    """The rate's inputs from the user's, row by row: (S, Nt, m_user) -> (S, Nt', m).

    A model whose ``project`` reads only parameters shared by every robot (``options["project_shared"]``)
    keeps the input's width Nt; otherwise each robot's row is projected with its own parameters.
    """
    cols = tuple(rows[..., j] for j in range(rows.shape[2]))
    if dyn.options.get("project_shared"):
        P = tuple(x[:1] for x in P)
    with np.errstate(all="ignore"):
        out = dyn.project(dyn.layout, P, cols)
    width = max([np.shape(x)[1] if np.ndim(x) == 2 else rows.shape[1] for x in out] + [rows.shape[1]])
    return np.stack([np.broadcast_to(x, (rows.shape[0], width)) for x in out], axis=-1)


def _states(entry) -> int:
    """How many states of its own the controller of input ``entry`` has (0: none, or not a controller)."""
    return int(getattr(entry.function, "states", 0))


def _function_inputs(inputs):
    """(first column in the user's input vector, the input) of each input given as a function."""
    first = 0
    for entry in inputs:
        if entry.function is not None:
            yield first, entry
        first += entry.size


def _kernel(dyn, closed, backend, args, functions, *, n_steps, n_robots, progress, python_only, controllers, threads):
    """(the function that runs the chunks of a fixed-step run, whether it is the compiled kernel): the
    compiled kernel or the NumPy twin."""

    def twin(*a):
        K.advance_numpy(dyn, *a[:13], k0=a[13], dt=a[14], sums=a[15], controllers=controllers)

    if python_only or backend == "numpy" or not HAVE_NUMBA:
        return twin, False
    method = args[5]
    kernel = K.compiled(dyn, closed, method)
    cached = all(entry[4] is not None for entry in closed)  # every function of a closed loop imported by name
    if backend == "auto" and cached:
        backend = _compile.pick_backend(dyn, kernel, args + functions, n_steps=n_steps, n_robots=n_robots, progress=progress)
        if backend != "numba":
            return twin, False
    if cached:  # one process at a time compiles a kernel; the others load it from the disk cache
        _compile.compile_once(kernel, args + functions)
    return (lambda *a: kernel(*a, *functions, threads=threads)), True


def _integrate(dyn, integrator, params, state0, inputs, index, dt, n_steps, duration, progress, out) -> np.ndarray:
    """An Integrator (rk45, or the user's) on the model's NumPy arithmetic, one robot; returns the final state."""
    Z = dyn.layout
    P = tuple(params[:, j] for j in range(params.shape[1]))
    shape = state0.shape

    nm = dyn.size  # the model's states; a controller's own follow them

    def f(time, y):
        if not np.all(np.isfinite(y)):  # diverged: the run is reported after it, in one message
            return np.full_like(y, np.nan)
        yy = tuple(y.reshape(shape).T)
        c, s = (np.cos(yy[dyn.heading]), np.sin(yy[dyn.heading])) if dyn.heading >= 0 else (0.0, 0.0)
        o = dyn.observe(Z, P, yy[:nm], c, s)
        pose, vel = np.array([float(x[0]) for x in o[:3]]), np.array([float(x[0]) for x in o[3:6]])
        z, parts, rates = np.array([float(x[0]) for x in yy[nm:]]), [], []
        for entry in inputs:
            if _states(entry):  # the input, then its controller's state rates
                got = entry.function(time, pose, vel, 0, z[: entry.function.states])
                z = z[entry.function.states :]
                parts.append(got[: entry.size])
                rates += [np.array([x]) for x in got[entry.size :]]
            else:
                parts.append(entry.value_at(time, pose, vel))
        u = np.concatenate(parts + [np.zeros(0)])
        du = np.concatenate([entry.slope_at(time) for entry in inputs] + [np.zeros(0)])
        u, du = K._project(dyn, P, tuple(u[:, None])), K._project(dyn, P, tuple(du[:, None]))
        k = K._derivative(dyn, P, yy[:nm], u, du, c, s) + tuple(rates)
        return np.stack(np.broadcast_arrays(*k, np.empty(shape[0]))[:-1], axis=-1).reshape(-1)

    t = _step_times(index, dt, n_steps, duration)
    bar = Progress(n_steps, progress)
    with np.errstate(all="ignore"):
        try:
            Y = integrator.integrate(f, t, state0.reshape(-1), on_step=lambda j: bar.update(int(index[min(j, index.size - 1)])))
        finally:
            bar.close()
        Y = Y.reshape((len(t),) + shape)
        P1 = P
        for j in range(len(t)):
            yy = tuple(Y[j].T)
            for q, v in enumerate(K.saved_values(dyn, P1, yy[:nm], *_heading(dyn, Y[j])) + yy[nm:]):
                out[:, j, q] = v
    return Y[-1]


def _finish(
    dyn, params, t, index, out, inputs, sums, N, n_steps, dt, duration, batch, ran_compiled, advice=None, threads=None
) -> BatchTrajectory:
    """The trajectory of a run from its samples: the model's ``records`` (compiled where the run was)
    and ``finish``, then every field checked finite (but those the model certifies, made of the
    samples alone, when the samples' sums are finite)."""
    certified = dyn.certified if np.all(np.isfinite(sums)) else ()
    n_model = out.shape[2] - sum(_states(entry) for entry in inputs)
    out, z = out[:, :, :n_model], out[:, :, n_model:]  # the model's values, the controllers' states
    with np.errstate(all="ignore"):
        pose = out[:, :, 0:3]  # views of the samples: no copy
        velocity = out[:, :, 3:6]
        check.check_saved(t, {"pose": pose, "velocity": velocity}, batch=True, certified=certified, hint=advice)
        at, slopes, za = {}, {}, 0
        for entry in inputs:
            if entry.function is not None:
                at[entry.name] = K.evaluate(entry.function, t, pose, velocity, z[:, :, za : za + _states(entry)])
                za += _states(entry)
            else:
                at[entry.name] = np.swapaxes(entry.values if entry.constant else entry.at(index, t), 0, 1)
            slopes[entry.name] = np.swapaxes(entry.slope(index, n_steps, dt, duration), 0, 1)
        try:
            if dyn.records is None:
                fields = dyn.finish(t, out, at, slopes)
            else:
                U, dU = (_input_rows([d[entry.name] for entry in inputs], N, len(t)) for d in (at, slopes))
                fields = dyn.finish(
                    t,
                    out,
                    at,
                    slopes,
                    K.records(dyn, params, out, U, dU, compiled=ran_compiled and N * len(t) > K.NUMPY_RECORDS, threads=threads),
                )
        except np.linalg.LinAlgError:  # a solve on a state of infinities
            check.check_saved(t, {"pose": pose, "velocity": velocity}, batch=True, hint=advice)
            raise
    fields = {"pose": pose, "velocity": velocity, **fields}
    extra = fields.pop("extra", {})
    declared = {name: size for name, size in dyn.extras}
    if dyn.extras and {name: (np.shape(a)[2] if np.ndim(a) == 3 else 1) for name, a in extra.items()} != declared:
        raise RuntimeError(f"model: {dyn.name} declares the extras {declared} but recorded {sorted(extra)}")
    if z.shape[2]:
        extra = {**extra, "controller_state": z}
    check.check_saved(t, {**fields, **extra}, batch=True, certified=certified, hint=advice)
    labels, units = described_signals(dyn, extra, batch=True)  # the names and units the model gives its extras' entries
    return BatchTrajectory(t=t, extra=extra, labels=labels, units=units, **fields)


# -- helpers ---------------------------------------------------------------------------------------------


def _input_rows(arrays, N: int, Kn: int) -> np.ndarray:
    """The user's input vector at the samples, (N or 1, K or 1, m), from each input's (N or 1, K or 1,
    size): one sample where every input is constant."""
    rows = max([a.shape[0] for a in arrays] + [1])
    cols = max([a.shape[1] for a in arrays] + [1])
    return np.concatenate([np.broadcast_to(a, (rows, cols, a.shape[2])) for a in arrays] + [np.zeros((rows, cols, 0))], axis=2)


def _label(N: int) -> str:
    return f"simulating {N} robot" + ("s" if N != 1 else "")


def _kernel_calls(n_steps: int, save_every: int, chunk: int):
    """The kernel calls of a run: ``(k0, n, every, final, slot)`` for each, in order.

    Each call takes the ``n`` steps from step ``k0``, saves after every ``every``-th of them to the
    slots from ``slot`` on and, if ``final`` is 1 and ``n`` is not a multiple of ``every``, saves its
    last state to the next slot (the kernels' ``save_every``, ``save_final`` and ``s0``). Calls take at
    most ``chunk`` steps (at least one save period where it is shorter, so that the kernel's count of
    steps since the last save never spans two calls); a period longer than ``chunk`` is cut into
    calls that save nothing, but the last, which saves its final state.
    """
    if save_every == 0:  # the final state alone
        for k0 in range(0, n_steps, chunk):
            n = min(chunk, n_steps - k0)
            yield k0, n, n + 1, int(k0 + n == n_steps), 0
        return
    if save_every <= chunk:
        chunk -= chunk % save_every
        for k0 in range(0, n_steps, chunk):
            n = min(chunk, n_steps - k0)
            yield k0, n, save_every, int(k0 + n == n_steps), k0 // save_every + 1
        return
    k0 = 0
    while k0 < n_steps:
        k1 = min(k0 + chunk, (k0 // save_every + 1) * save_every, n_steps)
        on_period = k1 % save_every == 0
        yield k0, k1 - k0, k1 - k0 + 1, int(on_period or k1 == n_steps), k1 // save_every + (0 if on_period else 1)
        k0 = k1


def _only_robot(batch: BatchTrajectory) -> Trajectory:
    """The one robot of a batch as a :class:`~wmrdyn.engine.trajectory.Trajectory`, without copying its
    samples (a broadcast tau or extra, read-only, is made an array of its own)."""
    if batch.n_robots != 1:
        return batch.robot(0)

    def own(arr):  # a view of the samples stays one (no copy); a broadcast, read-only input is copied
        arr = arr[0]
        return arr if arr.flags.writeable else np.array(arr)

    return Trajectory(
        t=batch.t, pose=own(batch.pose), velocity=own(batch.velocity), tau=own(batch.tau),
        kinetic_energy=own(batch.kinetic_energy), extra={name: own(arr) for name, arr in batch.extra.items()},
        labels=batch.labels, units=batch.units,
    )  # fmt: skip


def _threads(threads) -> int | None:
    if threads is None:
        return None
    top = K.max_threads() if HAVE_NUMBA else None  # the NumPy path ignores it
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1 or (top and threads > top):
        raise ValueError(f"threads: expected an integer from 1 to {top or 'any'}, got {check._show(threads)}")
    return int(threads)


def _state_input(name: str, value, size: int) -> np.ndarray:
    arr = check.vector(name, value, size)
    if arr.ndim > 2:
        raise ValueError(f"{name}: expected shape ({size},) or (N, {size}), got {arr.shape}")
    return arr


def _robot_count(dyn: Dynamics, initial: dict, inputs: list[RunInput]) -> int:
    rows = dyn.parameter_shape[0]
    shapes = {"model": (rows,) if rows > 1 else ()}
    for name, arr in initial.items():
        shapes[name] = arr.shape[:-1]
    for entry in inputs:
        if entry.width > 1:
            shapes[entry.name] = (entry.width,)
    try:
        shape = np.broadcast_shapes(*shapes.values())
    except ValueError:
        shown = ", ".join(f"{k} {v}" for k, v in shapes.items())
        raise ValueError(f"{', '.join(shapes)}: the numbers of robots do not agree ({shown})") from None
    if shape == (0,):
        raise ValueError(f"{', '.join(shapes)}: expected at least one robot, got batch shapes {shapes}")
    return shape[0] if shape else 1
