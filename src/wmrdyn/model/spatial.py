"""The general 6-DOF rigid body of the lecture (eq. 1): M nu_dot + n(nu) = tau in body velocities.

Frames and symbols (``shared/reference/equations.md``, "General 3D rigid body"): B is the body frame,
C the centroid at P = (x_bc, y_bc, z_bc) in B axes, I_C the inertia tensor about C in B axes.
nu = (u, v, w, p, q, r) = (v_B, omega_B) is the linear velocity of B [m/s] and the angular velocity
[rad/s], both in B axes; tau = (F_x, F_y, F_z, M_x, M_y, M_z) the resultant force along B's axes [N]
and the moment about B [N m]. nu_dot is the time derivative of the body-frame components.

    F   = m (a_B + alpha_B x P + omega_B x v_B + omega_B x (omega_B x P))
    M_B = I_B alpha_B + omega_B x (I_B omega_B) + m P x (a_B + omega_B x v_B)
    I_B = I_C + m (|P|^2 1 - P P^T)                                        (parallel-axis theorem)

This is Pinocchio's free-flyer body with its frame at B (velocity (linear, angular) in the local
frame): ``crba`` gives M and ``nonLinearEffects`` (gravity off) gives n. The planar model
:class:`~wmrdyn.model.body.RigidBody` is its restriction to (u, v, r): see :meth:`SpatialRigidBody.planar`.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import _validate as check
from .body import RigidBody

__all__ = ["SpatialRigidBody"]


def _matvec(A: np.ndarray, x: np.ndarray) -> np.ndarray:
    return (A @ x[..., None])[..., 0]


def _skew(a: np.ndarray) -> np.ndarray:
    """S(a), shape ``(..., 3, 3)``, with S(a) b = a x b."""
    a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2]
    S = np.zeros(a.shape[:-1] + (3, 3))
    S[..., 0, 1], S[..., 0, 2] = -a3, a2
    S[..., 1, 0], S[..., 1, 2] = a3, -a1
    S[..., 2, 0], S[..., 2, 1] = -a2, a1
    return S


def _centroidal_tensor(value) -> np.ndarray:
    I = check.finite("inertia", value)
    if I.ndim < 2 or I.shape[-2:] != (3, 3):
        raise ValueError(f"inertia: expected an array of shape (..., 3, 3), got shape {I.shape}")
    scale = np.max(np.abs(I), axis=(-2, -1), keepdims=True)
    if np.any(np.abs(I - np.swapaxes(I, -1, -2)) > 1e-12 * scale):
        raise ValueError(f"inertia: expected a symmetric tensor, got {check._show(I)}")
    I = 0.5 * (I + np.swapaxes(I, -1, -2))
    try:
        np.linalg.cholesky(I)
    except np.linalg.LinAlgError:
        low = np.min(np.linalg.eigvalsh(I))
        raise ValueError(f"inertia: expected a positive definite tensor, got one with eigenvalue {low!r}: {check._show(I)}") from None
    return I


@dataclass(frozen=True, eq=False, init=False)
class SpatialRigidBody:
    """A rigid body in space whose centroid C sits at P = (x_bc, y_bc, z_bc) in its body frame B.

    Parameters
    ----------
    mass : float or array_like, shape (...)
        m [kg], > 0.
    inertia : array_like, shape (..., 3, 3)
        I_C [kg m^2], the inertia tensor about C in B axes: symmetric positive definite. (A physical
        body also satisfies the triangle inequality of the principal moments; that is not enforced.)
    centroid : array_like, shape (..., 3)
        P = (x_bc, y_bc, z_bc) [m], position of C relative to B in B axes.

    Notes
    -----
    Array-valued parameters describe one body per entry and broadcast against the states passed to
    the methods. The object is immutable (read-only arrays) and validated once, here.
    """

    mass: np.ndarray
    inertia: np.ndarray
    centroid: np.ndarray

    def __init__(self, mass, inertia, centroid=(0.0, 0.0, 0.0)):
        m = check.positive("mass", mass)
        I = _centroidal_tensor(inertia)
        P = check.vector("centroid", centroid, 3)
        try:
            np.broadcast_shapes(m.shape, I.shape[:-2], P.shape[:-1])
        except ValueError:
            raise ValueError(
                f"mass, inertia, centroid: batch shapes {m.shape}, {I.shape[:-2]} and {P.shape[:-1]} do not broadcast"
            ) from None
        object.__setattr__(self, "mass", check.frozen(m))
        object.__setattr__(self, "inertia", check.frozen(I))
        object.__setattr__(self, "centroid", check.frozen(P))
        # D^-1 in closed form needs only I_C^-1 (see solve_mass_matrix); computed once.
        object.__setattr__(self, "_inertia_inverse", check.frozen(np.linalg.inv(I)))

    def __repr__(self) -> str:
        if self.batch_shape == ():
            return f"SpatialRigidBody(mass={self.mass.item()!r}, inertia={self.inertia.tolist()}, centroid={tuple(self.centroid.tolist())})"
        return f"SpatialRigidBody(batch_shape={self.batch_shape})"

    # -- parameters ----------------------------------------------------------------------------------

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The broadcast shape of the parameters (``()`` for one body)."""
        return np.broadcast_shapes(self.mass.shape, self.inertia.shape[:-2], self.centroid.shape[:-1])

    @property
    def x_bc(self) -> np.ndarray:
        """x_bc [m]: forward offset of C from B, in B axes."""
        return self.centroid[..., 0]

    @property
    def y_bc(self) -> np.ndarray:
        """y_bc [m]: lateral offset of C from B, in B axes."""
        return self.centroid[..., 1]

    @property
    def z_bc(self) -> np.ndarray:
        """z_bc [m]: vertical offset of C from B, in B axes."""
        return self.centroid[..., 2]

    @property
    def inertia_about_body(self) -> np.ndarray:
        """I_B = I_C + m (|P|^2 1 - P P^T) [kg m^2], shape ``batch_shape + (3, 3)``: inertia about B, in B axes.

        Diagonal entries are formed as I_C,ii + m (P_j^2 + P_k^2), so that I_B,zz is bit for bit
        the planar I_cz + m (x_bc^2 + y_bc^2).
        """
        m, P = self.mass[..., None, None], self.centroid
        IB = self.inertia - m * (P[..., :, None] * P[..., None, :])
        x2, y2, z2 = P[..., 0] ** 2, P[..., 1] ** 2, P[..., 2] ** 2
        IB = np.array(np.broadcast_to(IB, np.broadcast_shapes(IB.shape, m.shape)))
        for i, others in enumerate((y2 + z2, x2 + z2, x2 + y2)):
            IB[..., i, i] = self.inertia[..., i, i] + self.mass * others
        return IB

    # -- the equations of motion ---------------------------------------------------------------------

    @check.finite_result()
    def mass_matrix(self) -> np.ndarray:
        """M (the lecture's D), shape ``batch_shape + (6, 6)``: Pinocchio's ``crba`` for a free flyer at B.

        M = [[ m 1,     -m S(P) ],
             [ m S(P),   I_B    ]]
        """
        m = np.broadcast_to(self.mass, self.batch_shape)[..., None, None]
        mS = m * _skew(np.broadcast_to(self.centroid, self.batch_shape + (3,)))
        M = np.zeros(self.batch_shape + (6, 6))
        M[..., :3, :3] = m * np.eye(3)
        M[..., :3, 3:] = -mS
        M[..., 3:, :3] = mS
        M[..., 3:, 3:] = self.inertia_about_body
        return M

    @check.finite_result("nu")
    def momentum(self, nu) -> np.ndarray:
        """M nu, shape ``(..., 6)``, in B axes: linear momentum m (v_B + omega_B x P) [kg m/s], angular momentum about B [kg m^2/s].

        Parameters
        ----------
        nu : array_like, shape (..., 6)
            Body velocity (u, v, w [m/s], p, q, r [rad/s]) in B.
        """
        return self._momentum(check.vector("nu", nu, 6))

    def _momentum(self, nu: np.ndarray) -> np.ndarray:
        v, w = nu[..., :3], nu[..., 3:]
        m, P = self.mass[..., None], self.centroid
        linear = m * (v + np.cross(w, P))
        angular = _matvec(self.inertia_about_body, w) + m * np.cross(P, v)
        return np.concatenate(np.broadcast_arrays(linear, angular), axis=-1)

    @check.finite_result("nu")
    def coriolis_matrix(self, nu) -> np.ndarray:
        """C(nu), shape ``(..., 6, 6)``, skew-symmetric, with n(nu) = C(nu) nu (Kirchhoff's form).

        C = [[0, -S(pi_v)], [-S(pi_v), -S(pi_w)]] with (pi_v, pi_w) = M nu. Skew symmetry is the
        power principle nu^T n(nu) = 0.

        Parameters
        ----------
        nu : array_like, shape (..., 6)
            Body velocity (u, v, w [m/s], p, q, r [rad/s]) in B.
        """
        nu = check.vector("nu", nu, 6)
        pi = self._momentum(nu)
        Sv, Sw = _skew(pi[..., :3]), _skew(pi[..., 3:])
        C = np.zeros(pi.shape[:-1] + (6, 6))
        C[..., :3, 3:] = -Sv
        C[..., 3:, :3] = -Sv
        C[..., 3:, 3:] = -Sw
        return C

    @check.finite_result("nu")
    def nonlinear_forces(self, nu) -> np.ndarray:
        """n(nu), shape ``(..., 6)`` [N, N m]: Pinocchio's ``nonLinearEffects`` with gravity off.

        n_F = m (omega_B x v_B + omega_B x (omega_B x P))
        n_M = omega_B x (I_B omega_B) + m P x (omega_B x v_B)

        Parameters
        ----------
        nu : array_like, shape (..., 6)
            Body velocity (u, v, w [m/s], p, q, r [rad/s]) in B.
        """
        return self._n(check.vector("nu", nu, 6))

    def _n(self, nu: np.ndarray) -> np.ndarray:
        v, w = nu[..., :3], nu[..., 3:]
        m, P = self.mass[..., None], self.centroid
        w_x_v = np.cross(w, v)
        force = m * (w_x_v + np.cross(w, np.cross(w, P)))
        moment = np.cross(w, _matvec(self.inertia_about_body, w)) + m * np.cross(P, w_x_v)
        return np.concatenate(np.broadcast_arrays(force, moment), axis=-1)

    @check.finite_result("b")
    def solve_mass_matrix(self, b) -> np.ndarray:
        """M^-1 b in closed form, shape ``(..., 6)``: only the 3x3 I_C is inverted (its Schur complement).

        alpha = I_C^-1 (b_M - P x b_F),   a = b_F / m + P x alpha

        Parameters
        ----------
        b : array_like, shape (..., 6)
            A generalized force (force [N] along B's axes, moment about B [N m]).
        """
        return self._solve(check.vector("b", b, 6))

    def _solve(self, b: np.ndarray) -> np.ndarray:
        bF, bM = b[..., :3], b[..., 3:]
        P = self.centroid
        alpha = _matvec(self._inertia_inverse, bM - np.cross(P, bF))
        a = bF / self.mass[..., None] + np.cross(P, alpha)
        return np.concatenate(np.broadcast_arrays(a, alpha), axis=-1)

    @check.finite_result("nu", "tau")
    def forward_dynamics(self, nu, tau) -> np.ndarray:
        """nu_dot = M^-1 (tau - n(nu)), shape ``(..., 6)`` [m/s^2, rad/s^2] in B; Pinocchio's ``aba``.

        Parameters
        ----------
        nu : array_like, shape (..., 6)
            Body velocity (u, v, w [m/s], p, q, r [rad/s]) in B.
        tau : array_like, shape (..., 6)
            Applied force (F_x, F_y, F_z [N]) along B's axes and moment (M_x, M_y, M_z [N m]) about B.
        """
        nu = check.vector("nu", nu, 6)
        tau = check.vector("tau", tau, 6)
        return self._solve(tau - self._n(nu))

    @check.finite_result("nu", "nu_dot")
    def inverse_dynamics(self, nu, nu_dot) -> np.ndarray:
        """tau = M nu_dot + n(nu), shape ``(..., 6)`` [N, N m] in B; Pinocchio's ``rnea`` (gravity off).

        Parameters
        ----------
        nu : array_like, shape (..., 6)
            Body velocity (u, v, w [m/s], p, q, r [rad/s]) in B.
        nu_dot : array_like, shape (..., 6)
            Its time derivative, B-frame components [m/s^2, rad/s^2].
        """
        nu = check.vector("nu", nu, 6)
        nu_dot = check.vector("nu_dot", nu_dot, 6)
        return self._momentum(nu_dot) + self._n(nu)

    @check.finite_result("nu")
    def kinetic_energy(self, nu) -> np.ndarray:
        """T = 1/2 nu^T M nu [J], shape ``(...)``.

        Parameters
        ----------
        nu : array_like, shape (..., 6)
            Body velocity (u, v, w [m/s], p, q, r [rad/s]) in B.
        """
        nu = check.vector("nu", nu, 6)
        return 0.5 * np.sum(nu * self._momentum(nu), axis=-1)

    @check.finite_result("nu", "tau")
    def power(self, nu, tau) -> np.ndarray:
        """nu^T tau [W], shape ``(...)``: the power of the applied forces, equal to dT/dt.

        Parameters
        ----------
        nu : array_like, shape (..., 6)
            Body velocity (u, v, w [m/s], p, q, r [rad/s]) in B.
        tau : array_like, shape (..., 6)
            Applied force [N] along B's axes and moment about B [N m].
        """
        nu = check.vector("nu", nu, 6)
        tau = check.vector("tau", tau, 6)
        return np.sum(nu * tau, axis=-1)

    # -- the planar restriction ----------------------------------------------------------------------

    def planar(self) -> RigidBody:
        """The planar model of this body: ``RigidBody(m, I_C,zz, (x_bc, y_bc))``.

        With w = p = q = 0, the rows (F_x, F_y, M_z) of M nu_dot + n(nu) = tau are exactly the
        planar D xi_dot + n(xi) = tau, xi = (u, v, r): z_bc and the other entries of I_C only load
        F_z, M_x, M_y (the ground's reactions).
        """
        return RigidBody(self.mass, self.inertia[..., 2, 2], self.centroid[..., :2])
