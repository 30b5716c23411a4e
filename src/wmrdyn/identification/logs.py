"""The log as identification reads it: a Trajectory, a :class:`~wmrdyn.Log` or a CSV file, checked
column by column (finite, bounded, evenly spaced) into the body velocity xi and the generalized force tau."""

from __future__ import annotations

import dataclasses
import warnings
from dataclasses import dataclass
from pathlib import Path
from typing import Mapping

import numpy as np

from .. import _validate as check
from ..engine.trajectory import Trajectory

__all__: list[str] = []

_UNEVEN = 1e-3  # relative spread of the time steps above which a log is refused
_MAX_HEADER_BYTES = 65536  # a CSV log's header line, read in at most this many bytes before anything else
_MAX_COLUMNS = 1024  # and at most this many columns in it
_FORCE_COLUMNS = ("Fx", "Fy", "Mz")
_VELOCITY_COLUMNS = ("u", "v", "r")


@dataclass(frozen=True)
class _Log:
    t: np.ndarray
    xi: np.ndarray  # (T, 3)
    tau: np.ndarray  # (T, 3): F_x, F_y, M_z in B (a wheeled robot's B w + tau)
    source: str
    csv: bool = False  # read from a CSV file: its fields are columns, its samples rows (counted from 1)
    has_v: bool = True  # v was logged (a wheeled robot's CSV may leave it out: 0)
    forces: str = "tau"  # the field(s) that gave tau, as the messages name them
    currents: np.ndarray | None = None  # (T, n): the motors' currents, where they drive the fit (tau is then 0)
    voltages: np.ndarray | None = None  # (T, n): the motors' voltages, for the electrical step


def _read_log(log, robot, motors: bool = False) -> _Log:
    if isinstance(log, Trajectory):
        if robot is None and "wheel_torques" in log.extra:
            raise ValueError(
                "log: it records wheel_torques, a wheeled robot's log: give robot= (its lateral "
                "constraint forces are not in tau, so the rigid body's equations do not hold)"
            )
        return _checked_log(log.t, log.velocity, log.tau, "log")
    if isinstance(log, (str, Path)):
        return _read_csv(Path(log), robot)
    if _is_log(log):
        return _read_recorded(log, robot, motors)
    raise TypeError(
        f"log: expected a Trajectory or the path of a CSV file (or a wmrdyn.Log), got {check._show(log)} ({type(log).__name__})"
    )


def _input_matrix(robot) -> np.ndarray:
    """B (3, n): the generalized force in B of the robot's wheel torques, tau = B w."""
    matrix = getattr(robot, "input_matrix", None)
    if not callable(matrix):
        raise ValueError(f"robot: a log of wheel torques is fitted through the matrix B from them to the generalized force "
                         f"in B (input_matrix()), which {type(robot).__name__} lacks: log Fx, Fy, Mz instead")  # fmt: skip
    return np.asarray(matrix(), dtype=float)


def _is_log(log) -> bool:
    """A :class:`wmrdyn.Log` (recognised by its fields: this layer does not import ``io``)."""
    return all(hasattr(log, name) for name in ("t", "velocity", "tau", "wheel_torques", "wheel_rates", "streams", "source"))


def _read_recorded(log, robot, motors: bool = False) -> _Log:
    """A Log's velocity and forces: its tau, or for a wheeled robot its wheel torques through B (tau = B w), or
    (``motors``) its motors' currents, which the motors' columns take (tau 0), and voltages."""
    if log.velocity is None:
        raise ValueError(f"{log.source}: velocity: the log has no body velocity (odometry), which identification needs")
    if motors:
        B = _input_matrix(robot)
        if log.currents.shape[1] != B.shape[1]:
            raise ValueError(f"{log.source}: currents: {log.currents.shape[1]} motors in the log ({', '.join(log.wheel_names)}), "
                             f"but the robot has {B.shape[1]} driven wheels")  # fmt: skip
        data = _checked_log(log.t, log.velocity, np.zeros((log.t.size, 3)), log.source)
        for name in ("currents", "voltages"):
            values = getattr(log, name)
            if values is not None:
                _check_bound(f"{log.source}.{name}", values, log.t, "sample", 0)
        return dataclasses.replace(data, forces="currents", currents=np.asarray(log.currents, dtype=float),
                                   voltages=None if log.voltages is None else np.asarray(log.voltages, dtype=float))  # fmt: skip
    if robot is not None and log.wheel_torques is not None:
        B = _input_matrix(robot)
        if log.wheel_torques.shape[1] != B.shape[1]:
            raise ValueError(f"{log.source}: wheel_torques: {log.wheel_torques.shape[1]} wheels in the log ({', '.join(log.wheel_names)}), "
                             f"but the robot has {B.shape[1]} driven wheels")  # fmt: skip
        data = _checked_log(log.t, log.velocity, log.wheel_torques @ B.T, log.source)
        return dataclasses.replace(data, forces="wheel_torques")
    if log.tau is None:
        if robot is None and log.wheel_torques is not None:
            raise ValueError(f"{log.source}: the log records wheel_torques, a wheeled robot's log: give robot=")
        raise ValueError(f"{log.source}: the log has no forces (tau or wheel_torques), which identification needs")
    return _checked_log(log.t, log.velocity, log.tau, log.source)


def _read_header(path: Path) -> list[str]:
    """The names in the first line of a CSV log, read in at most :data:`_MAX_HEADER_BYTES` bytes (a
    header of megabytes is refused before it is read), UTF-8 with or without a byte-order mark."""
    try:
        with open(path, "rb") as fh:
            first = fh.readline(_MAX_HEADER_BYTES + 1)
    except OSError as exc:
        raise ValueError(f"{path}: cannot read the log ({exc.strerror or exc})") from None
    if len(first) > _MAX_HEADER_BYTES:
        raise ValueError(f"{path}: the header line is longer than {_MAX_HEADER_BYTES} bytes (a log's header names at most "
                         f"{_MAX_COLUMNS} columns, e.g. t,u,v,r,Fx,Fy,Mz): not a CSV log")  # fmt: skip
    try:
        text = first.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise ValueError(f"{path}: not a text file (expected a CSV log)") from None
    header = [name.strip() for name in text.strip().split(",")]
    if len(header) > _MAX_COLUMNS:
        raise ValueError(f"{path}: {len(header)} columns in the header, more than a log has (at most {_MAX_COLUMNS})")
    return header


def _read_csv(path: Path, robot) -> _Log:
    header = _read_header(path)
    where = {name: j for j, name in enumerate(header)}
    torques = sorted(
        (n for n in header if n.startswith("wheel_torques_")),
        key=lambda n: int(n.rsplit("_", 1)[1]) if n.rsplit("_", 1)[1].isdigit() else -1,
    )
    used = {"t", *_VELOCITY_COLUMNS, *_FORCE_COLUMNS, *torques}
    for name in header:  # the first name used twice: which column would be meant is not for us to guess
        at = [j + 1 for j, other in enumerate(header) if other == name]
        if name in used and len(at) > 1:
            raise ValueError(f"{path}: column {name} appears {len(at)} times in the header (columns {', '.join(map(str, at[:5]))}); "
                             "name each column once")  # fmt: skip
    if robot is None and torques:
        raise ValueError(
            f"{path}: it has wheel_torques columns, a wheeled robot's log: give robot= (its lateral "
            "constraint forces are not in Fx, Fy, Mz, so the rigid body's equations do not hold)"
        )
    needed = ["t", "u", "r"] + (["v"] if robot is None else [])
    if robot is None or not torques:
        needed += list(_FORCE_COLUMNS)
    missing = [name for name in needed if name not in where]
    if missing:
        what = "t, u, v, r, Fx, Fy, Mz" + (
            "" if robot is None else " (or t, u, r and wheel_torques_0, ... or wheel_torques_left, ... for a wheeled robot)"
        )
        raise ValueError(f"{path}: missing column{'s' if len(missing) > 1 else ''} {', '.join(missing)} (the log needs {what}); "
                         f"its header is {','.join(header)[:200]}")  # fmt: skip
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
    except ValueError as exc:
        raise ValueError(f"{path}: not a table of numbers ({check._clip(str(exc))})") from None
    if table.shape[0] == 0:
        raise ValueError(f"{path}: the file has a header ({len(header)} columns) but no rows: a log needs its samples, one a row")
    if table.shape[1] != len(header):
        raise ValueError(f"{path}: {len(header)} columns in the header but {table.shape[1]} in the rows")

    def col(name):
        return table[:, where[name]] if name in where else np.zeros(table.shape[0])

    xi = np.stack([col(n) for n in _VELOCITY_COLUMNS], axis=-1)
    if all(n in where for n in _FORCE_COLUMNS):
        tau = np.stack([col(n) for n in _FORCE_COLUMNS], axis=-1)
    else:  # a wheeled robot's log of wheel torques: tau = B w
        w = np.stack([col(n) for n in torques], axis=-1)
        B = _input_matrix(robot)
        if w.shape[1] != B.shape[1]:
            raise ValueError(f"{path}: {w.shape[1]} wheel_torques columns, but the robot has {B.shape[1]} driven wheels")
        _check_columns(path, {name: w[:, j] for j, name in enumerate(torques)}, col("t"), bounded=True)
        tau = w @ B.T
        log = _checked_log(col("t"), xi, tau, str(path), csv=True, bound_forces=False)  # (the torques are bounded)
        return dataclasses.replace(log, has_v="v" in where, forces="columns " + ", ".join(torques))
    log = _checked_log(col("t"), xi, tau, str(path), csv=True)
    return dataclasses.replace(log, has_v="v" in where, forces="columns Fx, Fy, Mz")


def _check_columns(where, columns: Mapping[str, np.ndarray], t, bounded: bool = False) -> None:
    for name, values in columns.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            at = f" (t = {t[k]:.6g} s)" if np.isfinite(t[k]) else ""
            raise ValueError(f"{where}: column {name}: non-finite value {float(values[k])!r} in row {k + 1}{at}, {bad.size} such in all")
        if bounded:
            _check_bound(f"{where}: column {name}", values, t, "row", 1)


def _check_bound(label: str, values: np.ndarray, t, unit: str, first: int) -> None:
    """A velocity or force beyond :data:`~wmrdyn._validate.LARGEST`, as the robot's parameters are bounded
    (its squares and products would overflow the least squares)."""
    big = np.flatnonzero(np.abs(values) > check.LARGEST)
    if big.size:
        k = int(big[0])
        at = f" (t = {t[k]:.6g} s)" if np.isfinite(t[k]) else ""
        raise ValueError(f"{label}: value {float(values[k]):.6g} in {unit} {k + first}{at} is out of bounds (expected a finite value "
                         f"of magnitude at most {check.LARGEST:g}), {big.size} such in all")  # fmt: skip


def _checked_log(t, xi, tau, source: str, csv: bool = False, bound_forces: bool = True) -> _Log:
    t = np.asarray(t, dtype=float)
    xi = np.asarray(xi, dtype=float)
    tau = np.asarray(tau, dtype=float)
    if csv:
        names = {"t": t, **{n: xi[:, j] for j, n in enumerate(_VELOCITY_COLUMNS)}, **{n: tau[:, j] for j, n in enumerate(_FORCE_COLUMNS)}}
    else:
        names = {"t": t, **{f"velocity[:, {j}] ({n})": xi[:, j] for j, n in enumerate(_VELOCITY_COLUMNS)},
                 **{f"tau[:, {j}] ({n})": tau[:, j] for j, n in enumerate(_FORCE_COLUMNS)}}  # fmt: skip
    label = "column " if csv else ""
    if csv:
        _check_columns(source, names, t)
    else:
        _check_fields(source, names, t)
    forces = set(list(names)[4:])  # after t, u, v, r
    for name, values in names.items():  # t itself may be large (a clock's time stamps); its steps are checked below
        if name != "t" and (bound_forces or name not in forces):
            _check_bound(f"{source}: column {name}" if csv else f"{source}.{name}", values, t, "row" if csv else "sample", 1 if csv else 0)
    if t.size >= 2:
        dt = np.diff(t)
        if np.any(dt <= 0):
            k = int(np.flatnonzero(dt <= 0)[0])
            raise ValueError(
                f"{source}: {label}t: expected increasing times, got t = {t[k]:.9g} then {t[k + 1]:.9g} s in rows {k + 1}, {k + 2}"
            )
        step = float(np.median(dt))
        if np.max(np.abs(dt - step)) > _UNEVEN * step:
            raise ValueError(
                f"{source}: {label}t: the samples are not evenly spaced (steps from {dt.min():.6g} to {dt.max():.6g} s); "
                "the Savitzky-Golay filters need a uniform grid: resample the log"
            )
    return _Log(t=t, xi=xi, tau=tau, source=source, csv=csv)


def _check_fields(source, fields, t) -> None:
    for name, values in fields.items():
        bad = np.flatnonzero(~np.isfinite(values))
        if bad.size:
            k = int(bad[0])
            raise ValueError(f"{source}.{name}: non-finite value {float(values[k])!r} at sample {k}, {bad.size} such in all")
