"""Trajectory plots: four panels, the robot drawn at its recorded joint angles, files whole or absent."""

import numpy as np

import wmrdyn
from wmrdyn.plots import plot_trajectory, save_trajectory_plot


def short_traj(**extra):
    body = wmrdyn.RigidBody(2.0, 0.1, (0.1, 0.0))
    t = wmrdyn.simulate(body, duration=0.5, dt=0.05, velocity=(1.0, 0.0, 0.5))
    return wmrdyn.Trajectory(t.t, t.pose, t.velocity, t.tau, t.kinetic_energy, extra=extra)


def test_four_panels_and_robot_drawn_at_recorded_steering():
    calls = []
    traj = short_traj(steering=np.linspace(0, 0.3, 11)[:, None])
    fig = plot_trajectory(traj, draw_robot=lambda ax, pose, **kw: calls.append((pose, kw)))
    assert len(fig.axes) == 4
    assert [c[1]["steering"][0] for c in calls] == [0.0, 0.3]
    np.testing.assert_array_equal(calls[1][0], traj.pose[-1])


def test_saved_png(tmp_path):
    path = save_trajectory_plot(short_traj(), tmp_path / "p.png")
    assert path.read_bytes()[:4] == b"\x89PNG" and list(tmp_path.iterdir()) == [path]
