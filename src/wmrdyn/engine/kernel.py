"""The kernel builder: fused fixed-step time stepping of N robots of any model, compiled or in NumPy.

A kernel advances N robots of one model (:class:`~wmrdyn.engine.protocol.Dynamics`) by a run of
fixed steps and writes the saved values every ``save_every`` steps. There is one of each:

- :func:`advance_numpy`, the reference path: the model's own functions called on arrays of all N
  robots, the same operations in the same order as the compiled kernel;
- :func:`compiled`, the Numba kernel of a model, generated from the model's description (its state
  size, heading, layout constants and functions) as Python source with every state entry a scalar,
  written to a file in the kernel cache folder (``WMRDYN_KERNEL_DIR``, default beside Numba's cache)
  and compiled with Numba's on-disk cache, so that it is compiled once per machine.

How a step is computed, and why (both paths):

- cos and sin of the heading are evaluated once per step; RK4's later stages turn them by their own
  small angle d (the stage's heading minus the step's) with the angle-sum formulas and the Taylor
  series of cos d - 1 and sin d, exact to rounding for |d| <= 1/4. A robot whose stage angle is
  larger (a yaw rate above 25 rad/s at dt = 1e-2) takes that step again with cos and sin of every
  stage's heading.
- Every update y <- y + dy is summed with Kahan compensation, so rounding does not build up over
  millions of steps.
- ROS2 forms its Jacobian block and factors W at every :data:`ROS2_REFRESH`-th step of a run and
  solves with those factors at the steps between; ``comp``, which carries the compensations from one
  kernel call to the next, carries the factors too (:func:`carry_width`).
- The compiled path works on blocks of :data:`BLOCK` robots, each stage a loop over the block, so
  that the compiler runs it in SIMD lanes; the blocks are shared out among threads in contiguous ranges
  (:class:`Kernel`).

Inputs: ``nodes`` (S, Nt, m) holds the rate's inputs at the step times of the run (S = 1 for a
constant, S = n_steps + 1 for a table; Nt = 1 shares them among all robots, Nt = N gives each its
own); RK4's half-step stages take ``mids`` (n_steps, Nt, m) or, when that is empty, the mean of the
two neighbouring nodes (a piecewise-linear input). du, the inputs' rate over a step, is the slope
(node k+1 - node k) / h of a table and 0 for a constant.

Closed loops: an input given as a controller's law with its rows of data (``law(t, pose, velocity, z,
C, out)``, C the robot's row) or as a compiled function ``f(t, pose, velocity)`` (or ``f(t, pose,
velocity, i)`` with the robot's index i) is evaluated at every stage from the stage's state (its pose
and body velocity by the model's ``observe``), inside the kernel; its columns of ``nodes`` are zeros
and its du is 0. A law, and a compiled function at the top level of an importable module, are imported
by the generated kernel by name (:func:`closed_source`), which is then cached on disk like any other;
a compiled function defined elsewhere is passed to the kernel as an argument, and its kernel is
compiled once per process.
"""

from __future__ import annotations

import concurrent.futures
import hashlib
import importlib
import inspect
import linecache
import math
import os
import signal
from pathlib import Path

import numpy as np

from .._files import _DEFERRED  # the signals a program holds back (SIGINT, SIGTERM, SIGHUP)
from .integrators import ROS2_EPS, ROS2_GAMMA, ROS2_REFRESH
from . import scalar
from .protocol import HAVE_NUMBA, Dynamics, generated_module, numba, register_jitable

__all__ = [
    "EULER",
    "RK4",
    "ROS2",
    "METHODS",
    "BLOCK",
    "Kernel",
    "advance_numpy",
    "closed_argument",
    "closed_source",
    "compiled",
    "kernel_source",
    "max_threads",
    "stiff_states",
]

EULER, RK4, ROS2 = 0, 1, 2
METHODS = {"euler": EULER, "rk4": RK4, "ros2": ROS2}
BLOCK = 32  # robots per task of the compiled path: SIMD lanes times a few, for instruction-level parallelism
_SMALL = 0.25  # the largest stage angle [rad] for which _series is exact to rounding
_HELD = 128  # saves held per robot before they are written out


@register_jitable
def _series(d):
    """(cos d - 1, sin d) by their Taylor series through d^14 and d^13: exact to rounding for |d| <= 1/4."""
    z = d * d
    cm1 = z * (-0.5 + z * (1.0 / 24.0 + z * (-1.0 / 720.0 + z * (1.0 / 40320.0 + z * (-1.0 / 3628800.0
          + z * (1.0 / 479001600.0 + z * (-1.0 / 87178291200.0)))))))  # fmt: skip
    sn = d * (1.0 + z * (-1.0 / 6.0 + z * (1.0 / 120.0 + z * (-1.0 / 5040.0 + z * (1.0 / 362880.0
         + z * (-1.0 / 39916800.0 + z * (1.0 / 6227020800.0)))))))  # fmt: skip
    return cm1, sn


@register_jitable
def _turned(c, s, d):
    """(cos(psi + d), sin(psi + d)) from c = cos psi and s = sin psi, for |d| <= 1/4."""
    cm1, sn = _series(d)
    return c + (c * cm1 - s * sn), s + (s * cm1 + c * sn)


@register_jitable
def _flush(S, lo, L, held, out, slot, sums):
    """Write a block's ``held`` saves ``S[j, :held]`` into ``out[lo + j, slot:]`` and add their sum to
    ``sums[lo + j]`` (a robot's sums are finite where its saved values all are). One function for every
    kernel, its column count read from ``out`` (S has at least one): compiled once per process rather
    than once per kernel module, and run once per :data:`_HELD` saves, off the hot path."""
    n = out.shape[2]
    a = np.empty(n)  # one running sum per column: independent additions, not one chain through every value
    for j in range(L):
        R = out[lo + j]
        a[:] = 0.0
        for b in range(held):  # a sample's row of out at a time, in the order of memory
            for q in range(n):
                x = S[j, b, q]
                R[slot + b, q] = x
                a[q] += x
        total = 0.0
        for q in range(n):
            total += a[q]
        sums[lo + j] += total


@register_jitable
def _kahan(y, c, d):
    """y + d with Kahan compensation c: returns the new sum and the new correction."""
    z = d - c
    t = y + z
    return t, (t - y) - z


@register_jitable
def _lu(M, ms):
    """Factor the leading ms x ms block of M in place, P M = L U with partial pivoting (L unit lower,
    below the diagonal; U on and above it); row k's pivot row goes to M[k, ms + 1]."""
    for k in range(ms):
        p = k
        best = abs(M[k, k])
        for i in range(k + 1, ms):
            a = abs(M[i, k])
            if a > best:
                best = a
                p = i
        M[k, ms + 1] = p
        if p != k:
            for j in range(ms):
                M[k, j], M[p, j] = M[p, j], M[k, j]
        inv = 1.0 / M[k, k]
        for i in range(k + 1, ms):
            lk = M[i, k] * inv
            M[i, k] = lk
            for j in range(k + 1, ms):
                M[i, j] = M[i, j] - lk * M[k, j]


@register_jitable
def _lu_solve(M, ms):
    """Solve with the factors of :func:`_lu`: the right-hand side in column ms, overwritten by x."""
    for k in range(ms):
        p = int(M[k, ms + 1])
        if p != k:
            M[k, ms], M[p, ms] = M[p, ms], M[k, ms]
    for i in range(ms):
        acc = M[i, ms]
        for j in range(i):
            acc = acc - M[i, j] * M[j, ms]
        M[i, ms] = acc
    for i in range(ms - 1, -1, -1):
        acc = M[i, ms]
        for j in range(i + 1, ms):
            acc = acc - M[i, j] * M[j, ms]
        M[i, ms] = acc / M[i, i]


def _lu_numpy(M):
    """:func:`_lu` on a stack M (N, ms, ms): the same operations, robot by robot in lanes; returns the pivots (N, ms)."""
    N, ms = M.shape[0], M.shape[1]
    rows = np.arange(N)
    piv = np.empty((N, ms), dtype=np.int64)
    for k in range(ms):
        p = np.full(N, k)
        best = np.abs(M[:, k, k])
        for i in range(k + 1, ms):
            a = np.abs(M[:, i, k])
            more = a > best
            best = np.where(more, a, best)
            p = np.where(more, i, p)
        piv[:, k] = p
        top, other = M[rows, k, :].copy(), M[rows, p, :].copy()
        M[rows, p, :] = top
        M[rows, k, :] = other
        inv = 1.0 / M[:, k, k]
        for i in range(k + 1, ms):
            lk = M[:, i, k] * inv
            M[:, i, k] = lk
            for j in range(k + 1, ms):
                M[:, i, j] = M[:, i, j] - lk * M[:, k, j]
    return piv


def _lu_solve_numpy(M, piv, b):
    """:func:`_lu_solve` on a stack: b (N, ms) -> x (N, ms)."""
    N, ms = b.shape
    rows = np.arange(N)
    x = b.copy()
    for k in range(ms):
        p = piv[:, k]
        top, other = x[rows, k].copy(), x[rows, p].copy()
        x[rows, p] = top
        x[rows, k] = other
    for i in range(ms):
        acc = x[:, i]
        for j in range(i):
            acc = acc - M[:, i, j] * x[:, j]
        x[:, i] = acc
    for i in range(ms - 1, -1, -1):
        acc = x[:, i]
        for j in range(i + 1, ms):
            acc = acc - M[:, i, j] * x[:, j]
        x[:, i] = acc / M[:, i, i]
    return x


def stiff_states(dyn: Dynamics) -> tuple[int, ...]:
    """The states whose block of the Jacobian ROS2 forms: the model's ``options["stiff"]``, else all."""
    stiff = dyn.options.get("stiff")
    return tuple(range(dyn.size)) if stiff is None else tuple(int(q) for q in stiff)


def max_threads() -> int:
    """The most threads the compiled path may use (Numba's ``NUMBA_NUM_THREADS``; 1 without Numba)."""
    return int(numba.config.NUMBA_NUM_THREADS) if HAVE_NUMBA else 1


# -- the NumPy path: the model's functions on arrays of N robots --------------------------------------


class Controllers:
    """The closed-loop inputs of a run: for each of the user's input columns, the function that sets it.

    ``groups`` lists (first column, size, function, takes_index, states, on_floats) for each input given
    as a function ``f(t, pose, velocity[, i])``, or ``f(t, pose, velocity, z[, i])`` for a controller with
    ``states`` states z of its own (it returns the input, then z_dot); the other columns come from the
    nodes. ``on_floats`` (or None) is the same function on Python floats, ``(t, pose, velocity, z, i) ->
    list`` (:meth:`wmrdyn.engine.inputs.Law.on_floats`), for one robot.
    """

    def __init__(self, groups=()):
        self.groups = tuple(groups)

    def __bool__(self) -> bool:
        return bool(self.groups)

    @property
    def states(self) -> int:
        """How many controller states the run carries after the model's."""
        return sum(group[4] for group in self.groups)

    def values(self, t, i, pose, velocity, open_values, z=()):
        """(the user's input vector of robot(s) ``i`` at time ``t`` [s] with the closed columns filled
        in, the controllers' state rates).

        ``pose`` and ``velocity``: (N, 3) arrays (NumPy path: each robot's function call gets its own
        rows); ``open_values``: a list of the m columns, each shape (N,) or (1,); ``z``: the
        controllers' states, a list of columns of shape (N,).
        """
        cols, rates = list(open_values), []
        N = pose.shape[0]
        za = 0
        for first, size, fn, indexed, states, _ in self.groups:
            out = np.empty((N, size + states))
            zs = np.stack([np.broadcast_to(np.asarray(x, dtype=float), (N,)) for x in z[za : za + states]] + [np.empty(N)], -1)[:, :-1]
            for r in range(N):
                args = (t, pose[r].copy(), velocity[r].copy()) + ((zs[r].copy(),) if states else ())
                got = fn(*args, i[r]) if indexed else fn(*args)
                out[r] = np.asarray(got, dtype=float).reshape(size + states)
            for a in range(size):
                cols[first + a] = out[:, a]
            rates += [out[:, size + b] for b in range(states)]
            za += states
        return cols, rates

    def values_on_floats(self, t, pose, velocity, open_values, z=()):
        """:meth:`values` for one robot on Python floats: ``pose``, ``velocity`` lists of 3, ``open_values``
        and ``z`` lists of floats; returns two lists of floats."""
        cols, rates = list(open_values), []
        za = 0
        for first, size, fn, indexed, states, floats in self.groups:
            zs = list(z[za : za + states])
            if floats is not None:
                got = floats(t, pose, velocity, zs, 0)
            else:
                args = (t, np.array(pose), np.array(velocity)) + ((np.array(zs),) if states else ())
                got = np.asarray(fn(*args, 0) if indexed else fn(*args), dtype=float).reshape(size + states).tolist()
            cols[first : first + size] = got[:size]
            rates += got[size:]
            za += states
        return cols, rates


def _project(dyn: Dynamics, P, u):
    return u if dyn.project is None else tuple(dyn.project(dyn.layout, P, tuple(u)))


def _derivative(dyn: Dynamics, P, y, u, du, c, s, nz: int = 0):
    """The whole y_dot: ``rate`` and then ``aux_rate`` for the states after the core; with ``nz``
    controller states after the model's, their rates are the last ``nz`` entries of u."""
    Z = dyn.layout
    if nz:
        y, u, rates = tuple(y[: dyn.size]), tuple(u[: len(u) - nz]), tuple(u[len(u) - nz :])
    k = tuple(dyn.rate(Z, P, y, u, du, c, s))
    if dyn.core < dyn.size:
        k = k + tuple(dyn.aux_rate(Z, P, y, u, du, c, s, i) for i in range(dyn.core, dyn.size))
    return k + rates if nz else k


def advance_numpy(dyn: Dynamics, params, state, comp, nodes, mids, method, n_steps, h, h_last,
                  save_every, save_final, out, s0, *, k0=0, dt=0.0, sums=None, controllers=Controllers()):  # fmt: skip
    """Advance every robot by ``n_steps`` steps, in place; the reference path.

    Parameters
    ----------
    dyn : Dynamics
        The model.
    params : ndarray (N or 1, p)
        P per robot.
    state, comp : ndarray (N, n)
        The state and its Kahan corrections; updated in place.
    nodes : ndarray (S, Nt, m)
        The inputs at the step times of the run: S = 1 (constant) or n_steps + 1; Nt = 1 or N. With
        controllers, the user's input columns (the closed ones zero); else the rate's inputs.
    mids : ndarray (n_steps, Nt, m) or (0, Nt, m)
        The inputs at the half steps (RK4), or empty for the mean of the neighbouring nodes.
    method : int
        :data:`EULER` or :data:`RK4`.
    n_steps : int
        Steps to take (>= 1).
    h, h_last : float
        Step [s]; the last step of the run takes ``h_last``.
    save_every : int
        Write the saved values after every ``save_every``-th step, to slots ``s0, s0 + 1, ...``.
    save_final : int
        If nonzero and n_steps is not a multiple of save_every, write the final state to the next slot.
    out : ndarray (N, K, n_out)
        The saved values (the state first if the model saves it, then its ``saved`` values).
    s0 : int
        The slot of the first save.
    k0 : int
        The index of the run's first step in the whole simulation (its time is k0 dt).
    dt : float
        The step of the whole simulation [s] (the time of step k is k dt).
    sums : ndarray (N,), optional
        Each robot's sum of every value it saves, added to (a finite sum proves every value finite).
    controllers : Controllers
        The closed-loop inputs, if any.
    """
    args = (dyn, params, state, comp, nodes, mids, method, n_steps, h, h_last, save_every, save_final, out, s0, k0, dt, controllers, sums)
    with np.errstate(all="ignore"):  # a diverging run (an overflow, a zero pivot) is reported by the caller
        if not (state.shape[0] == 1 and params.shape[0] == 1 and nodes.shape[1] == 1):
            _advance_numpy(*args)
            return
        before = state.copy(), comp.copy(), None if sums is None else sums.copy()
        try:
            _advance_floats(*args)  # one robot: on Python floats, by the run generated for its structure
        except (ZeroDivisionError, OverflowError, ValueError):  # Python floats raise where NumPy's give inf or nan
            state[...], comp[...] = before[0], before[1]  # (a state that diverges; math.cos of an infinite heading):
            # the chunk again, on arrays of one entry
            if sums is not None:
                sums[...] = before[2]
            _advance_numpy(*args, floats=False)


def carry_width(dyn: Dynamics, method: int, nz: int = 0) -> int:
    """The columns of ``comp``, the values a run carries from one kernel call to the next, per robot:
    the Kahan compensation of each of the n = model's + controllers' states, then, for ROS2, a flag
    (1.0: formed), the LU factors of its W row by row (ms x ms) and their pivots (ms), where ms is the
    size of the block of stiff states (:func:`stiff_states`, and the controllers' states)."""
    n = dyn.size + nz
    if method != ROS2:
        return n
    return _factor_columns(n, len(stiff_states(dyn)) + nz)[2]


def _factor_columns(n: int, ms: int) -> tuple[int, int, int]:
    """Where ROS2's factors lie in ``comp`` (:func:`carry_width`): (the factors' first column, the
    pivots' first, the end), after the n compensations and the flag in column n."""
    return n + 1, n + 1 + ms * ms, n + 1 + ms * ms + ms


def new_carry(dyn: Dynamics, state: np.ndarray, method: int) -> np.ndarray:
    """``comp`` for a run from ``state`` (N, n) by ``method``: zeros, :func:`carry_width` columns."""
    return np.zeros((state.shape[0], carry_width(dyn, method, state.shape[1] - dyn.size)))


def _carried(comp, n: int, ms: int, one: bool):
    """ROS2's (factors, pivots) that ``comp`` carries (:func:`carry_width`), or None where it holds none:
    lists on floats for one robot, else arrays (N, ms, ms) and (N, ms)."""
    f, p, end = _factor_columns(n, ms)
    if comp.shape[1] < end or comp[0, n] != 1.0:
        return None
    F = comp[:, f:p].reshape(-1, ms, ms)
    piv = comp[:, p:end]
    if one:
        return [[float(F[0, i, j]) for j in range(ms)] for i in range(ms)], [int(v) for v in piv[0]]
    return F.copy(), piv.astype(np.int64)


def _carry(comp, n: int, ms: int, W) -> None:
    """Store ROS2's factors W = (M, pivots) in ``comp`` for the next call (where it has the columns)."""
    f, p, end = _factor_columns(n, ms)
    if comp.shape[1] < end:
        return
    M, piv = W
    comp[:, n] = 1.0
    comp[:, f:p] = np.asarray(M, dtype=np.float64).reshape(-1, ms * ms)
    comp[:, p:end] = np.asarray(piv, dtype=np.float64).reshape(-1, ms)


def _stage_values(nodes, mids, k):
    """The inputs of step k at its start, half step and end, each a list of m arrays over the robots."""
    m = nodes.shape[2]
    start = [nodes[k, :, j] for j in range(m)]
    if nodes.shape[0] == 1:
        return start, start, start
    end = [nodes[k + 1, :, j] for j in range(m)]
    if mids.shape[0] == 0:
        return start, [0.5 * (start[j] + end[j]) for j in range(m)], end
    return start, [mids[k, :, j] for j in range(m)], end


def _advance_numpy(dyn, params, state, comp, nodes, mids, method, n_steps, h, h_last, save_every, save_final,
                   out, s0, k0, dt, controllers, sums, floats=True):  # fmt: skip
    nm, H, Z = dyn.size, dyn.heading, dyn.layout
    nz = controllers.states  # the controllers' states, after the model's
    n = nm + nz
    N = state.shape[0]
    # one robot: Python floats, which the model's scalar arithmetic runs many times faster than arrays
    # of one entry (the same operations; its np functions through math: scalar.on_floats). advance_numpy
    # runs one robot by the run generated per structure (_advance_floats) instead: this loop on floats is
    # the reference that run is held to, to the bit (tests/test_scalar.py)
    one = floats and N == 1 and params.shape[0] == 1 and nodes.shape[1] == 1
    if one:
        dyn = scalar.on_floats_model(dyn)
    xp = scalar.FLOAT_NUMPY if one else np
    lane = float if one else (lambda x: x)
    P = tuple(lane(params[0, j]) if one else params[:, j] for j in range(params.shape[1]))
    index = np.arange(N)
    y = [lane(state[0, j]) if one else state[:, j].copy() for j in range(n)]
    cc = [lane(comp[0, j]) if one else comp[:, j].copy() for j in range(n)]
    table = nodes.shape[0] > 1
    values = (lambda rows: [float(x[0]) for x in rows]) if one else (lambda rows: rows)
    U1, U2, U4 = (values(x) for x in _stage_values(nodes, mids, 0))
    zero = [0.0 * x for x in U1]
    slot = s0
    trig = (math.cos, math.sin) if one else (np.cos, np.sin)

    def heading(yy):
        return (trig[0](yy[H]), trig[1](yy[H])) if H >= 0 else (0.0, 0.0)

    def inputs(t, yy, c, s, U):
        if not controllers:  # open loop: the nodes hold the rate's inputs already
            return U
        o = dyn.observe(Z, P, tuple(yy[:nm]), c, s)
        if one:
            got, zd = controllers.values_on_floats(t, [float(x) for x in o[:3]], [float(x) for x in o[3:6]], U, yy[nm:])
            return tuple(_project(dyn, P, got)) + tuple(zd)
        pose = np.stack(np.broadcast_arrays(*o[:3], np.empty(N))[:3], axis=-1)
        vel = np.stack(np.broadcast_arrays(*o[3:6], np.empty(N))[:3], axis=-1)
        got, zd = controllers.values(t, index, pose, vel, U, yy[nm:])
        if one:
            got, zd = ([float(np.asarray(x).reshape(-1)[0]) for x in v] for v in (got, zd))
        return tuple(_project(dyn, P, got)) + tuple(zd)

    def rates(values):
        return _project(dyn, P, values) if controllers else values

    stiff = stiff_states(dyn) + tuple(range(nm, n))  # a controller's own states are in W too
    ms = len(stiff)
    # ROS2's W, formed at the steps k0 + k that are multiples of ROS2_REFRESH and used until the next:
    # its factors (M, the pivots) are carried in comp from one call to the next (carry_width)
    W = _carried(comp, n, ms, one) if method == ROS2 else None
    fresh = True  # set at each step below, read by ros2

    def ros2(cs, U1, U4, du, hk, t):
        # (I - gamma h W) k1 = f(y); (I - gamma h W) k2 = f(y + h k1) - 2 k1; dy = h (3/2 k1 + 1/2 k2)
        nonlocal W
        c1, s1 = cs
        u1 = inputs(t, y, c1, s1, U1)
        k1 = _derivative(dyn, P, tuple(y), u1, du, c1, s1, nz)
        gh = ROS2_GAMMA * hk
        if fresh or W is None:
            M = [[0.0] * ms for _ in range(ms)] if one else np.empty((N, ms, ms))
            for a, q in enumerate(stiff):  # W by forward differences on the stiff states (a controller's loop included)
                e = ROS2_EPS * xp.maximum(1.0, xp.abs(y[q]))
                yq = list(y)
                yq[q] = y[q] + e
                e = yq[q] - y[q]
                cq, sq = _turned(c1, s1, e) if q == H else (c1, s1)
                fq = _derivative(dyn, P, tuple(yq), inputs(t, yq, cq, sq, U1) if controllers else u1, du, cq, sq, nz)
                w = gh / e
                for b, r in enumerate(stiff):
                    value = 1.0 - w * (fq[r] - k1[r]) if a == b else -(w * (fq[r] - k1[r]))
                    if one:
                        M[b][a] = value
                    else:
                        M[:, b, a] = value
            W = M, (scalar.lu(M, ms) if one else _lu_numpy(M))
        M, piv = W
        # gamma h f_t: the inputs' time dependence (a table's slope, a controller's t), by a forward difference
        e = ROS2_EPS * max(1.0, abs(t))
        e = (t + e) - t
        if controllers:
            ft = _derivative(dyn, P, tuple(y), inputs(t + e, y, c1, s1, [a + e * ((b - a) / hk) for a, b in zip(U1, U4)]), du, c1, s1, nz)
        elif not any((d != 0.0) if one else np.any(d) for d in du):  # constant inputs: the difference is k1 itself, f_t = 0
            ft = k1
        else:
            ft = _derivative(dyn, P, tuple(y), [a + e * b for a, b in zip(u1, du)], du, c1, s1)
        w = gh / e
        ft = [w * (a - b) for a, b in zip(ft, k1)]

        def solve(rhs):
            full = list(rhs)
            if one:
                for b, x in enumerate(scalar.lu_solve(M, piv, [rhs[r] for r in stiff])):
                    full[stiff[b]] = x
                return full
            x = _lu_solve_numpy(M, piv, np.stack([np.broadcast_to(rhs[r], (N,)) for r in stiff], axis=-1))
            for b, r in enumerate(stiff):
                full[r] = x[:, b]
            return full

        K1 = solve([k1[q] + ft[q] for q in range(n)])
        y2 = [y[q] + hk * K1[q] for q in range(n)]
        c2, s2 = heading(y2)
        k2 = _derivative(dyn, P, tuple(y2), inputs(t + hk, y2, c2, s2, U4), du, c2, s2, nz)
        K2 = solve([k2[q] - 2.0 * K1[q] - ft[q] for q in range(n)])
        return [hk * (1.5 * K1[q] + 0.5 * K2[q]) for q in range(n)]

    def increment(cs, U1, U2, U4, du, hk, t, exact):
        if method == ROS2:
            return ros2(cs, U1, U4, du, hk, t), 0.0
        c1, s1 = heading(y) if exact else cs
        k1 = _derivative(dyn, P, tuple(y), inputs(t, y, c1, s1, U1), du, c1, s1, nz)
        if method == EULER:
            return [hk * k for k in k1], 0.0
        hh = 0.5 * hk
        turns = []

        def stage(k, a, U, ts):
            yy = [y[q] + a * k[q] for q in range(n)]
            if H < 0:
                c, s = 0.0, 0.0
            elif exact:
                c, s = trig[0](yy[H]), trig[1](yy[H])
            else:
                d = a * k[H]
                yy[H] = y[H] + d
                turns.append(abs(d) if one else np.abs(d))
                c, s = _turned(c1, s1, d)
            return _derivative(dyn, P, tuple(yy), inputs(ts, yy, c, s, U), du, c, s, nz)

        k2 = stage(k1, hh, U2, t + hh)
        k3 = stage(k2, hh, U2, t + hh)
        k4 = stage(k3, hk, U4, t + hk)
        h6 = hk / 6.0
        d = [h6 * (k1[q] + 2.0 * k2[q] + 2.0 * k3[q] + k4[q]) for q in range(n)]
        turn = (max(turns) if one else np.maximum(np.maximum(turns[0], turns[1]), turns[2])) if turns else 0.0
        return d, turn

    cs = heading(y)
    for k in range(n_steps):
        hk = h_last if k == n_steps - 1 else h
        if table:
            U1, U2, U4 = (values(x) for x in _stage_values(nodes, mids, k))
            du = rates([(b - a) / hk for a, b in zip(U1, U4)])
        else:
            du = rates(zero)
        t = (k0 + k) * dt
        fresh = (k0 + k) % ROS2_REFRESH == 0
        d, turn = increment(cs, U1, U2, U4, du, hk, t, False)
        if H >= 0 and method == RK4:
            big = turn > _SMALL
            if np.any(big):
                exact, _ = increment(cs, U1, U2, U4, du, hk, t, True)
                d = exact if one else [np.where(big, e, f) for e, f in zip(exact, d)]
        for j in range(n):
            y[j], cc[j] = _kahan(y[j], cc[j], d[j])
        cs = heading(y)
        if (k + 1) % save_every == 0:
            _write(dyn, out, slot, P, y, cs, sums)
            slot += 1
    if save_final and n_steps % save_every != 0:
        _write(dyn, out, slot, P, y, cs, sums)
    state[:] = np.stack(np.broadcast_arrays(*y, np.empty(N))[:-1], axis=-1)
    comp[:, :n] = np.stack(np.broadcast_arrays(*cc, np.empty(N))[:-1], axis=-1)
    if W is not None:
        _carry(comp, n, ms, W)


# -- one robot on Python floats: the twin's run generated per structure ------------------------------
#
# The loop above, for one robot, spends most of its time on its own Python: lists and tuples built per
# stage, closures, a branch per robot count. _floats_source writes the same run for one structure
# (state sizes, heading, method, input kind) as one Python function with every state entry a local,
# the model's functions called as the loop calls them, the same operations in the same order, so that
# its numbers are the loop's to the bit (tests/test_scalar.py); it is compiled by exec once per process.

_FLOAT_RUNS: dict = {}  # the structure's key -> its run on floats
_FLOAT_ROWS = 4096  # saves held before they are written out


def _floats_key(dyn: Dynamics, nodes, mids, method, controllers) -> tuple:
    """What the run on floats is generated from: the model's sizes, the method and the inputs' kind."""
    nz = controllers.states
    table = nodes.shape[0] > 1
    return (dyn.size + nz, dyn.size, nz, dyn.heading, dyn.core, int(method), table, table and mids.shape[0] > 0,
            bool(controllers), dyn.project is not None, stiff_states(dyn) + tuple(range(dyn.size, dyn.size + nz)),  # a controller's own states are in W too
            dyn.saves_state, dyn.saved_core, dyn.n_saved)  # fmt: skip


def _floats_source(key: tuple) -> str:
    """The source of ``run(F, Z, P, Y, C, R, RM, n_steps, h, h_last, save_every, save_final, k0, dt, du,
    write, summing, acc)``: :func:`_advance_numpy`'s loop for one robot of the structure ``key``
    (:func:`_floats_key`) on floats; returns (y, its corrections, the sum of the saved values)."""
    n, nm, nz, H, core, method, table, given_mids, closed, projected, stiff, saves_state, saved_core, n_saved = key
    g = ", ".join
    Y = [f"y{q}" for q in range(n)]

    def tup(items):
        items = list(items)
        return f"({g(items)},)" if items else "()"

    def derivative(out, ys, U, ts, c, s, ind):
        """Lines that set out0 ... out{n-1} to y_dot at the state ys: :func:`_derivative` with the stage's inputs."""
        p = " " * ind
        lines = [f"{p}yt = {tup(ys[:nm])}"]
        u = U
        if closed:  # the stage's inputs: the controllers at its pose and velocity, then projected
            lines += [f"{p}o = observe(Z, P, yt, {c}, {s})",
                      f"{p}got, zd = control({ts}, [float(o[0]), float(o[1]), float(o[2])], [float(o[3]), float(o[4]), float(o[5])], "
                      f"{U}, [{g(ys[nm:])}])",
                      f"{p}u = tuple(project(Z, P, tuple(got)))" if projected else f"{p}u = tuple(got)"]  # fmt: skip
            u = "u"
        outs = [f"{out}{q}" for q in range(n)]
        call = f"rate(Z, P, yt, {u}, du, {c}, {s})"
        lines.append(f"{p}{g(outs[:core])}, = {call}" if core else f"{p}{call}")
        lines += [f"{p}{outs[q]} = aux(Z, P, yt, {u}, du, {c}, {s}, {q})" for q in range(core, nm)]
        lines += [f"{p}{outs[nm + b]} = zd[{b}]" for b in range(nz)]
        return lines

    def heading(ys, c, s, ind):
        return [f"{' ' * ind}{c}, {s} = " + (f"cos({ys[H]}), sin({ys[H]})" if H >= 0 else "0.0, 0.0")]

    def rk4(ind, exact):
        """RK4's increment d0 ... d{n-1} (and its largest stage angle, ``turn``, unless ``exact``)."""
        p = " " * ind
        lines = []
        if exact:
            lines += heading(Y, "c1", "s1", ind)
        else:
            lines.append(f"{p}c1, s1 = ch, sh")
        lines += derivative("k1_", Y, "U1", "t", "c1", "s1", ind)
        if method == EULER:
            return lines + [f"{p}d{q} = hk * k1_{q}" for q in range(n)]
        lines.append(f"{p}hh = 0.5 * hk")
        stages = (("k1_", "hh", "U2", "t + hh"), ("k2_", "hh", "U2", "t + hh"), ("k3_", "hk", "U4", "t + hk"))
        for i, (kold, a, U, ts) in enumerate(stages, 2):
            ys = [f"z{q}" for q in range(n)]
            lines += [f"{p}{ys[q]} = y{q} + {a} * {kold}{q}" for q in range(n)]
            if H < 0:
                lines.append(f"{p}c, s = 0.0, 0.0")
            elif exact:
                lines.append(f"{p}c, s = cos({ys[H]}), sin({ys[H]})")
            else:  # turned by the stage's small angle
                lines += [f"{p}a{i} = {a} * {kold}{H}", f"{p}{ys[H]} = y{H} + a{i}", f"{p}c, s = turned(c1, s1, a{i})"]
            lines += derivative(f"k{i}_", ys, U, ts, "c", "s", ind)
        lines.append(f"{p}h6 = hk / 6.0")
        lines += [f"{p}d{q} = h6 * (k1_{q} + 2.0 * k2_{q} + 2.0 * k3_{q} + k4_{q})" for q in range(n)]
        if H >= 0 and not exact:
            lines.append(f"{p}turn = max(abs(a2), abs(a3), abs(a4))")
        return lines

    def lu(ms, ind):
        """scalar.lu on the rows M, unrolled: the pivots piv0 ..., the factors' entries m{i}_{j}."""
        p = " " * ind
        lines = []
        for k in range(ms):
            lines += [f"{p}p = {k}", f"{p}best = abs(M[{k}][{k}])"]
            for i in range(k + 1, ms):
                lines += [f"{p}a = abs(M[{i}][{k}])", f"{p}if a > best:", f"{p}    best = a", f"{p}    p = {i}"]
            lines += [f"{p}piv{k} = p", f"{p}if p != {k}:", f"{p}    M[{k}], M[p] = M[p], M[{k}]", f"{p}row = M[{k}]"]
            lines.append(f"{p}inv = 1.0 / row[{k}]")
            if k + 1 < ms:
                lines.append(f"{p}{g(f'r{j}' for j in range(k + 1, ms))}, = row[{k + 1}:]")
            for i in range(k + 1, ms):
                lines += [f"{p}Mi = M[{i}]", f"{p}lk = Mi[{k}] * inv", f"{p}Mi[{k}] = lk"]
                lines += [f"{p}Mi[{j}] = Mi[{j}] - lk * r{j}" for j in range(k + 1, ms)]
        return lines + [f"{p}{g(f'm{i}_{j}' for j in range(ms))}, = M[{i}]" for i in range(ms)]

    def solve(pre, out, ind):
        """out = pre with its stiff entries replaced by scalar.lu_solve's, unrolled on the factors of lu()."""
        p = " " * ind
        ms = len(stiff)
        lines = [f"{p}x = [{g(f'{pre}{r}' for r in stiff)}]"]
        for k in range(ms):
            lines += [f"{p}p = piv{k}", f"{p}if p != {k}:", f"{p}    x[{k}], x[p] = x[p], x[{k}]"]
        lines.append(f"{p}{g(f'x{i}' for i in range(ms))}, = x")
        for i in range(ms):
            lines += [f"{p}x{i} = x{i} - m{i}_{j} * x{j}" for j in range(i)]
        for i in range(ms - 1, -1, -1):
            lines += [f"{p}x{i} = x{i} - m{i}_{j} * x{j}" for j in range(i + 1, ms)] + [f"{p}x{i} = x{i} / m{i}_{i}"]
        return lines + [f"{p}{out}{q} = " + (f"x{stiff.index(q)}" if q in stiff else f"{pre}{q}") for q in range(n)]

    def ros2(ind):
        p = " " * ind
        ms = len(stiff)
        lines = [f"{p}c1, s1 = ch, sh"]
        lines += derivative("k1_", Y, "U1", "t", "c1", "s1", ind)
        lines.append(f"{p}gh = GAMMA * hk")
        # W at the steps that are multiples of REFRESH (or where none is carried), its factors kept between
        lines.append(f"{p}if (k0 + k) % REFRESH == 0 or not formed:")
        pi = p + "    "
        for a, q in enumerate(stiff):  # W by forward differences on the stiff states
            ay = f"abs(y{q})"
            lines += [f"{pi}e = EPS * (1.0 if 1.0 > {ay} else {ay})", f"{pi}yq = y{q} + e", f"{pi}e = yq - y{q}"]
            lines.append(f"{pi}cq, sq = turned(c1, s1, e)" if q == H else f"{pi}cq, sq = c1, s1")
            ys = list(Y)
            ys[q] = "yq"
            lines += derivative(f"j{a}_", ys, "U1", "t", "cq", "sq", ind + 4)
            lines.append(f"{pi}w{a} = gh / e")

        def entry(b, a):  # M[b][a]: row r = stiff[b] of column a's difference quotient
            r = stiff[b]
            return f"1.0 - w{a} * (j{a}_{r} - k1_{r})" if a == b else f"-(w{a} * (j{a}_{r} - k1_{r}))"

        rows = ["[" + g(entry(b, a) for a in range(ms)) + "]" for b in range(ms)]
        lines += [f"{pi}M = [{g(rows)}]"] + lu(ms, ind + 4) + [f"{pi}formed = True"]
        # gamma h f_t: the inputs' time dependence, by a forward difference
        lines += [f"{p}e = EPS * max(1.0, abs(t))", f"{p}e = (t + e) - t"]
        if closed:
            lines.append(f"{p}Ue = [a + e * ((b - a) / hk) for a, b in zip(U1, U4)]")
            lines += derivative("ft", Y, "Ue", "t + e", "c1", "s1", ind)
        else:
            lines.append(f"{p}if not any(x != 0.0 for x in du):")
            lines += [f"{p}    ft{q} = k1_{q}" for q in range(n)]
            lines += [f"{p}else:", f"{p}    ue = [a + e * b for a, b in zip(U1, du)]"]
            lines += derivative("ft", Y, "ue", "t", "c1", "s1", ind + 4)
        lines.append(f"{p}w = gh / e")
        lines += [f"{p}ft{q} = w * (ft{q} - k1_{q})" for q in range(n)]
        lines += [f"{p}r{q} = k1_{q} + ft{q}" for q in range(n)]
        lines += solve("r", "K1_", ind)
        lines += [f"{p}z{q} = y{q} + hk * K1_{q}" for q in range(n)]
        Z2 = [f"z{q}" for q in range(n)]
        lines += heading(Z2, "c2", "s2", ind)
        lines += derivative("k2_", Z2, "U4", "t + hk", "c2", "s2", ind)
        lines += [f"{p}r{q} = k2_{q} - 2.0 * K1_{q} - ft{q}" for q in range(n)]
        lines += solve("r", "K2_", ind)
        return lines + [f"{p}d{q} = hk * (1.5 * K1_{q} + 0.5 * K2_{q})" for q in range(n)]

    def save(ind):
        p = " " * ind
        yt = tup(Y[:nm])
        parts = ([yt] if saves_state else []) + ([f"tuple(saved(Z, P, {yt}, ch, sh))"] if saved_core else [])
        parts.append(tup(f"aux_saved(Z, P, {yt}, ch, sh, {i})" for i in range(saved_core, n_saved)))
        parts.append(tup(Y[nm:]))
        return [f"{p}row = {' + '.join(parts)}", f"{p}rows.append(row)", f"{p}if summing:", f"{p}    for v in row:",
                f"{p}        acc += v", f"{p}if len(rows) == ROWS:", f"{p}    write(rows)", f"{p}    rows = []"]  # fmt: skip

    L = [
        "def run(F, Z, P, Y, C, R, RM, n_steps, h, h_last, save_every, save_final, k0, dt, du, write, summing, acc):",
        "    rate, aux, saved, aux_saved, observe, project, control, turned, cos, sin = F",
        f"    {g(Y)}, = Y",
        f"    {g(f'cc{q}' for q in range(n))}, = C[:{n}]",
        "    U1 = U2 = U4 = R[0]",
        "    rows = []",
    ]
    ms = len(stiff)
    factors = [f"m{i}_{j}" for i in range(ms) for j in range(ms)]
    pivots = [f"piv{i}" for i in range(ms)]
    if method == ROS2:  # the factors of W that the previous call formed (kernel.carry_width)
        f, q, end = _factor_columns(n, ms)
        L += [f"    formed = len(C) >= {end} and C[{n}] == 1.0", "    if formed:",
              f"        {g(factors)}, = C[{f}:{q}]", f"        {g(pivots)}, = [int(v) for v in C[{q}:{end}]]"]  # fmt: skip
    L += heading(Y, "ch", "sh", 4)
    L += ["    for k in range(n_steps):", "        hk = h_last if k == n_steps - 1 else h"]
    if table:  # the step's inputs at its start, half step and end, and their slope
        L += ["        U1, U4 = R[k], R[k + 1]"]
        L += ["        U2 = RM[k]"] if given_mids else ["        U2 = [0.5 * (a + b) for a, b in zip(U1, U4)]"]
        L += ["        du = [(b - a) / hk for a, b in zip(U1, U4)]"]
        if closed and projected:
            L += ["        du = tuple(project(Z, P, tuple(du)))"]
    L.append("        t = (k0 + k) * dt")
    if method == ROS2:
        L += ros2(8)
    else:
        L += rk4(8, False)
        if method == RK4 and H >= 0:  # a stage angle too large for the series: the step again, exactly
            L.append(f"        if turn > {_SMALL!r}:")
            L += rk4(12, True)
    for q in range(n):  # y += d with Kahan compensation (_kahan)
        L += [f"        v = d{q} - cc{q}", f"        w = y{q} + v", f"        cc{q} = (w - y{q}) - v", f"        y{q} = w"]
    L += heading(Y, "ch", "sh", 8)
    L.append("        if (k + 1) % save_every == 0:")
    L += save(12)
    L.append("    if save_final and n_steps % save_every != 0:")
    L += save(8)
    carried = [f"cc{q}" for q in range(n)]
    if method == ROS2:
        carried += ["1.0"] + factors + [f"float({v})" for v in pivots]
    L += ["    if rows:", "        write(rows)", f"    return [{g(Y)}], [{g(carried)}], acc", ""]
    return "\n".join(L)


def _floats_run(key: tuple):
    """The generated run on floats of the structure ``key``, compiled once per process."""
    run = _FLOAT_RUNS.get(key)
    if run is None:
        source = _floats_source(key)
        name = f"<wmrdyn twin on floats {key}>"
        linecache.cache[name] = (len(source), None, source.splitlines(True), name)  # its lines in tracebacks
        # ROS2's constants as Python floats: NumPy's float64 (ROS2_GAMMA is one) would make every value after
        # the first step one too, the same bits at a third of the speed
        space = {"GAMMA": float(ROS2_GAMMA), "EPS": float(ROS2_EPS), "REFRESH": ROS2_REFRESH, "ROWS": _FLOAT_ROWS}
        exec(compile(source, name, "exec"), space)
        run = _FLOAT_RUNS[key] = space["run"]
    return run


def _advance_floats(dyn, params, state, comp, nodes, mids, method, n_steps, h, h_last, save_every, save_final, out, s0,
                    k0, dt, controllers, sums):  # fmt: skip
    """:func:`_advance_numpy` for one robot on Python floats, by its run generated for the structure."""
    run = _floats_run(_floats_key(dyn, nodes, mids, method, controllers))
    fl = scalar.on_floats_model(dyn)
    Z = dyn.layout
    P = tuple(np.asarray(params[0], dtype=float).tolist())
    R = np.asarray(nodes[:, 0, :], dtype=float).tolist()
    RM = np.asarray(mids[:, 0, :], dtype=float).tolist()
    zero = [0.0 * x for x in R[0]]
    du = (list(zero) if fl.project is None else _project(fl, P, zero)) if controllers else zero
    slot = s0

    def write(rows):
        nonlocal slot
        out[0, slot : slot + len(rows), : len(rows[0])] = rows
        slot += len(rows)

    # (ROS2's LU is unrolled in the run itself)
    F = (fl.rate, fl.aux_rate, fl.saved, fl.aux_saved, fl.observe, fl.project, controllers.values_on_floats, _turned, math.cos, math.sin)
    y, c, acc = run(F, Z, P, np.asarray(state[0], dtype=float).tolist(), np.asarray(comp[0], dtype=float).tolist(), R, RM, n_steps, h, h_last, save_every, save_final, k0, dt,
                    du, write, sums is not None, 0.0 if sums is None else float(sums[0]))  # fmt: skip
    state[0] = y
    comp[0, : min(len(c), comp.shape[1])] = c[: comp.shape[1]]  # (a comp without ROS2's columns: the compensations)
    if sums is not None:
        sums[0] = acc


def saved_values(dyn: Dynamics, P, y, c, s) -> tuple:
    """The values a sample keeps: the state (if the model saves it), then the model's ``saved`` and
    ``aux_saved`` values."""
    y = tuple(y)
    values = tuple(dyn.saved(dyn.layout, P, y, c, s)) if dyn.saved_core else ()
    values += tuple(dyn.aux_saved(dyn.layout, P, y, c, s, i) for i in range(dyn.saved_core, dyn.n_saved))
    return (y if dyn.saves_state else ()) + values


def _write(dyn, out, slot, P, y, cs, sums):
    # the model's values, then the controllers' states (y's entries after the model's)
    for j, v in enumerate(saved_values(dyn, P, y[: dyn.size], *cs) + tuple(y[dyn.size :])):
        out[:, slot, j] = v
        if sums is not None:
            sums += v


# -- the compiled path: generated per model ------------------------------------------------------------


def _function_path(fn) -> tuple[str, str]:
    """(module, qualified name) by which a generated kernel imports ``fn``."""
    module, name = fn.__module__, fn.__qualname__
    if "<" in name or module in (None, "__main__"):
        raise ValueError(
            f"{getattr(fn, '__name__', fn)!r}: a model's function must be defined at the top level of an importable module to be compiled"
        )
    return module, name


_STAMPS: dict = {}


def _source_stamp(fn) -> str:
    """A hash of the source file that defines ``fn`` (so that a changed model makes a new kernel)."""
    try:
        path = inspect.getsourcefile(fn)
        key = (path, os.stat(path).st_mtime_ns)
        if key not in _STAMPS:
            _STAMPS[key] = hashlib.sha256(Path(path).read_bytes()).hexdigest()[:16]
        return _STAMPS[key]
    except (OSError, TypeError):
        return "unknown"


def _tuple(items) -> str:
    """The source of a tuple of the expressions ``items``."""
    items = list(items)
    return "(" + ", ".join(items) + ("," if len(items) == 1 else "") + ")"


_SIG = "params, state, comp, nodes, mids, method, n_steps, h, h_last, save_every, save_final, out, s0, k0, dt, sums"
"""The arguments of a kernel's ``run``, ``advance`` and ``_block`` (after ``b0, b1`` or ``lo, hi``)."""


class _Frame:
    """The sizes of a kernel of ``dyn`` with the closed loops ``closed``, and the rows of its block's work
    array W (entry q of lane j is ``W[q * B + j]``): the state y (n), its Kahan corrections (n), the
    step's increment (n), the largest stage angle (1), cos and sin of the heading (2), the inputs at the
    step's start, middle and end (3 m), their slope (m) and the parameters (p); what every piece of
    :func:`kernel_source` reads."""

    def __init__(self, dyn: Dynamics, closed: tuple):
        nm, H, p, core = dyn.size, dyn.heading, dyn.parameter_shape[1], dyn.core
        m = dyn.input_size if closed else dyn.kernel_input_size  # the columns of the nodes
        mr = dyn.kernel_input_size  # the rate's inputs
        nz = sum(entry[3] for entry in closed)  # the controllers' states, after the model's in y
        n = nm + nz
        n_model_out = (nm if dyn.saves_state else 0) + dyn.n_saved
        n_out = n_model_out + nz  # a sample: the model's values, then the controllers' states
        self.nm, self.H, self.p, self.core, self.m, self.mr, self.nz, self.n = nm, H, p, core, m, mr, nz, n
        self.n_model_out, self.n_out = n_model_out, n_out
        oY, oC, oD, oT, oCS, oF = 0, n, 2 * n, 3 * n, 3 * n + 1, 3 * n + 3
        oDU = oF + 3 * m
        oP = oDU + m
        self.oY, self.oC, self.oD, self.oT, self.oCS, self.oF, self.oDU, self.oP = oY, oC, oD, oT, oCS, oF, oDU, oP
        self.n_rows = oP + p
        self.closed = closed
        self.ctrl = [f"g{a}" for a in range(len(closed))]
        self.cargs = (", t, i, pb, vb, zb, ob, " + ", ".join(self.ctrl)) if closed else ""
        self.csig = (", " + ", ".join(self.ctrl)) if closed else ""
        # ROS2's Jacobian block: the model's stiff states, and a controller's own states (a fast
        # derivative filter, a large integral gain)
        self.stiff = stiff_states(dyn) + tuple(range(nm, n))
        self.Z = repr(tuple(int(z) for z in dyn.layout))
        self.ym = "ym" if nz else "y"  # the model's own states: the tuple's name in the generated functions
        self.prow_code = "PA[j]" if dyn.options.get("array_params") else self.tup(oP, p)  # lane j's parameters
        self.cacheable = all(entry[4] is not None for entry in closed)  # a function passed as an argument is compiled per process

    def tup(self, offset, count):
        """The source of the tuple of W's rows offset .. offset + count - 1 of lane j."""
        B = BLOCK
        return "(" + ", ".join(f"W[{(offset + q) * B} + j]" for q in range(count)) + ("," if count == 1 else "") + ")" if count else "()"


def kernel_source(dyn: Dynamics, closed: tuple = ()) -> str:
    """The Python source of the compiled kernel of ``dyn`` (see the module).

    ``closed``: for each closed-loop input, (first column, size, takes_index, states, source) in the
    user's input vector, ``states`` the number of the controller's own states (0 for a static law) and
    ``source`` how the kernel reaches it (:func:`closed_source`: imported by name, or None: passed as an
    argument, which makes the kernel uncacheable).

    The source is written in named pieces, each a function of the model and its :class:`_Frame`: the
    imports and constants (:func:`_header_source`), the whole derivative and a stage's inputs
    (:func:`_rate_source`), Euler's and RK4's increment (:func:`_increment_source`), ROS2's step
    (:func:`_ros2_source`), the drivers of the blocks (:func:`_driver_source`), the steps of a block's
    lanes (:func:`_steps_source`), its loads and saves (:func:`_io_source`), the runner and the records
    (:func:`_records_source`).
    """
    k = _Frame(dyn, closed)
    lines = []
    for piece in (_header_source, _rate_source, _increment_source, _ros2_source, _driver_source, _steps_source, _io_source):
        lines += piece(dyn, k)
    p, n_model_out = k.p, k.n_model_out
    B, csig = BLOCK, k.csig
    sig = _SIG
    lines += [
        "",
        f"def run({sig}{csig}):",
        '    """The kernel of the method on every robot, in this thread: advance_implicit for ROS2 (method 2), advance otherwise."""',
        f"    (advance_implicit if method == {ROS2} else advance)(0, (state.shape[0] + {B - 1}) // {B}, {sig}{csig})",
        "",
    ]
    if dyn.records is not None:
        lines += _records_source(dyn, n_model_out, p)
    return "\n".join(lines) + "\n"


def _header_source(dyn: Dynamics, k: "_Frame") -> list[str]:
    """The module's docstring and imports: the model's functions and the closed loops' laws, each with a
    hash of its source file (a changed model makes a new kernel); Z and B."""
    B, closed, Z = BLOCK, k.closed, k.Z
    lines = []
    fns = {"rate": dyn.rate, "saved": dyn.saved, "observe": dyn.observe}
    if dyn.aux_rate is not None:
        fns["aux_rate"] = dyn.aux_rate
    if dyn.project is not None:
        fns["project"] = dyn.project
    if dyn.aux_saved is not None:
        fns["aux_saved"] = dyn.aux_saved
    if dyn.records is not None:
        fns["records"] = dyn.records
    lines += [
        f'"""Generated by wmrdyn.engine.kernel for {dyn.name}: do not edit."""',
        "import numpy as np",
        "import numba",
        "from wmrdyn.engine.kernel import _flush, _kahan, _lu, _lu_solve, _turned",
    ]
    stamps = []
    for role, fn in fns.items():
        module, name = _function_path(fn)
        head, _, tail = name.partition(".")
        lines.append(f"from {module} import {head} as _{role}_owner" if tail else f"from {module} import {name} as _m_{role}")
        if tail:
            lines.append(f"_m_{role} = _{role}_owner.{tail}")
        stamps.append(f"# {role}: {module}.{name} {_source_stamp(fn)}")
    for a, (_, _, _, _, source) in enumerate(closed):  # controllers' laws and importable compiled inputs
        if source is not None:
            kind, module, name, stamp = source
            head, _, tail = name.partition(".")
            lines.append(f"from {module} import {head} as _c{a}" + (f"\n_c{a} = _c{a}.{tail}" if tail else ""))
            stamps.append(f"# closed loop {a} ({kind}): {module}.{name} {stamp}")
    lines += stamps
    lines += [f"Z = {Z}", f"B = {B}", ""]
    return lines


def _rate_source(dyn: Dynamics, k: "_Frame") -> list[str]:
    """``_f(P, y, u, du, c, s)``, the whole derivative, and ``_u(P, y, c, s, U, ...)``, the rate's inputs
    at a stage (the closed loops' laws evaluated at the stage's pose and velocity)."""
    nm, core, m, mr, nz, g, closed, cargs = k.nm, k.core, k.m, k.mr, k.nz, ", ".join, k.closed, k.cargs
    ym = k.ym
    lines = []
    # the whole derivative
    # (with controller states: the model sees its own states and inputs, the states' rates come last in u)
    lines += ["@numba.njit(inline='always', fastmath=False, error_model='numpy')", "def _f(P, y, u, du, c, s):"]
    ym, um = ("ym", "um") if nz else ("y", "u")
    if nz:
        lines += [f"    ym = {_tuple(f'y[{q}]' for q in range(nm))}", f"    um = {_tuple(f'u[{q}]' for q in range(mr))}"]
    lines.append(f"    r = _m_rate(Z, P, {ym}, {um}, du, c, s)")
    parts = [f"r[{q}]" for q in range(core)] + [f"_m_aux_rate(Z, P, {ym}, {um}, du, c, s, {q})" for q in range(core, nm)]
    parts += [f"u[{mr + a}]" for a in range(nz)]
    lines += [f"    return ({g(parts)},)", ""]

    # the rate's inputs at a stage
    lines += ["@numba.njit(inline='always', fastmath=False, error_model='numpy')", f"def _u(P, y, c, s, U{cargs}):"]
    if closed:
        observed = _tuple(f"y[{q}]" for q in range(nm)) if nz else "y"
        lines += [f"    o = _m_observe(Z, P, {observed}, c, s)", "    pb[0] = o[0]; pb[1] = o[1]; pb[2] = o[2]",
                  "    vb[0] = o[3]; vb[1] = o[4]; vb[2] = o[5]"]  # fmt: skip
        cols = [f"U[{q}]" for q in range(m)]
        rates, za = [], nm
        for a, (first, size, indexed, states, source) in enumerate(closed):
            lines += [f"    zb[{a}, {b}] = y[{za + b}]" for b in range(states)]
            if source is not None and source[0] == "law":  # a law of the controller's data, row i
                lines += [f"    _c{a}(t, pb, vb, zb[{a}], g{a}[min(i, g{a}.shape[0] - 1)], ob[{a}])", f"    v{a} = ob[{a}]"]
            else:  # a compiled function: imported by its name, or passed to the kernel
                call = ["t", "pb", "vb"] + ([f"zb[{a}]"] if states else []) + (["i"] if indexed else [])
                lines.append(f"    v{a} = {'g' if source is None else '_c'}{a}({g(call)})")
            for b in range(size):
                cols[first + b] = f"v{a}[{b}]"
            rates += [f"v{a}[{size + b}]" for b in range(states)]  # the controller's state rates
            za += states
        user = f"({g(cols)},)"
        lines.append(f"    pu = _m_project(Z, P, {user})" if dyn.project is not None else f"    pu = {user}")
        lines.append(f"    return ({g([f'pu[{q}]' for q in range(mr)] + rates)},)" if nz else "    return pu")
    else:
        lines.append("    return U")
    lines.append("")

    return lines


def _increment_source(dyn: Dynamics, k: "_Frame") -> list[str]:
    """``_increment``: one step's increment of Euler or RK4, its stages turned by their small angles or,
    with ``exact``, with cos and sin of every stage's heading."""
    H, n, g, closed, ctrl, cargs = k.H, k.n, ", ".join, k.closed, k.ctrl, k.cargs
    lines = []

    # one step's increment, and the same with cos and sin of every stage's heading
    def stage(knew, kold, a, Uname, ts, cvar, svar):
        # the stage's cos and sin: turned by its small angle, or (exact) from its own heading
        ys = [f"y[{q}] + {a} * {kold}[{q}]" for q in range(n)]
        out = []
        if H >= 0:
            out.append(f"    d{knew} = {a} * {kold}[{H}]")
            out += [
                "    if exact:",
                f"        {cvar}, {svar} = np.cos(y[{H}] + d{knew}), np.sin(y[{H}] + d{knew})",
                "    else:",
                f"        {cvar}, {svar} = _turned(c1, s1, d{knew})",
            ]
            ys[H] = f"y[{H}] + d{knew}"
            out.append(f"    y{knew} = ({g(ys)},)")
        else:
            out.append(f"    y{knew} = ({g(ys)},)")
            out.append(f"    {cvar}, {svar} = 0.0, 0.0")
        targs = f", {ts}, i, pb, vb, zb, ob, {g(ctrl)}" if closed else ""
        out.append(f"    k{knew} = _f(P, y{knew}, _u(P, y{knew}, {cvar}, {svar}, {Uname}{targs}), du, {cvar}, {svar})")
        return out

    # one step's increment: RK4 (or Euler, method 0), the stages turned by their small angles, or with
    # cos and sin of every stage's heading (exact: the fallback for a large stage angle)
    lines += [
        "@numba.njit(inline='always', fastmath=False, error_model='numpy')",
        f"def _increment(method, exact, P, c1, s1, y, U1, U2, U4, du, h{cargs}):",
    ]
    if H >= 0:
        lines += ["    if exact:", f"        c1, s1 = np.cos(y[{H}]), np.sin(y[{H}])"]
    targs = f", t, i, pb, vb, zb, ob, {g(ctrl)}" if closed else ""
    lines.append(f"    k1 = _f(P, y, _u(P, y, c1, s1, U1{targs}), du, c1, s1)")
    lines.append("    if method == 0:")
    lines.append(f"        return ({g(f'h * k1[{q}]' for q in range(n))}, 0.0 * h)")
    lines.append("    hh = 0.5 * h")
    lines += stage(2, "k1", "hh", "U2", "t + hh", "c2", "s2")
    lines += stage(3, "k2", "hh", "U2", "t + hh", "c3", "s3")
    lines += stage(4, "k3", "h", "U4", "t + h", "c4", "s4")
    lines.append("    h6 = h / 6.0")
    turn = "max(max(abs(d2), abs(d3)), abs(d4))" if H >= 0 else "0.0 * h"
    dys = [f"h6 * (k1[{q}] + 2.0 * k2[{q}] + 2.0 * k3[{q}] + k4[{q}])" for q in range(n)]
    lines += [f"    return ({g(dys)}, {turn})", ""]

    return lines


def _ros2_source(dyn: Dynamics, k: "_Frame") -> list[str]:
    """``_ros2``: one ROS2 step, two stages solved with the factors in M; where ``fresh`` (every
    :data:`ROS2_REFRESH`-th step of a run), first the Jacobian block by forward differences and its
    pivoted LU into M (see the module)."""
    H, m, n, g, closed, ctrl, cargs, stiff = k.H, k.m, k.n, ", ".join, k.closed, k.ctrl, k.cargs, k.stiff
    ms = len(k.stiff)
    lines = []
    # ROS2: one Jacobian block by forward differences, one pivoted LU, two stages (see the module);
    # a controller's own states are in the block too (a fast derivative filter, a large integral gain)
    lines += [
        "@numba.njit(inline='always', fastmath=False, error_model='numpy')",
        f"def _ros2(P, c1, s1, y, U1, U4, du, h, M, tn, fresh{cargs}):",
    ]
    targs = f", t, i, pb, vb, zb, ob, {g(ctrl)}" if closed else ""
    lines += [f"    u1 = _u(P, y, c1, s1, U1{targs})", "    k1 = _f(P, y, u1, du, c1, s1)", f"    gh = {ROS2_GAMMA!r} * h"]
    lines.append("    if fresh:  # W anew (every ROS2_REFRESH steps); else M holds the factors of the last")
    for a, q in enumerate(stiff):
        ys = [f"y[{r}]" for r in range(n)]
        ys[q] = "yqq"
        lines += [f"        e = {ROS2_EPS!r} * max(1.0, abs(y[{q}]))", f"        yqq = y[{q}] + e", f"        e = yqq - y[{q}]"]
        if q == H:
            lines.append("        cq, sq = _turned(c1, s1, e)")
        cq = "cq, sq" if q == H else "c1, s1"
        lines.append(f"        yq = ({g(ys)},)")
        uq = f"_u(P, yq, {cq}, U1{targs})" if closed else "u1"  # a controller's loop is in W too
        lines += [f"        fq = _f(P, yq, {uq}, du, {cq})", "        w = gh / e"]
        for b, r in enumerate(stiff):
            lines.append(
                f"        M[{b}, {a}] = 1.0 - w * (fq[{r}] - k1[{r}])" if a == b else f"        M[{b}, {a}] = -(w * (fq[{r}] - k1[{r}]))"
            )
    lines.append(f"        _lu(M, {ms})")
    # gamma h f_t: the inputs' time dependence (a table's slope, a controller's t), by a forward difference
    lines += [f"    e = {ROS2_EPS!r} * max(1.0, abs(tn))", "    e = (tn + e) - tn"]
    if closed:
        lines.append(f"    Ue = ({g(f'U1[{q}] + e * ((U4[{q}] - U1[{q}]) / h)' for q in range(m))}{',' if m == 1 else ''})")
        lines.append(f"    fe = _f(P, y, _u(P, y, c1, s1, Ue, t + e, i, pb, vb, zb, ob, {g(ctrl)}), du, c1, s1)")
    else:
        mu = dyn.kernel_input_size
        still = " and ".join(f"du[{q}] == 0.0" for q in range(mu)) or "True"
        lines += [f"    if {still}:", "        fe = k1  # constant inputs: the difference is k1 itself, f_t = 0", "    else:",
                  f"        fe = _f(P, y, ({g(f'u1[{q}] + e * du[{q}]' for q in range(mu))}{',' if mu == 1 else ''}), du, c1, s1)"]  # fmt: skip
    lines += ["    w = gh / e", f"    ft = ({g(f'w * (fe[{q}] - k1[{q}])' for q in range(n))},)"]
    lines += [f"    M[{b}, {ms}] = k1[{r}] + ft[{r}]" for b, r in enumerate(stiff)] + [f"    _lu_solve(M, {ms})"]
    K1 = [f"k1[{q}] + ft[{q}]" for q in range(n)]
    for b, r in enumerate(stiff):
        K1[r] = f"M[{b}, {ms}]"
    lines.append(f"    K1 = ({g(K1)},)")
    lines.append(f"    y2 = ({g(f'y[{q}] + h * K1[{q}]' for q in range(n))},)")
    lines.append(f"    c2, s2 = np.cos(y2[{H}]), np.sin(y2[{H}])" if H >= 0 else "    c2, s2 = 0.0, 0.0")
    targs2 = f", t + h, i, pb, vb, zb, ob, {g(ctrl)}" if closed else ""
    lines.append(f"    k2 = _f(P, y2, _u(P, y2, c2, s2, U4{targs2}), du, c2, s2)")
    lines += [f"    M[{b}, {ms}] = k2[{r}] - 2.0 * K1[{r}] - ft[{r}]" for b, r in enumerate(stiff)] + [f"    _lu_solve(M, {ms})"]
    K2 = [f"k2[{q}] - 2.0 * K1[{q}] - ft[{q}]" for q in range(n)]
    for b, r in enumerate(stiff):
        K2[r] = f"M[{b}, {ms}]"
    lines.append(f"    K2 = ({g(K2)},)")
    lines += [f"    return ({g(f'h * (1.5 * K1[{q}] + 0.5 * K2[{q}])' for q in range(n))}, 0.0 * h)", ""]

    return lines


def _driver_source(dyn: Dynamics, k: "_Frame") -> list[str]:
    """``advance`` and ``advance_implicit`` (the blocks b0 .. b1 - 1) and their ``_block`` drivers."""
    H, p, n, n_out, oC, oD, oT, oP = k.H, k.p, k.n, k.n_out, k.oC, k.oD, k.oT, k.oP
    rows, B, SMALL, HELD, closed, csig, ms, cacheable = k.n_rows, BLOCK, _SMALL, _HELD, k.closed, k.csig, len(k.stiff), k.cacheable
    lines = []
    # the drivers and their blocks: the explicit methods' (euler, rk4) and ROS2's, each compiled when
    # first called, so that a run of one does not compile the other
    sig = _SIG
    for suffix in ("", "_implicit"):
        lines += (
            [
                f"@numba.njit(nogil=True, cache={cacheable}, fastmath=False, error_model='numpy')",
                f"def advance{suffix}(b0, b1, {sig}{csig}):",
                "    N = state.shape[0]",
                "    for b in range(b0, b1):",
                f"        lo = np.int64(b) * {B}",
                f"        _block{suffix}(lo, min(N, lo + {B}), {sig}{csig})",
                "",
                "@numba.njit(fastmath=False, error_model='numpy')",
                f"def _block{suffix}(lo, hi, {sig}{csig}):",
                "    L = hi - lo",
                # runtime values where a constant gains nothing: a constant argument is a literal type to
                # Numba, and each literal compiles the callee once more. The step keeps its literals (0,
                # False): they let the block's loop vectorize, 3.6x faster for 1000 differential drives
                "    zero = np.int64(lo - lo)",
                "    no = L < 0",
                "    yes = L > 0",
                "    last = nodes.shape[1] - 1",
                "    table = nodes.shape[0] > 1",
                "    averaged = mids.shape[0] == 0",
                "    prow = params.shape[0] - 1",
                f"    W = np.zeros({rows * B})",
                "    pb = np.empty(3)",
                "    vb = np.empty(3)",
                f"    zb = np.empty(({max(len(closed), 1)}, {max([entry[3] for entry in closed] + [1])}))",
                f"    ob = np.empty(({max(len(closed), 1)}, {max([entry[1] + entry[3] for entry in closed] + [1])}))",
                f"    PA = np.empty((L, {max(p, 1)}))",
            ]
            + (_carry_in(n, ms) if suffix else [])
            + [
                "    for j in range(L):",
                "        i = lo + j",
                f"        for q in range({n}):",
                f"            W[q * {B} + j] = state[i, q]",
                f"            W[({oC} + q) * {B} + j] = comp[i, q]",
                f"        for q in range({p}):",
                f"            W[({oP} + q) * {B} + j] = params[min(i, prow), q]",
                "            PA[j, q] = params[min(i, prow), q]",
                "        _load(W, j, nodes, mids, zero, min(i, last), no, averaged, h)",
                "    _cos_sin(W, L)",
                "    until_save = save_every",
                "    slot = s0",
                f"    S = np.empty((L, {HELD}, {max(n_out, 1)}))",
                "    held = zero",
                "    for k in range(n_steps):",
                "        hk = h_last if k == n_steps - 1 else h",
                "        t = (k0 + k) * dt",
                "        if table:",
                "            for j in range(L):",
                "                _load(W, j, nodes, mids, k, min(lo + j, last), yes, averaged, hk)",
            ]
        )
        if suffix:
            lines += [f"        fresh = (k0 + k) % {ROS2_REFRESH} == 0 or not formed",
                      f"        _steps_implicit(W, L, hk, t, lo, pb, vb, zb, ob, PA, M, fresh{csig})", "        formed = yes"]  # fmt: skip
        else:
            lines.append(f"        _steps_lanes(W, L, method, hk, t, lo, pb, vb, zb, ob, PA{csig})")
        if H >= 0 and not suffix:
            lines += [
                "        if method == 1:",
                "            for j in range(L):",
                f"                if W[{oT * B} + j] > {SMALL}:",
                f"                    _steps(W, j, j + 1, 1, True, hk, t, lo, pb, vb, zb, ob, PA{csig})",
            ]
        lines += [
            f"        for q in range({n}):",
            "            for j in range(L):",
            f"                o = q * {B} + j",
            f"                W[o], W[{oC * B} + o] = _kahan(W[o], W[{oC * B} + o], W[{oD * B} + o])",
            "        _cos_sin(W, L)",
            "        until_save -= 1",
            "        if until_save == 0:",
            "            until_save = save_every",
            "            _save(W, L, S, held, PA)",
            "            held += 1",
            f"            if held == {HELD}:",
            "                _flush(S, lo, L, held, out, slot, sums)",
            "                slot += held",
            "                held = zero",
            "    if save_final != 0 and until_save != save_every:",
            "        _save(W, L, S, held, PA)",
            "        held += 1",
            "    _flush(S, lo, L, held, out, slot, sums)",
            "    for j in range(L):",
            f"        for q in range({n}):",
            f"            state[lo + j, q] = W[q * {B} + j]",
            f"            comp[lo + j, q] = W[({oC} + q) * {B} + j]",
        ]
        lines += (_carry_out(n, ms) if suffix else []) + [""]
    return lines


def _carry_in(n: int, ms: int) -> list[str]:
    """The ROS2 block's lines that make M (L, ms, ms + 2), each lane's W (its factors, the right-hand
    side's column, the pivots' column, :func:`_lu`), with the factors that ``comp`` carries
    (:func:`carry_width`); ``formed``: whether it carried them."""
    f, F, end = _factor_columns(n, ms)
    return [f"    M = np.zeros((L, {max(ms, 1)}, {ms + 2}))",
            f"    formed = comp.shape[1] >= {end} and comp[lo, {n}] == 1.0",
            "    if formed:",
            "        for j in range(L):",
            f"            for a in range({ms}):",
            f"                for b in range({ms}):",
            f"                    M[j, a, b] = comp[lo + j, {f} + {ms} * a + b]",
            f"                M[j, a, {ms + 1}] = comp[lo + j, {F} + a]"]  # fmt: skip


def _carry_out(n: int, ms: int) -> list[str]:
    """The ROS2 block's lines that store each lane's factors in ``comp`` for the next call."""
    f, F, end = _factor_columns(n, ms)
    return [f"    if comp.shape[1] >= {end}:",
            "        for j in range(L):",
            f"            comp[lo + j, {n}] = 1.0",
            f"            for a in range({ms}):",
            f"                for b in range({ms}):",
            f"                    comp[lo + j, {f} + {ms} * a + b] = M[j, a, b]",
            f"                comp[lo + j, {F} + a] = M[j, a, {ms + 1}]"]  # fmt: skip


def _steps_source(dyn: Dynamics, k: "_Frame") -> list[str]:
    """``_steps`` and ``_steps_implicit``: the step of every lane of a block, a loop with the model's
    arithmetic inlined."""
    m, n, oY, oD, oT, oCS, oF = k.m, k.n, k.oY, k.oD, k.oT, k.oCS, k.oF
    oDU, B, g, closed, ctrl, csig, tup = k.oDU, BLOCK, ", ".join, k.closed, k.ctrl, k.csig, k.tup
    prow_code = k.prow_code
    lines = []
    # the step of every lane: a loop over the block with the model's arithmetic inlined
    targs = f", t, lo + j, pb, vb, zb, ob, {g(ctrl)}" if closed else ""
    lane = [
        f"        P = {prow_code}",
        f"        y = {tup(oY, n)}",
        f"        U1 = {tup(oF, m)}",
        f"        U2 = {tup(oF + m, m)}",
        f"        U4 = {tup(oF + 2 * m, m)}",
        f"        du = {tup(oDU, m)}",
    ]
    if closed and dyn.project is not None:
        lane.append("        du = _m_project(Z, P, du)")
    # the step of every lane of the block, inlined into it (as a call once a step, one robot ran a quarter
    # slower: the loads of P and the inputs come back every step), its lane loop from a literal 0 so that
    # LLVM vectorizes it; and, as a function of its own, one lane's step again with cos and sin of every
    # stage's heading (exact): each typed once
    for name, args, start, exact, inline in (
        ("_steps_lanes", "L, method", "", "False", ", inline='always'"),
        ("_steps", "j0, L, method, exact", "j0, ", "exact", ""),
    ):
        lines += [f"@numba.njit(fastmath=False{inline}, error_model='numpy')", f"def {name}(W, {args}, hk, t, lo, pb, vb, zb, ob, PA{csig}):",
                  f"    for j in range({start}L):"]  # fmt: skip
        lines += lane
        lines.append(f"        d = _increment(method, {exact}, P, W[{oCS * B} + j], W[{(oCS + 1) * B} + j], y, U1, U2, U4, du, hk{targs})")
        lines += [f"        W[{(oD + q) * B} + j] = d[{q}]" for q in range(n)]
        lines += [f"        W[{oT * B} + j] = d[{n}]", ""]
    lines += [
        "@numba.njit(fastmath=False, error_model='numpy')",
        f"def _steps_implicit(W, L, hk, t, lo, pb, vb, zb, ob, PA, M, fresh{csig}):",
        "    for j in range(L):",
    ]
    lines += lane
    lines.append(f"        d = _ros2(P, W[{oCS * B} + j], W[{(oCS + 1) * B} + j], y, U1, U4, du, hk, M[j], t, fresh{targs})")
    lines += [f"        W[{(oD + q) * B} + j] = d[{q}]" for q in range(n)]
    lines += [f"        W[{oT * B} + j] = d[{n}]", ""]
    return lines


def _io_source(dyn: Dynamics, k: "_Frame") -> list[str]:
    """``_load``, ``_cos_sin`` and ``_save``: a block's inputs, headings and saved values (written out by
    the engine's own :func:`_flush`)."""
    nm, H, m, nz, n, n_model_out, oY = k.nm, k.H, k.m, k.nz, k.n, k.n_model_out, k.oY
    oCS, oF, oDU, B, tup, ym, prow_code = k.oCS, k.oF, k.oDU, BLOCK, k.tup, k.ym, k.prow_code
    lines = []
    # inputs into the block: start, half step, end and the slope over the step
    lines += [
        "@numba.njit(fastmath=False, error_model='numpy')",
        "def _load(W, j, nodes, mids, k, q, table, averaged, hk):",
        f"    for a in range({m}):",
        "        f1 = nodes[k, q, a]",
        "        f4 = nodes[k + 1, q, a] if table else f1",
        "        if not table:",
        "            f2 = f1",
        "        elif averaged:",
        "            f2 = 0.5 * (f1 + f4)",
        "        else:",
        "            f2 = mids[k, q, a]",
        f"        W[({oF} + a) * {B} + j] = f1",
        f"        W[({oF + m} + a) * {B} + j] = f2",
        f"        W[({oF + 2 * m} + a) * {B} + j] = f4",
        f"        W[({oDU} + a) * {B} + j] = (f4 - f1) / hk if table else 0.0",
        "",
        "@numba.njit(fastmath=False, error_model='numpy')",
        "def _cos_sin(W, L):",
        "    for j in range(L):",
    ]
    if H >= 0:
        lines += [f"        W[{oCS * B} + j] = np.cos(W[{H * B} + j])", f"        W[{(oCS + 1) * B} + j] = np.sin(W[{H * B} + j])"]
    else:
        lines += ["        pass"]
    lines += [
        "",
        "@numba.njit(fastmath=False, error_model='numpy')",
        "def _save(W, L, S, held, PA):",
        "    for j in range(L):",
        f"        P = {prow_code}",
        f"        y = {tup(oY, n)}",
        f"        c, s = W[{oCS * B} + j], W[{(oCS + 1) * B} + j]",
    ]
    if nz:
        lines.append(f"        ym = {_tuple(f'y[{q}]' for q in range(nm))}")
    if dyn.saves_state:
        lines += [f"        S[j, held, {q}] = y[{q}]" for q in range(nm)]
    base = nm if dyn.saves_state else 0
    if dyn.saved_core:
        lines.append(f"        v = _m_saved(Z, P, {ym}, c, s)")
        lines += [f"        S[j, held, {base + q}] = v[{q}]" for q in range(dyn.saved_core)]
    lines += [f"        S[j, held, {base + q}] = _m_aux_saved(Z, P, {ym}, c, s, {q})" for q in range(dyn.saved_core, dyn.n_saved)]
    lines += [f"        S[j, held, {n_model_out + a}] = y[{nm + a}]" for a in range(nz)]
    lines += [""]  # _flush, the saves written out, is the engine's own (imported): the same for every kernel
    return lines


def _records_source(dyn: Dynamics, n_out: int, p: int) -> list[str]:
    """``record_range(b0, b1, params, samples, U, dU, out)``: the model's ``records`` at the robot-samples
    b0 to b1 - 1 (:class:`Kernel` spreads them over threads); and ``warm_records()``, which compiles it
    (for the background compile)."""
    g = ", ".join
    m, R = dyn.input_size, dyn.n_records

    def tup(arr, row, count, col="j"):
        return "(" + g(f"{arr}[{row}, {col}, {q}]" for q in range(count)) + ("," if count == 1 else "") + ")" if count else "()"

    prow = "params[pr]" if dyn.options.get("array_params") else (
        "(" + g(f"params[pr, {q}]" for q in range(p)) + ("," if p == 1 else "") + ")" if p else "()")  # fmt: skip
    return (
        [
            "@numba.njit(nogil=True, cache=True, fastmath=False, error_model='numpy')",
            "def record_range(b0, b1, params, samples, U, dU, out):",
            "    prow = params.shape[0] - 1",
            "    urow, ucol = U.shape[0] - 1, U.shape[1] - 1",
            "    drow, dcol = dU.shape[0] - 1, dU.shape[1] - 1",
            "    K = samples.shape[1]",
            "    for b in range(b0, b1):  # robot-samples b0 to b1 - 1, robot by robot (one robot's samples may be split)",
            "        r = np.int64(b) // K",
            "        j = np.int64(b) - r * K",
            "        ur, dr = min(r, urow), min(r, drow)",
            "        pr = min(r, prow)",
            "        uj, dj = min(j, ucol), min(j, dcol)",
            f"        P = {prow}",
            f"        x = _m_records(Z, P, {tup('samples', 'r', n_out)}, {tup('U', 'ur', m, 'uj')}, {tup('dU', 'dr', m, 'dj')})",
        ]
        + [f"        out[r, j, {q}] = x[{q}]" for q in range(R)]
        + [
            "",
            "def warm_records():",
            f"    record_range(0, 1, np.ones((1, {max(p, 1)})), np.ones((1, 1, {n_out})), np.zeros((1, 1, {m})), np.zeros((1, 1, {m})), np.empty((1, 1, {R})))",
            "",
        ]
    )


def records(dyn: Dynamics, params, samples, U, dU, *, compiled: bool, threads: int | None = None) -> np.ndarray:
    """The model's ``records`` at every sample, shape (N, K, n_records).

    ``params`` (N or 1, p); ``samples`` (N, K, n_out), the run's saved values; ``U``, ``dU`` (N or 1,
    K or 1, m): the user's inputs and their rates at the samples (one sample: constant over the run). ``compiled``: in the kernel module's
    ``record_range`` (the run's kernel ran compiled) on up to ``threads`` threads (:class:`Kernel`), else on
    NumPy arrays over blocks of samples.
    """
    N, Kn = samples.shape[:2]
    out = np.empty((N, Kn, dyn.n_records))
    if compiled:
        f = np.ascontiguousarray
        record_all = Kernel(kernel_module(dyn).record_range, lambda args: args[1].shape[0] * args[1].shape[1])
        record_all(f(params, dtype=np.float64), f(samples), f(U, dtype=np.float64), f(dU, dtype=np.float64), out, threads=threads)
        return out
    P = tuple(params[:, j : j + 1] for j in range(params.shape[1]))
    block = max(1, _RECORD_ROBOT_SAMPLES // N)
    with np.errstate(all="ignore"):  # a diverged run is reported by the engine's checks
        for a in range(0, Kn, block):
            part = slice(a, min(Kn, a + block))
            v = tuple(samples[:, part, j] for j in range(samples.shape[2]))
            pu, pd = (part if X.shape[1] > 1 else slice(None) for X in (U, dU))  # one sample: constant
            u = tuple(U[:, pu, j] for j in range(U.shape[2]))
            du = tuple(dU[:, pd, j] for j in range(dU.shape[2]))
            for q, x in enumerate(dyn.records(dyn.layout, P, v, u, du)):
                out[:, part, q] = x
    return out


NUMPY_RECORDS = 1 << 16
"""Up to this many robot-samples, a compiled run's records are evaluated on NumPy arrays (a few
milliseconds, and no compile of the kernel module's ``record_all``, which the background compile
prepares for larger runs)."""

_RECORD_ROBOT_SAMPLES = 1 << 16
"""Robot-samples per block of the NumPy records (bounds the temporaries' memory)."""


_MODULES: dict = {}
"""The generated kernel module of each model shape, once per process."""


def kernel_module(dyn: Dynamics, closed: tuple = ()):
    """The generated module of ``dyn``'s kernel (written and imported once per process)."""
    fns = (dyn.rate, dyn.aux_rate, dyn.saved, dyn.aux_saved, dyn.observe, dyn.project, dyn.records)
    shape = (fns, dyn.size, dyn.heading, tuple(dyn.layout), dyn.parameter_shape[1], dyn.core, dyn.input_size,
             dyn.kernel_input_size, dyn.saves_state, dyn.n_saved, dyn.saved_core, dyn.name, closed, dyn.options.get("array_params"))  # fmt: skip
    module = _MODULES.get(shape)
    if module is None:
        module = _MODULES[shape] = generated_module("wmrdyn_kernel", kernel_source(dyn, closed))
    return module


if HAVE_NUMBA:

    @numba.njit(error_model="numpy")
    def _evaluate3(fn, t, pose, velocity, out):  # pragma: no cover - compiled
        pb = np.empty(3)
        vb = np.empty(3)
        for r in range(out.shape[0]):
            for j in range(out.shape[1]):
                for a in range(3):
                    pb[a] = pose[r, j, a]
                    vb[a] = velocity[r, j, a]
                v = fn(t[j], pb, vb)
                for a in range(out.shape[2]):
                    out[r, j, a] = v[a]

    @numba.njit(error_model="numpy")
    def _evaluate4(fn, t, pose, velocity, out):  # pragma: no cover - compiled
        pb = np.empty(3)
        vb = np.empty(3)
        for r in range(out.shape[0]):
            for j in range(out.shape[1]):
                for a in range(3):
                    pb[a] = pose[r, j, a]
                    vb[a] = velocity[r, j, a]
                v = fn(t[j], pb, vb, r)
                for a in range(out.shape[2]):
                    out[r, j, a] = v[a]

    def _states_loop(indexed):
        @numba.njit(error_model="numpy")
        def loop(fn, t, pose, velocity, z, out):  # pragma: no cover - compiled
            pb = np.empty(3)
            vb = np.empty(3)
            zb = np.empty(z.shape[2])
            for r in range(out.shape[0]):
                for j in range(out.shape[1]):
                    for a in range(3):
                        pb[a] = pose[r, j, a]
                        vb[a] = velocity[r, j, a]
                    for a in range(z.shape[2]):
                        zb[a] = z[r, j, a]
                    v = fn(t[j], pb, vb, zb, r) if indexed else fn(t[j], pb, vb, zb)
                    for a in range(out.shape[2]):
                        out[r, j, a] = v[a]

        return loop

    # a controller with states z: fn(t, pose, velocity, z) or fn(t, pose, velocity, z, i) (a constant
    # of the closure, so that each compiles only the call it makes)
    _evaluate_states = {False: _states_loop(False), True: _states_loop(True)}


def closed_source(function):
    """How a kernel reaches a closed-loop input: ``("law", module, name, stamp)`` for a controller's law
    (:class:`~wmrdyn.engine.inputs.Law`), ``("call", module, name, stamp)`` for a compiled function
    defined at the top level of an importable module (both imported by name: the kernel is cached on
    disk), or None for a function defined elsewhere (``__main__``, a notebook, a closure), which is
    passed to the kernel as an argument and compiled once per process."""
    fn = getattr(function, "law", None)
    kind = "law"
    if fn is None:
        fn, kind = getattr(function, "fn", None), "call"
        if fn is None or not hasattr(fn, "py_func"):
            return None
    module, name = getattr(fn, "__module__", None), getattr(fn, "__qualname__", "<")
    if module in (None, "__main__") or "<" in name:
        if kind == "law":
            raise ValueError(f"{function.name}: a controller's law must be defined at the top level of an importable module")
        return None
    try:  # the name must lead back to this very function in a fresh process too
        target = importlib.import_module(module)
        for part in name.split("."):
            target = getattr(target, part)
    except (ImportError, AttributeError):
        target = None
    if target is not fn:
        if kind == "law":
            raise ValueError(f"{function.name}: {module}.{name} does not name the controller's law")
        return None
    return kind, module, name, _source_stamp(fn.py_func if kind == "call" else fn)


def closed_argument(function, source):
    """What the kernel takes for a closed-loop input: a law's parameters (rows, p), the function itself
    (passed), or a placeholder array (imported by name)."""
    if source is None:
        return function.fn
    if source[0] == "law":
        return function.params
    return _PLACEHOLDER


_PLACEHOLDER = np.zeros((1, 1))


def _evaluator_source(source, size: int, states: int, indexed: bool) -> str:
    """``evaluate(t, pose, velocity, z, C, out)``: a closed-loop input imported by name at every sample."""
    kind, module, name, stamp = source
    head, _, tail = name.partition(".")
    lines = [
        '"""Generated by wmrdyn.engine.kernel: a closed-loop input at the samples; do not edit."""',
        "import numpy as np",
        "import numba",
        f"from {module} import {head} as _c" + (f"\n_c = _c.{tail}" if tail else ""),
        f"# {kind}: {module}.{name} {stamp}",
        "",
        "@numba.njit(cache=True, error_model='numpy')",
        "def evaluate(t, pose, velocity, z, C, out):",
        "    pb = np.empty(3)",
        "    vb = np.empty(3)",
        f"    zb = np.empty({max(states, 1)})",
        f"    ob = np.empty({size + states})",
        "    for r in range(out.shape[0]):",
        "        for j in range(out.shape[1]):",
        "            for q in range(3):",
        "                pb[q] = pose[r, j, q]",
        "                vb[q] = velocity[r, j, q]",
        f"            for q in range({states}):",
        "                zb[q] = z[r, j, q]",
    ]
    if kind == "law":
        lines += ["            _c(t[j], pb, vb, zb, C[min(r, C.shape[0] - 1)], ob)",
                  f"            for q in range({size}):", "                out[r, j, q] = ob[q]"]  # fmt: skip
    else:
        call = ["t[j]", "pb", "vb"] + (["zb"] if states else []) + (["r"] if indexed else [])
        lines.append(f"            v = _c({', '.join(call)})")
        lines += [f"            out[r, j, {q}] = v[{q}]" for q in range(size)]
    return "\n".join(lines) + "\n"


_PYTHON_SAMPLES = 20000
"""Up to this many robot-samples, a controller's input at the samples is evaluated in Python (no compile)."""


def evaluate(function, t, pose, velocity, z=None) -> np.ndarray:
    """A closed-loop input at every sample: shape (N, K, size), from the samples' t (K,), pose and
    velocity (N, K, 3) and, for a controller with states, their values z (N, K, states). A compiled
    function runs in one compiled loop; any other is called sample by sample."""
    N, Kn = pose.shape[:2]
    out = np.empty((N, Kn, function.size))
    fn = getattr(function, "fn", None)
    states = getattr(function, "states", 0)
    source = closed_source(function) if HAVE_NUMBA and getattr(function, "indexed", None) is not None else None
    if source is not None and (
        source[0] == "call" or N * Kn > _PYTHON_SAMPLES
    ):  # imported by name: a small generated module, cached on disk
        module = generated_module("wmrdyn_evaluate", _evaluator_source(source, function.size, states, bool(function.indexed)))
        zs = np.ascontiguousarray(z if states else np.zeros((N, Kn, 0)), dtype=np.float64)
        C = closed_argument(function, source)
        module.evaluate(np.ascontiguousarray(t, dtype=float), np.ascontiguousarray(pose), np.ascontiguousarray(velocity), zs, C, out)
        return out
    if HAVE_NUMBA and getattr(function, "indexed", None) is not None and fn is not None and hasattr(fn, "py_func"):
        t = np.ascontiguousarray(t, dtype=float)
        if states:
            _evaluate_states[bool(function.indexed)](fn, t, pose, velocity, np.ascontiguousarray(z), out)
        else:
            (_evaluate4 if function.indexed else _evaluate3)(fn, t, pose, velocity, out)
        return out
    indexed = getattr(function, "indexed", False)
    call = function.fn if getattr(function, "law", None) is not None else function  # a law: fn(t, pose, velocity[, z], i)
    for r in range(N):
        for j in range(Kn):
            args = (t[j], pose[r, j], velocity[r, j]) + ((z[r, j],) if states else ())
            out[r, j] = (call(*args, r) if indexed else call(*args))[: function.size]
    return out


def compiled(dyn: Dynamics, closed: tuple = (), method: int = RK4) -> "Kernel":
    """The compiled kernel of ``dyn`` for ``method``, a :class:`Kernel`: ``kernel(params, state, comp, nodes,
    mids, method, n_steps, h, h_last, save_every, save_final, out, s0, k0, dt, sums[, controllers...],
    threads=None)``, the arguments of :func:`advance_numpy` (the closed-loop functions last, in the order of
    ``closed``). It runs the module's ``advance`` (Euler, RK4) or ``advance_implicit`` (ROS2), each
    compiled when first called, on the blocks of robots."""
    if not HAVE_NUMBA:
        raise RuntimeError("Numba is not available")
    module = kernel_module(dyn, closed)
    return Kernel(module.advance_implicit if method == ROS2 else module.advance, _blocks)


def _blocks(args) -> int:
    """The blocks of BLOCK robots of a kernel call (``args[1]``, the state, has a row per robot)."""
    return (args[1].shape[0] + BLOCK - 1) // BLOCK


class Kernel:
    """A compiled function of the engine that works on ranges of independent units (the blocks of robots of
    a kernel, the robot-samples of the records): ``kernel(*args, threads=None)`` runs every unit, spread
    over up to ``threads`` threads (default Numba's ``numba.get_num_threads()``, which ``NUMBA_NUM_THREADS``
    sets), each a contiguous range of units in the ``nogil`` function ``dispatcher(u0, u1, *args)``.

    Python threads rather than Numba's ``parallel=True``: the parfor's lowering was a third of a kernel's
    compile (``docs/architecture.md``), for a loop whose iterations share nothing. The calling thread
    runs the first range itself; a call returns only when every range is done (an interrupt that
    arrives meanwhile is raised after that, so that no thread is left writing into the arrays).
    """

    def __init__(self, dispatcher, units):
        self.dispatcher = dispatcher
        self.units = units  # args -> how many units the call has
        self.module_name = dispatcher.__module__

    def arguments(self, args) -> tuple:
        """The dispatcher's arguments for one call on every unit (for the type checks of ``_compile``)."""
        return (0, self.units(args)) + tuple(args)

    def __call__(self, *args, threads=None):
        n = self.units(args)
        T = min(numba.get_num_threads() if threads is None else int(threads), n)
        if T <= 1:
            self.dispatcher(0, n, *args)
            return
        edges = [n * a // T for a in range(T + 1)]
        pool = _pool(T - 1)
        futures = [pool.submit(self.dispatcher, edges[a], edges[a + 1], *args) for a in range(1, T)]
        interrupted = None
        try:
            self.dispatcher(edges[0], edges[1], *args)
        except BaseException as error:  # noqa: BLE001 - raised again once the other threads are done
            interrupted = error
        while True:
            try:
                concurrent.futures.wait(futures)
                break
            except BaseException as error:  # noqa: BLE001
                interrupted = interrupted or error
        if interrupted is not None:
            raise interrupted
        for future in futures:
            future.result()


_POOL: list = []
"""[(process id, workers, executor)]: the threads of :class:`Kernel`, made anew in a forked child."""


def _pool(workers: int):
    """The executor of at least ``workers`` threads: made anew in a forked child (the parent's threads are
    not there), or replaced, its threads let go, where more are asked for."""
    if not _POOL or _POOL[0][0] != os.getpid() or _POOL[0][1] < workers:
        if _POOL and _POOL[0][0] == os.getpid():
            _POOL[0][2].shutdown(wait=False)
        executor = concurrent.futures.ThreadPoolExecutor(max_workers=workers, thread_name_prefix="wmrdyn-kernel", initializer=_quiet_thread)
        _POOL[:] = [(os.getpid(), workers, executor)]
    return _POOL[0][2]


def _quiet_thread() -> None:
    """A pool thread blocks SIGINT, SIGTERM and SIGHUP, so that the kernel delivers a signal to the process
    to the main thread, where Python handles it (and where a program may hold it back for a few calls)."""
    if hasattr(signal, "pthread_sigmask"):
        signal.pthread_sigmask(signal.SIG_BLOCK, _DEFERRED)
