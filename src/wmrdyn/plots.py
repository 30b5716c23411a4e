"""Plots of a trajectory: the path in the plane, velocities, inputs and energy over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ._files import atomic_path
from .trajectory import Trajectory

__all__ = ["plot_trajectory", "save_trajectory_plot"]


def plot_trajectory(traj: Trajectory, *, heading_marks: int = 20, draw_robot=None):
    """A 2x2 figure: path of B in I with heading arrows; u, v, r; F_x, F_y, M_z; energy and work.

    Parameters
    ----------
    traj : Trajectory
        What to plot.
    heading_marks : int
        Number of heading arrows along the path.
    draw_robot : callable, optional
        ``draw_robot(ax, pose)`` draws the robot's footprint at a pose (x, y, psi) on the path axes;
        called at the start and the end. Where the trajectory records ``steering`` or
        ``castor_angles`` (wheeled robots), their values at that sample are passed as the keywords
        ``steering=`` and ``castor=``.

    Returns
    -------
    matplotlib.figure.Figure
    """
    # A bare Figure (no pyplot) opens no window and needs no GUI backend.
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 8), layout="constrained")
    axes = fig.subplots(2, 2)
    ax = axes[0, 0]
    x, y, psi = traj.pose.T
    ax.plot(x, y, lw=1.2, color="C0", label="path of B")
    idx = np.unique(np.linspace(0, len(traj) - 1, max(heading_marks, 2)).astype(int))
    span = max(np.ptp(x), np.ptp(y), 1e-9)
    ax.quiver(x[idx], y[idx], np.cos(psi[idx]), np.sin(psi[idx]), angles="xy", scale_units="xy",
              scale=1.0 / (0.06 * span), width=0.004, color="C3", label="heading")
    ax.plot(x[0], y[0], "o", color="C2", label="start")
    ax.plot(x[-1], y[-1], "s", color="k", label="end")
    if draw_robot is not None:
        for k in (0, -1):
            joints = {kw: traj.extra[key][k] for kw, key in (("steering", "steering"), ("castor", "castor_angles")) if key in traj.extra}
            draw_robot(ax, traj.pose[k], **joints)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="Path in the inertial frame")
    ax.legend(loc="best", fontsize="small")

    ax = axes[0, 1]
    for j, (name, unit) in enumerate((("u", "m/s"), ("v", "m/s"), ("r", "rad/s"))):
        ax.plot(traj.t, traj.velocity[:, j], label=f"{name} [{unit}]")
    ax.set(xlabel="t [s]", title="Body velocity xi in B")
    ax.legend(fontsize="small")

    ax = axes[1, 0]
    for j, (name, unit) in enumerate((("F_x", "N"), ("F_y", "N"), ("M_z", "N m"))):
        ax.plot(traj.t, traj.tau[:, j], label=f"{name} [{unit}]")
    ax.set(xlabel="t [s]", title="Applied force tau in B")
    ax.legend(fontsize="small")

    ax = axes[1, 1]
    ax.plot(traj.t, traj.kinetic_energy - traj.kinetic_energy[0], label="T(t) - T(0)")
    ax.plot(traj.t, traj.work, "--", label="work of tau")
    ax.set(xlabel="t [s]", ylabel="[J]", title="Energy: power balance")
    ax.legend(fontsize="small")
    return fig


def save_trajectory_plot(traj: Trajectory, path, **options) -> Path:
    """Draw :func:`plot_trajectory` into ``path`` (PNG, PDF or SVG by its extension), whole or not at all."""
    path = Path(path)
    fig = plot_trajectory(traj, **options)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    return path
