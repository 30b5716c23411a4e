"""A wheeled robot as a model of the engine (:mod:`wmrdyn.engine.protocol`).

Two descriptions, both the constrained dynamics of :mod:`wmrdyn.wheeled.robot`:

- fixed geometry (no steerable wheels and no castors): the mobility coordinates of
  :mod:`wmrdyn.wheeled.fixed_dynamics`, in which the constraints cannot drift;
- steering or castors (car-like, tricycles, castor drives): the state y = (eta, xi, s, c) of pose,
  body velocity, steering states and castor angles, whose rate is the KKT solution of
  :meth:`~wmrdyn.WheeledRobot.forward_dynamics` written as scalar arithmetic in
  :mod:`wmrdyn.wheeled.steered_dynamics` (compiled like every model); a steering linkage of the
  user's, which is NumPy code, runs the same state through the robot's own NumPy solve.

Either way the samples give what the robot records: tau holds B w + tau, kinetic_energy the body's,
wheel spins' and steered wheels' yaw energy, ``extra`` the wheel torques, the wheel rates, the
constraint forces (for one robot, or when asked for), the steering states, rates, angles and torques
and the castor angles.
"""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ..engine.protocol import Dynamics, KernelCost
from ._algebra import _mtv
from .wheels import _rolling
from . import signals
from .fixed_dynamics import fixed_dynamics
from .motors import MOTOR_PARAMETERS, inductive_stable_step, initial_currents, motor_extras, motor_records, motor_stable_rates
from .servo import INPUT as SERVO_INPUT, servo_stable_step, servo_steering_rates, servo_width
from .slip_dynamics import slip_dynamics
from .steered_dynamics import nothing_saved, state_observe

__all__ = ["robot_dynamics"]

_POST_ROBOT_SAMPLES = 1 << 16  # robot-samples per block of the after-the-fact quantities (bounds memory)


COST = KernelCost(compile_seconds=15.0, numpy_step_seconds=9e-4, numpy_robot_step_seconds=1.5e-5, numpy_one_step_seconds=1.7e-4)
"""Compile time and NumPy-twin speed of this model's kernel on a two-core machine (measured)."""


def _no_steering(name, value):
    return ValueError(f"{name}: this robot has no steerable wheels, got {check._show(value)}")


def _refuse_other(name, value):
    return TypeError(f"{name}: a WheeledRobot takes no {name}")


def robot_dynamics(robot, coordinates=None, *, batch=True, constraint_forces=False) -> Dynamics:
    """The :class:`~wmrdyn.engine.protocol.Dynamics` of ``robot`` (N robots of one layout for a chassis of shape (N,)).

    Parameters
    ----------
    robot : WheeledRobot
        The robot(s).
    coordinates : {"body"} or None
        The robot integrates its pose and admissible body velocity (None: the same).
    batch : bool
        Whether the run is a batch; one robot (False) always records its constraint forces.
    constraint_forces : bool
        Record the constraint forces lambda [N] at the samples of a batch too.
    """
    if coordinates not in (None, "body"):
        raise ValueError(
            "coordinates: a WheeledRobot integrates its pose and admissible body velocity; "
            f"expected 'body' or None, got {check._show(coordinates)}"
        )
    if len(robot.body.batch_shape) > 1:
        raise ValueError(f"model: expected chassis parameters of shape () or (N,), got batch shape {robot.body.batch_shape}")

    motors, servos = robot.actuators, robot.servo

    def refuse(name, value):
        if servos is not None and name == "steering_rates":
            return ValueError(f"{name}: this robot's steering is driven by its servo (servo=), whose input is {SERVO_INPUT} [rad]")
        if name in ("steering", "steering_rates", SERVO_INPUT) and robot.steering_size == 0:
            return _no_steering(name, value)
        if servos is None and name == SERVO_INPUT:
            return ValueError(f"{name}: this robot has no steering servo (give servo=...); its steering input is steering_rates [rad/s]")
        if motors is not None and name in ("wheel_torques", "wheel_voltages", "duty"):
            return ValueError(
                f"{name}: this robot's wheels are driven by its DC motors (actuators=), whose input is "
                f"{motors[0].input_name} ({'[V]' if motors[0].input == 'voltage' else 'in [-1, 1] of the supply'})"
            )
        if motors is None and name in ("wheel_voltages", "duty"):
            return ValueError(f"{name}: this robot has no DC motors (give actuators=...); its input is wheel_torques [N m]")
        return _refuse_other(name, value)

    if robot.ground is not None:
        if constraint_forces:
            raise ValueError("constraint_forces: a robot on a tyre law has no constraints (its tyre forces are recorded instead)")
        return slip_dynamics(robot, batch=batch, refuse=refuse)
    if robot.steering_size == 0 and robot.n_castors == 0:
        return fixed_dynamics(robot, batch=batch, constraint_forces=constraint_forces, refuse=refuse)
    return _steered(robot, batch=batch, constraint_forces=constraint_forces, refuse=refuse)


def _steered(robot, *, batch, constraint_forces, refuse) -> Dynamics:
    from . import steered_dynamics as sd

    k, nc = robot.steering_size, robot.n_castors
    N = int(np.prod(robot.body.batch_shape)) if robot.body.batch_shape else 1
    motors, servos = robot.actuators, robot.servo
    # states after the castors: a second-order servo's steering rates, then the currents of motors of L > 0
    k2 = k if servos is not None and servos[0].order == 2 else 0
    n_cur = robot.n_inputs if motors is not None and motors[0].inductive else 0
    at_rates, at_currents = 6 + k + nc, 6 + k + nc + k2
    try:
        layout, params = sd.layout(robot), sd.parameters(robot)
        # the rate written out for this layout: the same numbers as sd.rate, several times faster compiled;
        # and the same solve for what the samples record
        module = sd.specialized(layout)
        rate, aux_rate, records, compiled = module.rate, module.aux_rate, module.records, True
        n_records = 4 + robot.n_constraints + len(robot._steerable) + len(robot._inertial)
    except NotImplementedError:  # a linkage of the user's: the robot's own NumPy solve
        if robot.actuators is not None:
            raise NotImplementedError(
                f"actuators: DC motors on a steering linkage of the user's ({type(robot.linkage).__name__}) "
                "on ideal rolling are not implemented"
            ) from None
        layout, params, compiled = (), np.zeros((N, 0)), False
        rate, aux_rate = _numpy_rate(robot), _numpy_aux_rate(robot)
        records, n_records = None, 0

    def start(values):
        eta, xi = values["pose"], values["velocity"]
        s0 = values.get("steering", np.zeros(k))
        per_robot = xi.ndim == 2 or (k > 0 and s0.ndim == 2)
        Nr = max(x.shape[0] if x.ndim == 2 else 1 for x in (eta, xi, s0))
        xi_b, s_b = np.broadcast_to(xi, (Nr, 3)), np.broadcast_to(s0, (Nr, k))
        robot._check_admissible(xi_b if Nr > 1 else xi_b[0], s_b if Nr > 1 else s_b[0], per_robot=per_robot and Nr > 1)
        parts = [np.broadcast_to(x, (Nr, x.shape[-1])) for x in (eta, xi, s0)] + [np.zeros((Nr, nc + k2))]
        if n_cur:  # the motors' initial currents
            i0 = initial_currents(motors, values, N)
            Nr = max(Nr, i0.shape[0] if i0.ndim == 2 else 1)
            parts = [np.broadcast_to(x, (Nr, x.shape[-1])) for x in parts] + [np.broadcast_to(i0, (Nr, n_cur))]
        return np.concatenate(parts, axis=-1)

    record_lambda = (constraint_forces or not batch) and robot.n_constraints > 0
    command = "wheel_torques" if motors is None else motors[0].input_name
    steer = "steering_rates" if servos is None else SERVO_INPUT
    n_s, n_in = len(robot._steerable), robot.n_inputs
    if compiled:
        motor_at, servo_at = sd._actuator_bases(layout)

    def finish(t, samples, inputs, slopes, records=None):
        N_, K = samples.shape[:2]
        extra = {}
        if motors is None:
            w = np.broadcast_to(inputs["wheel_torques"], (N_, K, n_in))
        else:  # the motors' torques at the samples, from the commands and the driven wheels' rates (the records')
            rates_at = [4 + robot.n_constraints + n_s + robot._inertial.index(i) for i in robot._driven]
            currents = samples[:, :, at_currents : at_currents + n_cur] if n_cur else None
            rec = motor_records(
                motors, params[:, motor_at : motor_at + MOTOR_PARAMETERS * n_in], inputs[command], records[:, :, rates_at], currents
            )
            w = rec["motor_torques"]
            extra[command] = np.broadcast_to(inputs[command], (N_, K, n_in))
            extra.update(rec)
        f = np.broadcast_to(inputs["tau"], (N_, K, 3))
        if servos is None:
            s_dot = np.broadcast_to(inputs["steering_rates"], (N_, K, k)) if k else np.zeros((N_, K, 0))
            s_ddot = np.broadcast_to(slopes["steering_rates"], (N_, K, k)) if k else None
        elif k2:  # the second-order servos' rates: states
            s_dot = np.ascontiguousarray(samples[:, :, at_rates : at_rates + k])
            s_ddot = None
            extra[SERVO_INPUT] = np.broadcast_to(inputs[SERVO_INPUT], (N_, K, k))
        else:  # the servos' rates at the samples
            s_dot = servo_steering_rates(
                params[:, servo_at : servo_at + servo_width(servos) * k], inputs[SERVO_INPUT], samples[:, :, 6 : 6 + k]
            )
            s_ddot = None  # (the records hold what needs it)
            extra[SERVO_INPUT] = np.broadcast_to(inputs[SERVO_INPUT], (N_, K, k))
        extra.update({"wheel_torques": w, "wheel_rates": np.empty((N_, K, robot.n_wheels))})
        if records is not None:  # the layout's own records (sd.specialized): tau, T, lambda, steering torques
            applied, energy = records[:, :, 0:3], records[:, :, 3]
            if record_lambda:
                extra["constraint_forces"] = records[:, :, 4 : 4 + robot.n_constraints]
        else:
            applied, energy = np.empty((N_, K, 3)), np.empty((N_, K))
            if record_lambda:
                extra["constraint_forces"] = np.empty((N_, K, robot.n_constraints))
        if k:
            extra["steering"] = np.ascontiguousarray(samples[:, :, 6 : 6 + k])
            extra["steering_rates"] = s_dot
            extra["steering_angles"] = robot.steering_angles(extra["steering"])
            at = 4 + robot.n_constraints
            extra["steering_torques"] = (records[:, :, at : at + len(robot._steerable)] if records is not None
                                         else np.empty((N_, K, len(robot._steerable))))  # fmt: skip
        if records is not None:  # the wheels' rates from the records, the castors' from their angles
            extra["wheel_rates"][:, :, list(robot._inertial)] = records[:, :, 4 + robot.n_constraints + len(robot._steerable) :]
            for j, i in enumerate(robot._castors):
                theta = robot._alpha[i] + robot._rate_offset[i] + samples[:, :, 6 + k + j]
                xi = samples[:, :, 3:6]
                extra["wheel_rates"][:, :, i] = np.sum(_rolling(robot._X[i], robot._Y[i], theta) * xi, axis=-1) / robot._rate_scale[i]
        if nc:
            extra["castor_angles"] = np.ascontiguousarray(samples[:, :, 6 + k : 6 + k + nc])
        # in blocks of samples, each laid out samples first and robots second (the chassis' batch axis last)
        block = max(1, _POST_ROBOT_SAMPLES // N_)
        for a in range(0, K, block) if records is None else ():  # a linkage of the user's: its NumPy solve
            part = slice(a, min(K, a + block))
            Y = np.swapaxes(samples[:, part], 0, 1)
            xi, s, c = Y[..., 3:6], Y[..., 6 : 6 + k], Y[..., 6 + k : 6 + k + nc]
            extra["wheel_rates"][:, part] = np.swapaxes(robot._rates(xi, s if k else None, c if nc else None), 0, 1)
            wp, fp, sdp = (np.swapaxes(x[:, part], 0, 1) for x in (w, f, s_dot))
            T = robot._terms(s)
            # tau = B w + tau_ext;  T = 1/2 xi^T D_w xi (+ the steered wheels' yaw)
            applied[:, part] = np.swapaxes(_mtv(T.H[..., robot._driven_rows, :], wp) + fp, 0, 1)
            energy[:, part] = np.swapaxes(robot._energy(xi, s if k else None, sdp if k else None, terms=T), 0, 1)
            if record_lambda or k:
                sddp = np.swapaxes(s_ddot[:, part], 0, 1) if k else None
                xi_dot, lam = robot._accelerations(xi, wp, s, sdp, fp, sddp, terms=T)
                if record_lambda:
                    extra["constraint_forces"][:, part] = np.swapaxes(lam, 0, 1)
                if k:
                    extra["steering_torques"][:, part] = np.swapaxes(robot._steering_torques(xi_dot, s, sdp, sddp), 0, 1)
        return {"tau": applied, "kinetic_energy": energy, "extra": extra}

    values = 10 + robot.n_inputs + robot.n_wheels + robot.n_constraints + 2 * k + 2 * n_s + nc
    inputs = ((command, robot.n_inputs), ("tau", 3)) + (((steer, k),) if k else ())
    actuator_extras = ()
    options = {"cost": COST, "refuse": refuse}
    if motors is not None:
        actuator_extras += ((command, n_in),) + tuple((name, n_in) for name in motor_extras(motors))
        options["stable_step"] = _motor_stable_step(robot, motors, N)
    if servos is not None:
        actuator_extras += ((SERVO_INPUT, k),)
        options["stable_step"] = min(options.get("stable_step", np.inf), servo_stable_step(servos, N))
    values += sum(size for _, size in actuator_extras)
    extras = (
        actuator_extras
        + (("wheel_torques", robot.n_inputs), ("wheel_rates", robot.n_wheels))
        + (
            ((("constraint_forces", robot.n_constraints),) if record_lambda else ())
            + ((("steering", k), ("steering_rates", k), ("steering_angles", n_s), ("steering_torques", n_s)) if k else ())
            + ((("castor_angles", nc),) if nc else ())
        )
    )
    labels = signals.labels(robot, inputs + extras, command=command)
    state = (("x", "y", "psi", "u", "v", "r") + signals.state_names("s", labels.get("steering"), k)
             + signals.state_names("castor", labels.get("castor_angles"), nc)
             + signals.state_names("s_dot", labels.get("steering"), k2) + signals.state_names("i", labels.get("motor_currents"), n_cur))  # fmt: skip
    return Dynamics(
        name="a wheeled robot with steering or castors",
        state_kinds=("position", "position", "heading")
        + ("velocity",) * 3
        + ("steering",) * k
        + ("castor",) * nc
        + ("own",) * (k2 + n_cur),
        chassis=robot.chassis,  # (its mobility depends on the steering and castor states: not stated)
        state=state,
        heading=2,
        layout=layout,
        params=params,
        inputs=inputs,
        initial=((("steering", k),) if k else ()) + ((("motor_currents", n_cur),) if n_cur else ()),
        start=start,
        rate=rate,
        aux_rate=aux_rate,
        n_core=6,
        saved=nothing_saved,
        observe=state_observe,
        finish=finish,
        n_saved=0,
        saves_state=True,
        values_per_sample=values,
        extras=extras,
        compiled=compiled,
        records=records,
        n_records=n_records,
        certified=("pose", "velocity") + (("steering",) if k else ()) + (("castor_angles",) if nc else ()),
        options=options,
        labels=labels,
        units=signals.units(inputs + extras),
    )


def _motor_stable_step(robot, motors, N) -> float:
    """The longest RK4 step [s] that follows the motors' fastest mode, at the straight-ahead steering
    state (castors at 0): 2.78 / lambda, lambda the largest eigenvalue of M_r^-1 C with M_r = S^T D_w S and
    C = sum_j c_j (H S)_j^T (H S)_j over the driven wheels (as for fixed layouts), c_j the motor's damping of
    its wheel's spin (:attr:`~wmrdyn.wheeled.motors.DCMotor.damping`), for the robot of the batch with the
    shortest step. With L > 0, the bound of :func:`~wmrdyn.wheeled.motors.inductive_stable_step` on the same
    M_r and rows."""
    s0 = np.zeros(robot.steering_size)
    S = robot.mobility_matrix(s0 if robot.steering_size else None)
    H = robot.wheel_rate_matrix(s0 if robot.steering_size else None)
    c = motor_stable_rates(motors, N)
    HS = (H @ S)[list(robot._driven)]
    D = np.broadcast_to(robot.inertia_matrix(s0 if robot.steering_size else None), (N, 3, 3))
    M = S.T @ D @ S
    if motors[0].inductive:
        return inductive_stable_step(M, HS, motors, N)
    C = np.einsum("nj,ja,jb->nab", c, HS, HS)
    with np.errstate(all="ignore"):
        lam = np.max(np.real(np.linalg.eigvals(np.linalg.solve(M, C))), axis=-1)
    worst = float(np.max(lam)) if lam.size else 0.0
    return 2.78 / worst if worst > 0 else float("inf")


def _numpy_rate(robot):
    """The rate of a robot with a linkage of the user's, through the robot's own NumPy KKT solve."""
    k, n_in = robot.steering_size, robot.n_inputs

    def rate(Z, P, y, u, du, c, s):
        Y = np.stack(np.broadcast_arrays(*y), axis=-1)
        U = np.stack(np.broadcast_arrays(*u, Y[..., 0]), axis=-1)[..., :-1]
        dU = np.stack(np.broadcast_arrays(*du, Y[..., 0]), axis=-1)[..., :-1]
        xi, st = Y[..., 3:6], Y[..., 6 : 6 + k]
        w, tau, s_dot, s_ddot = U[..., :n_in], U[..., n_in : n_in + 3], U[..., n_in + 3 :], dU[..., n_in + 3 :]
        bad = ~np.all(np.isfinite(Y), axis=-1)  # diverged robots: a NaN rate, reported after the run
        xi_dot, _ = robot._accelerations(np.where(bad[..., None], 0.0, xi), w, np.where(bad[..., None], 0.0, st), s_dot, tau, s_ddot)
        xi_dot = np.where(bad[..., None], np.nan, xi_dot)
        return (c * y[3] - s * y[4], s * y[3] + c * y[4], y[5], xi_dot[..., 0], xi_dot[..., 1], xi_dot[..., 2])

    return rate


def _numpy_aux_rate(robot):
    k, n_in = robot.steering_size, robot.n_inputs

    def aux_rate(Z, P, y, u, du, c, s, i):
        if i < 6 + k:
            return u[n_in + 3 + (i - 6)]
        xi = np.stack(np.broadcast_arrays(y[3], y[4], y[5]), axis=-1)
        j = i - 6 - k
        return np.sum(robot.wheels[robot._castors[j]].steering_rate_row(y[i]) * xi, axis=-1)

    return aux_rate
