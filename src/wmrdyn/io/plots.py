"""Plots of a trajectory (the path in the plane, and every recorded signal over time with its unit) and of an identification's fit.

Every panel's y axis says what it shows and in which unit, and no panel mixes units: the linear
velocities u, v [m/s] and the yaw rate r [rad/s] have a panel each, as do the forces F_x, F_y [N] and
the moment M_z [N m]. A wheeled robot's trajectory adds what its user gave and wants: the wheel
torques [N m], the wheel rates [rad/s], and the steering (and castor) angles [rad] where it has them.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .._files import atomic_path
from ..engine.trajectory import Trajectory

__all__ = ["plot_trajectory", "save_trajectory_plot", "time_panels", "plot_identification", "save_identification_plot"]


def time_panels(traj: Trajectory) -> list[tuple[str, str, list[tuple[str, np.ndarray]]]]:
    """The panels over time that :func:`plot_trajectory` draws for ``traj``, in order.

    Parameters
    ----------
    traj : Trajectory
        The samples; its ``extra`` entries ``wheel_torques``, ``wheel_rates``, ``steering_angles``
        and ``castor_angles`` (a wheeled robot's) get panels of their own, as do the slip ratios,
        slip angles and tyre forces of a robot on a tyre law (whose energy panel shows the work put in
        less what the tyres dissipate).

    Returns
    -------
    list of (title, ylabel, lines)
        ``ylabel`` names the quantity and its unit in brackets; ``lines`` are (label, values) pairs.
        The labels of a wheeled robot's signals are their CSV columns (``wheel_torques_0``, ...).
    """

    def columns(name):
        values = np.asarray(traj.extra[name], dtype=float).reshape(len(traj), -1)
        return [(f"{name}_{j}", values[:, j]) for j in range(values.shape[1])]

    velocity = [
        ("Body velocity in B: u, v", "u, v [m/s]", [("u", traj.velocity[:, 0]), ("v", traj.velocity[:, 1])]),
        ("Yaw rate", "r [rad/s]", [("r", traj.velocity[:, 2])]),
    ]
    dT = traj.kinetic_energy - traj.kinetic_energy[0]
    if "input_power" in traj.extra:  # wheels that slip: the work put in less what the tyres dissipate
        net = np.asarray(traj.extra["input_power"], dtype=float) - np.sum(traj.extra["tyre_dissipation"], axis=-1)
        work = np.concatenate([[0.0], np.cumsum(0.5 * (net[1:] + net[:-1]) * np.diff(traj.t))])
        energy = [("Energy: power balance", "energy [J]", [("T(t) - T(0)", dT), ("work in - tyre dissipation", work)])]
    else:
        energy = [("Energy: power balance", "energy [J]", [("T(t) - T(0)", dT), ("work of tau", traj.work)])]
    wheeled = "wheel_torques" in traj.extra or "wheel_rates" in traj.extra
    on = "Force of the wheels (and tau) on the body" if wheeled else "Applied force tau in B"
    force = [
        (f"{on}: F_x, F_y", "F_x, F_y [N]", [("F_x", traj.tau[:, 0]), ("F_y", traj.tau[:, 1])]),
        (f"{on}: M_z", "M_z [N m]", [("M_z", traj.tau[:, 2])]),
    ]
    if not wheeled:
        return velocity + force + energy
    wheels = []
    if "wheel_torques" in traj.extra:
        wheels.append(("Wheel torques (the input)", "torque [N m]", columns("wheel_torques")))
    if "wheel_rates" in traj.extra:
        wheels.append(("Wheel rates", "phi_dot [rad/s]", columns("wheel_rates")))
    if "slip_ratios" in traj.extra:  # wheels that slip
        wheels.append(("Slip ratios", "kappa [-]", columns("slip_ratios")))
        wheels.append(("Slip angles", "alpha [rad]", columns("slip_angles")))
        wheels.append(("Tyre forces along each wheel", "F_x [N]", columns("longitudinal_forces")))
        wheels.append(("Tyre forces across each wheel", "F_y [N]", columns("lateral_forces")))
    angles = [line for name in ("steering_angles", "castor_angles") if name in traj.extra for line in columns(name)]
    if angles:
        wheels.append(("Steering and castor angles", "angle [rad]", angles))
    # (the order fills the right column, then the left one under the path: F_x, F_y and M_z side by side)
    return velocity + wheels + energy + force


_MAX_POINTS = 20_000  # per line: a long run is drawn through the extremes of each stretch of samples


def _envelope(n: int, values: np.ndarray) -> np.ndarray:
    """Indices of at most about _MAX_POINTS samples of ``values`` that keep its extremes: the first
    and last sample, and the smallest and largest of each stretch, so no peak is lost."""
    if n <= _MAX_POINTS:
        return np.arange(n)
    size = math.ceil(n / (_MAX_POINTS // 2))
    m = (n // size) * size
    blocks = values[:m].reshape(-1, size)
    start = np.arange(0, m, size)
    picks = np.concatenate([start + np.argmin(blocks, axis=1), start + np.argmax(blocks, axis=1), np.arange(m, n), [0, n - 1]])
    return np.unique(picks)


def plot_trajectory(traj: Trajectory, *, heading_marks: int = 20, draw_robot=None):
    """A figure: the path of B in I with heading arrows, and each of :func:`time_panels` over time.

    The path takes the top of the left column; the time panels (u and v; r; for a wheeled robot the
    wheel torques, wheel rates and steering angles; F_x and F_y; M_z; energy and work) fill the rest,
    each with its unit on its y axis. A line of more than 20 000 samples is drawn through the
    smallest and largest sample of each stretch of them, so that its extremes stay visible.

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

    panels = time_panels(traj)
    n = len(panels)
    rows = math.ceil(n / 2) + 1
    span_rows = 2 * rows - n  # the path's height in rows (2 or 3); the rest of the grid holds panels
    fig = Figure(figsize=(12, 2.3 * rows + 0.6), layout="constrained")
    grid = fig.add_gridspec(rows, 2)
    ax = fig.add_subplot(grid[:span_rows, 0])
    _draw_path(ax, traj, heading_marks, draw_robot)

    cells = [grid[i, 1] for i in range(rows)] + [grid[i, 0] for i in range(span_rows, rows)]
    first = None
    for (title, ylabel, lines), cell in zip(panels, cells):
        ax = fig.add_subplot(cell, sharex=first)
        first = first or ax
        for label, values in lines:
            keep = _envelope(len(traj), np.asarray(values))
            ax.plot(traj.t[keep], values[keep], lw=1.1, ls="--" if label.startswith("work") else "-", label=label)
        if max(float(np.max(np.abs(values), initial=0.0)) for _, values in lines) < 1e-10:
            ax.set_ylim(-1.0, 1.0)  # zero but for rounding: no axis zoomed in on 1e-17 noise
        ax.set(ylabel=ylabel, title=title, xlabel="t [s]")
        ax.title.set_fontsize("medium")
        ax.grid(True, lw=0.4, alpha=0.5)
        if len(lines) > 1:
            ax.legend(fontsize="x-small", ncol=min(len(lines), 4), loc="best")
    return fig


def _draw_path(ax, traj: Trajectory, heading_marks: int, draw_robot) -> None:
    x, y, psi = traj.pose.T
    keep = np.unique(np.concatenate([_envelope(len(traj), x), _envelope(len(traj), y)]))
    ax.plot(x[keep], y[keep], lw=1.2, color="C0", label="path of B")
    idx = np.unique(np.linspace(0, len(traj) - 1, max(heading_marks, 2)).astype(int))
    span = max(float(np.max(x) - np.min(x)), float(np.max(y) - np.min(y)), 1e-9)
    ax.quiver(x[idx], y[idx], np.cos(psi[idx]), np.sin(psi[idx]), angles="xy", scale_units="xy",
              scale=1.0 / (0.06 * span), width=0.004, color="C3", label="heading")  # fmt: skip
    ax.plot(x[0], y[0], "o", color="C2", label="start")
    ax.plot(x[-1], y[-1], "s", color="k", label="end")
    if draw_robot is not None:
        for k in (0, -1):
            joints = {kw: traj.extra[key][k] for kw, key in (("steering", "steering"), ("castor", "castor_angles")) if key in traj.extra}
            draw_robot(ax, traj.pose[k], **joints)
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x [m]", ylabel="y [m]", title="Path of B in the inertial frame")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.legend(loc="best", fontsize="small")


def save_trajectory_plot(traj: Trajectory, path, **options) -> Path:
    """Draw :func:`plot_trajectory` into ``path`` (PNG, PDF or SVG by its extension), whole or not at all.

    Parameters
    ----------
    traj : Trajectory
        What to plot.
    path : str or Path
        The file to write (replaced if it exists).
    **options
        Passed to :func:`plot_trajectory` (``heading_marks``, ``draw_robot``).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    fig = plot_trajectory(traj, **options)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110)
    return path


# -- the fit of an identification -----------------------------------------------------------------------


def plot_identification(result):
    """A figure of an identification's fit: each equation's logged force against the fitted one, and the residual.

    One row of panels per fitted equation (F_x [N], F_y [N], M_z [N m]; a differential drive's F_x and
    M_z): on the left the logged generalized force tau and Y(xi, xi_dot) theta of the estimate over
    time, on the right their difference, each in its own unit. The title gives the estimates with
    their standard errors.

    Parameters
    ----------
    result : Identification
        What :func:`wmrdyn.identification.identify` returned.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    R = len(result.rows)
    fig = Figure(figsize=(12, 2.4 * R + 1.0), layout="constrained")
    grid = fig.add_gridspec(R, 2, width_ratios=(3, 2))
    t = result.t
    keep = np.unique(np.concatenate([_envelope(len(t), np.asarray(result.tau[:, j])) for j in range(R)]))
    first = None
    for j, (name, unit) in enumerate(zip(result.rows, result.units)):
        ax = fig.add_subplot(grid[j, 0], sharex=first)
        first = first or ax
        ax.plot(t[keep], result.tau[keep, j], lw=1.0, color="0.55", label=f"{name} logged")
        ax.plot(t[keep], result.tau_fit[keep, j], lw=1.1, ls="--", color="C0", label=f"{name} = Y theta (fit)")
        ax.set(ylabel=f"{name} [{unit}]", xlabel="t [s]", title=f"{name}: logged and fitted")
        ax.legend(fontsize="x-small", loc="best")
        res = fig.add_subplot(grid[j, 1], sharex=first)
        r = result.residuals[:, j]
        res.plot(t[keep], r[keep], lw=0.8, color="C3")
        rms = float(np.sqrt(np.mean(r**2))) if r.size else 0.0
        res.set(ylabel=f"residual [{unit}]", xlabel="t [s]", title=f"{name} residual (rms {rms:.3g} {unit})")
        for a in (ax, res):
            a.title.set_fontsize("medium")
            a.grid(True, lw=0.4, alpha=0.5)
    est = ", ".join(f"{k} = {v:.4g} +- {result.stderr[k]:.2g}" for k, v in result.parameters.items() if k != "inertia_about_body")
    fig.suptitle(f"Identification: {est}; condition number {result.condition_number:.3g}", fontsize="medium")
    return fig


def save_identification_plot(result, path) -> Path:
    """Draw :func:`plot_identification` into ``path`` (PNG, PDF or SVG by its extension), whole or not at all.

    Parameters
    ----------
    result : Identification
        What :func:`wmrdyn.identification.identify` returned.
    path : str or Path
        The file to write (replaced if it exists).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    fig = plot_identification(result)
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format=path.suffix.lstrip(".").lower() or "png")
    return path
