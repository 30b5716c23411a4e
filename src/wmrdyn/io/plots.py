"""The figures ``wmrdyn`` writes: a trajectory's (drawn by :mod:`wmrdyn.engine.plotting`, which
:meth:`Trajectory.plot <wmrdyn.engine.trajectory.Trajectory.plot>` draws too) saved to a file whole
or not at all, and an identification's fit.

The trajectory figure shows the path of B in I and every recorded signal over time, each panel with
its unit on its y axis and no panel mixing units (see :mod:`wmrdyn.engine.plotting`).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .._files import atomic_path
from ..engine.plotting import _envelope, time_panels, trajectory_figure
from ..engine.trajectory import Trajectory

__all__ = ["plot_trajectory", "save_trajectory_plot", "time_panels", "plot_identification", "save_identification_plot"]


def plot_trajectory(traj: Trajectory, *, heading_marks: int = 20, draw_robot=None, reference=None, title: str | None = None):
    """A figure: the path of B in I with heading arrows, and each of :func:`time_panels` over time.

    :meth:`Trajectory.plot <wmrdyn.engine.trajectory.Trajectory.plot>` (and
    :func:`wmrdyn.engine.plotting.trajectory_figure`) with the name ``wmrdyn simulate`` has always
    called it by.

    Parameters
    ----------
    traj : Trajectory
        What to plot.
    heading_marks : int
        Number of heading arrows along the path.
    draw_robot : model or callable, optional
        The simulated model, whose ``footprint(...)`` is drawn at the start and the end (and whose
        names label the lines); or a function ``draw_robot(ax, pose, **joints)`` that draws the robot
        at a pose (x, y, psi) on the path axes, with the keywords ``steering=`` and ``castor=`` where
        the trajectory records them.
    reference : object or array_like, optional
        A controller's reference path to draw: the controller, its reference, or points (n, 2) [m] in I.
    title : str, optional
        The figure's title.

    Returns
    -------
    matplotlib.figure.Figure
    """
    return trajectory_figure(traj, model=draw_robot, reference=reference, heading_marks=heading_marks, title=title)


def save_trajectory_plot(traj: Trajectory, path, **options) -> Path:
    """Draw :func:`plot_trajectory` into ``path`` (PNG, PDF or SVG by its extension), whole or not at all.

    Parameters
    ----------
    traj : Trajectory
        What to plot.
    path : str or Path
        The file to write (replaced if it exists).
    **options
        Passed to :func:`plot_trajectory` (``heading_marks``, ``draw_robot``, ``reference``, ``title``).

    Returns
    -------
    Path
        ``path``.
    """
    path = Path(path)
    fig = plot_trajectory(traj, **options)
    kind = path.suffix.lstrip(".").lower() or "png"  # the temporary file's name says nothing of the format
    # PNG: zlib's fastest level, a file a tenth larger for a third less encoding time than its default
    png = {"pil_kwargs": {"compress_level": 1}} if kind == "png" else {}
    with atomic_path(path) as tmp:
        fig.savefig(tmp, dpi=110, format=kind, **png)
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
