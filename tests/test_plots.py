"""Trajectory plots: a panel per quantity, the robot drawn at its recorded joint angles, files whole or absent."""

import re

import numpy as np

import wmrdyn
from wmrdyn.io.plots import plot_trajectory, save_trajectory_plot


def short_traj(**extra):
    body = wmrdyn.RigidBody(2.0, 0.1, (0.1, 0.0))
    t = wmrdyn.simulate(body, duration=0.5, dt=0.05, velocity=(1.0, 0.0, 0.5))
    return wmrdyn.Trajectory(t.t, t.pose, t.velocity, t.tau, t.kinetic_energy, extra=extra)


def test_four_panels_and_robot_drawn_at_recorded_steering():
    calls = []
    traj = short_traj(steering=np.linspace(0, 0.3, 11)[:, None])
    fig = plot_trajectory(traj, draw_robot=lambda ax, pose, **kw: calls.append((pose, kw)))
    assert len(fig.axes) == 6  # the path; u, v; r; F_x, F_y; M_z; energy
    assert [c[1]["steering"][0] for c in calls] == [0.0, 0.3]
    np.testing.assert_array_equal(calls[1][0], traj.pose[-1])


def test_saved_png(tmp_path):
    path = save_trajectory_plot(short_traj(), tmp_path / "p.png")
    assert path.read_bytes()[:4] == b"\x89PNG" and list(tmp_path.iterdir()) == [path]


def _ylabels(fig):
    return [ax.get_ylabel() for ax in fig.axes]


def test_every_panel_has_a_ylabel_with_its_unit_and_no_panel_mixes_units():
    fig = plot_trajectory(short_traj())
    labels = _ylabels(fig)
    assert all(re.fullmatch(r".+ \[[^\]]+\]", label) for label in labels), labels
    assert "u, v [m/s]" in labels and "r [rad/s]" in labels and "F_x, F_y [N]" in labels and "M_z [N m]" in labels
    for ax in fig.axes[1:]:  # the time panels: their x axis is t [s]
        assert ax.get_xlabel() == "t [s]"


def test_a_wheeled_robot_plots_what_its_user_gave_and_wants():
    body = wmrdyn.RigidBody(25.0, 1.2, (0.3, 0.0))
    car = wmrdyn.CarLike(body, 0.08, 0.6, 0.22, wheel_mass=0.8, wheel_spin_inertia=2.6e-3)
    traj = wmrdyn.simulate(car, duration=0.5, dt=0.01, velocity=(0.5, 0.0, 0.0), wheel_torques=[0.3, 0.3], steering_rates=[0.2])
    fig = plot_trajectory(traj, draw_robot=car.draw_footprint)
    labels = _ylabels(fig)
    assert {"torque [N m]", "phi_dot [rad/s]", "angle [rad]"} <= set(labels)
    assert all(re.fullmatch(r".+ \[[^\]]+\]", label) for label in labels), labels
    lines = {ax.get_ylabel(): [line.get_label() for line in ax.get_lines()] for ax in fig.axes}
    assert lines["torque [N m]"] == ["wheel_torques_0", "wheel_torques_1"]
    assert lines["phi_dot [rad/s]"] == [f"wheel_rates_{i}" for i in range(4)]
    assert lines["angle [rad]"] == ["steering_angles_0", "steering_angles_1"]
    np.testing.assert_array_equal(fig.axes[labels.index("torque [N m]")].get_lines()[0].get_ydata(), traj.extra["wheel_torques"][:, 0])


def test_a_long_run_is_drawn_through_its_extremes():
    n = 200_001
    t = np.linspace(0.0, 200.0, n)
    spike = np.zeros(n)
    spike[123_457] = 5.0  # one sample: the plot must still show it
    traj = wmrdyn.Trajectory(t, np.zeros((n, 3)), np.column_stack([spike, np.zeros(n), np.zeros(n)]), np.zeros((n, 3)), np.zeros(n))
    fig = plot_trajectory(traj)
    (u, v) = fig.axes[1].get_lines()
    assert len(u.get_xdata()) <= 25_000 and u.get_ydata().max() == 5.0
    assert u.get_xdata()[0] == 0.0 and u.get_xdata()[-1] == 200.0
