"""Trajectory plots: a panel per quantity, the robot drawn at its recorded joint angles, files whole or absent."""

import re

import numpy as np
import pytest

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
    # the format from the name's suffix, PNG without one (the temporary file's own name says nothing)
    bare = save_trajectory_plot(short_traj(), tmp_path / "figure")
    assert bare.read_bytes()[:4] == b"\x89PNG"
    assert save_trajectory_plot(short_traj(), tmp_path / "p.pdf").read_bytes()[:4] == b"%PDF"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["figure", "p.pdf", "p.png"]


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
    # the legends name the wheels as the robot does (simulate gives the trajectory the model's names)
    assert lines["torque [N m]"] == ["wheel_torques_rear_left", "wheel_torques_rear_right"]
    assert lines["phi_dot [rad/s]"] == [f"wheel_rates_{w}" for w in ("rear_left", "rear_right", "front_left", "front_right")]
    assert lines["angle [rad]"] == ["steering_angles_front_left", "steering_angles_front_right"]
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


# -- Trajectory.plot: the model drawn and naming the lines, the reference, fast and legible panels ---------


def _drive():
    body = wmrdyn.RigidBody(10.0, 0.5, (0.05, 0.0))
    return wmrdyn.DifferentialDrive(body, 0.05, 0.2, wheel_spin_inertia=1e-3)


def _drawn(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig).draw()
    return fig


def test_plot_returns_the_figure_and_draws_the_robot_given_as_the_model():
    from matplotlib.figure import Figure

    robot = _drive()
    traj = wmrdyn.simulate(robot, duration=0.2, dt=0.01, wheel_torques=(0.2, 0.3), backend="numpy", progress=False)
    fig = traj.plot(model=robot, title="a run")
    assert isinstance(fig, Figure) and fig._suptitle.get_text() == "a run"
    path = fig.axes[0]
    assert len(path.patches) == 2 * (1 + 2)  # at the start and the end: the chassis and two wheels
    # the old entry point took a drawing function; the robot itself works there too now
    fig = plot_trajectory(traj, draw_robot=robot)
    assert len(fig.axes[0].patches) == 6
    lines = {ax.get_ylabel(): [line.get_label() for line in ax.get_lines()] for ax in fig.axes}
    assert lines["torque [N m]"] == ["wheel_torques_left", "wheel_torques_right"]  # named by the model
    legend = fig.axes[[ax.get_ylabel() for ax in fig.axes].index("torque [N m]")].get_legend()
    assert [t.get_text() for t in legend.get_texts()] == ["left", "right"]


def test_a_wheeled_robot_says_the_wheel_torques_do_the_work():
    robot = _drive()
    traj = wmrdyn.simulate(robot, duration=0.2, dt=0.01, wheel_torques=(0.2, 0.3), backend="numpy", progress=False)
    energy = next(ax for ax in traj.plot().axes if ax.get_ylabel() == "energy [J]")
    assert [line.get_label() for line in energy.get_lines()] == ["T(t) - T(0)", "work of the wheel torques and tau"]
    body = next(ax for ax in short_traj().plot().axes if ax.get_ylabel() == "energy [J]")
    assert body.get_lines()[1].get_label() == "work of tau"


def test_the_reference_path_of_a_controller_is_drawn():
    from wmrdyn.control.references import Circle
    from wmrdyn.engine.plotting import reference_points

    circle = Circle((0.0, 1.0), 1.0, 0.5)
    traj = short_traj()

    class Follower:  # what a path-following controller has (Tracking, ComputedTorque)
        reference = circle

        def tracking_error(self, t, pose):
            return np.zeros(len(t))

    class VelocityLaw:  # a velocity law's reference is a velocity, not a place
        reference = (0.5, 0.0, 0.1)

    for given in (circle, Follower()):
        fig = traj.plot(reference=given)
        (ref,) = [line for line in fig.axes[0].get_lines() if line.get_label() == "reference"]
        x, y = circle.at(np.linspace(traj.t[0], traj.t[-1], len(ref.get_xdata())))[:2]  # over the run's span
        np.testing.assert_allclose(ref.get_xdata(), x)
        np.testing.assert_allclose(ref.get_ydata(), y)
    assert reference_points(VelocityLaw(), traj.t) is None
    assert "reference" not in [line.get_label() for line in traj.plot(reference=VelocityLaw()).axes[0].get_lines()]
    np.testing.assert_array_equal(reference_points([[0, 0], [1, 1]], traj.t), [[0.0, 0.0], [1.0, 1.0]])


def test_a_near_constant_signal_has_no_offset_and_sensible_limits():
    t = np.linspace(0.0, 1.0, 101)
    r = 0.5 + 1e-10 * np.sin(7 * t)  # constant but for rounding: the figure once said "1e-10+5e-1"
    z = 0 * t
    traj = wmrdyn.Trajectory(t, np.column_stack([z, z, 0.5 * t]), np.column_stack([z, z, r]), np.zeros((101, 3)), 1e-17 * t)
    fig = _drawn(traj.plot())
    for ax in fig.axes:
        assert ax.yaxis.get_major_formatter().get_offset() == "" and ax.xaxis.get_major_formatter().get_offset() == ""
        assert all("e-" not in label.get_text() and "e+" not in label.get_text() for label in ax.get_yticklabels())
    yaw = next(ax for ax in fig.axes if ax.get_ylabel() == "r [rad/s]")
    lo, hi = yaw.get_ylim()
    assert 0.45 < lo < 0.48 and 0.52 < hi < 0.55  # +-5 % about 0.5, not zoomed in on 1e-10
    assert len({label.get_text() for label in yaw.get_yticklabels()}) > 2  # ticks that tell values apart
    energy = next(ax for ax in fig.axes if ax.get_ylabel() == "energy [J]")
    assert (
        energy.get_ylim()[0] == pytest.approx(-1.1) and energy.get_ylim()[1] > 1.0
    )  # zero but for rounding: [-1, 1] and room for the legend


def test_no_legend_covers_a_curve_on_the_skid_steer():
    body = wmrdyn.RigidBody(10.0, 0.5, (0.05, 0.0))
    robot = wmrdyn.SkidSteer(body, 0.08, 0.2, 0.2, wheel_spin_inertia=1e-3, ground=wmrdyn.Coulomb(0.6))
    traj = wmrdyn.simulate(robot, duration=0.05, dt=1e-3, wheel_torques=(1.0, 3.0), backend="numpy", progress=False)
    fig = _drawn(traj.plot(model=robot))
    assert len(fig.axes) == 12
    checked = 0
    for ax in fig.axes[1:]:
        legend = ax.get_legend()
        if legend is None:
            continue
        box = legend.get_window_extent()
        for line in ax.get_lines():
            xy = ax.transData.transform(np.column_stack([line.get_xdata(), line.get_ydata()]))
            inside = (xy[:, 0] > box.x0) & (xy[:, 0] < box.x1) & (xy[:, 1] > box.y0) & (xy[:, 1] < box.y1)
            assert not inside.any(), (ax.get_title(), line.get_label())
        checked += 1
    assert checked >= 8
    assert fig.get_layout_engine() is None  # laid out in inches: no constrained layout to pay for


def test_a_batch_plots_every_robots_path_and_velocity():
    robot = _drive()
    batch = wmrdyn.simulate_batch(
        robot, duration=0.2, dt=0.01, wheel_torques=[[0.2, 0.3], [0.3, 0.2], [0.1, 0.1]], backend="numpy", progress=False
    )
    fig = batch.plot(model=robot)
    assert [ax.get_ylabel() for ax in fig.axes] == ["y [m]", "u [m/s]", "v [m/s]", "r [rad/s]"]
    paths = [line for line in fig.axes[0].get_lines() if line.get_label().startswith("robot")]
    assert [line.get_label() for line in paths] == ["robot 0", "robot 1", "robot 2"]
    np.testing.assert_array_equal(paths[1].get_xdata(), batch.pose[1, :, 0])
    assert len(fig.axes[0].patches) == 3 * 2 * 3 and len(fig.axes[1].get_lines()) == 3
    assert len(batch.plot(robots=[2]).axes[1].get_lines()) == 1


def test_the_cli_figure_names_the_scenario_draws_the_reference_and_the_columns_name_the_wheels(tmp_path, monkeypatch):
    import wmrdyn.io.plots
    from wmrdyn.io.cli import main

    toml = "\n".join([
        "[robot]", 'type = "differential-drive"', "mass = 10.0", "inertia = 0.5", "centroid = [0.1, 0.0]", "wheel_radius = 0.07",
        "half_track = 0.21", "wheel_mass = 0.5", "wheel_spin_inertia = 0.01",
        "[initial]", "pose = [0.5, 0.0, 0.0]",
        "[controller]", 'type = "tracking"', "k = [2.0, 8.0, 4.0]", "kv = 12.0",
        "[controller.reference]", 'type = "figure-eight"', "size = 2.0", "period = 20.0", "centre = [0.0, 0.1]",
        "[simulation]", "duration = 0.1", "dt = 0.002",
    ])  # fmt: skip
    (tmp_path / "track.toml").write_text(toml + "\n")
    seen = {}
    real = wmrdyn.io.plots.save_trajectory_plot

    def spy(traj, path, **options):
        seen.update(options, traj=traj)
        return real(traj, path, **options)

    monkeypatch.setattr(wmrdyn.io.plots, "save_trajectory_plot", spy)
    assert main(["simulate", str(tmp_path / "track.toml"), "--out", str(tmp_path / "o"), "-q"]) == 0
    assert seen["title"] == "wmrdyn: track.toml"
    assert seen["reference"].reference.__class__.__name__ == "FigureEight"
    assert seen["draw_robot"].__class__.__name__ == "DifferentialDrive"
    header = (tmp_path / "o" / "trajectory.csv").read_text().splitlines()[0].split(",")
    assert "wheel_torques_left" in header and "wheel_rates_right" in header and "controller_state_0" not in header
    back = wmrdyn.Trajectory.from_csv(tmp_path / "o" / "trajectory.csv")
    assert back.labels["wheel_torques"] == ("left", "right") and back.extra["wheel_rates"].shape[1] == 2
