"""Identification (issue 11): the regressor is the body's inverse dynamics, a noise-free log gives the
parameters back to the Savitzky-Golay filters' own error, and over 100 noisy logs (white velocity noise
of 1e-3 m/s and rad/s, 20 s under a multisine) the estimates are within 1 % / 5 mm / 3 % and their
standard errors are calibrated: the 95 % intervals cover the truth as often as the binomial law allows,
the standardized errors spread as a unit normal, and their mean shows no bias. The same checks reject
the naive covariance and the uncorrected estimate. Then the wheeled robots, the errors, the CLI."""

from __future__ import annotations

import dataclasses
import math
import subprocess
import sys
import warnings

import numpy as np
import pytest
from scipy.signal import savgol_filter
from scipy.stats import binom, chi2, t as student

import wmrdyn
from wmrdyn.identification import (
    Identification,
    IdentificationWarning,
    identify,
    inertial_parameters,
    multisine,
    regressor,
)
from wmrdyn.identification.regressor import _wheeled_equations
from wmrdyn.io.cli import main

BODY = wmrdyn.RigidBody(12.0, 0.4, (0.08, -0.03))
SIGMA = 1e-3  # velocity noise [m/s, m/s, rad/s], white, on every sample
N_LOGS = 100
NAMES = ("mass", "x_bc", "y_bc", "inertia", "inertia_about_body")
ALPHA = 1e-3  # the false-alarm rate of each calibration check when the standard errors are right


def truth(body) -> dict[str, float]:
    return {"mass": float(body.mass), "x_bc": float(body.x_bc), "y_bc": float(body.y_bc),
            "inertia": float(body.inertia), "inertia_about_body": float(body.inertia_about_body)}  # fmt: skip


def rigid_log(body=BODY, duration=20.0, tau=None, velocity=(0.5, 0.0, 0.2)) -> wmrdyn.Trajectory:
    """The issue's log: 20 s sampled at 100 Hz (RK4 at 1 ms) under a multisine on F_x, F_y, M_z."""
    tau = multisine(duration, [10.0, 10.0, 0.6], offset=[3.0, 0.0, 0.0]) if tau is None else tau
    return wmrdyn.simulate(body, duration=duration, dt=1e-3, save_every=10, tau=tau, velocity=velocity, backend="numpy", progress=False)


def with_noise(log: wmrdyn.Trajectory, rng, channels=(1.0, 1.0, 1.0)) -> wmrdyn.Trajectory:
    noise = SIGMA * rng.standard_normal(log.velocity.shape) * np.asarray(channels)
    return dataclasses.replace(log, velocity=log.velocity + noise)


@pytest.fixture(scope="module")
def clean():
    return rigid_log()


@pytest.fixture(scope="module")
def noisy_fits(clean):
    """identify() on 100 noisy copies of the clean log (only the noise differs)."""
    rng = np.random.default_rng(20240611)
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentificationWarning)  # none expected on this log
        return [identify(with_noise(clean, rng)) for _ in range(N_LOGS)]


def calibration_failures(estimates, stderrs, true, n) -> list[str]:
    """What is wrong with the standard errors of n independent estimates, at the level ALPHA each:
    the 95 % intervals cover the truth too rarely (binomial), the standardized errors z spread
    unlike a unit normal (chi-square on their variance: too wide or too narrow), or their mean is
    off zero (t test: a bias)."""
    z = (np.asarray(estimates) - true) / np.asarray(stderrs)
    failures = []
    inside = int(np.sum(np.abs(z) <= 1.959963984540054))
    if inside < binom.ppf(ALPHA / 2, n, 0.95):
        failures.append(f"coverage {inside}/{n} < {binom.ppf(ALPHA / 2, n, 0.95):.0f}")
    var = float(np.var(z, ddof=1))
    lo, hi = chi2.ppf(ALPHA / 2, n - 1) / (n - 1), chi2.ppf(1 - ALPHA / 2, n - 1) / (n - 1)
    if not lo <= var <= hi:
        failures.append(f"var(z) = {var:.3g} outside [{lo:.3g}, {hi:.3g}]")
    tstat = float(np.mean(z) / math.sqrt(var / n))
    if abs(tstat) > student.ppf(1 - ALPHA / 2, n - 1):
        failures.append(f"bias: mean z = {np.mean(z):.3g}, t = {tstat:.3g}")
    return failures


# -- the regressor ---------------------------------------------------------------------------------------


def test_the_regressor_is_the_bodys_inverse_dynamics():
    rng = np.random.default_rng(1)
    n = 50
    bodies = wmrdyn.RigidBody(rng.uniform(1, 50, n), rng.uniform(0.05, 3, n), rng.uniform(-0.4, 0.4, (n, 2)))
    xi, xi_dot = rng.normal(0, 2, (n, 3)), rng.normal(0, 3, (n, 3))
    Y = regressor(xi, xi_dot)
    assert Y.shape == (n, 3, 4)
    got = np.einsum("nij,nj->ni", Y, inertial_parameters(bodies))
    np.testing.assert_allclose(got, bodies.inverse_dynamics(xi, xi_dot), rtol=1e-13, atol=1e-12)
    # and column by column: each parameter's own contribution (a unit theta picks one column)
    for j in range(4):
        theta = np.eye(4)[j]
        assert np.all(np.isfinite(Y @ theta))
    # broadcasting: one velocity, many accelerations
    assert regressor(xi[0], xi_dot).shape == (n, 3, 4)


@pytest.mark.parametrize("make", [
    lambda c: wmrdyn.DifferentialDrive(c, 0.08, 0.2, wheel_mass=0.6, wheel_spin_inertia=0.004, wheel_yaw_inertia=0.002),
    lambda c: wmrdyn.Mecanum(c, 0.05, 0.2, 0.15, wheel_mass=0.5, wheel_spin_inertia=0.003),
    lambda c: wmrdyn.Omni3(c, 0.04, 0.25, wheel_mass=0.3, wheel_spin_inertia=0.001),
], ids=["differential", "mecanum", "omni3"])  # fmt: skip
def test_the_wheeled_regressor_is_the_robots_dynamics(make):
    robot = make(wmrdyn.RigidBody(10.0, 0.3, (0.06, 0.02)))
    eqs = _wheeled_equations(robot)
    S = robot.mobility_matrix()
    rng = np.random.default_rng(2)
    xi = rng.normal(0, 1, (20, S.shape[1])) @ S.T  # admissible velocities and accelerations
    xi_dot = rng.normal(0, 1, (20, S.shape[1])) @ S.T
    theta = np.append(inertial_parameters(robot.body), robot.wheels[0].spin_inertia)
    got = eqs.regressor(xi, xi_dot) @ theta
    # Sigma^T (D_w xi_dot + n_w): the robot's own inertia matrix and velocity terms
    want = (xi_dot @ robot.inertia_matrix().T + robot.nonlinear_forces(xi)) @ eqs.project
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)


# -- a noise-free log --------------------------------------------------------------------------------------


@pytest.mark.filterwarnings("ignore::wmrdyn.identification.IdentificationWarning")  # noise-free: the filters' own error
def test_a_noise_free_log_gives_the_parameters_to_the_filters_error(clean):
    fit = identify(clean)
    # the Savitzky-Golay derivative's own error on this log, against the exact xi_dot of the model
    w, p, dt = fit.window_samples, fit.polyorder, clean.t[1] - clean.t[0]
    exact = BODY.forward_dynamics(clean.velocity, clean.tau)[w // 2 : -(w // 2)]
    sg = savgol_filter(clean.velocity, w, p, deriv=1, delta=dt, axis=0)[w // 2 : -(w // 2)]
    rel_sg = np.max(np.abs(sg - exact)) / np.sqrt(np.mean(exact**2))
    assert rel_sg < 1e-4  # the log is smooth at the filters' scale
    true = inertial_parameters(BODY)
    rel = np.abs(fit.theta - true) / np.abs(true)
    # least squares passes a relative error of the regressor on amplified by at most its condition number
    assert np.all(rel <= fit.condition_number * rel_sg), (rel, rel_sg)
    for name, value in truth(BODY).items():
        assert fit.parameters[name] == pytest.approx(value, rel=fit.condition_number * rel_sg * 10)
    assert isinstance(fit.body, wmrdyn.RigidBody)
    np.testing.assert_allclose(fit.body.centroid, BODY.centroid, atol=1e-6)
    assert fit.condition_number < 10  # the multisine excites every parameter
    assert max(fit.noise[c] for c in "uvr") < 1e-5  # no noise found where there is none


# -- 100 noisy logs --------------------------------------------------------------------------------------


def test_every_noisy_log_recovers_m_to_1_percent_the_centroid_to_5_mm_the_inertia_to_3_percent(noisy_fits):
    true = truth(BODY)
    for fit in noisy_fits:
        p = fit.parameters
        assert abs(p["mass"] - true["mass"]) < 0.01 * true["mass"]
        assert math.hypot(p["x_bc"] - true["x_bc"], p["y_bc"] - true["y_bc"]) < 5e-3
        assert abs(p["inertia"] - true["inertia"]) < 0.03 * true["inertia"]
        assert abs(p["inertia_about_body"] - true["inertia_about_body"]) < 0.03 * true["inertia_about_body"]
        assert abs(fit.noise["u"] / SIGMA - 1) < 0.1  # the noise it assumed is the noise there was


@pytest.mark.parametrize("name", NAMES)
def test_the_standard_errors_are_calibrated_over_100_logs(noisy_fits, name):
    estimates = [f.parameters[name] for f in noisy_fits]
    stderrs = [f.stderr[name] for f in noisy_fits]
    assert calibration_failures(estimates, stderrs, truth(BODY)[name], N_LOGS) == []


def test_the_same_checks_reject_the_naive_covariance_and_the_uncorrected_estimate(noisy_fits):
    true = inertial_parameters(BODY)
    naive, plain, theta = [], [], []
    for fit in noisy_fits:
        A = regressor(fit.xi, fit.xi_dot).reshape(-1, 4)
        r = fit.residuals.reshape(-1)
        s2 = r @ r / (r.size - 4)  # sigma^2 (Y^T Y)^-1: independent residuals of equal variance
        naive.append(np.sqrt(np.diag(s2 * np.linalg.inv(A.T @ A))))
        plain.append(fit.theta - fit.bias_correction)  # least squares without the errors-in-variables term
        theta.append(fit.theta)
    naive, plain, theta = np.array(naive), np.array(plain), np.array(theta)
    stderr = np.array([np.sqrt(np.diag(f.covariance)) for f in noisy_fits])
    for j in range(4):
        assert calibration_failures(theta[:, j], stderr[:, j], true[j], N_LOGS) == []
        assert any("var(z)" in f for f in calibration_failures(theta[:, j], naive[:, j], true[j], N_LOGS))
        assert any("bias" in f for f in calibration_failures(plain[:, j], stderr[:, j], true[j], N_LOGS))
    # how far off they are, in the estimate's own spread
    spread = theta.std(axis=0)
    assert np.all(naive.mean(axis=0) / spread > 1.3)
    assert np.all(np.abs(plain.mean(axis=0) - true) / spread > 1)
    assert np.all(np.abs(theta.mean(axis=0) - true) / spread < 0.35)


def test_a_window_too_short_for_the_noise_is_flagged(clean):
    log = dataclasses.replace(clean, velocity=clean.velocity + 3e-3 * np.random.default_rng(5).standard_normal(clean.velocity.shape))
    with pytest.warns(IdentificationWarning, match="the noise in the regressor is large"):
        fit = identify(log, window=0.07)
    assert fit.window_samples == 7 and fit.regressor_noise > 0.1
    assert fit.second_order > 0.5  # the derivative noise times itself: most of the variance
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentificationWarning)
        fit = identify(log)
    assert fit.second_order < 0.5 and fit.regressor_noise < 0.01


def test_the_residuals_match_the_noise_model_and_unmodelled_friction_shows(clean, noisy_fits):
    assert all(0.8 < f.misfit < 1.5 for f in noisy_fits)  # velocity noise explains the residuals
    # viscous friction the model lacks: the log's tau is what the motors gave, 0.5 N s/m more than acted
    rubbing = dataclasses.replace(clean, tau=clean.tau + 0.5 * clean.velocity * [1.0, 1.0, 0.0])
    with pytest.warns(IdentificationWarning, match=r"the F_[xy] residuals are .* times as large .* as the noise estimated .* friction"):
        fit = identify(with_noise(rubbing, np.random.default_rng(8)))
    assert fit.misfit > 2 and fit.misfit_basis == "noise"
    assert all(f.misfit_basis == "noise" for f in noisy_fits)  # the floor moves nothing where there is noise


def test_a_noise_free_log_is_held_to_its_forces_not_to_its_rounding(clean):
    # the log's "noise" is the integrator's and the rounding's (1e-7 on the velocity): its residuals, the
    # filters' own error, would be 1.6 times it (rms), and 1e8 times on a table input's kinks; against
    # 0.1 % of the forces they are nothing
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentificationWarning)
        fit = identify(clean)
    assert fit.misfit_basis == "resolution" and fit.misfit < 1e-3
    assert "times 0.1% of the force's rms, in " in fit.summary()


@pytest.mark.parametrize("friction", [0.5, 0.01])
def test_a_noise_free_log_still_shows_a_model_error(clean, friction):
    # viscous friction the model lacks, down to residuals of 0.2 % of the forces
    rubbing = dataclasses.replace(clean, tau=clean.tau + friction * clean.velocity * [1.0, 1.0, 0.0])
    with pytest.warns(
        IdentificationWarning, match=r"the F_[xy] residuals are .* times as large \(rms\) as 0.1% of the force's rms, .* friction"
    ):
        fit = identify(rubbing)
    assert fit.misfit > 2 and fit.misfit_basis == "resolution"


def test_a_poorly_excited_parameter_is_flagged():
    # centroid at B and M_z 300 times weaker: nothing but the faint M_z turns the body, so the
    # yaw inertia shows only faintly through the noise
    weak = rigid_log(wmrdyn.RigidBody(12.0, 0.4), tau=multisine(20.0, [10.0, 10.0, 0.002], offset=[3.0, 0.0, 0.0]))
    noisy = with_noise(weak, np.random.default_rng(6))
    with pytest.warns(IdentificationWarning) as record:
        fit = identify(noisy)
    messages = " ".join(str(w.message) for w in record)
    assert "the noise in the regressor is large" in messages and fit.regressor_noise > 0.1
    assert "I_cz (about C) = " in messages and "the log hardly determines it" in messages
    assert fit.stderr["inertia"] > 0.3 * fit.parameters["inertia"]


# -- wheeled robots ----------------------------------------------------------------------------------------


def differential_drive():
    return wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.3, (0.06, 0.02)), 0.08, 0.2,
                                    wheel_mass=0.6, wheel_spin_inertia=0.004, wheel_yaw_inertia=0.002)  # fmt: skip


@pytest.fixture(scope="module")
def dd_log():
    dd = differential_drive()
    torques = multisine(20.0, [0.6, 0.6], name="wheel_torques", seed=1)
    return dd, wmrdyn.simulate(dd, duration=20.0, dt=1e-3, save_every=10, wheel_torques=torques, backend="numpy", progress=False)


@pytest.mark.filterwarnings("ignore::wmrdyn.identification.IdentificationWarning")  # noise-free: the filters' own error
def test_a_differential_drive_needs_its_mass_or_its_spin_inertia(dd_log):
    dd, log = dd_log
    with pytest.raises(ValueError, match=r"m, I_B, I_s enter only in a combination .* give mass="):
        identify(log, robot=dd)
    with pytest.raises(ValueError, match="give robot="):
        identify(log)  # a wheeled log read as a rigid body's: its lateral constraint forces are missing
    true = truth(dd.body)
    for known in ({"mass": float(dd.body.mass)}, {"wheel_spin_inertia": 0.004}):
        fit = identify(log, robot=dd, **known)
        assert fit.rows == ("F_x", "M_z")
        for name, value in true.items():
            assert fit.parameters[name] == pytest.approx(value, rel=1e-5), name
        assert fit.parameters["wheel_spin_inertia"] == pytest.approx(0.004, rel=1e-4)
        given = next(iter(known))
        assert fit.stderr[given] == 0 and fit.known == known


def test_a_differential_drives_standard_errors_are_calibrated(dd_log):
    dd, log = dd_log
    rng = np.random.default_rng(7)
    fits = [identify(with_noise(log, rng, channels=(1.0, 0.0, 1.0)), robot=dd, mass=float(dd.body.mass)) for _ in range(N_LOGS)]
    true = {**truth(dd.body), "wheel_spin_inertia": 0.004}
    for name in ("x_bc", "y_bc", "inertia", "wheel_spin_inertia"):
        estimates = [f.parameters[name] for f in fits]
        assert calibration_failures(estimates, [f.stderr[name] for f in fits], true[name], N_LOGS) == [], name


@pytest.mark.filterwarnings("ignore::wmrdyn.identification.IdentificationWarning")  # noise-free: the filters' own error
def test_a_mecanum_platform_gives_the_spin_inertia_without_help():
    # it moves sideways: its mass carries Coriolis terms that the spin inertia lacks, so they separate
    robot = wmrdyn.Mecanum(wmrdyn.RigidBody(10.0, 0.3, (0.06, 0.02)), 0.05, 0.2, 0.15, wheel_mass=0.5, wheel_spin_inertia=0.003)
    torques = multisine(10.0, [0.3] * 4, name="wheel_torques", seed=3)
    log = wmrdyn.simulate(robot, duration=10.0, dt=1e-3, save_every=10, wheel_torques=torques, backend="numpy", progress=False)
    fit = identify(log, robot=robot)
    assert fit.rows == ("F_x", "F_y", "M_z")
    for name, value in {**truth(robot.body), "wheel_spin_inertia": 0.003}.items():
        assert fit.parameters[name] == pytest.approx(value, rel=1e-4), name


@pytest.mark.filterwarnings("ignore::wmrdyn.identification.IdentificationWarning")  # noise-free: the filters' own error
@pytest.mark.parametrize(
    "torques", ["wheel_torques_0,wheel_torques_1", "wheel_torques_left,wheel_torques_right"]
)  # numbered, or named by the wheels
def test_a_wheeled_csv_of_wheel_torques(dd_log, tmp_path, torques):
    dd, log = dd_log
    path = tmp_path / "dd.csv"
    w = log.extra["wheel_torques"]
    np.savetxt(path, np.column_stack([log.t, log.velocity[:, 0], log.velocity[:, 2], w]), delimiter=",",
               header=f"t,u,r,{torques}", comments="", fmt="%.17g")  # fmt: skip
    fit = identify(path, robot=dd, mass=float(dd.body.mass))
    ref = identify(log, robot=dd, mass=float(dd.body.mass))
    np.testing.assert_allclose(fit.theta, ref.theta, rtol=1e-9)


# -- DC motors: the torque constant and the friction with the inertia, R and k_e from the voltages ------------


MOTOR = dict(torque_constant=0.05, resistance=1.5, back_emf_constant=0.055, viscous_friction=2e-4, coulomb_friction=8e-3)


def motor_drive(**changes):
    motor = wmrdyn.DCMotor(MOTOR["torque_constant"], MOTOR["resistance"], 24.0, back_emf_constant=MOTOR["back_emf_constant"],
                           gear_ratio=20.0, efficiency=0.9, viscous_friction=MOTOR["viscous_friction"],
                           coulomb_friction=MOTOR["coulomb_friction"], friction_speed=2.0, **changes)  # fmt: skip
    return wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.3, (0.06, 0.02)), 0.08, 0.2, wheel_mass=0.6, wheel_spin_inertia=0.004,
                                    wheel_yaw_inertia=0.002, actuators=motor)  # fmt: skip


@pytest.fixture(scope="module")
def motor_log():
    """10 s under multisine voltages that keep the wheels turning forward (the smooth Coulomb law away from its
    switch), the table at 0.1 ms (smooth to the filters), from near the steady speed; its first 0.5 s left out."""
    dd = motor_drive()
    volts = multisine(10.0, [3.0, 3.0], offset=[8.0, 8.0], name="wheel_voltages", seed=3, dt=1e-4)
    traj = wmrdyn.simulate(dd, duration=10.0, dt=1e-3, save_every=10, wheel_voltages=volts, velocity=(0.55, 0.0, 0.0),
                           backend="numpy", progress=False)  # fmt: skip
    return dd, wmrdyn.Log.from_trajectory(traj).window(0.5, 10.0)


def motor_truth(dd):
    return {**{k: v for k, v in truth(dd.body).items() if k != "mass"}, **MOTOR}


def test_a_noise_free_log_of_currents_and_voltages_gives_the_motors_and_the_inertia(motor_log):
    dd, log = motor_log
    assert log.currents is not None and log.voltages is not None
    fit = identify(log, robot=dd, mass=float(dd.body.mass), wheel_spin_inertia=0.004, window=0.1)
    assert fit.theta_names[-3:] == ("k_t", "b", "tau_c") and fit.motors is not None
    for name, value in motor_truth(dd).items():
        assert fit.parameters[name] == pytest.approx(value, rel=1e-6), name
    assert fit.motors.nominal == MOTOR and fit.motors.efficiency == (0.9, 0.9) and fit.motors.gear_ratio == (20.0, 20.0)
    assert "k_t (motors)" in fit.summary() and "(nominal 0.05, " in fit.motors.summary()
    # the wheel torques the currents give are what moved it: the logged ones fit the same body
    torques = identify(log, robot=dd, mass=float(dd.body.mass), wheel_spin_inertia=0.004, window=0.1, motors=False)
    assert torques.motors is None and "torque_constant" not in torques.parameters
    np.testing.assert_allclose(fit.tau, torques.tau, rtol=1e-5, atol=1e-5 * np.abs(torques.tau).max())


def test_the_motors_standard_errors_hold_the_truth_over_40_noise_draws(motor_log):
    # white noise on the velocity (1e-3), the currents (1e-2 A of about 0.75 A rms) and the voltages (5 mV): each
    # 95 % interval holds the truth in 34 to 40 of the 40 draws (measured: 37 to 40), and 90 % of all of them
    dd, clean = motor_log
    true = motor_truth(dd)
    hits = dict.fromkeys(true, 0)
    for seed in range(40):
        rng = np.random.default_rng(seed)
        log = dataclasses.replace(clean, velocity=clean.velocity + SIGMA * rng.standard_normal(clean.velocity.shape),
                                  currents=clean.currents + 1e-2 * rng.standard_normal(clean.currents.shape),
                                  voltages=clean.voltages + 5e-3 * rng.standard_normal(clean.voltages.shape), wheel_rates=None)  # fmt: skip
        with warnings.catch_warnings():
            warnings.simplefilter("error", IdentificationWarning)  # none expected: the noise explains the residuals
            fit = identify(log, robot=dd, mass=float(dd.body.mass), wheel_spin_inertia=0.004)
        interval = fit.interval(0.95)
        for name, value in true.items():
            hits[name] += interval[name][0] <= value <= interval[name][1]
    assert all(h >= 34 for h in hits.values()), hits
    assert sum(hits.values()) >= 0.9 * 40 * len(hits), hits


def test_the_motors_need_their_scale_and_their_currents(motor_log):
    dd, log = motor_log
    with pytest.raises(ValueError, match=r"mass, wheel_spin_inertia: the forces come from the motors' currents .* got mass: give both"):
        identify(log, robot=dd, mass=float(dd.body.mass))
    plain = differential_drive()
    with pytest.raises(ValueError, match=r"robot: the log's currents are fitted to the robot's DC motors \(actuators=\), which it lacks"):
        identify(log, robot=plain, mass=11.2, wheel_spin_inertia=0.004, motors=True)
    assert identify(log, robot=plain, mass=11.2, wheel_spin_inertia=0.004, window=0.1).motors is None  # no motors: the torques
    with pytest.raises(ValueError, match="motors: the motors' constants are estimated from a wmrdyn.Log with currents"):
        identify(dataclasses.replace(log, currents=None), robot=dd, mass=11.2, motors=True)
    with pytest.raises(TypeError, match="motors: expected True, False or None"):
        identify(log, robot=dd, mass=11.2, motors="yes")
    with pytest.raises(ValueError, match="currents: zero throughout"):
        identify(dataclasses.replace(log, currents=np.zeros_like(log.currents)), robot=dd, mass=11.2, wheel_spin_inertia=0.004)
    with pytest.raises(ValueError, match=r"currents: the estimate has a torque constant k_t = -0\.05"):
        identify(dataclasses.replace(log, currents=-log.currents, voltages=None), robot=dd, mass=11.2, wheel_spin_inertia=0.004,
                 window=0.1)  # fmt: skip
    # R and k_e come from the voltages: without them, k_t and the friction alone
    fit = identify(dataclasses.replace(log, voltages=None), robot=dd, mass=11.2, wheel_spin_inertia=0.004, window=0.1)
    assert "resistance" not in fit.parameters and fit.parameters["torque_constant"] == pytest.approx(0.05, rel=1e-6)


def test_cli_a_csv_of_currents_and_voltages_gives_the_motors(motor_log, tmp_path, capsys):
    from wmrdyn.io.scenario import template

    dd, log = motor_log
    rng = np.random.default_rng(5)
    columns = {"t": log.t, "u": log.velocity[:, 0] + SIGMA * rng.standard_normal(log.t.size), "r": log.velocity[:, 2]
               + SIGMA * rng.standard_normal(log.t.size)}  # fmt: skip
    for j, side in enumerate(("left", "right")):
        columns[f"motor_currents_{side}"] = log.currents[:, j] + 1e-2 * rng.standard_normal(log.t.size)
        columns[f"motor_voltages_{side}"] = log.voltages[:, j]
    path = tmp_path / "run.csv"
    np.savetxt(path, np.column_stack(list(columns.values())), delimiter=",", header=",".join(columns), comments="", fmt="%.17g")
    toml = (template("differential-drive").replace("wheel_radius = 0.06 ", "wheel_radius = 0.08 ").replace("half_track = 0.18 ", "half_track = 0.2 ")
            + "\n[actuators]\ntorque_constant = 0.05\nresistance = 1.5\nvoltage_limit = 24.0\ngear_ratio = 20.0\nefficiency = 0.9\n"
            "friction_speed = 2.0\n")  # fmt: skip
    (tmp_path / "dd.toml").write_text(toml)
    args = ["identify", str(path), "--scenario", str(tmp_path / "dd.toml"), "--mass", "11.2"]
    assert main(args) == 2
    assert "give both --mass (weighed) and --wheel-spin-inertia" in capsys.readouterr().err
    assert main([*args, "--wheel-spin-inertia", "0.004"]) == 0
    out = capsys.readouterr().out
    for word in (
        "k_t (motors)",
        "b (motors, at the shaft)",
        "tau_c (motors, at the shaft)",
        "R (motors, electrical)",
        "k_e (motors, electrical)",
    ):
        assert word in out, word
    assert main([*args, "--no-motors"]) == 2  # no wheel torques in the file: nothing to fit without the motors
    assert "wheel_torques" in capsys.readouterr().err


# -- the result --------------------------------------------------------------------------------------------


def test_the_result_is_immutable_and_reads_well(clean, tmp_path):
    fit = identify(with_noise(clean, np.random.default_rng(9)))
    assert isinstance(fit, Identification)
    with pytest.raises(dataclasses.FrozenInstanceError):
        fit.body = BODY
    for arr in (fit.theta, fit.covariance, fit.tau, fit.tau_fit, fit.xi, fit.xi_dot, fit.t):
        assert not arr.flags.writeable
    with pytest.raises(TypeError):
        fit.parameters["mass"] = 1.0
    with pytest.raises(TypeError):
        fit.stderr["mass"] = 1.0
    assert fit.theta_names == ("m", "m_x_bc", "m_y_bc", "I_B")
    np.testing.assert_allclose(fit.covariance, fit.covariance.T)
    assert fit.stderr["mass"] == pytest.approx(math.sqrt(fit.covariance[0, 0]))
    assert fit.tau.shape == fit.tau_fit.shape == (len(fit.t), 3)
    lo, hi = fit.interval(0.95)["mass"]
    assert lo < fit.parameters["mass"] < hi and hi - lo == pytest.approx(2 * 1.959964 * fit.stderr["mass"], rel=1e-5)
    text = repr(fit)
    assert text.startswith(f"Identification(mass={fit.parameters['mass']:.6g}+-{fit.stderr['mass']:.2g}, x_bc=")
    assert f"condition_number={fit.condition_number:.3g})" in text
    summary = fit.summary()
    assert "m " in summary and "+-" in summary and "I_cz (about C)" in summary and "I_bz (about B)" in summary
    # a CSV path gives the same numbers as the Trajectory it was written from
    noisy = with_noise(clean, np.random.default_rng(9))
    noisy.to_csv(tmp_path / "log.csv")
    np.testing.assert_array_equal(identify(tmp_path / "log.csv").theta, identify(noisy).theta)


# -- errors ----------------------------------------------------------------------------------------------


def _csv(tmp_path, header, rows):
    path = tmp_path / "log.csv"
    np.savetxt(path, rows, delimiter=",", header=header, comments="", fmt="%.17g")
    return path


def test_errors_name_the_field(clean, tmp_path):
    short = dataclasses.replace(clean, t=clean.t[:30], pose=clean.pose[:30], velocity=clean.velocity[:30],
                                tau=clean.tau[:30], kinetic_energy=clean.kinetic_energy[:30])  # fmt: skip
    with pytest.raises(ValueError, match=r"log: t: the log has 30 samples .* fewer than twice the Savitzky-Golay window of 25"):
        identify(short)
    assert identify(short, window=0.11).window_samples == 11  # a shorter window fits it

    bad = clean.velocity.copy()
    bad[17, 1] = np.nan
    with pytest.raises(ValueError, match=r"log.velocity\[:, 1\] \(v\): non-finite value nan at sample 17"):
        identify(dataclasses.replace(clean, velocity=bad))

    table = np.column_stack([clean.t, clean.velocity, clean.tau])
    path = _csv(tmp_path, "t,u,v,r,Fx,Fy", table[:, :6])
    with pytest.raises(ValueError, match=r"log.csv: missing column Mz"):
        identify(path)
    table[40, 6] = np.inf
    path = _csv(tmp_path, "t,u,v,r,Fx,Fy,Mz", table)
    with pytest.raises(ValueError, match=r"column Mz: non-finite value inf in row 41 \(t = 0.4 s\)"):
        identify(path)

    uneven = clean.t.copy()
    uneven[100:] += 0.003
    with pytest.raises(ValueError, match=r"log: t: the samples are not evenly spaced"):
        identify(dataclasses.replace(clean, t=uneven))

    with pytest.raises(ValueError, match=r"window: 0.03 s is 3 samples .* fewer than polyorder \+ 2 = 7"):
        identify(clean, window=0.03)
    with pytest.raises(ValueError, match="polyorder: expected an integer from 2 to 10"):
        identify(clean, polyorder=1.5)
    with pytest.raises(ValueError, match="mass: expected a value > 0"):
        identify(clean, mass=-1.0)
    with pytest.raises(TypeError, match="log: expected a Trajectory or the path of a CSV file"):
        identify(np.zeros((10, 7)))


def test_a_log_that_does_not_excite_is_refused(tmp_path):
    # at rest under no input: nothing moves
    rest = rigid_log(duration=2.0, tau=[0.0, 0.0, 0.0], velocity=(0.0, 0.0, 0.0))
    with pytest.raises(ValueError, match=r"velocity: constant throughout \(the input tau is constant\)"):
        identify(rest)
    # a constant push straight ahead through the centroid: u grows, r stays 0, so nothing shows x_bc or I_B
    centred = wmrdyn.RigidBody(12.0, 0.4)
    push = rigid_log(centred, duration=2.0, tau=[5.0, 0.0, 0.0], velocity=(0.0, 0.0, 0.0))
    with pytest.raises(
        ValueError, match=r"tau: the log does not excite .*m_x_bc, I_B enter only in a combination.* the input tau is constant"
    ):
        identify(push)


def test_an_unphysical_estimate_is_refused(clean):
    # the forces of a body with negative mass: the unconstrained least squares says m < 0
    flipped = dataclasses.replace(clean, tau=-clean.tau)
    with pytest.raises(ValueError, match=r"tau: the least-squares estimate is not a physical body \(m = -12"):
        identify(flipped)


# -- the command line --------------------------------------------------------------------------------------


@pytest.fixture(scope="module")
def noisy_csv(clean, tmp_path_factory):
    path = tmp_path_factory.mktemp("cli") / "log.csv"
    with_noise(clean, np.random.default_rng(11)).to_csv(path)
    return path


def test_cli_prints_the_estimate_with_its_uncertainty_and_writes_the_fit(noisy_csv, tmp_path, capsys):
    png = tmp_path / "fit.png"
    assert main(["identify", str(noisy_csv), "--plot", str(png)]) == 0
    out, err = capsys.readouterr()
    assert err == ""
    fit = identify(noisy_csv)
    assert f"m               = {fit.parameters['mass']:.6g} +- {fit.stderr['mass']:.2g} kg" in out
    assert f"x_bc            = {fit.parameters['x_bc']:.6g} +- {fit.stderr['x_bc']:.2g} m" in out
    assert f"condition number of the regressor (columns scaled): {fit.condition_number:.3g}" in out
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert not list(tmp_path.glob(".fit.png*"))
    assert main(["identify", str(noisy_csv), "--window", "0.31", "--mass", "12"]) == 0
    out = capsys.readouterr().out
    assert "31 samples" in out and "m               = 12 +- 0 kg  (given)" in out


@pytest.mark.parametrize("args, message", [
    (["--window", "0.03"], "--window 0.03 s is 3 samples"),
    (["--window", "-1"], "argument --window: expected a number > 0"),
    (["--polyorder", "x"], "argument --polyorder: expected an integer from 2 to 10"),
    (["--plot", "fit.txt"], "--plot fit.txt: expected a file ending in .png, .pdf, .svg"),
    (["--plot", "nowhere/fit.png"], "the folder nowhere does not exist"),
], ids=["short-window", "negative-window", "polyorder", "plot-format", "plot-folder"])  # fmt: skip
def test_cli_usage_errors_exit_2_with_one_line(noisy_csv, tmp_path, capsys, monkeypatch, args, message):
    monkeypatch.chdir(tmp_path)
    assert exit_status(["identify", str(noisy_csv), *args]) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err, err
    assert list(tmp_path.iterdir()) == []


def exit_status(argv) -> int:
    """main()'s status, or the one argparse exits with."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def test_cli_bad_logs_exit_2_naming_the_column(tmp_path, capsys):
    path = _csv(tmp_path, "t,u,v,Fx,Fy,Mz", np.zeros((100, 6)))
    assert main(["identify", str(path)]) == 2
    err = capsys.readouterr().err
    assert "missing column r" in err and len(err.strip().splitlines()) == 1
    assert main(["identify", str(tmp_path / "none.csv")]) == 2
    assert "none.csv: no such file" in capsys.readouterr().err


def test_cli_a_failed_plot_leaves_nothing(noisy_csv, tmp_path, capsys, monkeypatch):
    from matplotlib.figure import Figure

    def fail(self, *a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(Figure, "savefig", fail)
    assert main(["identify", str(noisy_csv), "--plot", str(tmp_path / "fit.png")]) == 1
    assert "cannot write the plot" in capsys.readouterr().err
    assert list(tmp_path.iterdir()) == []


@pytest.mark.filterwarnings("ignore::wmrdyn.identification.IdentificationWarning")
def test_cli_a_wheeled_log_with_its_scenario(dd_log, tmp_path, capsys):
    from wmrdyn.io.scenario import template

    dd, log = dd_log
    toml = (
        template("differential-drive")
        .replace("wheel_radius = 0.06 ", "wheel_radius = 0.08 ")
        .replace("half_track = 0.18 ", "half_track = 0.2 ")
    )
    (tmp_path / "dd.toml").write_text(toml)
    log.to_csv(tmp_path / "dd.csv")
    args = ["identify", str(tmp_path / "dd.csv"), "--scenario", str(tmp_path / "dd.toml")]
    assert main(args) == 2
    assert "give --mass (weighed) or --wheel-spin-inertia" in capsys.readouterr().err
    assert main([*args, "--mass", str(float(dd.body.mass))]) == 0
    out = capsys.readouterr().out
    assert "I_s (each wheel)  = 0.0040002" in out and "m                 = 11.2 +- 0 kg  (given)" in out
    assert main(["identify", str(tmp_path / "dd.csv")]) == 2
    assert "a wheeled robot's log: give --scenario FILE.toml" in capsys.readouterr().err


def test_the_docs_command_line_sequence_runs_from_nothing_and_prints_what_the_docs_show(tmp_path, monkeypatch, capsys):
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "identification.md").read_text(encoding="utf-8")
    block = re.search(r"```sh\n(wmrdyn scenario --robot differential-drive .*?)```", doc, flags=re.S).group(1)
    shown = re.search(r"be weighed\. It prints\n\n```text\n(.*?)```", doc, flags=re.S).group(1)
    monkeypatch.chdir(tmp_path)
    lines = [line.split("#")[0].split() for line in block.strip().splitlines()]
    assert [words[:2] for words in lines] == [["wmrdyn", "scenario"], ["wmrdyn", "simulate"], ["wmrdyn", "identify"]]
    for words in lines:
        args, target = (words[1 : words.index(">")], words[words.index(">") + 1]) if ">" in words else (words[1:], None)
        assert main(args) == 0, args
        out, err = capsys.readouterr()
        assert "warning" not in err, err  # a noise-free log: nothing to warn of
        if target is not None:
            Path(target).write_text(out)
    assert out == shown


def test_cli_help_and_no_traceback(tmp_path):
    run = subprocess.run([sys.executable, "-m", "wmrdyn", "identify", "--help"], capture_output=True, text=True)
    assert run.returncode == 0 and "--plot FIT.png" in run.stdout and "--window SECONDS" in run.stdout
    bad = tmp_path / "bad.csv"
    bad.write_text("t,u,v,r,Fx,Fy,Mz\n0,1,2,3,4,5,x\n")
    run = subprocess.run([sys.executable, "-m", "wmrdyn", "identify", str(bad)], capture_output=True, text=True)
    assert run.returncode == 2 and "Traceback" not in run.stderr and "not a table of numbers" in run.stderr


# -- the docs and the benchmark ----------------------------------------------------------------------------


def test_the_docs_example_runs_and_prints_what_the_docs_show(tmp_path, monkeypatch, capsys):
    import re
    from pathlib import Path

    doc = (Path(__file__).resolve().parents[1] / "docs" / "identification.md").read_text(encoding="utf-8")
    code = re.search(r"```python\n(.*?)```", doc, flags=re.S).group(1)
    shown = re.search(r"prints\n\n```text\n(.*?)```", doc, flags=re.S).group(1)
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("WMRDYN_BACKGROUND_COMPILE", "0")
    exec(compile(code, "docs/identification.md", "exec"), {})
    out = capsys.readouterr().out
    assert out.startswith(shown), out


def test_the_benchmark_script_runs(tmp_path):
    from pathlib import Path

    script = Path(__file__).resolve().parents[1] / "benchmarks" / "identification.py"
    env = {**__import__("os").environ, "PYTHONPATH": str(Path(wmrdyn.__file__).parents[1])}
    run = subprocess.run([sys.executable, str(script), "--logs", "4", "--figures", str(tmp_path)],
                         capture_output=True, text=True, env=env, timeout=120)  # fmt: skip
    assert run.returncode == 0, run.stderr
    assert "| covariance of theta |" in run.stdout and "## Other windows" in run.stdout and "## Harder cases" in run.stdout
    assert {p.name for p in tmp_path.iterdir()} == {"identification_fit.png", "identification_coverage.png"}
