"""What a log must show before its estimate is returned, each refused in the log's own words: motion and
forces (excitation), rolling without slipping, a column of the regressor per parameter that carries more
than its noise, a rank that determines theta, and a physical body."""

from __future__ import annotations

import math

import numpy as np

from .filters import _noise_variance
from .logs import _Log
from .regressor import _Equations, description

__all__: list[str] = []

_RANK_DEFICIENT = 1e8  # condition number above which theta is not determined at all: refused
_UNIDENTIFIED = 4.0  # a column whose energy is within this many standard deviations of its noise's: refused
_SLIP_SIGMAS = 6.0  # a no-slip row broken by more than this many times its noise (plus _SLIP_SHARE |xi|): refused
_SLIP_SHARE = 1e-3


def _check_excitation(data: _Log, eqs: _Equations) -> None:
    """A log whose velocity never changes, or that no force moves, determines no inertia: say so in the log's words."""
    xi = data.xi @ eqs.project  # the admissible velocity components
    if np.all(np.ptp(xi, axis=0) == 0):
        what = "constant" if np.all(np.ptp(data.tau, axis=0) == 0) else "varying"
        raise ValueError(
            f"{data.source}: velocity: constant throughout (the input tau is {what}): nothing accelerates, so the log "
            "determines no inertia; log a motion under a varying input (e.g. a sum of sinusoids on each of F_x, F_y, M_z)"
        )
    if data.currents is not None:  # the motors' torques come from their currents (tau is 0)
        if not np.any(data.currents):
            raise ValueError(f"{data.source}: currents: zero throughout, while the velocity changes: no motor drives the robot, so "
                             "the log determines neither the inertia nor the motors' constants; log the currents that moved it")  # fmt: skip
        return
    if not np.any(data.tau @ eqs.project):
        along = "" if eqs.spin is None or np.any(data.tau) else " along the directions the robot can move (the rest the wheels hold)"
        raise ValueError(
            f"{data.source}: {data.forces}: zero throughout{along}, while the velocity changes: no force excites the robot, so "
            "the log determines no inertia (zero parameters fit it exactly); log the forces that moved it (F_x, F_y, M_z "
            "in B, or the wheel torques)"
        )


def _check_rolling(data: _Log, robot) -> None:
    """A wheeled robot's log must roll without slipping, A xi = 0 (as :func:`~wmrdyn.engine.simulate.simulate`
    refuses an initial velocity that breaks it), to within the log's noise: else its velocities are not the
    robot's (a rigid body's log, one of the wrong robot, or wheels that slide), and the projected equations
    would fit them all the same."""
    S = np.asarray(description(robot).mobility, dtype=float)  # the admissible directions, xi = S z
    rows_of, label = getattr(robot, "constraint_matrix", None), getattr(robot, "_wheel_label", None)
    if callable(rows_of) and callable(label):  # (n_c, 3): the no-slip rows of the fixed wheels, named by wheel
        A = np.asarray(rows_of(), dtype=float).reshape(-1, 3)
        names = [label(i) for i in robot.constrained_wheels]
    else:  # a model of one's own: the directions its description does not admit, orthogonal to S
        A = np.linalg.svd(S)[0][:, S.shape[1] :].T
        names = [f"row {i} of A (A S = 0)" for i in range(A.shape[0])]
    if not data.has_v or not A.shape[0]:  # v not logged (0): what A xi would say is not in the log
        return
    with np.errstate(all="ignore"):
        residual = data.xi @ A.T  # (T, n_c): each constrained wheel's sideways speed [m/s]
        noise = np.sqrt(_noise_variance(data.xi) @ (A**2).T)  # (n_c,): the rows' noise, from the channels'
        scale = np.maximum(1.0, np.max(np.abs(data.xi), axis=-1))
        tol = _SLIP_SIGMAS * noise[None, :] + _SLIP_SHARE * scale[:, None]
        excess = np.abs(residual) / tol
    broken = np.any(excess > 1, axis=-1)
    if not np.any(broken):
        return
    k, j = np.unravel_index(int(np.argmax(excess)), excess.shape)
    rows = np.flatnonzero(excess[k] > 1)
    wheels = ", ".join(names[i] for i in rows[:4]) + (f" and {rows.size - 4} more" if rows.size > 4 else "")
    plural = "s" if rows.size > 1 else ""
    slips = ", ".join(f"{residual[k, i]:.3g}" for i in rows[:4])
    field, where = ("columns u, v, r", f"row {k + 1}") if data.csv else (f"{data.source}.velocity", f"sample {k}")
    nearest = [round(float(v), 6) + 0.0 for v in S @ (np.linalg.pinv(S) @ data.xi[k])]
    source = f"{data.source}: " if data.csv else ""
    raise ValueError(
        f"{source}{field}: the velocity ({', '.join(f'{v:.6g}' for v in data.xi[k])}) in {where} (t = {data.t[k]:.6g} s) breaks "
        f"the no-slip constraint{plural} of {wheels}: n . v_p = {slips} m/s, more than the log's noise allows ({tol[k, j]:.2g} "
        f"m/s: {_SLIP_SIGMAS:g} sigma + {_SLIP_SHARE:g} |xi|), the largest violation among the {int(np.sum(broken))} of "
        f"{data.t.size} samples that break it (the wheel{plural} would slide sideways; the nearest admissible velocity is "
        f"{nearest}): not a log of this robot rolling without slipping (a rigid body's log is identified without robot=)"
    )


# what each parameter's column of the regressor is made of, and the motion that excites it
_COLUMNS = {
    "m": ("the mass m", "u_dot - r v, v_dot + r u", "the log has no linear acceleration: speed the robot up and slow it down "
          "(a varying F_x or F_y), or give mass= (weighed)"),
    "m_x_bc": ("m x_bc (the centroid's x)", "-r^2, r_dot, v_dot + r u", "the log has no yaw motion to show the centroid: turn the "
               "robot at a varying rate (a varying M_z) while it accelerates"),
    "m_y_bc": ("m y_bc (the centroid's y)", "-r_dot, -r^2, -(u_dot - r v)", "the log has no yaw motion to show the centroid: turn "
               "the robot at a varying rate (a varying M_z) while it accelerates"),
    "I_B": ("I_B (the yaw inertia about B)", "r_dot", "the log has no yaw acceleration: turn the robot, at a varying rate "
            "(a varying M_z, or the wheels driven apart)"),
    "I_s": ("I_s (the wheels' spin inertia)", "H^T H xi_dot", "the wheels' spin never accelerates: speed the robot up and slow it "
            "down, or give wheel_spin_inertia="),
    "k_t": ("k_t (the motors' torque constant)", "-Sigma^T B eta N i", "the currents hardly vary: drive the motors with a varying voltage"),
    "b": ("b (the motors' viscous friction)", "Sigma^T B eta N^2 omega", "the wheels' speed hardly varies: drive them at varying speeds"),
    "tau_c": ("tau_c (the motors' Coulomb friction)", "Sigma^T B eta N s(N omega)", "the wheels' speed hardly varies: drive them at "
              "varying speeds, forward and back"),
}  # fmt: skip


def _column_evidence(Y, Jx, Jd, S, c0, c1, a: int, T: int, smooth: bool = True) -> tuple[float, float, float]:
    """What column a of the regressor carries against its noise: (its energy, the energy the velocity noise
    alone would put there, the standard deviation of the latter).

    The column, averaged over one window (``smooth``: the signal the filters follow is slow against the
    window, while most of the derivative noise is fast), has the energy sum_k sum_r col_kr^2. Noise alone
    (a column that carries no signal) gives it the mean K' |g1|^2 tr(M_a S) + |g0|^2 sum_k,c S_c |Jx_kca|^2
    (g1, g0 the derivative and value filters followed by the average, M_a = sum_r Jd_ra Jd_ra^T) and the
    variance of a sum of squares of filtered Gaussian noise, 2 L tr((M_a S)^2) (L from g1's
    autocorrelation), plus the error of the noise estimate itself (fourth differences: 2 x 2.63 / T in
    relative variance).
    """
    K = Y.shape[0]
    w = c1.size
    box = np.full(w if smooth else 1, 1.0 / (w if smooth else 1))
    g1, g0 = np.convolve(box, c1), np.convolve(box, c0)
    col = Y[:, :, a]
    if smooth:
        csum = np.cumsum(np.vstack([np.zeros((1, col.shape[1])), col]), axis=0)
        col = (csum[w:] - csum[:-w]) / w
    n = col.shape[0]
    M = np.einsum("cr,dr->cd", Jd[:, :, a], Jd[:, :, a])
    MS = M * S[None, :]
    mean = n * float(g1 @ g1) * float(np.trace(MS)) + float(g0 @ g0) * float(np.einsum("c,kcr->", S, Jx[:, :, :, a] ** 2)) * n / K
    lags = np.arange(-(g1.size - 1), g1.size)
    L = float(np.sum(np.maximum(n - np.abs(lags), 0) * np.correlate(g1, g1, "full") ** 2))
    spread = math.sqrt(2.0 * L * float(np.trace(MS @ MS)) + mean * mean * 2 * 2.63 / max(T - 4, 1))
    return float(np.sum(col**2)), mean, spread


def _check_identifiable(data: _Log, names, free, Y, Jx, Jd, S, c0, c1) -> None:
    """Refuse a parameter whose column of the regressor carries no more than its noise (see
    :func:`_column_evidence`): the condition number misses it, since a column of noise is nearly
    orthogonal to the others. A column whose energy is within :data:`_UNIDENTIFIED` standard
    deviations of what the noise alone gives is not identified by the log: named, with the motion that
    would excite it. (A column of zeros is the rank check's; a noise-free log's columns are all signal.)
    """
    for a in free:
        energy, noise, spread = _column_evidence(Y, Jx, Jd, S, c0, c1, a, data.t.size)
        if not energy > 0 or spread == 0 or energy - noise > _UNIDENTIFIED * spread:
            continue
        word, column, motion = _COLUMNS[names[a]]
        raise ValueError(
            f"{data.source}: {names[a]}: the log cannot identify {word}: its column of the regressor ({column}) carries no more "
            f"than the velocity noise puts there (energy {energy / noise:.3g} times the noise's, within {_UNIDENTIFIED:g} standard "
            f"deviations of it); {motion}"
        )


def _refuse_rank(data: _Log, eqs: _Equations, cond: float, names: list[str], null: np.ndarray) -> None:
    involved = [n for n, v in zip(names, null) if abs(v) > 0.1]
    hint = ""
    if "I_s" in involved and "m" in involved:
        HH = eqs.spin
        hint = (f"; a robot that cannot move sideways (a differential drive) determines only m + {HH[0, 0]:.6g} I_s and "
                f"I_B + {HH[2, 2]:.6g} I_s (H^T H = {np.round(HH, 6).tolist()} [1/m^2, 1/m, 1]): give mass= (weighed) "
                "or wheel_spin_inertia=")  # fmt: skip
    elif np.all(np.ptp(data.tau, axis=0) == 0):
        hint = "; the input tau is constant throughout: log a motion under a varying input"
    raise ValueError(
        f"{data.source}: tau: the log does not excite the robot enough to determine theta: the regressor's condition "
        f"number is {cond:.3g} (columns scaled; above {_RANK_DEFICIENT:g}), and {', '.join(involved)} enter only in a "
        f"combination the log cannot separate{hint}"
    )


def _check_physical(data: _Log, eqs: _Equations, params, theta, names, known) -> None:
    shown = ", ".join(f"{n} = {v:.6g}" for n, v in zip(names, theta))
    bad = []
    if not params["mass"] > 0:
        bad.append(f"m = {params['mass']:.6g} kg")
    elif not params["inertia"] > 0:
        bad.append(f"I_cz = I_B - ((m x_bc)^2 + (m y_bc)^2) / m = {params['inertia']:.6g} kg m^2")
    if bad:
        raise ValueError(
            f"{data.source}: tau: the least-squares estimate is not a physical body ({'; '.join(bad)}, from theta: {shown}); "
            "the constrained optimum would lie where no body exists (m = 0 or I_cz = 0): the log does not determine the "
            "parameters (too little excitation, too much noise, or forces the model lacks)"
            + (f"; the mass is given (m = {params['mass']:.6g} kg): check mass=" if 0 in known else "")
        )
    if "torque_constant" in params and not params["torque_constant"] > 0:
        raise ValueError(
            f"{data.source}: currents: the estimate has a torque constant k_t = {params['torque_constant']:.6g} N m/A <= 0 (theta: "
            f"{shown}): the currents do not drive the motion as the robot's motors would (check their sign, one per driven wheel "
            "in the robot's order, and the gear ratios)"
        )
    if "wheel_spin_inertia" in params and params["wheel_spin_inertia"] < 0:
        I_s = params["wheel_spin_inertia"]
        given = " with the mass given" if 0 in known else ""
        raise ValueError(
            f"{data.source}: tau: the estimate has a negative wheel spin inertia I_s = {I_s:.6g} kg m^2{given} (theta: {shown}): "
            f"the log's inertia along u is m + {eqs.spin[0, 0]:.6g} I_s = {theta[0] + eqs.spin[0, 0] * I_s:.6g} kg, "
            "less than the mass" + (": check mass=" if 0 in known else "")
        )
