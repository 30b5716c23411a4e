"""The result of a simulation, and its files: CSV (full float precision) and NPZ."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from typing import Mapping
from pathlib import Path

import numpy as np

from .. import _validate as check

from .._files import atomic_path

__all__ = ["Trajectory", "BatchTrajectory", "BASE_COLUMNS"]

BASE_COLUMNS = ("t", "x", "y", "psi", "u", "v", "r", "Fx", "Fy", "Mz", "kinetic_energy")
_FIELDS = ("t", "pose", "velocity", "tau", "kinetic_energy")
_EXTRA_COLUMN = re.compile(r"^(?P<name>.+)_(?P<index>\d+)$")


def _fmt_vector(x) -> str:
    """A short vector, each entry to 6 significant digits: (1, 0.5, -2.25)."""
    return "(" + ", ".join(f"{float(v):.6g}" for v in np.ravel(x)) + ")"


def _fmt_samples(t) -> str:
    """The number of samples, their time span and their step, for a summary."""
    t = np.asarray(t)
    K = t.shape[0]
    text = f"{K} sample" + ("s" if K != 1 else "")
    if K:
        text += f", t = {float(t[0]):.6g} .. {float(t[-1]):.6g} s"
    if K > 1:
        text += f", dt = {float(t[1] - t[0]):.6g} s"
    return text


def _fmt_extras(extra) -> str:
    return "extra: " + (", ".join(extra) if extra else "none")


@dataclass(frozen=True, eq=False)
class Trajectory:
    """Samples of one simulated robot.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s].
    pose : ndarray, shape (T, 3)
        eta = (x [m], y [m], psi [rad]) of B in I; psi is not wrapped.
    velocity : ndarray, shape (T, 3)
        xi = (u [m/s], v [m/s], r [rad/s]) of B in B axes.
    tau : ndarray, shape (T, 3)
        Applied (F_x [N], F_y [N]) along B's axes and M_z [N m] about B, at the sample times.
    kinetic_energy : ndarray, shape (T,)
        T = 1/2 xi^T D xi [J].
    extra : mapping of str to ndarray, shape (T,) or (T, k)
        Further recorded signals (e.g. wheel rates); a (T, k) entry ``name`` becomes CSV columns
        ``name_0 ... name_{k-1}``.
    """

    t: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    tau: np.ndarray
    kinetic_energy: np.ndarray
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        T = np.shape(self.t)[0] if np.ndim(self.t) == 1 else None
        if T is None:
            raise ValueError(f"t: expected shape (T,), got {np.shape(self.t)}")
        for name, shape in (("pose", (T, 3)), ("velocity", (T, 3)), ("tau", (T, 3)), ("kinetic_energy", (T,))):
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"{name}: expected shape {shape}, got {np.shape(getattr(self, name))}")
        for name, arr in self.extra.items():
            if np.shape(arr)[:1] != (T,) or np.ndim(arr) > 2:
                raise ValueError(f"extra[{name!r}]: expected shape ({T},) or ({T}, k), got {np.shape(arr)}")

    def __repr__(self) -> str:
        if len(self.t) == 0:
            return f"Trajectory({_fmt_samples(self.t)}, {_fmt_extras(self.extra)})"
        final = f"final pose {_fmt_vector(self.pose[-1])}, final velocity {_fmt_vector(self.velocity[-1])}"
        return f"Trajectory({_fmt_samples(self.t)}, {final}, {_fmt_extras(self.extra)})"

    def __len__(self) -> int:
        return len(self.t)

    @property
    def power(self) -> np.ndarray:
        """xi^T tau [W], shape (T,): the power of the applied forces at each sample."""
        return np.sum(self.velocity * self.tau, axis=-1)

    @property
    def work(self) -> np.ndarray:
        """Cumulative work of tau [J], shape (T,), by the trapezoid rule on the samples of :attr:`power`."""
        p = self.power
        return np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(self.t))])

    # -- files --------------------------------------------------------------------------------------

    def columns(self) -> tuple[list[str], np.ndarray]:
        """The CSV header and the (T, n) table of values."""
        names = list(BASE_COLUMNS)
        blocks = [self.t[:, None], self.pose, self.velocity, self.tau, self.kinetic_energy[:, None]]
        for name, arr in self.extra.items():
            arr = np.asarray(arr, dtype=float)
            if arr.ndim == 1:
                names.append(name)
                blocks.append(arr[:, None])
            else:
                names.extend(f"{name}_{i}" for i in range(arr.shape[1]))
                blocks.append(arr)
        return names, np.hstack(blocks)

    def to_csv(self, path) -> Path:
        """Write a CSV with header ``t,x,y,psi,u,v,r,Fx,Fy,Mz,kinetic_energy[,extra...]``.

        Values are written with 17 significant digits, so :meth:`from_csv` reads back the very same
        floats. The file appears whole or not at all.

        Parameters
        ----------
        path : str or Path
            The file to write (replaced if it exists).
        """
        path = Path(path)
        names, table = self.columns()
        with atomic_path(path) as tmp:
            np.savetxt(tmp, table, delimiter=",", header=",".join(names), comments="", fmt="%.17g")
        return path

    @classmethod
    def from_csv(cls, path) -> "Trajectory":
        """Read a CSV written by :meth:`to_csv` (extra columns come back grouped by name).

        Parameters
        ----------
        path : str or Path
            The file to read.
        """
        path = Path(path)
        with open(path, encoding="utf-8") as fh:
            header = fh.readline().strip().split(",")
        if tuple(header[: len(BASE_COLUMNS)]) != BASE_COLUMNS:
            raise ValueError(f"{path}: expected the header to start with {','.join(BASE_COLUMNS)}, got {','.join(header)}")
        table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        if table.shape[1] != len(header):
            raise ValueError(f"{path}: {len(header)} columns in the header but {table.shape[1]} in the rows")
        extra: dict[str, list] = {}
        for j, name in enumerate(header[len(BASE_COLUMNS):], start=len(BASE_COLUMNS)):
            match = _EXTRA_COLUMN.match(name)
            key = match["name"] if match else name
            extra.setdefault(key, []).append((match is not None, table[:, j]))
        return cls(
            t=table[:, 0],
            pose=table[:, 1:4],
            velocity=table[:, 4:7],
            tau=table[:, 7:10],
            kinetic_energy=table[:, 10],
            extra={k: (np.stack([c for _, c in cols], axis=1) if cols[0][0] else cols[0][1]) for k, cols in extra.items()},
        )

    def animate(self, path, *, model=None, fps: float = 20.0, speed: float = 1.0, **options):
        """Write an animation of the robot moving (GIF, or MP4 with ffmpeg): :func:`wmrdyn.engine.animation.animate`.

        Frame k shows the state at t_k = t_0 + k speed / fps (and the final state where it falls
        between two frames); each frame lasts 1000 / fps ms.

        Parameters
        ----------
        path : str or Path
            The file: ``.gif``, or ``.mp4`` where ``ffmpeg`` is on the PATH.
        model : model, optional
            The simulated model, whose ``footprint`` is drawn (a trajectory does not record it);
            None draws a heading triangle.
        fps : float
            Frames per second [1/s], > 0 (at most 50 for a GIF).
        speed : float
            Real-time factor: simulated seconds per second of the animation [s/s], > 0.
        **options
            ``size`` (width, height) [px], ``title``, ``progress``: see :func:`~wmrdyn.engine.animation.animate`.

        Returns
        -------
        Animation
            The path, the frame times [s], the world-to-pixel view.
        """
        from .animation import animate

        return animate(self, path, model=model, fps=fps, speed=speed, **options)

    def to_npz(self, path) -> Path:
        """Write every array to a compressed NumPy ``.npz`` (extras under ``extra/<name>``).

        Parameters
        ----------
        path : str or Path
            The file to write, whole or not at all.
        """
        path = Path(path)
        arrays = {name: getattr(self, name) for name in _FIELDS}
        arrays.update({f"extra/{k}": np.asarray(v) for k, v in self.extra.items()})
        with atomic_path(path, suffix=".npz") as tmp:
            np.savez_compressed(tmp, **arrays)
        return path

    @classmethod
    def from_npz(cls, path) -> "Trajectory":
        """Read a file written by :meth:`to_npz`.

        Parameters
        ----------
        path : str or Path
            The file to read.
        """
        with np.load(path) as data:
            fields = {name: data[name] for name in _FIELDS}
            extra = {k[len("extra/"):]: data[k] for k in data.files if k.startswith("extra/")}
        return cls(**fields, extra=extra)


_FIELDS = ("t", "pose", "velocity", "tau", "kinetic_energy")
_EXTRA_PREFIX = "extra__"  # how the entries of BatchTrajectory.extra are named in an .npz file


@dataclass(frozen=True, eq=False)
class BatchTrajectory:
    """Samples of N simulated robots at K common times.

    Attributes
    ----------
    t : ndarray, shape (K,)
        Sample times [s].
    pose : ndarray, shape (N, K, 3)
        eta = (x [m], y [m], psi [rad]) of each robot's B in I; psi is not wrapped.
    velocity : ndarray, shape (N, K, 3)
        xi = (u [m/s], v [m/s], r [rad/s]) of B in B axes.
    tau : ndarray, shape (N, K, 3)
        Applied (F_x [N], F_y [N]) along B's axes and M_z [N m] about B, at the sample times (a
        read-only broadcast view when the input is the same for every robot or constant in time).
    kinetic_energy : ndarray, shape (N, K)
        T = 1/2 xi^T D xi = 1/2 m |v_C|^2 + 1/2 I_cz r^2 [J] (for wheeled robots 1/2 xi^T D_w xi,
        wheel spins included).
    extra : mapping of str to ndarray, shape (N, K) or (N, K, k)
        Further recorded signals, per robot and sample (for wheeled robots: ``wheel_torques``,
        ``wheel_rates`` and others, see :func:`simulate_batch`); empty for rigid bodies.
    """

    t: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    tau: np.ndarray
    kinetic_energy: np.ndarray
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)

    def __post_init__(self):
        if np.ndim(self.t) != 1:
            raise ValueError(f"t: expected shape (K,), got {np.shape(self.t)}")
        K = np.shape(self.t)[0]
        N = np.shape(self.pose)[0] if np.ndim(self.pose) == 3 else None
        if N is None:
            raise ValueError(f"pose: expected shape (N, {K}, 3), got {np.shape(self.pose)}")
        for name, shape in (("pose", (N, K, 3)), ("velocity", (N, K, 3)), ("tau", (N, K, 3)), ("kinetic_energy", (N, K))):
            if np.shape(getattr(self, name)) != shape:
                raise ValueError(f"{name}: expected shape {shape}, got {np.shape(getattr(self, name))}")
        for name, arr in self.extra.items():
            if np.shape(arr)[:2] != (N, K) or np.ndim(arr) > 3:
                raise ValueError(f"extra[{name!r}]: expected shape ({N}, {K}) or ({N}, {K}, k), got {np.shape(arr)}")

    def __repr__(self) -> str:
        N, K = self.pose.shape[:2]
        robots = f"{N} robot" + ("s" if N != 1 else "")
        if K == 0 or N == 0:
            return f"BatchTrajectory({robots}, {_fmt_samples(self.t)}, {_fmt_extras(self.extra)})"
        pose = self.final_pose
        if N == 1:
            final = f"final pose {_fmt_vector(pose[0])}, final velocity {_fmt_vector(self.final_velocity[0])}"
        else:
            lo, hi = np.min(pose, axis=0), np.max(pose, axis=0)
            final = f"final pose of robot 0 {_fmt_vector(pose[0])}, final poses from {_fmt_vector(lo)} to {_fmt_vector(hi)}"
        return f"BatchTrajectory({robots}, {_fmt_samples(self.t)}, {final}, {_fmt_extras(self.extra)})"

    @property
    def n_robots(self) -> int:
        """N, the number of robots."""
        return self.pose.shape[0]

    @property
    def final_pose(self) -> np.ndarray:
        """eta at the last sample, shape (N, 3): (x [m], y [m], psi [rad]) in I."""
        return self.pose[:, -1]

    @property
    def final_velocity(self) -> np.ndarray:
        """xi at the last sample, shape (N, 3): (u [m/s], v [m/s], r [rad/s]) in B."""
        return self.velocity[:, -1]

    @property
    def power(self) -> np.ndarray:
        """xi^T tau [W], shape (N, K): the power of the applied forces at each sample."""
        return np.sum(self.velocity * self.tau, axis=-1)

    def robot(self, i: int) -> Trajectory:
        """The samples of robot ``i`` as a :class:`~wmrdyn.engine.trajectory.Trajectory` (arrays copied)."""
        N = self.n_robots
        if not isinstance(i, (int, np.integer)) or not -N <= i < N:
            raise ValueError(f"i: expected a robot index in [-{N}, {N}), got {check._show(i)}")
        return Trajectory(
            t=self.t.copy(),
            pose=np.array(self.pose[i]),
            velocity=np.array(self.velocity[i]),
            tau=np.array(self.tau[i]),
            kinetic_energy=np.array(self.kinetic_energy[i]),
            extra={name: np.array(arr[i]) for name, arr in self.extra.items()},
        )

    def animate(self, path, *, model=None, fps: float = 20.0, speed: float = 1.0, **options):
        """Write an animation of every robot moving in one view (GIF, or MP4 with ffmpeg): :func:`wmrdyn.engine.animation.animate`.

        Frame k shows the states at t_k = t_0 + k speed / fps (and the final states where it falls
        between two frames); each frame lasts 1000 / fps ms.

        Parameters
        ----------
        path : str or Path
            The file: ``.gif``, or ``.mp4`` where ``ffmpeg`` is on the PATH.
        model : model or sequence of N models, optional
            The simulated model, drawn for every robot, or one per robot: its ``footprint`` is drawn
            (a trajectory does not record it); None draws heading triangles.
        fps : float
            Frames per second [1/s], > 0 (at most 50 for a GIF).
        speed : float
            Real-time factor: simulated seconds per second of the animation [s/s], > 0.
        **options
            ``size`` (width, height) [px], ``title``, ``progress``: see :func:`~wmrdyn.engine.animation.animate`.

        Returns
        -------
        Animation
            The path, the frame times [s], the world-to-pixel view.
        """
        from .animation import animate

        return animate(self, path, model=model, fps=fps, speed=speed, **options)

    def to_npz(self, path) -> Path:
        """Write every array to a compressed NumPy ``.npz``; the file appears whole or not at all.

        Parameters
        ----------
        path : str or Path
            The file to write (replaced if it exists).
        """
        path = Path(path)
        with atomic_path(path, suffix=".npz") as tmp:
            arrays = {name: np.asarray(getattr(self, name)) for name in _FIELDS}
            arrays.update({_EXTRA_PREFIX + name: np.asarray(arr) for name, arr in self.extra.items()})
            np.savez_compressed(tmp, **arrays)
        return path

    @classmethod
    def from_npz(cls, path) -> "BatchTrajectory":
        """Read a file written by :meth:`to_npz`.

        Parameters
        ----------
        path : str or Path
            The file to read.
        """
        with np.load(path) as data:
            extra = {key[len(_EXTRA_PREFIX):]: data[key] for key in data.files if key.startswith(_EXTRA_PREFIX)}
            return cls(**{name: data[name] for name in _FIELDS}, extra=extra)
