"""Batched simulation: N robots at once, in the fused kernels of :mod:`wmrdyn.engine.kernels`.

``simulate_batch`` chooses the simulator by the model's type (:data:`BATCH_MODELS`); a
:class:`~wmrdyn.model.body.RigidBody` whose parameters are arrays of length N is N robots, and so is a
:class:`~wmrdyn.wheeled.robot.WheeledRobot` on such a chassis (:mod:`wmrdyn.engine.wheeled_batch`). The result is a
:class:`BatchTrajectory`: the samples of every robot, or only the final state (``save_every=0``).
"""

from __future__ import annotations

import contextlib
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable, Mapping

import numpy as np

from . import _compile
from .. import _validate as check
from .._files import atomic_path
from ._progress import Progress
from ..model.body import RigidBody
from .inputs import Constant, InputTable, _Checked
from ..wheeled.robot import WheeledRobot
from .simulate import _save_every, _saved_count, _saved_steps, _step_times
from .simulate import _step_plan as _plan
from .trajectory import Trajectory, _fmt_extras, _fmt_samples, _fmt_vector

__all__ = ["simulate_batch", "BatchTrajectory", "BATCH_MODELS", "BACKENDS"]

BACKENDS = ("auto", "numba", "numpy")
_FIELDS = ("t", "pose", "velocity", "tau", "kinetic_energy")
_EXTRA_PREFIX = "extra__"  # how the entries of BatchTrajectory.extra are named in an .npz file
# Robot-steps per kernel call: small enough for the progress bar to move, large enough that the
# call overhead (tens of microseconds) does not show.
_CHUNK_ROBOT_STEPS = 1 << 20
# Steps per kernel call of a run under an InputTable, which is sampled chunk by chunk: its values
# take a couple of MB whatever the length of the run.
_CHUNK_TABLE_STEPS = 1 << 16


@dataclass(frozen=True, eq=False)
class BatchTrajectory:
    """Samples of N simulated robots at K common times.

    Attributes
    ----------
    t : ndarray, shape (K,)
        Sample times [s].
    pose : ndarray, shape (N, K, 3)
        eta = (x [m], y [m], psi [rad]) of each robot's B in I; psi is not wrapped.
    velocity : ndarray, shape (N, K, 3)
        xi = (u [m/s], v [m/s], r [rad/s]) of B in B axes.
    tau : ndarray, shape (N, K, 3)
        Applied (F_x [N], F_y [N]) along B's axes and M_z [N m] about B, at the sample times (a
        read-only broadcast view when the input is the same for every robot or constant in time).
    kinetic_energy : ndarray, shape (N, K)
        T = 1/2 xi^T D xi = 1/2 m |v_C|^2 + 1/2 I_cz r^2 [J] (for wheeled robots 1/2 xi^T D_w xi,
        wheel spins included).
    extra : mapping of str to ndarray, shape (N, K) or (N, K, k)
        Further recorded signals, per robot and sample (for wheeled robots: ``wheel_torques``,
        ``wheel_rates`` and others, see :func:`simulate_batch`); empty for rigid bodies.
    """

    t: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    tau: np.ndarray
    kinetic_energy: np.ndarray
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        if np.ndim(self.t) != 1:
            raise ValueError(f"t: expected shape (K,), got {np.shape(self.t)}")
        K = np.shape(self.t)[0]
        N = np.shape(self.pose)[0] if np.ndim(self.pose) == 3 else None
        if N is None:
            raise ValueError(f"pose: expected shape (N, {K}, 3), got {np.shape(self.pose)}")
        for name, shape in (("pose", (N, K, 3)), ("velocity", (N, K, 3)), ("tau", (N, K, 3)), ("kinetic_energy", (N, K))):
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"{name}: expected shape {shape}, got {np.shape(getattr(self, name))}")
        for name, arr in self.extra.items():
            if np.shape(arr)[:2] != (N, K) or np.ndim(arr) > 3:
                raise ValueError(f"extra[{name!r}]: expected shape ({N}, {K}) or ({N}, {K}, k), got {np.shape(arr)}")

    def __repr__(self) -> str:
        N, K = self.pose.shape[:2]
        robots = f"{N} robot" + ("s" if N != 1 else "")
        if K == 0 or N == 0:
            return f"BatchTrajectory({robots}, {_fmt_samples(self.t)}, {_fmt_extras(self.extra)})"
        pose = self.final_pose
        if N == 1:
            final = f"final pose {_fmt_vector(pose[0])}, final velocity {_fmt_vector(self.final_velocity[0])}"
        else:
            lo, hi = np.min(pose, axis=0), np.max(pose, axis=0)
            final = f"final pose of robot 0 {_fmt_vector(pose[0])}, final poses from {_fmt_vector(lo)} to {_fmt_vector(hi)}"
        return f"BatchTrajectory({robots}, {_fmt_samples(self.t)}, {final}, {_fmt_extras(self.extra)})"

    @property
    def n_robots(self) -> int:
        """N, the number of robots."""
        return self.pose.shape[0]

    @property
    def final_pose(self) -> np.ndarray:
        """eta at the last sample, shape (N, 3): (x [m], y [m], psi [rad]) in I."""
        return self.pose[:, -1]

    @property
    def final_velocity(self) -> np.ndarray:
        """xi at the last sample, shape (N, 3): (u [m/s], v [m/s], r [rad/s]) in B."""
        return self.velocity[:, -1]

    @property
    def power(self) -> np.ndarray:
        """xi^T tau [W], shape (N, K): the power of the applied forces at each sample."""
        return np.sum(self.velocity * self.tau, axis=-1)

    def robot(self, i: int) -> Trajectory:
        """The samples of robot ``i`` as a :class:`~wmrdyn.engine.trajectory.Trajectory` (arrays copied)."""
        N = self.n_robots
        if not isinstance(i, (int, np.integer)) or not -N <= i < N:
            raise ValueError(f"i: expected a robot index in [-{N}, {N}), got {check._show(i)}")
        return Trajectory(
            t=self.t.copy(),
            pose=np.array(self.pose[i]),
            velocity=np.array(self.velocity[i]),
            tau=np.array(self.tau[i]),
            kinetic_energy=np.array(self.kinetic_energy[i]),
            extra={name: np.array(arr[i]) for name, arr in self.extra.items()},
        )

    def to_npz(self, path) -> Path:
        """Write every array to a compressed NumPy ``.npz``; the file appears whole or not at all.

        Parameters
        ----------
        path : str or Path
            The file to write (replaced if it exists).
        """
        path = Path(path)
        with atomic_path(path, suffix=".npz") as tmp:
            arrays = {name: np.asarray(getattr(self, name)) for name in _FIELDS}
            arrays.update({_EXTRA_PREFIX + name: np.asarray(arr) for name, arr in self.extra.items()})
            np.savez_compressed(tmp, **arrays)
        return path

    @classmethod
    def from_npz(cls, path) -> "BatchTrajectory":
        """Read a file written by :meth:`to_npz`.

        Parameters
        ----------
        path : str or Path
            The file to read.
        """
        with np.load(path) as data:
            extra = {key[len(_EXTRA_PREFIX):]: data[key] for key in data.files if key.startswith(_EXTRA_PREFIX)}
            return cls(**{name: data[name] for name in _FIELDS}, extra=extra)


def simulate_batch(
    model,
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
    """Simulate N robots at once with fixed steps, in compiled kernels (Numba) or their NumPy twin.

    Parameters
    ----------
    model : RigidBody or WheeledRobot
        The robots: a RigidBody whose parameters are scalars (shared) or arrays of shape (N,) (one
        per robot); or a WheeledRobot whose chassis is such a RigidBody (N robots of one wheel
        layout, see :mod:`wmrdyn.engine.wheeled_batch`).
    duration : float
        Simulated time [s], > 0.
    dt : float
        Step [s], > 0; the steps fall at 0, dt, 2 dt, ... and the last one ends exactly at
        ``duration`` (it may be shorter), as :func:`~wmrdyn.engine.simulate.time_grid` lays them out.
    pose : array_like, shape (3,) or (N, 3)
        Initial eta = (x [m], y [m], psi [rad]) of B in I, shared or per robot.
    velocity : array_like, shape (3,) or (N, 3)
        Initial xi = (u [m/s], v [m/s], r [rad/s]) in B axes, shared or per robot.
    tau : array_like or InputTable
        Applied (F_x [N], F_y [N]) along B's axes and M_z [N m] about B:
        shape (3,) or (N, 3), constant in time; or a table of shape (T, N, 3) or (T, 1, 3) with
        T = number of steps + 1 (= ``len(time_grid(duration, dt))``), whose row k is tau at the step
        time t_k, piecewise linear in between (RK4's half-step stages take the mean of the two rows);
        or an :class:`~wmrdyn.engine.inputs.InputTable` (or ``(times, values)`` pair) shared by every robot.
        For a WheeledRobot: a further force on the body besides the wheels (default 0).
    wheel_torques : array_like or InputTable, optional
        WheeledRobot only: the driven wheels' torques w [N m] about their axles, in the robot's order
        (positive drives the wheel along its rolling direction), with tau's conventions: shape
        (n_inputs,) or (N, n_inputs) constant; (T, N, n_inputs) or (T, 1, n_inputs) tabulated at the
        step times; or an InputTable. Default 0.
    steering : array_like, shape (k,) or (N, k), optional
        WheeledRobot with steerable wheels only: the initial steering states s [rad] (default 0).
    steering_rates : array_like or InputTable, optional
        WheeledRobot with steerable wheels only: the steering input s_dot [rad/s], with tau's
        conventions for shapes (k,), (N, k), (T, N|1, k) or an InputTable (default 0).
    method : {"rk4", "euler"}
        The classical Runge-Kutta method (order 4) or explicit Euler (order 1).
    coordinates : {"centroidal", "body"} or None
        The state the method integrates. ``"centroidal"`` (the default for a RigidBody, also chosen
        by None): the centroid's position and velocity in I with psi and r, in which torque-free
        motion is exact and forced motion is more accurate than MuJoCo's RK4 at the same dt.
        ``"body"``: the lecture's (eta, xi) with eta_dot = J(psi) xi, xi_dot = D^-1 (tau - n(xi)).
        See :mod:`wmrdyn.engine.kernels`. A WheeledRobot integrates eta and its admissible body velocity
        (None or ``"body"``; see :mod:`wmrdyn.engine.wheeled_batch`).
    save_every : int
        Save every ``save_every``-th step (1 to 2**53), from t = 0, and always the final state; or 0
        to keep only the final state (K = 1, ``t == [duration]``). Memory grows with K, not with the
        number of steps (a tabulated input is evaluated a chunk of steps at a time).
    threads : int, optional
        The most threads the compiled path may use (1 to ``NUMBA_NUM_THREADS``); default all.
        Restored afterwards. The NumPy path runs in one thread and ignores it.
    progress : bool or None
        Show a progress bar on stderr for runs longer than a couple of seconds; None (default)
        shows it only on a terminal; False never.
    backend : {"auto", "numba", "numpy"}
        ``"numba"``: the compiled kernels (an error where Numba is missing or disabled by
        ``WMRDYN_DISABLE_NUMBA=1``); ``"numpy"``: the reference path, the same arithmetic on arrays;
        ``"auto"`` (default): Numba where it is available, except that while a kernel is not yet
        compiled on this machine a small job (a few seconds on the NumPy path) runs there and the
        kernel is compiled in the background, and a large one says on stderr that it waits for the
        compile (:mod:`wmrdyn.engine._compile`). Wheeled layouts with steering or castors run in a batched
        NumPy path whatever the backend.
    constraint_forces : bool
        WheeledRobot only: also record the lateral ground forces lambda [N] at the samples, in
        ``extra["constraint_forces"]`` (N, K, n_constraints) (default False: they cost about as much
        as the simulation of a fixed layout).

    Returns
    -------
    BatchTrajectory
        t (K,), pose and velocity (N, K, 3), tau (N, K, 3), kinetic_energy (N, K). For a WheeledRobot
        tau is B w + tau, the body-frame force of the wheel torques (and of tau), kinetic_energy
        includes the wheel spins, and ``extra`` holds ``wheel_torques`` (N, K, n_inputs) [N m],
        ``wheel_rates`` (N, K, n_wheels) [rad/s] and, where the robot has them, ``steering`` and
        ``steering_rates`` (N, K, k), ``steering_angles`` (N, K, n_steerable) [rad], ``castor_angles``
        (N, K, n_castors) [rad] (as :func:`~wmrdyn.engine.wheeled_simulate.simulate_wheeled` records them).

    Raises
    ------
    ValueError
        For a bad argument, named first in the one-line message; for more than 2**53 steps (``dt``);
        for a run whose K samples of N robots would not fit in memory (``duration, dt``: see
        :func:`wmrdyn._validate.check_run_size`; a larger ``save_every`` shrinks it).
    TypeError
        For a model of another type, or an argument that is not numbers (a string, a bool, a
        complex value...).
    FloatingPointError
        When a saved quantity is not finite: the message names it, the first sample time at which
        it is not, and the robots.
    """
    wheeled = {
        name: value
        for name, value, unset in (
            ("wheel_torques", wheel_torques, None),
            ("steering", steering, None),
            ("steering_rates", steering_rates, None),
            ("constraint_forces", constraint_forces, False),
        )
        if value is not unset
    }
    for cls, run in BATCH_MODELS.items():
        if isinstance(model, cls):
            return run(
                model,
                duration=duration,
                dt=dt,
                pose=pose,
                velocity=velocity,
                tau=tau,
                method=method,
                coordinates=coordinates,
                save_every=save_every,
                threads=threads,
                progress=progress,
                backend=backend,
                **wheeled,
            )
    names = ", ".join(cls.__name__ for cls in BATCH_MODELS)
    raise TypeError(f"model: expected one of {names}, got {type(model).__name__}")


# -- the rigid body ---------------------------------------------------------------------------------


def _simulate_rigid_bodies(model: RigidBody, *, duration, dt, pose, velocity, tau, method, coordinates,
                           save_every, threads, progress, backend, **wheeled) -> BatchTrajectory:  # fmt: skip
    from . import kernels

    for name in wheeled:
        raise TypeError(f"{name}: only a WheeledRobot takes {name}, got a {type(model).__name__}")
    coordinates = "centroidal" if coordinates is None else coordinates
    method_id = _choice("method", method, kernels.METHODS)
    coords = _choice("coordinates", coordinates, kernels.COORDINATES)
    backend = _backend(backend, kernels)
    save_every = _save_every(save_every)
    threads = _threads(threads, kernels)
    n_steps, h, h_last = _step_plan(duration, dt)
    duration, dt = float(duration), float(dt)

    eta0 = _state_input("pose", pose)
    xi0 = _state_input("velocity", velocity)
    force = _tau_input(tau, duration, dt, n_steps)
    N = _robot_count(model, eta0, xi0, force)

    check.check_run_size(_saved_count(n_steps, save_every), N, 10, duration=duration, dt=dt, save_every=save_every)
    index = _saved_steps(n_steps, save_every)
    K = index.size
    t = _step_times(index, dt, n_steps, duration)

    params = np.ascontiguousarray(
        np.stack(np.broadcast_arrays(model.mass, model.inertia, model.x_bc, model.y_bc, np.empty(N))[:4], axis=-1),
        dtype=np.float64,
    )
    eta0 = np.broadcast_to(eta0, (N, 3))
    xi0 = np.broadcast_to(xi0, (N, 3))
    xb, yb = params[:, 2], params[:, 3]
    with np.errstate(all="ignore"):  # a diverging run is reported below, in one message
        if coords == kernels.CENTROIDAL:
            y = kernels.centroidal_state(xb, yb, *eta0.T, *xi0.T)
        else:
            y = tuple(eta0.T) + tuple(xi0.T)
        state = np.ascontiguousarray(np.stack(np.broadcast_arrays(*y), axis=-1))
        energy0 = _saved_now(kernels, coords, params, state)
    check.check_saved(np.zeros(1), {"kinetic_energy": energy0[:, None]}, batch=True)  # the initial state
    comp = np.zeros_like(state)

    out_pose = np.empty((N, K, 3))
    out_vel = np.empty((N, K, 3))
    out_energy = np.empty((N, K))
    if save_every > 0:
        out_pose[:, 0] = eta0
        out_vel[:, 0] = xi0
        out_energy[:, 0] = energy0

    advance = None
    chunk = max(1, _CHUNK_ROBOT_STEPS // N)
    if force.sampled:
        chunk = min(chunk, _CHUNK_TABLE_STEPS)
    no_mids = np.empty((0, force.width, 3))
    bar = Progress(n_steps, progress, label=_label(N))
    try:
        with _numba_threads(threads if backend != "numpy" else None, kernels):
            for k0, n, every, final, slot in _kernel_calls(n_steps, save_every, chunk):
                last = k0 + n == n_steps
                nodes = force.nodes(k0, n)
                mids = force.mids(k0, n)
                args = (params, state, comp, nodes, no_mids if mids is None else mids, method_id, coords, n, h,
                        h_last if last else h, every, final, out_pose, out_vel, out_energy, slot)  # fmt: skip
                if advance is None:
                    advance = _advance(kernels, backend, args, n_steps=n_steps, n_robots=N, progress=progress)
                advance(*args)
                bar.update(k0 + n)
    finally:
        bar.close()

    with np.errstate(all="ignore"):
        tau_saved = np.broadcast_to(np.swapaxes(force.at(index, t), 0, 1), (N, K, 3))
    fields = {"pose": out_pose, "velocity": out_vel, "tau": tau_saved, "kinetic_energy": out_energy}
    check.check_saved(t, fields, batch=True, certified=_certified(state, ("pose", "velocity")))
    return BatchTrajectory(t=t, **fields)


def _certified(state: np.ndarray, names: tuple) -> tuple:
    """``names`` if every robot's final state is finite (then so were all its states), else ()."""
    return names if np.all(np.isfinite(state)) else ()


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
    """The one robot of a batch as a :class:`~wmrdyn.engine.trajectory.Trajectory`, without copying its samples
    (a broadcast tau or extra, read-only, is made an array of its own)."""
    if batch.n_robots != 1:
        return batch.robot(0)

    def own(arr):
        arr = arr[0]
        return arr if arr.flags.writeable else np.array(arr)

    return Trajectory(
        t=batch.t, pose=own(batch.pose), velocity=own(batch.velocity), tau=own(batch.tau),
        kinetic_energy=own(batch.kinetic_energy), extra={name: own(arr) for name, arr in batch.extra.items()},
    )  # fmt: skip


def _simulate_wheeled_robots(model: WheeledRobot, **keywords) -> BatchTrajectory:
    from .wheeled_batch import simulate_wheeled_batch  # imported late: it builds on this module

    return simulate_wheeled_batch(model, **keywords)


BATCH_MODELS: dict[type, Callable[..., BatchTrajectory]] = {
    RigidBody: _simulate_rigid_bodies,
    WheeledRobot: _simulate_wheeled_robots,
}
"""Model type -> its batched simulator, called with simulate_batch's keywords."""


# -- input checks -----------------------------------------------------------------------------------


def _choice(name: str, value, options: dict):
    if not isinstance(value, str) or value not in options:
        raise ValueError(f"{name}: expected one of {sorted(options)}, got {check._show(value)}")
    return options[value]


def _backend(backend, kernels) -> str:
    if backend not in BACKENDS:
        raise ValueError(f"backend: expected one of {list(BACKENDS)}, got {check._show(backend)}")
    if backend == "numba" and not kernels.HAVE_NUMBA:
        raise ValueError("backend: 'numba' was asked for, but Numba is not installed or WMRDYN_DISABLE_NUMBA is set")
    if backend == "auto" and not kernels.HAVE_NUMBA:
        return "numpy"
    return backend  # "auto" is settled per job by _advance, once the job's arguments are known


def _advance(kernels, backend: str, args: tuple, *, n_steps: int, n_robots: int, progress):
    """The kernel of module ``kernels`` that runs a job: ``advance_numba`` or ``advance_numpy``.

    ``backend`` is what :func:`_backend` returned; ``"auto"`` takes the compiled kernel where it is
    already compiled, and otherwise lets :func:`wmrdyn.engine._compile.pick_backend` choose by the job's size
    (``args``: the first kernel call's arguments; only their types matter).
    """
    if backend == "auto":
        backend = _compile.pick_backend(kernels, args, n_steps=n_steps, n_robots=n_robots, progress=progress)
    return kernels.advance_numba if backend == "numba" else kernels.advance_numpy


def _threads(threads, kernels) -> int | None:
    if threads is None:
        return None
    top = kernels.max_threads() if kernels.HAVE_NUMBA else None  # the NumPy path ignores it
    if isinstance(threads, bool) or not isinstance(threads, (int, np.integer)) or threads < 1 or (top and threads > top):
        raise ValueError(f"threads: expected an integer from 1 to {top or 'any'}, got {check._show(threads)}")
    return int(threads)


@contextlib.contextmanager
def _numba_threads(threads, kernels):
    """Cap Numba's threads for the duration of the block, then restore the previous setting."""
    if threads is None:
        yield
        return
    previous = kernels.numba.get_num_threads()
    kernels.numba.set_num_threads(threads)
    try:
        yield
    finally:
        kernels.numba.set_num_threads(previous)


def _step_plan(duration, dt) -> tuple[int, float, float]:
    """(number of steps, step [s], last step [s]) of :func:`~wmrdyn.engine.simulate.time_grid`, without the grid."""
    n_steps, dt, duration = _plan(duration, dt)
    return n_steps, dt, duration - (n_steps - 1) * dt


def _state_input(name: str, value) -> np.ndarray:
    arr = check.vector(name, value, 3)
    if arr.ndim > 2:
        raise ValueError(f"{name}: expected shape (3,) or (N, 3), got {arr.shape}")
    return arr


class _Input:
    """An input of a batched run (tau, the wheel torques, the steering rates), served chunk by chunk.

    ``width`` is Nt, 1 (shared by every robot) or N; ``size`` the length of the input vector. An
    :class:`~wmrdyn.engine.inputs.InputTable` (``sampled``) is evaluated at the step times of each chunk
    only, so that a long run never holds its values over every step; a constant is one row; a
    user's table (T, Nt, size) is sliced.
    """

    def __init__(self, *, size, values=None, signal=None, plan=None):
        self.size = size
        self.signal = signal  # an InputTable, or None
        self.values = values  # (1, Nt, size) constant or (T, Nt, size) table, for signal None
        self.plan = plan  # (n_steps, dt, duration)
        self.sampled = signal is not None
        self.constant = not self.sampled and values.shape[0] == 1
        self.width = 1 if self.sampled else values.shape[1]

    def _times(self, k0: int, n: int) -> np.ndarray:
        n_steps, dt, duration = self.plan
        return _step_times(np.arange(k0, k0 + n + 1), dt, n_steps, duration)

    def nodes(self, k0: int, n: int) -> np.ndarray:
        """The input at the step times t_k0 .. t_(k0+n), shape (n + 1, Nt, size); (1, Nt, size) if constant."""
        if self.sampled:
            return _kernel_array(self.signal.sample(self._times(k0, n))[:, None, :])
        if self.constant:
            return self.values
        return _kernel_array(self.values[k0 : k0 + n + 1])

    def mids(self, k0: int, n: int):
        """The input at the half steps of steps k0 .. k0+n-1, shape (n, Nt, size), or None where the
        kernels take the mean of the two nodes (a constant or a user's table)."""
        if not self.sampled:
            return None
        t = self._times(k0, n)
        return _kernel_array(self.signal.sample(t[:-1] + 0.5 * np.diff(t))[:, None, :])

    def at(self, index: np.ndarray, times: np.ndarray) -> np.ndarray:
        """The input at the saved steps ``index`` (times ``times`` [s]), shape (K, Nt, size)."""
        if self.sampled:
            return self.signal.sample(times)[:, None, :]
        if self.constant:
            return np.broadcast_to(self.values, (len(times),) + self.values.shape[1:])
        return self.values[index]


def _tau_input(tau, duration, dt, n_steps, *, name="tau", size=3) -> _Input:
    """The input ``tau`` of a batched run as an :class:`_Input`, or a ``ValueError`` naming ``name``.

    ``name`` and ``size``: the input's name in messages and its length (the wheel torques use it too).
    """
    if isinstance(tau, tuple) and len(tau) == 2 and np.ndim(tau[0]) == 1 and np.ndim(tau[1]) == 2:
        tau = InputTable(tau[0], tau[1], name=name)
    if isinstance(tau, Constant):
        tau = tau.value
    if isinstance(tau, InputTable):
        if tau.values.shape[-1] != size:
            raise ValueError(f"{name} values: expected {size} values per sample, got {tau.values.shape[-1]}")
        return _Input(size=size, signal=tau, plan=(n_steps, float(dt), float(duration)))
    if callable(tau) or isinstance(tau, _Checked):
        raise ValueError(f"{name}: simulate_batch takes a constant or a table; use wmrdyn.simulate for a callable input")
    arr = check.vector(name, tau, size)
    if arr.ndim == 1:
        arr = arr[None, None, :]
    elif arr.ndim == 2:
        arr = arr[None, :, :]
    elif arr.ndim == 3:
        if arr.shape[0] != n_steps + 1:
            raise ValueError(
                f"{name}: a table needs one row per step time, {n_steps + 1} for duration={float(duration)} and "
                f"dt={float(dt)}, got shape {arr.shape}"
            )
    else:
        raise ValueError(f"{name}: expected shape ({size},), (N, {size}) or (T, N, {size}), got {arr.shape}")
    return _Input(size=size, values=_kernel_array(arr))


def _robot_count(model: RigidBody, eta0, xi0, force: _Input) -> int:
    shapes = {
        "model": model.batch_shape,
        "pose": eta0.shape[:-1],
        "velocity": xi0.shape[:-1],
        "tau": (force.width,) if force.width > 1 else (),
    }
    if len(model.batch_shape) > 1:
        raise ValueError(f"model: expected parameters of shape () or (N,), got batch shape {model.batch_shape}")
    try:
        shape = np.broadcast_shapes(*shapes.values())
    except ValueError:
        shown = ", ".join(f"{k} {v}" for k, v in shapes.items())
        raise ValueError(f"model, pose, velocity, tau: the numbers of robots do not agree ({shown})") from None
    if shape == (0,):
        raise ValueError(f"model, pose, velocity, tau: expected at least one robot, got batch shapes {shapes}")
    return shape[0] if shape else 1


def _saved_now(kernels, coords, params, state) -> np.ndarray:
    """The kinetic energy of the initial states, by the kernels' own formula."""
    psi = state[:, 2]
    return kernels._saved(coords, params[:, 0], params[:, 1], params[:, 2], params[:, 3], np.cos(psi), np.sin(psi), *state.T)[6]


def _kernel_array(arr) -> np.ndarray:
    """A writeable, C-contiguous float64 array: the one layout the compiled kernel is built for."""
    arr = np.ascontiguousarray(arr, dtype=np.float64)
    return arr if arr.flags.writeable else arr.copy()
