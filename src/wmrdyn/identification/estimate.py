"""The estimate: corrected least squares on the log's equations, with a covariance that follows the
noise through the filters and the regressor (see :mod:`wmrdyn.identification`)."""

from __future__ import annotations

import dataclasses
import math
import warnings
from types import MappingProxyType

import numpy as np

from .. import _validate as check
from ..model.body import RigidBody
from .checks import _RANK_DEFICIENT, _check_excitation, _check_identifiable, _check_physical, _check_rolling, _refuse_rank
from .filters import DEFAULT_POLYORDER, DEFAULT_WINDOW, _lag_sum, _noise_variance, _window_samples
from .geometry import WheelGeometry, _coaxial, wheel_geometry
from .logs import _VELOCITY_COLUMNS, _is_log, _Log, _read_log
from .motors import NAMES as _MOTOR_NAMES, MotorEstimate, electrical, motor_terms
from .regressor import THETA, _RIGID, _Equations, equations
from .result import _RESOLUTION, _UNITS, _WORDS, POOR_EXCITATION, Identification, IdentificationWarning

__all__ = ["identify"]

_NOISY_REGRESSOR = 0.1  # share of noise in the regressor (Identification.regressor_noise) above which it warns
_MISFIT = 2.0  # residuals' mean square over the predicted one above which it warns
_LARGE_STDERR = 0.3  # relative standard error of m, I_cz, I_B, I_s above which it warns


def _known_values(mass, wheel_spin_inertia, eqs: _Equations) -> dict[int, float]:
    known = {}
    if mass is not None:
        known[0] = float(check.bounded_size("mass", mass, "kg"))
    if wheel_spin_inertia is not None:
        if eqs.spin is None:
            raise ValueError("wheel_spin_inertia: a rigid body has no wheels; give robot= for a wheeled robot's log")
        value = float(check.bounded("wheel_spin_inertia", wheel_spin_inertia, "kg m^2"))
        if value < 0:
            raise ValueError(f"wheel_spin_inertia: expected a value >= 0, got {value!r}")
        known[len(THETA)] = value
    return known


def identify(log, *, window=None, polyorder: int = DEFAULT_POLYORDER, robot=None, mass=None, wheel_spin_inertia=None,
             motors: bool | None = None) -> Identification:  # fmt: skip
    """Estimate m, the centroid (x_bc, y_bc) and the yaw inertia (and a wheel's spin inertia, and a robot's DC
    motors' constants and friction) from a log.

    Least squares on tau = Y(xi, xi_dot) theta (:func:`regressor`) over the log's samples, with the
    velocity smoothed and differentiated by Savitzky-Golay filters, the errors-in-variables bias of
    their noise removed, and a covariance that follows the noise through the filters (see the module
    docstring for the model, the estimator and what its standard errors leave out).

    Parameters
    ----------
    log : Log, Trajectory, str or Path
        The log: a :class:`~wmrdyn.Log` (its ``velocity`` and ``tau``, or with ``robot`` its
        ``wheel_torques``; a differential drive's log with wheel rates also gives the effective wheel
        radius and track, :func:`wheel_geometry`), a :class:`~wmrdyn.engine.trajectory.Trajectory` (e.g. ``Trajectory.from_csv(...)``)
        or the path of a CSV file with a header naming its columns: ``t`` [s], ``u``, ``v`` [m/s],
        ``r`` [rad/s] (xi in B) and ``Fx``, ``Fy`` [N], ``Mz`` [N m] (tau in B: for a wheeled robot
        B w + tau, as wmrdyn records it), in any order, other columns ignored. With ``robot``, the
        columns ``wheel_torques_0, ...`` [N m] (or ``wheel_torques_left, ...``, named by the wheels, in the
        robot's order) may stand for the forces, and ``v`` may be left out
        (0). The samples must be evenly spaced in time, and the velocity noise white.
    window : float, optional
        The Savitzky-Golay window [s], rounded to an odd number of samples (>= polyorder + 2).
        Default :data:`DEFAULT_WINDOW` (0.25 s), and at least 2 polyorder + 1 samples. Shorter:
        less smoothing error on fast signals, more noise in the regressor (a larger
        :attr:`Identification.bias_correction`); longer: the reverse.
    polyorder : int
        The filters' polynomial order, 2 to 10 (default :data:`DEFAULT_POLYORDER`, 5).
    robot : WheeledRobot, optional
        For a wheeled robot's log: the robot (a preset such as ``DifferentialDrive``, or a
        ``WheeledRobot``) on ideal rolling with fixed or Swedish wheels, whose geometry (the wheel
        rows H, the admissible directions Sigma, the driven wheels) is used; its masses and inertias
        are not. The equations are Sigma^T (D_w xi_dot + n_w) = Sigma^T tau with D_w = D + I_s H^T H,
        linear in (theta, I_s) with one spin inertia I_s for every wheel. What is used comes from the
        robot's description (:mod:`wmrdyn.engine.protocol`): a model of one's own whose state is the
        mobility coordinates of a fixed layout (``Dynamics.state_kinds``) and that states its
        admissible directions (``Dynamics.mobility``) is identified likewise (with ``wheel_rate_matrix()``
        its wheels' spin inertia too); a RigidBody, or a model that is its own chassis, gives the
        rigid body's equations, as None does.
    mass : float, optional
        The total mass [kg] where it is known (weighed): fixed rather than estimated. A
        differential drive needs it (or ``wheel_spin_inertia``): its log determines only
        m + 2 I_s / R^2 and I_B + 2 L^2 I_s / R^2, since it cannot move sideways.
    wheel_spin_inertia : float, optional
        I_s [kg m^2] of each wheel about its axle, where known (with ``robot``).
    motors : bool, optional
        Estimate the robot's DC motors (``actuators=``) from the log's ``currents`` [A] (a
        :class:`~wmrdyn.Log`, one column per driven wheel): the torque constant k_t and the viscous and
        Coulomb friction b, tau_c at the shaft, jointly with the inertial parameters, from the wheel
        torques the currents give, w = eta N (k_t i - b N omega - tau_c s(N omega)) (the efficiency eta,
        gear ratio N and friction speed of the robot's motors known; one motor type on every driven
        wheel); and where the log has ``voltages`` [V] (the applied ones), the resistance R and the
        back-EMF constant k_e from V = R i + k_e N omega, a second least-squares step
        (:mod:`wmrdyn.identification.motors`). The forces then come from the currents alone (logged
        wheel torques are not used), and ``mass`` or ``wheel_spin_inertia`` must be given: the currents
        fix the parameters only up to a common scale. Default (None): where the robot has motors and the
        log currents; False: never (the logged wheel torques, as without motors).

    Returns
    -------
    Identification
        ``.body``, ``.parameters``, ``.stderr``, ``.theta``, ``.covariance``, ``.condition_number``,
        the smoothed signals and the fit; with motors, ``.motors`` (:class:`~wmrdyn.identification.motors.MotorEstimate`)
        and their estimates in ``.parameters`` (``torque_constant``, ``viscous_friction``,
        ``coulomb_friction``, ``resistance``, ``back_emf_constant``).

    Raises
    ------
    ValueError
        Naming the field: a log too short for the window, a missing column or one named twice, a
        header over 64 KiB or 1024 columns, a file with no rows, a non-finite value or one over 1e12,
        uneven times, a known mass outside 1e-12 to 1e12 kg, a wheeled robot's log that breaks its
        no-slip constraints by more than its noise allows, forces that are zero throughout, an input
        that does not excite the robot (the regressor's rank falls short: the message says which
        parameters are not determined; or a parameter's column carries no more than its noise: the
        message names it and the motion that would excite it), or an estimate that is not a physical
        body (m <= 0 or I_cz <= 0, or I_s < 0) or motor (k_t, R or k_e <= 0); with motors, a robot without
        them, a log without currents, or neither ``mass`` nor ``wheel_spin_inertia`` given.

    Warns
    -----
    IdentificationWarning
        When the residuals exceed what the noise explains (:attr:`Identification.misfit` > 2:
        something the standard errors do not cover; a log with no noise to speak of, a simulated one,
        is held to 0.1 % of its forces instead); when the condition number exceeds :data:`POOR_EXCITATION`; when more than 10 % of the
        regressor is noise (:attr:`Identification.regressor_noise`: the window is short for the
        noise, or a parameter hardly excited, and the result rests on the noise model); when the
        standard error of m, I_cz, I_B or I_s exceeds 30 % of its value.
    """
    if isinstance(polyorder, (bool, np.bool_)) or not isinstance(polyorder, (int, np.integer)) or not 2 <= polyorder <= 10:
        raise ValueError(f"polyorder: expected an integer from 2 to 10, got {check._show(polyorder)}")
    polyorder = int(polyorder)
    eqs = equations(robot)
    if eqs is _RIGID:  # a rigid body given as the robot: its log is a rigid body's
        robot = None
    use_motors = _use_motors(log, robot, motors)
    if use_motors:
        eqs = dataclasses.replace(eqs, motors=motor_terms(robot, eqs.project))
    data = _read_log(log, robot, use_motors)
    known = _known_values(mass, wheel_spin_inertia, eqs)
    T = data.t.size
    if T < 2:
        raise ValueError(f"{data.source}: t: the log has {T} sample{'s' if T != 1 else ''}; it needs a few windows of them")
    dt = float(np.median(np.diff(data.t)))
    w = _window_samples(window, polyorder, dt)
    if T < 2 * w:
        raise ValueError(
            f"{data.source}: t: the log has {T} samples ({data.t[-1] - data.t[0]:.6g} s), fewer than twice the "
            f"Savitzky-Golay window of {w} samples ({w * dt:.6g} s, window = {window if window is not None else DEFAULT_WINDOW!r}); "
            "give a longer log or a shorter window"
        )
    if robot is not None:
        _check_rolling(data, robot)
    _check_excitation(data, eqs)
    result = _estimate(data, eqs, w, polyorder, dt, known)
    if robot is not None and _is_log(log) and (log.wheel_rates is not None or log.wheel_angles is not None) and _coaxial(robot):
        result = _with_geometry(result, wheel_geometry(log, robot))
    return result


def _use_motors(log, robot, motors) -> bool:
    """Whether the log's currents drive the fit through the robot's DC motors (see :func:`identify`'s ``motors``)."""
    if motors is not None and not isinstance(motors, (bool, np.bool_)):
        raise TypeError(f"motors: expected True, False or None, got {check._show(motors)}")
    has = robot is not None and _is_log(log) and getattr(log, "currents", None) is not None
    if motors is None:
        return has and bool(getattr(robot, "actuators", None))
    if motors and robot is None:
        raise ValueError("motors: the motors' constants are estimated for a robot with DC motors: give robot= (with actuators=)")
    if motors and not has:
        raise ValueError("motors: the motors' constants are estimated from a wmrdyn.Log with currents (Log.from_csv reads the "
                         "columns currents_0, ... or motor_currents_...), which this log is not or lacks")  # fmt: skip
    return bool(motors)


def _estimate(data: _Log, eqs: _Equations, w: int, p: int, dt: float, known: dict[int, float]) -> Identification:
    from scipy.signal import savgol_coeffs, savgol_filter

    h = w // 2
    used = slice(h, data.t.size - h)  # every sample used sees the same (central) filters
    xs = savgol_filter(data.xi, w, p, axis=0)[used]
    xd = savgol_filter(data.xi, w, p, deriv=1, delta=dt, axis=0)[used]
    c0 = savgol_coeffs(w, p, use="dot")  # xs_k = sum_j c0_j xi_{k-h+j}
    c1 = savgol_coeffs(w, p, deriv=1, delta=dt, use="dot")
    s00, s11 = float(c0 @ c0), float(c1 @ c1)
    tau = data.tau[used] @ eqs.project
    S = _noise_variance(data.xi)  # (3,) velocity noise variances
    S_tau = _noise_variance(data.tau @ eqs.project)
    currents = None if data.currents is None else data.currents[used]
    Y = eqs.regressor(xs, xd, currents)  # (K, R, P)
    Jx, Jd, Cq = eqs.jacobians(xs), eqs.rate_jacobians(), eqs.curvatures()
    K, R, P = Y.shape
    names = eqs.names

    # the errors-in-variables terms: E[dY^T dY] and E[dY] (the curvature of -r^2 under noise)
    EdY = 0.5 * np.einsum("c,crp->rp", S * s00, Cq)
    C2 = np.einsum("c,cra,crb->ab", S * s11 * K, Jd, Jd) + np.einsum("c,kcra,kcrb->ab", S * s00, Jx, Jx)
    Ysum = Y.sum(axis=0)
    C2 += Ysum.T @ EdY + EdY.T @ Ysum
    C1 = EdY.T @ tau.sum(axis=0)
    Cs = eqs.sample_curvatures(xs)  # the motors' Coulomb column: a curvature of its own at each sample
    if Cs is not None:
        EdYk = 0.5 * np.einsum("c,kcrp->krp", S * s00, Cs)
        C2 += np.einsum("kra,krb->ab", Y, EdYk) + np.einsum("kra,krb->ab", EdYk, Y)
        C1 = C1 + np.einsum("krp,kr->p", EdYk, tau)
    var_i = None
    if currents is not None:  # the currents' white noise in the column of k_t
        var_i = _noise_variance(data.currents)
        kt = eqs.body_columns
        C2[kt, kt] += K * eqs.motors.current_terms(var_i, 1.0)[0]
    A = Y.reshape(-1, P)
    H0, g0 = A.T @ A, A.T @ tau.reshape(-1)
    Hc, gc = H0 - C2, g0 - C1

    free = np.array([i for i in range(P) if i not in known], dtype=int)
    fixed = np.array(sorted(known), dtype=int)
    theta_known = np.array([known[i] for i in fixed])
    if eqs.motors is not None:
        _check_scale(data, eqs, A, fixed, theta_known)
    cond, null = _conditioning(A[:, free])
    if cond > _RANK_DEFICIENT:
        _refuse_rank(data, eqs, cond, [names[i] for i in free], null)
    _check_identifiable(data, names, free, Y, Jx, Jd, S, c0, c1)

    def solve(Hm, gv):
        th = np.zeros(P)
        th[fixed] = theta_known
        th[free] = np.linalg.solve(Hm[np.ix_(free, free)], gv[free] - Hm[np.ix_(free, fixed)] @ theta_known)
        return th

    theta = solve(Hc, gc)
    theta_ols = solve(H0, g0)
    # the share of the regressor that is noise, in its worst direction: lambda_max(H0^-1/2 C2 H0^-1/2)
    Lc = np.linalg.cholesky(H0[np.ix_(free, free)])
    Li = np.linalg.inv(Lc)
    regressor_noise = float(np.max(np.linalg.eigvalsh(Li @ C2[np.ix_(free, free)] @ Li.T)))

    # -- the covariance: the noise followed through the filters and the regressor ------------------
    Yf = Y[:, :, free]
    N = np.einsum("kcrp,p->krc", Jx, theta)  # d(Y theta)/d xi_c: dn/dxi (and the rest of Y's xi terms)
    Dm = np.einsum("crp,p->rc", Jd, theta)  # d(Y theta)/d xi_dot = D (D_w projected)
    A0 = np.einsum("kra,krc->kac", Yf, N)
    A1 = np.einsum("kra,rc->kac", Yf, Dm)
    G = np.zeros((data.t.size, free.size, 3))  # the weight of the raw noise e_m in -H theta_hat
    for j in range(w):
        G[j : j + K] += c0[j] * A0 + c1[j] * A1
    M1 = np.einsum("mac,c,mbc->ab", G, S, G) + np.einsum("kra,r,krb->ab", Yf, S_tau, Yf)
    S_row = np.zeros((R, R))  # the rows' white noise from the currents, at the estimated k_t
    if var_i is not None:
        S_row = eqs.motors.current_terms(var_i, float(theta[eqs.body_columns]))[1]
        M1 += np.einsum("kra,rs,ksb->ab", Yf, S_row, Yf)
    # the leading second-order term: q_a = sum_k delta1_k^T P_a delta1_k, delta1 the derivative noise
    Pq = np.einsum("cra,rd->acd", Jd[:, :, free], Dm)
    Pq = 0.5 * (Pq + np.swapaxes(Pq, 1, 2))
    L = _lag_sum(c1, K)
    M2 = 2.0 * L * np.einsum("acd,d,bde,e->ab", Pq, S, Pq, S)
    Hi = np.linalg.inv(Hc[np.ix_(free, free)])
    cov1, cov2 = Hi @ M1 @ Hi, Hi @ M2 @ Hi
    cov_f = 0.5 * ((cov1 + cov2) + (cov1 + cov2).T)
    covariance = np.zeros((P, P))
    covariance[np.ix_(free, free)] = cov_f
    with np.errstate(divide="ignore", invalid="ignore"):
        share = np.where(np.diag(cov_f) > 0, np.diag(cov2) / np.diag(cov_f), 0.0)
    second_order = float(np.max(share, initial=0.0))

    # the residuals the noise model predicts: Var(r_k) = sum_c S_c (N_kc^2 |c0|^2 + D_c^2 |c1|^2) + S_tau
    expected = np.mean(np.einsum("krc,c->kr", N**2, S * s00), axis=0) + (Dm**2) @ (S * s11) + S_tau + np.diag(S_row)
    observed = np.mean((tau - Y @ theta) ** 2, axis=0)
    nb = eqs.body_columns
    forces = tau - Y[:, :, nb:] @ theta[nb:]  # with motors: the force their estimated torques make (tau is 0)
    # a log with (next to) no noise, as a simulated one, leaves nothing for the noise to explain: its
    # "noise" is the integrator's and the rounding's, and its residuals are the filters' own error (at
    # an input's kinks above all), which a ratio against that noise would make look enormous. The
    # residuals are held to the larger of the noise's prediction and _RESOLUTION of the force's rms.
    floor = (_RESOLUTION**2) * np.mean(forces**2, axis=0)
    basis = np.maximum(expected, floor)
    with np.errstate(divide="ignore", invalid="ignore"):
        ratio = np.where(observed > 0, observed / basis, 1.0)
    worst = int(np.argmax(ratio))
    misfit = (float(ratio[worst]), eqs.rows[worst], "noise" if expected[worst] >= floor[worst] else "resolution")

    with np.errstate(all="ignore"):  # m = 0 gives NaN here: refused just below, with the estimate
        values, grad = _derived(theta, eqs)
    params = {name: float(v) for name, v in values.items()}
    _check_physical(data, eqs, params, theta, names, known)
    var = np.einsum("ia,ab,ib->i", grad, covariance, grad)
    stderr = np.sqrt(np.maximum(var, 0.0))
    order = tuple(values)
    errs = dict(zip(order, (float(s) for s in stderr)))

    body = RigidBody(params["mass"], params["inertia"], (params["x_bc"], params["y_bc"]))
    known_named = {("mass" if i == 0 else "wheel_spin_inertia"): v for i, v in known.items()}
    noise = {n: float(np.sqrt(s)) for n, s in zip(_VELOCITY_COLUMNS, S)}
    noise.update({n: float(np.sqrt(s)) for n, s in zip(eqs.rows, S_tau)})
    result = Identification(
        body=body,
        parameters=MappingProxyType(params),
        stderr=MappingProxyType(errs),
        theta=check.frozen(theta),
        theta_names=names,
        covariance=check.frozen(covariance),
        condition_number=float(cond),
        noise=MappingProxyType(noise),
        second_order=second_order,
        regressor_noise=regressor_noise,
        misfit=misfit[0],
        misfit_row=misfit[1],
        misfit_basis=misfit[2],
        bias_correction=check.frozen(theta - theta_ols),
        window=w * dt,
        window_samples=w,
        polyorder=p,
        known=MappingProxyType(known_named),
        rows=eqs.rows,
        units=eqs.units,
        t=check.frozen(data.t[used]),
        xi=check.frozen(xs),
        xi_dot=check.frozen(xd),
        tau=check.frozen(forces),
        tau_fit=check.frozen(Y[:, :, :nb] @ theta[:nb]),
        source=data.source,
    )
    if eqs.motors is not None:
        result = _with_motors(result, data, eqs, used, xs, S, c0, var_i)
    _warn(result)
    return result


def _check_scale(data: _Log, eqs: _Equations, A: np.ndarray, fixed: np.ndarray, theta_known: np.ndarray) -> None:
    """With the forces from the motors' currents the rows are homogeneous: theta is determined up to its scale, and up
    to the combinations of the inertial columns that no log separates (a differential drive's m and I_s). The given
    values must fix both: their rows of [theta, those combinations] must have full rank."""
    nb = eqs.body_columns
    body = A[:, :nb]
    norms = np.linalg.norm(body, axis=0)
    norms = np.where(norms > 0, norms, 1.0)
    _, sv, Vt = np.linalg.svd(body / norms, full_matrices=False)
    null = (Vt[sv < _RANK_DEFICIENT**-1 * sv[0]] / norms).T  # (nb, d): the combinations no log of this robot separates
    need = 1 + null.shape[1]
    columns = np.column_stack([theta_known] + ([null[fixed]] if null.size else []))  # (the given are inertial: fixed < nb)
    if columns.shape[0] and np.linalg.matrix_rank(columns / np.maximum(np.abs(columns).max(axis=0), 1e-300), tol=1e-9) == need:
        return
    names = {0: "mass", len(THETA): "wheel_spin_inertia"}
    given = ", ".join(names[i] for i in fixed) or "nothing"
    extra = ""
    if null.size:
        extra = (f", and {null.shape[1]} combination{'s' if null.shape[1] > 1 else ''} of the inertial parameters more that no log of "
                 "this robot separates (a differential drive cannot move sideways: its rows hold m and I_s only as m + 2 I_s / R^2 "
                 "and I_B + 2 L^2 I_s / R^2)")  # fmt: skip
    raise ValueError(
        f"{data.source}: mass, wheel_spin_inertia: the forces come from the motors' currents through their torque constant, so the "
        f"log fixes the parameters only up to a common scale (k_t and every inertia together){extra}; {need} value"
        f"{'s' if need > 1 else ''} must be given, got {given}: give "
        + ("both mass= (weighed) and wheel_spin_inertia=" if need > 1 else "mass= (weighed) or wheel_spin_inertia=")
    )


def _conditioning(A: np.ndarray) -> tuple[float, np.ndarray]:
    """The condition number of A with unit-length columns, and its least-determined direction."""
    norms = np.linalg.norm(A, axis=0)
    if np.any(norms == 0):
        null = (norms == 0).astype(float)
        return math.inf, null / np.linalg.norm(null)
    _, s, Vt = np.linalg.svd(A / norms, full_matrices=False)
    return (float(s[0] / s[-1]) if s[-1] > 0 else math.inf), Vt[-1]


def _derived(theta: np.ndarray, eqs: _Equations) -> tuple[dict[str, float], np.ndarray]:
    """The named parameters and their gradients with respect to theta (the delta method)."""
    m, mx, my, IB = theta[:4]
    P = theta.size
    x, y = mx / m, my / m
    Ic = IB - (mx**2 + my**2) / m
    values = {"mass": m, "x_bc": x, "y_bc": y, "inertia": Ic, "inertia_about_body": IB}
    rows = [
        [1.0, 0.0, 0.0, 0.0],
        [-mx / m**2, 1.0 / m, 0.0, 0.0],
        [-my / m**2, 0.0, 1.0 / m, 0.0],
        [(mx**2 + my**2) / m**2, -2 * mx / m, -2 * my / m, 1.0],
        [0.0, 0.0, 0.0, 1.0],
    ]
    grad = np.zeros((len(rows) + P - 4, P))
    grad[: len(rows), :4] = rows
    for j, name in enumerate(eqs.names[4:]):  # I_s and the motors' parameters are theta's own entries
        values[{"I_s": "wheel_spin_inertia", **_MOTOR_NAMES}[name]] = theta[4 + j]
        grad[len(rows) + j, 4 + j] = 1.0
    return values, grad


def _warn(result: Identification) -> None:
    if result.condition_number > POOR_EXCITATION:
        warnings.warn(
            f"the regressor's condition number is {result.condition_number:.3g} (columns scaled; above "
            f"{POOR_EXCITATION:g}): the input excites the robot poorly, and the standard errors are large", IdentificationWarning, stacklevel=3)  # fmt: skip
    if result.misfit > _MISFIT:
        against = ("the noise estimated in the log explains" if result.misfit_basis == "noise" else
                   f"{_RESOLUTION:.1%} of the force's rms, what a log without noise (this one) is held to")  # fmt: skip
        warnings.warn(
            f"the {result.misfit_row} residuals are {math.sqrt(result.misfit):.3g} times as large (rms) as {against}: "
            "the model or the filters miss something (an input with kinks or steps, friction, slip, a window too long "
            "for the signal), and the standard errors do not cover it", IdentificationWarning, stacklevel=3)  # fmt: skip
    if result.regressor_noise > _NOISY_REGRESSOR:
        warnings.warn(
            f"the noise in the regressor is large: {result.regressor_noise:.0%} of it in its worst direction (above "
            f"{_NOISY_REGRESSOR:.0%}), so its errors-in-variables correction is large and the estimate rests on the noise "
            "model (white velocity noise of the size estimated); a wider window, or more excitation, lowers it",
            IdentificationWarning, stacklevel=3)  # fmt: skip
    motors = result.motors
    if motors is not None and motors.electrical_misfit > _MISFIT:
        warnings.warn(
            f"the electrical residuals V - R i - k_e N omega are {math.sqrt(motors.electrical_misfit):.3g} times as large (rms) as the "
            "noise explains: the motors do something V = R i + k_e N omega misses (a current limit that binds, an inductance, "
            "voltages that are not the applied ones), and the standard errors of R and k_e do not cover it",
            IdentificationWarning, stacklevel=3)  # fmt: skip
    for name in ("mass", "inertia", "inertia_about_body", "wheel_spin_inertia", "torque_constant", "resistance", "back_emf_constant"):
        if name in result.parameters and name not in result.known and result.stderr[name] > _LARGE_STDERR * abs(result.parameters[name]):
            warnings.warn(
                f"{_WORDS[name]} = {result.parameters[name]:.6g} +- {result.stderr[name]:.2g} {_UNITS[name]}: the log hardly "
                f"determines it (a standard error over {_LARGE_STDERR:.0%} of the value, where the normal intervals are no "
                "longer to be trusted)", IdentificationWarning, stacklevel=3)  # fmt: skip


def _with_geometry(result: Identification, geo: WheelGeometry) -> Identification:
    params = {**result.parameters, "wheel_radius": geo.radius, "track": geo.track}
    errs = {**result.stderr, **geo.stderr}
    return dataclasses.replace(result, parameters=MappingProxyType(params), stderr=MappingProxyType(errs), wheel_geometry=geo)


def _with_motors(result: Identification, data: _Log, eqs: _Equations, used: slice, xs, S, c0, var_i) -> Identification:
    """The motors' estimate: k_t, b, tau_c from the joint fit, and (with voltages) R, k_e from the electrical step."""
    motors = eqs.motors
    names = ("torque_constant", "viscous_friction", "coulomb_friction")
    params = {n: result.parameters[n] for n in names}
    errs = {n: result.stderr[n] for n in names}
    el = None
    if data.voltages is not None and motors.inductance > 0:
        warnings.warn(f"the robot's motors have an inductance (L = {motors.inductance:.3g} H): the electrical step takes "
                      "V = R i + k_e N omega (L = 0), so R and k_e are not estimated", IdentificationWarning, stacklevel=3)  # fmt: skip
    elif data.voltages is not None:
        el = electrical(data.currents[used], data.voltages[used], motors.speeds(xs), S, float(c0 @ c0), c0, data.t.size, motors,
                        data.source)  # fmt: skip
        se = np.sqrt(np.maximum(np.diag(el.covariance), 0.0))
        params.update(resistance=float(el.theta[0]), back_emf_constant=float(el.theta[1]))
        errs.update(resistance=float(se[0]), back_emf_constant=float(se[1]))
    estimate = MotorEstimate(
        parameters=MappingProxyType(params), stderr=MappingProxyType(errs), nominal=motors.nominal,
        efficiency=tuple(float(g / n) for g, n in zip(motors.gain, motors.ratio)), gear_ratio=tuple(float(n) for n in motors.ratio),
        electrical_covariance=None if el is None else el.covariance, electrical_residual=None if el is None else el.residual,
        electrical_misfit=math.nan if el is None else el.misfit, electrical_condition_number=math.nan if el is None else el.condition_number,
        current_noise=check.frozen(np.sqrt(var_i)), voltage_noise=None if el is None else el.voltage_noise,
    )  # fmt: skip
    return dataclasses.replace(result, parameters=MappingProxyType({**result.parameters, **params}),
                               stderr=MappingProxyType({**result.stderr, **errs}), motors=estimate)  # fmt: skip
