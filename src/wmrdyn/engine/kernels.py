"""Fused time-stepping kernels for many rigid bodies: one Numba source, one NumPy twin.

A kernel advances N robots by a run of fixed steps and writes the pose and velocity every
``save_every`` steps. The arithmetic lives in small plain-Python functions (``register_jitable``):
Numba compiles them into the parallel driver :func:`advance_numba`, and :func:`advance_numpy` calls
the very same functions on arrays of all N robots, so both paths do the same operations in the same
order and agree to rounding (in practice to the last bit).

Two state coordinates, each integrated with explicit Euler or the classical RK4:

``"body"`` (the lecture's state): y = (x, y, psi, u, v, r)
    eta_dot = J(psi) xi,   xi_dot = D^-1 (tau - n(xi))

``"centroidal"``: y = (X_C, Y_C, psi, V_Cx, V_Cy, r), the centroid C's position and velocity in I
    P_C_dot = v_C,   psi_dot = r,   m v_C_dot = R(psi) F,   I_cz r_dot = M_z - (x_bc F_y - y_bc F_x)
    (F = (F_x, F_y) in B axes; the last term moves M_z from B to C.) Torque-free motion is linear in
    these coordinates, so Euler and RK4 follow it exactly, and a constant body-frame tau makes psi
    quadratic in time, which RK4 also integrates exactly; only the turning of F costs accuracy.

How a step is computed, and why:
- cos psi and sin psi are evaluated once per step; RK4's later stages turn them by their own small
  angle d (the stage's psi minus the step's) with the angle-sum formulas and the Taylor series of
  cos d - 1 and sin d, exact to rounding for |d| <= 1/4. A robot whose stage angle is larger (a yaw
  rate above 25 rad/s at dt = 1e-2) takes that step again with cos and sin of every stage's psi.
- Every update y <- y + dy is summed with Kahan compensation (the correction is carried in ``comp``),
  so rounding does not build up over millions of steps.
- The compiled path works on blocks of :data:`BLOCK` robots, one block per task, each stage a loop
  over the block with no calls in it, so that the compiler runs it in SIMD lanes.

Input tau = (F_x [N], F_y [N], M_z [N m]) in B: ``tau_nodes`` holds its values at the step times of
the run (shape (S, Nt, 3): S = 1 for a constant, S = n_steps + 1 for a table; Nt = 1 shares one input
among all robots, Nt = N gives each its own). RK4's half-step stages take ``tau_mids`` (n_steps, Nt, 3)
or, when that is empty, the mean of the two neighbouring nodes (a piecewise-linear input).

Set ``WMRDYN_DISABLE_NUMBA=1`` to run without Numba even where it is installed.
"""

from __future__ import annotations

import os

import numpy as np

__all__ = [
    "HAVE_NUMBA",
    "EULER",
    "RK4",
    "BODY",
    "CENTROIDAL",
    "METHODS",
    "COORDINATES",
    "BLOCK",
    "advance_numba",
    "advance_numpy",
    "centroidal_state",
    "body_state",
    "state_rate",
    "max_threads",
]

_DISABLED = os.environ.get("WMRDYN_DISABLE_NUMBA", "").strip().lower() not in ("", "0", "false", "no")

numba = None
if not _DISABLED:
    try:
        import numba
    except ImportError:  # the NumPy path serves
        numba = None

HAVE_NUMBA = numba is not None

if HAVE_NUMBA:
    from numba.extending import register_jitable as _register_jitable

    def register_jitable(fn=None, *, inline="never"):
        # a fresh options dict each time: Numba's decorator pops "inline" from the one it is given
        if fn is None:
            return lambda f: _register_jitable(inline=inline)(f)
        return _register_jitable(inline=inline)(fn)

else:

    def register_jitable(fn=None, *, inline="never"):
        return (lambda f: f) if fn is None else fn


EULER, RK4 = 0, 1
BODY, CENTROIDAL = 0, 1
METHODS = {"euler": EULER, "rk4": RK4}
COORDINATES = {"body": BODY, "centroidal": CENTROIDAL}
BLOCK = 32  # robots per task of the compiled path: SIMD lanes times a few, for instruction-level parallelism
_SMALL = 0.25  # the largest stage angle [rad] for which _series is exact to rounding


# -- the arithmetic, shared by both paths (scalars under Numba, arrays of N robots under NumPy) -----


@register_jitable
def centroidal_state(xb, yb, x, y, psi, u, v, r):
    """(eta, xi) -> (P_C, psi, v_C, r): centroid position [m] and velocity [m/s] in I.

    Scalars or arrays (one entry per robot): (xb, yb) = (x_bc, y_bc) [m] in B; (x, y, psi) = eta in I
    [m, m, rad]; (u, v, r) = xi in B [m/s, m/s, rad/s]. Returns (X_C, Y_C, psi, V_Cx, V_Cy, r).
    """
    c = np.cos(psi)
    s = np.sin(psi)
    # P_C = P_B + R(psi) P;   v_C = R(psi) (v_B + omega x P) = R(psi) [u - r y_bc, v + r x_bc]
    a = u - r * yb
    b = v + r * xb
    return x + (c * xb - s * yb), y + (s * xb + c * yb), psi, c * a - s * b, s * a + c * b, r


@register_jitable
def body_state(xb, yb, X, Y, psi, vx, vy, r):
    """(P_C, psi, v_C, r) -> (eta, xi): the inverse of :func:`centroidal_state`.

    (xb, yb) = (x_bc, y_bc) [m]; (X, Y) = P_C [m] and (vx, vy) = v_C [m/s] in I; psi [rad]; r [rad/s].
    Returns (x, y, psi, u, v, r): the pose of B in I and xi in B.
    """
    return _body_state(xb, yb, np.cos(psi), np.sin(psi), X, Y, psi, vx, vy, r)


@register_jitable
def _body_state(xb, yb, c, s, X, Y, psi, vx, vy, r):
    # P_B = P_C - R(psi) P;   xi = R(psi)^T v_C - omega x P
    return X - (c * xb - s * yb), Y - (s * xb + c * yb), psi, c * vx + s * vy + r * yb, -s * vx + c * vy - r * xb, r


@register_jitable
def state_rate(coords, m, I, xb, yb, y0, y1, y2, y3, y4, y5, Fx, Fy, Mz):
    """dy/dt of the state y = (y0, ..., y5) in coordinates ``coords`` (:data:`BODY` or :data:`CENTROIDAL`).

    m [kg], I = I_cz [kg m^2], (xb, yb) = (x_bc, y_bc) [m]; tau = (Fx [N], Fy [N], Mz [N m]) in B.
    Body: y = (x, y, psi, u, v, r); centroidal: y = (X_C, Y_C, psi, V_Cx, V_Cy, r) (see the module).
    """
    return _rate(coords, m, 1.0 / m, 1.0 / I, xb, yb, np.cos(y2), np.sin(y2), y0, y1, y2, y3, y4, y5, Fx, Fy, Mz)


@register_jitable
def _rate(coords, m, im, iI, xb, yb, c, s, y0, y1, y2, y3, y4, y5, Fx, Fy, Mz):
    """:func:`state_rate` given im = 1/m, iI = 1/I_cz, c = cos psi and s = sin psi."""
    if coords == CENTROIDAL:
        # m v_C_dot = R(psi) F;   I_cz r_dot = M_z - (x_bc F_y - y_bc F_x)
        return y3, y4, y5, (c * Fx - s * Fy) * im, (s * Fx + c * Fy) * im, (Mz - (xb * Fy - yb * Fx)) * iI
    # eta_dot = J(psi) xi;   b = tau - n(xi);   xi_dot = D^-1 b (closed form, as RigidBody._solve)
    mr = m * y5
    b1 = Fx - (-mr * (y4 + xb * y5))
    b2 = Fy - mr * (y3 - yb * y5)
    b3 = Mz - mr * (xb * y3 + yb * y4)
    rd = (b3 + yb * b1 - xb * b2) * iI
    return c * y3 - s * y4, s * y3 + c * y4, y5, b1 * im + yb * rd, b2 * im - xb * rd, rd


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


@register_jitable(inline="always")  # inlined, so that the block loops vectorize
def _increment(method, coords, m, im, iI, xb, yb, c1, s1, y0, y1, y2, y3, y4, y5,
               F1x, F1y, M1, F2x, F2y, M2, F4x, F4y, M4, h):  # fmt: skip
    """(dy over one step of length h, the largest stage angle |d|), given c1 = cos psi, s1 = sin psi.

    Euler uses tau at the step's start (F1); RK4 also the half-step (F2) and end (F4) values. The
    stage rotations are exact only while the returned angle is at most 1/4 (see :func:`_exact_increment`).
    """
    k1 = _rate(coords, m, im, iI, xb, yb, c1, s1, y0, y1, y2, y3, y4, y5, F1x, F1y, M1)
    if method == EULER:
        return h * k1[0], h * k1[1], h * k1[2], h * k1[3], h * k1[4], h * k1[5], 0.0 * h
    hh = 0.5 * h
    d2 = hh * k1[2]
    c2, s2 = _turned(c1, s1, d2)
    k2 = _rate(coords, m, im, iI, xb, yb, c2, s2, y0 + hh * k1[0], y1 + hh * k1[1], y2 + d2,
               y3 + hh * k1[3], y4 + hh * k1[4], y5 + hh * k1[5], F2x, F2y, M2)  # fmt: skip
    d3 = hh * k2[2]
    c3, s3 = _turned(c1, s1, d3)
    k3 = _rate(coords, m, im, iI, xb, yb, c3, s3, y0 + hh * k2[0], y1 + hh * k2[1], y2 + d3,
               y3 + hh * k2[3], y4 + hh * k2[4], y5 + hh * k2[5], F2x, F2y, M2)  # fmt: skip
    d4 = h * k3[2]
    c4, s4 = _turned(c1, s1, d4)
    k4 = _rate(coords, m, im, iI, xb, yb, c4, s4, y0 + h * k3[0], y1 + h * k3[1], y2 + d4,
               y3 + h * k3[3], y4 + h * k3[4], y5 + h * k3[5], F4x, F4y, M4)  # fmt: skip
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
def _exact_increment(coords, m, im, iI, xb, yb, y0, y1, y2, y3, y4, y5,
                     F1x, F1y, M1, F2x, F2y, M2, F4x, F4y, M4, h):  # fmt: skip
    """RK4's dy with cos and sin of every stage's psi: for steps that turn by more than 1/4 rad."""
    k1 = _rate(coords, m, im, iI, xb, yb, np.cos(y2), np.sin(y2), y0, y1, y2, y3, y4, y5, F1x, F1y, M1)
    hh = 0.5 * h
    p = y2 + hh * k1[2]
    k2 = _rate(coords, m, im, iI, xb, yb, np.cos(p), np.sin(p), y0 + hh * k1[0], y1 + hh * k1[1], p,
               y3 + hh * k1[3], y4 + hh * k1[4], y5 + hh * k1[5], F2x, F2y, M2)  # fmt: skip
    p = y2 + hh * k2[2]
    k3 = _rate(coords, m, im, iI, xb, yb, np.cos(p), np.sin(p), y0 + hh * k2[0], y1 + hh * k2[1], p,
               y3 + hh * k2[3], y4 + hh * k2[4], y5 + hh * k2[5], F2x, F2y, M2)  # fmt: skip
    p = y2 + h * k3[2]
    k4 = _rate(coords, m, im, iI, xb, yb, np.cos(p), np.sin(p), y0 + h * k3[0], y1 + h * k3[1], p,
               y3 + h * k3[3], y4 + h * k3[4], y5 + h * k3[5], F4x, F4y, M4)  # fmt: skip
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
def _kahan(y, c, d):
    """y + d with Kahan compensation c: returns the new sum and the new correction."""
    z = d - c
    t = y + z
    return t, (t - y) - z


@register_jitable
def _saved(coords, m, I, xb, yb, c, s, y0, y1, y2, y3, y4, y5):
    """(eta, xi, T) of a state whose psi = y2 has c = cos psi, s = sin psi: the pose in I, the body
    velocity in B and the kinetic energy [J]."""
    if coords == CENTROIDAL:
        x, y, psi, u, v, r = _body_state(xb, yb, c, s, y0, y1, y2, y3, y4, y5)
        # T = 1/2 m |v_C|^2 + 1/2 I_cz r^2 (Koenig): exact for the centroidal state itself
        return x, y, psi, u, v, r, 0.5 * (m * (y3 * y3 + y4 * y4) + I * (y5 * y5))
    # T = 1/2 xi^T D xi
    Du = m * (y3 - yb * y5)
    Dv = m * (y4 + xb * y5)
    Dr = m * (xb * y4 - yb * y3) + (I + m * (xb * xb + yb * yb)) * y5
    return y0, y1, y2, y3, y4, y5, 0.5 * (y3 * Du + y4 * Dv + y5 * Dr)


# -- the NumPy path: the same functions on arrays of N robots ---------------------------------------


def advance_numpy(params, state, comp, tau_nodes, tau_mids, method, coords, n_steps, h, h_last,
                  save_every, save_final, out_pose, out_vel, out_energy, s0):  # fmt: skip
    """Advance every robot by ``n_steps`` steps, in place; the reference path.

    Parameters
    ----------
    params : ndarray (N, 4)
        Per robot (m [kg], I_cz [kg m^2], x_bc [m], y_bc [m]).
    state, comp : ndarray (N, 6)
        The state in ``coords`` coordinates and its Kahan corrections; updated in place.
    tau_nodes : ndarray (S, Nt, 3)
        tau in B at the step times of the run: S = 1 (constant) or n_steps + 1; Nt = 1 or N.
    tau_mids : ndarray (n_steps, Nt, 3) or (0, Nt, 3)
        tau at the half steps (RK4), or empty for the mean of the neighbouring nodes.
    method, coords : int
        :data:`EULER` or :data:`RK4`; :data:`BODY` or :data:`CENTROIDAL`.
    n_steps : int
        Steps to take (>= 1).
    h, h_last : float
        Step [s]; the last step of the run takes ``h_last``.
    save_every : int
        Write pose and velocity after every ``save_every``-th step, to slots ``s0, s0 + 1, ...``.
    save_final : int
        If nonzero and n_steps is not a multiple of save_every, write the final state to the next slot.
    out_pose, out_vel : ndarray (N, K, 3)
        eta (x, y [m], psi [rad]) in I and xi (u, v [m/s], r [rad/s]) in B, written at the slots.
    out_energy : ndarray (N, K)
        The kinetic energy T [J] at the slots.
    s0 : int
        The slot of the first save.
    """
    with np.errstate(over="ignore", invalid="ignore"):  # a diverging run is reported by the caller
        _advance_numpy(params, state, comp, tau_nodes, tau_mids, method, coords, n_steps, h, h_last,
                       save_every, save_final, out_pose, out_vel, out_energy, s0)  # fmt: skip


def _step_inputs(nodes, mids, k):
    """The input of step k at its start, half step and end, each a tuple of 3 arrays over the robots.

    ``nodes`` (S, Nt, 3) holds values at the step times (S = 1: a constant); ``mids`` (n_steps, Nt, 3)
    the half-step values, or is empty for the mean of the two nodes (a piecewise-linear input).
    """
    start = tuple(nodes[k, :, j] for j in range(3))
    if nodes.shape[0] == 1:
        return start, start, start
    end = tuple(nodes[k + 1, :, j] for j in range(3))
    if mids.shape[0] == 0:
        return start, tuple(0.5 * (start[j] + end[j]) for j in range(3)), end
    return start, tuple(mids[k, :, j] for j in range(3)), end


def _advance_numpy(params, state, comp, tau_nodes, tau_mids, method, coords, n_steps, h, h_last,
                   save_every, save_final, out_pose, out_vel, out_energy, s0):  # fmt: skip
    m, I, xb, yb = params[:, 0], params[:, 1], params[:, 2], params[:, 3]
    im, iI = 1.0 / m, 1.0 / I
    y = [state[:, j].copy() for j in range(6)]
    c = [comp[:, j].copy() for j in range(6)]
    table = tau_nodes.shape[0] > 1
    F1, F2, F4 = _step_inputs(tau_nodes, tau_mids, 0)
    slot = s0
    cs, sn = np.cos(y[2]), np.sin(y[2])
    for k in range(n_steps):
        hk = h_last if k == n_steps - 1 else h
        if table:
            F1, F2, F4 = _step_inputs(tau_nodes, tau_mids, k)
        *d, turn = _increment(method, coords, m, im, iI, xb, yb, cs, sn, *y, *F1, *F2, *F4, hk)
        big = turn > _SMALL
        if np.any(big):
            exact = _exact_increment(coords, m, im, iI, xb, yb, *y, *F1, *F2, *F4, hk)
            d = [np.where(big, e, f) for e, f in zip(exact, d)]
        for j in range(6):
            y[j], c[j] = _kahan(y[j], c[j], d[j])
        cs, sn = np.cos(y[2]), np.sin(y[2])  # for the save and the next step
        if (k + 1) % save_every == 0:
            _write(out_pose, out_vel, out_energy, slot, _saved(coords, m, I, xb, yb, cs, sn, *y))
            slot += 1
    if save_final and n_steps % save_every != 0:
        _write(out_pose, out_vel, out_energy, slot, _saved(coords, m, I, xb, yb, cs, sn, *y))
    state[:] = np.stack(np.broadcast_arrays(*y), axis=-1)
    comp[:] = np.stack(np.broadcast_arrays(*c), axis=-1)


def _write(out_pose, out_vel, out_energy, slot, values):
    for j in range(3):
        out_pose[:, slot, j] = values[j]
        out_vel[:, slot, j] = values[3 + j]
    out_energy[:, slot] = values[6]


# -- the Numba path: blocks of robots, each stage a call-free loop over the block -------------------

# The work block of one task: rows of BLOCK robots laid end to end in one flat array, so that every
# row is a compile-time distance from the others (the loops then vectorize without alias checks).
_Y = 0  # state y0..y5: 6 rows
_C = 6  # Kahan corrections: 6 rows
_D = 12  # increments dy: 6 rows
_TURN = 18  # the step's largest stage angle
_CS = 19  # cos psi, sin psi: 2 rows
_F = 21  # tau at the step's start (F1), half step (F2) and end (F4): 9 rows
_P = 30  # m, 1/m, 1/I_cz, x_bc, y_bc, I_cz: 6 rows
_ROWS = 36
_HELD = 128  # saves held per robot before they are written out

if HAVE_NUMBA:

    @numba.njit(parallel=True, cache=True, fastmath=False)
    def advance_numba(params, state, comp, tau_nodes, tau_mids, method, coords, n_steps, h, h_last,
                      save_every, save_final, out_pose, out_vel, out_energy, s0):  # fmt: skip
        """Compiled twin of :func:`advance_numpy` (same arguments, same arithmetic), parallel over blocks."""
        N = state.shape[0]
        for b in numba.prange((N + BLOCK - 1) // BLOCK):
            lo = np.int64(b) * BLOCK
            _advance_block(lo, min(N, lo + BLOCK), params, state, comp, tau_nodes, tau_mids,
                           method, coords, n_steps, h, h_last, save_every, save_final, out_pose, out_vel, out_energy, s0)  # fmt: skip

    @numba.njit(fastmath=False)
    def _advance_block(lo, hi, params, state, comp, tau_nodes, tau_mids, method, coords, n_steps, h, h_last,
                       save_every, save_final, out_pose, out_vel, out_energy, s0):  # fmt: skip
        B = BLOCK
        L = hi - lo
        last = tau_nodes.shape[1] - 1
        table = tau_nodes.shape[0] > 1
        averaged = tau_mids.shape[0] == 0
        W = np.zeros(_ROWS * B)
        for j in range(L):
            i = lo + j
            for q in range(6):
                W[(_Y + q) * B + j] = state[i, q]
                W[(_C + q) * B + j] = comp[i, q]
            W[_P * B + j] = params[i, 0]
            W[(_P + 1) * B + j] = 1.0 / params[i, 0]
            W[(_P + 2) * B + j] = 1.0 / params[i, 1]
            W[(_P + 3) * B + j] = params[i, 2]
            W[(_P + 4) * B + j] = params[i, 3]
            W[(_P + 5) * B + j] = params[i, 1]
            _load_tau(W, j, tau_nodes, tau_mids, 0, min(i, last), False, averaged)
        _cos_sin(W, L)
        until_save = save_every  # a countdown: no integer division in the loop
        slot = s0
        # saves are held here and written out _HELD at a time, so that each robot's samples go to
        # memory in contiguous runs rather than one scattered sample per step
        S = np.empty((L, _HELD, 7))
        held = 0
        for k in range(n_steps):
            hk = h_last if k == n_steps - 1 else h
            if table:
                for j in range(L):
                    _load_tau(W, j, tau_nodes, tau_mids, k, min(lo + j, last), True, averaged)
            # the step itself, specialised for each method and coordinates so that the loop over the
            # block has no branch and no call in it
            if method == RK4:
                if coords == CENTROIDAL:
                    _step_block(W, L, RK4, CENTROIDAL, hk)
                else:
                    _step_block(W, L, RK4, BODY, hk)
            elif coords == CENTROIDAL:
                _step_block(W, L, EULER, CENTROIDAL, hk)
            else:
                _step_block(W, L, EULER, BODY, hk)
            for j in range(L):
                if W[_TURN * B + j] > _SMALL:
                    _exact_step(W, j, coords, hk)
            for q in range(6):
                for j in range(L):
                    o = q * B + j
                    W[_Y * B + o], W[_C * B + o] = _kahan(W[_Y * B + o], W[_C * B + o], W[_D * B + o])
            _cos_sin(W, L)  # for the save and the next step
            until_save -= 1
            if until_save == 0:
                until_save = save_every
                _save_block(W, L, coords, S, held)
                held += 1
                if held == _HELD:
                    _flush(S, lo, L, held, out_pose, out_vel, out_energy, slot)
                    slot += held
                    held = 0
        if save_final != 0 and until_save != save_every:
            _save_block(W, L, coords, S, held)
            held += 1
        _flush(S, lo, L, held, out_pose, out_vel, out_energy, slot)
        for j in range(L):
            for q in range(6):
                state[lo + j, q] = W[(_Y + q) * B + j]
                comp[lo + j, q] = W[(_C + q) * B + j]

    @numba.njit(fastmath=False, inline="always")
    def _step_block(W, L, method, coords, hk):
        B = BLOCK
        for j in range(L):
            d = _increment(
                method, coords,
                W[_P * B + j], W[(_P + 1) * B + j], W[(_P + 2) * B + j], W[(_P + 3) * B + j], W[(_P + 4) * B + j],
                W[_CS * B + j], W[(_CS + 1) * B + j],
                W[_Y * B + j], W[(_Y + 1) * B + j], W[(_Y + 2) * B + j],
                W[(_Y + 3) * B + j], W[(_Y + 4) * B + j], W[(_Y + 5) * B + j],
                W[_F * B + j], W[(_F + 1) * B + j], W[(_F + 2) * B + j],
                W[(_F + 3) * B + j], W[(_F + 4) * B + j], W[(_F + 5) * B + j],
                W[(_F + 6) * B + j], W[(_F + 7) * B + j], W[(_F + 8) * B + j],
                hk,
            )  # fmt: skip
            W[_D * B + j] = d[0]
            W[(_D + 1) * B + j] = d[1]
            W[(_D + 2) * B + j] = d[2]
            W[(_D + 3) * B + j] = d[3]
            W[(_D + 4) * B + j] = d[4]
            W[(_D + 5) * B + j] = d[5]
            W[_TURN * B + j] = d[6]

    @numba.njit(fastmath=False)
    def _exact_step(W, j, coords, hk):
        B = BLOCK
        e = _exact_increment(
            coords,
            W[_P * B + j], W[(_P + 1) * B + j], W[(_P + 2) * B + j], W[(_P + 3) * B + j], W[(_P + 4) * B + j],
            W[_Y * B + j], W[(_Y + 1) * B + j], W[(_Y + 2) * B + j],
            W[(_Y + 3) * B + j], W[(_Y + 4) * B + j], W[(_Y + 5) * B + j],
            W[_F * B + j], W[(_F + 1) * B + j], W[(_F + 2) * B + j],
            W[(_F + 3) * B + j], W[(_F + 4) * B + j], W[(_F + 5) * B + j],
            W[(_F + 6) * B + j], W[(_F + 7) * B + j], W[(_F + 8) * B + j],
            hk,
        )  # fmt: skip
        for q in range(6):
            W[(_D + q) * B + j] = e[q]

    @numba.njit(fastmath=False)
    def _load_tau(W, j, tau_nodes, tau_mids, k, q, table, averaged):
        """tau at the step's start (F1), half step (F2) and end (F4) into the work block."""
        B = BLOCK
        for a in range(3):
            f1 = tau_nodes[k, q, a]
            f4 = tau_nodes[k + 1, q, a] if table else f1
            if not table:
                f2 = f1
            elif averaged:
                f2 = 0.5 * (f1 + f4)
            else:
                f2 = tau_mids[k, q, a]
            W[(_F + a) * B + j] = f1
            W[(_F + 3 + a) * B + j] = f2
            W[(_F + 6 + a) * B + j] = f4

    @numba.njit(fastmath=False)
    def _cos_sin(W, L):
        B = BLOCK
        for j in range(L):
            W[_CS * B + j] = np.cos(W[(_Y + 2) * B + j])
            W[(_CS + 1) * B + j] = np.sin(W[(_Y + 2) * B + j])

    @numba.njit(fastmath=False)
    def _save_block(W, L, coords, S, held):
        B = BLOCK
        for j in range(L):
            p = _saved(coords, W[_P * B + j], W[(_P + 5) * B + j], W[(_P + 3) * B + j], W[(_P + 4) * B + j],
                       W[_CS * B + j], W[(_CS + 1) * B + j], W[_Y * B + j], W[(_Y + 1) * B + j], W[(_Y + 2) * B + j],
                       W[(_Y + 3) * B + j], W[(_Y + 4) * B + j], W[(_Y + 5) * B + j])  # fmt: skip
            S[j, held, 0], S[j, held, 1], S[j, held, 2], S[j, held, 3], S[j, held, 4], S[j, held, 5], S[j, held, 6] = p

    @numba.njit(fastmath=False)
    def _flush(S, lo, L, held, out_pose, out_vel, out_energy, slot):
        for j in range(L):
            P, V, E = out_pose[lo + j], out_vel[lo + j], out_energy[lo + j]
            for b in range(held):
                P[slot + b, 0], P[slot + b, 1], P[slot + b, 2] = S[j, b, 0], S[j, b, 1], S[j, b, 2]
                V[slot + b, 0], V[slot + b, 1], V[slot + b, 2] = S[j, b, 3], S[j, b, 4], S[j, b, 5]
                E[slot + b] = S[j, b, 6]

else:
    advance_numba = None


def max_threads() -> int:
    """The most threads the compiled path may use (Numba's ``NUMBA_NUM_THREADS``; 1 without Numba)."""
    return int(numba.config.NUMBA_NUM_THREADS) if HAVE_NUMBA else 1


# -- the first run on a machine (see wmrdyn.engine._compile) -----------------------------------------------

from ._compile import KernelCost  # noqa: E402

COST = KernelCost(compile_seconds=10.0, numpy_step_seconds=1.5e-4, numpy_robot_step_seconds=4e-7)
"""Compile time and NumPy-twin speed of :func:`advance_numba` on a two-core machine (measured)."""


def warm_up() -> None:
    """Compile :func:`advance_numba` for the argument types the simulators pass (or load it from the cache).

    One RK4 step of one robot, on arrays of the layout :func:`wmrdyn.simulate_batch` builds
    (C-contiguous, writeable float64; Python ints and floats for the scalars).
    """
    if not HAVE_NUMBA:
        return
    state = np.zeros((1, 6))
    out_pose, out_vel, out_energy = np.empty((1, 1, 3)), np.empty((1, 1, 3)), np.empty((1, 1))
    advance_numba(np.ones((1, 4)), state, np.zeros((1, 6)), np.zeros((1, 1, 3)), np.empty((0, 1, 3)), RK4, CENTROIDAL,
                  1, 1e-3, 1e-3, 2, 1, out_pose, out_vel, out_energy, 0)  # fmt: skip
