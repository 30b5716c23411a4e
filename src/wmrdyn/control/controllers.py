"""Controllers that close the loop inside the compiled kernels: computed torque and trajectory tracking.

A controller is a small immutable object built from a *model* of the robot (which may differ from the
plant it drives: a nominal mass, a guessed centroid) and a reference (:mod:`wmrdyn.control.references`).
It is given to ``simulate``/``simulate_batch`` as the input it computes (``tau`` for a RigidBody,
``wheel_torques`` for a WheeledRobot), or as a list of controllers of one kind, one per robot of a
batch. A controller is data: ``controller.as_law()`` gives its law (a function of
:mod:`wmrdyn.control.laws`) and one row of numbers (the model's terms, the gains, the reference), and the
engine calls the law at every stage inside the kernel with each robot's row. The kernel is compiled once
per machine for a model structure and a kind of law, and cached on disk: new gains, another reference
or a new object compile nothing. Calling the object, ``controller(t, pose, velocity)``, runs the same
arithmetic in Python.

Both laws rest on the model's D_w (its inertia matrix, body plus wheel spins) and n(xi) (its velocity
terms, a quadratic form in xi for fixed wheels), from which a desired body acceleration xi_dot_d is
turned into the input that produces it:

    f = D_w xi_dot_d + n(xi),   input = K f

with K = I for a RigidBody (tau = f) and K = (S^T B)^+ S^T for a WheeledRobot (S its mobility matrix,
B its input matrix): the wheel torques whose generalized force matches f along the admissible motions.
On the exact model this is feedback linearization: xi_dot = xi_dot_d along the admissible motions.

A model on a tyre law (``ground=...``) is designed on its ideal-rolling counterpart,
:func:`ideal_rolling` (the same robot without its ground; a skid-steer's equivalent differential
drive), kept as the controller's ``design_model`` and named in its repr: the law's D_w, n(xi) and K are
the counterpart's, and it drives the plant on tyres, whose pose and body velocity (its lateral slip
velocity included) it observes from the plant's state.

- :class:`ComputedTorque`: the pose follows the reference with the linear error dynamics
  e'' + K_d e' + K_p e = 0 (e = eta_r - eta in I, the heading error wrapped to (-pi, pi]), for a body
  whose every velocity is admissible (a RigidBody, a mecanum or omni platform).
- :class:`Tracking`: a differential drive (admissible xi = (u, 0, r)) tracks the reference point with
  Kanayama et al.'s kinematic law (1990) and a velocity loop on the dynamics through the law's exact
  derivative (backstepping, after Fierro and Lewis 1997).
- :class:`VelocityPID`: the body velocity xi follows a reference xi_r(t) under a PID law on the error
  e = xi_r - xi in generalized-force units, f = K_p e + K_i integral(e) + K_d (filtered e'), with no model
  in the loop but the map K (and, if asked, the model's feedforward D_w xi_r' + n(xi)). Its integral and
  its derivative filter are states of the controller, which the engine integrates with the robot's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, fields

import numpy as np

from .. import _validate as check
from ..engine.simulate import describe
from ..wheeled.motors import MOTOR_PARAMETERS, motor_parameters
from . import laws
from .references import Reference

__all__ = [
    "ComputedTorque",
    "Tracking",
    "VelocityPID",
    "PoseRegulation",
    "TurnInPlace",
    "PurePursuit",
    "SpeedPI",
    "model_terms",
    "motor_terms",
    "ideal_rolling",
]


def ideal_rolling(model):
    """The ideal-rolling counterpart of ``model``: the model a controller is designed on.

    A RigidBody, and a WheeledRobot on ideal rolling (``ground=None``), are their own counterpart. A
    WheeledRobot on a tyre law (``ground=...``) gives the same robot without its ground: the same
    chassis, wheels and linkage (a preset as the same preset, with the same arguments), whose wheels
    roll without slipping. A :class:`~wmrdyn.SkidSteer` has none (on ideal rolling its four fixed wheels
    allow straight motion alone): it gives its equivalent :class:`~wmrdyn.DifferentialDrive`, with
    the same chassis, wheel radius R and half track b, its two wheels each carrying one side's pair
    (twice the wheel mass, spin and yaw inertia) at (0, +-b), and the pairs' moment of inertia about
    the axle's normal, 4 m_w a^2 (a the half length), added to the chassis' inertia. Its D_w, n(xi)
    (along xi = (u, 0, r)) and input matrix B equal the skid-steer's own: only the kinematics differ
    (the differential drive turns without the lateral slip a skid-steer turns by).

    Any model of the protocol (:mod:`wmrdyn.engine.protocol`) whose description states a chassis and
    that has the terms a law needs, ``inertia_matrix()`` (D_w) and ``nonlinear_forces(xi)`` (n), is
    designed on likewise: on its own ``ideal_rolling()`` where it has one, else on itself.

    Parameters
    ----------
    model : RigidBody or WheeledRobot
        One robot, or a batch (parameters of shape (N,)).

    Returns
    -------
    RigidBody or WheeledRobot
        ``model`` itself where it is on ideal rolling, else its counterpart.

    Raises
    ------
    TypeError
        For an object that is no model, or a model that lacks a chassis or the terms (naming ``model``
        and what it lacks).
    ValueError
        For a robot on a tyre law whose wheels cannot move on ideal rolling (naming ``model``).
    """
    try:
        if isinstance(model, type):  # a class, not a model (its dynamics is unbound)
            raise TypeError
        dyn = describe(model)
    except TypeError:
        raise TypeError(f"model: expected a RigidBody or a WheeledRobot, got {check._show(model)}") from None
    lacks = [what for what, ok in (("chassis (Dynamics.chassis)", dyn.chassis is not None),
                                   ("inertia_matrix()", callable(getattr(model, "inertia_matrix", None))),
                                   ("nonlinear_forces(xi)", callable(getattr(model, "nonlinear_forces", None)))) if not ok]  # fmt: skip
    if lacks:
        raise TypeError(f"model: a controller is designed on a model's D_w and n(xi), which {dyn.name} ({type(model).__name__}) "
                        f"does not state: it has no {', no '.join(lacks)} (a RigidBody and a WheeledRobot have them)")  # fmt: skip
    counterpart = getattr(model, "ideal_rolling", None)
    if not callable(counterpart):
        return model
    try:
        return counterpart()  # each robot knows its counterpart (a preset its own arguments)
    except ValueError as exc:
        raise ValueError(f"model: {check._clip(repr(model))} has no ideal-rolling counterpart to design a controller on: {exc}") from None


def model_terms(model) -> tuple[np.ndarray, np.ndarray, np.ndarray, str]:
    """(D_w (3, 3), Q (3, 3, 3), K (n_out, 3), input name) of one robot ``model``: its inertia matrix, the
    quadratic form of its velocity terms n_i(xi) = xi^T Q_i xi, and the map from a generalized force f in
    B to the input (see the module)."""
    D = np.asarray(model.inertia_matrix(), dtype=float)
    if D.shape != (3, 3):
        raise ValueError(f"model: a controller takes the model of one robot, got an inertia matrix of shape {D.shape}")
    E = np.eye(3)

    def n(xi):
        return np.asarray(model.nonlinear_forces(xi), dtype=float)

    Q = np.empty((3, 3, 3))
    for j in range(3):
        Q[:, j, j] = n(E[j])
        for k in range(j + 1, 3):
            Q[:, j, k] = Q[:, k, j] = 0.5 * (n(E[j] + E[k]) - n(E[j]) - n(E[k]))
    probe = np.array([0.3, -0.7, 1.1])
    if not np.allclose(np.einsum("j,ijk,k->i", probe, Q, probe), n(probe), rtol=1e-12, atol=1e-12):
        raise ValueError(
            "model: its velocity terms n(xi) are not a quadratic form in xi (steered wheels?); a controller takes fixed wheels"
        )
    command = _command(model)
    if command != "tau":  # a wheeled robot: its wheel torques, or its motors' commands, through B
        if not callable(getattr(model, "input_matrix", None)):
            raise TypeError(f"model: a controller computes its input {command}, and needs the matrix B from it to the "
                            f"generalized force in B (input_matrix()), which {type(model).__name__} lacks")  # fmt: skip
        S = _mobility(model, "a controller")
        B = np.asarray(model.input_matrix(), dtype=float)
        K = np.linalg.pinv(S.T @ B) @ S.T
        motors = getattr(model, "actuators", None)
        return D, Q, K, motors[0].input_name if motors else "wheel_torques"
    return D, Q, np.eye(3), "tau"


def _command(model) -> str:
    """The name (the kind) of the model's first input, the one a controller computes: ``tau`` for a body."""
    inputs = describe(model).inputs
    if not inputs:
        raise TypeError(f"model: {type(model).__name__} takes no input, for a controller to compute")
    return inputs[0][0]


def _mobility(model, what: str) -> np.ndarray:
    """S (3, k) of the model's description, or a ValueError naming what needs it."""
    dyn = describe(model)
    if dyn.mobility is None:
        raise ValueError(f"model: {what} needs the admissible velocities xi = S z of a fixed wheel layout on ideal rolling, "
                         f"which {dyn.name} ({type(model).__name__}) does not state (Dynamics.mobility)")  # fmt: skip
    return dyn.mobility


def motor_terms(model):
    """What a law needs to drive the DC motors of ``model`` (one robot): None where it has none, else
    (B^T (n_in, 3), the motors' parameters (n_in, 11)). B^T xi are the driven wheels' rates on ideal
    rolling (B the input matrix: the wheels' power w . omega is xi . B w), at which the law inverts each
    motor's torque into its command (:mod:`wmrdyn.control.laws`)."""
    motors = getattr(model, "actuators", None)
    if not motors:
        return None
    if any(np.size(m.parameters()) != MOTOR_PARAMETERS for m in motors):
        raise ValueError("model: a controller drives the motors of one robot, got a batch of motors: give each robot its own controller")
    return np.asarray(model.input_matrix(), dtype=float).T, motor_parameters(motors, 1).reshape(len(motors), MOTOR_PARAMETERS)


def _gains(name: str, value, size: int) -> np.ndarray:
    g = check.bounded(name, check.positive(name, value))  # at most 1e12, as a scenario's: a gain of 1e308 overflows the law
    g = np.broadcast_to(g, (size,)) if g.ndim == 0 else g
    if g.shape != (size,):
        raise ValueError(f"{name}: expected one gain > 0 or {size}, got shape {g.shape}")
    return np.array(g, dtype=float)


@dataclass(frozen=True, eq=False)
class _Controller:
    """What the laws share: the model's terms, the input name and size, the law and its row of data."""

    input_name: str = field(init=False)
    size: int = field(init=False)
    design_model: object = field(init=False)

    def __repr__(self) -> str:
        shown = ", ".join(f"{f.name}={getattr(self, f.name)!r}" for f in fields(self) if f.init)
        if self.design_model is self.model:
            return f"{type(self).__name__}({shown})"
        return f"{type(self).__name__}({shown}; designed on its ideal-rolling counterpart {self.design_model!r})"

    def as_law(self):
        """(law, row): the function of :mod:`wmrdyn.control.laws` that the kernels call and this
        controller's row of data C (1-D), which the kernels take as one row of an array per robot."""
        return self._law, self._row

    @property
    def n_states(self) -> int:
        """The law's own states (0 but for :class:`VelocityPID`)."""
        return 0

    def as_compiled(self):
        """A ``numba.njit`` function ``f(t, pose, velocity[, z]) -> (size [+ n_states],)`` of this object's
        data (built once per object and compiled once per process: give the controller itself to
        ``simulate``, whose kernels are cached on disk)."""
        cached = self.__dict__.get("_compiled")
        if cached is None:
            from ..engine.protocol import numba

            law, C, n = self._law, np.array(self._row), self.size + self.n_states
            if self.n_states:

                @numba.njit
                def cached(t, pose, velocity, z):
                    out = np.empty(n)
                    law(t, pose, velocity, z, C, out)
                    return out

            else:

                @numba.njit
                def cached(t, pose, velocity):
                    out = np.empty(n)
                    law(t, pose, velocity, out[:0], C, out)
                    return out

            object.__setattr__(self, "_compiled", cached)
        return cached

    def _evaluate(self, t, pose, velocity, z) -> np.ndarray:
        t = check.finite("t", t)
        if t.ndim:
            raise ValueError(f"t: expected one time [s], got shape {t.shape}")
        arguments = {"pose": pose, "velocity": velocity, "z": z}
        sizes = {"pose": 3, "velocity": 3, "z": self.n_states}
        for name, value in arguments.items():
            arr = check.finite(name, value)
            if arr.shape != (sizes[name],):
                raise ValueError(f"{name}: expected shape ({sizes[name]},), got shape {arr.shape}")
            arguments[name] = arr
        out = np.empty(self.size + self.n_states)
        with np.errstate(all="ignore"):
            self._law(float(t), arguments["pose"], arguments["velocity"], arguments["z"], self._row, out)
        if not np.all(np.isfinite(out)):
            shown = ", ".join(f"{k} = {check._show(v)}" for k, v in arguments.items() if k != "z" or v.size)
            raise FloatingPointError(f"{type(self).__name__}: the law's output is not finite (inf or nan) at t = {float(t)!r}, {shown}")
        return out

    @property
    def initial_state(self) -> np.ndarray:
        """The law's states at t = 0, shape (n_states,) (what the engine starts them from)."""
        return np.zeros(self.n_states)

    def __call__(self, t, pose, velocity, z=None) -> np.ndarray:
        """The law in Python: the input [N m or N, N, N m] at time t [s], pose (x, y, psi) in I and xi in
        B, followed by z' where the law has states z (default ``initial_state``)."""
        return self._evaluate(t, pose, velocity, self.initial_state if z is None else z)

    def _design(self) -> None:
        """The model the law is designed on (:func:`ideal_rolling` of ``model``), as ``design_model``."""
        object.__setattr__(self, "design_model", ideal_rolling(self.model))

    def _terms(self, model):
        """The model's terms packed for the law's row (:func:`wmrdyn.control.laws.pack_terms`): D_w, Q, K
        and, on a robot with DC motors, what turns the wheel torques into the motors' commands."""
        D, Q, K, name = model_terms(model)
        if K.shape[0] not in (2, 3, 4):
            raise ValueError(f"model: a controller drives 2, 3 or 4 inputs, the model has {K.shape[0]}")
        object.__setattr__(self, "input_name", name)
        object.__setattr__(self, "size", K.shape[0])
        return laws.pack_terms(D, Q, K, motor_terms(model))

    def _set_law(self, law, *parts):
        row = np.concatenate([np.asarray(x, dtype=float).reshape(-1) for x in parts])
        object.__setattr__(self, "_law", law)
        object.__setattr__(self, "_row", check.frozen(row))


class _FollowsPath:
    """A law that drives B along its ``reference`` path: its tracking error is B's distance from the point."""

    def tracking_error(self, t, pose) -> np.ndarray:
        """The distance [m] of B from the reference point at times ``t`` [s] (shape (K,)), from the poses
        (x, y, psi) in I of shape (..., K, 3): shape (..., K).

        Parameters
        ----------
        t : array_like, shape (K,)
            Times [s].
        pose : array_like, shape (..., K, 3)
            The robot's (x [m], y [m], psi [rad]) in I at those times.
        """
        t = check.finite("t", t)
        if t.ndim > 1:
            raise ValueError(f"t: expected times of shape (K,), got shape {t.shape}")
        pose = check.vector("pose", pose, 3)
        if t.ndim == 1 and (pose.ndim < 2 or pose.shape[-2] != t.shape[0]):
            raise ValueError(
                f"pose: expected shape (..., {t.shape[0]}, 3), one pose at each of the {t.shape[0]} times of t, got shape {pose.shape}"
            )
        x, y = self.reference.at(t)[:2]
        return np.hypot(pose[..., 0] - x, pose[..., 1] - y)


@dataclass(frozen=True, eq=False, repr=False)
class ComputedTorque(_FollowsPath, _Controller):
    """Computed torque on the pose: xi_dot_d = J(psi)^T (eta_r'' + K_d e' + K_p e - J_dot xi), input = K (D_w xi_dot_d + n(xi)).

    Parameters
    ----------
    model : RigidBody or WheeledRobot
        The controller's model of one robot (it may differ from the plant's): a RigidBody (the output is
        tau [N, N, N m] in B) or a wheeled robot whose every velocity is admissible (mecanum, omni: the
        output is its wheel torques [N m]).
        On a tyre law: its ideal-rolling counterpart (:func:`ideal_rolling`, ``design_model``).
    reference : Reference
        The path of B's origin in I; the heading follows its tangent.
    kp, kd : float or array_like (3,)
        Gains of the error dynamics e'' + K_d e' + K_p e = 0 on (x, y, psi) [1/s^2, 1/s] (> 0).
    """

    model: object = None
    reference: Reference = None
    kp: object = 4.0
    kd: object = 4.0

    def __post_init__(self):
        self._design()
        if not isinstance(self.reference, Reference):
            raise TypeError(f"reference: expected a Line, Circle, FigureEight or TableReference, got {check._show(self.reference)}")
        object.__setattr__(self, "kp", _gains("kp", self.kp, 3))
        object.__setattr__(self, "kd", _gains("kd", self.kd, 3))
        terms = self._terms(self.design_model)
        if _mobility(self.design_model, "computed torque on the pose").shape[-1] != 3:
            raise ValueError("model: computed torque on the pose needs every velocity admissible (mecanum, omni, a RigidBody); "
                             "for a differential drive use wmrdyn.control.Tracking")  # fmt: skip
        self._set_law(laws.computed_torque, terms, self.kp, self.kd, laws.pack_reference(self.reference))


@dataclass(frozen=True, eq=False, repr=False)
class Tracking(_FollowsPath, _Controller):
    """Trajectory tracking for a differential drive with an offset centroid (Kanayama et al. 1990, with the
    velocity loop on the dynamics of Fierro and Lewis 1997).

    With the errors in B, e = (e_1, e_2) = R(psi)^T (p_r - p) and e_3 = psi_r - psi (wrapped), the
    kinematic law gives the velocities to follow,

        v_c = v_r cos e_3 + k_1 e_1,   omega_c = omega_r + v_r (k_2 e_2 + k_3 sin e_3)

    (v_r, omega_r the reference's speed and turn rate), and the dynamics are asked for
    xi_dot_d = (v_c' + k_v (v_c - u), 0, omega_c' + k_v (omega_c - r)), with v_c' and omega_c' the law's
    exact time derivatives along the robot's motion (e_1' = r e_2 - u + v_r cos e_3,
    e_2' = -r e_1 + v_r sin e_3, e_3' = omega_r - r): w = K (D_w xi_dot_d + n(xi)). On the exact model
    the velocity error decays as exp(-k_v t) and Kanayama's Lyapunov function makes the tracking error
    converge for any reference whose speed stays away from 0.

    Parameters
    ----------
    model : WheeledRobot
        The controller's model of the robot: fixed wheels whose admissible velocities are xi = (u, 0, r)
        (a differential drive, B on the axle), possibly with its centroid off the axle. On a tyre law:
        its ideal-rolling counterpart (:func:`ideal_rolling`, ``design_model``; a skid-steer's
        equivalent differential drive).
    reference : Reference
        The path of B's origin in I.
    k : array_like (3,)
        (k_1 [1/s], k_2 [1/m^2], k_3 [1/m]) of the kinematic law (> 0).
    kv : float
        The velocity loop's rate [1/s] (> 0).
    """

    model: object = None
    reference: Reference = None
    k: object = (2.0, 8.0, 4.0)
    kv: float = 10.0

    def __post_init__(self):
        self._design()
        if not isinstance(self.reference, Reference):
            raise TypeError(f"reference: expected a Line, Circle, FigureEight or TableReference, got {check._show(self.reference)}")
        if _command(self.design_model) == "tau":  # a body that drives no wheels
            raise TypeError(f"model: tracking takes a differential drive (a WheeledRobot), got {check._show(self.model)}")
        object.__setattr__(self, "k", _gains("k", self.k, 3))
        object.__setattr__(self, "kv", float(_gains("kv", self.kv, 1)[0]))
        _unicycle_mobility(self.design_model, "tracking")
        terms = self._terms(self.design_model)
        self._set_law(laws.tracking, terms, self.k, [self.kv], laws.pack_reference(self.reference))


def _unicycle_mobility(model, what: str) -> None:
    """A ValueError unless the admissible velocities of ``model`` are xi = (u, 0, r) (a differential drive, B on the axle)."""
    S = _mobility(model, what)
    if S.shape != (3, 2) or np.max(np.abs(S[1])) > 1e-12:
        raise ValueError(f"model: {what} needs the admissible velocities xi = (u, 0, r) of a differential drive "
                         f"(B on the axle), got a mobility matrix of shape {S.shape} with rows {np.round(S, 6).tolist()}")  # fmt: skip


@dataclass(frozen=True, eq=False, repr=False)
class PoseRegulation(_Controller):
    """Pose regulation of a differential drive to a goal pose (Aicardi et al. 1995), with the velocity
    loop on the dynamics as :class:`Tracking`'s.

    In polar coordinates about the goal (rho [m] its distance from B, alpha [rad] its bearing in B, and
    theta = alpha + psi - psi_g, wrapped, the same bearing in the goal's frame), the kinematic law

        u_c = gamma cos(alpha) rho,   omega_c = k alpha + gamma (cos alpha sin alpha / alpha)(alpha + h theta)

    makes V = (rho^2 + alpha^2 + h theta^2) / 2 fall as V' = -gamma cos^2(alpha) rho^2 - k alpha^2 on the
    kinematics, so that the robot reaches the goal's position and heading from anywhere but the goal
    itself (a smooth time-invariant feedback cannot, Brockett 1983: the polar coordinates are singular
    there). The dynamics are asked for xi_dot_d = (u_c' + k_v (u_c - u), 0, omega_c' + k_v (omega_c - r))
    with u_c' and omega_c' the law's exact time derivatives along the robot's motion (rho' = -u cos alpha,
    alpha' = -r + u sin(alpha) / rho, theta' = u sin(alpha) / rho): w = K (D_w xi_dot_d + n(xi)). On the
    exact model the velocity error decays as exp(-k_v t).

    Parameters
    ----------
    model : WheeledRobot
        The controller's model: fixed wheels whose admissible velocities are xi = (u, 0, r) (a
        differential drive, B on the axle), its centroid anywhere; on a tyre law its ideal-rolling
        counterpart (:func:`ideal_rolling`, ``design_model``).
    goal : array_like (3,)
        (x_g [m], y_g [m], psi_g [rad]) in I.
    gamma, k, h : float
        The kinematic law's gains [1/s, 1/s, -] (> 0; default 1, 3, 1).
    kv : float
        The velocity loop's rate [1/s] (> 0; default 10).
    """

    model: object = None
    goal: object = (0.0, 0.0, 0.0)
    gamma: float = 1.0
    k: float = 3.0
    h: float = 1.0
    kv: float = 10.0

    def __post_init__(self):
        self._design()
        goal = _point("goal", self.goal, 3, what="the pose (x, y, psi)")
        if _command(self.design_model) == "tau":
            raise TypeError(f"model: pose regulation takes a differential drive (a WheeledRobot), got {check._show(self.model)}")
        for name in ("gamma", "k", "h", "kv"):
            object.__setattr__(self, name, float(_gains(name, getattr(self, name), 1)[0]))
        _unicycle_mobility(self.design_model, "pose regulation")
        object.__setattr__(self, "goal", goal)
        terms = self._terms(self.design_model)
        self._set_law(laws.pose_regulation, terms, [self.gamma, self.k, self.h, self.kv], self.goal)


@dataclass(frozen=True, eq=False, repr=False)
class TurnInPlace(_Controller):
    """A turn in place to a heading, holding a position: a yaw-rate PI behind a heading P law, and a
    PD hold along the heading (a skid-steer or a differential drive).

    With e_psi = psi_g - psi (wrapped) the heading error, the yaw rate asked for is
    r_d = clip(k_psi e_psi, -max_rate, max_rate), and the generalized force in B

        f = (kx e_x - ku u, 0, kp (r_d - r) + ki z),   z' = r_d - r,

    e_x = (p_h - p) . (cos psi, sin psi) the held position's lead along the heading; the input is K f
    (the wheel torques, see the module). The integral z, the law's one state, finds the moment that a
    slipping robot's friction opposes to the turn, which the law does not know: on a
    :class:`~wmrdyn.SkidSteer` on a tyre law it is designed on the equivalent differential drive
    (:func:`ideal_rolling`) and turns the robot that slides.

    Parameters
    ----------
    model : WheeledRobot
        The controller's model: fixed wheels whose admissible velocities are xi = (u, 0, r) (a
        differential drive, B on the axle), or a skid-steer (through its equivalent drive).
    heading : float
        psi_g [rad].
    position : array_like (2,)
        (x_h, y_h) [m] in I, where B is held (default the origin).
    k_psi : float
        [1/s] (> 0; default 2).
    max_rate : float
        The largest |r_d| [rad/s] (> 0; default 1.5).
    kp : float
        [N m s/rad] (> 0; default 24).
    ki : float
        [N m/rad] (>= 0; default 120).
    kx, ku : float
        The hold's gains [N/m, N s/m] (>= 0; default 200 and 100).
    initial : float
        z at t = 0 [rad] (default 0).
    """

    model: object = None
    heading: float = 0.0
    position: object = (0.0, 0.0)
    k_psi: float = 2.0
    max_rate: float = 1.5
    kp: float = 24.0
    ki: float = 120.0
    kx: float = 200.0
    ku: float = 100.0
    initial: float = 0.0

    def __post_init__(self):
        self._design()
        if _command(self.design_model) == "tau":
            raise TypeError(f"model: a turn in place takes a wheeled robot, got {check._show(self.model)}")
        heading = _one_number("heading", check.bounded("heading", self.heading), what="one angle [rad]")
        position = _point("position", self.position, 2, what="(x, y)")
        for name in ("k_psi", "max_rate", "kp"):
            object.__setattr__(self, name, float(_gains(name, getattr(self, name), 1)[0]))
        for name in ("ki", "kx", "ku"):
            object.__setattr__(self, name, float(_nonnegative_gains(name, getattr(self, name), 1)[0]))
        z0 = _one_number("initial", self.initial, what="one value [rad]")
        object.__setattr__(self, "heading", heading)
        object.__setattr__(self, "position", position)
        object.__setattr__(self, "initial", z0)
        _unicycle_mobility(self.design_model, "a turn in place")
        terms = self._terms(self.design_model)
        gains = [self.k_psi, self.max_rate, self.kp, self.ki, self.kx, self.ku, self.heading]
        self._set_law(laws.turn_in_place, terms, gains, self.position)

    @property
    def n_states(self) -> int:
        """1: the integral of the yaw-rate error."""
        return 1

    @property
    def initial_state(self) -> np.ndarray:
        """The state at t = 0, shape (1,)."""
        return np.array([self.initial])


def _nonnegative_gains(name: str, value, size: int) -> np.ndarray:
    g = check.bounded(name, value)
    g = np.array(np.broadcast_to(g, (size,)) if g.ndim == 0 else g, dtype=float)
    if g.shape != (size,):
        raise ValueError(f"{name}: expected one gain >= 0 or {size}, got shape {g.shape}")
    if np.any(g < 0):
        raise ValueError(f"{name}: expected gains >= 0, got {g.tolist()}")
    return g


@dataclass(frozen=True, eq=False, repr=False)
class VelocityPID(_Controller):
    """A PID law on the body velocity (PI, PD or P with the gains left at 0), with its own states.

    With e = xi_r - xi, xi = (u, v, r) the body velocity in B and xi_r the reference, the law asks for the
    generalized force in B

        f = K_p e + K_i z_I + K_d omega_f (e - z_D)   [+ D_w xi_r' + n(xi) with ``feedforward``]

    with the integral z_I' = e and the derivative filter z_D' = omega_f (e - z_D): omega_f (e - z_D) is e'
    seen through a first-order low pass of bandwidth omega_f (the usual realizable derivative; it needs no
    acceleration, which a controller does not observe). The input is K f (see the module: tau = f for a
    RigidBody, the wheel torques whose generalized force matches f along the admissible motions for a
    WheeledRobot). z_I and z_D are the controller's states (``n_states`` of them: 3 for the integral if
    any K_i > 0, 3 for the filter if any K_d > 0), integrated by the engine with the robot's state, from
    ``initial`` (default 0: then the derivative term starts at K_d omega_f e(0), the "derivative kick"
    of a step in the reference; start z_D at the initial error to avoid it). They are recorded as the
    trajectory's ``extra["controller_state"]``, z_I first.

    Parameters
    ----------
    model : RigidBody or WheeledRobot
        The controller's model of one robot, for the map K (and the feedforward): a RigidBody (the
        output is tau [N, N, N m] in B) or a wheeled robot on fixed wheels (its wheel torques [N m]).
        On a tyre law: its ideal-rolling counterpart (:func:`ideal_rolling`, ``design_model``).
    reference : Reference or array_like (3,)
        The velocity to follow: a constant xi_r = (u_r [m/s], v_r [m/s], r_r [rad/s]) in B, or a reference
        path (:mod:`wmrdyn.control.references`), whose speed and turn rate give xi_r(t) = (|p_r'|, 0,
        psi_r') (the velocity of a robot on the path, heading along its tangent).
    kp : float or array_like (3,)
        Proportional gains on (e_u, e_v, e_r) [N s/m, N s/m, N m s/rad] (>= 0).
    ki : float or array_like (3,)
        Integral gains [N/m, N/m, N m/rad] (>= 0; 0 everywhere: no integral states).
    kd : float or array_like (3,)
        Derivative gains [N s^2/m, N s^2/m, N m s^2/rad] = [kg, kg, kg m^2] (>= 0; 0 everywhere: no filter states).
    derivative_bandwidth : float
        omega_f [rad/s], the derivative filter's bandwidth (> 0).
    feedforward : bool
        Add the model's D_w xi_r' + n(xi) (computed torque on the velocity), so that the PID acts on what
        the model leaves out.
    initial : array_like (n_states,), optional
        The states at t = 0: z_I [m, m, rad], then z_D [m/s, m/s, rad/s] (default 0), shared by every
        robot of a batch.
    """

    model: object = None
    reference: object = (0.0, 0.0, 0.0)
    kp: object = 1.0
    ki: object = 0.0
    kd: object = 0.0
    derivative_bandwidth: float = 50.0
    feedforward: bool = False
    initial: object = None

    def __post_init__(self):
        self._design()
        if isinstance(self.reference, Reference):
            xi_r = None
        else:
            xi_r = check.finite("reference", self.reference)
            if xi_r.shape != (3,):
                raise ValueError(
                    f"reference: expected a Reference or a constant body velocity (u, v, r) of shape (3,), got shape {xi_r.shape}"
                )
        object.__setattr__(self, "_velocity", xi_r)
        for name in ("kp", "ki", "kd"):
            object.__setattr__(self, name, _nonnegative_gains(name, getattr(self, name), 3))
        if not (np.any(self.kp > 0) or np.any(self.ki > 0) or np.any(self.kd > 0)):
            raise ValueError("kp, ki, kd: every gain is 0, the law would do nothing")
        wf = check.bounded_size("derivative_bandwidth", self.derivative_bandwidth, "rad/s")
        if wf.ndim != 0:
            raise ValueError(f"derivative_bandwidth: expected one number [rad/s], got shape {wf.shape}")
        wf = float(wf)
        object.__setattr__(self, "derivative_bandwidth", wf)
        if not isinstance(self.feedforward, (bool, np.bool_)):
            raise TypeError(f"feedforward: expected True or False, got {check._show(self.feedforward)}")
        terms = self._terms(self.design_model)
        xi_c = np.zeros(3) if xi_r is None else xi_r
        flags = [wf, float(self.feedforward), float(np.any(self.ki > 0)), float(np.any(self.kd > 0))]
        ref = laws.pack_reference(self.reference if xi_r is None else None)
        self._set_law(laws.velocity_pid, terms, self.kp, self.ki, self.kd, flags, xi_c, ref)
        z0 = np.zeros(self.n_states) if self.initial is None else check.finite("initial", self.initial)
        if z0.shape != (self.n_states,):
            raise ValueError(f"initial: expected the {self.n_states} states of the law, shape ({self.n_states},), got shape {z0.shape}")
        object.__setattr__(self, "initial", check.frozen(np.array(z0, dtype=float)))

    @property
    def initial_state(self) -> np.ndarray:
        """The states at t = 0, shape (n_states,) (what the engine starts them from)."""
        return self.initial

    @property
    def n_states(self) -> int:
        """The controller's own states: 3 integrals (if any K_i > 0), then 3 filter states (if any K_d > 0)."""
        return 3 * bool(np.any(self.ki > 0)) + 3 * bool(np.any(self.kd > 0))

    @property
    def integrating(self) -> bool:
        """Whether the law has an integral term (its first three states)."""
        return bool(np.any(self.ki > 0))

    def __call__(self, t, pose, velocity, z=None) -> np.ndarray:
        """The law in Python at time t [s], pose (x, y, psi) in I, xi in B and the controller's states z
        (default 0): the input [N m or N, N, N m], followed by z_dot where the law has states."""
        return self._evaluate(t, pose, velocity, np.zeros(self.n_states) if z is None else z)


_STEERING_INPUTS = {"steering_commands": False, "steering_rates": True}  # the input: whether it is a rate


def _one_number(name: str, value, *, what: str) -> float:
    """One finite number (``what``, for the message), or a ValueError naming ``name``."""
    x = check.finite(name, value)
    if x.ndim != 0:
        raise ValueError(f"{name}: expected {what}, got shape {x.shape}")
    return float(x)


def _point(name: str, value, size: int, *, what: str) -> np.ndarray:
    """A point or pose of exactly ``size`` finite entries, each at most 1e12 in magnitude (``what``, for
    the message), read-only; or a ValueError naming ``name``."""
    x = check.bounded(name, value)
    if x.shape != (size,):
        raise ValueError(f"{name}: expected {what} of shape ({size},), got shape {x.shape}")
    return check.frozen(np.array(x, dtype=float))


def _one_value(name: str, value, *, what: str) -> float:
    """One finite number > 0 (of ``what``, for the message), or a ValueError naming ``name``."""
    x = check.bounded(name, check.positive(name, value))
    if x.ndim != 0:
        raise ValueError(f"{name}: expected one {what}, got shape {x.shape} (a controller drives one robot: give each robot its own)")
    return float(x)


@dataclass(frozen=True, eq=False, repr=False)
class PurePursuit(_FollowsPath, _Controller):
    """Pure pursuit steering of a car-like robot toward the reference point ``lookahead_time`` ahead
    (Coulter 1992), for its steering input; hold its speed with :class:`SpeedPI`.

    With the target p_r(t + T) at (x_B, y_B) in B (the centre of the rear axle), the arc from B, tangent
    to the heading, through the target has the curvature kappa = 2 y_B / (x_B^2 + y_B^2), and the
    bicycle's steering angle on it is delta_d = atan(L kappa), clipped to +-``lock``. On a robot with a
    steering servo (input ``steering_commands`` [rad]) the law outputs delta_d; on one whose input is
    the steering rate (``steering_rates`` [rad/s]) it outputs k_delta (delta_d - delta_c), where delta_c, the
    angle the rates it has commanded add up to, is its one state (``initial_steering`` at t = 0: start it
    at the robot's own steering angle, 0 by default, and it follows that angle as the robot integrates
    the same rates). The law needs no model of the dynamics: it drives a robot on ideal rolling or on
    tyres alike (it does not see the slip).

    Parameters
    ----------
    model : WheeledRobot
        The robot (one), with one steering input (``steering_commands`` or ``steering_rates``), such as
        a :class:`~wmrdyn.CarLike`, whose B is the centre of its rear axle.
    reference : Reference
        The path of B's origin in I, in time (:mod:`wmrdyn.control.references`).
    lookahead_time : float
        T [s] (> 0): the target is the reference's point at t + T (T |p_r'| metres ahead along it).
    wheelbase : float, optional
        L [m] (> 0), from the rear axle to the front; default the model's ``wheelbase``.
    lock : float, optional
        The largest steering angle [rad] (> 0); default the servo's ``angle_limit`` where it has one, else none.
    steering_gain : float
        k_delta [1/s] (> 0), the rate loop's gain on a robot steered by its rate.
    initial_steering : float
        delta_c at t = 0 [rad] on a robot steered by its rate (default 0).
    """

    model: object = None
    reference: Reference = None
    lookahead_time: float = 0.5
    wheelbase: object = None
    lock: object = None
    steering_gain: float = 20.0
    initial_steering: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "design_model", self.model)
        if not isinstance(self.reference, Reference):
            raise TypeError(f"reference: expected a Line, Circle, FigureEight or TableReference, got {check._show(self.reference)}")
        inputs = describe(self.model).inputs
        steering = [(name, size) for name, size in inputs if name in _STEERING_INPUTS]
        if len(steering) != 1 or steering[0][1] != 1:
            raise TypeError(f"model: pure pursuit steers a robot with one steering input (steering_commands or steering_rates), "
                            f"{type(self.model).__name__} takes {[name for name, _ in inputs]}")  # fmt: skip
        name = steering[0][0]
        rates = _STEERING_INPUTS[name]
        object.__setattr__(self, "input_name", name)
        object.__setattr__(self, "size", 1)
        T = _one_value("lookahead_time", self.lookahead_time, what="time [s]")
        wheelbase = getattr(self.model, "wheelbase", None) if self.wheelbase is None else self.wheelbase
        if wheelbase is None:
            raise TypeError(f"wheelbase: {type(self.model).__name__} states no wheelbase; give it [m]")
        L = _one_value("wheelbase", wheelbase, what="length [m]")
        lock = self.lock
        if lock is None:
            servos = getattr(self.model, "servo", None) or ()
            limit = getattr(servos[0], "angle_limit", None) if servos else None
            lock = math.inf if limit is None else limit
        unlimited = isinstance(lock, (int, float, np.floating)) and float(lock) == math.inf
        lock = math.inf if unlimited else _one_value("lock", lock, what="angle [rad]")
        k = _one_value("steering_gain", self.steering_gain, what="gain [1/s]")
        z0 = _one_number("initial_steering", self.initial_steering, what="one angle [rad]")
        for field_name, value in (("lookahead_time", T), ("wheelbase", L), ("lock", lock), ("steering_gain", k)):
            object.__setattr__(self, field_name, value)
        object.__setattr__(self, "initial_steering", z0)
        self._set_law(laws.pure_pursuit, [L, T, lock, float(rates), k], laws.pack_reference(self.reference))

    @property
    def n_states(self) -> int:
        """1 (the commanded angle delta_c) on a robot steered by its rate, else 0."""
        return 1 if self.input_name == "steering_rates" else 0

    @property
    def initial_state(self) -> np.ndarray:
        """The state at t = 0, shape (n_states,)."""
        return np.full(self.n_states, self.initial_steering)


@dataclass(frozen=True, eq=False, repr=False)
class SpeedPI(_Controller):
    """A PI law on the forward speed u, the same output for every driven wheel: with a car-like robot's
    :class:`PurePursuit`, it holds the reference's speed along its path.

    The speed to hold is a constant ``speed``, or the speed of a ``reference`` |p_r'(t)| plus
    k_x e_x, with e_x = (p_r - p) . (cos psi, sin psi) the reference point's lead along the heading (so
    that the robot keeps pace with the point, not only with its speed). With e = v - u, each output is
    clip(kp e + ki z, -limit, limit), z' = e the integral (a state, only where ki > 0), which stops while
    the clip holds the output back (conditional integration, against wind-up).

    Parameters
    ----------
    model : WheeledRobot
        The robot (one): the law drives its first input, every entry alike (wheel torques [N m], or a
        motor's voltages [V] or duty where it has DC motors: the gains' units follow).
    reference : Reference or float
        The path to keep pace with, or a constant speed [m/s].
    kp : float
        [N m s/m] (> 0).
    ki : float
        [N m/m] (>= 0; 0: no integral state).
    position_gain : float
        k_x [1/s] (>= 0), on a reference's lead.
    limit : float, optional
        The output's limit (> 0; default none).
    initial : float
        z at t = 0 [m] (default 0).
    """

    model: object = None
    reference: object = 1.0
    kp: float = 1.0
    ki: float = 0.0
    position_gain: float = 1.0
    limit: object = None
    initial: float = 0.0

    def __post_init__(self):
        object.__setattr__(self, "design_model", self.model)
        inputs = describe(self.model).inputs
        name, size = inputs[0] if inputs else ("", 0)
        if name in ("", "tau"):
            raise TypeError(f"model: the speed PI drives a wheeled robot's wheels, {type(self.model).__name__} has none")
        object.__setattr__(self, "input_name", name)
        object.__setattr__(self, "size", int(size))
        kp = _one_value("kp", self.kp, what="gain")
        ki = float(_nonnegative_gains("ki", self.ki, 1)[0])
        kx = float(_nonnegative_gains("position_gain", self.position_gain, 1)[0])
        limit = math.inf if self.limit is None else _one_value("limit", self.limit, what="limit")
        if isinstance(self.reference, Reference):
            speed, ref = 0.0, laws.pack_reference(self.reference)
        else:
            v = check.bounded("reference", self.reference)
            speed, ref = _one_number("reference", v, what="a Reference or one speed [m/s]"), laws.pack_reference(None)
        z0 = _one_number("initial", self.initial, what="one value (the integral of the speed error [m])")
        for field_name, value in (("kp", kp), ("ki", ki), ("position_gain", kx), ("limit", limit), ("initial", z0)):
            object.__setattr__(self, field_name, value)
        self._set_law(laws.speed_pi, [float(size), kp, ki, kx, limit, speed], ref)

    @property
    def n_states(self) -> int:
        """1 (the integral of the speed error) where ki > 0, else 0."""
        return 1 if self.ki > 0.0 else 0

    @property
    def initial_state(self) -> np.ndarray:
        """The state at t = 0, shape (n_states,)."""
        return np.full(self.n_states, self.initial)
