"""Controllers on robots that slip (issue 20): a controller given a model on a tyre law is designed on
its ideal-rolling counterpart and drives the plant on tyres, observing its pose and velocity from the
plant's state. Against what does not come from the controllers' code:

- the counterpart is the robot built by hand without its ground (its D_w, n(xi), S and B equal the
  preset's own on ideal rolling); a skid-steer's equivalent differential drive has the skid-steer's
  own D_w, n(xi) along xi = (u, 0, r) and input matrix B (the robot's methods, not the controller's);
- Tracking keeps a differential drive on LinearTyre near its figure eight: the error stays bounded
  (asserted), the plant does slip (lateral velocity and slip ratios far from 0), and the same
  controller on the ideal-rolling plant converges far closer: the tyres are what the error measures;
- the error grows as the tyres soften (``python tests/test_control_on_tyres.py`` prints the table
  recorded in docs/controllers.md);
- the compiled kernel runs the closed loop on tyres to the NumPy twin's numbers;
- a PI velocity law designed on a skid-steer's equivalent differential drive brings the slipping
  skid-steer to its reference speed and turn rate (the integral supplies what the model leaves out).

The runs use the NumPy twin (one robot on Python floats) under ROS2 at a millisecond step.
"""

from __future__ import annotations

import functools

import numpy as np
import pytest

import wmrdyn
from wmrdyn.control import FigureEight, Tracking, VelocityPID
from wmrdyn.control.controllers import ideal_rolling, model_terms
from wmrdyn.engine.protocol import HAVE_NUMBA

CHASSIS = wmrdyn.RigidBody(10.0, 0.5, (0.0, 0.0))  # a differential drive on tyres carries its centroid on the axle
REFERENCE = FigureEight(size=2.0, period=20.0)
START = (0.2, 0.0, 0.0)  # 0.2 m off the reference's start, heading 45 deg away from its tangent
DURATION, DT = 15.0, 1e-3  # the second half: the lap's far lobe (its tightest turn at t = 15 s)
STIFFNESSES = (100.0, 30.0, 10.0, 3.0, 1.0)  # C_k = C_a [per unit load]


def _drive(stiffness=None, chassis=CHASSIS):
    ground = None if stiffness is None else wmrdyn.LinearTyre(stiffness, stiffness)
    return wmrdyn.DifferentialDrive(chassis, 0.1, 0.3, wheel_mass=0.5, wheel_spin_inertia=0.01, ground=ground)


@functools.cache
def _tracked(stiffness):
    """(trajectory, tracking error) of Tracking on the drive on LinearTyre(stiffness, stiffness) (None: ideal rolling).

    On tyres, in the compiled kernel (the one that ``test_the_compiled_kernel_runs_the_closed_loop_on_tyres_as_the_twin``
    checks against the twin: a structure compiled once for all stiffnesses, where the twin took 4-5 s a run);
    ideal rolling on the twin, whose kernel no other test needs."""
    return _track(_drive(stiffness), backend="numpy" if stiffness is None or not HAVE_NUMBA else "numba")


def _track(plant, *, duration=DURATION, backend="numpy"):
    ctrl = Tracking(plant, REFERENCE)
    traj = wmrdyn.simulate(plant, duration=duration, dt=DT, method="ros2", pose=START, wheel_torques=ctrl, save_every=10,
                           progress=False, backend=backend)  # fmt: skip
    return traj, ctrl.tracking_error(traj.t, traj.pose)


def stray(stiffness) -> dict:
    """How far Tracking's differential drive on LinearTyre(stiffness, stiffness) strays from its figure
    eight over the second half of the run: max and RMS [m], and the largest lateral speed [m/s] and slip ratio."""
    traj, err = _tracked(stiffness)
    late = traj.t >= DURATION / 2
    return {"max": float(err[late].max()), "rms": float(np.sqrt(np.mean(err[late] ** 2))),
            "lateral": float(np.abs(traj.velocity[:, 1]).max()), "slip": float(np.abs(traj.extra["slip_ratios"]).max())}  # fmt: skip


def test_the_ideal_rolling_counterpart_is_the_robot_without_its_ground():
    plant = _drive(10.0)
    ideal = ideal_rolling(plant)
    by_hand = _drive(None)
    assert type(ideal) is wmrdyn.DifferentialDrive and ideal.ground is None
    assert repr(ideal) == repr(by_hand)
    for name in ("inertia_matrix", "mobility_matrix", "input_matrix"):
        np.testing.assert_array_equal(getattr(ideal, name)(), getattr(by_hand, name)())
    assert ideal_rolling(by_hand) is by_hand and ideal_rolling(CHASSIS) is CHASSIS
    ctrl = Tracking(plant, REFERENCE)
    assert ctrl.design_model is not plant and repr(ctrl.design_model) == repr(by_hand)
    assert repr(ctrl).endswith(f"; designed on its ideal-rolling counterpart {by_hand!r})")
    assert "ideal-rolling" not in repr(Tracking(by_hand, REFERENCE))
    # the same law's numbers as a controller designed on the ideal robot itself
    pose, xi = (0.3, -0.1, 0.4), (0.5, 0.02, 0.3)
    np.testing.assert_array_equal(ctrl(1.3, pose, xi), Tracking(by_hand, REFERENCE)(1.3, pose, xi))


def test_a_skid_steer_is_designed_on_its_equivalent_differential_drive():
    skid = wmrdyn.SkidSteer(wmrdyn.RigidBody(12.0, 0.6, (0.04, -0.02)), 0.1, 0.25, 0.3, wheel_mass=0.7, wheel_spin_inertia=0.02,
                            wheel_yaw_inertia=0.003, ground=wmrdyn.LinearTyre(10.0, 8.0))  # fmt: skip
    dd = ideal_rolling(skid)
    assert type(dd) is wmrdyn.DifferentialDrive and dd.ground is None
    assert (dd.wheel_radius, dd.half_track) == (skid.wheel_radius, skid.half_track)
    # the skid-steer's own terms (the robot's methods): D_w, B, and n(xi) along xi = (u, 0, r)
    np.testing.assert_allclose(dd.inertia_matrix(), skid.inertia_matrix(), rtol=1e-14, atol=1e-14)
    np.testing.assert_allclose(dd.input_matrix(), skid.input_matrix(), rtol=1e-14, atol=1e-14)
    for xi in ([0.7, 0.0, 0.0], [0.3, 0.0, -1.2], [-1.0, 0.0, 2.5]):
        np.testing.assert_allclose(dd.nonlinear_forces(xi), skid.nonlinear_forces(xi), rtol=1e-13, atol=1e-13)
    assert float(dd.body.mass) == pytest.approx(12.0 + 4 * 0.7, rel=1e-15)  # composite mass, chassis plus four wheels
    pid = VelocityPID(skid, (0.5, 0.0, 0.5), kp=[40.0, 0.0, 5.0], ki=[20.0, 0.0, 10.0])
    assert "designed on its ideal-rolling counterpart DifferentialDrive(" in repr(pid)
    # K = (S^T B)^+ S^T turns a yaw moment into wheel torques; on the skid-steer's own S (straight motion
    # alone, on ideal rolling) it would not
    assert np.abs(model_terms(pid.design_model)[2][:, 2]).min() > 0
    np.testing.assert_array_equal(model_terms(skid)[2][:, 2], 0.0)


def test_tracking_keeps_a_differential_drive_on_linear_tyres_near_its_figure_eight():
    traj, err = _tracked(10.0)
    _, err_ideal = _tracked(None)
    late = traj.t >= DURATION / 2
    assert err[0] == pytest.approx(0.2, abs=1e-12)
    assert err.max() < 0.25  # at most a little further than it started, while it turns onto the path (0.213 m)
    assert err[late].max() < 5e-3  # bounded near the path (measured 1.4 mm: see docs/controllers.md)
    # the plant slips: its lateral velocity and slip ratios are far from ideal rolling's 0 ...
    assert np.abs(traj.velocity[:, 1]).max() > 1e-3
    assert np.abs(traj.extra["slip_ratios"]).max() > 1e-3
    # ... and that is what the error measures: on ideal rolling the same law converges far closer
    assert err_ideal[late].max() < 1e-4 and err_ideal[late].max() < 0.1 * err[late].max()


def test_the_tracking_error_grows_as_the_tyres_soften():
    errors = [stray(c)["max"] for c in (30.0, 10.0, 3.0)]
    assert errors[0] < errors[1] < errors[2] < 0.1, errors
    # the slip that carries a given force is inversely proportional to the stiffness, and so is the error
    # (measured: 10.1 times larger at a tenth of the stiffness)
    assert 5.0 < errors[2] / errors[0] < 20.0, errors


@pytest.mark.skipif(not HAVE_NUMBA, reason="the compiled kernel needs Numba")
def test_the_compiled_kernel_runs_the_closed_loop_on_tyres_as_the_twin():
    plant = _drive(10.0)
    twin, e_twin = _track(plant, duration=1.0, backend="numpy")
    kernel, e_kernel = _track(plant, duration=1.0, backend="numba")
    np.testing.assert_allclose(kernel.pose, twin.pose, rtol=0, atol=1e-10)
    np.testing.assert_allclose(kernel.velocity, twin.velocity, rtol=0, atol=1e-9)
    np.testing.assert_allclose(kernel.extra["wheel_torques"], twin.extra["wheel_torques"], rtol=1e-9, atol=1e-9)
    assert e_kernel[-1] < e_kernel[0]  # closing in on the path


def test_a_velocity_pid_designed_on_the_equivalent_differential_drive_turns_a_skid_steer():
    skid = wmrdyn.SkidSteer(wmrdyn.RigidBody(12.0, 0.6, (0.0, 0.0)), 0.1, 0.25, 0.3, wheel_mass=0.7, wheel_spin_inertia=0.02,
                            ground=wmrdyn.LinearTyre(10.0, 8.0))  # fmt: skip
    ref = np.array([0.5, 0.0, 0.5])
    pi = VelocityPID(skid, ref, kp=[100.0, 0.0, 60.0], ki=[300.0, 0.0, 300.0])
    p = VelocityPID(skid, ref, kp=[100.0, 0.0, 60.0])
    kw = dict(duration=6.0, dt=DT, method="ros2", save_every=10, progress=False, backend="numpy")
    runs = {name: wmrdyn.simulate(skid, wheel_torques=c, **kw) for name, c in (("PI", pi), ("P", p))}
    late = runs["PI"].t >= 5.0
    e_pi = np.abs(runs["PI"].velocity[late][:, [0, 2]] - ref[[0, 2]]).max()
    e_p = np.abs(runs["P"].velocity[late][:, [0, 2]] - ref[[0, 2]]).max()
    assert np.abs(runs["PI"].extra["slip_angles"]).max() > 0.1  # it slips to turn
    assert e_pi < 1e-3  # the integral supplies the turning moment the model does not know (measured 3.4e-4)
    assert e_p > 10 * e_pi  # which the P law alone leaves as a steady error


if __name__ == "__main__":  # the table of docs/controllers.md
    print("| C_k = C_a [1/unit load] | max error, 7.5-15 s [m] | RMS error, 7.5-15 s [m] | max lateral speed [m/s] | max slip ratio |")
    print("| --- | --- | --- | --- | --- |")
    traj, err = _tracked(None)
    e = err[traj.t >= DURATION / 2]
    print(f"| ideal rolling | {e.max():.2e} | {np.sqrt(np.mean(e**2)):.2e} | 0 | 0 |")
    for c in STIFFNESSES:
        s = stray(c)
        print(f"| {c:g} | {s['max']:.2e} | {s['rms']:.2e} | {s['lateral']:.2e} | {s['slip']:.2e} |")
