"""Simulation of one robot: integrate eta_dot = J(psi) xi and D xi_dot + n(xi) = tau in time."""

from __future__ import annotations

import numpy as np

from . import _validate as check
from ._progress import Progress
from .body import RigidBody
from .inputs import Constant, InputTable, as_input
from .integrators import Integrator, get_integrator
from .trajectory import Trajectory

__all__ = ["simulate", "time_grid"]


def time_grid(duration, dt) -> np.ndarray:
    """Sample times 0, dt, 2 dt, ..., ending exactly at ``duration`` [s] (the last step may be shorter)."""
    duration = float(check.positive("duration", duration))
    dt = float(check.positive("dt", dt))
    if dt > duration:
        raise ValueError(f"dt: expected a step no longer than duration={duration}, got {dt}")
    n = int(np.floor(duration / dt * (1 + 1e-12)))
    t = np.arange(n + 1) * dt
    if duration - t[-1] > 1e-9 * dt:
        t = np.append(t, duration)
    else:
        t[-1] = duration
    return t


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
) -> Trajectory:
    """Simulate one rigid body, or one wheeled robot, from an initial state under an applied force.

    Parameters
    ----------
    model : RigidBody or WheeledRobot
        The body (scalar parameters: one robot), or a robot on wheels.
    duration : float
        Simulated time [s], > 0.
    dt : float
        Step of the fixed-step methods and sampling interval of the output [s], > 0.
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
        show their textbook orders of convergence. See :mod:`wmrdyn.kernels`.
    backend : {"auto", "numba", "numpy"}
        Where ``euler`` and ``rk4`` run for a constant or tabulated tau: the compiled kernels
        (``"numba"``), their NumPy twin (``"numpy"``) or the first available (``"auto"``, default).
        A callable tau, ``rk45`` and Integrator instances always take the Python path.
        ``coordinates`` applies to a RigidBody; a WheeledRobot runs its own constrained dynamics in
        (eta, xi): in the compiled mobility-coordinate kernels (``backend`` as above) for a fixed
        layout (no steering, no castors) under a constant or tabulated input with ``euler`` or
        ``rk4``, else through :func:`wmrdyn.wheeled_simulate.simulate_wheeled`.
    wheel_torques, steering, steering_rates : optional
        For a :class:`~wmrdyn.WheeledRobot` only: the driven wheels' torques [N m] (constant, table
        or callable, as for tau), the initial steering states [rad] and the steering-rate input
        [rad/s]; see :func:`wmrdyn.wheeled_simulate.simulate_wheeled`, which runs such a model.

    Returns
    -------
    Trajectory
        Samples at every ``dt`` from 0 to ``duration``.
    """
    from .robot import WheeledRobot

    if isinstance(model, WheeledRobot):
        from .wheeled_batch import uses_reduced_kernel
        from .wheeled_simulate import simulate_wheeled

        if (
            uses_reduced_kernel(model) and model.body.batch_shape == () and method in ("euler", "rk4")
            and rtol is None and atol is None
            and not any(callable(x) and not isinstance(x, (Constant, InputTable)) for x in (tau, wheel_torques))
        ):
            # fixed layouts: the fused mobility-coordinate kernels, the same numbers as simulate_batch
            from .batch import simulate_batch

            return simulate_batch(
                model, duration=duration, dt=dt, pose=pose, velocity=velocity, tau=tau, wheel_torques=wheel_torques,
                steering=steering, steering_rates=steering_rates, method=method, progress=progress, backend=backend,
                constraint_forces=True,
            ).robot(0)
        return simulate_wheeled(
            model, duration=duration, dt=dt, pose=pose, velocity=velocity, tau=tau, wheel_torques=wheel_torques,
            steering=steering, steering_rates=steering_rates, method=method, rtol=rtol, atol=atol, progress=progress,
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
        raise ValueError(f"coordinates: expected one of {sorted(kernels.COORDINATES)}, got {coordinates!r}")
    if not isinstance(method, Integrator) and method in kernels.METHODS and isinstance(signal, (Constant, InputTable)):
        # the fused kernels: the same numbers as simulate_batch for one robot
        from .batch import simulate_batch

        batch = simulate_batch(
            model, duration=duration, dt=dt, pose=eta0, velocity=xi0, tau=signal, method=method,
            coordinates=coordinates, progress=progress, backend=backend,
        )  # fmt: skip
        return batch.robot(0)
    if backend not in ("auto", "numba", "numpy"):
        raise ValueError(f"backend: expected one of ['auto', 'numba', 'numpy'], got {backend!r}")
    t = time_grid(duration, dt)
    coords = kernels.COORDINATES[coordinates]
    m, I, xb, yb = float(model.mass), float(model.inertia), float(model.x_bc), float(model.y_bc)

    def f(time, y):
        # body: eta_dot = J(psi) xi, xi_dot = D^-1 (tau - n(xi));  centroidal: see wmrdyn.kernels
        x = kernels.body_state(xb, yb, *y) if coords == kernels.CENTROIDAL else y
        tau_t = signal(time, np.array(x[:3]), np.array(x[3:]))
        return np.array(kernels.state_rate(coords, m, I, xb, yb, *y, *tau_t))

    y0 = np.concatenate([eta0, xi0])
    if coords == kernels.CENTROIDAL:
        y0 = np.array(kernels.centroidal_state(xb, yb, *y0))
    bar = Progress(len(t) - 1, progress)
    try:
        Y = integrator.integrate(f, t, y0, on_step=bar.update)
    finally:
        bar.close()
    if not np.all(np.isfinite(Y)):
        k = int(np.argmax(~np.all(np.isfinite(Y), axis=1)))
        raise FloatingPointError(f"the simulation diverged: non-finite state at t={t[k]}")
    if coords == kernels.CENTROIDAL:
        Y = np.stack(kernels.body_state(xb, yb, *Y.T), axis=-1)
    pose_t, vel_t = Y[:, :3], Y[:, 3:]
    tau_t = np.array([signal(tk, pk, vk) for tk, pk, vk in zip(t, pose_t, vel_t)])
    return Trajectory(t=t, pose=pose_t, velocity=vel_t, tau=tau_t, kinetic_energy=model.kinetic_energy(vel_t))
