"""Simulation of one robot: integrate eta_dot = J(psi) xi and D xi_dot + n(xi) = tau in time."""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ._progress import Progress
from ..model.body import RigidBody
from .inputs import Constant, InputTable, as_input
from .integrators import FixedStep, Integrator, get_integrator
from .trajectory import Trajectory

__all__ = ["simulate", "time_grid"]

_PYTHON_CHUNK = 1 << 14  # steps per call of a fixed-step integrator on the Python path (bounds its memory)


def _scalar(name: str, value) -> float:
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
        isinstance(save_every, (bool, np.bool_)) or not isinstance(save_every, (int, np.integer))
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


def simulate(
    model: RigidBody,
    *,
    duration: float,
    dt: float,
    pose=(0.0, 0.0, 0.0),
    velocity=(0.0, 0.0, 0.0),
    tau=(0.0, 0.0, 0.0),
    method="rk4",
    rtol: float | None = None,
    atol: float | None = None,
    progress: bool | None = None,
    coordinates: str = "centroidal",
    backend: str = "auto",
    wheel_torques=None,
    steering=None,
    steering_rates=None,
    save_every: int = 1,
) -> Trajectory:
    """Simulate one rigid body, or one wheeled robot, from an initial state under an applied force.

    Parameters
    ----------
    model : RigidBody or WheeledRobot
        The body (scalar parameters: one robot), or a robot on wheels.
    duration : float
        Simulated time [s], > 0.
    dt : float
        Step of the fixed-step methods and sampling interval of the output [s], > 0 (``rk45`` steps
        freely and is sampled on the same grid).
    pose : array_like, shape (3,)
        Initial eta = (x [m], y [m], psi [rad]) of B in I.
    velocity : array_like, shape (3,)
        Initial xi = (u [m/s], v [m/s], r [rad/s]) in B axes.
    tau : array_like (3,), InputTable, (times, values) or callable
        Applied (F_x [N], F_y [N], M_z [N m]) in B: constant, piecewise linear through a table, or
        ``tau(t, pose, velocity) -> (3,)``.
    method : {"rk4", "euler", "rk45"} or Integrator
        Fixed-step RK4 (default) or Euler, or adaptive RK45 sampled every ``dt``.
    rtol, atol : float, optional
        Tolerances of ``rk45`` (defaults 1e-9 and 1e-12).
    progress : bool or None
        Show a progress bar on stderr for runs longer than a couple of seconds; None (default)
        shows it only on a terminal.
    coordinates : {"centroidal", "body"}
        The state the method integrates: ``"centroidal"`` (default), the centroid's position and
        velocity in I with psi and r, in which torque-free motion is exact; or ``"body"``, the
        lecture's eta and xi, eta_dot = J(psi) xi and xi_dot = D^-1 (tau - n(xi)), where Euler and RK4
        show their textbook orders of convergence. See :mod:`wmrdyn.engine.kernels`.
    backend : {"auto", "numba", "numpy"}
        Where ``euler`` and ``rk4`` run for a constant or tabulated tau: the compiled kernels
        (``"numba"``), their NumPy twin (``"numpy"``) or the first available (``"auto"``, default;
        while the kernel is not yet compiled on this machine, a small job runs on the NumPy twin, see
        :func:`wmrdyn.simulate_batch`).
        A callable tau, ``rk45`` and Integrator instances always take the Python path.
        ``coordinates`` applies to a RigidBody; a WheeledRobot runs its own constrained dynamics in
        (eta, xi): in the compiled mobility-coordinate kernels (``backend`` as above) for a fixed
        layout (no steering, no castors) under a constant or tabulated input with ``euler`` or
        ``rk4``, else through :func:`wmrdyn.engine.wheeled_simulate.simulate_wheeled`.
    wheel_torques, steering, steering_rates : optional
        For a :class:`~wmrdyn.WheeledRobot` only: the driven wheels' torques [N m] (constant, table
        or callable, as for tau), the initial steering states [rad] and the steering-rate input
        [rad/s]; see :func:`wmrdyn.engine.wheeled_simulate.simulate_wheeled`, which runs such a model.
    save_every : int
        Output decimation, >= 1 (default 1): keep the samples of every ``save_every``-th step, at
        t = 0, s dt, 2 s dt, ..., and always the final state at ``duration``, as
        :func:`~wmrdyn.engine.batch.simulate_batch` does. The integration itself still steps every ``dt``.

    Returns
    -------
    Trajectory
        Samples at every ``save_every * dt`` from 0, and the last one at ``duration``.

    Raises
    ------
    ValueError
        For a bad argument (named in the message), and for a run whose samples would not fit in
        memory (:func:`wmrdyn._validate.check_run_size`: use a larger ``dt``, a shorter ``duration`` or
        a larger ``save_every``).
    TypeError
        For a model that is not a RigidBody or WheeledRobot, or an argument that is not numbers.
    FloatingPointError
        When a saved quantity is not finite: the message names it and the first sample time.
    """
    from ..wheeled.robot import WheeledRobot

    save_every = _save_every(save_every, least=1)
    if isinstance(model, WheeledRobot):
        from .wheeled_batch import uses_reduced_kernel
        from .wheeled_simulate import simulate_wheeled

        if (
            uses_reduced_kernel(model) and model.body.batch_shape == () and method in ("euler", "rk4")
            and rtol is None and atol is None
            and not any(callable(x) and not isinstance(x, (Constant, InputTable)) for x in (tau, wheel_torques))
        ):
            # fixed layouts: the fused mobility-coordinate kernels, the same numbers as simulate_batch
            from .batch import _only_robot, simulate_batch

            return _only_robot(simulate_batch(
                model, duration=duration, dt=dt, pose=pose, velocity=velocity, tau=tau, wheel_torques=wheel_torques,
                steering=steering, steering_rates=steering_rates, method=method, progress=progress, backend=backend,
                constraint_forces=True, save_every=save_every,
            ))  # fmt: skip
        return simulate_wheeled(
            model, duration=duration, dt=dt, pose=pose, velocity=velocity, tau=tau, wheel_torques=wheel_torques,
            steering=steering, steering_rates=steering_rates, method=method, rtol=rtol, atol=atol, progress=progress,
            save_every=save_every,
        )
    for name, value in (("wheel_torques", wheel_torques), ("steering", steering), ("steering_rates", steering_rates)):
        if value is not None:
            raise TypeError(f"{name}: only a WheeledRobot takes {name}, got a {type(model).__name__}")
    if not isinstance(model, RigidBody):
        raise TypeError(f"model: expected a RigidBody, got {type(model).__name__}")
    if model.batch_shape != ():
        raise ValueError(f"model: simulate takes one robot, got parameters of batch shape {model.batch_shape}")
    eta0 = check.vector("pose", pose, 3)
    xi0 = check.vector("velocity", velocity, 3)
    if eta0.shape != (3,) or xi0.shape != (3,):
        raise ValueError(f"pose, velocity: expected shape (3,), got {eta0.shape} and {xi0.shape}")
    signal = as_input(tau, name="tau", size=3)
    integrator = get_integrator(method, rtol=rtol, atol=atol)
    from . import kernels

    if coordinates not in kernels.COORDINATES:
        raise ValueError(f"coordinates: expected one of {sorted(kernels.COORDINATES)}, got {check._show(coordinates)}")
    if not isinstance(method, Integrator) and method in kernels.METHODS and isinstance(signal, (Constant, InputTable)):
        # the fused kernels: the same numbers as simulate_batch for one robot
        from .batch import _only_robot, simulate_batch

        batch = simulate_batch(
            model, duration=duration, dt=dt, pose=eta0, velocity=xi0, tau=signal, method=method,
            coordinates=coordinates, progress=progress, backend=backend, save_every=save_every,
        )  # fmt: skip
        return _only_robot(batch)
    if backend not in ("auto", "numba", "numpy"):
        raise ValueError(f"backend: expected one of ['auto', 'numba', 'numpy'], got {check._show(backend)}")
    n_steps, dt, duration = _step_plan(duration, dt)
    check.check_run_size(_saved_count(n_steps, save_every), 1, 10, duration=duration, dt=dt, save_every=save_every)
    index = _saved_steps(n_steps, save_every)
    t = _step_times(index, dt, n_steps, duration)
    coords = kernels.COORDINATES[coordinates]
    m, I, xb, yb = float(model.mass), float(model.inertia), float(model.x_bc), float(model.y_bc)

    def f(time, y):
        # body: eta_dot = J(psi) xi, xi_dot = D^-1 (tau - n(xi));  centroidal: see wmrdyn.engine.kernels
        x = kernels.body_state(xb, yb, *y) if coords == kernels.CENTROIDAL else y
        tau_t = signal(time, x[:3], x[3:])  # a callable gets copies (wmrdyn.engine.inputs)
        return np.array(kernels.state_rate(coords, m, I, xb, yb, *y, *tau_t))

    y0 = np.concatenate([eta0, xi0])
    with np.errstate(all="ignore"):  # a diverging run is reported below, in one message
        if coords == kernels.CENTROIDAL:
            y0 = np.array(kernels.centroidal_state(xb, yb, *y0))
        Y = _integrate_saved(integrator, f, y0, index, dt, n_steps, duration, progress)
        if coords == kernels.CENTROIDAL:
            Y = np.stack(kernels.body_state(xb, yb, *Y.T), axis=-1)
        pose_t, vel_t = Y[:, :3], Y[:, 3:]
        energy = 0.5 * np.sum(vel_t * model._D_times(vel_t), axis=-1)  # T = 1/2 xi^T D xi
        saved = {"pose": pose_t, "velocity": vel_t, "kinetic_energy": energy}
        check.check_saved(t, saved, batch=False)  # before tau(t, pose, velocity) sees them
        tau_t = np.array([signal(tk, pk, vk) for tk, pk, vk in zip(t, pose_t, vel_t)]).reshape(len(t), 3)
    check.check_saved(t, {"tau": tau_t}, batch=False)
    return Trajectory(t=t, pose=pose_t, velocity=vel_t, tau=tau_t, kinetic_energy=energy)


def _integrate_saved(integrator: Integrator, f, y0, index, dt, n_steps, duration, progress=None) -> np.ndarray:
    """Integrate y_dot = f(t, y) from y0 over ``n_steps`` steps and return y at the steps ``index``.

    A fixed-step integrator steps every ``dt`` (the last step ends at ``duration``), a chunk of
    steps per call so that only the saved states are kept; any other integrator (``rk45``) steps
    freely and is sampled at the saved times alone.

    Parameters
    ----------
    integrator : Integrator
        The solver.
    f : callable
        ``f(t [s], y) -> y_dot``.
    y0 : ndarray
        The initial state.
    index : ndarray of int, shape (K,)
        The saved steps (:func:`_saved_steps`): increasing, from 0 to ``n_steps``.
    dt, duration : float
        The step and the end time [s].
    n_steps : int
        The number of steps.
    progress : bool or None
        As for :func:`simulate`.

    Returns
    -------
    ndarray, shape (K,) + y0.shape
    """
    bar = Progress(n_steps, progress)
    try:
        if not isinstance(integrator, FixedStep):
            t = _step_times(index, dt, n_steps, duration)
            return integrator.integrate(f, t, y0, on_step=lambda j: bar.update(int(index[min(j, index.size - 1)])))
        Y = np.empty((index.size,) + np.shape(y0))
        Y[0] = y = y0
        for c0 in range(0, n_steps, _PYTHON_CHUNK):
            c1 = min(c0 + _PYTHON_CHUNK, n_steps)
            grid = _step_times(np.arange(c0, c1 + 1), dt, n_steps, duration)
            part = integrator.integrate(f, grid, y, on_step=lambda k, c0=c0: bar.update(c0 + k))
            lo, hi = np.searchsorted(index, [c0 + 1, c1 + 1])
            Y[lo:hi] = part[index[lo:hi] - c0]
            y = part[-1]
        return Y
    finally:
        bar.close()
