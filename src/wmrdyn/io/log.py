"""A recorded run of a robot: :class:`Log`, read from arrays, a CSV, a DataFrame or a ROS bag.

A log holds what a robot's sensors and drivers record, each stream optional, all on one time grid:
the pose and body velocity (odometry), the wheel angles, rates and torques (joint states), motor
voltages and currents, commanded velocities and an IMU's yaw rate. :func:`~wmrdyn.identification.identify`
and :func:`~wmrdyn.io.replay.replay` take it.

ROS bags (rosbag2 with sqlite3 or MCAP storage, and ROS 1 bags) are read through ``rosbags``
(the extra ``wmrdyn[ros]``), imported only by :meth:`Log.from_bag`. The mapping of the standard messages
(REP 103 and 105 conventions, which are wmrdyn's):

- ``nav_msgs/Odometry``: the pose of ``child_frame_id`` in ``header.frame_id`` and its twist in
  ``child_frame_id``. Where ``frames=`` gives the pose of B in that child frame, both are moved to B
  (v_B = v_O + omega x p, then rotated into B's axes); otherwise the child frame is taken as B;
- ``sensor_msgs/JointState``: ``position``, ``velocity``, ``effort`` of the joints matched to the robot's
  wheels by name (``wheels=``, or the robot's wheel names: a joint whose name is, or contains as a
  word, ``left``, ``right``, ...);
- ``geometry_msgs/Twist`` (or ``TwistStamped``): the commanded (u, v, r);
- ``sensor_msgs/Imu``: ``angular_velocity.z``, the yaw rate (``yaw_rate="imu"`` puts it in place of the
  odometry's r, where odometry is poor).

**Resampling.** Each stream is stamped by its ``header.stamp`` (a message without a header by its
time of record in the bag) and resampled onto one uniform grid: the odometry's median step, from the
latest first stamp to the earliest last stamp of the measured streams, by linear interpolation between
each stream's two neighbouring messages (the heading unwrapped first); commands are held from one
message to the next (zero-order hold, 0 before the first). A stretch where a stream's step exceeds 1.5
times its median step is a gap: interpolated over, and reported in :attr:`Log.gaps`.

**Bad data** is refused with one line that names the topic and the time: a missing topic, an empty one,
a message of the wrong type, a stamp that goes back in time, a frame that is not in ``frames=``, a wheel
that no joint matches, streams that do not overlap.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field, fields, replace
from pathlib import Path
from typing import Mapping, NamedTuple

import numpy as np

from .. import _validate as check
from ._bag import MESSAGE_TYPES, ROLES, read_bag

__all__ = ["Log", "Gap", "ROLES", "MESSAGE_TYPES", "example_bag", "EXAMPLE_FRAMES"]

EXAMPLE_FRAMES = {"base_footprint": (-0.08, -0.02, 0.0)}
"""The pose (x [m], y [m], yaw [rad]) of B in the odometry child frame of :func:`example_bag`: its ``frames=``."""

_GAP = 1.5  # a step over this many median steps is a gap
_WHEELED = ("wheel_angles", "wheel_rates", "wheel_torques", "voltages", "currents")
_ARRAYS = {  # field: (columns per sample, or None for one per wheel; unit)
    "pose": (3, "x [m], y [m], psi [rad]"),
    "velocity": (3, "u [m/s], v [m/s], r [rad/s]"),
    "tau": (3, "F_x [N], F_y [N], M_z [N m]"),
    "wheel_angles": (None, "rad"),
    "wheel_rates": (None, "rad/s"),
    "wheel_torques": (None, "N m"),
    "voltages": (None, "V"),
    "currents": (None, "A"),
    "command": (3, "u [m/s], v [m/s], r [rad/s]"),
    "yaw_rate": (0, "rad/s"),
}
_ALIASES = {  # a per-wheel field: its columns' prefixes, first found first (a trajectory's CSV names the motors' signals)
    "voltages": ("voltages", "motor_voltages", "wheel_voltages"),
    "currents": ("currents", "motor_currents"),
}
_CSV = {  # field: its CSV columns (a per-wheel field: its prefix)
    "pose": ("x", "y", "psi"),
    "velocity": ("u", "v", "r"),
    "tau": ("Fx", "Fy", "Mz"),
    "command": ("cmd_u", "cmd_v", "cmd_r"),
    "yaw_rate": ("yaw_rate",),
}


class Gap(NamedTuple):
    """A stretch of a stream with messages missing: ``topic``, ``start`` and ``end`` [s on the log's time],
    and about how many messages are ``missing`` (at the stream's median step)."""

    topic: str
    start: float
    end: float
    missing: int


@dataclass(frozen=True, eq=False)
class Log:
    """A robot's recorded run on one time grid; every stream but the time is optional (None).

    Immutable: its arrays are read-only. Build it with :meth:`from_arrays`, :meth:`from_csv`,
    :meth:`from_dataframe`, :meth:`from_bag` or :meth:`from_trajectory`.

    Attributes
    ----------
    t : ndarray, shape (T,)
        Sample times [s], strictly increasing, from the log's start (:attr:`start`).
    pose : ndarray, shape (T, 3) or None
        eta = (x [m], y [m], psi [rad]) of B in the world frame (the odometry's ``header.frame_id``),
        psi unwrapped (continuous).
    velocity : ndarray, shape (T, 3) or None
        xi = (u [m/s], v [m/s], r [rad/s]) of B, in B's axes.
    tau : ndarray, shape (T, 3) or None
        The applied generalized force (F_x [N], F_y [N], M_z [N m]) in B (a rigid body's input; for a
        wheeled robot the log's ``wheel_torques`` are the input instead).
    wheel_angles, wheel_rates, wheel_torques : ndarray, shape (T, n) or None
        Per wheel, in :attr:`wheel_names`' order: angle [rad], rate [rad/s] (positive forward), torque
        [N m] on the wheel (a joint's effort).
    voltages, currents : ndarray, shape (T, n) or None
        Per driven wheel's motor: terminal voltage [V], current [A].
    command : ndarray, shape (T, 3) or None
        The commanded body velocity (u [m/s], v [m/s], r [rad/s]) in B (``cmd_vel``).
    yaw_rate : ndarray, shape (T,) or None
        An IMU's yaw rate [rad/s] (about z, up).
    wheel_names : tuple of str
        The wheels' (joints') names, one per column of the per-wheel fields.
    start : float
        The absolute time [s] of t = 0 (a bag's stamp in seconds since its clock's epoch; 0 otherwise).
    gaps : tuple of Gap
        The stretches where a stream's messages were missing (interpolated over).
    method : str
        How the streams were put on the grid (``"as given"`` for arrays).
    source : str
        Where the log came from (a path, or ``"arrays"``).
    """

    t: np.ndarray
    pose: np.ndarray | None = None
    velocity: np.ndarray | None = None
    tau: np.ndarray | None = None
    wheel_angles: np.ndarray | None = None
    wheel_rates: np.ndarray | None = None
    wheel_torques: np.ndarray | None = None
    voltages: np.ndarray | None = None
    currents: np.ndarray | None = None
    command: np.ndarray | None = None
    yaw_rate: np.ndarray | None = None
    wheel_names: tuple[str, ...] = ()
    start: float = 0.0
    gaps: tuple[Gap, ...] = field(default=())
    method: str = "as given"
    source: str = "arrays"

    def __post_init__(self):
        set_ = object.__setattr__
        t = check.finite("t", self.t)
        if t.ndim != 1 or t.size < 2:
            raise ValueError(f"t: expected a 1-D array of at least 2 times [s], got shape {t.shape}")
        dt = np.diff(t)
        if np.any(dt <= 0):
            k = int(np.flatnonzero(dt <= 0)[0])
            raise ValueError(f"t: expected increasing times, got t = {t[k]:.9g} then {t[k + 1]:.9g} s at samples {k}, {k + 1}")
        set_(self, "t", check.frozen(t))
        n_wheels = None
        for name, (size, unit) in _ARRAYS.items():
            value = getattr(self, name)
            if value is None:
                continue
            arr = check.finite(name, value)
            if size == 0:
                ok = arr.shape == t.shape
                want = f"({t.size},)"
            elif size is None:
                ok = arr.ndim == 2 and arr.shape[0] == t.size and arr.shape[1] >= 1 and (n_wheels is None or arr.shape[1] == n_wheels)
                want = f"({t.size}, n wheels{'' if n_wheels is None else ' = ' + str(n_wheels)})"
                n_wheels = arr.shape[1] if ok else n_wheels
            else:
                ok = arr.shape == (t.size, size)
                want = f"({t.size}, {size})"
            if not ok:
                raise ValueError(f"{name}: expected shape {want} ({unit}) to match {t.size} times, got {arr.shape}")
            set_(self, name, check.frozen(arr))
        names = tuple(str(n) for n in self.wheel_names)
        if n_wheels is not None and names and len(names) != n_wheels:
            raise ValueError(f"wheel_names: {len(names)} names for {n_wheels} wheels")
        if n_wheels is not None and not names:
            names = tuple(f"wheel_{j}" for j in range(n_wheels))
        set_(self, "wheel_names", names)
        set_(self, "gaps", tuple(Gap(*g) for g in self.gaps))
        set_(self, "start", float(self.start))

    # -- what it holds -------------------------------------------------------------------------------

    @property
    def dt(self) -> float:
        """The median time step [s]."""
        return float(np.median(np.diff(self.t)))

    @property
    def duration(self) -> float:
        """t[-1] - t[0] [s]."""
        return float(self.t[-1] - self.t[0])

    def streams(self) -> tuple[str, ...]:
        """The names of the fields that the log holds (not None)."""
        return tuple(name for name in _ARRAYS if getattr(self, name) is not None)

    def window(self, start: float, end: float) -> "Log":
        """The samples with start <= t <= end [s], the time left as it is.

        Parameters
        ----------
        start, end : float
            The bounds [s] on the log's time.
        """
        keep = (self.t >= start) & (self.t <= end)
        values = {name: getattr(self, name)[keep] for name in self.streams()}
        gaps = tuple(g for g in self.gaps if g.end >= start and g.start <= end)
        return replace(self, t=self.t[keep], gaps=gaps, **values)

    def __repr__(self) -> str:
        held = ", ".join(self.streams()) or "no streams"
        gaps = f", {len(self.gaps)} gaps" if self.gaps else ""
        return f"Log({self.t.size} samples over {self.duration:.6g} s: {held}{gaps}; from {self.source})"

    # -- constructors --------------------------------------------------------------------------------

    @classmethod
    def from_arrays(cls, t, **streams) -> "Log":
        """A log from arrays, by field name (see the class's attributes for shapes and units).

        Parameters
        ----------
        t : array_like, shape (T,)
            Sample times [s], strictly increasing.
        **streams : array_like
            Any of ``pose``, ``velocity``, ``tau``, ``wheel_angles``, ``wheel_rates``, ``wheel_torques``,
            ``voltages``, ``currents``, ``command``, ``yaw_rate``, and ``wheel_names``, ``start``,
            ``source``. Nothing else is needed: a log of ``t``, ``velocity`` and ``tau`` is enough for a
            rigid body's identification.
        """
        allowed = {f.name for f in fields(cls)} - {"t", "gaps", "method"}
        unknown = sorted(set(streams) - allowed)
        if unknown:
            raise TypeError(f"Log.from_arrays: unknown field {unknown[0]!r} (expected some of {', '.join(sorted(allowed))})")
        return cls(t=t, **streams)

    @classmethod
    def from_trajectory(cls, trajectory) -> "Log":
        """The log a simulation would record: t, pose, velocity, and for a wheeled robot its wheel rates,
        torques (and motor voltages and currents where it has motors); otherwise its tau.

        Parameters
        ----------
        trajectory : Trajectory
            A run of :func:`~wmrdyn.simulate`.
        """
        extra = trajectory.extra
        values = dict(t=trajectory.t, pose=trajectory.pose, velocity=trajectory.velocity, source="trajectory")
        if "wheel_torques" in extra:
            values["wheel_torques"] = extra["wheel_torques"]
            rates = extra.get("wheel_rates")
            if rates is not None and rates.shape[1] == values["wheel_torques"].shape[1]:
                values["wheel_rates"] = rates
            # the applied voltages (after the supply's clip), as a driver reports them; else the commanded ones
            for name, keys in (("voltages", ("motor_voltages", "wheel_voltages")), ("currents", ("motor_currents",))):
                key = next((k for k in keys if k in extra and extra[k].shape[1] == values["wheel_torques"].shape[1]), None)
                if key is not None:
                    values[name] = extra[key]
            names = getattr(trajectory, "labels", {}).get("wheel_torques")  # the robot's names (Trajectory.labelled)
            if names:
                values["wheel_names"] = tuple(names)
        else:
            values["tau"] = trajectory.tau
        return cls(**values)

    @classmethod
    def from_columns(cls, columns: Mapping[str, np.ndarray], source: str) -> "Log":
        """A log from named columns (those of :meth:`from_csv`); used by it and :meth:`from_dataframe`.

        Parameters
        ----------
        columns : mapping of str to array
            The columns by name.
        source : str
            Where they came from, for messages.
        """
        if "t" not in columns:
            raise ValueError(f"{source}: no column t (the times [s]); its columns are {', '.join(list(columns)[:20])}")
        values = {}
        for name, names in _CSV.items():
            present = [n for n in names if n in columns]
            if not present:
                continue
            if name == "velocity" and "v" not in columns and {"u", "r"} <= set(columns):
                present = ["u", "v", "r"]  # a wheeled robot's log may leave v out: 0
            missing = [n for n in names if n not in columns and not (name == "velocity" and n == "v")]
            if missing:
                raise ValueError(f"{source}: column{'s' if len(missing) > 1 else ''} {', '.join(missing)} missing beside "
                                 f"{', '.join(n for n in names if n in columns)} (the {name}: {', '.join(names)})")  # fmt: skip
            cols = [np.asarray(columns[n], dtype=float) if n in columns else np.zeros(len(columns["t"])) for n in names]
            values[name] = cols[0] if name == "yaw_rate" else np.stack(cols, axis=-1)
        wheel_names = None
        for name in _WHEELED:
            prefix = next(
                (p for p in _ALIASES.get(name, (name,)) if any(re.fullmatch(rf"{p}_[A-Za-z0-9][A-Za-z0-9_-]*", k) for k in columns)), name
            )
            found = sorted((int(k[len(prefix) + 1 :]), k) for k in columns if re.fullmatch(rf"{prefix}_\d+", k))
            if found:
                if [j for j, _ in found] != list(range(len(found))):
                    raise ValueError(
                        f"{source}: columns {prefix}_0, {prefix}_1, ... expected in sequence, got {', '.join(k for _, k in found)}"
                    )
                values[name] = np.stack([np.asarray(columns[k], dtype=float) for _, k in found], axis=-1)
                continue
            # named by the wheels (a trajectory's CSV of a robot with names: wheel_torques_left, wheel_rates_front-left)
            named = [k for k in columns if re.fullmatch(rf"{prefix}_[A-Za-z][A-Za-z0-9_-]*", k)]
            if named:
                values[name] = np.stack([np.asarray(columns[k], dtype=float) for k in named], axis=-1)
                wheel_names = wheel_names or tuple(k[len(prefix) + 1 :].replace("-", "_") for k in named)
        if wheel_names is not None and all(values[n].shape[-1] == len(wheel_names) for n in _WHEELED if n in values):
            values["wheel_names"] = wheel_names
        try:
            return cls(t=np.asarray(columns["t"], dtype=float), source=source, **values)
        except ValueError as exc:
            raise ValueError(f"{source}: {exc}") from None

    @classmethod
    def from_csv(cls, path) -> "Log":
        """A log from a CSV file whose header names its columns, any of: ``t`` [s] (required); ``x, y, psi``
        (pose); ``u, v, r`` (velocity; v may be left out); ``Fx, Fy, Mz`` (tau);
        ``wheel_angles_0, ...``, ``wheel_rates_0, ...``, ``wheel_torques_0, ...``, ``voltages_0, ...``,
        ``currents_0, ...`` (or named by the wheels, in the wheels' order: ``wheel_torques_left,
        wheel_torques_right``, an underscore of a name written as a hyphen or not: the names become
        :attr:`wheel_names`); ``cmd_u, cmd_v, cmd_r``; ``yaw_rate``. Other columns are ignored (a
        trajectory's CSV, written by ``wmrdyn simulate``, reads as a log: its ``motor_voltages_...`` and
        ``motor_currents_...`` columns are the voltages and currents where it has no ``voltages_...`` and
        ``currents_...``).

        Parameters
        ----------
        path : str or Path
            The file.
        """
        import warnings

        path = Path(path)
        try:
            with open(path, encoding="utf-8-sig") as fh:
                header = [n.strip() for n in fh.readline(1 << 16).strip().split(",")]
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                table = np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)
        except OSError as exc:
            raise ValueError(f"{path}: cannot read the log ({exc.strerror or exc})") from None
        except (ValueError, UnicodeDecodeError) as exc:
            raise ValueError(f"{path}: not a CSV table of numbers ({check._clip(str(exc))})") from None
        if table.shape[0] < 2 or table.shape[1] != len(header):
            raise ValueError(
                f"{path}: expected a header and at least 2 rows of {len(header)} numbers, got {table.shape[0]} rows of {table.shape[1]}"
            )
        return cls.from_columns({name: table[:, j] for j, name in enumerate(header)}, str(path))

    @classmethod
    def from_dataframe(cls, frame, *, time: str = "t") -> "Log":
        """A log from a pandas DataFrame with the columns of :meth:`from_csv`.

        Parameters
        ----------
        frame : pandas.DataFrame
            The table.
        time : str
            The column of times [s] (default ``"t"``); ``"index"`` takes the index.
        """
        try:
            import pandas as pd
        except ImportError:
            raise ImportError("Log.from_dataframe needs pandas (pip install pandas)") from None
        if not isinstance(frame, pd.DataFrame):
            raise TypeError(f"frame: expected a pandas DataFrame, got {type(frame).__name__}")
        columns = {str(k): frame[k].to_numpy(dtype=float) for k in frame.columns}
        if time == "index":
            columns["t"] = frame.index.to_numpy(dtype=float)
        elif time != "t":
            if time not in columns:
                raise ValueError(f"time: no column {time!r} in the DataFrame")
            columns["t"] = columns.pop(time)
        return cls.from_columns(columns, "DataFrame")

    @classmethod
    def from_bag(cls, path, *, topics: Mapping[str, str] | None = None, frames: Mapping[str, tuple] | None = None,
                 robot=None, wheels=None, yaw_rate: str = "odometry", rate: float | None = None) -> "Log":  # fmt: skip
        """A log from a ROS bag: rosbag2 (a folder or its ``.db3``/``.mcap`` file) or ROS 1 (``.bag``).

        Needs ``rosbags`` (``pip install 'wmrdyn[ros]'``). See the module docstring for the mapping of the
        messages, the resampling and the checks.

        Parameters
        ----------
        path : str or Path
            The bag.
        topics : mapping of str to str, optional
            Topic by role: ``odometry`` (nav_msgs/Odometry), ``joints`` (sensor_msgs/JointState),
            ``command`` (geometry_msgs/Twist), ``imu`` (sensor_msgs/Imu). A role left out is looked up by
            message type (the one topic of that type, if there is one); a topic named here must be in the
            bag. The odometry is needed (it sets the grid).
        frames : mapping of str to (float, float, float), optional
            The pose (x [m], y [m], yaw [rad]) of B in an odometry child frame, by the frame's name: the
            odometry's pose and twist are moved to B. Given, a child frame not in it is refused; not given,
            the child frame is B.
        robot : WheeledRobot, optional
            Names the wheels that joints are matched to (its wheel names, e.g. ``left``, ``right``, or
            the joints of a URDF robot).
        wheels : sequence of str, optional
            The joint names, one per wheel in the robot's order (overrides ``robot``'s names). Without
            either, the first message's joints in their order.
        yaw_rate : {"odometry", "imu"}
            Which r goes into :attr:`velocity` (default the odometry's; ``"imu"`` needs an IMU topic).
        rate : float, optional
            The grid's rate [Hz] (default: the odometry's median rate).
        """
        if yaw_rate not in ("odometry", "imu"):
            raise ValueError(f"yaw_rate: expected 'odometry' or 'imu', got {yaw_rate!r}")
        if rate is not None:
            rate = float(check.positive("rate", rate))
        streams, start = read_bag(Path(path), topics or {}, frames, _wheel_names(robot, wheels))
        return _resample(streams, start, str(path), yaw_rate, rate)


def example_bag() -> Path:
    """The example ROS bag that ships with wmrdyn: the path of its rosbag2 folder (MCAP storage, compressed whole
    with zstd, 212 kB), for :meth:`Log.from_bag` with ``frames=EXAMPLE_FRAMES``.

    An 8 s run of a differential drive, ``DifferentialDrive(RigidBody(10.0, 0.3, (0.06, 0.02)), 0.08, 0.2,
    wheel_mass=0.6, wheel_spin_inertia=0.004, wheel_yaw_inertia=0.002)``, under multisine wheel torques,
    simulated and recorded as its drivers would: ``/odom`` at 100 Hz in ``base_footprint`` (0.08 m ahead of B
    and 0.02 m to its left, :data:`EXAMPLE_FRAMES`), its twist with white noise of 1e-3 m/s and rad/s;
    ``/joint_states`` at 200 Hz stamped 4 ms after it (``wheel_left_joint``, ``wheel_right_joint``: angles
    and rates with noise, efforts exact); ``/imu`` at 200 Hz; 1 % of the messages dropped. It is written by
    ``tools/make_example_bag.py`` from seeded draws.

    >>> log = Log.from_bag(example_bag(), frames=EXAMPLE_FRAMES)  # doctest: +SKIP
    """
    from importlib.resources import files

    path = Path(str(files("wmrdyn") / "data" / "bags" / "example"))
    if not (path / "metadata.yaml").is_file():
        raise FileNotFoundError(f"{path}: the example bag is not installed with this copy of wmrdyn (tools/make_example_bag.py writes it)")
    return path


def _wheel_names(robot, wheels) -> tuple[str, ...] | None:
    if wheels is not None:
        if isinstance(wheels, str) or not all(isinstance(w, str) for w in wheels):
            raise TypeError("wheels: expected a sequence of joint names (str), one per wheel")
        return tuple(wheels)
    if robot is None:
        return None
    names = tuple(getattr(robot, "_wheel_names", ()))
    n = sum(1 for w in robot.wheels if getattr(w, "kind", "") != "castor")
    return names[:n] if len(names) >= n else tuple(f"wheel_{j}" for j in range(n))


# -- resampling ------------------------------------------------------------------------------------------


def _gaps(stream, start: float) -> list[Gap]:
    d = np.diff(stream.stamps)
    if d.size == 0:
        return []
    step = float(np.median(d))
    out = []
    for k in np.flatnonzero(d > _GAP * step):
        out.append(Gap(stream.topic, float(stream.stamps[k] - start), float(stream.stamps[k + 1] - start), int(round(d[k] / step)) - 1))
    return out


def _resample(streams: dict, start: float, source: str, yaw_rate: str, rate: float | None) -> Log:
    odom = streams["odometry"]
    measured = [s for s in streams.values() if not s.hold]
    begin = max(float(s.stamps[0]) for s in measured)
    end = min(float(s.stamps[-1]) for s in measured)
    if not end > begin:
        spans = "; ".join(f"{s.topic} {s.stamps[0] - odom.stamps[0]:.6g} to {s.stamps[-1] - odom.stamps[0]:.6g} s" for s in measured)
        raise ValueError(f"{source}: the topics do not overlap in time ({spans}, from the odometry's first stamp)")
    step = 1.0 / rate if rate is not None else float(np.median(np.diff(odom.stamps)))
    # the grid keeps the odometry's own stamps where it has them (its first at or after begin), so that its
    # noise is not averaged (white noise stays white for identify's noise model)
    first = float(odom.stamps[np.searchsorted(odom.stamps, begin - 1e-9 * step)])
    n = int(math.floor((end - first) / step * (1 + 1e-9))) + 1
    if n < 2:
        raise ValueError(f"topic {odom.topic}: fewer than 2 samples on the grid ({end - first:.6g} s at a step of {step:.6g} s)")
    grid = first + step * np.arange(n)
    values: dict[str, np.ndarray] = {}
    for s in streams.values():
        for name, v in s.values.items():
            if s.hold:
                k = np.searchsorted(s.stamps, grid, side="right") - 1
                out = np.where((k >= 0)[:, None], v[np.maximum(k, 0)], 0.0)
            else:
                out = np.stack([np.interp(grid, s.stamps, v[:, j]) for j in range(v.shape[1])], axis=-1)
            values[name] = out
    if yaw_rate == "imu":
        if "yaw_rate" not in values:
            raise ValueError(f"{source}: yaw_rate='imu' but the bag has no IMU topic (give topics={{'imu': ...}})")
        values["velocity"] = np.column_stack([values["velocity"][:, :2], values["yaw_rate"][:, 0]])
    if "yaw_rate" in values:
        values["yaw_rate"] = values["yaw_rate"][:, 0]
    gaps = [g for s in measured for g in _gaps(s, first)]
    names = streams["joints"].names if "joints" in streams else None
    method = (f"linear interpolation onto a uniform grid at {1 / step:.6g} Hz "
              f"({'the odometry' + chr(39) + 's median step' if rate is None else 'rate='}), commands held")  # fmt: skip
    return Log(t=grid - first, start=start + first, gaps=tuple(gaps), method=method, source=source,
               wheel_names=tuple(names) if names is not None else (), **values)  # fmt: skip
