"""Replay: drive the model with a log's inputs from its recorded state, and measure how far it drifts.

:func:`replay` runs the robot open loop under the logged wheel torques (or, for a robot with DC motors,
the logged voltages; for a rigid body its tau), started from the logged pose and velocity, and compares
the simulated pose and velocity with the logged ones over horizons of 1 s, 5 s and the whole run. Each
horizon splits the log into consecutive windows of that length; every window starts again from the
logged state at its start (re-initialized), so that a short horizon measures the model's one-step
error and the whole run its accumulated drift. :class:`Replay` holds the table and draws the overlay.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import atomic_path

__all__ = ["replay", "Replay", "Drift", "DEFAULT_HORIZONS"]

DEFAULT_HORIZONS = (1.0, 5.0, None)
"""The horizons [s] of the drift table; None is the whole run."""

_STEP = 1e-3  # the simulation's step [s] at most: the log's step divided into whole steps


@dataclass(frozen=True)
class Drift:
    """The errors over one horizon, from windows of that length each started from the logged state.

    Attributes
    ----------
    horizon : float
        The window's length [s] (the whole run's for the last row).
    windows : int
        How many windows of that length the log holds.
    position_rms, position_max : float
        The distance [m] between logged and simulated B at each window's end: rms and largest over the windows.
    heading_rms, heading_max : float
        The heading error [rad] (wrapped to (-pi, pi]) at each window's end: rms and largest.
    velocity_rms : float
        The rms over every sample of the windows of |(u, v)_sim - (u, v)_log| [m/s].
    yaw_rate_rms : float
        The rms of r_sim - r_log [rad/s] likewise.
    """

    horizon: float
    windows: int
    position_rms: float
    position_max: float
    heading_rms: float
    heading_max: float
    velocity_rms: float
    yaw_rate_rms: float


_COLUMNS = ("horizon [s]", "windows", "position rms [m]", "position max [m]", "heading rms [rad]", "heading max [rad]",
            "velocity rms [m/s]", "yaw rate rms [rad/s]")  # fmt: skip


@dataclass(frozen=True, eq=False)
class Replay:
    """What :func:`replay` measured.

    Attributes
    ----------
    drift : tuple of Drift
        One row per horizon, shortest first, the whole run last.
    t : ndarray, shape (T,)
        The log's times [s] of the whole-run replay.
    logged_pose, simulated_pose : ndarray, shape (T, 3)
        (x [m], y [m], psi [rad]) of B in the world frame, logged and simulated from the log's first state.
    logged_velocity, simulated_velocity : ndarray, shape (T, 3)
        (u [m/s], v [m/s], r [rad/s]) in B, likewise.
    inputs : str
        What drove the model (``"wheel_torques"``, ``"wheel_voltages"`` or ``"tau"``).
    source : str
        The log's source.
    """

    drift: tuple[Drift, ...]
    t: np.ndarray
    logged_pose: np.ndarray
    simulated_pose: np.ndarray
    logged_velocity: np.ndarray
    simulated_velocity: np.ndarray
    inputs: str
    source: str

    def table(self) -> str:
        """The drift table in Markdown (one row per horizon)."""
        lines = ["| " + " | ".join(_COLUMNS) + " |", "|" + " --- |" * len(_COLUMNS)]
        for d in self.drift:
            cells = [f"{d.horizon:.3g}", str(d.windows)] + [f"{getattr(d, f):.3g}" for f in
                     ("position_rms", "position_max", "heading_rms", "heading_max", "velocity_rms", "yaw_rate_rms")]  # fmt: skip
            lines.append("| " + " | ".join(cells) + " |")
        return "\n".join(lines)

    def summary(self) -> str:
        """A line on the run and the drift table."""
        return (
            f"replayed {self.source} ({self.t.size} samples over {self.t[-1] - self.t[0]:.6g} s) under the logged {self.inputs}:\n"
            + self.table()
        )

    def to_csv(self, path) -> Path:
        """Write the drift table as CSV (header ``horizon,windows,position_rms,...``); returns the path.

        Parameters
        ----------
        path : str or Path
            The file (written whole or not at all).
        """
        path = Path(path)
        names = list(Drift.__dataclass_fields__)
        with atomic_path(path) as tmp:
            with open(tmp, "w") as fh:
                fh.write(",".join(names) + "\n")
                for d in self.drift:
                    fh.write(",".join(f"{getattr(d, n):.9g}" for n in names) + "\n")
        return path

    def plot(self, path) -> Path:
        """Draw the overlay (the path in the plane; u and r against time; logged against simulated) to a PNG,
        PDF or SVG; returns the path. Needs Matplotlib.

        Parameters
        ----------
        path : str or Path
            The figure's file.
        """
        try:
            from matplotlib.figure import Figure
        except ImportError:
            raise ImportError("Replay.plot needs Matplotlib (pip install matplotlib)") from None
        path = Path(path)
        fig = Figure(figsize=(11, 4), layout="constrained")
        ax_path, ax_u, ax_r = fig.subplots(1, 3)
        ax_path.plot(self.logged_pose[:, 0], self.logged_pose[:, 1], label="logged")
        ax_path.plot(self.simulated_pose[:, 0], self.simulated_pose[:, 1], "--", label="simulated")
        ax_path.set(xlabel="x [m]", ylabel="y [m]", title="path of B", aspect="equal")
        ax_path.legend()
        for ax, j, label in ((ax_u, 0, "u [m/s]"), (ax_r, 2, "r [rad/s]")):
            ax.plot(self.t, self.logged_velocity[:, j], label="logged")
            ax.plot(self.t, self.simulated_velocity[:, j], "--", label="simulated")
            ax.set(xlabel="t [s]", ylabel=label)
        ax_u.set_title(f"replay under the logged {self.inputs}, from the first state")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=path.suffix.lstrip(".").lower() or "png", dpi=110)
        return path


def _inputs(log, robot):
    """The input's keyword and its values (T, n) from the log, for this robot: its first input, by its kind
    (its name in the robot's description: ``tau``, ``wheel_torques``, or its motors' ``wheel_voltages``)."""
    from ..engine.simulate import describe

    inputs = describe(robot).inputs
    command = inputs[0][0] if inputs else None
    if command == "tau":
        if log.tau is None:
            raise ValueError(f"{log.source}: tau: a rigid body is replayed under its logged tau, which the log lacks")
        return "tau", np.asarray(log.tau)
    if command == "duty":
        raise ValueError(f"{log.source}: duty: the robot's DC motors take duty cycles, which a log does not record "
                         "(it records voltages): give the robot motors driven by wheel_voltages")  # fmt: skip
    if command == "wheel_voltages":
        if log.voltages is None:
            raise ValueError(f"{log.source}: voltages: the robot has DC motors, replayed under the logged voltages, which the log lacks")
        return "wheel_voltages", np.asarray(log.voltages)
    if command != "wheel_torques":
        raise ValueError(
            f"robot: a robot is replayed under its logged tau, wheel torques or voltages; {type(robot).__name__} takes {command}"
        )
    if log.wheel_torques is None:
        raise ValueError(
            f"{log.source}: wheel_torques: the robot is replayed under the logged wheel torques (efforts), which the log lacks"
        )
    return "wheel_torques", np.asarray(log.wheel_torques)


def _admissible(robot, xi):
    """The admissible velocity nearest the logged one (its noise breaks the no-slip rows slightly)."""
    if not hasattr(robot, "mobility_matrix") or getattr(robot, "ground", None) is not None:
        return xi
    S = np.asarray(robot.mobility_matrix(), dtype=float)
    return S @ (S.T @ xi)


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def replay(log, robot, *, horizons=DEFAULT_HORIZONS, method: str = "rk4", max_step: float = _STEP, backend: str = "auto") -> Replay:
    """Drive ``robot`` with the log's inputs from its logged states; the drift over each horizon.

    Parameters
    ----------
    log : Log
        A log on a uniform grid with ``pose``, ``velocity`` and the inputs: ``wheel_torques`` [N m] (a
        wheeled robot), ``voltages`` [V] (a robot with DC motors, ``actuators=``) or ``tau`` (a rigid body).
    robot : WheeledRobot or RigidBody
        The model, with the parameters to judge (the nominal ones, or those :func:`~wmrdyn.identify` found).
    horizons : sequence of float or None
        The windows' lengths [s] (default 1 s, 5 s and the whole run, None); a horizon longer than the
        log is left out.
    method : str
        The integrator (default ``"rk4"``).
    max_step : float
        Its step [s] at most (default 1 ms): the log's step divided into whole steps.
    backend : str
        As for :func:`~wmrdyn.simulate` (``"numpy"`` runs the NumPy twin: the same numbers, no compile).

    Returns
    -------
    Replay
        The drift table (:attr:`Replay.drift`), the whole run's overlay (:meth:`Replay.plot`).
    """
    from ..engine.inputs import InputTable
    from ..engine.simulate import simulate

    if not all(hasattr(log, n) for n in ("t", "pose", "velocity", "streams")):
        raise TypeError(f"log: expected a wmrdyn.Log, got {type(log).__name__}")
    if log.pose is None or log.velocity is None:
        raise ValueError(f"{log.source}: pose, velocity: a replay compares them with the model's, and the log lacks "
                         f"{'pose' if log.pose is None else 'velocity'}")  # fmt: skip
    t = np.asarray(log.t)
    steps = np.diff(t)
    step = float(np.median(steps))
    if np.max(np.abs(steps - step)) > 1e-3 * step:
        raise ValueError(f"{log.source}: t: a replay needs a uniform grid (steps from {steps.min():.6g} to {steps.max():.6g} s)")
    name, values = _inputs(log, robot)
    sub = max(1, int(math.ceil(step / float(max_step) - 1e-9)))
    pose, xi = np.asarray(log.pose), np.asarray(log.velocity)

    def run(k0: int, k1: int):
        """Simulate samples k0..k1 from the logged state at k0: (pose, velocity), shape (k1 - k0 + 1, 3)."""
        table = InputTable(t[k0 : k1 + 1] - t[k0], values[k0 : k1 + 1], name=name)
        traj = simulate(robot, duration=t[k1] - t[k0], dt=step / sub, save_every=sub, pose=pose[k0],
                        velocity=_admissible(robot, xi[k0]), method=method, backend=backend, progress=False, **{name: table})  # fmt: skip
        n = k1 - k0 + 1
        return traj.pose[:n], traj.velocity[:n]

    rows, whole = [], None
    T = t.size
    spans = sorted({float(h) for h in horizons if h is not None}) + ([None] if None in tuple(horizons) else [])
    for h in spans:
        n = T - 1 if h is None else int(round(h / step))
        if n < 1 or n > T - 1:
            continue
        ends, errs_v, errs_r = [], [], []
        for k0 in range(0, T - n, n):
            p, v = run(k0, k0 + n)
            if h is None:
                whole = (p, v)
            dp = p - pose[k0 : k0 + n + 1]
            ends.append((math.hypot(dp[-1, 0], dp[-1, 1]), abs(float(_wrap(dp[-1, 2])))))
            dv = v - xi[k0 : k0 + n + 1]
            errs_v.append(np.hypot(dv[:, 0], dv[:, 1]))
            errs_r.append(dv[:, 2])
        e = np.asarray(ends)
        ev, er = np.concatenate(errs_v), np.concatenate(errs_r)
        rows.append(Drift(horizon=n * step, windows=len(ends), position_rms=float(np.sqrt(np.mean(e[:, 0] ** 2))),
                          position_max=float(e[:, 0].max()), heading_rms=float(np.sqrt(np.mean(e[:, 1] ** 2))),
                          heading_max=float(e[:, 1].max()), velocity_rms=float(np.sqrt(np.mean(ev**2))),
                          yaw_rate_rms=float(np.sqrt(np.mean(er**2)))))  # fmt: skip
    if not rows:
        raise ValueError(f"{log.source}: t: the log ({t[-1] - t[0]:.6g} s) is shorter than every horizon ({list(horizons)})")
    if whole is None:
        whole = run(0, T - 1)
    return Replay(drift=tuple(rows), t=t, logged_pose=pose, simulated_pose=whole[0], logged_velocity=xi,
                  simulated_velocity=whole[1], inputs=name, source=log.source)  # fmt: skip
