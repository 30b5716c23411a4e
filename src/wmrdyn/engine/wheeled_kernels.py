"""Fused time-stepping kernels for N wheeled robots of fixed geometry, in mobility coordinates.

The robots share one wheel layout without steering (differential drive, mecanum, omni, any layout of
fixed standard and Swedish wheels); their chassis may differ. Same style as :mod:`wmrdyn.engine.kernels`:
the arithmetic is a few plain functions that Numba compiles into the parallel driver
:func:`advance_numba` and that :func:`advance_numpy` calls on arrays of all N robots, so both paths
agree to rounding.

The reduction (lecture notation; see :mod:`wmrdyn.wheeled.robot` for the constrained dynamics). With fixed
geometry the constraint matrix A, the wheel-rate matrix H and the input matrix B = H_d^T are constant,
and so is the mobility matrix S (3 x k, orthonormal columns spanning the null space of A, S^T A^T = 0,
k = degree of mobility). Every admissible velocity is

    xi = S z                      (z: the k mobility coordinates [m/s or rad/s])

and, A being constant, A xi_dot = 0 makes the accelerations admissible too: xi_dot = S z_dot.
The constrained dynamics

    D_w xi_dot + n_w(xi) = B w + tau + A^T lambda,      D_w = D + H^T I_w H

have velocity terms n_w(xi) = n(xi) + H^T I_w H_dot xi = n(xi): H_dot = 0 for fixed geometry, so the
wheel spins add inertia and no velocity terms. A left product with S^T removes the constraint forces
(S^T A^T lambda = 0) and leaves k ordinary differential equations:

    M_r z_dot + S^T n(S z) = S^T (B w + tau),     M_r = S^T D_w S  (k x k, positive definite)
    eta_dot = J(psi) S z

This is exactly the KKT solution of :meth:`wmrdyn.WheeledRobot.forward_dynamics`, xi_dot =
S M_r^-1 S^T f with f = B w + tau - n(xi), written in the coordinates in which the constraints cannot
drift: A xi = A S z = 0 at every step, to the rounding of S alone. The kinetic energy, body plus wheel
spins, is T = 1/2 xi^T D_w xi = 1/2 z^T M_r z.

The state y = (x, y, psi, z_0, z_1, z_2) is padded to three mobility coordinates: for k < 3, S has
zero columns and M_r^-1 zero rows and columns beyond k, so the padded z_j stay exactly 0.

Inputs: ``q_nodes`` (S_t, Nt, 3) holds the reduced generalized force q = S^T (B w + tau) (padded) at the
step times (S_t = 1 for a constant, n_steps + 1 for a table; Nt = 1 shared or N per robot); RK4's
half-step stages take ``q_mids`` (n_steps, Nt, 3), or when that is empty the mean of the neighbouring
nodes. q is linear in w and tau, so projecting the input before the run is exact (to rounding).

At every save the kernels also write the wheel rates phi_dot = H xi = (H S) z (``rate_rows`` = H S).

Per-robot parameters ``params`` (N, 15): the composite body's m [kg], x_bc, y_bc [m] (which give n(xi)),
the upper triangle of M_r^-1 (00, 01, 02, 11, 12, 22) and that of M_r; ``S`` (9,) is S row by row,
shared by all robots. The step's tricks are those of :mod:`wmrdyn.engine.kernels`: cos psi and sin psi once per
step and stage angles turned by series (a robot turning more than 1/4 rad within a step takes it again
with cos and sin of every stage), Kahan-compensated updates, blocks of :data:`~wmrdyn.engine.kernels.BLOCK`
robots per task.
"""

from __future__ import annotations

import numpy as np

from .kernels import BLOCK, EULER, HAVE_NUMBA, RK4, _SMALL, _kahan, _step_inputs, _turned, numba, register_jitable

__all__ = ["HAVE_NUMBA", "N_PARAMS", "advance_numba", "advance_numpy", "reduced_rate", "saved_values"]

N_PARAMS = 15  # per robot: m, x_bc, y_bc, M_r^-1 (6), M_r (6)


# -- the arithmetic, shared by both paths (scalars under Numba, arrays of N robots under NumPy) -----


@register_jitable
def _rate(P, S, c, s, z0, z1, z2, q0, q1, q2):
    """(eta_dot, z_dot) at mobility coordinates z, given c = cos psi, s = sin psi and q = S^T (B w + tau).

    P = (m, x_bc, y_bc, M_r^-1 00, 01, 02, 11, 12, 22, ...) per robot; S the 9 entries of S, row by row.
    """
    m, xb, yb = P[0], P[1], P[2]
    # xi = S z
    u = S[0] * z0 + S[1] * z1 + S[2] * z2
    v = S[3] * z0 + S[4] * z1 + S[5] * z2
    r = S[6] * z0 + S[7] * z1 + S[8] * z2
    # n(xi) = [-m r (v + x_bc r), m r (u - y_bc r), m r (x_bc u + y_bc v)]  (the composite body's)
    mr = m * r
    n0 = -mr * (v + xb * r)
    n1 = mr * (u - yb * r)
    n2 = mr * (xb * u + yb * v)
    # b = q - S^T n;   z_dot = M_r^-1 b
    b0 = q0 - (S[0] * n0 + S[3] * n1 + S[6] * n2)
    b1 = q1 - (S[1] * n0 + S[4] * n1 + S[7] * n2)
    b2 = q2 - (S[2] * n0 + S[5] * n1 + S[8] * n2)
    # eta_dot = J(psi) xi
    return (
        c * u - s * v,
        s * u + c * v,
        r,
        P[3] * b0 + P[4] * b1 + P[5] * b2,
        P[4] * b0 + P[6] * b1 + P[7] * b2,
        P[5] * b0 + P[7] * b1 + P[8] * b2,
    )


@register_jitable
def reduced_rate(P, S, psi, z0, z1, z2, q0, q1, q2):
    """dy/dt for y = (x, y, psi, z_0, z_1, z_2): (J(psi) S z [m/s, m/s, rad/s], M_r^-1 (q - S^T n(S z))).

    Scalars or arrays (one entry per robot). P: the per-robot parameters (a row of ``params``, see
    the module); S: the 9 entries of S row by row; psi [rad], the heading of B in I; (z0, z1, z2)
    the mobility coordinates z, xi = S z; (q0, q1, q2) the reduced generalized force
    q = S^T (B w + tau) [N, N, N m along S's columns].
    """
    return _rate(P, S, np.cos(psi), np.sin(psi), z0, z1, z2, q0, q1, q2)


@register_jitable(inline="always")  # inlined, so that the block loops vectorize
def _increment(method, P, S, c1, s1, y2, y3, y4, y5, Q1, Q2, Q4, h):
    """(dy over one step of length h, the largest stage angle |d|), given c1 = cos psi, s1 = sin psi.

    Euler uses q at the step's start (Q1); RK4 also the half-step (Q2) and end (Q4) values. The
    stage rotations are exact only while the returned angle is at most 1/4 (see :func:`_exact_increment`).
    """
    k1 = _rate(P, S, c1, s1, y3, y4, y5, Q1[0], Q1[1], Q1[2])
    if method == EULER:
        return h * k1[0], h * k1[1], h * k1[2], h * k1[3], h * k1[4], h * k1[5], 0.0 * h
    hh = 0.5 * h
    d2 = hh * k1[2]
    c2, s2 = _turned(c1, s1, d2)
    k2 = _rate(P, S, c2, s2, y3 + hh * k1[3], y4 + hh * k1[4], y5 + hh * k1[5], Q2[0], Q2[1], Q2[2])
    d3 = hh * k2[2]
    c3, s3 = _turned(c1, s1, d3)
    k3 = _rate(P, S, c3, s3, y3 + hh * k2[3], y4 + hh * k2[4], y5 + hh * k2[5], Q2[0], Q2[1], Q2[2])
    d4 = h * k3[2]
    c4, s4 = _turned(c1, s1, d4)
    k4 = _rate(P, S, c4, s4, y3 + h * k3[3], y4 + h * k3[4], y5 + h * k3[5], Q4[0], Q4[1], Q4[2])
    # dy = h/6 (k1 + 2 k2 + 2 k3 + k4)
    h6 = h / 6.0
    return (
        h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
        h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
        h6 * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
        np.maximum(np.maximum(np.abs(d2), np.abs(d3)), np.abs(d4)),
    )


@register_jitable
def _exact_increment(P, S, y2, y3, y4, y5, Q1, Q2, Q4, h):
    """RK4's dy with cos and sin of every stage's psi: for steps that turn by more than 1/4 rad."""
    k1 = _rate(P, S, np.cos(y2), np.sin(y2), y3, y4, y5, Q1[0], Q1[1], Q1[2])
    hh = 0.5 * h
    p = y2 + hh * k1[2]
    k2 = _rate(P, S, np.cos(p), np.sin(p), y3 + hh * k1[3], y4 + hh * k1[4], y5 + hh * k1[5], Q2[0], Q2[1], Q2[2])
    p = y2 + hh * k2[2]
    k3 = _rate(P, S, np.cos(p), np.sin(p), y3 + hh * k2[3], y4 + hh * k2[4], y5 + hh * k2[5], Q2[0], Q2[1], Q2[2])
    p = y2 + h * k3[2]
    k4 = _rate(P, S, np.cos(p), np.sin(p), y3 + h * k3[3], y4 + h * k3[4], y5 + h * k3[5], Q4[0], Q4[1], Q4[2])
    h6 = h / 6.0
    return (
        h6 * (k1[0] + 2.0 * k2[0] + 2.0 * k3[0] + k4[0]),
        h6 * (k1[1] + 2.0 * k2[1] + 2.0 * k3[1] + k4[1]),
        h6 * (k1[2] + 2.0 * k2[2] + 2.0 * k3[2] + k4[2]),
        h6 * (k1[3] + 2.0 * k2[3] + 2.0 * k3[3] + k4[3]),
        h6 * (k1[4] + 2.0 * k2[4] + 2.0 * k3[4] + k4[4]),
        h6 * (k1[5] + 2.0 * k2[5] + 2.0 * k3[5] + k4[5]),
    )


@register_jitable
def saved_values(P, S, z0, z1, z2):
    """(u, v, r, T) of mobility coordinates z: xi = S z in B [m/s, m/s, rad/s] and T = 1/2 z^T M_r z [J].

    P: the per-robot parameters (M_r's upper triangle in P[9:15]); S: the 9 entries of S row by row;
    (z0, z1, z2): the mobility coordinates z. Scalars or arrays (one entry per robot).
    """
    # T = 1/2 xi^T D_w xi = 1/2 z^T M_r z
    Mz0 = P[9] * z0 + P[10] * z1 + P[11] * z2
    Mz1 = P[10] * z0 + P[12] * z1 + P[13] * z2
    Mz2 = P[11] * z0 + P[13] * z1 + P[14] * z2
    return (
        S[0] * z0 + S[1] * z1 + S[2] * z2,
        S[3] * z0 + S[4] * z1 + S[5] * z2,
        S[6] * z0 + S[7] * z1 + S[8] * z2,
        0.5 * (z0 * Mz0 + z1 * Mz1 + z2 * Mz2),
    )


# -- the NumPy path: the same functions on arrays of N robots ---------------------------------------


def advance_numpy(params, S, rate_rows, state, comp, q_nodes, q_mids, method, n_steps, h, h_last,
                  save_every, save_final, out_pose, out_vel, out_energy, out_rates, s0):  # fmt: skip
    """Advance every robot by ``n_steps`` steps, in place; the reference path.

    Parameters
    ----------
    params : ndarray (N, 15)
        Per robot (m [kg], x_bc [m], y_bc [m], M_r^-1 upper triangle, M_r upper triangle [kg, kg m, kg m^2]).
    S : ndarray (9,)
        The mobility matrix S (3 x 3, padded with zero columns), row by row, shared by all robots.
    rate_rows : ndarray (n_wheels, 3)
        H S (padded): the wheel rates phi_dot = H S z [rad/s] of the mobility coordinates.
    state, comp : ndarray (N, 6)
        y = (x [m], y [m], psi [rad], z_0, z_1, z_2) and its Kahan corrections; updated in place.
    q_nodes : ndarray (S_t, Nt, 3)
        q = S^T (B w + tau) at the step times of the run: S_t = 1 (constant) or n_steps + 1; Nt = 1 or N.
    q_mids : ndarray (n_steps, Nt, 3) or (0, Nt, 3)
        q at the half steps (RK4), or empty for the mean of the neighbouring nodes.
    method : int
        :data:`~wmrdyn.engine.kernels.EULER` or :data:`~wmrdyn.engine.kernels.RK4`.
    n_steps : int
        Steps to take (>= 1).
    h, h_last : float
        Step [s]; the last step of the run takes ``h_last``.
    save_every : int
        Write pose, velocity and energy after every ``save_every``-th step, to slots ``s0, s0 + 1, ...``.
    save_final : int
        If nonzero and n_steps is not a multiple of save_every, write the final state to the next slot.
    out_pose, out_vel : ndarray (N, K, 3)
        eta (x, y [m], psi [rad]) in I and xi = S z (u, v [m/s], r [rad/s]) in B, written at the slots.
    out_energy : ndarray (N, K)
        The kinetic energy T [J], body and wheel spins, at the slots.
    out_rates : ndarray (N, K, n_wheels)
        The wheel rates phi_dot [rad/s] at the slots.
    s0 : int
        The slot of the first save.
    """
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging run is reported by the caller
        _advance_numpy(params, S, rate_rows, state, comp, q_nodes, q_mids, method, n_steps, h, h_last,
                       save_every, save_final, out_pose, out_vel, out_energy, out_rates, s0)  # fmt: skip


def _advance_numpy(params, S, rate_rows, state, comp, q_nodes, q_mids, method, n_steps, h, h_last,
                   save_every, save_final, out_pose, out_vel, out_energy, out_rates, s0):  # fmt: skip
    P = tuple(params[:, j] for j in range(N_PARAMS))
    S = tuple(float(x) for x in S)
    y = [state[:, j].copy() for j in range(6)]
    c = [comp[:, j].copy() for j in range(6)]
    table = q_nodes.shape[0] > 1
    Q1, Q2, Q4 = _step_inputs(q_nodes, q_mids, 0)
    slot = s0
    cs, sn = np.cos(y[2]), np.sin(y[2])
    for k in range(n_steps):
        hk = h_last if k == n_steps - 1 else h
        if table:
            Q1, Q2, Q4 = _step_inputs(q_nodes, q_mids, k)
        *d, turn = _increment(method, P, S, cs, sn, y[2], y[3], y[4], y[5], Q1, Q2, Q4, hk)
        big = turn > _SMALL
        if np.any(big):
            exact = _exact_increment(P, S, y[2], y[3], y[4], y[5], Q1, Q2, Q4, hk)
            d = [np.where(big, e, f) for e, f in zip(exact, d)]
        for j in range(6):
            y[j], c[j] = _kahan(y[j], c[j], d[j])
        cs, sn = np.cos(y[2]), np.sin(y[2])  # for the next step
        if (k + 1) % save_every == 0:
            _write(out_pose, out_vel, out_energy, out_rates, rate_rows, slot, y, saved_values(P, S, y[3], y[4], y[5]))
            slot += 1
    if save_final and n_steps % save_every != 0:
        _write(out_pose, out_vel, out_energy, out_rates, rate_rows, slot, y, saved_values(P, S, y[3], y[4], y[5]))
    state[:] = np.stack(np.broadcast_arrays(*y), axis=-1)
    comp[:] = np.stack(np.broadcast_arrays(*c), axis=-1)


def _write(out_pose, out_vel, out_energy, out_rates, rate_rows, slot, y, values):
    for j in range(3):
        out_pose[:, slot, j] = y[j]
        out_vel[:, slot, j] = values[j]
    out_energy[:, slot] = values[3]
    for a in range(rate_rows.shape[0]):
        # phi_dot = (H S) z
        out_rates[:, slot, a] = rate_rows[a, 0] * y[3] + rate_rows[a, 1] * y[4] + rate_rows[a, 2] * y[5]


# -- the Numba path: blocks of robots, each stage a call-free loop over the block -------------------

# The rows up to _P are laid out as in wmrdyn.engine.kernels (state, Kahan corrections, increments, turn,
# cos/sin, the input at the step's start, half step and end), so its block helpers serve here too.
from .kernels import _C, _CS, _D, _F, _TURN, _Y  # noqa: E402

_P = 30  # the per-robot parameters: N_PARAMS rows
_ROWS = _P + N_PARAMS
_HELD = 128  # saves held per robot before they are written out

if HAVE_NUMBA:
    from .kernels import _cos_sin, _load_tau

    @numba.njit(parallel=True, cache=True, fastmath=False)
    def advance_numba(params, S, rate_rows, state, comp, q_nodes, q_mids, method, n_steps, h, h_last,
                      save_every, save_final, out_pose, out_vel, out_energy, out_rates, s0):  # fmt: skip
        """Compiled twin of :func:`advance_numpy` (same arguments, same arithmetic), parallel over blocks."""
        N = state.shape[0]
        for b in numba.prange((N + BLOCK - 1) // BLOCK):
            lo = np.int64(b) * BLOCK
            _advance_block(lo, min(N, lo + BLOCK), params, S, rate_rows, state, comp, q_nodes, q_mids, method, n_steps,
                           h, h_last, save_every, save_final, out_pose, out_vel, out_energy, out_rates, s0)  # fmt: skip

    @numba.njit(fastmath=False)
    def _advance_block(lo, hi, params, S_rows, rate_rows, state, comp, q_nodes, q_mids, method, n_steps, h, h_last,
                       save_every, save_final, out_pose, out_vel, out_energy, out_rates, s0):  # fmt: skip
        B = BLOCK
        L = hi - lo
        S = (S_rows[0], S_rows[1], S_rows[2], S_rows[3], S_rows[4], S_rows[5], S_rows[6], S_rows[7], S_rows[8])
        last = q_nodes.shape[1] - 1
        table = q_nodes.shape[0] > 1
        averaged = q_mids.shape[0] == 0
        W = np.zeros(_ROWS * B)
        for j in range(L):
            i = lo + j
            for a in range(6):
                W[(_Y + a) * B + j] = state[i, a]
                W[(_C + a) * B + j] = comp[i, a]
            for a in range(N_PARAMS):
                W[(_P + a) * B + j] = params[i, a]
            _load_tau(W, j, q_nodes, q_mids, 0, min(i, last), False, averaged)
        _cos_sin(W, L)
        until_save = save_every  # a countdown: no integer division in the loop
        slot = s0
        held_out = np.empty((L, _HELD, 7 + rate_rows.shape[0]))  # saves held, then written in contiguous runs per robot
        held = 0
        for k in range(n_steps):
            hk = h_last if k == n_steps - 1 else h
            if table:
                for j in range(L):
                    _load_tau(W, j, q_nodes, q_mids, k, min(lo + j, last), True, averaged)
            if method == RK4:
                _step_block(W, L, S, RK4, hk)
            else:
                _step_block(W, L, S, EULER, hk)
            for j in range(L):
                if W[_TURN * B + j] > _SMALL:
                    _exact_step(W, j, S, hk)
            for a in range(6):
                for j in range(L):
                    o = a * B + j
                    W[_Y * B + o], W[_C * B + o] = _kahan(W[_Y * B + o], W[_C * B + o], W[_D * B + o])
            _cos_sin(W, L)  # for the next step
            until_save -= 1
            if until_save == 0:
                until_save = save_every
                _save_block(W, L, S, rate_rows, held_out, held)
                held += 1
                if held == _HELD:
                    _flush(held_out, lo, L, held, out_pose, out_vel, out_energy, out_rates, slot)
                    slot += held
                    held = 0
        if save_final != 0 and until_save != save_every:
            _save_block(W, L, S, rate_rows, held_out, held)
            held += 1
        _flush(held_out, lo, L, held, out_pose, out_vel, out_energy, out_rates, slot)
        for j in range(L):
            for a in range(6):
                state[lo + j, a] = W[(_Y + a) * B + j]
                comp[lo + j, a] = W[(_C + a) * B + j]

    @numba.njit(fastmath=False, inline="always")
    def _params(W, j):
        B = BLOCK
        return (
            W[_P * B + j], W[(_P + 1) * B + j], W[(_P + 2) * B + j], W[(_P + 3) * B + j], W[(_P + 4) * B + j],
            W[(_P + 5) * B + j], W[(_P + 6) * B + j], W[(_P + 7) * B + j], W[(_P + 8) * B + j],
            W[(_P + 9) * B + j], W[(_P + 10) * B + j], W[(_P + 11) * B + j], W[(_P + 12) * B + j],
            W[(_P + 13) * B + j], W[(_P + 14) * B + j],
        )  # fmt: skip

    @numba.njit(fastmath=False, inline="always")
    def _inputs(W, j):
        B = BLOCK
        return (
            (W[_F * B + j], W[(_F + 1) * B + j], W[(_F + 2) * B + j]),
            (W[(_F + 3) * B + j], W[(_F + 4) * B + j], W[(_F + 5) * B + j]),
            (W[(_F + 6) * B + j], W[(_F + 7) * B + j], W[(_F + 8) * B + j]),
        )

    @numba.njit(fastmath=False, inline="always")
    def _step_block(W, L, S, method, hk):
        B = BLOCK
        for j in range(L):
            Q1, Q2, Q4 = _inputs(W, j)
            d = _increment(
                method, _params(W, j), S, W[_CS * B + j], W[(_CS + 1) * B + j],
                W[(_Y + 2) * B + j], W[(_Y + 3) * B + j], W[(_Y + 4) * B + j], W[(_Y + 5) * B + j],
                Q1, Q2, Q4, hk,
            )  # fmt: skip
            W[_D * B + j] = d[0]
            W[(_D + 1) * B + j] = d[1]
            W[(_D + 2) * B + j] = d[2]
            W[(_D + 3) * B + j] = d[3]
            W[(_D + 4) * B + j] = d[4]
            W[(_D + 5) * B + j] = d[5]
            W[_TURN * B + j] = d[6]

    @numba.njit(fastmath=False)
    def _exact_step(W, j, S, hk):
        B = BLOCK
        Q1, Q2, Q4 = _inputs(W, j)
        e = _exact_increment(_params(W, j), S, W[(_Y + 2) * B + j], W[(_Y + 3) * B + j], W[(_Y + 4) * B + j],
                             W[(_Y + 5) * B + j], Q1, Q2, Q4, hk)  # fmt: skip
        for a in range(6):
            W[(_D + a) * B + j] = e[a]

    @numba.njit(fastmath=False)
    def _save_block(W, L, S, rate_rows, held_out, held):
        B = BLOCK
        for j in range(L):
            z0, z1, z2 = W[(_Y + 3) * B + j], W[(_Y + 4) * B + j], W[(_Y + 5) * B + j]
            p = saved_values(_params(W, j), S, z0, z1, z2)
            held_out[j, held, 0] = W[_Y * B + j]
            held_out[j, held, 1] = W[(_Y + 1) * B + j]
            held_out[j, held, 2] = W[(_Y + 2) * B + j]
            held_out[j, held, 3], held_out[j, held, 4], held_out[j, held, 5], held_out[j, held, 6] = p
            for a in range(rate_rows.shape[0]):
                # phi_dot = (H S) z
                held_out[j, held, 7 + a] = rate_rows[a, 0] * z0 + rate_rows[a, 1] * z1 + rate_rows[a, 2] * z2

    @numba.njit(fastmath=False)
    def _flush(held_out, lo, L, held, out_pose, out_vel, out_energy, out_rates, slot):
        n_rates = out_rates.shape[2]
        for j in range(L):
            P, V, E, R = out_pose[lo + j], out_vel[lo + j], out_energy[lo + j], out_rates[lo + j]
            for b in range(held):
                P[slot + b, 0], P[slot + b, 1], P[slot + b, 2] = held_out[j, b, 0], held_out[j, b, 1], held_out[j, b, 2]
                V[slot + b, 0], V[slot + b, 1], V[slot + b, 2] = held_out[j, b, 3], held_out[j, b, 4], held_out[j, b, 5]
                E[slot + b] = held_out[j, b, 6]
                for a in range(n_rates):
                    R[slot + b, a] = held_out[j, b, 7 + a]

else:
    advance_numba = None


# -- the first run on a machine (see wmrdyn.engine._compile) -----------------------------------------------

from ._compile import KernelCost  # noqa: E402

COST = KernelCost(compile_seconds=12.0, numpy_step_seconds=3e-4, numpy_robot_step_seconds=9e-7)
"""Compile time and NumPy-twin speed of :func:`advance_numba` on a two-core machine (measured)."""


def warm_up() -> None:
    """Compile :func:`advance_numba` for the argument types the simulators pass (or load it from the cache).

    One RK4 step of one robot with two wheels, on arrays of the layout
    :func:`wmrdyn.simulate_batch` builds (C-contiguous, writeable float64; Python ints and floats).
    """
    if not HAVE_NUMBA:
        return
    params = np.zeros((1, N_PARAMS))
    params[0, 0] = 1.0
    S = np.zeros(9)
    out_pose, out_vel, out_energy, out_rates = np.empty((1, 1, 3)), np.empty((1, 1, 3)), np.empty((1, 1)), np.empty((1, 1, 2))
    advance_numba(params, S, np.zeros((2, 3)), np.zeros((1, 6)), np.zeros((1, 6)), np.zeros((1, 1, 3)), np.empty((0, 1, 3)),
                  RK4, 1, 1e-3, 1e-3, 2, 1, out_pose, out_vel, out_energy, out_rates, 0)  # fmt: skip
