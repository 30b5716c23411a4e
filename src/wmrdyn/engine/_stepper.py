"""A run of N robots taken again and again: :class:`Stepper`, ``simulate_batch`` for a caller that advances
the same robots by the same few steps call after call (an environment's step, :mod:`wmrdyn.envs`).

Each :func:`~wmrdyn.simulate_batch` call describes the model, checks its arguments, builds the parameter
rows, finds the compiled kernel and checks that it is compiled, lays out the inputs and turns the
samples into a trajectory. For a few robots run for a few steps, that fixed cost outweighs the steps
themselves. A :class:`Stepper` does the part that does not change once, when it is made: the model's
description, the method, the time grid, the parameter rows and the kernel (compiled, once it is known to
be ready, or its NumPy twin). Each :meth:`Stepper.advance` then does only what depends on the call's
values: the start from the given initial values (the model's ``start``, its checks included), the inputs
(projected on the rate's as ``simulate_batch`` does), the kernel, and the final sample turned into the
trajectory's fields.

The numbers are ``simulate_batch``'s, bit for bit: the same functions run on the same arrays in the same
order. A call starts from the initial values it is given, as a ``simulate_batch`` call does, rather than
from a state kept since the last call: a model's ``start`` need not invert its saved values (a fixed
layout's mobility coordinates are z = S^T xi of the saved xi = S z; a steering rate that ``start`` sets
to 0), so only a start from the same values gives the same numbers.
"""

from __future__ import annotations

import warnings

import numpy as np

from .. import _validate as check
from . import kernel as K
from .inputs import RunInput, kernel_array
from .protocol import HAVE_NUMBA
from .simulate import (
    _CHUNK_ROBOT_STEPS,
    AUTO,
    BACKENDS,
    _auto,
    _caution,
    _diagnosis,
    _finish,
    _first_sample,
    _kernel,
    _kernel_calls,
    _project_rows,
    _refusal,
    _robot_count,
    _saved_steps,
    _state_input,
    _step_plan,
    _step_times,
    _threads,
    describe,
    divergence_advice,
)
from .trajectory import BatchTrajectory

__all__ = ["Stepper"]


class Stepper:
    """N robots of one model, advanced by the same fixed-step run at every call: ``simulate_batch`` with
    ``save_every=0`` and constant inputs, its fixed cost paid once (see the module).

    ``Stepper(model, duration=T, dt=h, ...).advance(pose=..., velocity=..., **values)`` returns what
    ``simulate_batch(model, duration=T, dt=h, pose=..., velocity=..., save_every=0, progress=False,
    **values, ...)`` returns, to the bit: the final sample at ``duration`` as a
    :class:`~wmrdyn.engine.trajectory.BatchTrajectory` with K = 1.

    Parameters
    ----------
    model : RigidBody, WheeledRobot or a model
        The robots (one parameter row per robot, or one shared), as for :func:`~wmrdyn.simulate_batch`.
        A stepper is made for one model: robots with new parameters (an environment reset) are a new
        model and a new stepper, which finds the same kernel.
    duration : float
        The time of one call [s], > 0.
    dt : float
        The step [s], 0 < dt <= duration; the steps fall as :func:`~wmrdyn.engine.simulate.time_grid` lays
        them out (the last one ends exactly at ``duration``).
    method : {"auto", "rk4", "euler", "ros2"}
        As for :func:`~wmrdyn.simulate_batch` (``"auto"``: RK4, or ROS2 past the model's stable explicit step).
    backend : {"auto", "numba", "numpy"}
        As for :func:`~wmrdyn.simulate_batch`. Under ``"auto"`` each call asks again until the compiled kernel
        is ready (a small job runs on the NumPy twin meanwhile), and then keeps it.
    threads : int, optional
        The most threads of the compiled path (default: Numba's).
    coordinates : str or None
        The state the method integrates, where the model offers a choice (see :func:`~wmrdyn.simulate`).

    Raises
    ------
    ValueError, TypeError
        As :func:`~wmrdyn.simulate_batch` for the same arguments. A call whose step is longer than the
        model's stable explicit step warns once, when the stepper is made.
    """

    def __init__(self, model, *, duration: float, dt: float, method: str = AUTO, backend: str = "auto",
                 threads: int | None = None, coordinates: str | None = None):  # fmt: skip
        if not isinstance(method, str) or method not in (AUTO, *K.METHODS):
            raise ValueError(f"method: expected one of {[AUTO, *sorted(K.METHODS)]}, got {check._show(method)}")
        if not isinstance(backend, str) or backend not in BACKENDS:
            raise ValueError(f"backend: expected one of {list(BACKENDS)}, got {check._show(backend)}")
        if backend == "numba" and not HAVE_NUMBA:
            raise ValueError("backend: 'numba' was asked for, but Numba is not installed or WMRDYN_DISABLE_NUMBA is set")
        self.model = model
        self.dynamics = dyn = describe(model, coordinates, batch=True)
        self.backend, self.threads = backend, _threads(threads)
        self.n_steps, self.dt, self.duration = _step_plan(duration, dt)
        self.h_last = self.duration - (self.n_steps - 1) * self.dt
        self.method = _auto(dyn, self.dt) if method == AUTO else method
        self._method_id = K.METHODS[self.method]
        self.params = kernel_array(dyn.parameters())
        self._P = tuple(self.params[:, j] for j in range(self.params.shape[1]))
        self._index = _saved_steps(self.n_steps, 0)
        self._t = _step_times(self._index, self.dt, self.n_steps, self.duration)
        self._sizes = {**dict(dyn.inputs), **dict(dyn.initial)}  # the keywords a call takes besides pose and velocity
        self._advance = None  # the compiled kernel, once it is known to be ready
        diagnosis = _diagnosis(dyn, self.dt, "implicit" if self._method_id == K.ROS2 else "explicit")
        caution = _caution(dyn, diagnosis)  # simulate_batch's warning, once for the stepper
        if caution is not None:
            warnings.warn(caution, stacklevel=2)
        self._diagnosis = diagnosis
        self._advice = divergence_advice(diagnosis)

    def advance(self, *, pose=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), **values) -> BatchTrajectory:
        """Run the robots from the initial values given for ``duration``, the inputs held constant; returns
        the final sample (what ``simulate_batch(..., save_every=0)`` returns).

        Parameters
        ----------
        pose : array_like, shape (3,) or (N, 3)
            Initial eta = (x [m], y [m], psi [rad]) of B in I.
        velocity : array_like, shape (3,) or (N, 3)
            Initial xi = (u [m/s], v [m/s], r [rad/s]) in B axes.
        **values
            The model's inputs, each constant over the call, shape (size,) or (N, size) (e.g.
            ``wheel_torques``, ``duty``, ``steering_commands``), and its initial values (e.g.
            ``wheel_rates``, ``steering``), by the names its ``dynamics`` declares. Tables and closed
            loops are for :func:`~wmrdyn.simulate_batch`.
        """
        dyn = self.dynamics
        for name in values:
            if name not in self._sizes:
                raise _refusal(dyn, name, values[name], True)
        initial = {"pose": _state_input("pose", pose, 3), "velocity": _state_input("velocity", velocity, 3)}
        for name, size in dyn.initial:
            if name in values:
                initial[name] = _state_input(name, values[name], size)
        inputs = [self._input(name, values.get(name), size) for name, size in dyn.inputs]
        N = _robot_count(dyn, initial, inputs)
        state = np.array(np.broadcast_to(dyn.start(initial), (N, dyn.size)), dtype=np.float64, order="C")
        first = _first_sample(dyn, self.params, state)
        if not np.isfinite(np.sum(first)):  # simulate_batch's check of the initial values, and its message
            names = dyn.sample_names
            initial_values = {"pose": first[:, None, 0:3], "velocity": first[:, None, 3:6]}
            initial_values.update({names[j]: first[:, None, j] for j in range(6, len(names))})
            check.check_saved(np.zeros(1), initial_values, batch=True)
        n_out = (dyn.size if dyn.saves_state else 0) + dyn.n_saved
        check.check_run_size(1, N, dyn.values_per_sample + n_out, duration=self.duration, dt=self.dt, save_every=0)
        out = np.empty((N, 1, n_out))
        sums = np.zeros(N)
        ran_compiled = self._run(dyn, state, inputs, out, sums, N)
        try:
            return _finish(dyn, self.params, self._t.copy(), self._index, out, inputs, sums, N, self.n_steps, self.dt, self.duration,
                           True, ran_compiled, self._advice, self.threads)  # fmt: skip
        except FloatingPointError as exc:
            if self._advice is not None and str(exc).endswith(self._advice):
                exc.diagnosis = self._diagnosis
            raise

    def _input(self, name: str, value, size: int) -> RunInput:
        """A constant input of the call, (1, Nt, size), as ``run_input`` makes it."""
        if value is None:
            value = np.zeros(size)
        elif callable(value) or isinstance(value, tuple) or any(hasattr(value, a) for a in ("as_law", "as_compiled")) or np.ndim(value) > 2:
            raise ValueError(f"{name}: a Stepper takes constant inputs, shape ({size},) or (N, {size}); "
                             "use wmrdyn.simulate_batch for tables and closed loops")  # fmt: skip
        arr = check.vector(name, value, size)
        arr = arr[None, None, :] if arr.ndim == 1 else arr[None, :, :]
        plan = (self.n_steps, self.dt, self.duration)
        return RunInput(name, size, values=kernel_array(arr), plan=plan)

    def _run(self, dyn, state, inputs, out, sums, N) -> bool:
        """The steps, in the kernel calls ``simulate_batch`` makes; returns whether the compiled kernel ran."""
        comp = K.new_carry(dyn, state, self._method_id)
        width = max([entry.width for entry in inputs] + [1])
        nodes = np.concatenate([np.broadcast_to(e.values, (1, width, e.size)) for e in inputs] + [np.zeros((1, width, 0))], axis=2)
        mids = np.empty((0, width, nodes.shape[2]))
        if dyn.project is not None:
            nodes = _project_rows(dyn, self._P, nodes)
            mids = np.empty((0, nodes.shape[1], nodes.shape[2]))
        nodes, mids = kernel_array(nodes), kernel_array(mids)
        chunk = max(1, _CHUNK_ROBOT_STEPS // N)
        advance, ran_compiled = self._advance, self._advance is not None
        h, h_last = self.dt, self.h_last
        for k0, n, every, final, slot in _kernel_calls(self.n_steps, 0, chunk):
            last = k0 + n == self.n_steps
            args = (self.params, state, comp, nodes, mids, self._method_id, n, h, h_last if last else h, every, final, out, slot,
                    k0, self.dt, sums)  # fmt: skip
            if advance is None:
                advance, ran_compiled = _kernel(dyn, (), self.backend, args, (), n_steps=self.n_steps, n_robots=N, progress=False,
                                                python_only=not dyn.compiled, controllers=K.Controllers(), threads=self.threads)  # fmt: skip
                if ran_compiled:
                    self._advance = advance  # ready: the next calls skip the checks
            advance(*args)
        return ran_compiled
