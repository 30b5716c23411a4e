"""Pose regulation of a differential drive (:class:`wmrdyn.control.PoseRegulation`, after Aicardi et al. 1995)
and a turn in place holding a position (:class:`wmrdyn.control.TurnInPlace`),
run inside the kernels as data, proven against what holds independently of its code:

- on the exact model the velocity error (u_c - u, omega_c - r) decays as exp(-k_v t), with u_c and
  omega_c computed here from the saved poses by the kinematic law, in the test's own arithmetic;
- once the velocity error has died out, Aicardi's Lyapunov function V = (rho^2 + alpha^2 + h theta^2) / 2
  falls along the saved trajectory, and the robot ends at the goal's position and heading;
- the compiled kernel gives the NumPy twin's numbers to the bit, and another goal or other gains
  compile nothing; bad arguments are refused by name;
- a turn in place of a drive whose centroid is on its axle follows the matrix exponential of its
  linear closed loop (heading error, yaw rate, integral; its inertia from the robot's parts), and the
  skid-steer of ``wmrdyn/SkidTurn-v0`` on its driest and wettest ground meets the task's success.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import wmrdyn
from wmrdyn.control import PoseRegulation
from wmrdyn.engine.protocol import HAVE_NUMBA

DRIVE = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.1, 0.0)), 0.07, 0.21, wheel_mass=0.5, wheel_spin_inertia=0.01)
GOAL = (1.5, 1.0, math.pi / 2)


def _polar(pose, goal):
    """rho, alpha, theta of the poses (K, 3) about the goal."""
    d = np.asarray(goal[:2]) - pose[:, :2]
    rho = np.hypot(d[:, 0], d[:, 1])
    alpha = np.angle(np.exp(1j * (np.arctan2(d[:, 1], d[:, 0]) - pose[:, 2])))
    theta = np.angle(np.exp(1j * (alpha + pose[:, 2] - goal[2])))
    return rho, alpha, theta


def test_the_velocity_error_decays_at_kv_and_the_robot_reaches_the_goal():
    ctrl = PoseRegulation(DRIVE, GOAL, gamma=1.0, k=3.0, h=1.0, kv=10.0)
    tr = wmrdyn.simulate(DRIVE, duration=25.0, dt=1e-3, wheel_torques=ctrl, backend="numpy", progress=False)
    rho, alpha, theta = _polar(tr.pose, GOAL)
    uc = np.cos(alpha) * rho
    wc = 3.0 * alpha + np.sinc(2.0 * alpha / np.pi) * (alpha + theta)  # cos a sin a / a = sin 2a / 2a
    error = np.stack([uc - tr.velocity[:, 0], wc - tr.velocity[:, 2]], -1)
    # to 1e-9 while rho > 1e-4 m (10 s; it is 5e-11 there): nearer, alpha = atan2 of a vector of rounding's size
    early = tr.t <= 10.0
    np.testing.assert_allclose(error[early], error[0] * np.exp(-10.0 * tr.t[early])[:, None], rtol=0, atol=1e-9)
    assert np.abs(error[0]).max() > 1.0  # it started from rest, far from the law's velocity
    V = 0.5 * (rho**2 + alpha**2 + theta**2)
    late = (tr.t > 2.0) & early  # once the velocity error is under 1e-8
    assert np.all(np.diff(V[late]) < 0.0), np.diff(V[late]).max()
    assert rho[-1] < 1e-6 and abs(np.angle(np.exp(1j * (tr.pose[-1, 2] - GOAL[2])))) < 1e-3
    np.testing.assert_allclose(tr.velocity[-1], 0.0, atol=1e-3)


@pytest.mark.skipif(not HAVE_NUMBA, reason="the compiled kernels need Numba")
def test_compiled_equals_the_twin_and_another_goal_compiles_nothing():
    from test_controller_data import _compiles

    run = dict(duration=0.5, dt=1e-3, pose=(0.2, -0.1, 0.3), progress=False)
    ctrl = PoseRegulation(DRIVE, GOAL, gamma=2.0, kv=15.0)
    a = wmrdyn.simulate(DRIVE, wheel_torques=ctrl, backend="numba", **run)
    b = wmrdyn.simulate(DRIVE, wheel_torques=ctrl, backend="numpy", **run)
    np.testing.assert_array_equal(a.pose, b.pose)
    np.testing.assert_array_equal(a.velocity, b.velocity)
    other = PoseRegulation(DRIVE, (-1.0, 2.0, -1.0), gamma=0.5, k=5.0, h=2.0, kv=8.0)
    assert _compiles(lambda: wmrdyn.simulate(DRIVE, wheel_torques=other, backend="numba", **run)) == 0
    # the turn in place too (its kernel, with the law's state)
    from wmrdyn.control import TurnInPlace

    turn = TurnInPlace(DRIVE, heading=2.0, position=(0.3, 0.0))
    a = wmrdyn.simulate(DRIVE, wheel_torques=turn, backend="numba", **run)
    b = wmrdyn.simulate(DRIVE, wheel_torques=turn, backend="numpy", **run)
    for x, y in ((a.pose, b.pose), (a.velocity, b.velocity), (a.extra["controller_state"], b.extra["controller_state"])):
        np.testing.assert_array_equal(x, y)
    again = TurnInPlace(DRIVE, heading=-1.0, kp=10.0, ki=0.0)
    assert _compiles(lambda: wmrdyn.simulate(DRIVE, wheel_torques=again, backend="numba", **run)) == 0


def test_bad_arguments_are_refused_by_name():
    car = wmrdyn.CarLike(wmrdyn.RigidBody(10.0, 0.4, (0.25, 0.0)), 0.08, 0.5, 0.2)
    with pytest.raises(ValueError, match="model"):
        PoseRegulation(car, GOAL)
    with pytest.raises(ValueError, match="model: pose regulation needs the admissible velocities"):
        PoseRegulation(wmrdyn.Mecanum(wmrdyn.RigidBody(10.0, 0.5), 0.05, 0.2, 0.15), GOAL)
    with pytest.raises(TypeError, match="model: pose regulation takes a differential drive"):
        PoseRegulation(wmrdyn.RigidBody(2.0, 0.5), GOAL)
    with pytest.raises(ValueError, match="goal: expected the pose"):
        PoseRegulation(DRIVE, (1.0, 2.0))
    with pytest.raises(ValueError, match="goal"):
        PoseRegulation(DRIVE, (1.0, math.nan, 0.0))
    for name in ("gamma", "k", "h", "kv"):
        with pytest.raises(ValueError, match=name):
            PoseRegulation(DRIVE, GOAL, **{name: 0.0})
    # called from Python it is the kernels' arithmetic: at the goal, no command
    np.testing.assert_allclose(PoseRegulation(DRIVE, GOAL)(0.0, list(GOAL), [0.0, 0.0, 0.0]), [0.0, 0.0], atol=1e-12)


# -- TurnInPlace: a heading P law, a yaw-rate PI and a hold on the position -----------------------------

SPINNER = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.0, 0.0)), 0.07, 0.21, wheel_mass=0.5, wheel_spin_inertia=0.01,
                                   wheel_yaw_inertia=0.004)  # fmt: skip


def test_a_turn_in_place_follows_its_linear_closed_loop():
    from scipy.linalg import expm

    from wmrdyn.control import TurnInPlace

    # the centroid on the axle and the robot on its held position: it turns in place (u = 0), and
    # I r' = kp (k_psi e - r) + ki z, e' = -r, z' = k_psi e - r, with I = I_c + 2 m_w b^2 + 2 I_yaw + 2 I_spin (b / R)^2
    I = 0.5 + 2 * 0.5 * 0.21**2 + 2 * 0.004 + 2 * 0.01 * (0.21 / 0.07) ** 2
    kpsi, kp, ki = 2.0, 3.0, 4.0
    ctrl = TurnInPlace(SPINNER, heading=0.5, k_psi=kpsi, kp=kp, ki=ki)  # |k_psi e| <= 1 < max_rate: no clip
    tr = wmrdyn.simulate(SPINNER, duration=6.0, dt=1e-3, wheel_torques=ctrl, backend="numpy", progress=False)
    A = np.array([[0.0, -1.0, 0.0], [kp * kpsi / I, -kp / I, ki / I], [kpsi, -1.0, 0.0]])
    want = np.stack([expm(A * t) @ [0.5, 0.0, 0.0] for t in tr.t[::100]])
    got = np.column_stack([0.5 - tr.pose[::100, 2], tr.velocity[::100, 2], tr.extra["controller_state"][::100, 0]])
    np.testing.assert_allclose(got, want, rtol=0, atol=1e-9)
    np.testing.assert_allclose(tr.pose[:, :2], 0.0, atol=1e-12)  # held where it stood
    np.testing.assert_allclose(tr.velocity[:, :2], 0.0, atol=1e-12)


def test_a_skid_steer_on_low_friction_turns_in_place_as_skidturn_asks():
    from wmrdyn.control import TurnInPlace
    from wmrdyn.envs.skid_turn import SkidTurnTask

    task = SkidTurnTask()
    for friction, heading in ((0.2, -0.8), (0.5, 0.75 * math.pi)):  # the task's driest and wettest ground
        params = {k: np.float64(v) for k, v in task.parameters.items()} | {"friction": np.float64(friction)}
        robot = task.robot(params)  # Coulomb friction: it turns only by sliding, the law through its equivalent drive
        ctrl = TurnInPlace(robot, heading=heading)
        tr = wmrdyn.simulate(robot, duration=4.0, dt=2.5e-3, wheel_torques=ctrl, method="rk4", backend="numpy", progress=False)
        e = np.angle(np.exp(1j * (heading - tr.pose[:, 2])))
        done = (np.abs(e) < 0.1) & (np.abs(tr.velocity[:, 2]) < 0.2) & (np.hypot(tr.pose[:, 0], tr.pose[:, 1]) < 0.2)
        assert done[tr.t > 3.0].all(), (friction, e[-1], tr.velocity[-1])  # the task's success, within 3 s of its 6
        assert abs(e[-1]) < 0.05  # still settling (its integral finds the friction moment)


def test_a_turn_in_place_refuses_bad_arguments_by_name():
    from wmrdyn.control import TurnInPlace

    for kwargs, message in ((dict(heading=math.nan), "heading"), (dict(heading=[0.1, 0.2]), "heading: expected one"),
                            (dict(position=(1.0,)), "position: expected"), (dict(kp=0.0), "kp"), (dict(ki=-1.0), "ki"),
                            (dict(max_rate=0.0), "max_rate"), (dict(initial=[0.0, 1.0]), "initial")):  # fmt: skip
        with pytest.raises(ValueError, match=message):
            TurnInPlace(SPINNER, **kwargs)
    with pytest.raises(TypeError, match="model: a turn in place takes a wheeled robot"):
        TurnInPlace(wmrdyn.RigidBody(2.0, 0.5), heading=1.0)


_SCENARIO = """
[robot]
type = "differential-drive"
mass = 10.0
inertia = 0.5
centroid = [0.1, 0.0]
wheel_radius = 0.07
half_track = 0.21
wheel_mass = 0.5
wheel_spin_inertia = 0.01

[controller]
{controller}

[simulation]
duration = 1.0
dt = 0.002
method = "rk4"
"""


def test_scenario_files_take_both_and_the_figure_marks_the_goal():
    import tomllib

    from wmrdyn.control import TurnInPlace
    from wmrdyn.engine.plotting import reference_points
    from wmrdyn.io.scenario import ScenarioError, parse_scenario

    def parsed(controller):
        return parse_scenario(tomllib.loads(_SCENARIO.format(controller=controller)))

    s = parsed('type = "pose-regulation"\ngoal = [1.5, 1.0, 1.5707963267948966]\nkv = 12.0')
    assert isinstance(s.controller, PoseRegulation) and s.controller.kv == 12.0 and s.drive is None
    got = wmrdyn.simulate(s.robot, **s.simulation_options(), backend="numpy", progress=False)
    want = wmrdyn.simulate(DRIVE, duration=1.0, dt=2e-3, method="rk4", wheel_torques=PoseRegulation(DRIVE, GOAL, kv=12.0),
                           backend="numpy", progress=False)  # fmt: skip
    np.testing.assert_array_equal(got.pose, want.pose)
    np.testing.assert_array_equal(reference_points(s.controller, got.t), [[1.5, 1.0]])  # drawn as the goal
    t = parsed('type = "turn-in-place"\nheading = 2.0\nposition = [0.5, -0.5]\nki = 0.0')
    assert isinstance(t.controller, TurnInPlace) and t.controller.heading == 2.0 and t.controller.ki == 0.0
    np.testing.assert_array_equal(reference_points(t.controller, got.t), [[0.5, -0.5]])
    for text, message in (('type = "pose-regulation"\nkv = 3.0', r"\[controller\] goal: missing key"),
                          ('type = "turn-in-place"', r"\[controller\] heading: missing key"),
                          ('type = "pose-regulation"\ngoal = [1.0, 2.0]', r"\[controller\] goal"),
                          ('type = "turn-in-place"\nheading = 1.0\nreference = 2', r"\[controller\] reference: unknown key")):  # fmt: skip
        with pytest.raises(ScenarioError, match=message):
            parsed(text)
