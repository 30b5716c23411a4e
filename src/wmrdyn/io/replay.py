"""Replay: drive the model with a log's inputs from its recorded state, and measure how far it drifts.

:func:`replay` runs the robot open loop under the logged wheel torques (or, for a robot with DC motors,
the logged voltages; for a rigid body its tau), or closed loop under the logged commands through a
velocity controller (``inputs="command"``, ``controller=VelocityPID(...)``), started from the logged pose
and velocity, and compares the simulated pose and velocity with the logged ones over horizons of 1 s,
5 s and the whole run. Each horizon splits the log into consecutive windows of that length; every window
starts again from the logged state at its start (re-initialized), so that a short horizon measures the
model's one-step error and the whole run its accumulated drift. :class:`Replay` holds the table and
draws the overlay.

**By commands.** The logged commands (u, v, r in B, ``cmd_vel``) are held from one sample to the next
(zero-order hold, as :meth:`~wmrdyn.Log.from_bag` puts them on the grid), so the reference the controller
follows is constant between two changes of the command. Each such stretch is simulated with the
controller's own constant velocity reference (:class:`~wmrdyn.control.VelocityPID` with ``reference=``
that command), the robot's state and the controller's states (its integral and derivative filter)
carried from one stretch to the next: the same closed loop as a reference that steps, integrated without
a step inside an integrator's stage (a fixed-step method sampling a jump at a stage would err by a share
of the jump). A window's controller states, which no log records, are rebuilt from the log: the integral
z_I' = e and the filter z_D' = omega_f (e - z_D) of the logged error e = command - velocity, from the
controller's ``initial`` states at the log's first sample (exactly, for a velocity linear between samples).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .._files import atomic_path

__all__ = ["replay", "Replay", "Drift", "DEFAULT_HORIZONS", "INPUTS"]

DEFAULT_HORIZONS = (1.0, 5.0, None)
"""The horizons [s] of the drift table; None is the whole run."""

_STEP = 1e-3  # the simulation's step [s] at most: the log's step divided into whole steps

INPUTS = ("tau", "wheel_torques", "wheel_voltages", "command")
"""What a replay drives the model with (``inputs=``): the logged tau (a rigid body), wheel torques (efforts), voltages
(a robot with DC motors), or the logged commands through a velocity controller."""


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
        What drove the model (``"wheel_torques"``, ``"wheel_voltages"``, ``"tau"``, or ``"command"``: the
        logged commands through :attr:`controller`).
    source : str
        The log's source.
    controller : VelocityPID or None
        The velocity controller that followed the commands (``inputs="command"``), else None.
    """

    drift: tuple[Drift, ...]
    t: np.ndarray
    logged_pose: np.ndarray
    simulated_pose: np.ndarray
    logged_velocity: np.ndarray
    simulated_velocity: np.ndarray
    inputs: str
    source: str
    controller: object = None

    @property
    def driven_by(self) -> str:
        """What drove the model, in words: ``"the logged wheel_torques"``, ``"the logged command through VelocityPID"``."""
        through = f" through {type(self.controller).__name__}" if self.controller is not None else ""
        return f"the logged {self.inputs}{through}"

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
            f"replayed {self.source} ({self.t.size} samples over {self.t[-1] - self.t[0]:.6g} s) under {self.driven_by}:\n" + self.table()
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
        ax_u.set_title(f"replay under {self.driven_by}, from the first state")
        with atomic_path(path) as tmp:
            fig.savefig(tmp, format=path.suffix.lstrip(".").lower() or "png", dpi=110)
        return path


def _inputs(log, robot, inputs=None):
    """The input's keyword and its values (T, n) from the log, for this robot: its first input, by its kind
    (its name in the robot's description: ``tau``, ``wheel_torques``, or its motors' ``wheel_voltages``);
    ``inputs``, where given, must be that kind."""
    from ..engine.simulate import describe

    described = describe(robot).inputs
    command = described[0][0] if described else None
    if inputs is not None and inputs != command:
        raise ValueError(f"inputs: {inputs!r} does not drive this robot open loop: {type(robot).__name__} takes {command} "
                         f"(give inputs={command!r}, or inputs='command' with a controller=)")  # fmt: skip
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


def _velocity_controller(log, robot, controller):
    """The controller that follows the logged commands: a VelocityPID whose input is the robot's."""
    from ..control.controllers import VelocityPID
    from ..engine.simulate import describe

    if controller is None:
        raise ValueError("controller: inputs='command' replays the logged commands through the velocity controller that "
                         "followed them: give controller=wmrdyn.control.VelocityPID(model, kp=..., ki=..., kd=...) (its "
                         "reference is replaced by the commands)")  # fmt: skip
    if not isinstance(controller, VelocityPID):
        raise TypeError(f"controller: expected a wmrdyn.control.VelocityPID (a velocity controller, whose reference the "
                        f"commands replace), got {type(controller).__name__}")  # fmt: skip
    described = describe(robot).inputs
    takes = described[0][0] if described else None
    if controller.input_name != takes:
        raise ValueError(f"controller: it computes {controller.input_name}, but the robot takes {takes}: design the controller "
                         "on a model with the robot's inputs (the same motors, actuators=)")  # fmt: skip
    if log.command is None:
        raise ValueError(f"{log.source}: command: inputs='command' replays the logged commands (cmd_vel), which the log lacks")
    return controller


def _admissible(robot, xi):
    """The admissible velocity nearest the logged one (its noise breaks the no-slip rows slightly); xi (..., 3)."""
    if not hasattr(robot, "mobility_matrix") or getattr(robot, "ground", None) is not None:
        return xi
    S = np.asarray(robot.mobility_matrix(), dtype=float)
    return xi @ (S @ S.T).T


def _controller_states(controller, t, command, xi) -> np.ndarray:
    """The controller's states at each sample (T, n_states), rebuilt from the log: from its ``initial`` states
    at t[0], the integral z_I' = e and the filter z_D' = omega_f (e - z_D) of e = command - xi, the command
    held over each step and xi linear (both exact for such signals)."""
    T, n = t.size, controller.n_states
    z = np.zeros((T, n))
    if n == 0:
        return z
    z[0] = controller.initial_state
    h = np.diff(t)[:, None]
    e0, e1 = command[:-1] - xi[:-1], command[:-1] - xi[1:]  # the error at each step's start and end (command held)
    q = 0
    if controller.integrating:
        # z_I(t_k+1) = z_I(t_k) + h (e0 + e1) / 2
        z[1:, :3] = z[0, :3] + np.cumsum(0.5 * h * (e0 + e1), axis=0)
        q = 3
    if n > q:
        # z' = w (e - z) with e linear from e0 to e1 (slope s): z(h) = e1 - s / w + (z(0) - e0 + s / w) exp(-w h)
        w = controller.derivative_bandwidth
        s = (e1 - e0) / h
        decay = np.exp(-w * h)
        zd = z[0, q:].copy()
        for k in range(T - 1):
            zd = e1[k] - s[k] / w + (zd - e0[k] + s[k] / w) * decay[k]
            z[k + 1, q:] = zd
    return z


def _wrap(a):
    return (a + np.pi) % (2 * np.pi) - np.pi


def replay(log, robot, *, inputs: str | None = None, controller=None, horizons=DEFAULT_HORIZONS, method: str = "rk4",
           max_step: float = _STEP, backend: str = "auto") -> Replay:  # fmt: skip
    """Drive ``robot`` with the log's inputs from its logged states; the drift over each horizon.

    Parameters
    ----------
    log : Log
        A log on a uniform grid with ``pose``, ``velocity`` and the inputs: ``wheel_torques`` [N m] (a
        wheeled robot), ``voltages`` [V] (a robot with DC motors, ``actuators=``) or ``tau`` (a rigid body);
        for ``inputs="command"``, ``command`` (u [m/s], v [m/s], r [rad/s] in B).
    robot : WheeledRobot or RigidBody
        The model, with the parameters to judge (the nominal ones, or those :func:`~wmrdyn.identify` found).
    inputs : {None, "tau", "wheel_torques", "wheel_voltages", "command"}
        What drives the model. None (the default): the log's record of the robot's own input, open loop (tau
        for a rigid body, the wheel torques, or the voltages of a robot with DC motors); with ``controller``
        given, ``"command"``. ``"command"``: the logged commands through ``controller``, closed loop (see
        the module: the commands held between samples, the controller's states rebuilt from the log).
    controller : VelocityPID, optional
        For ``inputs="command"``: the velocity controller that followed the commands
        (:class:`~wmrdyn.control.VelocityPID`, with the robot's gains; its model gives the map to the
        input and the feedforward, designed on a model with the robot's inputs: on a robot with DC motors
        it outputs their voltages). Its ``reference`` is replaced by the commands, its ``initial`` states
        are those at the log's first sample.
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
    from ..engine.simulate import describe, simulate

    if not all(hasattr(log, n) for n in ("t", "pose", "velocity", "streams")):
        raise TypeError(f"log: expected a wmrdyn.Log, got {type(log).__name__}")
    if inputs is not None and inputs not in INPUTS:
        raise ValueError(f"inputs: expected one of {', '.join(map(repr, INPUTS))} or None, got {inputs!r}")
    if inputs is None and controller is not None:
        inputs = "command"
    if controller is not None and inputs != "command":
        raise ValueError(f"controller: given with inputs={inputs!r}, which drives the model open loop; a controller follows "
                         "the logged commands: inputs='command'")  # fmt: skip
    if log.pose is None or log.velocity is None:
        raise ValueError(f"{log.source}: pose, velocity: a replay compares them with the model's, and the log lacks "
                         f"{'pose' if log.pose is None else 'velocity'}")  # fmt: skip
    t = np.asarray(log.t)
    steps = np.diff(t)
    step = float(np.median(steps))
    if np.max(np.abs(steps - step)) > 1e-3 * step:
        raise ValueError(f"{log.source}: t: a replay needs a uniform grid (steps from {steps.min():.6g} to {steps.max():.6g} s)")
    sub = max(1, int(math.ceil(step / float(max_step) - 1e-9)))
    pose, xi = np.asarray(log.pose), np.asarray(log.velocity)
    options = dict(dt=step / sub, save_every=sub, method=method, backend=backend, progress=False)

    if inputs == "command":
        controller = _velocity_controller(log, robot, controller)
        name, command = controller.input_name, np.asarray(log.command)
        states = _controller_states(controller, t, command, _admissible(robot, xi))
        carried = [key for key, _ in describe(robot).initial]  # the model's other states (wheel spins): carried on

        def run(k0: int, k1: int):
            """Samples k0..k1 from the logged state at k0, one simulation per stretch of a constant command."""
            p, v, z, more = pose[k0], _admissible(robot, xi[k0]), states[k0], {}
            out_p, out_v = [], []
            cuts = [k0] + [k for k in range(k0 + 1, k1) if np.any(command[k] != command[k - 1])] + [k1]
            for a, b in zip(cuts[:-1], cuts[1:]):
                law = dataclasses.replace(controller, reference=tuple(float(c) for c in command[a]), initial=z)
                traj = simulate(robot, duration=t[b] - t[a], pose=p, velocity=v, **options, **more, **{name: law})
                n = b - a + 1
                first = 0 if a == k0 else 1  # a stretch's first sample is the last one's end
                out_p.append(traj.pose[first:n])
                out_v.append(traj.velocity[first:n])
                p, v = traj.pose[n - 1], traj.velocity[n - 1]
                z = traj.extra["controller_state"][n - 1] if controller.n_states else z
                more = {key: traj.extra[key][n - 1] for key in carried if key in traj.extra}
            return np.concatenate(out_p), np.concatenate(out_v)

    else:
        name, values = _inputs(log, robot, inputs)
        controller = None

        def run(k0: int, k1: int):
            """Simulate samples k0..k1 from the logged state at k0: (pose, velocity), shape (k1 - k0 + 1, 3)."""
            table = InputTable(t[k0 : k1 + 1] - t[k0], values[k0 : k1 + 1], name=name)
            traj = simulate(robot, duration=t[k1] - t[k0], pose=pose[k0], velocity=_admissible(robot, xi[k0]), **options,
                            **{name: table})  # fmt: skip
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
                  simulated_velocity=whole[1], inputs="command" if inputs == "command" else name, source=log.source,
                  controller=controller)  # fmt: skip
