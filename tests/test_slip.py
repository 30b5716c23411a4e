"""Wheels that slip (``ground=`` a tyre law; wmrdyn.wheeled.slip_dynamics) against what does not come
from the code:

- the rate against a direct NumPy evaluation (each wheel's contact velocity from the wheels' rolling
  and no-slip rows, the law's forces, and the composite body's own forward dynamics);
- the limit: as the tyres stiffen, the trajectory converges to ideal rolling's, the error falling at
  least as 1/stiffness (differential drive, mecanum, car-like);
- the linear single-track model's steady-state yaw-rate gain and understeer gradient (closed form);
- the power balance dT/dt = w . omega + tau . xi - sum P_j with every P_j >= 0;
- starting from rest, braking and reversing stay finite under every law;
- the static normal loads (closed form for three supports) and the refusals.
"""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import fsolve

import wmrdyn
from wmrdyn import Coulomb, FixedWheel, LinearTyre, MagicFormula, RigidBody, SteerableWheel, WheeledRobot
from wmrdyn.engine.protocol import HAVE_NUMBA
from wmrdyn.wheeled import slip_dynamics as sl
from wmrdyn.wheeled import tyres
from wmrdyn.wheeled.wheels import _no_slip, _rolling

OPTS = dict(wheel_mass=0.5, wheel_spin_inertia=2e-3, wheel_yaw_inertia=1e-3)
CHASSIS = RigidBody(10.0, 0.5, (0.0, 0.0))
BACKEND = "numba" if HAVE_NUMBA else "numpy"


def _robots(ground):
    body = RigidBody(10.0, 0.5, (0.05, 0.02))
    return {
        "differential drive": wmrdyn.DifferentialDrive(CHASSIS, 0.06, 0.2, ground=ground, **OPTS),
        "mecanum": wmrdyn.Mecanum(body, 0.05, 0.2, 0.15, ground=ground, **OPTS),
        "car-like": wmrdyn.CarLike(body, 0.06, 0.5, 0.2, ground=ground, **OPTS),
    }


def _reference_rate(robot, y, u):
    """y_dot of one state by hand: contact velocities from the wheel rows, forces from the law's public
    ``forces``, xi_dot from the composite body's ``forward_dynamics``."""
    k, n_in = robot.steering_size, robot.n_inputs
    xi, s = y[3:6], y[6 : 6 + k]
    omega = y[6 + k :]
    w, tau, s_dot = u[:n_in], u[n_in : n_in + 3], u[n_in + 3 :]
    beta = robot.steering_angles(s) if k else np.zeros(0)
    ground = [i for i, wh in enumerate(robot.wheels) if not wh.is_castor]
    Fz = sl.normal_loads(robot)[0]
    total = tau.astype(float).copy()
    spins = []
    for j, i in enumerate(ground):
        wheel = robot.wheels[i]
        theta = robot._alpha[i] + (beta[robot._steerable.index(i)] if i in robot._steerable else 0.0) + robot._rate_offset[i]
        vx = _rolling(wheel.x, wheel.y, theta) @ xi
        vy = _no_slip(wheel.x, wheel.y, theta) @ xi
        tread = robot._rate_scale[i] * omega[j]
        law = robot.ground[j] if isinstance(robot.ground, tuple) else robot.ground
        kappa, alpha, vref = tyres.slip(vx, vy, tread, float(law.parameters()[-1]))
        if wheel.kind == "swedish":
            alpha = 0.0
        Fx, Fy = law.forces(kappa, alpha, Fz[j], vref)
        c, sn = np.cos(theta), np.sin(theta)
        bx, by = c * Fx - sn * Fy, sn * Fx + c * Fy
        total += [bx, by, wheel.x * by - wheel.y * bx]
        torque = w[robot._driven.index(i)] if i in robot._driven else 0.0
        spins.append((torque - robot._rate_scale[i] * Fx) / wheel.spin_inertia)
    if k:
        total[2] -= robot._yaw @ robot._beta_accels(s, s_dot, np.zeros(k))
    xi_dot = robot.body.forward_dynamics(xi, total)
    psi = y[2]
    eta_dot = [np.cos(psi) * xi[0] - np.sin(psi) * xi[1], np.sin(psi) * xi[0] + np.cos(psi) * xi[1], xi[2]]
    return np.concatenate([eta_dot, xi_dot, s_dot, spins])


@pytest.mark.parametrize("name", ["differential drive", "mecanum", "car-like"])
@pytest.mark.parametrize(
    "law", [LinearTyre(12.0, 9.0, friction=0.9), MagicFormula(10, 1.9, 1.0, 0.97, lateral=(8, 1.3, 0.9, -0.5)), Coulomb(0.8)]
)
def test_the_rate_is_the_forces_on_the_body_and_the_wheels(name, law):
    robot = _robots(law)[name]
    Z, P = sl.layout(robot), sl.parameters(robot)
    module = sl.specialized(Z)
    rng = np.random.default_rng(0)
    k, n_g = robot.steering_size, len(robot.wheels)
    for _ in range(5):
        y = np.concatenate([rng.normal(size=3), rng.normal(size=3) * [1.0, 0.5, 1.0], rng.uniform(-0.4, 0.4, k), rng.normal(size=n_g) * 15])
        u = np.concatenate([rng.normal(size=robot.n_inputs), rng.normal(size=3), rng.normal(size=k)])
        du = np.zeros_like(u)
        got = np.array(module.rate(Z, tuple(P[0]), tuple(y), tuple(u), tuple(du), np.cos(y[2]), np.sin(y[2])), dtype=float)
        ref = _reference_rate(robot, y, u)
        np.testing.assert_allclose(got, ref, rtol=1e-12, atol=1e-12 * np.max(np.abs(ref)))


@pytest.mark.parametrize("name", ["differential drive", "mecanum", "car-like"])
def test_the_rate_takes_the_arctangent_of_the_slip_only_for_the_laws_that_use_alpha(name, monkeypatch):
    """Coulomb takes tan(alpha) = v_y / v_ref itself (``tyres.coulomb_forces``): a robot on it evaluates
    its rate without one arctangent (they cost a tyre robot's kernels most of an evaluation), the linear
    law takes one a wheel (none on a Mecanum's free rollers, whose slip angle is 0 but still its
    arctangent's). The counted rate gives the same numbers as the uncounted one."""
    calls = []
    arctan = np.arctan

    def counted(x):
        calls.append(x)
        return arctan(x)

    rng = np.random.default_rng(4)
    for law, per_wheel in ((Coulomb(0.8), 0), (LinearTyre(12.0, 9.0, friction=0.9), 1)):
        robot = _robots(law)[name]
        Z, P = sl.layout(robot), sl.parameters(robot)
        module = sl.specialized(Z)
        k, n_g = robot.steering_size, len(robot.wheels)
        y = np.concatenate([rng.normal(size=6), rng.uniform(-0.4, 0.4, k), rng.normal(size=n_g) * 15])
        u = np.concatenate([rng.normal(size=robot.n_inputs), rng.normal(size=3), rng.normal(size=k)])
        args = (Z, tuple(P[0]), tuple(y), tuple(u), tuple(np.zeros_like(u)), np.cos(y[2]), np.sin(y[2]))
        plain = module.rate(*args)
        calls.clear()
        with monkeypatch.context() as m:
            m.setattr(np, "arctan", counted)
            got = module.rate(*args)
        assert len(calls) == per_wheel * n_g, (type(law).__name__, len(calls))
        np.testing.assert_array_equal(np.array(got, dtype=float), np.array(plain, dtype=float))


@pytest.mark.filterwarnings("ignore:dt.*stable step:RuntimeWarning")  # the estimate is at rest; these robots move
@pytest.mark.parametrize("name", ["differential drive", "mecanum", "car-like"])
def test_stiffening_tyres_converge_to_ideal_rolling(name):
    """The same robot, torques and start under LinearTyre of stiffness 10, 100, 1000 (per unit load):
    the pose after 0.5 s approaches ideal rolling's, the error falling at least as 1/stiffness."""
    stiff = np.array([10.0, 100.0, 1000.0])
    ideal = _robots(None)[name]
    robot = _robots(None)[name]
    chassis = RigidBody(np.full(3, robot.chassis.mass), np.full(3, robot.chassis.inertia), np.broadcast_to(robot.chassis.centroid, (3, 2)))
    slipping = type(robot)(
        chassis, *[getattr(robot, p) for p in robot._params[:-3]], ground=LinearTyre(stiff, stiff, min_speed=0.01), **OPTS
    )
    S = ideal.mobility_matrix()
    xi0 = S @ (S.T @ np.array([0.6, 0.1, 0.5]))
    w = 0.05 * np.arange(1, ideal.n_inputs + 1)
    kw = dict(duration=0.5, velocity=xi0, wheel_torques=w, save_every=0, progress=False)
    if ideal.steering_size:
        kw["steering_rates"] = [0.2]
    # ideal rolling is not stiff: RK4 at 1e-4 s on the twin is exact to rounding here (and compiles nothing);
    # the tyres, at 1000 per unit load, are: at 1e-5 s, in kernels that other checks compile too (the
    # differential drive's RK4, this module's; the mecanum's and the car's ROS2, whose error of order 2 is
    # far below the smallest slip error here, which test_kernels' compiled records check and test_ros2's
    # steered car compile)
    ref = wmrdyn.simulate_batch(ideal, dt=1e-4, method="rk4", backend="numpy", **kw)
    got = wmrdyn.simulate_batch(slipping, dt=1e-5, method="rk4" if name == "differential drive" else "ros2", backend=BACKEND, **kw)
    err = np.linalg.norm(got.pose[:, -1, :2] - ref.pose[0, -1, :2], axis=-1)
    assert np.all(np.isfinite(err)) and err[0] > 1e-4, err
    assert err[1] <= 0.2 * err[0] and err[2] <= 0.2 * err[1], err


def test_single_track_steady_state_yaw_gain_and_understeer_gradient():
    """A rear FixedWheel and a front SteerableWheel on the centreline, LinearTyre front and rear with
    different cornering stiffness: the model's steady state (rate = 0 at a held speed u, the drag taken
    by a force tau_x) against r / delta = u / (L + K_us u^2), K_us = (m / L) (l_r / C_f - l_f / C_r)."""
    m, lf, lr = 20.0, 0.3, 0.5
    L = lf + lr
    wheel = dict(mass=0.0, spin_inertia=1e-3)
    robot = WheeledRobot(
        RigidBody(m, 1.5),
        [FixedWheel((-lr, 0.0), 0.0, 0.1, **wheel), SteerableWheel((lf, 0.0), 0.0, 0.1, driven=False, **wheel)],
        ground=[LinearTyre(20.0, 9.0), LinearTyre(20.0, 6.0)],
    )  # fmt: skip  (rear, front: understeer)
    g = robot.gravity
    Fzr, Fzf = m * g * lf / L, m * g * lr / L
    np.testing.assert_allclose(sl.normal_loads(robot)[0], [Fzr, Fzf], rtol=1e-12)
    Cr, Cf = 9.0 * Fzr, 6.0 * Fzf  # [N/rad]
    K_us = (m / L) * (lr / Cf - lf / Cr)
    Z, P = sl.layout(robot), tuple(sl.parameters(robot)[0])
    module = sl.specialized(Z)
    delta = 0.005
    gains = []
    for speed in (1.0, 3.0):

        def residual(x):
            v, r, wr, wf, fx = x
            y = (0.0, 0.0, 0.0, speed, v, r, delta, wr, wf)
            u = (0.0, fx, 0.0, 0.0, 0.0)
            d = module.rate(Z, P, y, u, (0.0,) * 5, 1.0, 0.0)
            return [d[3], d[4], d[5], d[7], d[8]]

        v, r, *_ = fsolve(residual, [0.0, speed * delta / L, speed / 0.1, speed / 0.1, 0.0], xtol=1e-14)
        assert np.max(np.abs(residual([v, r, *_]))) < 1e-9
        gains.append(r / delta)
        assert r / delta == pytest.approx(speed / (L + K_us * speed**2), rel=1e-3)
    # the understeer gradient from the two speeds: L + K u^2 = u / gain
    u1, u2 = 1.0, 3.0
    K_fit = (u2 / gains[1] - u1 / gains[0]) / (u2**2 - u1**2)
    assert K_fit == pytest.approx(K_us, rel=1e-3) and K_us > 0
    # and as a user would run it: coasting at u with the steering held, the default method (ROS2 at
    # this step, past the tyres' stable explicit step), the yaw rate after 4 s against the closed form
    for speed in (1.0, 3.0):
        res = wmrdyn.simulate(robot, duration=4.0, dt=1e-3, velocity=(speed, 0.0, speed * delta / L), steering=[delta],
                              save_every=4000, backend="numpy", progress=False)  # fmt: skip
        u, _, r = res.velocity[-1]
        assert r / delta == pytest.approx(u / (L + K_us * u**2), rel=1e-4)


@pytest.mark.parametrize(
    "law", [LinearTyre(15.0, 12.0, friction=0.8), MagicFormula(10, 1.9, 0.9, 0.97), Coulomb(0.7)], ids=["linear", "mf", "coulomb"]
)
def test_power_balance_and_dissipation_never_negative(law):
    robot = _robots(law)["car-like"]
    res = wmrdyn.simulate(robot, duration=1.0, dt=2e-5, velocity=(0.5, 0.0, 0.0), wheel_torques=(0.4, 0.3), steering_rates=[0.3],
                          save_every=5, backend=BACKEND, progress=False)  # fmt: skip
    P = res.extra["tyre_dissipation"]
    assert np.all(P >= -1e-12)
    omega = res.extra["wheel_rates"]  # one per wheel (no castors): the driven wheels' columns take the torques
    power = np.sum(res.extra["wheel_torques"] * omega[:, list(robot._driven)], axis=-1) - P.sum(axis=-1)
    beta_dot = robot._beta_rates(res.extra["steering"], res.extra["steering_rates"])
    power = power + np.sum(res.extra["steering_torques"] * beta_dot, axis=-1)
    work = np.concatenate([[0.0], np.cumsum(0.5 * (power[1:] + power[:-1]) * np.diff(res.t))])
    dT = res.kinetic_energy - res.kinetic_energy[0]
    assert np.max(np.abs(dT - work)) <= 1e-6 * max(np.max(np.abs(work)), 1e-9)


@pytest.mark.parametrize("law", [LinearTyre(15.0, 12.0), MagicFormula(10, 1.9, 0.9, 0.97), Coulomb(0.7)], ids=["linear", "mf", "coulomb"])
def test_start_brake_and_reverse_stay_finite(law):
    robot = _robots(law)["differential drive"]
    t = [0.0, 1.0, 1.02, 2.0, 2.02, 3.0]  # drive, brake and reverse, then let go
    table = wmrdyn.InputTable(t, [[0.3, 0.3], [0.3, 0.3], [-0.5, -0.5], [-0.5, -0.5], [0.0, 0.0], [0.0, 0.0]], name="wheel_torques")
    res = wmrdyn.simulate(robot, duration=3.0, dt=2e-5, wheel_torques=table, save_every=50, backend=BACKEND, progress=False)
    assert np.all(np.isfinite(res.velocity)) and np.all(np.isfinite(res.extra["wheel_rates"]))
    u = res.velocity[:, 0]
    assert u.max() > 0.05 and u.min() < -0.05  # it went forward, then backward


@pytest.mark.parametrize("law", [LinearTyre(15.0, 12.0), MagicFormula(10, 1.9, 0.9, 0.97), Coulomb(0.7)], ids=["linear", "mf", "coulomb"])
def test_adaptive_radau_starts_brakes_and_reverses_without_its_step_collapsing(law):
    """Where the slips' reference speed max(|v_x|, |R omega|, v_min) turns a corner (rest, reversing) an
    adaptive method must not shrink its step to nothing: Radau goes through start, brake, reverse and
    let-go within its evaluation budget (it stops with a RuntimeError past 1000 evaluations per output
    interval) and where RK4 at a step well inside its stability goes."""
    robot = _robots(law)["differential drive"]
    t = [0.0, 1.0, 1.02, 2.0, 2.02, 3.0]
    table = wmrdyn.InputTable(t, [[0.3, 0.3], [0.3, 0.3], [-0.5, -0.5], [-0.5, -0.5], [0.0, 0.0], [0.0, 0.0]], name="wheel_torques")
    ref = wmrdyn.simulate(robot, duration=3.0, dt=2e-5, wheel_torques=table, save_every=500, method="rk4", backend=BACKEND, progress=False)
    got = wmrdyn.simulate(robot, duration=3.0, dt=1e-2, wheel_torques=table, method="radau", rtol=1e-7, atol=1e-9, progress=False)
    assert np.all(np.isfinite(got.extra["wheel_rates"]))
    assert got.velocity[:, 0].max() > 0.05 and got.velocity[:, 0].min() < -0.05
    np.testing.assert_allclose(got.pose, ref.pose, rtol=0, atol=1e-5)


def test_normal_loads_and_refusals():
    wheel = dict(spin_inertia=1e-3)
    # three supports: the loads by the moment balance alone
    tri = WheeledRobot(RigidBody(12.0, 1.0, (0.1, 0.05)), [FixedWheel((0.0, 0.25), 0.0, 0.1, **wheel), FixedWheel((0.0, -0.25), 0.0, 0.1, **wheel),
                                                          SteerableWheel((0.5, 0.0), 0.0, 0.1, **wheel)], ground=LinearTyre(10, 10))  # fmt: skip
    F = sl.normal_loads(tri)[0]
    W = 12.0 * tri.gravity
    A = np.array([[1, 1, 1], [0, 0, 0.5], [0.25, -0.25, 0]])
    np.testing.assert_allclose(F, np.linalg.solve(A, [W, W * 0.1, W * 0.05]), rtol=1e-12)
    # refused as the robot is made, not at its first run
    with pytest.raises(ValueError, match="cannot carry the centroid.*CastorWheel"):
        wmrdyn.DifferentialDrive(RigidBody(10.0, 0.5, (0.1, 0.0)), 0.06, 0.2, ground=LinearTyre(10, 10), **OPTS)
    with pytest.raises(ValueError, match="outside the support polygon"):
        WheeledRobot(RigidBody(12.0, 1.0, (0.9, 0.0)), tri.wheels, ground=LinearTyre(10, 10))
    with pytest.raises(ValueError, match="outside the support polygon"):  # one robot of a batch
        WheeledRobot(RigidBody(12.0, 1.0, np.array([[0.1, 0.0], [0.9, 0.0]])), tri.wheels, ground=LinearTyre(10, 10))
    with pytest.raises(ValueError, match="spin inertia > 0"):
        wmrdyn.DifferentialDrive(CHASSIS, 0.06, 0.2, ground=LinearTyre(10, 10))
    with pytest.raises(TypeError, match="ground"):
        wmrdyn.DifferentialDrive(CHASSIS, 0.06, 0.2, ground="ice", **OPTS)
    with pytest.raises(ValueError, match="ground: expected one tyre law per wheel"):
        wmrdyn.DifferentialDrive(CHASSIS, 0.06, 0.2, ground=[LinearTyre(10, 10)], **OPTS)


# -- scenario files and the command line --------------------------------------------------------------

SLIP_SCENARIO = """
[robot]
type = "differential-drive"
mass = 10.0
inertia = 0.5
centroid = [0.0, 0.0]
wheel_radius = 0.06
half_track = 0.2
wheel_spin_inertia = 0.002

[ground]
{ground}

[input]
wheel_torques = [0.3, 0.2]

[simulation]
duration = 0.2
dt = 1e-5
save_every = 100
"""


@pytest.mark.parametrize(
    "ground, law",
    [
        ('model = "linear"\nlongitudinal_stiffness = 12.0\ncornering_stiffness = 9.0\nfriction = 0.8', LinearTyre),
        ('model = "magic-formula"\nB = 10.0\nC = 1.9\nD = 1.0\nE = 0.97\nlateral = [8.0, 1.3, 0.9, -0.5]', MagicFormula),
        ('model = "coulomb"\nfriction = 0.7', Coulomb),
        ('model = "coulomb"\nfriction = 0.7\ncombined = false', Coulomb),
        ('model = "ideal"', type(None)),
    ],
)
def test_a_ground_table_puts_the_robot_on_a_tyre_law(ground, law):
    from wmrdyn.io.scenario import parse_scenario

    import tomllib

    scenario = parse_scenario(tomllib.loads(SLIP_SCENARIO.format(ground=ground)))
    assert isinstance(scenario.robot.ground, law)
    if law is Coulomb:
        assert bool(scenario.robot.ground.combined) == ("combined = false" not in ground)


@pytest.mark.parametrize(
    "ground, message",
    [
        ('model = "ice"', r"\[ground\] model: expected one of"),
        ('model = "linear"\nlongitudinal_stiffness = 12.0', r"\[ground\] cornering_stiffness: missing"),
        ('model = "linear"\nlongitudinal_stiffness = 12.0\ncornering_stiffness = 9.0\ngrip = 1', r"\[ground\] grip"),
        ('model = "magic-formula"\nB = 10.0\nC = 2.5\nD = 1.0\nE = 0.97', r"\[ground\] C: expected a shape factor"),
        ('model = "coulomb"\nfriction = -1', r"\[ground\] friction"),
        ('model = "coulomb"\nfriction = 0.6\ncombined = 0', r"\[ground\] combined: expected true or false, got 0"),
        ('model = "linear"\nlongitudinal_stiffness = 12.0\ncornering_stiffness = 9.0\ncombined = false', r"\[ground\] combined"),
    ],
)
def test_a_bad_ground_table_names_the_key(ground, message):
    from wmrdyn.io.scenario import ScenarioError, parse_scenario

    import tomllib

    with pytest.raises(ScenarioError, match=message):
        parse_scenario(tomllib.loads(SLIP_SCENARIO.format(ground=ground)))


def test_the_command_line_runs_a_robot_on_a_tyre_law_and_closes_its_energy_balance(tmp_path):
    import subprocess
    import sys

    path = tmp_path / "slip.toml"
    path.write_text(SLIP_SCENARIO.format(ground='model = "linear"\nlongitudinal_stiffness = 12.0\ncornering_stiffness = 9.0'))
    proc = subprocess.run(
        [sys.executable, "-m", "wmrdyn", "simulate", str(path), "--out", str(tmp_path / "out")], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    line = next(x for x in proc.stdout.splitlines() if x.startswith("energy:"))
    assert "dissipated by the tyres" in line
    got = dict(zip(("dT", "work", "lost"), (float(x.split("=")[1].split()[0]) for x in line.split(",")[:3])))
    assert got["lost"] > 0 and abs(got["dT"] - got["work"] + got["lost"]) < 1e-5 * got["work"]
    header = (tmp_path / "out" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert {"slip_ratios_left", "lateral_forces_right", "normal_loads_left", "tyre_dissipation_right", "input_power"} <= set(header)


def test_initial_wheel_rates_and_a_batch_of_laws():
    laws = LinearTyre(np.array([10.0, 20.0]), 9.0)
    chassis = RigidBody(np.array([10.0, 12.0]), 0.5, (0.0, 0.0))
    robot = wmrdyn.DifferentialDrive(chassis, 0.06, 0.2, ground=laws, **OPTS)
    res = wmrdyn.simulate_batch(robot, duration=1e-3, dt=2e-5, wheel_rates=[[5.0, 5.0], [0.0, 1.0]], backend="numpy", progress=False)
    np.testing.assert_array_equal(res.extra["wheel_rates"][:, 0], [[5.0, 5.0], [0.0, 1.0]])
    # spinning at rest: the tyres push the robot forward, harder on the stiffer ground
    assert res.extra["longitudinal_forces"][0, 1, 0] > 0
    one = wmrdyn.simulate(robot.__class__(RigidBody(10.0, 0.5), 0.06, 0.2, ground=LinearTyre(10.0, 9.0), **OPTS),
                          duration=1e-3, dt=2e-5, wheel_rates=[5.0, 5.0], backend="numpy", progress=False)  # fmt: skip
    np.testing.assert_allclose(one.pose, res.pose[0], rtol=1e-13, atol=1e-15)


@pytest.mark.parametrize("name", ["mecanum", "car-like"])
def test_load_transfer_balances_the_inertial_force_at_the_centroid(name):
    """With cg_height h, at every sample: sum F_z = m g, sum F_z x = m g x_bc - h m a_x and
    sum F_z y = m g y_bc - h m a_y, where m a is the centroid's acceleration found by differencing the
    trajectory (independent of the recorded forces); with h = 0 the loads are the static ones."""
    h = 0.3
    base = _robots(LinearTyre(12.0, 9.0, friction=0.9))[name]
    robot = type(base)(base.chassis, *[getattr(base, p) for p in base._params[:-3]], ground=base.ground, cg_height=h, **OPTS)
    # on the NumPy twin (the kernels' = the twin's numbers: test_kernels.py): a kernel of its own for each of
    # the two structures would cost more than the twin's 5e4 steps
    kw = dict(duration=0.5, dt=1e-5, velocity=(0.3, 0.0, 0.0), wheel_torques=0.3 * np.arange(1, robot.n_inputs + 1) / robot.n_inputs,
              save_every=20, backend="numpy", progress=False)  # fmt: skip
    if robot.steering_size:
        kw["steering_rates"] = [0.4]
    res = wmrdyn.simulate(robot, **kw)
    body = robot.body
    m, xc, yc = float(body.mass), float(body.x_bc), float(body.y_bc)
    Fz = res.extra["normal_loads"]
    X, Y = robot._X, robot._Y  # no castors: the ground wheels are all the wheels
    # m a from the trajectory: the centroid's velocity in I, differenced, turned into B
    psi, (u, v, r) = res.pose[:, 2], res.velocity.T
    c, s = np.cos(psi), np.sin(psi)
    a_, b_ = u - r * yc, v + r * xc
    VX, VY = c * a_ - s * b_, s * a_ + c * b_
    dt = np.diff(res.t)[0]
    AX, AY = np.gradient(VX, dt, edge_order=2), np.gradient(VY, dt, edge_order=2)
    max_ = m * np.stack([c * AX + s * AY, -s * AX + c * AY], axis=-1)
    g = robot.gravity
    inner = (res.t > 0.05) & (res.t < res.t[-1] - 5 * dt)  # past the wheels' spin-up (~1e-4 s), which differencing cannot follow
    np.testing.assert_allclose(Fz.sum(axis=-1), m * g, rtol=1e-12)
    scale = m * g * 0.3
    assert np.max(np.abs((Fz @ X - (m * g * xc - h * max_[:, 0]))[inner])) < 1e-5 * scale
    assert np.max(np.abs((Fz @ Y - (m * g * yc - h * max_[:, 1]))[inner])) < 1e-5 * scale
    assert np.max(np.abs(h * max_[inner])) > 1e-3 * scale  # the transfer is there to be seen
    # the same robot with h = 0: the static loads at every sample
    flat = wmrdyn.simulate(base, **dict(kw, duration=0.1))
    loads = flat.extra["normal_loads"]
    np.testing.assert_allclose(loads, np.broadcast_to(sl.normal_loads(base)[0], loads.shape), rtol=1e-14)


def test_every_preset_and_a_scenario_take_gravity():
    """The normal loads scale with g; every preset passes ``gravity=`` on (the Moon's 1.62 m/s^2 here),
    and so does ``[robot] gravity`` in a scenario file."""
    from wmrdyn.io.scenario import ScenarioError, parse_scenario

    import tomllib

    law = LinearTyre(10.0, 8.0)
    presets = [
        lambda **g: wmrdyn.DifferentialDrive(CHASSIS, 0.06, 0.2, ground=law, **OPTS, **g),
        lambda **g: wmrdyn.Mecanum(CHASSIS, 0.05, 0.2, 0.15, ground=law, **OPTS, **g),
        lambda **g: wmrdyn.Omni3(CHASSIS, 0.05, 0.2, ground=law, **OPTS, **g),
        lambda **g: wmrdyn.CarLike(CHASSIS, 0.05, 0.4, 0.15, ground=law, **OPTS, **g),
        lambda **g: wmrdyn.SkidSteer(CHASSIS, 0.05, 0.2, 0.15, ground=law, **OPTS, **g),
    ]
    for make in presets:
        earth, moon = make(), make(gravity=1.62)
        assert earth.gravity == 9.81 and moon.gravity == 1.62 and "gravity=1.62" in repr(moon)
        np.testing.assert_allclose(sl.normal_loads(moon), sl.normal_loads(earth) * 1.62 / 9.81, rtol=1e-12)
    with pytest.raises(ValueError, match="^gravity"):
        presets[0](gravity=-9.81)
    text = SLIP_SCENARIO.format(ground='model = "linear"\nlongitudinal_stiffness = 12.0\ncornering_stiffness = 9.0')
    assert parse_scenario(tomllib.loads(text)).robot.gravity == 9.81
    assert parse_scenario(tomllib.loads(text.replace("half_track = 0.2", "half_track = 0.2\ngravity = 3.71"))).robot.gravity == 3.71
    with pytest.raises(ScenarioError, match=r"\[robot\] gravity: expected a number > 0"):
        parse_scenario(tomllib.loads(text.replace("half_track = 0.2", "half_track = 0.2\ngravity = 0.0")))


def test_a_scenario_sets_the_centroid_height():
    from wmrdyn.io.scenario import ScenarioError, parse_scenario

    import tomllib

    text = SLIP_SCENARIO.format(ground='model = "linear"\nlongitudinal_stiffness = 12.0\ncornering_stiffness = 9.0')
    scenario = parse_scenario(tomllib.loads(text.replace("half_track = 0.2", "half_track = 0.2\ncg_height = 0.25")))
    assert scenario.robot.cg_height == 0.25
    with pytest.raises(ScenarioError, match=r"\[robot\] cg_height: expected a height >= 0"):
        parse_scenario(tomllib.loads(text.replace("half_track = 0.2", "half_track = 0.2\ncg_height = -1.0")))


def test_radau_runs_stiff_tyres_at_a_coarse_output_step():
    """Stiff tyres at low speed (the spin's time constant ~1e-5 s): RK4 at dt = 1e-3 s, asked for, is
    warned about and wrong (its slips stay bounded, so it does not diverge: it settles on a wrong slip),
    Radau sampled every 1e-3 s agrees with RK4 at dt = 5e-6 s."""
    robot = wmrdyn.DifferentialDrive(CHASSIS, 0.06, 0.2, ground=LinearTyre(100.0, 80.0), **OPTS)
    kw = dict(duration=0.3, wheel_torques=(0.3, 0.1), progress=False)
    ref = wmrdyn.simulate(robot, dt=5e-6, save_every=200, method="rk4", backend=BACKEND, **kw)
    assert sl.stable_step(robot, sl.parameters(robot)) < 1e-4
    with pytest.warns(RuntimeWarning, match="stable step"):
        coarse = wmrdyn.simulate(robot, dt=1e-3, method="rk4", backend=BACKEND, **kw)
    assert np.max(np.abs(coarse.pose - ref.pose)) > 1e-3
    got = wmrdyn.simulate(robot, dt=1e-3, method="radau", **kw)
    assert len(got) == len(ref) == 301
    np.testing.assert_allclose(got.pose, ref.pose, rtol=0, atol=1e-7)
    np.testing.assert_allclose(got.velocity, ref.velocity, rtol=0, atol=1e-6)
    assert np.all(got.extra["tyre_dissipation"] >= -1e-12)


# -- the skid-steer ---------------------------------------------------------------------------------

SKID = dict(wheel_radius=0.1, half_length=0.25, half_track=0.3)


def _skid(ground, **kw):
    return wmrdyn.SkidSteer(RigidBody(20.0, 1.0, (0.0, 0.0)), *SKID.values(), wheel_spin_inertia=0.01, ground=ground, **kw)


def test_a_skid_steer_needs_a_tyre_law():
    with pytest.raises(ValueError, match="ground: a skid-steer turns only by slipping"):
        wmrdyn.SkidSteer(CHASSIS, 0.1, 0.25, 0.3, wheel_spin_inertia=0.01)
    robot = _skid(Coulomb(0.6))
    assert robot.n_inputs == 2 and robot.coupled == ((0, 2), (1, 3))
    assert sl.spin_groups(robot) == [[0, 2], [1, 3]]
    with pytest.raises(ValueError, match="coupled: wheels geared together are modelled on a tyre law only"):
        WheeledRobot(CHASSIS, robot.wheels, coupled=[(0, 2), (1, 3)])


@pytest.mark.parametrize("combined", [True, False], ids=["isotropic", "per-axis"])
def test_turning_in_place_takes_the_torque_of_coulomb_friction(combined):
    """Turning in place on Coulomb friction, each wheel's lateral slip speed r a and tread slip s.

    Kozlowski and Pazderski's model (2004) takes the lateral friction mu F_z whatever the tread does:
    with ``combined=False`` (each axis on its own) the yaw balance 4 a mu F_z = 4 b |F_x| asks each side's
    motor for T = R mu m g a / (2 b) [N m], their resistive moment mu m g a over the track 2 b, at any
    yaw rate (to the regularization's (v_eps / v)^2). Isotropic friction (the default) shares mu F_z
    between the two slips: the yaw balance b |F_x| = a |F_y| fixes the tread's slip at r a^2 / b and
    T = R mu m g a / (2 sqrt(a^2 + b^2)). The model's steady state, found by a root-finder, against
    each closed form."""
    mu, m, g = 0.6, 20.0, 9.81
    R, a, b = SKID.values()
    robot = _skid(Coulomb(mu, slip_speed=1e-3, combined=combined))
    assert robot.gravity == g
    Z, P = sl.layout(robot), tuple(sl.parameters(robot)[0])
    module = sl.specialized(Z)
    expected = R * mu * m * g * a / (2 * (np.hypot(a, b) if combined else b))
    for r in (0.5, 2.0):

        def residual(x):
            T, wL = x
            d = module.rate(Z, P, (0.0, 0.0, 0.0, 0.0, 0.0, r, wL, -wL), (-T, T, 0.0, 0.0, 0.0), (0.0,) * 5, 1.0, 0.0)
            return [d[5], d[6]]

        T, wL = fsolve(residual, [3.0, -r * b / R], xtol=1e-13)
        d = module.rate(Z, P, (0.0, 0.0, 0.0, 0.0, 0.0, r, wL, -wL), (-T, T, 0.0, 0.0, 0.0), (0.0,) * 5, 1.0, 0.0)
        assert max(abs(x) for x in d[3:]) < 1e-8  # u, v, r and both spins steady
        assert T == pytest.approx(expected, rel=1e-4)
        tread_slip = -r * b - R * wL  # the left tread's speed over the ground beneath it
        if combined:  # r a^2 / b beyond the wheel's own motion
            assert tread_slip == pytest.approx(r * a * a / b, rel=1e-4)
        else:  # within the regularization: the treads keep rolling, as the model assumes
            assert abs(tread_slip) < 2e-3
        icr = robot.centres_of_rotation((0.0, 0.0, r), (wL, -wL))
        assert icr["x"] == 0.0 and icr["y"] == 0.0
        assert icr["y_left"] == pytest.approx(b + tread_slip / r, rel=1e-12)  # beyond the left wheels
        assert icr["y_right"] == pytest.approx(-icr["y_left"], rel=1e-9)


def test_a_turning_skid_steer_keeps_its_centre_of_rotation_within_the_wheelbase():
    """Driven harder on the right, it turns left; its instantaneous centre of rotation x_ICR = -v / r
    (Kozlowski and Pazderski) stays between the axles, and each side's tread runs faster than the
    ground under it on the driven side (the side ICRs lie outside the wheels)."""
    robot = _skid(MagicFormula(10.0, 1.9, 0.8, 0.97, lateral=(8.0, 1.3, 0.8, -0.5)), cg_height=0.1)
    # ROS2, in the kernel that test_ros2's check against Radau compiles (at 1e-4 s its error of order 2 is
    # some 1e-8 m, where every assertion below has a margin of centimetres or more)
    res = wmrdyn.simulate(robot, duration=3.0, dt=1e-4, method="ros2", wheel_torques=(1.0, 2.5), save_every=100, backend=BACKEND,
                          progress=False)  # fmt: skip
    u, v, r = res.velocity[-1]
    assert r > 0.1 and u > 0.05
    x_icr = -v / r
    assert -SKID["half_length"] < x_icr < SKID["half_length"]
    R, b = SKID["wheel_radius"], SKID["half_track"]
    wL, wR = res.extra["wheel_rates"][-1, 0], res.extra["wheel_rates"][-1, 1]
    y_left, y_right = (u - R * wL) / r, (u - R * wR) / r  # where the body moves at each tread's speed
    assert y_right < -b and y_left > -b  # the right tread's ICR outside the right wheels
    icr = robot.centres_of_rotation(res.velocity, res.extra["wheel_rates"])
    assert icr["x"].shape == res.t.shape
    np.testing.assert_allclose([icr["x"][-1], icr["y_left"][-1], icr["y_right"][-1]], [x_icr, y_left, y_right], rtol=1e-12)
    np.testing.assert_array_equal(robot.centres_of_rotation(res.velocity, res.extra["wheel_rates"][:, :2])["y_left"], icr["y_left"])
    with pytest.raises(ValueError, match=r"wheel_rates: expected shape \(\.\.\., 4\)"):
        robot.centres_of_rotation(res.velocity, res.extra["wheel_rates"][:, :3])
    assert np.all(res.extra["tyre_dissipation"] >= -1e-12)
