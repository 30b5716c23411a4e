"""Linearization of a model's state equations: A = df/dx and B = df/du at an operating point, and their
exact zero-order-hold discretization.

    x_dot = f(x, u)  ~  f(x0, u0) + A (x - x0) + B (u - u0)
    x_{k+1} - x0 = A_d (x_k - x0) + B_d (u_k - u0)   (+ the drift of f(x0, u0) != 0 over the step)

A and B are the generated derivatives of :mod:`wmrdyn.control.state_space` (exact, not finite
differences), batched: leading batch dimensions on the operating point and on the model's parameters
(a batch of bodies, shape (N,)) give A of shape (..., n, n). A and B depend on the pose only through
psi (f does not depend on the position), so the same A, B hold along a straight line or any motion
with the same heading and velocities: in error coordinates e = x - x_ref(t) about a reference motion
with f(x_ref, u_ref) = x_ref_dot, e_dot ~ A e + B (u - u_ref).

The discrete pair is the exact zero-order hold (the input held over the step dt):

    exp([[A, B], [0, 0]] dt) = [[A_d, B_d], [0, I]]

(the matrix exponential of the augmented matrix, :func:`scipy.linalg.expm`), so that A_d = e^(A dt)
and B_d = int_0^dt e^(A s) ds B, also where A is singular (a rigid body's position rows always are).
"""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from .state_space import _refusal, state_equations

__all__ = ["linearize", "discretize"]


def linearize(model, pose=(0.0, 0.0, 0.0), velocity=(0.0, 0.0, 0.0), tau=None, *, wheel_torques=None, steering=None,
              steering_rates=None, dt=None, **values):  # fmt: skip
    """(A, B) = (df/dx, df/du) of ``model``'s state equations at an operating point; (A_d, B_d) with ``dt``.

    The state x and the input u are the model's (:class:`~wmrdyn.control.state_space.StateEquations`:
    ``state_equations(model).states`` and ``.inputs`` name their entries): for a RigidBody
    x = (x, y, psi, u, v, r) and u = tau; for a WheeledRobot u = (wheel_torques, tau[, steering_rates]),
    the inputs of :func:`wmrdyn.simulate`, in that order.

    Parameters
    ----------
    model : RigidBody, WheeledRobot or a model
        One robot, or N robots of one structure (parameters of shape (N,)).
    pose : array_like, shape (..., 3)
        eta = (x [m], y [m], psi [rad]) of B in I.
    velocity : array_like, shape (..., 3)
        xi = (u [m/s], v [m/s], r [rad/s]) in B axes (for a wheeled robot with ideal rolling: admissible).
    tau : array_like, shape (..., 3), optional
        (F_x [N], F_y [N], M_z [N m]) in B (for a wheeled robot a further force besides the wheels).
        Default 0.
    wheel_torques : array_like, shape (..., n_inputs), optional
        WheeledRobot: the driven wheels' torques [N m]. Default 0.
    steering : array_like, shape (..., k), optional
        WheeledRobot with steering: the steering states [rad]. Default 0.
    steering_rates : array_like, shape (..., k), optional
        WheeledRobot with steering: the steering-rate input [rad/s]. Default 0.
    dt : float, optional
        A step [s] > 0: return the exact zero-order-hold pair (A_d, B_d) of :func:`discretize` instead.
    **values
        Further initial values (``wheel_rates`` [rad/s] on a tyre law; default free rolling) and
        inputs of a model of your own, by name.

    Returns
    -------
    A : ndarray, shape (..., n, n)
        df/dx (or A_d).
    B : ndarray, shape (..., n, m)
        df/du (or B_d).

    Raises
    ------
    ValueError, TypeError
        For a bad argument, named in the message (an inadmissible velocity as :func:`wmrdyn.simulate`
        refuses it).
    NotImplementedError
        For a model whose rate cannot be traced.
    """
    eq = state_equations(model)
    given = dict(values, tau=tau, wheel_torques=wheel_torques, steering=steering, steering_rates=steering_rates)
    given = {k: v for k, v in given.items() if v is not None}
    input_names = {name for name, _ in eq.groups}
    initial_names = {name for name, _ in eq.initial}
    for name in given:
        if name not in input_names and name not in initial_names:
            raise _refusal(eq, name, given[name])
    _check_batch(eq, dict(pose=pose, velocity=velocity, **given))
    x = eq.state(pose, velocity, **{k: v for k, v in given.items() if k in initial_names})
    u = eq.input(**{k: v for k, v in given.items() if k in input_names})
    A, B = eq.jacobians(x, u)
    if dt is not None:
        return discretize(A, B, dt)
    return A, B


def _check_batch(eq, values: dict) -> None:
    """A ValueError naming the operating point's arguments whose batch shapes do not broadcast, with
    each other or with the model's batch of robots."""
    sizes = {"pose": 3, "velocity": 3, **dict(eq.groups), **dict(eq.initial)}
    arrays = {name: check.vector(name, value, sizes[name]) for name, value in values.items()}
    shapes = {name: arr.shape[:-1] for name, arr in arrays.items()}
    for name, shape in shapes.items():
        try:
            np.broadcast_shapes(shape, eq.batch_shape)
        except ValueError:
            raise ValueError(f"{name}: batch shape {shape} (an array of shape {arrays[name].shape}) does not broadcast with "
                             f"the model's batch of {eq.batch_shape[0] if len(eq.batch_shape) == 1 else eq.batch_shape} robots "
                             f"(give shape (..., {sizes[name]}) whose batch broadcasts with {eq.batch_shape})") from None  # fmt: skip
    try:
        np.broadcast_shapes(*shapes.values())
    except ValueError:
        shown = ", ".join(f"{name} {arrays[name].shape}" for name in shapes if shapes[name])
        raise ValueError(f"{', '.join(n for n in shapes if shapes[n])}: batch shapes do not broadcast ({shown})") from None


def discretize(A, B, dt):
    """(A_d, B_d) of x_dot = A x + B u under a zero-order hold of step dt: the exact discretization.

    exp([[A, B], [0, 0]] dt) = [[A_d, B_d], [0, I]] (see the module).

    Parameters
    ----------
    A : array_like, shape (..., n, n)
        The state matrix [1/s].
    B : array_like, shape (..., n, m)
        The input matrix.
    dt : float or array_like, shape (...)
        The step [s] > 0 (one per batch entry, or one for all).

    Returns
    -------
    A_d : ndarray, shape (..., n, n)
        e^(A dt).
    B_d : ndarray, shape (..., n, m)
        int_0^dt e^(A s) ds B.
    """
    from scipy.linalg import expm

    A = check.finite("A", A)
    B = check.finite("B", B)
    h = check.positive("dt", dt)
    if A.ndim < 2 or A.shape[-1] != A.shape[-2]:
        raise ValueError(f"A: expected a square matrix of shape (..., n, n), got shape {A.shape}")
    n = A.shape[-1]
    if B.ndim < 2 or B.shape[-2] != n:
        raise ValueError(f"B: expected shape (..., {n}, m) to match A of shape {A.shape}, got shape {B.shape}")
    m = B.shape[-1]
    try:
        batch = np.broadcast_shapes(A.shape[:-2], B.shape[:-2], h.shape)
    except ValueError:
        raise ValueError(f"A, B, dt: batch shapes {A.shape[:-2]}, {B.shape[:-2]} and {h.shape} do not broadcast") from None
    M = np.zeros(batch + (n + m, n + m))
    M[..., :n, :n] = A
    M[..., :n, n:] = B
    with np.errstate(all="ignore"):
        M = M * np.asarray(h)[..., None, None]
        E = expm(M) if np.all(np.isfinite(M)) else np.full(M.shape, np.nan)
    if not np.all(np.isfinite(E)):
        # e^(|A| dt) overflows float64 past |A| dt ~ 709, and B_d's dt^2 A B / 2 ... terms where A is nilpotent
        ok = np.isfinite(E).all(axis=(-2, -1))
        bad = tuple(int(i) for i in np.unravel_index(int(np.argmin(ok)), batch)) if batch else ()
        where = f" (batch entry {bad})" if batch else ""
        step = float(np.broadcast_to(h, batch)[bad]) if batch else float(h)
        a_max = float(np.max(np.abs(np.broadcast_to(A, batch + (n, n))[bad]))) if n else 0.0
        b_max = float(np.max(np.abs(np.broadcast_to(B, batch + (n, m))[bad]))) if n * m else 0.0
        raise FloatingPointError(f"A, B, dt: the zero-order hold exp([[A, B], [0, 0]] dt) overflows float64 (inf or nan) for dt = {step!r} s{where}, "
                                 f"with max |A| = {a_max:.3g} 1/s and max |B| = {b_max:.3g}; take a step with max |A| dt well below 700 "
                                 "(and dt^2 max|A| max|B| finite)")  # fmt: skip
    return np.ascontiguousarray(E[..., :n, :n]), np.ascontiguousarray(E[..., :n, n:])
