"""A wheeled mobile robot: a chassis on wheels, the wheels' constraints, and the constrained dynamics.

Symbols: xi = (u, v, r) is the body velocity of B in B axes [m/s, m/s, rad/s]; s the steering states
[rad] and beta = beta(s) the steering angles of the steerable wheels (see :mod:`wmrdyn.wheeled.steering`);
phi_dot the wheel spin rates [rad/s]; ``wheel_torques`` (the lecture's input u, called w below so that
it is not confused with the surge u) the motor torques of the driven wheels about their axles [N m];
tau an optional further force on the body (F_x, F_y [N] along B, M_z [N m] about B).

Kinematics (rows from :mod:`wmrdyn.wheeled.wheels`):

    A(beta) xi = 0           no-slip rows of the fixed and steerable standard wheels
    phi_dot = H(beta) xi     rolling rows, one per wheel

Dynamics. The body is the composite of the chassis and the wheels (:attr:`WheeledRobot.body`, with
mass matrix D and velocity terms n(xi) of the lecture). Newton-Euler on each wheel's spin: the ground's
traction force f_i along the wheel's rolling (Swedish: roller) direction gives the body the generalized
force H^T (R f) (virtual power: f_i moves at R phi_dot_i = R h_i . xi), and the spin obeys
I_i phi_ddot_i = w_i - R_i f_i with R_i the effective radius (R cos gamma for a Swedish wheel). The
motor's reaction -w_i on the chassis acts about the horizontal axle: the ground's normal forces carry
it, and it has no planar part. With phi_ddot = H xi_dot + H_dot xi, eliminating R f:

    D_w xi_dot + n_w(xi) = B w + tau + A^T lambda,     A xi = 0
    D_w = D + H^T I_w H                     (the wheel spin inertias I_w = diag(I_i) added to D)
    n_w = n(xi) + H^T I_w H_dot xi,         H_dot = (dH/dbeta) beta_dot
    B = H_d^T                               (the rows of the driven wheels: tau = B w)

For fixed wheel geometry (no steering) H is constant, H_dot = 0, and the spin inertias add no velocity
terms. Nor do they for a centred steerable wheel on an admissible motion: its row h = e-row / R turns
with beta as dh/dbeta = a / R, a its no-slip row, so H_dot xi = (beta_dot / R) (a . xi) = 0 whenever
A xi = 0 (steering turns the wheel about its own contact point without changing its rolling speed).
The code keeps the general term (a wheel offset from its steering axis would need it).

The kinetic energy, body plus wheel spins, T = 1/2 xi^T D xi + 1/2 sum_i I_i phi_dot_i^2
= 1/2 xi^T D_w xi, obeys the power balance

    dT/dt = xi^T D_w xi_dot + xi^T H^T I_w H_dot xi = w . phi_dot_d + xi . tau + (A xi) . lambda,

and (A xi) . lambda = 0: the constraint forces do no work. lambda [N] are the lateral ground forces on
the fixed and steerable wheels, along their axles n. They follow from Gauss's principle (the KKT
system [[D_w, -A^T], [A, 0]] [xi_dot; lambda] = [f; -A_dot xi], f = B w + tau - n_w):

    a = D_w^-1 f,   lambda = (A D_w^-1 A^T)^+ (-A_dot xi - A a),   xi_dot = a + D_w^-1 A^T lambda

The pseudo-inverse gives the least-norm lambda where the rows are dependent (the two coaxial wheels
of a differential drive share one row: their lateral forces are statically indeterminate, and each
gets half).

Steering reaction. A steerable wheel's yaw inertia I_yaw,i (about its vertical steering axis through
its centre) turns in I at r + beta_dot_i, so its yaw momentum I_yaw,i (r + beta_dot_i) changes at
I_yaw,i (r_dot + beta_ddot_i). D_w counts I_yaw,i r_dot (the composite body's yaw inertia holds every
wheel's I_yaw); the rest is the steering actuator's reaction on the chassis, -I_yaw,i beta_ddot_i
about z, a term of n_w on the r equation:

    n_w += (0, 0, sum_i I_yaw,i beta_ddot_i),    beta_ddot = (dbeta/ds) s_ddot + (d2beta/ds2)[s_dot, s_dot]

(the second part is nonzero for an Ackermann linkage even at constant s_dot). The steering actuator of
wheel i takes the torque tau_steer,i = I_yaw,i (r_dot + beta_ddot_i) [N m] (the wheel's yaw equation;
the contact of a standard steerable wheel is on its steering axis, so the ground forces have no moment
about it). The kinetic energy then holds 1/2 I_yaw,i (r + beta_dot_i)^2 for each steerable wheel, and

    dT/dt = w . phi_dot_d + xi . tau + sum_i tau_steer,i beta_dot_i.

The spin inertia's axle yaws with beta: its spin momentum I_i phi_dot_i along the axle then turns
about z, which needs a torque about a horizontal axis only (gyroscopic, carried by the ground's normal
forces) and has no planar part: the planar model leaves it out, exactly.

Approximations, stated: castor wheels are massless; steering is kinematic (the steering states
follow the imposed steering rates, whatever torque it takes: the torques are reported, not limited).
"""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from .. import _validate as check
from ..model.body import RigidBody
from ._algebra import _GENERIC_STEERING, _RANK_TOL, _mtv, _mv, _rank, _Terms
from .motors import check_actuators
from .servo import check_servo
from .slip_dynamics import GRAVITY, check_ground, normal_loads
from .steering import IndependentSteering
from .wheels import CastorWheel, FixedWheel, SteerableWheel, SwedishWheel, _no_slip, _rolling

__all__ = ["WheeledRobot"]

_WHEEL_TYPES = (FixedWheel, SteerableWheel, CastorWheel, SwedishWheel)


class WheeledRobot:
    """A chassis on wheels: the constraints A xi = 0, the wheel rates phi_dot = H xi, and the dynamics.

    See the module docstring for the model and its derivation.

    Parameters
    ----------
    chassis : RigidBody
        The chassis alone: its mass [kg], its yaw inertia about its own centroid [kg m^2] and its
        centroid (x_bc, y_bc) [m] in B. Batched parameters give one robot per entry.
    wheels : sequence of FixedWheel, SteerableWheel, CastorWheel, SwedishWheel
        The wheels, in the order of :meth:`wheel_rates`; the driven ones, in the same order, take the
        wheel torques.
    linkage : IndependentSteering, AckermannSteering or None
        How the steering states set the steerable wheels' angles (default: one state per wheel).
    ground : tyre law, sequence of tyre laws or None
        None (the default): ideal rolling, every wheel obeys its rolling and no-slip constraints. A
        tyre law of :mod:`wmrdyn.wheeled.tyres` (``LinearTyre``, ``MagicFormula``, ``Coulomb``), or
        one per wheel but the castors in wheel order: the wheels slip, their spin rates are states,
        and the law's forces act at their contacts (:mod:`wmrdyn.wheeled.slip_dynamics`). Every
        wheel but the castors then needs a spin inertia > 0; castors carry load as frictionless
        supports. The methods of this class (``forward_dynamics``, ...) stay those of ideal rolling.
    gravity : float
        g [m/s^2] from 1e-12 to 1e12, for the normal loads on a tyre law (default 9.81).
    cg_height : float
        h [m] from 0 to 1e12: the composite centroid's height above the ground, for the longitudinal and lateral
        load transfer on a tyre law (default 0: static loads).
    coupled : sequence of sequences of int
        Groups of wheels (indices) geared together, spinning at one rate (a skid-steer's sides), on a
        tyre law only: each group is one spin state, driven by the motor of its one driven wheel (the
        others in it are not driven). Default: none.
    actuators : DCMotor, sequence of DCMotor or None
        The driven wheels' DC motors and gearboxes (:mod:`wmrdyn.wheeled.motors`): one for every driven
        wheel, or one per driven wheel in their order. With motors the robot's input is
        ``wheel_voltages`` [V] (or ``duty`` in [-1, 1], the motors' ``input``) instead of
        ``wheel_torques``, each rotor's N^2 J_r adds to its wheel's spin inertia, and the trajectory
        records the motors' currents, torques and powers. Motors with an inductance L > 0 add their
        currents to the state (initial value ``motor_currents`` [A], default 0). Every layout takes them,
        on ideal rolling and on a tyre law. None (the default): the wheel torques are the input.
    servo : SteeringServo, sequence of SteeringServo or None
        The steering servos (:mod:`wmrdyn.wheeled.servo`), one for every steering state or one per
        steering state: the input is then ``steering_commands`` [rad], the commanded steering states,
        which each state follows with a first-order lag (or a second-order servo, whose steering rates
        become states) and a rate limit, instead of ``steering_rates``. None (the default): the steering
        rates are the input.

    Attributes
    ----------
    chassis : RigidBody
        As given.
    wheels : tuple
        As given.
    linkage : IndependentSteering or AckermannSteering
        The steering linkage in use.
    ground : tyre law, tuple of tyre laws or None
        As given (a sequence becomes a tuple).
    gravity : float
        As given [m/s^2].
    cg_height : float
        As given [m].
    coupled : tuple of tuples of int
        As given.
    actuators : tuple of DCMotor or None
        One motor per driven wheel, or None.
    servo : tuple of SteeringServo or None
        One servo per steering state, or None.
    body : RigidBody
        The composite body: chassis plus the wheel masses at their centres (total mass, centroid,
        yaw inertia by the parallel-axis theorem, plus the wheels' yaw inertias); its D and n(xi).
    degree_of_mobility : int
        delta_m = 3 - rank A for generic steering angles: the dimension of the admissible velocities.
    degree_of_steerability : int
        delta_s: the number of steering states that independently move the constraints,
        min(rank of the steerable wheels' no-slip rows, number of steering states).

    Raises
    ------
    ValueError
        For a layout that cannot move: degree of mobility 0.
    """

    def __init__(
        self,
        chassis: RigidBody,
        wheels: Sequence,
        *,
        linkage=None,
        ground=None,
        gravity=GRAVITY,
        cg_height=0.0,
        coupled=(),
        actuators=None,
        servo=None,
    ):
        if not isinstance(chassis, RigidBody):
            raise TypeError(f"chassis: expected a RigidBody, got {type(chassis).__name__}")
        wheels = tuple(wheels)
        if not wheels:
            raise ValueError("wheels: expected at least one wheel, got none")
        for i, w in enumerate(wheels):
            if not isinstance(w, _WHEEL_TYPES):
                raise TypeError(f"wheels[{i}]: expected a FixedWheel, SteerableWheel, CastorWheel or SwedishWheel, got {type(w).__name__}")
        steerable = tuple(i for i, w in enumerate(wheels) if w.steerable)
        if linkage is None:
            linkage = IndependentSteering(len(steerable))
        if not all(hasattr(linkage, name) for name in ("size", "n_wheels", "angles", "jacobian")):
            raise TypeError(f"linkage: expected a steering linkage (size, n_wheels, angles, jacobian), got {check._show(linkage)}")
        if linkage.n_wheels != len(steerable):
            raise ValueError(f"linkage: it steers {linkage.n_wheels} wheels, but the robot has {len(steerable)} steerable wheels")

        set_ = object.__setattr__
        set_(self, "chassis", chassis)
        set_(self, "wheels", wheels)
        set_(self, "linkage", linkage)
        set_(self, "_steerable", steerable)
        set_(self, "_castors", tuple(i for i, w in enumerate(wheels) if w.is_castor))
        inertial = tuple(i for i, w in enumerate(wheels) if not w.is_castor)
        set_(self, "_inertial", inertial)
        set_(self, "_constrained", tuple(i for i, w in enumerate(wheels) if w.constrains_body))
        set_(self, "_driven", tuple(i for i, w in enumerate(wheels) if w.driven))
        set_(self, "_driven_rows", np.array([inertial.index(i) for i in self._driven], dtype=int))
        set_(self, "_spin", np.array([wheels[i].spin_inertia for i in inertial]))
        set_(self, "_yaw", np.array([wheels[i].yaw_inertia for i in steerable], dtype=float).reshape(len(steerable)))
        # which steering angle (column of beta) or castor angle turns each wheel: theta = alpha + E beta + C c
        E_all = np.zeros((len(wheels), len(steerable)))
        C_all = np.zeros((len(wheels), len(self._castors)))
        E_all[list(steerable), range(len(steerable))] = 1.0
        C_all[list(self._castors), range(len(self._castors))] = 1.0
        set_(self, "_E_all", E_all)
        set_(self, "_C_all", C_all)
        set_(self, "_E_H", E_all[list(inertial)])
        set_(self, "_E_A", E_all[list(self._constrained)])
        set_(self, "_steered", E_all.sum(axis=1))
        # every wheel's geometry as arrays, so that all rows come from one call of the row functions
        set_(self, "_X", np.array([w.x for w in wheels]))
        set_(self, "_Y", np.array([w.y for w in wheels]))
        set_(self, "_alpha", np.array([w.orientation for w in wheels]))
        set_(self, "_rate_offset", np.array([w._rate_offset for w in wheels]))
        set_(self, "_rate_scale", np.array([w._rate_scale for w in wheels]))
        _check_wheel_sizes(self)
        with np.errstate(all="ignore"):
            body = _composite_body(chassis, wheels)
        if body is None:
            raise ValueError(
                f"chassis, wheels: the composite body (chassis {chassis!r} plus the wheel masses at their centres) "
                "overflows float64; use smaller masses or distances"
            )
        set_(self, "body", body)
        set_(self, "actuators", check_actuators(self, actuators))
        if self.actuators is not None:  # each rotor's N^2 J_r spins with its wheel
            spin = self._spin.copy()
            for j, i in enumerate(self._driven):
                spin[inertial.index(i)] += self.actuators[j].reflected_inertia
            set_(self, "_spin", spin)
        set_(self, "servo", check_servo(self, servo))
        dm, ds = self._degrees()
        set_(self, "degree_of_mobility", dm)
        set_(self, "degree_of_steerability", ds)
        set_(self, "_fixed_terms", self._checked_terms() if linkage.size == 0 else None)
        g = check.bounded_size("gravity", gravity, "[m/s^2]")
        if g.ndim:
            raise ValueError(f"gravity: expected one number [m/s^2], got shape {g.shape}")
        set_(self, "gravity", float(g))
        h = check.bounded("cg_height", cg_height, "[m]")
        if h.ndim or h < 0:
            raise ValueError(f"cg_height: expected one number >= 0 [m], got {check._show(h)}")
        set_(self, "cg_height", float(h))
        set_(self, "ground", check_ground(self, ground))
        set_(self, "coupled", _coupled(self, coupled))
        if self.ground is not None:
            normal_loads(self)  # refuses, now rather than at the first run, a centroid the wheels cannot carry

    def __setattr__(self, name, value):
        raise AttributeError(f"{type(self).__name__} is immutable: cannot set {name!r}")

    # what the messages call a wheel's parameters: presets name them by their own arguments
    _wheel_names: tuple[str, ...] = ()  # e.g. ("left", "right")
    _field_names: dict = {}  # field -> argument name, "position" -> (name of |x|, name of |y|)
    # what the message says to do when the wheels cannot carry the centroid on a tyre law
    _support_advice = (
        "add a CastorWheel (on a tyre law it carries load as a frictionless support) or move the centroid onto the wheels' line"
    )

    def dynamics(self, coordinates=None, *, batch=True, constraint_forces=False):
        """This robot as a model of the engine (:mod:`wmrdyn.engine.protocol`): see :mod:`wmrdyn.wheeled.robot_dynamics`.

        Parameters
        ----------
        coordinates : {"body"} or None
            The robot integrates its pose and admissible body velocity (None: the same).
        batch : bool
            Whether the run is a batch; one robot (False) always records its constraint forces.
        constraint_forces : bool
            Record the constraint forces lambda [N] at the samples of a batch too.
        """
        from .robot_dynamics import robot_dynamics

        return robot_dynamics(self, coordinates, batch=batch, constraint_forces=constraint_forces)

    def _check_admissible(self, xi, s, *, per_robot: bool = False) -> None:
        """A ValueError naming ``velocity`` (and the robots) if xi is not admissible at steering s (see
        :func:`_check_admissible`)."""
        _check_admissible(self, xi, s, per_robot=per_robot)

    def _wheel_label(self, i: int) -> str:
        name = self._wheel_names[i] if i < len(self._wheel_names) else self.wheels[i].kind
        return f"wheel {i} ({name})"

    def _parameter(self, i: int, field: str, coordinate: int = 0) -> tuple[str, float]:
        """(the name of wheel i's ``field`` in messages, its value): a preset's own argument where it has one."""
        name = self._field_names.get(field)
        if isinstance(name, tuple):
            name = name[coordinate]
        if name is not None and hasattr(self, name):
            return name, getattr(self, name)
        wheel = self.wheels[i]
        value = wheel.position[coordinate] if field == "position" else getattr(wheel, field)
        return f"wheels[{i}].{field}" + ("" if field != "position" else f"[{coordinate}]"), value

    def _checked_terms(self, s=np.zeros(0)) -> _Terms:
        """:meth:`_compute_terms` at a steering state, refused if D_w, its inverse or W overflow."""
        with np.errstate(all="ignore"):
            try:
                T = self._compute_terms(s)
                ok = all(np.all(np.isfinite(a)) for a in (T.D, T.Dinv, T.W))
            except (np.linalg.LinAlgError, FloatingPointError):  # the chassis' own D overflows too
                ok = False
        if not ok:
            raise ValueError(
                f"chassis, wheels: the robot's mass matrix D_w = D + H^T I_w H (or its inverse) overflows float64 "
                f"for {self!r}; use masses, inertias and distances of ordinary sizes"
            )
        return T

    def __repr__(self) -> str:
        kinds = ", ".join(w.kind for w in self.wheels)
        return f"WheeledRobot(chassis={self.chassis!r}, wheels=[{kinds}], type={self.type}{self._ground_repr()})"

    def ideal_rolling(self) -> "WheeledRobot":
        """The robot's ideal-rolling counterpart: itself on ideal rolling (``ground=None``); on a tyre law
        the same chassis, wheels and linkage without its ground, whose wheels roll without slipping (the
        model a controller is designed on, :func:`wmrdyn.control.controllers.ideal_rolling`). A preset
        gives the same preset with the same arguments; a skid-steer its equivalent differential drive."""
        if self.ground is None:
            return self
        return WheeledRobot(
            self.chassis, self.wheels, linkage=self.linkage, gravity=self.gravity, actuators=self.actuators, servo=self.servo
        )

    def with_chassis(self, chassis: RigidBody) -> "WheeledRobot":
        """The same robot on another chassis: its wheels, linkage, ground, gravity, CG height, coupled
        wheels, motors and servo (the model protocol's ``with_chassis``, :mod:`wmrdyn.engine.protocol`:
        how :func:`wmrdyn.control.to_nlsys` follows changed parameters).

        Parameters
        ----------
        chassis : RigidBody
            The new chassis: mass [kg], yaw inertia about its centroid [kg m^2], centroid in B [m].
        """
        return WheeledRobot(chassis, self.wheels, linkage=self.linkage, ground=self.ground, gravity=self.gravity,
                            cg_height=self.cg_height, coupled=self.coupled, actuators=self.actuators, servo=self.servo)  # fmt: skip

    def _ground_repr(self) -> str:
        """``, ground=..., cg_height=...`` where the robot is on a tyre law (nothing on ideal rolling)."""
        ground = getattr(self, "ground", None)  # (a robot whose construction failed has none yet)
        motors = getattr(self, "actuators", None)
        if motors is None:
            motors_text = ""
        elif all(m is motors[0] for m in motors):
            motors_text = f", actuators={motors[0]!r}"
        else:
            motors_text = f", actuators=[{', '.join(map(repr, motors))}]"
        servos = getattr(self, "servo", None)
        if servos is not None:
            motors_text += f", servo={servos[0]!r}" if all(q is servos[0] for q in servos) else f", servo=[{', '.join(map(repr, servos))}]"
        if ground is None:
            return motors_text
        text = motors_text + (f", ground={ground!r}" if not isinstance(ground, tuple) else f", ground=[{', '.join(map(repr, ground))}]")
        h = np.asarray(getattr(self, "cg_height", 0.0), dtype=float)
        text += f", cg_height={h.item() if h.ndim == 0 else h.tolist()!r}" if np.any(h != 0) else ""
        g = getattr(self, "gravity", GRAVITY)
        return text + (f", gravity={g!r}" if g != GRAVITY else "")

    # -- the layout ----------------------------------------------------------------------------------

    @property
    def type(self) -> tuple[int, int]:
        """(degree_of_mobility, degree_of_steerability): Campion's type, (3,0), (2,0), (2,1), (1,1) or (1,2).

        A layout that only turns about a fixed point of the body is (1,0), outside Campion's five.
        """
        return (self.degree_of_mobility, self.degree_of_steerability)

    @property
    def n_wheels(self) -> int:
        """Number of wheels (the length of :meth:`wheel_rates`)."""
        return len(self.wheels)

    @property
    def n_inputs(self) -> int:
        """Number of wheel torques: the driven wheels, in wheel order."""
        return len(self._driven)

    @property
    def n_constraints(self) -> int:
        """Number of rows of A (one per fixed or steerable standard wheel) and of lambda."""
        return len(self._constrained)

    @property
    def steering_size(self) -> int:
        """k, the number of steering states (0 without steerable wheels)."""
        return self.linkage.size

    @property
    def n_castors(self) -> int:
        """Number of castor wheels, each with its own passive angle."""
        return len(self._castors)

    @property
    def driven_wheels(self) -> tuple[int, ...]:
        """Indices into :attr:`wheels` of the driven wheels, in the order of the wheel torques."""
        return self._driven

    @property
    def constrained_wheels(self) -> tuple[int, ...]:
        """Indices into :attr:`wheels` of the wheels whose no-slip rows make A, in row order."""
        return self._constrained

    def _degrees(self) -> tuple[int, int]:
        k = self.steering_size
        samples = [np.array([g + 0.37 * j for j in range(k)]) for g in _GENERIC_STEERING] if k else [np.zeros(0)]
        rank_A = max(_rank(self._rows(s)[2]) for s in samples)
        dm = 3 - rank_A
        steer_rows = [row for row, i in enumerate(self._constrained) if i in self._steerable]
        rank_s = max(_rank(self._rows(s)[2][steer_rows]) for s in samples) if steer_rows else 0
        ds = min(rank_s, k)
        if dm == 0:
            hint = " for any steering angles: steer the wheels through a linkage that keeps one centre of rotation" if k else ""
            raise ValueError(
                "wheels: this layout cannot move: the no-slip rows of its fixed and steerable wheels have rank 3, "
                f"so A xi = 0 leaves only xi = 0 (degree of mobility 0){hint}"
            )
        return dm, ds

    # -- states --------------------------------------------------------------------------------------

    def _steering(self, steering, name="steering") -> np.ndarray:
        k = self.steering_size
        if steering is None:
            return np.zeros(k)
        if k == 0:
            raise ValueError(f"{name}: this robot has no steerable wheels, got {check._show(steering)}")
        return check.vector(name, steering, k)

    def _castor(self, castor) -> np.ndarray:
        if castor is None:
            return np.zeros(self.n_castors)
        if self.n_castors == 0:
            raise ValueError(f"castor: this robot has no castor wheels, got {check._show(castor)}")
        return check.vector("castor", castor, self.n_castors)

    def _torques(self, wheel_torques) -> np.ndarray:
        if wheel_torques is None:
            return np.zeros(self.n_inputs)
        return check.vector("wheel_torques", wheel_torques, self.n_inputs)

    def steering_angles(self, steering=None) -> np.ndarray:
        """beta(s) [rad], shape (..., n_steerable): the angle of each steerable wheel, in wheel order.

        Parameters
        ----------
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        """
        return self.linkage.angles(self._steering(steering))

    # -- kinematics ----------------------------------------------------------------------------------

    def _rows(self, s: np.ndarray):
        """H (inertial wheels), dH/dbeta, A, dA/dbeta at steering states s (no validation).

        theta = alpha + beta per wheel; h = rolling(theta + offset) / scale, dh/dbeta = no_slip(theta) / R;
        a = no_slip(theta), da/dbeta = -rolling(theta) (the row functions of :mod:`wmrdyn.wheeled.wheels`).
        """
        beta = self.linkage.angles(s) if self.steering_size else np.zeros(np.shape(s)[:-1] + (0,))
        i_in, i_c = list(self._inertial), list(self._constrained)
        X, Y = self._X, self._Y
        theta = self._alpha[i_in] + beta @ self._E_H.T
        scale = self._rate_scale[i_in, None]
        H = _rolling(X[i_in], Y[i_in], theta + self._rate_offset[i_in]) / scale
        dH = _no_slip(X[i_in], Y[i_in], theta) * (self._steered[i_in, None] / scale)
        theta = self._alpha[i_c] + beta @ self._E_A.T
        A = _no_slip(X[i_c], Y[i_c], theta)
        dA = -_rolling(X[i_c], Y[i_c], theta) * self._steered[i_c, None]
        return H, dH, A, dA

    def _compute_terms(self, s: np.ndarray) -> _Terms:
        H, dH, A, dA = self._rows(s)
        # D_w = D + H^T I_w H
        D = self.body.inertia_matrix() + np.einsum("...ki,k,...kj->...ij", H, self._spin, H)
        Dinv = np.linalg.inv(D)
        if A.shape[-2]:
            W = np.linalg.pinv(A @ Dinv @ np.swapaxes(A, -1, -2), hermitian=True, rtol=_RANK_TOL)
        else:
            W = np.zeros(np.broadcast_shapes(A.shape[:-2], D.shape[:-2]) + (0, 0))
        return _Terms(H, dH, A, dA, D, Dinv, W)

    def _terms(self, s: np.ndarray) -> _Terms:
        return self._fixed_terms if self._fixed_terms is not None else self._compute_terms(s)

    def _beta_rates(self, s, s_dot):
        # beta_dot = (dbeta/ds) s_dot
        return _mv(self.linkage.jacobian(s), s_dot)

    def steering_angle_rates(self, steering, steering_rates) -> np.ndarray:
        """beta_dot [rad/s], shape (..., n_steerable): the steerable wheels' steering-angle rates,
        (d beta / d s) s_dot, at the steering states s [rad] and steering rates s_dot [rad/s], each of
        shape (..., steering_size) (e.g. ``extra["steering"]`` and ``extra["steering_rates"]`` of a
        trajectory). With the recorded ``steering_torques`` tau_steer [N m], sum(tau_steer * beta_dot)
        is the power [W] the steering actuators put in."""
        if not self.steering_size:
            raise ValueError(f"steering: this robot ({self!r}) has no steerable wheels")
        s = check.finite("steering", steering)
        s_dot = check.finite("steering_rates", steering_rates)
        for name, arr in (("steering", s), ("steering_rates", s_dot)):
            if arr.shape[-1:] != (self.steering_size,):
                raise ValueError(f"{name}: expected shape (..., {self.steering_size}), got {arr.shape}")
        return self._beta_rates(s, s_dot)

    def _beta_accels(self, s, s_dot, s_ddot=None):
        # beta_ddot = (dbeta/ds) s_ddot + (d2beta/ds2)[s_dot, s_dot]
        hessian = getattr(self.linkage, "hessian", None)
        if hessian is not None:
            out = np.einsum("...ijl,...j,...l->...i", hessian(s), s_dot, s_dot)
        else:  # a linkage of the user's without second derivatives: a central difference along s_dot
            e = 1e-5
            out = _mv(self.linkage.jacobian(s + e * s_dot) - self.linkage.jacobian(s - e * s_dot), s_dot) / (2 * e)
        if s_ddot is not None:
            out = out + _mv(self.linkage.jacobian(s), s_ddot)
        return out

    def _steering_torques(self, xi_dot, s, s_dot, s_ddot=None):
        # tau_steer,i = I_yaw,i (r_dot + beta_ddot_i)
        return self._yaw * (xi_dot[..., 2:3] + self._beta_accels(s, s_dot, s_ddot))

    def constraint_matrix(self, steering=None) -> np.ndarray:
        """A(beta), shape (..., n_constraints, 3): the no-slip rows, A xi = 0 for every admissible xi.

        Row j belongs to wheel ``constrained_wheels[j]``: [-sin theta, cos theta, x cos theta + y sin theta].

        Parameters
        ----------
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        """
        return self._rows(self._steering(steering))[2]

    def constraint_matrix_rate(self, steering=None, steering_rates=None) -> np.ndarray:
        """A_dot = (dA/dbeta) beta_dot, shape (..., n_constraints, 3) [1/s, m/s].

        Parameters
        ----------
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        steering_rates : array_like, shape (..., k), optional
            s_dot [rad/s] (default 0).
        """
        s = self._steering(steering)
        s_dot = self._steering(steering_rates, "steering_rates")
        dA = self._rows(s)[3]
        if not self.steering_size:
            return dA
        return dA * (self._beta_rates(s, s_dot) @ self._E_A.T)[..., None]

    def wheel_rate_matrix(self, steering=None, castor=None) -> np.ndarray:
        """H(beta), shape (..., n_wheels, 3): phi_dot = H xi, one row per wheel in wheel order [rad/m, rad/m, rad].

        Parameters
        ----------
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        castor : array_like, shape (..., n_castors), optional
            Castor angles [rad] from each castor's orientation (default 0).
        """
        s = self._steering(steering)
        c = self._castor(castor)
        beta = self.linkage.angles(s) if self.steering_size else np.zeros(s.shape[:-1] + (0,))
        theta = self._alpha + self._rate_offset + beta @ self._E_all.T + c @ self._C_all.T
        return _rolling(self._X, self._Y, theta) / self._rate_scale[:, None]

    @check.finite_result("xi", "steering", "castor")
    def wheel_rates(self, xi, steering=None, castor=None) -> np.ndarray:
        """phi_dot = H(beta) xi [rad/s], shape (..., n_wheels), positive when a wheel rolls along its e.

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        castor : array_like, shape (..., n_castors), optional
            Castor angles [rad] (default 0).
        """
        xi = check.vector("xi", xi, 3)
        return self._rates(xi, steering, castor)

    def _rates(self, xi, steering=None, castor=None) -> np.ndarray:
        return _mv(self.wheel_rate_matrix(steering, castor), xi)

    def castor_rates(self, xi, castor=None) -> np.ndarray:
        """The castors' own steering rates beta_dot = c(beta) . xi [rad/s], shape (..., n_castors).

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        castor : array_like, shape (..., n_castors), optional
            Castor angles [rad] (default 0).
        """
        xi = check.vector("xi", xi, 3)
        return self._castor_rates(xi, self._castor(castor))

    def _castor_rates(self, xi, c):
        out = [np.sum(self.wheels[i].steering_rate_row(c[..., j]) * xi, axis=-1) for j, i in enumerate(self._castors)]
        if not out:
            return np.zeros(np.broadcast_shapes(xi.shape[:-1], c.shape[:-1]) + (0,))
        return np.stack(np.broadcast_arrays(*out), axis=-1)

    def input_matrix(self, steering=None) -> np.ndarray:
        """B = H_d^T, shape (..., 3, n_inputs): tau = B w maps the wheel torques [N m] to (F_x, F_y, M_z) in B.

        Column j is the wheel-rate row of the j-th driven wheel: its torque w_j at rate phi_dot_j
        delivers the power w_j phi_dot_j = (B w) . xi.

        Parameters
        ----------
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        """
        H = self._rows(self._steering(steering))[0]
        return np.swapaxes(H[..., self._driven_rows, :], -1, -2)

    def mobility_matrix(self, steering=None) -> np.ndarray:
        """Sigma(beta), shape (..., 3, degree_of_mobility): orthonormal columns spanning the admissible xi.

        Every admissible velocity is xi = Sigma eta_m (Campion's mobility matrix, here orthonormal).

        Parameters
        ----------
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        """
        A = self.constraint_matrix(steering)
        return self._mobility(A)

    def _mobility(self, A):
        dm = self.degree_of_mobility
        if A.shape[-2] == 0:
            return np.broadcast_to(np.eye(3), A.shape[:-2] + (3, 3)).copy()
        _, _, Vt = np.linalg.svd(A, full_matrices=True)
        return np.swapaxes(Vt[..., 3 - dm :, :], -1, -2)

    # -- dynamics ------------------------------------------------------------------------------------

    @check.finite_result("steering")
    def inertia_matrix(self, steering=None) -> np.ndarray:
        """D_w = D + H^T I_w H, shape (..., 3, 3): the body's D plus the wheel spin inertias.

        Parameters
        ----------
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        """
        return self._terms(self._steering(steering)).D

    @check.finite_result("xi", "steering", "steering_rates")
    def nonlinear_forces(self, xi, steering=None, steering_rates=None) -> np.ndarray:
        """n_w = n(xi) + H^T I_w H_dot xi + the steering reaction, shape (..., 3) [N, N, N m].

        H_dot = 0 without steering. The steering reaction (0, 0, sum_i I_yaw,i beta_ddot_i) here holds
        the velocity part beta''(s)[s_dot, s_dot] only (s_ddot = 0; :meth:`forward_dynamics` takes s_ddot).

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        steering_rates : array_like, shape (..., k), optional
            s_dot [rad/s] (default 0).
        """
        xi = check.vector("xi", xi, 3)
        s = self._steering(steering)
        s_dot = self._steering(steering_rates, "steering_rates")
        return self._n_w(xi, s, s_dot, self._terms(s))

    def _n_w(self, xi, s, s_dot, T: _Terms, s_ddot=None):
        n = self.body._n(xi)
        if self.steering_size and np.any(self._spin):
            # H_dot = (dH/dbeta) beta_dot, row by row
            Hdot = T.dH * (self._beta_rates(s, s_dot) @ self._E_H.T)[..., None]
            n = n + _mtv(T.H, self._spin * _mv(Hdot, xi))
        if self.steering_size and np.any(self._yaw):
            # the steering reaction: n_w,r += sum_i I_yaw,i beta_ddot_i
            react = np.sum(self._yaw * self._beta_accels(s, s_dot, s_ddot), axis=-1)
            n = n + np.stack([np.zeros_like(react), np.zeros_like(react), react], axis=-1)
        return n

    def _accelerations(self, xi, w, s, s_dot, tau=None, s_ddot=None, terms=None):
        """(xi_dot, lambda) without validation; the core of forward_dynamics and constraint_forces
        (``terms``: those of ``_terms(s)``, where the caller has them already)."""
        T = self._terms(s) if terms is None else terms
        # f = B w + tau - n_w
        f = _mtv(T.H[..., self._driven_rows, :], w) - self._n_w(xi, s, s_dot, T, s_ddot)
        if tau is not None:
            f = f + tau
        a = _mv(T.Dinv, f)
        if not self.n_constraints:
            return a, np.zeros(a.shape[:-1] + (0,))
        # lambda = (A D_w^-1 A^T)^+ (-A_dot xi - A a);  xi_dot = a + D_w^-1 A^T lambda
        b = -_mv(T.A, a)
        if self.steering_size:
            Adot = T.dA * (self._beta_rates(s, s_dot) @ self._E_A.T)[..., None]
            b = b - _mv(Adot, xi)
        lam = _mv(T.W, b)
        return a + _mv(T.Dinv, _mtv(T.A, lam)), lam

    def _check_state(self, xi, wheel_torques, steering, steering_rates, tau, steering_accelerations=None):
        xi = check.vector("xi", xi, 3)
        w = self._torques(wheel_torques)
        s = self._steering(steering)
        s_dot = self._steering(steering_rates, "steering_rates")
        tau = None if tau is None else check.vector("tau", tau, 3)
        s_ddot = None if steering_accelerations is None else self._steering(steering_accelerations, "steering_accelerations")
        return xi, w, s, s_dot, tau, s_ddot

    @check.finite_result("xi", "wheel_torques", "steering", "steering_rates", "tau", "steering_accelerations")
    def forward_dynamics(
        self, xi, wheel_torques=None, *, steering=None, steering_rates=None, tau=None, steering_accelerations=None
    ) -> np.ndarray:
        """xi_dot [m/s^2, m/s^2, rad/s^2], shape (...,3): the admissible acceleration under the wheel torques.

        Solves D_w xi_dot + n_w(xi) = B w + tau + A^T lambda with A xi_dot + A_dot xi = 0. ``xi`` should
        be admissible (A xi = 0); the result keeps it so.

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        wheel_torques : array_like, shape (..., n_inputs), optional
            Torques w [N m] of the driven wheels about their axles, positive driving along e (default 0).
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        steering_rates : array_like, shape (..., k), optional
            s_dot [rad/s] (default 0).
        tau : array_like, shape (..., 3), optional
            A further force on the body: F_x, F_y [N] along B, M_z [N m] about B (default 0).
        steering_accelerations : array_like, shape (..., k), optional
            s_ddot [rad/s^2], the rate of the steering input (default 0); with ``steering_rates`` it
            sets the steerable wheels' beta_ddot and so the steering reaction.
        """
        return self._accelerations(*self._check_state(xi, wheel_torques, steering, steering_rates, tau, steering_accelerations))[0]

    @check.finite_result("xi", "wheel_torques", "steering", "steering_rates", "tau", "steering_accelerations")
    def constraint_forces(
        self, xi, wheel_torques=None, *, steering=None, steering_rates=None, tau=None, steering_accelerations=None
    ) -> np.ndarray:
        """lambda [N], shape (..., n_constraints): the lateral ground forces that hold A xi = 0.

        lambda_j acts on wheel ``constrained_wheels[j]`` along its axle n (to the wheel's left). Their
        generalized force on the body is A^T lambda; they do no work, (A xi) . lambda = 0. Where the
        rows of A are dependent the split is the least-norm one. Parameters as :meth:`forward_dynamics`.

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        wheel_torques : array_like, shape (..., n_inputs), optional
            Torques of the driven wheels [N m] (default 0).
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        steering_rates : array_like, shape (..., k), optional
            s_dot [rad/s] (default 0).
        tau : array_like, shape (..., 3), optional
            A further force on the body (F_x, F_y [N], M_z [N m]) in B (default 0).
        steering_accelerations : array_like, shape (..., k), optional
            s_ddot [rad/s^2], the rate of the steering input (default 0); with ``steering_rates`` it
            sets the steerable wheels' beta_ddot and so the steering reaction.
        """
        return self._accelerations(*self._check_state(xi, wheel_torques, steering, steering_rates, tau, steering_accelerations))[1]

    @check.finite_result("xi", "xi_dot", "steering", "steering_rates", "tau", "steering_accelerations")
    def inverse_dynamics(self, xi, xi_dot, *, steering=None, steering_rates=None, tau=None, steering_accelerations=None) -> np.ndarray:
        """The wheel torques w [N m], shape (..., n_inputs), that produce an admissible acceleration xi_dot.

        Projects D_w xi_dot + n_w - tau = B w + A^T lambda onto the admissible directions Sigma:
        Sigma^T B w = Sigma^T (D_w xi_dot + n_w - tau), solved by the pseudo-inverse: the least-norm
        torques where the robot has more actuators than its degree of mobility (mecanum, car-like),
        the least-squares ones where it has fewer. The part of xi_dot that breaks the constraints
        is carried by the constraint forces and ignored.

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        xi_dot : array_like, shape (..., 3)
            Commanded acceleration (u_dot, v_dot [m/s^2], r_dot [rad/s^2]), B-frame components.
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        steering_rates : array_like, shape (..., k), optional
            s_dot [rad/s] (default 0).
        tau : array_like, shape (..., 3), optional
            A further force on the body (F_x, F_y [N], M_z [N m]) in B (default 0).
        steering_accelerations : array_like, shape (..., k), optional
            s_ddot [rad/s^2], the rate of the steering input (default 0); with ``steering_rates`` it
            sets the steerable wheels' beta_ddot and so the steering reaction.
        """
        xi, _, s, s_dot, tau, s_ddot = self._check_state(xi, None, steering, steering_rates, tau, steering_accelerations)
        xi_dot = check.vector("xi_dot", xi_dot, 3)
        T = self._terms(s)
        g = _mv(T.D, xi_dot) + self._n_w(xi, s, s_dot, T, s_ddot)
        if tau is not None:
            g = g - tau
        S = self._mobility(T.A)
        St = np.swapaxes(S, -1, -2)
        SB = St @ np.swapaxes(T.H[..., self._driven_rows, :], -1, -2)
        return _mv(np.linalg.pinv(SB, rtol=_RANK_TOL), _mv(St, g))

    @check.finite_result("xi", "steering", "steering_rates")
    def kinetic_energy(self, xi, steering=None, steering_rates=None) -> np.ndarray:
        """T [J], shape (...): the body's, the wheel spins' and the steered wheels' yaw kinetic energy.

        T = 1/2 xi^T D_w xi + sum_i I_yaw,i (r beta_dot_i + 1/2 beta_dot_i^2): each steerable wheel's
        yaw inertia turns at r + beta_dot_i in I (D_w counts its 1/2 I_yaw,i r^2).

        Parameters
        ----------
        xi : array_like, shape (..., 3)
            Body velocity (u [m/s], v [m/s], r [rad/s]) in B.
        steering : array_like, shape (..., k), optional
            Steering states s [rad] (default 0).
        steering_rates : array_like, shape (..., k), optional
            s_dot [rad/s] (default 0).
        """
        xi = check.vector("xi", xi, 3)
        s_dot = None if steering_rates is None else self._steering(steering_rates, "steering_rates")
        return self._energy(xi, steering, s_dot)

    def _energy(self, xi, steering=None, s_dot=None, terms=None) -> np.ndarray:
        # T = 1/2 xi^T D_w xi + sum_i I_yaw,i (r beta_dot_i + 1/2 beta_dot_i^2)
        s = self._steering(steering)
        D = (self._terms(s) if terms is None else terms).D
        T = 0.5 * np.sum(xi * _mv(D, xi), axis=-1)
        if s_dot is not None and self.steering_size and np.any(self._yaw):
            b = self._beta_rates(s, s_dot)
            T = T + np.sum(self._yaw * (xi[..., 2:3] * b + 0.5 * b * b), axis=-1)
        return T

    # -- drawing -------------------------------------------------------------------------------------

    def footprint(self, steering=None, castor=None):
        """The robot's outline in B for drawing (:class:`~wmrdyn.engine.protocol.Footprint`).

        The chassis is the box around the wheels, B and C (kept from collapsing to a line: each side
        at least 0.6 times the other); each wheel a rectangle 2R long and R/2 wide along its rolling
        direction, at its steering or castor angle; a castor's trailing arm from its pivot to its
        contact; a Swedish wheel's roller axis.

        Parameters
        ----------
        steering : array_like, shape (k,), optional
            Steering states s [rad] (default 0).
        castor : array_like, shape (n_castors,), optional
            Castor angles [rad], from each castor's orientation (default 0).

        Returns
        -------
        Footprint
            Points (x, y) [m] in B.
        """
        from ..engine.protocol import Footprint

        if self.body.batch_shape != ():
            raise ValueError(
                f"footprint: expected one robot, got a batch of shape {self.body.batch_shape}; draw each robot with a model of its own"
            )
        beta = self.steering_angles(steering)
        c = self._castor(castor)

        def box(centre, theta, length, width):
            e = np.array([np.cos(theta), np.sin(theta)])
            n = np.array([-e[1], e[0]])
            half = [0.5 * length * e + 0.5 * width * n, -0.5 * length * e + 0.5 * width * n]
            return np.array([centre + half[0], centre + half[1], centre - half[0], centre - half[1]])

        centroid = np.broadcast_to(self.body.centroid, (2,)).astype(float)
        centres = np.array([w.position for w in self.wheels] + [(0.0, 0.0), tuple(centroid)])
        pad = max(w.radius for w in self.wheels)
        lo, hi = centres.min(axis=0) - pad, centres.max(axis=0) + pad
        size = hi - lo
        for j in (0, 1):  # keep the outline from collapsing to a line (a differential drive's axle)
            need = 0.6 * size[1 - j] - size[j]
            if need > 0:
                lo[j] -= need / 2
                hi[j] += need / 2
        outline = np.array([[lo[0], lo[1]], [hi[0], lo[1]], [hi[0], hi[1]], [lo[0], hi[1]]])
        solids, lines, marks = [], [], []
        for i, w in enumerate(self.wheels):
            p = np.array(w.position, dtype=float)
            if w.steerable:
                theta = w.orientation + beta[self._steerable.index(i)]
            elif w.is_castor:
                theta = w.orientation + c[self._castors.index(i)]
            else:
                theta = w.orientation
            if w.is_castor:
                contact = p - w.offset * np.array([np.cos(theta), np.sin(theta)])
                lines.append(np.array([p, contact]))
                p = contact
            solids.append(box(p, theta, 2 * w.radius, 0.5 * w.radius))
            if isinstance(w, SwedishWheel):
                g = theta + w.roller_angle
                d = 0.8 * w.radius * np.array([np.cos(g), np.sin(g)])
                marks.append(np.array([p - d, p + d]))
        return Footprint(outline=outline, solids=tuple(solids), lines=tuple(lines), marks=tuple(marks), centroid=centroid)

    def draw_footprint(self, ax, pose, steering=None, castor=None, *, color="0.25"):
        """Draw the chassis outline and the wheels at ``pose`` on matplotlib axes ``ax`` (in I, metres).

        The shapes are those of :meth:`footprint`: the chassis is the box around the wheels; each wheel
        a rectangle 2R long along its rolling direction, a Swedish wheel with a line along its roller
        axis, a castor with its trailing arm.

        Parameters
        ----------
        ax : matplotlib.axes.Axes
            Where to draw (the inertial x-y plane).
        pose : array_like, shape (3,)
            eta = (x [m], y [m], psi [rad]) of B in I.
        steering : array_like, shape (k,), optional
            Steering states s [rad] (default 0).
        castor : array_like, shape (n_castors,), optional
            Castor angles [rad] (default 0).
        color : matplotlib color
            Colour of the outline and the wheels.

        Returns
        -------
        list of matplotlib artists
        """
        from matplotlib.patches import Polygon

        eta = check.vector("pose", pose, 3)
        if eta.shape != (3,):
            raise ValueError(f"pose: expected shape (3,), got {eta.shape}")
        shape = self.footprint(steering, castor)
        x0, y0, psi = eta
        cp, sp = np.cos(psi), np.sin(psi)

        def world(points):
            points = np.atleast_2d(points)
            return np.column_stack([x0 + cp * points[:, 0] - sp * points[:, 1], y0 + sp * points[:, 0] + cp * points[:, 1]])

        artists = [ax.add_patch(Polygon(world(shape.outline), closed=True, fill=False, ec=color, lw=1.0))]
        for arm in shape.lines:
            artists.extend(ax.plot(*world(arm).T, color=color, lw=1.0))
        for wheel in shape.solids:
            artists.append(ax.add_patch(Polygon(world(wheel), closed=True, fc=color, ec=color, alpha=0.8)))
        for roller in shape.marks:
            artists.extend(ax.plot(*world(roller).T, color="w", lw=1.0))
        artists.extend(ax.plot(*world(shape.centroid).T, "o", ms=4, mfc="none", color=color))
        return artists

    # -- the report ----------------------------------------------------------------------------------

    def describe(self) -> str:
        """A text report of the robot, one fact a line (what ``wmrdyn inspect`` prints).

        Its type (degree of mobility and steerability); each wheel's kind, position (x, y) [m] in B,
        rolling direction alpha [deg] from x_B, radius [m], mass [kg], spin inertia about the axle and
        yaw inertia about the vertical diameter [kg m^2] and whether it is driven; the castors (their
        offsets [m]); the chassis and the composite body (chassis plus wheels): mass [kg], centroid [m]
        in B, yaw inertia about the centroid [kg m^2]. A robot read from a file (:class:`wmrdyn.io.urdf_robot.UrdfRobot`)
        adds its source, its supports and what it did not model as the file has it.

        Returns
        -------
        str
            The report, lines ending in newlines.
        """
        dm, ds = self.type
        what = {(3, 0): "omnidirectional", (2, 0): "like a differential drive", (2, 1): "one steering state, turning about any point",
                (1, 1): "like a car", (1, 2): "two steering states"}.get((dm, ds), "one admissible motion and no steering")  # fmt: skip
        lines = [f"robot:    {type(self).__name__}, type ({dm}, {ds}): degree of mobility {dm}, degree of steerability {ds} ({what})"]
        lines += self._describe_head()
        ground = "ideal rolling" if self.ground is None else repr(self.ground)
        lines.append(f"ground:   {ground}")
        lines.append(f"wheels:   {self.n_wheels} ({self.n_inputs} driven, {self.n_constraints} rows of A, {self.n_castors} castors)")
        for i, w in enumerate(self.wheels):
            text = f"  {self._wheel_label(i)}: {w.kind} at {_fmt(w.position)} m, rolling direction {math.degrees(w.orientation):.6g} deg, radius {w.radius:.6g} m"
            if w.is_castor:
                text += f", offset {w.offset:.6g} m (massless: a castor's mass is the chassis')"
            else:
                if w.kind == "swedish":
                    text += f", roller angle {math.degrees(w.roller_angle):.6g} deg"
                text += (f", mass {w.mass:.6g} kg, spin inertia {w.spin_inertia:.6g} kg m^2, yaw inertia {w.yaw_inertia:.6g} kg m^2, "
                         f"{'driven' if w.driven else 'not driven'}")  # fmt: skip
            lines.append(text)
        for j, motor in enumerate(self.actuators or ()):
            lines.append(
                f"  motor of {self._wheel_label(self._driven[j])}: {motor!r}, stall torque {_fmt(np.ravel(motor.stall_torque))} N m and "
                f"no-load speed {_fmt(np.ravel(motor.no_load_speed))} rad/s at the wheel, rotor inertia at the wheel {motor.reflected_inertia:.6g} kg m^2"
            )
        for label, body in (("chassis", self.chassis), ("composite", self.body)):
            m, I, P = (np.asarray(getattr(body, name)) for name in ("mass", "inertia", "centroid"))
            if m.ndim == 0:
                lines.append(
                    f"{label + ':':<9} mass {float(m):.6g} kg, centroid {_fmt(P)} m in B, yaw inertia {float(I):.6g} kg m^2 about the centroid"
                )
            else:
                lines.append(
                    f"{label + ':':<9} a batch of {m.size} robots: mass {m.tolist()} kg, centroid {P.tolist()} m, yaw inertia {I.tolist()} kg m^2"
                )
        lines += self._describe_tail()
        return "\n".join(lines) + "\n"

    def _describe_head(self) -> list[str]:
        """Lines of :meth:`describe` after the type (a subclass's own)."""
        return []

    def _describe_tail(self) -> list[str]:
        """Lines of :meth:`describe` at its end (a subclass's own)."""
        return []

    def support_polygon(self) -> np.ndarray:
        """The convex hull of the wheels' ground contacts (x, y) [m] in B, counter-clockwise.

        A wheel touches the ground below its centre; a castor's contact trails its pivot by
        ``offset`` and is taken at castor angle 0 (its contact at the start of a simulation), so the
        polygon does not follow the castors' swing. The robot stands on this polygon: with its centre
        of mass (``body.centroid``) outside, it would tip over, which the planar model cannot show.

        Returns
        -------
        ndarray, shape (k, 2)
            The hull's vertices, counter-clockwise, no point repeated: k >= 3 for a polygon; k = 2
            (the end points of a segment) when all contacts lie on one line, as a differential
            drive's two wheels do; k = 1 for a single contact.
        """
        points = []
        for w in self.wheels:
            x, y = w.position
            if w.is_castor:
                x, y = x - w.offset * np.cos(w.orientation), y - w.offset * np.sin(w.orientation)
            points.append((float(x), float(y)))
        points = sorted(set(points))
        if len(points) <= 2:
            return np.array(points, dtype=float).reshape(-1, 2)

        def cross(o, a, b):
            return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])

        # Andrew's monotone chain; collinear points are dropped
        lower, upper = [], []
        for p in points:
            while len(lower) >= 2 and cross(lower[-2], lower[-1], p) <= 0:
                lower.pop()
            lower.append(p)
        for p in reversed(points):
            while len(upper) >= 2 and cross(upper[-2], upper[-1], p) <= 0:
                upper.pop()
            upper.append(p)
        hull = lower[:-1] + upper[:-1]
        return np.array(hull if len(hull) >= 2 else points[:1], dtype=float)


_ADMISSIBLE_TOL = 1e-9  # |A xi| allowed, relative to max(1, |xi|)
_HEADROOM = 6.0  # log2 of the margin kept below the float64 range, for the sums over wheels


def _check_wheel_sizes(robot: WheeledRobot) -> None:
    """Refuse wheels whose derived quantities overflow float64, naming the parameter that makes them.

    For every wheel, with d = |x| + |y| + 2 R its reach from B and R_e its effective radius (R cos gamma
    for a Swedish wheel): d^2 (the robot's outline, the parallel-axis terms), m_w d^2 (its yaw inertia
    about B), (1 + d) / R_e (its wheel-rate row h), spin_inertia ((1 + d) / R_e)^2 (its share of
    D_w = D + H^T I_w H) and, for a castor, (1 + d) / offset. Each must stay :data:`_HEADROOM` bits
    below the float64 range. The blame goes to the factor with the largest share of the product's
    exponent (for a position: the larger of its coordinates).
    """

    def log2(x: float) -> float:
        return np.log2(x) if x > 0 else -np.inf

    for i, w in enumerate(robot.wheels):
        x, y = abs(w.position[0]), abs(w.position[1])
        xy = 0 if x >= y else 1  # the coordinate a position's blame goes to
        d = log2(x + y + 2.0 * w.radius)
        near = log2(1.0 + x + y + 2.0 * w.radius)
        # the part of d that dominates: the position or the radius (d is at most twice the larger)
        lever = ("position", xy) if x + y >= 2.0 * w.radius else ("radius", 0)
        small = -log2(w._rate_scale)
        checks = [  # (what, [(field, coordinate, share of log2 of the product, "large" or "small")])
            ("the robot's outline (|x| + |y| + 2 R)^2", [(*lever, 2 * d, "large")]),
            ("the wheel's yaw inertia about B, mass * (|x| + |y| + 2 R)^2",
             [("mass", 0, log2(w.mass), "large"), (*lever, 2 * d, "large")]),
            ("the wheel-rate row, (1 + |x| + |y| + 2 R) / R", [(*lever, near, "large"), ("radius", 0, small, "small")]),
            ("the wheel's spin inertia in D_w, spin_inertia * ((1 + |x| + |y| + 2 R) / R)^2",
             [("spin_inertia", 0, log2(w.spin_inertia), "large"), (*lever, 2 * near, "large"), ("radius", 0, 2 * small, "small")]),
        ]  # fmt: skip
        if w.is_castor:
            checks.append(("the castor's steering-rate row, (1 + |x| + |y| + 2 R) / offset",
                           [(*lever, near, "large"), ("offset", 0, -log2(w.offset), "small")]))  # fmt: skip
        for what, factors in checks:
            shares = [f[2] for f in factors]
            if -np.inf in shares or sum(shares) + _HEADROOM < 1024:  # a zero mass or inertia: nothing to overflow
                continue
            field, coordinate, _, adjective = max(factors, key=lambda f: f[2])
            name, value = robot._parameter(i, field, coordinate)
            raise ValueError(f"{name}: {check._show(value)} is too {adjective}: {what} overflows float64 for {robot._wheel_label(i)}")


def _check_admissible(robot: WheeledRobot, xi, s, *, per_robot: bool = False) -> None:
    """Raise a one-line ``ValueError`` naming ``velocity`` if xi breaks a wheel's no-slip row, A(beta(s)) xi != 0.

    ``xi`` (N, 3) and ``s`` (N, k) are the initial states of N robots (or (3,) and (k,) for one). The
    message names the wheels whose no-slip rows n . v_p = 0 are broken and by how much [m/s], and the
    nearest admissible velocity (the projection S S^T xi on the admissible ones, rounded); where the
    robots' initial states differ (``per_robot``), it names the first robot that breaks them and how
    many do.
    """
    if not robot.n_constraints:
        return
    xi = np.atleast_2d(xi)
    with np.errstate(all="ignore"):
        A = robot._rows(np.asarray(s, dtype=float))[2]
        residual = _mv(A, xi)  # (N, n_c): the sideways speed of each constrained wheel's contact point [m/s]
        scale = np.maximum(1.0, np.max(np.abs(xi), axis=-1))
        broken = np.abs(residual) > _ADMISSIBLE_TOL * scale[:, None]
    bad = np.flatnonzero(np.any(broken, axis=-1))
    if not bad.size:
        return
    i = int(bad[0])
    A_i = A if A.ndim == 2 else A[i]
    S = robot._mobility(A_i)
    nearest = [round(float(v), 6) + 0.0 for v in S @ (S.T @ xi[i])]
    rows = np.flatnonzero(broken[i])
    wheels = [robot._wheel_label(robot.constrained_wheels[j]) for j in rows[:4]]
    more = f" and {rows.size - 4} more" if rows.size > 4 else ""
    slips = ", ".join(f"{residual[i, j]:.3g}" for j in rows[:4])
    plural = "s" if rows.size > 1 else ""
    who = f"robot {i}'s initial velocity " if per_robot else ""
    robots = f" ({bad.size} of the {xi.shape[0]} robots break it: {bad[:10].tolist()})" if per_robot else ""
    raise ValueError(
        f"velocity: {who}{_fmt(xi[i])} breaks the no-slip constraint{plural} of {', '.join(wheels)}{more}: "
        f"no-slip row{plural} n . v_p = {slips} m/s, expected 0 (the wheel{plural} would slide sideways); "
        f"the nearest admissible velocity is {nearest}{robots}"
    )


def _fmt(x) -> str:
    return "(" + ", ".join(f"{float(v):.6g}" for v in x) + ")"


def _coupled(robot, coupled) -> tuple:
    """``coupled`` as a tuple of tuples of wheel indices, or a ValueError naming it (see the class)."""
    try:
        groups = tuple(tuple(int(i) for i in group) for group in coupled)
    except (TypeError, ValueError):
        raise ValueError(f"coupled: expected groups of wheel indices such as [(0, 2), (1, 3)], got {check._show(coupled)}") from None
    if groups and robot.ground is None:
        raise ValueError("coupled: wheels geared together are modelled on a tyre law only (give ground=...)")
    seen = set()
    for group in groups:
        if len(group) < 2 or len(set(group)) != len(group):
            raise ValueError(f"coupled: each group needs two or more different wheels, got {group}")
        for i in group:
            if not 0 <= i < len(robot.wheels) or robot.wheels[i].is_castor:
                raise ValueError(f"coupled: {i} is not the index of a wheel that touches the ground (not a castor)")
            if i in seen:
                raise ValueError(f"coupled: wheel {i} is in two groups")
            seen.add(i)
        if sum(1 for i in group if robot.wheels[i].driven) > 1:
            raise ValueError(
                f"coupled: the group {group} has more than one driven wheel; one motor drives a group (set driven=False on the others)"
            )
    return groups


def _composite_body(chassis: RigidBody, wheels) -> RigidBody | None:
    """The chassis plus the wheel masses at their centres (castors are massless), as one RigidBody
    (None where its parameters overflow float64).

    m = m_c + sum m_i;  P = (m_c P_c + sum m_i p_i) / m;
    I_cz = I_c + m_c |P_c - P|^2 + sum (m_i |p_i - P|^2 + I_yaw,i)     (parallel-axis theorem)
    """
    masses = np.array([w.mass for w in wheels])
    points = np.array([w.position for w in wheels])
    yaw = sum(w.yaw_inertia for w in wheels)
    m_c, P_c = chassis.mass, chassis.centroid
    m = m_c + masses.sum()
    P = (m_c[..., None] * P_c + masses @ points) / m[..., None]
    I = (
        chassis.inertia
        + m_c * np.sum((P_c - P) ** 2, axis=-1)
        + np.sum(masses * np.sum((points - P[..., None, :]) ** 2, axis=-1), axis=-1)
        + yaw
    )
    if not all(np.all(np.isfinite(a)) for a in (m, P, I)):
        return None
    return RigidBody(mass=m, inertia=I, centroid=P)
