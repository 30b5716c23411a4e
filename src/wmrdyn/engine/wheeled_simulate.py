"""Simulation of a wheeled robot: integrate its pose, body velocity, steering and castor angles in time.

State y = (eta, xi, s, c): pose eta = (x, y, psi) of B in I, body velocity xi in B, steering states s
and castor angles c. Its rates:

    eta_dot = J(psi) xi
    xi_dot  = the constrained dynamics (:meth:`wmrdyn.WheeledRobot.forward_dynamics`)
    s_dot   = the steering-rate input
    c_dot   = each castor's own rate, c(beta) . xi

The steering reaction needs s_ddot, the rate of the steering input (``_steering_input_rate``):
0 for a constant, the slope of the segment that starts at t for a table (piecewise linear; 0 outside
its range), and 0 for a callable (its derivative is not known: the reaction's part I_yaw beta'(s)
s_ddot is then left out, the part I_yaw beta''(s) s_dot^2 is kept; give a table for the exact reaction).

:func:`wmrdyn.simulate` calls :func:`simulate_wheeled` for a :class:`~wmrdyn.WheeledRobot`.
"""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from .inputs import Constant, InputTable, as_input
from .integrators import get_integrator
from ..wheeled.robot import WheeledRobot, _check_admissible
from .trajectory import Trajectory

__all__ = ["simulate_wheeled"]


def _steering_input_rate(signal, t) -> np.ndarray:
    """s_ddot [rad/s^2], shape (k,): the rate of the steering input ``signal`` at time ``t`` [s].

    Parameters
    ----------
    signal : Constant, InputTable or callable
        The steering-rate input (from :func:`wmrdyn.engine.inputs.as_input`).
    t : float
        Time [s].

    Returns
    -------
    ndarray, shape (k,)
        0 for a constant or a callable; for a table the slope of its segment that starts at or
        before ``t`` (the right-hand derivative), 0 before its first and from its last time on.
    """
    if isinstance(signal, InputTable) and signal.times.size > 1:
        times = signal.times
        if t < times[0] or t >= times[-1]:
            return np.zeros(signal.values.shape[-1])
        j = int(np.searchsorted(times, t, side="right") - 1)
        return (signal.values[j + 1] - signal.values[j]) / (times[j + 1] - times[j])
    size = signal.value.shape[-1] if isinstance(signal, Constant) else signal.size
    return np.zeros(size)


def simulate_wheeled(
    robot: WheeledRobot,
    *,
    duration: float,
    dt: float,
    pose=(0.0, 0.0, 0.0),
    velocity=(0.0, 0.0, 0.0),
    tau=(0.0, 0.0, 0.0),
    wheel_torques=None,
    steering=None,
    steering_rates=None,
    method="rk4",
    rtol: float | None = None,
    atol: float | None = None,
    progress: bool | None = None,
    save_every: int = 1,
) -> Trajectory:
    """Simulate one wheeled robot from an admissible initial state under wheel torques.

    Parameters
    ----------
    robot : WheeledRobot
        The robot (scalar chassis parameters: one robot).
    duration : float
        Simulated time [s], > 0.
    dt : float
        Step of the fixed-step methods and sampling interval of the output [s], > 0.
    pose : array_like, shape (3,)
        Initial eta = (x [m], y [m], psi [rad]) of B in I.
    velocity : array_like, shape (3,)
        Initial xi = (u [m/s], v [m/s], r [rad/s]) in B; it must satisfy the wheel constraints,
        A xi = 0, at the initial steering.
    tau : array_like (3,), InputTable, (times, values) or callable
        A further force on the body besides the wheels (F_x, F_y [N] in B, M_z [N m]); default 0.
    wheel_torques : array_like (n_inputs,), InputTable, (times, values) or callable, optional
        Torques of the driven wheels [N m], in the robot's order: constant, a table, or
        ``wheel_torques(t, pose, velocity) -> (n_inputs,)``; default 0.
    steering : array_like, shape (k,), optional
        Initial steering states s [rad] (default 0); only for robots with steerable wheels.
    steering_rates : array_like (k,), InputTable, (times, values) or callable, optional
        The steering input s_dot [rad/s], like ``wheel_torques``; default 0.
    method : {"rk4", "euler", "rk45"} or Integrator
        The integrator, as for the rigid body.
    rtol, atol : float, optional
        Tolerances of ``rk45``.
    progress : bool or None
        Progress bar on stderr for long runs (None: only on a terminal).
    save_every : int
        Keep every ``save_every``-th step's sample (>= 1, default 1) and always the final state, as
        :func:`wmrdyn.simulate` does.

    Returns
    -------
    Trajectory
        ``tau`` holds B w + tau, the force of the wheel torques (and of ``tau``) on the body, so that
        ``Trajectory.work`` is their work; ``kinetic_energy`` includes the wheel spins. ``extra``
        holds ``wheel_torques`` (T, n_inputs) [N m], ``wheel_rates`` (T, n_wheels) [rad/s],
        ``constraint_forces`` (T, n_constraints) [N], and where the robot has them ``steering``
        and ``steering_rates`` (T, k), ``steering_angles`` (T, n_steerable) [rad] of the steered
        wheels, ``castor_angles`` (T, n_castors) [rad].
    """
    if not isinstance(robot, WheeledRobot):
        raise TypeError(f"robot: expected a WheeledRobot, got {type(robot).__name__}")
    if robot.body.batch_shape != ():
        raise ValueError(f"robot: simulate takes one robot, got parameters of batch shape {robot.body.batch_shape}")
    eta0 = check.vector("pose", pose, 3)
    xi0 = check.vector("velocity", velocity, 3)
    if eta0.shape != (3,) or xi0.shape != (3,):
        raise ValueError(f"pose, velocity: expected shape (3,), got {eta0.shape} and {xi0.shape}")
    k, nc = robot.steering_size, robot.n_castors
    if k == 0 and steering_rates is not None:
        raise ValueError(f"steering_rates: this robot has no steerable wheels, got {check._show(steering_rates)}")
    s0 = robot._steering(steering)
    if s0.shape != (k,):
        raise ValueError(f"steering: expected shape ({k},), got {s0.shape}")
    torque = as_input(np.zeros(robot.n_inputs) if wheel_torques is None else wheel_torques, name="wheel_torques", size=robot.n_inputs)
    rate = as_input(np.zeros(k) if steering_rates is None else steering_rates, name="steering_rates", size=k)
    force = as_input(tau, name="tau", size=3)
    _check_admissible(robot, xi0, s0)
    integrator = get_integrator(method, rtol=rtol, atol=atol)
    from .simulate import _integrate_saved, _save_every, _saved_count, _saved_steps, _step_plan, _step_times

    save_every = _save_every(save_every, least=1)
    n_steps, dt, duration = _step_plan(duration, dt)
    n_c = robot.n_constraints
    values = 10 + robot.n_inputs + robot.n_wheels + n_c + 2 * k + 2 * len(robot._steerable) + nc + (6 + k + nc)
    check.check_run_size(_saved_count(n_steps, save_every), 1, values, duration=duration, dt=dt, save_every=save_every)
    index = _saved_steps(n_steps, save_every)
    t = _step_times(index, dt, n_steps, duration)
    i_xi, i_s, i_c = slice(3, 6), slice(6, 6 + k), slice(6 + k, 6 + k + nc)

    def f(time, y):
        if not np.all(np.isfinite(y)):  # diverged: the run is reported after it, in one message
            return np.full_like(y, np.nan)
        # the callables get copies of eta and xi (wmrdyn.engine.inputs)
        eta, xi, s = y[:3], y[i_xi], y[i_s]
        s_dot = rate(time, eta, xi)
        s_ddot = _steering_input_rate(rate, time) if k else None
        xi_dot, _ = robot._accelerations(xi, torque(time, eta, xi), s, s_dot, force(time, eta, xi), s_ddot)
        c, sn = np.cos(y[2]), np.sin(y[2])
        out = np.empty_like(y)
        # eta_dot = J(psi) xi
        out[0] = c * xi[0] - sn * xi[1]
        out[1] = sn * xi[0] + c * xi[1]
        out[2] = xi[2]
        out[i_xi] = xi_dot
        out[i_s] = s_dot
        if nc:
            out[i_c] = robot._castor_rates(xi, y[i_c])
        return out

    y0 = np.concatenate([eta0, xi0, s0, np.zeros(nc)])
    with np.errstate(all="ignore"):  # a diverging run is reported in one message
        Y = _integrate_saved(integrator, f, y0, index, dt, n_steps, duration, progress)
        names = ["pose", "velocity"] + (["steering"] if k else []) + (["castor_angles"] if nc else [])
        parts = [Y[:, :3], Y[:, 3:6]] + ([Y[:, i_s]] if k else []) + ([Y[:, i_c]] if nc else [])
        states = dict(zip(names, parts))
        check.check_saved(t, states, batch=False)  # before the inputs and the KKT solve see them
        traj = _trajectory(robot, t, Y, torque, rate, force)
    check.check_saved(t, {**states, "tau": traj.tau, "kinetic_energy": traj.kinetic_energy, **traj.extra}, batch=False)
    return traj


def _trajectory(robot: WheeledRobot, t, Y, torque, rate, force) -> Trajectory:
    k, nc = robot.steering_size, robot.n_castors
    pose, xi, s, c = Y[:, :3], Y[:, 3:6], Y[:, 6:6 + k], Y[:, 6 + k:6 + k + nc]
    w = np.array([torque(tk, pk, vk) for tk, pk, vk in zip(t, pose, xi)]).reshape(len(t), robot.n_inputs)
    s_dot = np.array([rate(tk, pk, vk) for tk, pk, vk in zip(t, pose, xi)]).reshape(len(t), k)
    tau = np.array([force(tk, pk, vk) for tk, pk, vk in zip(t, pose, xi)]).reshape(len(t), 3)
    s_ddot = np.array([_steering_input_rate(rate, tk) for tk in t]).reshape(len(t), k) if k else None
    xi_dot, lam = robot._accelerations(xi, w, s, s_dot, tau, s_ddot)
    B = robot.input_matrix(s if k else None)
    applied = (B @ w[..., None])[..., 0] + tau  # tau = B w + tau_ext, so Trajectory.work is their work
    extra = {"wheel_torques": w, "wheel_rates": robot._rates(xi, s if k else None, c if nc else None)}
    if robot.n_constraints:
        extra["constraint_forces"] = lam
    if k:
        extra["steering"] = s
        extra["steering_rates"] = s_dot
        extra["steering_angles"] = robot.steering_angles(s)
        extra["steering_torques"] = robot._steering_torques(xi_dot, s, s_dot, s_ddot)
    if nc:
        extra["castor_angles"] = c
    T = robot._energy(xi, s if k else None, s_dot if k else None)
    return Trajectory(t=t, pose=pose, velocity=xi, tau=applied, kinetic_energy=T, extra=extra)
