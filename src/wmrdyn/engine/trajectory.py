"""The result of a simulation, and its files: CSV (full float precision) and NPZ."""

from __future__ import annotations

import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import Mapping

import numpy as np

from ..io._files import atomic_path

__all__ = ["Trajectory", "BASE_COLUMNS"]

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
