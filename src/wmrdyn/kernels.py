"""Fused time-stepping kernels for many rigid bodies: one Numba source, one NumPy twin.

Each kernel advances N robots by a run of fixed steps, one robot per thread, the whole step in
registers, and writes the pose and velocity every ``save_every`` steps. The arithmetic lives in small
plain-Python functions (``register_jitable``): Numba compiles them into the parallel driver
:func:`advance_numba`, and :func:`advance_numpy` calls the very same functions on arrays of N robots,
so both paths do the same operations in the same order.

Two state coordinates, each integrated with explicit Euler or the classical RK4:

``"body"`` (the lecture's state): y = (x, y, psi, u, v, r)
    eta_dot = J(psi) xi,   xi_dot = D^-1 (tau - n(xi))

``"centroidal"``: y = (X_C, Y_C, psi, V_Cx, V_Cy, r), the centroid C's position and velocity in I
    P_C_dot = v_C,   psi_dot = r,   m v_C_dot = R(psi) F,   I_cz r_dot = M_z - (x_bc F_y - y_bc F_x)
    (F = (F_x, F_y) in B axes; the last term moves M_z from B to C.) Torque-free motion is linear in
    these coordinates, so Euler and RK4 follow it exactly, and a constant body-frame tau makes psi
    quadratic in time, which RK4 also integrates exactly; only the turning of F costs accuracy.

Every state update y <- y + dy is summed with Kahan compensation (the carried correction lives in
``comp``), so rounding does not build up over millions of steps.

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
    from numba.extending import register_jitable
else:

    def register_jitable(fn):
        return fn


EULER, RK4 = 0, 1
BODY, CENTROIDAL = 0, 1
METHODS = {"euler": EULER, "rk4": RK4}
COORDINATES = {"body": BODY, "centroidal": CENTROIDAL}


# -- the arithmetic, shared by both paths (scalars under Numba, arrays of N robots under NumPy) -----


@register_jitable
def centroidal_state(xb, yb, x, y, psi, u, v, r):
    """(eta, xi) -> (P_C, psi, v_C, r): centroid position and velocity in I."""
    c = np.cos(psi)
    s = np.sin(psi)
    # P_C = P_B + R(psi) P;   v_C = R(psi) (v_B + omega x P) = R(psi) [u - r y_bc, v + r x_bc]
    a = u - r * yb
    b = v + r * xb
    return x + (c * xb - s * yb), y + (s * xb + c * yb), psi, c * a - s * b, s * a + c * b, r


@register_jitable
def body_state(xb, yb, X, Y, psi, vx, vy, r):
    """(P_C, psi, v_C, r) -> (eta, xi): pose of B in I and body velocity in B."""
    c = np.cos(psi)
    s = np.sin(psi)
    # P_B = P_C - R(psi) P;   xi = R(psi)^T v_C - omega x P
    return X - (c * xb - s * yb), Y - (s * xb + c * yb), psi, c * vx + s * vy + r * yb, -s * vx + c * vy - r * xb, r


@register_jitable
def state_rate(coords, m, I, xb, yb, y0, y1, y2, y3, y4, y5, Fx, Fy, Mz):
    """dy/dt in the chosen coordinates, for tau = (Fx, Fy, Mz) in B."""
    c = np.cos(y2)
    s = np.sin(y2)
    if coords == CENTROIDAL:
        # m v_C_dot = R(psi) F;   I_cz r_dot = M_z - (x_bc F_y - y_bc F_x)
        return y3, y4, y5, (c * Fx - s * Fy) / m, (s * Fx + c * Fy) / m, (Mz - (xb * Fy - yb * Fx)) / I
    # eta_dot = J(psi) xi;   b = tau - n(xi);   xi_dot = D^-1 b (closed form, as RigidBody._solve)
    mr = m * y5
    b1 = Fx - (-mr * (y4 + xb * y5))
    b2 = Fy - mr * (y3 - yb * y5)
    b3 = Mz - mr * (xb * y3 + yb * y4)
    rd = (b3 + yb * b1 - xb * b2) / I
    return c * y3 - s * y4, s * y3 + c * y4, y5, b1 / m + yb * rd, b2 / m - xb * rd, rd


@register_jitable
def _increment(method, coords, m, I, xb, yb, y0, y1, y2, y3, y4, y5,
               F1x, F1y, M1, F2x, F2y, M2, F4x, F4y, M4, h):  # fmt: skip
    """dy over one step of length h: Euler uses tau at the step's start (F1), RK4 also the
    half-step (F2) and end (F4) values."""
    k1 = state_rate(coords, m, I, xb, yb, y0, y1, y2, y3, y4, y5, F1x, F1y, M1)
    if method == EULER:
        return h * k1[0], h * k1[1], h * k1[2], h * k1[3], h * k1[4], h * k1[5]
    hh = 0.5 * h
    k2 = state_rate(coords, m, I, xb, yb, y0 + hh * k1[0], y1 + hh * k1[1], y2 + hh * k1[2],
                    y3 + hh * k1[3], y4 + hh * k1[4], y5 + hh * k1[5], F2x, F2y, M2)  # fmt: skip
    k3 = state_rate(coords, m, I, xb, yb, y0 + hh * k2[0], y1 + hh * k2[1], y2 + hh * k2[2],
                    y3 + hh * k2[3], y4 + hh * k2[4], y5 + hh * k2[5], F2x, F2y, M2)  # fmt: skip
    k4 = state_rate(coords, m, I, xb, yb, y0 + h * k3[0], y1 + h * k3[1], y2 + h * k3[2],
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
    )


@register_jitable
def _kahan(y, c, d):
    """y + d with Kahan compensation c: returns the new sum and the new correction."""
    z = d - c
    t = y + z
    return t, (t - y) - z


@register_jitable
def _saved(coords, xb, yb, y0, y1, y2, y3, y4, y5):
    if coords == CENTROIDAL:
        return body_state(xb, yb, y0, y1, y2, y3, y4, y5)
    return y0, y1, y2, y3, y4, y5


# -- the NumPy path: the same functions on arrays of N robots ---------------------------------------


def advance_numpy(params, state, comp, tau_nodes, tau_mids, method, coords, n_steps, h, h_last,
                  save_every, save_final, out_pose, out_vel, s0):  # fmt: skip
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
        Write pose and velocity after every ``save_every``-th step, to slot ``s0 + j // save_every - 1``
        after step j (1-based).
    save_final : int
        If nonzero and n_steps is not a multiple of save_every, write the final state to slot
        ``s0 + n_steps // save_every``.
    out_pose, out_vel : ndarray (N, K, 3)
        eta (x, y [m], psi [rad]) in I and xi (u, v [m/s], r [rad/s]) in B, written at the slots.
    s0 : int
        The slot of the first save.
    """
    m, I, xb, yb = params[:, 0], params[:, 1], params[:, 2], params[:, 3]
    y = [state[:, j].copy() for j in range(6)]
    c = [comp[:, j].copy() for j in range(6)]
    table = tau_nodes.shape[0] > 1
    averaged = tau_mids.shape[0] == 0
    F1 = F2 = F4 = tuple(tau_nodes[0, :, j] for j in range(3))
    for k in range(n_steps):
        hk = h_last if k == n_steps - 1 else h
        if table:
            F1 = tuple(tau_nodes[k, :, j] for j in range(3))
            F4 = tuple(tau_nodes[k + 1, :, j] for j in range(3))
            if averaged:
                F2 = tuple(0.5 * (F1[j] + F4[j]) for j in range(3))
            else:
                F2 = tuple(tau_mids[k, :, j] for j in range(3))
        d = _increment(method, coords, m, I, xb, yb, *y, *F1, *F2, *F4, hk)
        for j in range(6):
            y[j], c[j] = _kahan(y[j], c[j], d[j])
        if (k + 1) % save_every == 0:
            _write(out_pose, out_vel, s0 + (k + 1) // save_every - 1, _saved(coords, xb, yb, *y))
    if save_final and n_steps % save_every != 0:
        _write(out_pose, out_vel, s0 + n_steps // save_every, _saved(coords, xb, yb, *y))
    state[:] = np.stack(y, axis=-1)
    comp[:] = np.stack(c, axis=-1)


def _write(out_pose, out_vel, slot, values):
    for j in range(3):
        out_pose[:, slot, j] = values[j]
        out_vel[:, slot, j] = values[3 + j]


# -- the Numba path: one robot per thread, the whole step in registers ------------------------------

if HAVE_NUMBA:

    @numba.njit(parallel=True, cache=True, fastmath=False)
    def advance_numba(params, state, comp, tau_nodes, tau_mids, method, coords, n_steps, h, h_last,
                      save_every, save_final, out_pose, out_vel, s0):  # fmt: skip
        """Compiled twin of :func:`advance_numpy` (same arguments, same arithmetic)."""
        N = state.shape[0]
        table = tau_nodes.shape[0] > 1
        last = tau_nodes.shape[1] - 1
        averaged = tau_mids.shape[0] == 0
        for i in numba.prange(N):
            q = min(np.int64(i), last)  # 0 when one input is shared by all robots, else i
            m = params[i, 0]
            I = params[i, 1]
            xb = params[i, 2]
            yb = params[i, 3]
            y0, y1, y2, y3, y4, y5 = state[i, 0], state[i, 1], state[i, 2], state[i, 3], state[i, 4], state[i, 5]
            c0, c1, c2, c3, c4, c5 = comp[i, 0], comp[i, 1], comp[i, 2], comp[i, 3], comp[i, 4], comp[i, 5]
            F1x, F1y, M1 = tau_nodes[0, q, 0], tau_nodes[0, q, 1], tau_nodes[0, q, 2]
            F2x, F2y, M2 = F1x, F1y, M1
            F4x, F4y, M4 = F1x, F1y, M1
            for k in range(n_steps):
                hk = h_last if k == n_steps - 1 else h
                if table:
                    F1x, F1y, M1 = tau_nodes[k, q, 0], tau_nodes[k, q, 1], tau_nodes[k, q, 2]
                    F4x, F4y, M4 = tau_nodes[k + 1, q, 0], tau_nodes[k + 1, q, 1], tau_nodes[k + 1, q, 2]
                    if averaged:
                        F2x, F2y, M2 = 0.5 * (F1x + F4x), 0.5 * (F1y + F4y), 0.5 * (M1 + M4)
                    else:
                        F2x, F2y, M2 = tau_mids[k, q, 0], tau_mids[k, q, 1], tau_mids[k, q, 2]
                d = _increment(method, coords, m, I, xb, yb, y0, y1, y2, y3, y4, y5,
                               F1x, F1y, M1, F2x, F2y, M2, F4x, F4y, M4, hk)  # fmt: skip
                y0, c0 = _kahan(y0, c0, d[0])
                y1, c1 = _kahan(y1, c1, d[1])
                y2, c2 = _kahan(y2, c2, d[2])
                y3, c3 = _kahan(y3, c3, d[3])
                y4, c4 = _kahan(y4, c4, d[4])
                y5, c5 = _kahan(y5, c5, d[5])
                if (k + 1) % save_every == 0:
                    s = s0 + (k + 1) // save_every - 1
                    p = _saved(coords, xb, yb, y0, y1, y2, y3, y4, y5)
                    out_pose[i, s, 0], out_pose[i, s, 1], out_pose[i, s, 2] = p[0], p[1], p[2]
                    out_vel[i, s, 0], out_vel[i, s, 1], out_vel[i, s, 2] = p[3], p[4], p[5]
            if save_final != 0 and n_steps % save_every != 0:
                s = s0 + n_steps // save_every
                p = _saved(coords, xb, yb, y0, y1, y2, y3, y4, y5)
                out_pose[i, s, 0], out_pose[i, s, 1], out_pose[i, s, 2] = p[0], p[1], p[2]
                out_vel[i, s, 0], out_vel[i, s, 1], out_vel[i, s, 2] = p[3], p[4], p[5]
            state[i, 0], state[i, 1], state[i, 2], state[i, 3], state[i, 4], state[i, 5] = y0, y1, y2, y3, y4, y5
            comp[i, 0], comp[i, 1], comp[i, 2], comp[i, 3], comp[i, 4], comp[i, 5] = c0, c1, c2, c3, c4, c5

else:
    advance_numba = None


def max_threads() -> int:
    """The most threads the compiled path may use (Numba's ``NUMBA_NUM_THREADS``; 1 without Numba)."""
    return int(numba.config.NUMBA_NUM_THREADS) if HAVE_NUMBA else 1
