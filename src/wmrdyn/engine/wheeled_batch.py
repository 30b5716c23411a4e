"""Batched simulation of wheeled robots: N robots of one wheel layout under their wheel torques.

The N robots are one :class:`~wmrdyn.wheeled.robot.WheeledRobot` whose chassis is a
:class:`~wmrdyn.model.body.RigidBody` with parameters of shape (N,) (mass, yaw inertia, centroid per
robot); the wheels, and so the geometry and the wheel inertias, are shared. (A list of robots is not
taken: stack their chassis parameters into one RigidBody instead.) :func:`wmrdyn.simulate_batch`
calls :func:`simulate_wheeled_batch` for such a model.

Two paths, both the constrained dynamics of :mod:`wmrdyn.wheeled.robot`:

- Fixed geometry (no steerable wheels and no castors: differential drive, mecanum, omni, any layout
  of fixed standard and Swedish wheels): the dynamics reduce exactly to the k = degree-of-mobility
  coordinates z of xi = S z, M_r z_dot + S^T n(S z) = S^T (B w + tau) with M_r = S^T D_w S (derived in
  :mod:`wmrdyn.engine.wheeled_kernels`), integrated in fused compiled kernels (or their NumPy twin).
  The constraints A xi = A S z = 0 hold at every sample to rounding.
- Steering or castors (car-like, tricycles, castor drives): the state (eta, xi, s, c) is integrated
  with the very arithmetic of :func:`~wmrdyn.engine.wheeled_simulate.simulate_wheeled` (KKT solve of
  :meth:`~wmrdyn.WheeledRobot.forward_dynamics`, the same RK4 or Euler step), vectorized over the N
  robots in NumPy. (Castors are massless and leave the body dynamics alone, but their angles are
  states, which the reduced kernel does not carry.)

Either way the result is what :func:`~wmrdyn.engine.wheeled_simulate.simulate_wheeled` gives each robot,
to rounding: tau holds B w + tau, kinetic_energy the body's and wheel spins' energy, ``extra`` the
wheel torques, the wheel rates and the steering and castor states.
"""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ._progress import Progress
from .batch import (
    _CHUNK_ROBOT_STEPS,
    _CHUNK_TABLE_STEPS,
    BatchTrajectory,
    _advance,
    _backend,
    _certified,
    _choice,
    _kernel_array,
    _kernel_calls,
    _label,
    _numba_threads,
    _save_every,
    _saved_count,
    _saved_steps,
    _state_input,
    _step_plan,
    _step_times,
    _tau_input,
    _threads,
)
from ..wheeled.robot import WheeledRobot, _check_admissible, _mtv, _mv

__all__ = ["simulate_wheeled_batch", "uses_reduced_kernel", "reduced_dynamics"]

_CONSTRAINED_CHUNK = 1 << 12  # steps whose inputs the constrained NumPy path fetches at once
_POST_ROBOT_SAMPLES = 1 << 16  # robot-samples per block of the after-the-fact quantities (bounds memory)


def uses_reduced_kernel(robot: WheeledRobot) -> bool:
    """Whether ``robot`` runs in the fused mobility-coordinate kernels: no steering states, no castors.

    Parameters
    ----------
    robot : WheeledRobot
        The robot (or N robots of one layout).
    """
    return robot.steering_size == 0 and robot.n_castors == 0


def reduced_dynamics(robot: WheeledRobot):
    """(S, M_r, S^T B) of a robot of fixed geometry: M_r z_dot + S^T n(S z) = S^T (B w + tau), xi = S z.

    Parameters
    ----------
    robot : WheeledRobot
        A robot without steering states (its chassis may be batched, shape (N,)).

    Returns
    -------
    S : ndarray, shape (3, k)
        The mobility matrix (orthonormal columns spanning the admissible xi; S^T A^T = 0).
    M_r : ndarray, shape (..., k, k)
        S^T D_w S [kg, kg m, kg m^2]: the reduced mass matrix, body and wheel spins.
    G : ndarray, shape (k, n_inputs)
        S^T B: the reduced generalized force of unit wheel torques [1/m, 1/m, 1].
    """
    if robot.steering_size:
        raise ValueError(f"robot: the reduction to constant mobility coordinates needs fixed geometry, got {robot.steering_size} steering states")
    S = robot.mobility_matrix()
    D = robot._fixed_terms.D
    return S, S.T @ D @ S, S.T @ robot.input_matrix()


def simulate_wheeled_batch(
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
    method: str = "rk4",
    coordinates: str | None = None,
    save_every: int = 1,
    threads: int | None = None,
    progress: bool | None = None,
    backend: str = "auto",
    constraint_forces: bool = False,
) -> BatchTrajectory:
    """Simulate N wheeled robots of one layout at once, with fixed steps (see the module).

    Parameters
    ----------
    robot : WheeledRobot
        The robots: chassis parameters scalars (shared) or of shape (N,); one wheel layout.
    duration : float
        Simulated time [s], > 0.
    dt : float
        Step [s], > 0; the steps fall at 0, dt, 2 dt, ... and the last one ends at ``duration``.
    pose : array_like, shape (3,) or (N, 3)
        Initial eta = (x [m], y [m], psi [rad]) of B in I.
    velocity : array_like, shape (3,) or (N, 3)
        Initial xi = (u [m/s], v [m/s], r [rad/s]) in B; admissible, A xi = 0 at the initial steering.
    tau : array_like or InputTable
        A further force on the body: F_x, F_y [N] along B, M_z [N m] about B; shape (3,) or (N, 3),
        a table (T, N|1, 3) at the T = steps + 1 step times (piecewise linear), or an InputTable.
    wheel_torques : array_like or InputTable, optional
        The driven wheels' torques w [N m], in the robot's order: shape (n_inputs,) or (N, n_inputs),
        a table (T, N|1, n_inputs), or an InputTable (default 0).
    steering : array_like, shape (k,) or (N, k), optional
        Initial steering states s [rad] (default 0); only for robots with steerable wheels.
    steering_rates : array_like or InputTable, optional
        The steering input s_dot [rad/s]: shape (k,) or (N, k), a table (T, N|1, k), or an
        InputTable (default 0); only for robots with steerable wheels.
    method : {"rk4", "euler"}
        Classical RK4 (order 4) or explicit Euler (order 1).
    coordinates : {"body"} or None
        The wheeled robot integrates its pose eta in I and its admissible body velocity (fixed
        geometry: the mobility coordinates z of xi = S z); ``"body"`` or None (default) say so.
    save_every : int
        Save every ``save_every``-th step (>= 1) and the final state; 0 keeps only the final state.
    threads : int, optional
        The most threads of the compiled kernels (default all); the NumPy paths ignore it.
    progress : bool or None
        Progress bar on stderr for long runs (None: only on a terminal).
    backend : {"auto", "numba", "numpy"}
        For fixed geometry: the compiled kernels, their NumPy twin (the same numbers), or the first
        available. Robots with steering or castors take the batched NumPy path for every backend.
    constraint_forces : bool
        Also record lambda [N] (N, K, n_constraints) in ``extra["constraint_forces"]`` (default False).

    Returns
    -------
    BatchTrajectory
        t (K,); pose, velocity (N, K, 3); tau = B w + tau (N, K, 3) in B; kinetic_energy (N, K) [J]
        with the wheel spins; extra ``wheel_torques`` (N, K, n_inputs) [N m], ``wheel_rates``
        (N, K, n_wheels) [rad/s], and where they exist ``constraint_forces`` (if asked for),
        ``steering``, ``steering_rates`` (N, K, k), ``steering_angles`` (N, K, n_steerable) [rad],
        ``castor_angles`` (N, K, n_castors) [rad].
    """
    from . import kernels

    if not isinstance(robot, WheeledRobot):
        raise TypeError(f"model: expected a WheeledRobot, got {type(robot).__name__}")
    if len(robot.body.batch_shape) > 1:
        raise ValueError(f"model: expected chassis parameters of shape () or (N,), got batch shape {robot.body.batch_shape}")
    method_id = _choice("method", method, kernels.METHODS)
    if coordinates not in (None, "body"):
        raise ValueError(
            "coordinates: a WheeledRobot integrates its pose and admissible body velocity; "
            f"expected 'body' or None, got {check._show(coordinates)}"
        )
    backend = _backend(backend, kernels)
    save_every = _save_every(save_every)
    threads = _threads(threads, kernels)
    if not isinstance(constraint_forces, (bool, np.bool_)):
        raise ValueError(f"constraint_forces: expected True or False, got {check._show(constraint_forces)}")
    n_steps, h, h_last = _step_plan(duration, dt)

    k = robot.steering_size
    eta0 = _state_input("pose", pose)
    xi0 = _state_input("velocity", velocity)
    if k == 0:
        for name, value in (("steering", steering), ("steering_rates", steering_rates)):
            if value is not None:
                raise ValueError(f"{name}: this robot has no steerable wheels, got {check._show(value)}")
        s0 = np.zeros(0)
    else:
        s0 = check.vector("steering", np.zeros(k) if steering is None else steering, k)
        if s0.ndim > 2:
            raise ValueError(f"steering: expected shape ({k},) or (N, {k}), got {s0.shape}")
    inputs = {
        "tau": _tau_input(tau, duration, dt, n_steps),
        "wheel_torques": _tau_input(
            np.zeros(robot.n_inputs) if wheel_torques is None else wheel_torques, duration, dt, n_steps,
            name="wheel_torques", size=robot.n_inputs,
        ),  # fmt: skip
    }
    if k:
        rates = np.zeros(k) if steering_rates is None else steering_rates
        inputs["steering_rates"] = _tau_input(rates, duration, dt, n_steps, name="steering_rates", size=k)
    N = _robot_count(robot, eta0, xi0, s0, inputs)
    per_robot = xi0.ndim == 2 or (k > 0 and s0.ndim == 2)  # the robots start from states of their own
    eta0 = np.broadcast_to(eta0, (N, 3))
    xi0 = np.broadcast_to(xi0, (N, 3))
    s0 = np.broadcast_to(s0, (N, k))
    _check_admissible(robot, xi0, s0, per_robot=per_robot and N > 1)

    fixed = uses_reduced_kernel(robot)
    n_c = robot.n_constraints if constraint_forces else 0
    values = 10 + robot.n_inputs + robot.n_wheels + n_c + 2 * k + 2 * len(robot._steerable) + robot.n_castors
    if not fixed:  # the state samples, of which pose and velocity are copies
        values += 6 + k + robot.n_castors
    K = _saved_count(n_steps, save_every)
    check.check_run_size(K, N, values, duration=float(duration), dt=float(dt), save_every=save_every)
    index = _saved_steps(n_steps, save_every)
    t = _step_times(index, float(dt), n_steps, float(duration))
    plan = dict(n_steps=n_steps, h=h, h_last=h_last, save_every=save_every, progress=progress)
    with np.errstate(all="ignore"):  # a diverging run is reported in one message
        if fixed:
            out = _run_reduced(robot, N, eta0, xi0, inputs, method_id, backend, threads, kernels, **plan)
        else:
            out = _run_constrained(robot, N, eta0, xi0, s0, inputs, method_id, index.size, **plan)
        states = {"pose": out["pose"], "velocity": out["velocity"]}
        certified = _certified(out["state"], ("pose", "velocity", "wheel_rates")) if fixed else ()
        if not fixed:  # before the KKT solves of the samples see them
            check.check_saved(t, states, batch=True)
        at = {name: _sampled(entry, index, t) for name, entry in inputs.items()}  # (Nt, K or 1, size)
        if k:
            at["steering_accelerations"] = _input_slope(inputs["steering_rates"], index, n_steps, float(dt), float(duration))
        try:
            if fixed:
                tau_saved, kinetic_energy, extra = _fixed_samples(robot, N, out, at, constraint_forces)
            else:
                tau_saved, kinetic_energy, extra = _steered_samples(robot, N, out, at, constraint_forces)
        except np.linalg.LinAlgError:  # a solve on a state of infinities
            check.check_saved(t, states, batch=True)
            raise
    check.check_saved(t, {**states, "tau": tau_saved, "kinetic_energy": kinetic_energy, **extra}, batch=True, certified=certified)
    return BatchTrajectory(t=t, pose=out["pose"], velocity=out["velocity"], tau=tau_saved, kinetic_energy=kinetic_energy, extra=extra)


# -- fixed geometry: the fused kernels in mobility coordinates ------------------------------------


def _run_reduced(robot, N, eta0, xi0, inputs, method_id, backend, threads, kernels, *, n_steps, h, h_last, save_every, progress):
    from . import wheeled_kernels as wk

    S, M, G = reduced_dynamics(robot)
    dm = S.shape[1]
    # pad to three mobility coordinates: zero columns of S, zero rows and columns of M_r^-1
    Sp = np.zeros((3, 3))
    Sp[:, :dm] = S
    Gp = np.zeros((3, robot.n_inputs))
    Gp[:dm] = G
    Mp = np.zeros((N, 3, 3))
    Mi = np.zeros((N, 3, 3))
    Mp[:, :dm, :dm] = M
    Mi[:, :dm, :dm] = np.linalg.inv(np.broadcast_to(M, (N, dm, dm)))
    Mi = 0.5 * (Mi + np.swapaxes(Mi, -1, -2))  # the kernels read its upper triangle
    body = robot.body
    upper = ([0, 0, 0, 1, 1, 2], [0, 1, 2, 1, 2, 2])
    params = np.ascontiguousarray(np.concatenate(
        [np.stack(np.broadcast_arrays(body.mass, body.x_bc, body.y_bc, np.empty(N))[:3], axis=-1),
         Mi[:, upper[0], upper[1]], Mp[:, upper[0], upper[1]]], axis=-1), dtype=np.float64)  # fmt: skip
    S_rows = np.ascontiguousarray(Sp.reshape(9))
    H = robot.wheel_rate_matrix()  # (n_wheels, 3): phi_dot = H xi
    rate_rows = np.ascontiguousarray(H @ Sp)

    # q = S^T (B w + tau), the reduced generalized force, at the step times and half steps
    w_in, f_in = inputs["wheel_torques"], inputs["tau"]
    width = max(w_in.width, f_in.width)
    no_mids = np.empty((0, width, 3))

    def reduced_force(k0, n):
        """q at the step times of steps k0 .. k0+n (n + 1 rows, or 1 for constant inputs) and at
        their half steps (n rows, or none where the kernels take the mean of the nodes)."""
        w_nodes, f_nodes = w_in.nodes(k0, n), f_in.nodes(k0, n)
        q_nodes = _kernel_array(w_nodes @ Gp.T + f_nodes @ Sp)
        if not (w_in.sampled or f_in.sampled):
            return q_nodes, no_mids
        q_mids = _mids(w_nodes, w_in.mids(k0, n)) @ Gp.T + _mids(f_nodes, f_in.mids(k0, n)) @ Sp
        return q_nodes, _kernel_array(np.broadcast_to(q_mids, (n, width, 3)))

    z0 = xi0 @ Sp  # S^T xi0
    state = np.ascontiguousarray(np.concatenate([eta0, z0], axis=-1))
    comp = np.zeros_like(state)
    K = _saved_steps(n_steps, save_every).size
    out_pose, out_vel, out_energy = np.empty((N, K, 3)), np.empty((N, K, 3)), np.empty((N, K))
    out_rates = np.empty((N, K, H.shape[0]))
    energy0 = wk.saved_values(tuple(params.T), tuple(S_rows), *z0.T)[3]
    check.check_saved(np.zeros(1), {"kinetic_energy": np.broadcast_to(energy0, (N,))[:, None]}, batch=True)
    if save_every > 0:
        out_pose[:, 0] = eta0
        out_vel[:, 0] = xi0
        out_energy[:, 0] = energy0
        out_rates[:, 0] = xi0 @ H.T

    advance = None
    chunk = max(1, _CHUNK_ROBOT_STEPS // N)
    if w_in.sampled or f_in.sampled:
        chunk = min(chunk, _CHUNK_TABLE_STEPS)
    constant = w_in.constant and f_in.constant
    if constant:
        forces = reduced_force(0, n_steps)
    bar = Progress(n_steps, progress, label=_label(N))
    try:
        with _numba_threads(threads if backend != "numpy" else None, kernels):
            for k0, n, every, final, slot in _kernel_calls(n_steps, save_every, chunk):
                last = k0 + n == n_steps
                nodes, mids = forces if constant else reduced_force(k0, n)
                args = (params, S_rows, rate_rows, state, comp, nodes, mids, method_id, n, h, h_last if last else h,
                        every, final, out_pose, out_vel, out_energy, out_rates, slot)  # fmt: skip
                if advance is None:
                    advance = _advance(wk, backend, args, n_steps=n_steps, n_robots=N, progress=progress)
                advance(*args)
                bar.update(k0 + n)
    finally:
        bar.close()
    return dict(state=state, pose=out_pose, velocity=out_vel, kinetic_energy=out_energy, wheel_rates=out_rates)


def _sampled(entry, index, t):
    """An input at the saved steps, shape (Nt, K, size), or (Nt, 1, size) for a constant one."""
    if entry.constant:
        return np.swapaxes(entry.values, 0, 1)
    return np.swapaxes(entry.at(index, t), 0, 1)


def _input_slope(entry, index, n_steps, dt, duration):
    """The slope of an input over the step that starts at each saved step (the last: the step that
    ends there), shape (Nt, K or 1, size): s_ddot of the steering input at the samples."""
    if entry.constant:
        return np.zeros_like(np.swapaxes(entry.values, 0, 1))
    a = np.minimum(index, n_steps - 1)
    ta, tb = _step_times(a, dt, n_steps, duration), _step_times(a + 1, dt, n_steps, duration)
    slope = (entry.at(a + 1, tb) - entry.at(a, ta)) / (tb - ta)[:, None, None]
    return np.swapaxes(slope, 0, 1)


def _mids(nodes, mids):
    """The input at the half steps: the given values, or the mean of the neighbouring nodes."""
    if mids is not None:
        return mids
    if nodes.shape[0] == 1:
        return nodes
    return 0.5 * (nodes[:-1] + nodes[1:])


def _fixed_samples(robot, N, out, at, constraint_forces):
    """(tau = B w + tau, kinetic energy, extra) at the samples of a run of the reduced kernels."""
    B = robot.input_matrix()  # (3, n_inputs)
    w, f = at["wheel_torques"], at["tau"]
    xi = out["velocity"]
    K = xi.shape[1]
    # tau = B w + tau_ext, on the inputs as given (a constant stays one row, broadcast to the samples)
    applied = np.broadcast_to(_matvec(w, B.T) + f, (N, K, 3))
    extra = {"wheel_torques": np.broadcast_to(w, (N, K, robot.n_inputs)), "wheel_rates": out["wheel_rates"]}
    if constraint_forces and robot.n_constraints:
        # lambda after the fact, with the robot's own KKT solve (samples first, robots second)
        w, f = (np.swapaxes(np.broadcast_to(x, (x.shape[0], K, x.shape[2])), 0, 1) for x in (w, f))
        lam = robot._accelerations(np.swapaxes(xi, 0, 1), w, np.zeros(0), np.zeros(0), f)[1]
        extra["constraint_forces"] = np.ascontiguousarray(np.swapaxes(lam, 0, 1))
    return applied, out["kinetic_energy"], extra


def _matvec(x, M):
    """x @ M for x (..., a) and M (a, b), as one matrix product over all leading entries."""
    if x.shape[-1] == 0:  # a robot without driven wheels
        return np.zeros(x.shape[:-1] + (M.shape[-1],))
    return (np.reshape(x, (-1, x.shape[-1])) @ M).reshape(x.shape[:-1] + (M.shape[-1],))


# -- steering or castors: the constrained dynamics of simulate_wheeled, vectorized over the robots --


def _run_constrained(robot, N, eta0, xi0, s0, inputs, method_id, K, *, n_steps, h, h_last, save_every, progress):
    from . import kernels

    k, nc = robot.steering_size, robot.n_castors
    i_xi, i_s, i_c = slice(3, 6), slice(6, 6 + k), slice(6 + k, 6 + k + nc)
    names = ["wheel_torques", "tau"] + (["steering_rates"] if k else [])

    def f(y, w, tau, s_dot, s_ddot=None):
        # a robot whose state is no longer finite keeps a NaN rate (its divergence is reported after
        # the run) and is computed on zeros, so that the wheels' angle checks do not stop the others
        bad = ~np.all(np.isfinite(y), axis=1)
        if np.any(bad):
            out = f(np.where(bad[:, None], 0.0, y), w, tau, s_dot, s_ddot)
            out[bad] = np.nan
            return out
        xi, s = y[:, i_xi], y[:, i_s]
        xi_dot, _ = robot._accelerations(xi, w, s, s_dot, tau, s_ddot)
        c, sn = np.cos(y[:, 2]), np.sin(y[:, 2])
        out = np.empty_like(y)
        # eta_dot = J(psi) xi
        out[:, 0] = c * xi[:, 0] - sn * xi[:, 1]
        out[:, 1] = sn * xi[:, 0] + c * xi[:, 1]
        out[:, 2] = xi[:, 2]
        out[:, i_xi] = xi_dot
        out[:, i_s] = s_dot
        if nc:
            out[:, i_c] = robot._castor_rates(xi, y[:, i_c])
        return out

    def stage_inputs(chunk, j):
        """(start, half step, end) values of each input over step j of a chunk of (nodes, mids)."""
        start, half, end = [], [], []
        for nodes, mids in chunk:
            table = nodes.shape[0] > 1
            a, b = (nodes[j], nodes[j + 1]) if table else (nodes[0], nodes[0])
            start.append(a)
            end.append(b)
            half.append(mids[j] if mids is not None else (0.5 * (a + b) if table else a))
        if not k:
            start.append(np.zeros(0)), half.append(np.zeros(0)), end.append(np.zeros(0))
        return start, half, end

    y = np.concatenate([eta0, xi0, s0, np.zeros((N, nc))], axis=-1)
    states = np.empty((N, K, y.shape[1]))
    slot = 0
    if save_every > 0:
        states[:, 0] = y
        slot = 1
    bar = Progress(n_steps, progress, label=_label(N))
    try:
        with np.errstate(over="ignore", invalid="ignore"):  # a diverging run is reported by the caller
            for k0 in range(0, n_steps, _CONSTRAINED_CHUNK):
                n = min(_CONSTRAINED_CHUNK, n_steps - k0)
                chunk = [(inputs[name].nodes(k0, n), inputs[name].mids(k0, n)) for name in names]
                for step in range(k0, k0 + n):
                    hk = h_last if step == n_steps - 1 else h
                    F1, F2, F4 = stage_inputs(chunk, step - k0)
                    if k:  # s_ddot over the step: the slope of the steering input, (s_dot(t + h) - s_dot(t)) / h
                        s_ddot = (F4[2] - F1[2]) / hk
                        F1, F2, F4 = F1 + [s_ddot], F2 + [s_ddot], F4 + [s_ddot]
                    if method_id == kernels.EULER:
                        # y+ = y + h f(t, y)
                        y = y + hk * f(y, *F1)
                    else:
                        # the classical RK4, as wmrdyn.engine.integrators.RK4.step
                        k1 = f(y, *F1)
                        k2 = f(y + 0.5 * hk * k1, *F2)
                        k3 = f(y + 0.5 * hk * k2, *F2)
                        k4 = f(y + hk * k3, *F4)
                        y = y + (hk / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
                    if (save_every > 0 and (step + 1) % save_every == 0) or (step == n_steps - 1 and slot < K):
                        states[:, slot] = y
                        slot += 1
                    bar.update(step + 1)
    finally:
        bar.close()
    return dict(state=y, states=states, pose=np.ascontiguousarray(states[:, :, :3]), velocity=np.ascontiguousarray(states[:, :, 3:6]))


def _steered_samples(robot, N, out, at, constraint_forces):
    """(tau = B w + tau, kinetic energy, extra) at the samples of the constrained NumPy path."""
    k, nc = robot.steering_size, robot.n_castors
    states = out["states"]
    K = states.shape[1]
    w = np.broadcast_to(at["wheel_torques"], (N, K, robot.n_inputs))
    f = np.broadcast_to(at["tau"], (N, K, 3))
    s_dot = np.broadcast_to(at["steering_rates"], (N, K, k)) if k else np.zeros((N, K, 0))
    s_ddot = np.broadcast_to(at["steering_accelerations"], (N, K, k)) if k else None
    applied = np.empty((N, K, 3))
    energy = np.empty((N, K))
    extra = {"wheel_torques": w, "wheel_rates": np.empty((N, K, robot.n_wheels))}
    if constraint_forces and robot.n_constraints:
        extra["constraint_forces"] = np.empty((N, K, robot.n_constraints))
    if k:
        extra["steering"] = np.ascontiguousarray(states[:, :, 6 : 6 + k])
        extra["steering_rates"] = s_dot
        extra["steering_angles"] = robot.steering_angles(extra["steering"])
        extra["steering_torques"] = np.empty((N, K, len(robot._steerable)))
    if nc:
        extra["castor_angles"] = np.ascontiguousarray(states[:, :, 6 + k :])
    # in blocks of samples, each laid out samples first and robots second (the chassis' batch axis last)
    block = max(1, _POST_ROBOT_SAMPLES // N)
    for a in range(0, K, block):
        part = slice(a, min(K, a + block))
        Y = np.swapaxes(states[:, part], 0, 1)
        xi, s, c = Y[..., 3:6], Y[..., 6 : 6 + k], Y[..., 6 + k :]
        wp, fp, sdp = (np.swapaxes(x[:, part], 0, 1) for x in (w, f, s_dot))
        T = robot._terms(s)
        # tau = B w + tau_ext;  T = 1/2 xi^T D_w xi
        applied[:, part] = np.swapaxes(_mtv(T.H[..., robot._driven_rows, :], wp) + fp, 0, 1)
        energy[:, part] = np.swapaxes(robot._energy(xi, s if k else None, sdp if k else None), 0, 1)
        extra["wheel_rates"][:, part] = np.swapaxes(robot._rates(xi, s if k else None, c if nc else None), 0, 1)
        if "constraint_forces" in extra or k:
            sddp = np.swapaxes(s_ddot[:, part], 0, 1) if k else None
            xi_dot, lam = robot._accelerations(xi, wp, s, sdp, fp, sddp)
            if "constraint_forces" in extra:
                extra["constraint_forces"][:, part] = np.swapaxes(lam, 0, 1)
            if k:
                extra["steering_torques"][:, part] = np.swapaxes(robot._steering_torques(xi_dot, s, sdp, sddp), 0, 1)
    return applied, energy, extra


# -- input checks ---------------------------------------------------------------------------------


def _robot_count(robot, eta0, xi0, s0, inputs) -> int:
    shapes = {"model": robot.body.batch_shape, "pose": eta0.shape[:-1], "velocity": xi0.shape[:-1]}
    if robot.steering_size:
        shapes["steering"] = s0.shape[:-1]
    for name, entry in inputs.items():
        shapes[name] = (entry.width,) if entry.width > 1 else ()
    try:
        shape = np.broadcast_shapes(*shapes.values())
    except ValueError:
        shown = ", ".join(f"{k} {v}" for k, v in shapes.items())
        raise ValueError(f"{', '.join(shapes)}: the numbers of robots do not agree ({shown})") from None
    if shape == (0,):
        raise ValueError(f"{', '.join(shapes)}: expected at least one robot, got batch shapes {shapes}")
    return shape[0] if shape else 1
