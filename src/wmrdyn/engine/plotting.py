"""Figures of trajectories: the path of B in the plane, and every recorded signal over time in its unit.

:meth:`Trajectory.plot <wmrdyn.engine.trajectory.Trajectory.plot>` and ``wmrdyn simulate`` draw
:func:`trajectory_figure`: the path of B in the inertial frame I (x right, y up, equal scales) with
heading arrows, the start and the end, the robot's footprint at both (asked of the model,
``model.footprint(...)``, see :class:`~wmrdyn.engine.protocol.Footprint`) and a controller's
reference path; and a panel over time for each quantity of :func:`time_panels`. Every panel's y axis
says what it shows and in which unit, and no panel mixes units: the linear velocities u, v [m/s] and
the yaw rate r [rad/s] have a panel each, as do the forces F_x, F_y [N] and the moment M_z [N m]. A
wheeled robot's trajectory adds what its user gave and wants: the wheel torques [N m], the wheel
rates [rad/s], and the steering (and castor) angles [rad] where it has them; on a tyre law the slips
and the tyre forces. Each line is named as the trajectory's CSV column (``wheel_torques_left``,
or ``wheel_torques_0`` where the trajectory does not name its entries, see
:meth:`~wmrdyn.engine.trajectory.Trajectory.labelled`).

How it reads. The axes print their numbers in full (no offset such as "1e-10+5e-1"): a signal that is
constant but for rounding is drawn on limits of +-5 % about its value, and one that is zero but for
rounding on [-1, 1]. The legends never cover a curve: a time panel keeps room above its curves for
its legend, and the path's legend stands above its axes. The layout is fixed in inches (no
constrained layout, no search for the best legend place), so a 12-panel figure draws in a fraction
of a second.

:func:`batch_figure` (:meth:`BatchTrajectory.plot <wmrdyn.engine.trajectory.BatchTrajectory.plot>`)
draws the paths of a batch's robots in one view and their body velocities and kinetic energies over
time.

The module needs Matplotlib, imported when a figure is made; it builds a bare ``Figure`` (no pyplot),
which opens no window and needs no GUI backend (``fig.savefig(path)`` writes it; in a notebook the
figure shows itself).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["time_panels", "trajectory_figure", "batch_figure", "draw_footprint", "reference_points"]

_MAX_POINTS = 20_000  # per line: a long run is drawn through the extremes of each stretch of samples
_JOINTS = (("steering", "steering"), ("castor", "castor_angles"))  # footprint keyword, trajectory extra

# the figure's layout [in]: fixed, so that no layout engine runs
_WIDTH = 12.0
_LEFT, _RIGHT, _GAP_W = 0.85, 0.25, 1.05  # margins and the gap between the two columns
_AXES_H, _GAP_H = 1.55, 0.78  # the height of a panel, the gap between rows (x label, ticks, title)
_TOP, _BOTTOM, _SUPTITLE = 0.42, 0.5, 0.38
_LEGEND_ROW = 0.24  # the room kept above a time panel's curves per row of its legend, as a fraction of their span


# -- what is drawn ---------------------------------------------------------------------------------------


def _columns(traj, name: str):
    """(line label, legend text, values) for each entry of ``traj.extra[name]``."""
    values = np.asarray(traj.extra[name], dtype=float).reshape(len(traj.t), -1)
    names = getattr(traj, "labels", {}).get(name) or tuple(str(j) for j in range(values.shape[1]))
    return [(f"{name}_{entry}", entry, values[:, j]) for j, entry in enumerate(names)]


def _panels(traj):
    """(title, ylabel, lines) with lines of (label, legend text, values): see :func:`time_panels`."""
    velocity = [
        ("Body velocity in B: u, v", "u, v [m/s]", [("u", "u", traj.velocity[:, 0]), ("v", "v", traj.velocity[:, 1])]),
        ("Yaw rate", "r [rad/s]", [("r", "r", traj.velocity[:, 2])]),
    ]
    wheeled = "wheel_torques" in traj.extra or "wheel_rates" in traj.extra
    dT = traj.kinetic_energy - traj.kinetic_energy[0]
    if "input_power" in traj.extra:  # wheels that slip: the work put in less what the tyres dissipate
        net = np.asarray(traj.extra["input_power"], dtype=float).reshape(len(traj.t)) - np.sum(traj.extra["tyre_dissipation"], axis=-1)
        work = np.concatenate([[0.0], np.cumsum(0.5 * (net[1:] + net[:-1]) * np.diff(traj.t))])
        done = "work put in - tyre dissipation"
    else:
        work = traj.work
        # a wheeled robot's tau is B w + tau: the work of the wheel torques (and of any tau)
        done = "work of the wheel torques and tau" if wheeled else "work of tau"
    energy = [("Energy: power balance", "energy [J]", [("T(t) - T(0)", "T(t) - T(0)", dT), (done, done, work)])]
    on = "Force of the wheels (and tau) on the body" if wheeled else "Applied force tau in B"
    force = [
        (f"{on}: F_x, F_y", "F_x, F_y [N]", [("F_x", "F_x", traj.tau[:, 0]), ("F_y", "F_y", traj.tau[:, 1])]),
        (f"{on}: M_z", "M_z [N m]", [("M_z", "M_z", traj.tau[:, 2])]),
    ]
    if not wheeled:
        return velocity + force + energy
    wheels = []
    if "wheel_torques" in traj.extra:
        wheels.append(("Wheel torques (the input)", "torque [N m]", _columns(traj, "wheel_torques")))
    if "wheel_rates" in traj.extra:
        wheels.append(("Wheel rates", "phi_dot [rad/s]", _columns(traj, "wheel_rates")))
    if "slip_ratios" in traj.extra:  # wheels that slip
        wheels.append(("Slip ratios", "kappa [-]", _columns(traj, "slip_ratios")))
        wheels.append(("Slip angles", "alpha [rad]", _columns(traj, "slip_angles")))
        wheels.append(("Tyre forces along each wheel", "F_x [N]", _columns(traj, "longitudinal_forces")))
        wheels.append(("Tyre forces across each wheel", "F_y [N]", _columns(traj, "lateral_forces")))
    present = [name for name in ("steering_angles", "castor_angles") if name in traj.extra]
    angles = [(label, label if len(present) > 1 else text, values) for name in present for label, text, values in _columns(traj, name)]
    if angles:
        wheels.append(("Steering and castor angles", "angle [rad]", angles))
    # (the order fills the right column, then the left one under the path: F_x, F_y and M_z side by side)
    return velocity + wheels + energy + force


def time_panels(traj) -> list[tuple[str, str, list[tuple[str, np.ndarray]]]]:
    """The panels over time that :func:`trajectory_figure` draws for ``traj``, in order.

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
        The labels of a wheeled robot's signals are their names and entries, as the CSV's columns
        (``wheel_torques_left``; ``wheel_torques_0`` where the trajectory does not name them).
    """
    return [(title, ylabel, [(label, values) for label, _, values in lines]) for title, ylabel, lines in _panels(traj)]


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


def reference_points(reference, t) -> np.ndarray | None:
    """The points (x, y) [m] in I of a reference path to draw, shape (n, 2), or None for nothing to draw.

    Parameters
    ----------
    reference : object, array_like or None
        A reference path (an object with ``at(t)`` giving x and y first, such as
        :class:`~wmrdyn.control.references.Circle`), a controller that follows one (its
        ``reference``, where it has ``tracking_error``: ``Tracking``, ``ComputedTorque``; a velocity
        law's reference is not a path and draws nothing; one that goes to a place draws that point:
        ``PoseRegulation``'s goal, ``TurnInPlace``'s held position), or points of shape (n, 2) [m] in I.
    t : array_like, shape (K,)
        The trajectory's sample times [s]: a path is drawn over their span.
    """
    if reference is None:
        return None
    if not hasattr(reference, "at") and hasattr(reference, "reference"):
        if not hasattr(reference, "tracking_error"):  # a velocity law: its reference is not a place
            return None
        reference = reference.reference
    elif not hasattr(reference, "at") and hasattr(reference, "as_law"):  # a controller that goes to a place
        place = getattr(reference, "goal", getattr(reference, "position", None))
        return None if place is None else np.asarray(place, dtype=float)[:2].reshape(1, 2)
    if hasattr(reference, "at"):
        t = np.asarray(t, dtype=float)
        if t.size == 0:
            return None
        times = np.linspace(float(t[0]), float(t[-1]), min(max(len(t), 2), 2000))
        x, y = reference.at(times)[:2]
        return np.column_stack([np.asarray(x, dtype=float), np.asarray(y, dtype=float)])
    points = np.asarray(reference, dtype=float)
    if points.ndim != 2 or points.shape[1] != 2 or not np.all(np.isfinite(points)):
        raise ValueError(
            f"reference: expected a reference path, a controller that follows one, or finite points of shape (n, 2) [m], got shape {points.shape}"
        )
    return points


# -- the robot -------------------------------------------------------------------------------------------


def _world(points, pose) -> np.ndarray:
    """r_I = (x, y) + R(psi) r_B: points (n, 2) [m] in B to I."""
    points = np.atleast_2d(np.asarray(points, dtype=float))
    c, s = math.cos(float(pose[2])), math.sin(float(pose[2]))
    return np.column_stack([pose[0] + c * points[:, 0] - s * points[:, 1], pose[1] + s * points[:, 0] + c * points[:, 1]])


def draw_footprint(ax, footprint, pose, *, color="0.25") -> list:
    """Draw a :class:`~wmrdyn.engine.protocol.Footprint` at ``pose`` on matplotlib axes ``ax`` (the plane of I).

    The chassis outline as a line, the solids (wheels) filled, the lines (a castor's arm) in the
    chassis' colour, the marks (a Swedish wheel's roller axis) light over the solids, and the
    centroid C as a small circle.

    Parameters
    ----------
    ax : matplotlib.axes.Axes
        Where to draw (x [m], y [m] in I).
    footprint : Footprint
        The outline in B (``model.footprint(...)``).
    pose : array_like, shape (3,)
        eta = (x [m], y [m], psi [rad]) of B in I.
    color : matplotlib colour
        Of the outline and the wheels.

    Returns
    -------
    list of matplotlib artists
    """
    from matplotlib.patches import Polygon

    artists = [ax.add_patch(Polygon(_world(footprint.outline, pose), closed=True, fill=False, ec=color, lw=1.0))]
    for arm in footprint.lines:
        artists.extend(ax.plot(*_world(arm, pose).T, color=color, lw=1.0))
    for wheel in footprint.solids:
        artists.append(ax.add_patch(Polygon(_world(wheel, pose), closed=True, fc=color, ec=color, alpha=0.8)))
    for roller in footprint.marks:
        artists.extend(ax.plot(*_world(roller, pose).T, color="w", lw=1.0))
    artists.extend(ax.plot(*_world(footprint.centroid, pose).T, "o", ms=4, mfc="none", color=color))
    return artists


def _joints(traj, k: int, i: int | None = None) -> dict:
    """The footprint's keywords (steering, castor) at sample k (of robot i in a batch)."""
    return {kw: np.asarray(traj.extra[key][k] if i is None else traj.extra[key][i, k]) for kw, key in _JOINTS if key in traj.extra}


def _draw_robot(ax, model, pose, joints) -> None:
    """The model's footprint at ``pose``: ``model.footprint(**joints)``, or ``model(ax, pose, **joints)``
    for a drawing function of the user's; nothing for None or a model without a footprint."""
    if model is None:
        return
    footprint = getattr(model, "footprint", None)
    if footprint is not None:
        draw_footprint(ax, footprint(**joints), pose)
    elif callable(model):
        model(ax, pose, **joints)
    # a model that cannot be drawn: the path alone (its heading arrows show the robot's heading)


# -- the layout ------------------------------------------------------------------------------------------


def _figure(rows: int, title: str | None):
    """A bare Figure of ``rows`` rows of two panels, laid out in inches; and its GridSpec."""
    from matplotlib.figure import Figure

    top = _TOP + (_SUPTITLE if title else 0.0)
    height = rows * _AXES_H + (rows - 1) * _GAP_H + top + _BOTTOM
    axes_w = (_WIDTH - _LEFT - _RIGHT - _GAP_W) / 2
    fig = Figure(figsize=(_WIDTH, height))
    grid = fig.add_gridspec(rows, 2, left=_LEFT / _WIDTH, right=1 - _RIGHT / _WIDTH, bottom=_BOTTOM / height,
                            top=1 - top / height, wspace=_GAP_W / axes_w, hspace=_GAP_H / _AXES_H)  # fmt: skip
    if title:
        fig.suptitle(title, y=1 - 0.12 / height, va="top", fontsize="large")
    return fig, grid


def _limits(lines) -> tuple[float, float] | None:
    """The y limits of a panel's curves, or None where their extremes are not finite."""
    finite = [v[np.isfinite(v)] for _, _, v in lines]
    finite = [v for v in finite if v.size]
    if not finite:
        return None
    lo = min(float(np.min(v)) for v in finite)
    hi = max(float(np.max(v)) for v in finite)
    scale = max(abs(lo), abs(hi))
    if scale < 1e-10:  # zero but for rounding: no axis zoomed in on 1e-17 noise
        return -1.0, 1.0
    if hi - lo <= 1e-6 * scale:  # constant but for rounding: +-5 % about its value, no offset
        c = 0.5 * (lo + hi)
        return c - 0.05 * abs(c), c + 0.05 * abs(c)
    return lo, hi


def _time_panel(ax, t, title, ylabel, lines) -> None:
    for label, _, values in lines:
        keep = _envelope(len(t), np.asarray(values))
        ax.plot(t[keep], values[keep], lw=1.1, ls="--" if label.startswith("work") else "-", label=label)
    ax.set(ylabel=ylabel, title=title, xlabel="t [s]")
    ax.title.set_fontsize("medium")
    ax.grid(True, lw=0.4, alpha=0.5)
    ax.ticklabel_format(useOffset=False)
    limits = _limits(lines)
    n_rows = 0
    if len(lines) > 1:
        wide = max(len(text) for _, text, _ in lines) > 12
        ncol = min(len(lines), 3 if wide else 6)
        n_rows = math.ceil(len(lines) / ncol)
        handles = ax.get_lines()[-len(lines) :]
        ax.legend(handles, [text for _, text, _ in lines], loc="upper right", ncol=ncol, fontsize="x-small",
                  borderaxespad=0.3, handlelength=1.4, columnspacing=1.0, framealpha=0.85)  # fmt: skip
    if limits is not None:
        lo, hi = limits
        span = hi - lo
        ax.set_ylim(lo - 0.05 * span, hi + (0.05 + _LEGEND_ROW * n_rows) * span)


def _path_panel(ax, traj_pose, heading_marks, points, title="Path of B in I") -> None:
    """The path of B with heading arrows, start and end, and the reference (``points``) where given."""
    x, y, psi = traj_pose.T
    n = len(x)
    if points is not None and len(points) == 1:  # a controller's goal, a point
        ax.plot(points[:, 0], points[:, 1], ls="none", marker="x", ms=9, mew=2.0, color="0.3", label="goal")
    elif points is not None:
        ax.plot(points[:, 0], points[:, 1], lw=1.0, ls="--", color="0.45", label="reference")
    keep = np.unique(np.concatenate([_envelope(n, x), _envelope(n, y)]))
    ax.plot(x[keep], y[keep], lw=1.2, color="C0", label="path of B")
    idx = np.unique(np.linspace(0, n - 1, max(heading_marks, 2)).astype(int))
    span = max(float(np.max(x) - np.min(x)), float(np.max(y) - np.min(y)), 1e-9)
    ax.quiver(x[idx], y[idx], np.cos(psi[idx]), np.sin(psi[idx]), angles="xy", scale_units="xy",
              scale=1.0 / (0.06 * span), width=0.004, color="C3", label="heading")  # fmt: skip
    ax.plot(x[0], y[0], "o", color="C2", label="start")
    ax.plot(x[-1], y[-1], "s", color="k", label="end")
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x [m]", ylabel="y [m]")
    ax.set_title(title, loc="left", fontsize="medium")
    ax.ticklabel_format(useOffset=False)
    ax.grid(True, lw=0.4, alpha=0.5)
    # above the axes, right of the title: the footprints and the path stay uncovered
    ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=5, fontsize="x-small", borderaxespad=0.2,
              frameon=False, handlelength=1.4, columnspacing=1.0)  # fmt: skip


# -- the figures -----------------------------------------------------------------------------------------


def trajectory_figure(traj, *, model=None, reference=None, heading_marks: int = 20, title: str | None = None):
    """A figure of one robot's run: the path of B in I, and each of :func:`time_panels` over time.

    The path takes the top of the left column; the time panels (u and v; r; for a wheeled robot the
    wheel torques, wheel rates and steering angles, and on a tyre law the slips and tyre forces; F_x
    and F_y; M_z; energy and work) fill the rest, each with its unit on its y axis. A line of more
    than 20 000 samples is drawn through the smallest and largest sample of each stretch of them, so
    that its extremes stay visible.

    Parameters
    ----------
    traj : Trajectory
        What to plot.
    model : model or callable, optional
        The simulated model (a trajectory does not record it): its ``footprint(...)`` is drawn at the
        start and the end, at the steering and castor angles recorded there, and where ``traj`` does
        not name its entries the model's names are used (:meth:`Trajectory.labelled
        <wmrdyn.engine.trajectory.Trajectory.labelled>`). A callable ``draw(ax, pose, **joints)``
        draws a robot of the user's instead (``joints``: ``steering=``, ``castor=`` where recorded).
        None: the path alone.
    reference : object or array_like, optional
        A controller's reference path, drawn dashed: the controller (``Tracking``,
        ``ComputedTorque``), its reference (``Line``, ``Circle``, ...), or points of shape (n, 2) [m]
        in I (see :func:`reference_points`).
    heading_marks : int
        Number of heading arrows along the path (at least 2: at the start and the end).
    title : str, optional
        The figure's title (``wmrdyn simulate`` names the scenario file).

    Returns
    -------
    matplotlib.figure.Figure
    """
    if len(traj.t) == 0:
        raise ValueError("traj: no samples to plot")
    if isinstance(heading_marks, bool) or not isinstance(heading_marks, (int, np.integer)) or heading_marks < 0:
        raise ValueError(f"heading_marks: expected an integer >= 0 (at least 2 are drawn: at the start and the end), got {heading_marks!r}")
    if model is not None and not getattr(traj, "labels", None) and hasattr(model, "dynamics") and hasattr(traj, "labelled"):
        try:
            traj = traj.labelled(model)
        except (TypeError, ValueError, NotImplementedError):  # names are for reading only: numbers serve
            pass
    points = reference_points(reference, traj.t)
    panels = _panels(traj)
    n = len(panels)
    rows = math.ceil(n / 2) + 1
    span_rows = 2 * rows - n  # the path's height in rows (2 or 3); the rest of the grid holds panels
    fig, grid = _figure(rows, title)
    ax = fig.add_subplot(grid[:span_rows, 0])
    _path_panel(ax, np.asarray(traj.pose, dtype=float), heading_marks, points)
    for k in (0, -1):
        _draw_robot(ax, model, traj.pose[k], _joints(traj, k))

    cells = [grid[i, 1] for i in range(rows)] + [grid[i, 0] for i in range(span_rows, rows)]
    first = None
    t = np.asarray(traj.t, dtype=float)
    for (name, ylabel, lines), cell in zip(panels, cells):
        ax = fig.add_subplot(cell, sharex=first)
        first = first or ax
        _time_panel(ax, t, name, ylabel, lines)
    return fig


def batch_figure(traj, *, model=None, reference=None, robots=None, title: str | None = None):
    """A figure of a batch: every robot's path of B in I in one view, and its u, v and r over time.

    Each robot has a colour of its own, the same in every panel; with up to 10 robots a legend
    names them. Footprints are drawn at the start and the end where a model is given.

    Parameters
    ----------
    traj : BatchTrajectory
        What to plot.
    model : model, sequence of models or callable, optional
        The simulated model, drawn for every robot, or one per robot (see :func:`trajectory_figure`).
    reference : object or array_like, optional
        A reference path drawn dashed (see :func:`reference_points`).
    robots : sequence of int, optional
        Which robots to draw (default: all, up to the first 50).
    title : str, optional
        The figure's title (default: how many robots of how many are drawn).

    Returns
    -------
    matplotlib.figure.Figure
    """
    N = traj.pose.shape[0]
    if len(traj.t) == 0 or N == 0:
        raise ValueError("traj: no samples to plot")
    chosen = list(range(min(N, 50))) if robots is None else [int(i) for i in np.atleast_1d(robots)]
    if not chosen or any(not -N <= i < N for i in chosen):
        raise ValueError(f"robots: expected robot indices in [-{N}, {N}), got {robots!r}")
    models = list(model) if isinstance(model, (list, tuple)) else [model] * N
    if len(models) != N:
        raise ValueError(f"model: expected one model or one per robot ({N}), got {len(models)}")
    if title is None:
        title = f"{N} robot{'s' if N != 1 else ''}" + ("" if len(chosen) == N else f", {len(chosen)} drawn")
    fig, grid = _figure(3, title)
    ax = fig.add_subplot(grid[:, 0])
    t = np.asarray(traj.t, dtype=float)
    points = reference_points(reference, t)
    if points is not None:
        ax.plot(points[:, 0], points[:, 1], lw=1.0, ls="--", color="0.45", label="reference")
    named = len(chosen) <= 10
    for c, i in enumerate(chosen):
        pose = np.asarray(traj.pose[i], dtype=float)
        keep = np.unique(np.concatenate([_envelope(len(t), pose[:, 0]), _envelope(len(t), pose[:, 1])]))
        ax.plot(pose[keep, 0], pose[keep, 1], lw=1.0, color=f"C{c % 10}", label=f"robot {i % N}" if named else None)
        ax.plot(pose[-1, 0], pose[-1, 1], "s", ms=3, color=f"C{c % 10}")
        for k in (0, -1):
            _draw_robot(ax, models[i], pose[k], _joints(traj, k, i))
    ax.set_aspect("equal", adjustable="datalim")
    ax.set(xlabel="x [m]", ylabel="y [m]")
    ax.set_title("Paths of B in I (ends marked)", loc="left", fontsize="medium")
    ax.ticklabel_format(useOffset=False)
    ax.grid(True, lw=0.4, alpha=0.5)
    if named or points is not None:
        ax.legend(loc="lower right", bbox_to_anchor=(1.0, 1.0), ncol=min(len(chosen) + (points is not None), 6),
                  fontsize="x-small", borderaxespad=0.2, frameon=False)  # fmt: skip
    panels = [("Body velocity in B: u", "u [m/s]", traj.velocity[..., 0]), ("Body velocity in B: v", "v [m/s]", traj.velocity[..., 1]),
              ("Yaw rate", "r [rad/s]", traj.velocity[..., 2])]  # fmt: skip
    first = None
    for row, (name, ylabel, values) in enumerate(panels):
        ax = fig.add_subplot(grid[row, 1], sharex=first)
        first = first or ax
        lines = [(f"robot {i % N}", f"robot {i % N}", np.asarray(values[i], dtype=float)) for i in chosen]
        for c, (label, _, v) in enumerate(lines):
            keep = _envelope(len(t), v)
            ax.plot(t[keep], v[keep], lw=1.0, color=f"C{c % 10}", label=label)
        ax.set(ylabel=ylabel, title=name, xlabel="t [s]")
        ax.title.set_fontsize("medium")
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.ticklabel_format(useOffset=False)
        limits = _limits(lines)
        if limits is not None:
            lo, hi = limits
            ax.set_ylim(lo - 0.05 * (hi - lo), hi + 0.05 * (hi - lo))
    return fig
