"""The planar rigid body of the lecture and its equations of motion, D xi_dot + n(xi) = tau.

Frames and symbols (``shared/reference/equations.md``): B is the body frame at the robot's reference
point, C the centroid, fixed in B at P = (x_bc, y_bc). xi = (u, v, r) is the velocity of B in B axes
[m/s, m/s, rad/s]; tau = (F_x, F_y, M_z) the resultant force along B's axes [N] and the moment about
B's vertical axis [N m].

Every method accepts leading batch dimensions, ``xi.shape == (..., 3)``; the parameters themselves may
be arrays (one value per robot) that broadcast against the states.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from .. import _validate as check
from .kinematics import body_to_world, body_to_world_rate

__all__ = ["RigidBody", "CentroidAcceleration"]


class CentroidAcceleration(NamedTuple):
    """The lecture's split of the centroid's acceleration a_C, each part shape ``(..., 2)`` in B axes [m/s^2].

    a_C = a_B + alpha_B x P + omega_B x v_B + omega_B x (omega_B x P)
          slip   tangential    Coriolis        centripetal

    Attributes
    ----------
    slip : ndarray
        a_B = (u_dot, v_dot), the rate of the body-frame velocity components.
    tangential : ndarray
        alpha_B x P = r_dot (-y_bc, x_bc).
    coriolis : ndarray
        omega_B x v_B = r (-v, u).
    centripetal : ndarray
        omega_B x (omega_B x P) = -r^2 (x_bc, y_bc), pointing from C towards B.
    """

    slip: np.ndarray
    tangential: np.ndarray
    coriolis: np.ndarray
    centripetal: np.ndarray

    @property
    def total(self) -> np.ndarray:
        """a_C = slip + tangential + Coriolis + centripetal, shape ``(..., 2)`` [m/s^2] in B."""
        return self.slip + self.tangential + self.coriolis + self.centripetal


@dataclass(frozen=True, eq=False, init=False)
class RigidBody:
    """A planar rigid body whose centroid C sits at P = (x_bc, y_bc) in its body frame B.

    Parameters
    ----------
    mass : float or array_like, shape (...)
        m [kg], > 0.
    inertia : float or array_like, shape (...)
        I_cz [kg m^2], yaw moment of inertia about the vertical axis through C, > 0.
    centroid : array_like, shape (..., 2)
        P = (x_bc, y_bc) [m], position of C relative to B in B axes.

    Notes
    -----
    Array-valued parameters describe one robot per entry and broadcast against the states passed to
    the methods. The object is immutable (its arrays are read-only) and validated once, here.
    """

    mass: np.ndarray
    inertia: np.ndarray
    centroid: np.ndarray

    def __init__(self, mass, inertia, centroid=(0.0, 0.0)):
        m = check.positive("mass", mass)
        I = check.positive("inertia", inertia)
        P = check.vector("centroid", centroid, 2)
        try:
            np.broadcast_shapes(m.shape, I.shape, P.shape[:-1])
        except ValueError:
            raise ValueError(f"mass, inertia, centroid: batch shapes {m.shape}, {I.shape} and {P.shape[:-1]} do not broadcast") from None
        object.__setattr__(self, "mass", check.frozen(m))
        object.__setattr__(self, "inertia", check.frozen(I))
        object.__setattr__(self, "centroid", check.frozen(P))

    def __repr__(self) -> str:
        def show(a):
            return repr(a.item()) if a.ndim == 0 else f"array(shape={a.shape})"

        cen = tuple(self.centroid.tolist()) if self.centroid.ndim == 1 else show(self.centroid)
        return f"RigidBody(mass={show(self.mass)}, inertia={show(self.inertia)}, centroid={cen})"

    # -- parameters in the lecture's notation -------------------------------------------------------

    @property
    def x_bc(self) -> np.ndarray:
        """x_bc [m]: forward offset of C from B, in B axes."""
        return self.centroid[..., 0]

    @property
    def y_bc(self) -> np.ndarray:
        """y_bc [m]: lateral offset of C from B, in B axes."""
        return self.centroid[..., 1]

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The broadcast shape of the parameters (``()`` for one robot)."""
        return np.broadcast_shapes(self.mass.shape, self.inertia.shape, self.centroid.shape[:-1])

    def dynamics(self, coordinates=None, *, batch=True, **options):
        """This body as a model of the engine (:mod:`wmrdyn.engine.protocol`): see :mod:`wmrdyn.model.body_dynamics`.

        Parameters
        ----------
        coordinates : {"centroidal", "body"} or None
            The state the engine integrates (None: ``"centroidal"``).
        batch : bool
            Whether the run is a batch (the rigid body records the same either way).
        """
        from .body_dynamics import rigid_body_dynamics

        return rigid_body_dynamics(self, coordinates, batch=batch, **options)

    def footprint(self):
        """The body's outline in B for drawing (:class:`~wmrdyn.engine.protocol.Footprint`).

        A body has no size of its own: the outline is the square plate of the same mass and yaw
        inertia, of side a = sqrt(6 I_cz / m) [m], centred on C with its sides along B's axes, and a
        filled triangle inside it points along x_B, the heading.

        Returns
        -------
        Footprint
            Points (x, y) [m] in B.

        Raises
        ------
        ValueError
            For a batch of bodies (array parameters): each robot has a footprint of its own.
        """
        from ..engine.protocol import Footprint

        if self.batch_shape != ():
            raise ValueError(
                f"footprint: expected one body, got a batch of shape {self.batch_shape}; draw each robot with a body of its own"
            )
        a = float(np.sqrt(6.0 * self.inertia / self.mass))
        c = np.array(self.centroid, dtype=float)
        square = c + 0.5 * a * np.array([[1.0, 1.0], [-1.0, 1.0], [-1.0, -1.0], [1.0, -1.0]])
        arrow = c + a * np.array([[0.4, 0.0], [-0.25, 0.25], [-0.25, -0.25]])
        return Footprint(outline=square, solids=(arrow,), centroid=c)

    @property
    def inertia_about_body(self) -> np.ndarray:
        """I_bz = I_cz + m (x_bc^2 + y_bc^2) [kg m^2], yaw inertia about B (parallel-axis theorem)."""
        return self.inertia + self.mass * (self.x_bc**2 + self.y_bc**2)

    # -- the equations of motion --------------------------------------------------------------------

    @check.finite_result()
    def inertia_matrix(self) -> np.ndarray:
        """D, shape ``batch_shape + (3, 3)`` [kg, kg m, kg m^2]; the same matrix as Pinocchio's ``crba``.

        D = [[ m,        0,        -m y_bc                    ],
             [ 0,        m,         m x_bc                    ],
             [-m y_bc,   m x_bc,    I_cz + m (x_bc^2 + y_bc^2)]]
        """
        m, xb, yb = np.broadcast_arrays(self.mass, self.x_bc, self.y_bc)
        D = np.zeros(m.shape + (3, 3))
        D[..., 0, 0] = m
        D[..., 1, 1] = m
        D[..., 0, 2] = D[..., 2, 0] = -m * yb
        D[..., 1, 2] = D[..., 2, 1] = m * xb
        D[..., 2, 2] = self.inertia_about_body
        return D

    @check.finite_result("xi")
    def coriolis_matrix(self, xi) -> np.ndarray:
        """C_b(xi), shape ``(..., 3, 3)``, skew-symmetric, with n(xi) = C_b(xi) xi.

        C_b = m r [[0, -1, -x_bc], [1, 0, -y_bc], [x_bc, y_bc, 0]]. Skew symmetry is the power
        principle: xi^T C_b xi = 0.

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        """
        xi = check.vector("xi", xi, 3)
        mr, xb, yb = np.broadcast_arrays(self.mass * xi[..., 2], self.x_bc, self.y_bc)
        C = np.zeros(mr.shape + (3, 3))
        C[..., 0, 1] = -mr
        C[..., 1, 0] = mr
        C[..., 0, 2] = -mr * xb
        C[..., 2, 0] = mr * xb
        C[..., 1, 2] = -mr * yb
        C[..., 2, 1] = mr * yb
        return C

    @check.finite_result("xi")
    def nonlinear_forces(self, xi) -> np.ndarray:
        """n(xi), shape ``(..., 3)`` [N, N, N m]: the velocity terms; Pinocchio's ``nonLinearEffects``.

        n(xi) = [-m r (v + x_bc r),  m r (u - y_bc r),  m r (x_bc u + y_bc v)]

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        """
        xi = check.vector("xi", xi, 3)
        return self._n(xi)

    def _n(self, xi: np.ndarray) -> np.ndarray:
        u, v, r = xi[..., 0], xi[..., 1], xi[..., 2]
        m, xb, yb = self.mass, self.x_bc, self.y_bc
        mr = m * r
        return _stack3(-mr * (v + xb * r), mr * (u - yb * r), mr * (xb * u + yb * v))

    @check.finite_result("b")
    def solve_inertia(self, b) -> np.ndarray:
        """D^-1 b in closed form, shape ``(..., 3)``: no general linear solver.

        r_dot = (b3 + y_bc b1 - x_bc b2) / I_cz,  u_dot = b1/m + y_bc r_dot,  v_dot = b2/m - x_bc r_dot

        Parameters
        ----------
        b : array_like, shape (..., 3)
            A generalized force (N, N, N m) in B.
        """
        b = check.vector("b", b, 3)
        return self._solve(b)

    def _solve(self, b: np.ndarray) -> np.ndarray:
        m, I, xb, yb = self.mass, self.inertia, self.x_bc, self.y_bc
        b1, b2, b3 = b[..., 0], b[..., 1], b[..., 2]
        rd = (b3 + yb * b1 - xb * b2) / I
        return _stack3(b1 / m + yb * rd, b2 / m - xb * rd, rd)

    @check.finite_result("xi", "tau")
    def forward_dynamics(self, xi, tau) -> np.ndarray:
        """xi_dot = D^-1 (tau - n(xi)), shape ``(..., 3)`` [m/s^2, m/s^2, rad/s^2] in B; Pinocchio's ``aba``.

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        tau : array_like, shape (..., 3)
            Applied (F_x [N], F_y [N]) along B's axes and M_z [N m] about B.
        """
        xi = check.vector("xi", xi, 3)
        tau = check.vector("tau", tau, 3)
        return self._solve(tau - self._n(xi))

    @check.finite_result("xi", "xi_dot")
    def inverse_dynamics(self, xi, xi_dot) -> np.ndarray:
        """tau = D xi_dot + n(xi), shape ``(..., 3)`` [N, N, N m] in B; Pinocchio's ``rnea``.

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        xi_dot : array_like, shape (..., 3)
            Its time derivative (u_dot, v_dot [m/s^2], r_dot [rad/s^2]), B-frame components.
        """
        xi = check.vector("xi", xi, 3)
        xi_dot = check.vector("xi_dot", xi_dot, 3)
        return self._D_times(xi_dot) + self._n(xi)

    def _D_times(self, a: np.ndarray) -> np.ndarray:
        m, xb, yb = self.mass, self.x_bc, self.y_bc
        a1, a2, a3 = a[..., 0], a[..., 1], a[..., 2]
        return _stack3(m * (a1 - yb * a3), m * (a2 + xb * a3), m * (xb * a2 - yb * a1) + self.inertia_about_body * a3)

    @check.finite_result("xi", "xi_dot")
    def centroid_acceleration_terms(self, xi, xi_dot) -> CentroidAcceleration:
        """The four named parts of a_C in B [m/s^2], each shape ``(..., 2)`` (lecture eq. 4-6).

        slip = (u_dot, v_dot); tangential = r_dot (-y_bc, x_bc); Coriolis = r (-v, u);
        centripetal = -r^2 (x_bc, y_bc).

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        xi_dot : array_like, shape (..., 3)
            Its time derivative (u_dot, v_dot [m/s^2], r_dot [rad/s^2]).
        """
        xi = check.vector("xi", xi, 3)
        xi_dot = check.vector("xi_dot", xi_dot, 3)
        u, v, r = xi[..., 0], xi[..., 1], xi[..., 2]
        rd = xi_dot[..., 2]
        xb, yb = self.x_bc, self.y_bc
        shape = np.broadcast_shapes(xi.shape[:-1], xi_dot.shape[:-1], self.batch_shape)

        def part(a, b):
            return np.stack(np.broadcast_arrays(a, b, np.empty(shape))[:2], axis=-1)

        return CentroidAcceleration(
            slip=part(xi_dot[..., 0], xi_dot[..., 1]),
            tangential=part(-rd * yb, rd * xb),
            coriolis=part(-r * v, r * u),
            centripetal=part(-(r**2) * xb, -(r**2) * yb),
        )

    @check.finite_result("xi", "xi_dot")
    def centroid_acceleration(self, xi, xi_dot) -> np.ndarray:
        """a_C, shape ``(..., 2)`` [m/s^2], the inertial acceleration of C expressed in B axes.

        a_cx = u_dot - v r - x_bc r^2 - y_bc r_dot;  a_cy = v_dot + u r - y_bc r^2 + x_bc r_dot.
        See :meth:`centroid_acceleration_terms` for its four parts.

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        xi_dot : array_like, shape (..., 3)
            Its time derivative (u_dot, v_dot [m/s^2], r_dot [rad/s^2]).
        """
        return self.centroid_acceleration_terms(xi, xi_dot).total

    @check.finite_result("xi")
    def kinetic_energy(self, xi) -> np.ndarray:
        """T = 1/2 xi^T D xi [J], shape ``(...)``.

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        """
        xi = check.vector("xi", xi, 3)
        return 0.5 * np.sum(xi * self._D_times(xi), axis=-1)

    @check.finite_result("xi")
    def momentum(self, xi) -> np.ndarray:
        """D xi, shape ``(..., 3)``: linear momentum [kg m/s] in B axes and angular momentum about B [kg m^2/s]."""
        xi = check.vector("xi", xi, 3)
        return self._D_times(xi)

    @check.finite_result("xi", "tau")
    def power(self, xi, tau) -> np.ndarray:
        """xi^T tau [W], shape ``(...)``: the power of the applied forces, equal to dT/dt.

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        tau : array_like, shape (..., 3)
            Applied (F_x [N], F_y [N], M_z [N m]) in B.
        """
        xi = check.vector("xi", xi, 3)
        tau = check.vector("tau", tau, 3)
        return np.sum(xi * tau, axis=-1)

    # -- the inertial-frame form (lecture 12) -------------------------------------------------------

    @check.finite_result("psi")
    def inertial_mass_matrix(self, psi) -> np.ndarray:
        """M(psi) = J D J^T, shape ``(..., 3, 3)``, the mass matrix for eta_ddot in I.

        Parameters
        ----------
        psi : array_like, shape (...)
            Heading [rad].
        """
        J = body_to_world(psi)
        return J @ self.inertia_matrix() @ np.swapaxes(J, -1, -2)

    @check.finite_result("psi", "psi_dot")
    def inertial_coriolis_matrix(self, psi, psi_dot) -> np.ndarray:
        """C(psi, psi_dot) = J D J_dot^T + J C_b(r) J^T, shape ``(..., 3, 3)``.

        With it, M(psi) eta_ddot + C(psi, psi_dot) eta_dot = J(psi) tau. C depends on the velocity
        only through psi_dot = r.

        Parameters
        ----------
        psi : array_like, shape (...)
            Heading [rad].
        psi_dot : array_like, shape (...)
            Yaw rate [rad/s].
        """
        psi = check.finite("psi", psi)
        psi_dot = check.finite("psi_dot", psi_dot)
        J = body_to_world(psi)
        Jt = np.swapaxes(J, -1, -2)
        Jd_t = np.swapaxes(body_to_world_rate(psi, psi_dot), -1, -2)
        xi_r = np.stack(np.broadcast_arrays(0.0, 0.0, psi_dot), axis=-1)  # C_b depends on r alone
        return J @ self.inertia_matrix() @ Jd_t + J @ self.coriolis_matrix(xi_r) @ Jt

    @check.finite_result("eta", "eta_dot", "tau")
    def inertial_forward_dynamics(self, eta, eta_dot, tau) -> np.ndarray:
        """eta_ddot = M^-1 (J tau - C eta_dot), shape ``(..., 3)``: (x_ddot, y_ddot) [m/s^2] in I, psi_ddot [rad/s^2].

        M^-1 = J D^-1 J^T is applied in closed form.

        Parameters
        ----------
        eta : array_like, shape (..., 3)
            Pose (x [m], y [m], psi [rad]) of B in I.
        eta_dot : array_like, shape (..., 3)
            Pose rate (x_dot, y_dot [m/s] in I, psi_dot [rad/s]).
        tau : array_like, shape (..., 3)
            Applied (F_x [N], F_y [N]) along B's axes and M_z [N m], as in the body-frame form.
        """
        eta = check.vector("eta", eta, 3)
        eta_dot = check.vector("eta_dot", eta_dot, 3)
        tau = check.vector("tau", tau, 3)
        J = body_to_world(eta[..., 2])
        C = self.inertial_coriolis_matrix(eta[..., 2], eta_dot[..., 2])
        rhs = (J @ tau[..., None])[..., 0] - (C @ eta_dot[..., None])[..., 0]
        body_rhs = (np.swapaxes(J, -1, -2) @ rhs[..., None])[..., 0]
        return (J @ self._solve(body_rhs)[..., None])[..., 0]


def _stack3(a, b, c) -> np.ndarray:
    return np.stack(np.broadcast_arrays(a, b, c), axis=-1)
