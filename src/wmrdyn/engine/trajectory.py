"""The result of a simulation, and its files and views: CSV (full float precision), NPZ, pandas,
xarray, a figure, and a table for notebooks.

The CSV's columns are ``t,x,y,psi,u,v,r,Fx,Fy,Mz,kinetic_energy`` and then the extras: a signal of one
value per sample under its name, a signal of several values as ``name_entry`` for each entry. Where
the trajectory names the entries (:attr:`Trajectory.labels`, given by the model:
:meth:`Trajectory.labelled`) they are ``wheel_torques_left, wheel_torques_right``; an entry's own
underscores are written as hyphens there (``wheel_rates_front-left``), so that the last underscore
of a column always separates the signal from its entry and :meth:`Trajectory.from_csv` reads the
groups back. Entries without names are numbered (``wheel_rates_0, wheel_rates_1``: the columns of
files written before the names, which read as before), and so is a signal of one entry.
"""

from __future__ import annotations

import html
import re
from dataclasses import dataclass, field
from typing import Mapping
from pathlib import Path

import numpy as np

from .. import _validate as check

from .._files import atomic_path

__all__ = ["Trajectory", "BatchTrajectory", "BASE_COLUMNS", "BASE_UNITS"]

BASE_COLUMNS = ("t", "x", "y", "psi", "u", "v", "r", "Fx", "Fy", "Mz", "kinetic_energy")
_FIELDS = ("t", "pose", "velocity", "tau", "kinetic_energy")
_EXTRA_COLUMN = re.compile(r"^(?P<name>.+)_(?P<entry>[^_]+)$")
_LABEL = re.compile(r"[A-Za-z][A-Za-z0-9_]*")

BASE_UNITS = {"t": "s", "x": "m", "y": "m", "psi": "rad", "u": "m/s", "v": "m/s", "r": "rad/s", "Fx": "N", "Fy": "N",
              "Mz": "N m", "kinetic_energy": "J"}  # fmt: skip
"""The unit of each base column of the CSV (and of :meth:`Trajectory.to_dataframe`)."""
_FRAMES = "I: the inertial frame (x_I, y_I in the ground plane); B: the body frame (origin B, x_B forward, y_B to the left)"


def _checked_labels(labels, units, extra, lead: int) -> tuple[dict, dict]:
    """``labels`` and ``units`` as plain dicts (of tuples of str, of str), or a ValueError naming the entry."""
    if not isinstance(labels, Mapping):
        raise TypeError(f"labels: expected a mapping of an extra's name to its entries' names, got {check._show(labels)}")
    if not isinstance(units, Mapping):
        raise TypeError(f"units: expected a mapping of an extra's name to its unit, got {check._show(units)}")
    out = {}
    for name, names in labels.items():
        if name not in extra:
            raise ValueError(f"labels[{name!r}]: no extra of that name (the extras are {', '.join(extra) or 'none'})")
        shape = np.shape(extra[name])
        if len(shape) != lead + 2:
            raise ValueError(f"labels[{name!r}]: extra[{name!r}] has one value per sample (shape {shape}): no entries to name")
        if isinstance(names, str) or not all(isinstance(n, str) for n in names):
            raise TypeError(f"labels[{name!r}]: expected a sequence of str, got {check._show(names)}")
        names = tuple(names)
        if len(names) != shape[-1]:
            raise ValueError(f"labels[{name!r}]: {len(names)} names for the {shape[-1]} entries of extra[{name!r}]")
        for n in names:
            if not _LABEL.fullmatch(n):
                raise ValueError(f"labels[{name!r}]: {n!r} is not a name (a letter, then letters, digits and underscores)")
        if len(set(names)) != len(names):
            raise ValueError(f"labels[{name!r}]: the names {', '.join(names)} repeat one")
        out[name] = names
    for name, unit in units.items():
        if name not in extra:
            raise ValueError(f"units[{name!r}]: no extra of that name (the extras are {', '.join(extra) or 'none'})")
        if not isinstance(unit, str):
            raise TypeError(f"units[{name!r}]: expected a str, got {check._show(unit)}")
    return out, dict(units)


def _described(model, extra, batch: bool) -> tuple[dict, dict]:
    """The labels and units of ``model``'s description (``model.dynamics(...)``) for the extras present."""
    if isinstance(model, (list, tuple)) and model:
        model = model[0]
    describe = getattr(model, "dynamics", None)
    if describe is None:
        raise TypeError(f"model: expected a model (an object with a dynamics method), got {check._show(model)}")
    return described_signals(describe(None, batch=batch), extra, batch=batch)


def described_signals(dyn, extra, *, batch: bool) -> tuple[dict, dict]:
    """The labels and units that the description ``dyn`` gives, for the extras present in ``extra`` (a
    label only where the extra has one entry per name; ``batch``: the extras' samples follow a robot axis)."""
    lead = 2 if batch else 1
    labels = {name: tuple(names) for name, names in dict(getattr(dyn, "labels", {}) or {}).items()
              if name in extra and np.ndim(extra[name]) == lead + 1 and np.shape(extra[name])[-1] == len(names)}  # fmt: skip
    units = {name: unit for name, unit in dict(getattr(dyn, "units", {}) or {}).items() if name in extra}
    return labels, units


def _entries(name: str, arr, labels) -> list[str]:
    """The CSV columns of extra ``name`` (values ``arr`` with the samples first)."""
    if np.ndim(arr) == 1:
        return [name]
    k = np.shape(arr)[-1]
    names = labels.get(name)
    if names is None or k < 2:  # numbered; a signal of one entry too (a single column would read as one value per sample)
        return [f"{name}_{j}" for j in range(k)]
    return [f"{name}_{n.replace('_', '-')}" for n in names]


def _grouped(header: list[str]) -> tuple[dict, dict, set]:
    """The extras' columns of a CSV grouped by signal, from the header after the base columns (see the
    module): {name: [column indices]}, the names of the entries of those that have them, and which
    signals have entries (the others are one column of one value per sample)."""
    parts = []
    for name in header:
        match = _EXTRA_COLUMN.match(name)
        parts.append((match["name"], match["entry"]) if match else (name, None))
    numbered = {stem for stem, entry in parts if entry is not None and entry.isdigit()}
    named: dict[str, list[int]] = {}
    for j, (stem, entry) in enumerate(parts):
        if entry is not None and not entry.isdigit() and stem not in numbered:
            named.setdefault(stem, []).append(j)
    groups: dict[str, list[int]] = {}
    labels: dict[str, tuple] = {}
    stacked = set()
    for j, (stem, entry) in enumerate(parts):
        if entry is not None and entry.isdigit():
            groups.setdefault(stem, []).append(j)
            stacked.add(stem)
        elif entry is not None and len(named.get(stem, ())) >= 2 and named[stem] == list(range(named[stem][0], named[stem][-1] + 1)):
            if stem not in groups:  # consecutive named columns: one signal, its entries' names back
                groups[stem] = list(named[stem])
                labels[stem] = tuple(parts[i][1].replace("-", "_") for i in named[stem])
                stacked.add(stem)
        else:  # one value per sample (a name such as input_power)
            groups[header[j]] = [j]
    return groups, labels, stacked


def _html_table(kind: str, rows: list[tuple[str, str, str, str]], head: list[tuple[str, str]]) -> str:
    """A small HTML table for notebooks: a head of (what, value) and one row per field."""
    esc = html.escape
    top = "".join(
        f"<tr><th style='text-align:left'>{esc(k)}</th><td style='text-align:left' colspan='3'>{esc(v)}</td></tr>" for k, v in head
    )
    body = "".join("<tr>" + "".join(f"<td style='text-align:left'>{esc(c)}</td>" for c in row) + "</tr>" for row in rows)
    fields = "<tr><th style='text-align:left'>field</th><th style='text-align:left'>shape</th><th style='text-align:left'>unit</th><th style='text-align:left'>entries</th></tr>"
    return f"<div><strong>{esc(kind)}</strong><table>{top}{fields}{body}</table></div>"


def _field_rows(traj, lead: tuple) -> list[tuple[str, str, str, str]]:
    def shape(a):
        return "(" + ", ".join(str(n) for n in np.shape(a)) + ")"

    rows = [
        ("t", shape(traj.t), "s", "sample times"),
        ("pose", shape(traj.pose), "m, m, rad", "x, y, psi of B in I"),
        ("velocity", shape(traj.velocity), "m/s, m/s, rad/s", "u, v, r of B in B"),
        ("tau", shape(traj.tau), "N, N, N m", "F_x, F_y, M_z in B"),
        ("kinetic_energy", shape(traj.kinetic_energy), "J", ""),
    ]
    for name, arr in traj.extra.items():
        names = traj.labels.get(name)
        k = np.shape(arr)[len(lead) + 1] if np.ndim(arr) == len(lead) + 2 else 0
        entries = ", ".join(names) if names else (f"0 .. {k - 1}" if k else "")
        rows.append((f"extra[{name!r}]", shape(arr), traj.units.get(name, ""), entries))
    return rows


def _span(t) -> str:
    t = np.asarray(t)
    if not t.size:
        return "none"
    text = f"{float(t[0]):.6g} .. {float(t[-1]):.6g} s"
    return text + (f", dt = {float(t[1] - t[0]):.6g} s" if t.size > 1 else "")


def _need_module(name: str, what: str):
    import importlib

    try:
        return importlib.import_module(name)
    except ImportError:
        raise ImportError(f"{what} needs {name}: pip install 'wmrdyn[analysis]' (or pip install {name})") from None


# the fields of a Dataset (as the sweep store has them): (field, component dimension and names, units, frame, what)
_VARIABLES = (
    ("pose", ("pose_component", ("x", "y", "psi")), "m, m, rad", "I", "pose eta = (x, y, psi) of B in the inertial frame I (psi not wrapped)"),
    ("velocity", ("velocity_component", ("u", "v", "r")), "m/s, m/s, rad/s", "B", "body velocity xi = (u, v, r) of B in B axes"),
    ("tau", ("tau_component", ("F_x", "F_y", "M_z")), "N, N, N m", "B",
     "applied forces and moment tau along B's axes and about B (a wheeled robot's B w + tau)"),
    ("kinetic_energy", None, "J", None, "kinetic energy T = 1/2 xi^T D xi (a wheeled robot's wheel spins included)"),
)  # fmt: skip


def _dataset(traj, lead: tuple[str, ...]):
    """The xarray Dataset of a trajectory whose arrays have the leading dimensions ``lead`` before time."""
    xr = _need_module("xarray", f"{type(traj).__name__}.to_xarray")
    dims = (*lead, "time")
    coords = {"time": ("time", np.asarray(traj.t), {"units": "s", "long_name": "sample time"})}
    if lead:
        coords["robot"] = ("robot", np.arange(traj.pose.shape[0]), {"long_name": "robot index in the batch"})
    data = {}
    for name, components, unit, frame, what in _VARIABLES:
        attrs = {"units": unit, "long_name": what}
        if frame:
            attrs["frame"] = frame
        if components is None:
            data[name] = (dims, np.asarray(getattr(traj, name)), attrs)
        else:
            dim, names = components
            coords[dim] = (dim, np.array(names))
            data[name] = ((*dims, dim), np.asarray(getattr(traj, name)), attrs)
    for name, arr in traj.extra.items():
        dim = f"{name}_component"
        if name in data or name in coords or dim in coords:
            raise ValueError(
                f"extra[{name!r}]: its name is taken by a variable of the trajectory's Dataset ({', '.join([*coords, *data])})"
            )
        arr = np.asarray(arr)
        attrs = {"long_name": name.replace("_", " ")}
        if name in traj.units:
            attrs["units"] = traj.units[name]
        if arr.ndim == len(dims):
            data[name] = (dims, arr, attrs)
        else:
            names = traj.labels.get(name)
            coords[dim] = (dim, np.array(names) if names else np.arange(arr.shape[-1]))
            data[name] = ((*dims, dim), arr, attrs)
    attrs = {"title": f"wmrdyn {type(traj).__name__}", "frames": _FRAMES}
    return xr.Dataset(data, coords=coords, attrs=attrs)


def _from_dataset(cls, dataset, lead: tuple[str, ...]) -> dict:
    """The fields of ``cls`` from a Dataset of :func:`_dataset` (its variables in any order of dimensions)."""
    xr = _need_module("xarray", f"{cls.__name__}.from_xarray")
    if not isinstance(dataset, xr.Dataset):
        raise TypeError(f"dataset: expected an xarray Dataset (what to_xarray() gives), got {check._show(dataset)}")
    if "robot" in dataset.dims and not lead:
        raise ValueError(
            "dataset: it has a robot dimension (a batch): read it with BatchTrajectory.from_xarray, or select one robot, dataset.isel(robot=i)"
        )
    if lead and "robot" not in dataset.dims:
        raise ValueError("dataset: it has no robot dimension (one robot): read it with Trajectory.from_xarray")
    if "time" not in dataset.coords:
        raise ValueError("dataset: no coordinate time (the sample times [s]); a trajectory's to_xarray() has one")
    base = [name for name, *_ in _VARIABLES]
    missing = [name for name in base if name not in dataset.data_vars]
    if missing:
        raise ValueError(
            f"dataset: no variable{'s' if len(missing) > 1 else ''} {', '.join(missing)} (a trajectory's to_xarray() has {', '.join(base)})"
        )
    dims = (*lead, "time")

    def values(name):
        var = dataset[name]
        component = f"{name}_component"
        rest = [d for d in var.dims if d not in dims]
        if not set(dims) <= set(var.dims) or len(rest) > 1 or (rest and rest[0] != component):
            want = ", ".join(dims) + f"[, {component}]"
            raise ValueError(f"dataset: variable {name} has dimensions ({', '.join(map(str, var.dims))}), expected ({want})")
        return np.asarray(var.transpose(*dims, *rest).values)

    fields = {"t": np.asarray(dataset["time"].values)}
    fields.update({name: values(name) for name in base})
    extra, labels, units = {}, {}, {}
    for name in dataset.data_vars:
        if name in base:
            continue
        extra[name] = values(name)
        component = f"{name}_component"
        if component in dataset[name].dims and component in dataset.coords and dataset.coords[component].dtype.kind in "US":
            labels[name] = tuple(str(n) for n in dataset.coords[component].values)
        if "units" in dataset[name].attrs:
            units[name] = str(dataset[name].attrs["units"])
    return {**fields, "extra": extra, "labels": labels, "units": units}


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
        ``name_0 ... name_{k-1}``, or ``name_left, name_right`` where ``labels`` names its entries.
    labels : mapping of str to tuple of str
        The names of the entries of (T, k) extras, where known (``{"wheel_torques": ("left",
        "right")}``; a letter, then letters, digits and underscores): the model's, given by
        :meth:`labelled`. An extra left out is numbered. Default: none.
    units : mapping of str to str
        The unit of each extra, where known (``{"wheel_rates": "rad/s"}``; ``"1"`` for a ratio), as
        the model states it: the attributes of :meth:`to_xarray`. Default: none.
    """

    t: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    tau: np.ndarray
    kinetic_energy: np.ndarray
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)
    labels: Mapping[str, tuple] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)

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
        labels, units = _checked_labels(self.labels, self.units, self.extra, 0)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "units", units)

    def __repr__(self) -> str:
        if len(self.t) == 0:
            return f"Trajectory({_fmt_samples(self.t)}, {_fmt_extras(self.extra)})"
        final = f"final pose {_fmt_vector(self.pose[-1])}, final velocity {_fmt_vector(self.velocity[-1])}"
        return f"Trajectory({_fmt_samples(self.t)}, {final}, {_fmt_extras(self.extra)})"

    def __len__(self) -> int:
        return len(self.t)

    def _repr_html_(self) -> str:
        """A small table for notebooks: one robot, the samples, their time span, and each field's shape, unit and entries."""
        return _html_table("Trajectory", _field_rows(self, ()), [("robots", "1"), ("samples", str(len(self.t))), ("time", _span(self.t))])

    @property
    def power(self) -> np.ndarray:
        """xi^T tau [W], shape (T,): the power of the applied forces at each sample."""
        return np.sum(self.velocity * self.tau, axis=-1)

    def labelled(self, model) -> "Trajectory":
        """This trajectory with the names of its signals' entries and their units, as ``model`` describes them.

        A trajectory does not record its model: ``wmrdyn.simulate(robot, ...).labelled(robot)`` gives
        the entries of ``wheel_torques``, ``wheel_rates``, ... the names of the robot's wheels
        (``left``, ``right``; ``front_left``, ...), which its CSV columns, plots, DataFrame and Dataset
        then say. The arrays are shared, not copied.

        Parameters
        ----------
        model : model
            The simulated model (:class:`~wmrdyn.engine.protocol.Dynamics` ``labels`` and ``units`` of
            ``model.dynamics(...)``); a model that names nothing leaves the entries numbered.
        """
        labels, units = _described(model, self.extra, batch=False)
        return Trajectory(self.t, self.pose, self.velocity, self.tau, self.kinetic_energy, extra=self.extra,
                          labels={**labels, **self.labels}, units={**units, **self.units})  # fmt: skip

    def plot(self, *, model=None, reference=None, heading_marks: int = 20, title: str | None = None):
        """A figure of the run: the path of B in I and every signal over time, each panel in one unit.

        The figure of ``wmrdyn simulate`` (:func:`wmrdyn.engine.plotting.trajectory_figure`): the path
        with heading arrows, the start and the end (and the robot's footprint there, and a controller's
        reference path, where given), then u and v [m/s]; r [rad/s]; for a wheeled robot the wheel
        torques [N m], wheel rates [rad/s] and steering angles [rad] (on a tyre law the slips and tyre
        forces); F_x, F_y [N]; M_z [N m]; the kinetic energy and the work [J].

        Parameters
        ----------
        model : model or callable, optional
            The simulated model: its footprint is drawn at the start and the end, and its names for
            the signals' entries label the lines (see :meth:`labelled`). None: the path alone.
        reference : object or array_like, optional
            A reference path to draw: a controller that follows one (``Tracking``,
            ``ComputedTorque``), a reference (``Line``, ``Circle``, ...), or points (n, 2) [m] in I.
        heading_marks : int
            Number of heading arrows along the path (at least 2: at the start and the end).
        title : str, optional
            The figure's title.

        Returns
        -------
        matplotlib.figure.Figure
            ``fig.savefig("run.png")`` writes it; a notebook shows it.
        """
        from .plotting import trajectory_figure

        return trajectory_figure(self, model=model, reference=reference, heading_marks=heading_marks, title=title)

    # -- pandas and xarray --------------------------------------------------------------------------

    def to_dataframe(self):
        """A pandas DataFrame of the samples: the CSV's columns (:meth:`columns`), indexed by t [s].

        Needs pandas (``pip install 'wmrdyn[analysis]'``), imported here. The units of the columns
        are in ``frame.attrs["units"]`` (a dict of column to unit; an extra's where known).

        Returns
        -------
        pandas.DataFrame
            One row per sample, the index ``t``; columns ``x, y, psi, u, v, r, Fx, Fy, Mz,
            kinetic_energy`` and the extras' (``wheel_torques_left``, ...).
        """
        pd = _need_module("pandas", "Trajectory.to_dataframe")
        names, table = self.columns()
        frame = pd.DataFrame(table[:, 1:], columns=names[1:], index=pd.Index(table[:, 0], name="t"))
        units = dict(BASE_UNITS)
        for name, arr in self.extra.items():
            if name in self.units:
                units.update(dict.fromkeys(_entries(name, arr, self.labels), self.units[name]))
        frame.attrs["units"] = {column: units[column] for column in names if column in units}
        return frame

    def to_xarray(self):
        """An xarray Dataset of the samples, dimension ``time`` (the coordinate: t [s]).

        Every field is a variable, as in a sweep's store: ``pose`` (time, pose_component: x, y, psi),
        ``velocity`` (time, velocity_component: u, v, r), ``tau`` (time, tau_component: F_x, F_y,
        M_z), ``kinetic_energy`` (time), each with its ``units`` (``"m, m, rad"``: one per
        component), its ``frame`` (``"I"`` for the pose, ``"B"`` for the velocity and tau) and a
        ``long_name``; and every extra, of dimensions (time,) or (time, NAME_component), the
        component coordinate holding the entries' names (:attr:`labels`) or numbers, with its unit
        where known (:attr:`units`). :meth:`from_xarray` reads it back to the same bits. Needs
        xarray (``pip install 'wmrdyn[analysis]'``), imported here.

        Returns
        -------
        xarray.Dataset
        """
        return _dataset(self, ())

    @classmethod
    def from_xarray(cls, dataset) -> "Trajectory":
        """The trajectory of a Dataset written by :meth:`to_xarray` (the same arrays, names and units).

        Parameters
        ----------
        dataset : xarray.Dataset
            Dimension ``time`` (and ``NAME_component`` for the fields and extras of several
            entries), the variables of :meth:`to_xarray`; every other variable is an extra.
        """
        return cls(**_from_dataset(cls, dataset, ()))

    @property
    def work(self) -> np.ndarray:
        """Cumulative work of tau [J], shape (T,), by the trapezoid rule on the samples of :attr:`power`."""
        p = self.power
        return np.concatenate([[0.0], np.cumsum(0.5 * (p[1:] + p[:-1]) * np.diff(self.t))])

    # -- files --------------------------------------------------------------------------------------

    def columns(self) -> tuple[list[str], np.ndarray]:
        """The CSV header and the (T, n) table of values.

        A (T, k) extra's columns are ``name_entry``, by :attr:`labels` where it names the entries
        (an entry's underscores written as hyphens: ``wheel_rates_front-left``), else numbered
        (``name_0``, ...; always for k = 1); see the module.
        """
        names = list(BASE_COLUMNS)
        blocks = [self.t[:, None], self.pose, self.velocity, self.tau, self.kinetic_energy[:, None]]
        for name, arr in self.extra.items():
            arr = np.asarray(arr, dtype=float)
            names.extend(_entries(name, arr, self.labels))
            blocks.append(arr[:, None] if arr.ndim == 1 else arr)
        return names, np.hstack(blocks)

    def to_csv(self, path) -> Path:
        """Write a CSV with header ``t,x,y,psi,u,v,r,Fx,Fy,Mz,kinetic_energy[,extra...]``.

        Values are written with 17 significant digits, so :meth:`from_csv` reads back the very same
        floats. The file appears whole or not at all. The extras' columns are named as
        :meth:`columns` says (``wheel_torques_left`` where :attr:`labels` names the entries).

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

        Numbered columns (``wheel_rates_0, wheel_rates_1``, as every file before the names has them)
        and named ones (``wheel_torques_left, wheel_torques_right``, consecutive: their names come
        back as :attr:`labels`) make one (T, k) extra each; any other column is an extra of one value
        per sample. The units are not in the file (:attr:`units` is empty).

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
        base = len(BASE_COLUMNS)
        groups, labels, stacked = _grouped(header[base:])
        extra = {key: np.stack([table[:, base + j] for j in cols], axis=1) if key in stacked else table[:, base + cols[0]]
                 for key, cols in groups.items()}  # fmt: skip
        return cls(
            t=table[:, 0],
            pose=table[:, 1:4],
            velocity=table[:, 4:7],
            tau=table[:, 7:10],
            kinetic_energy=table[:, 10],
            extra=extra,
            labels=labels,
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
        """Write every array to a compressed NumPy ``.npz`` (extras under ``extra/<name>``, their
        entries' names and units under ``labels/<name>`` and ``units/<name>``).

        Parameters
        ----------
        path : str or Path
            The file to write, whole or not at all.
        """
        path = Path(path)
        arrays = {name: getattr(self, name) for name in _FIELDS}
        arrays.update({f"extra/{k}": np.asarray(v) for k, v in self.extra.items()})
        arrays.update({f"labels/{k}": np.array(v, dtype=str) for k, v in self.labels.items()})
        arrays.update({f"units/{k}": np.array(v, dtype=str) for k, v in self.units.items()})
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
            extra = {k[len("extra/") :]: data[k] for k in data.files if k.startswith("extra/")}
            labels = {k[len("labels/") :]: tuple(str(n) for n in data[k]) for k in data.files if k.startswith("labels/")}
            units = {k[len("units/") :]: str(data[k]) for k in data.files if k.startswith("units/")}
        return cls(**fields, extra=extra, labels=labels, units=units)


_FIELDS = ("t", "pose", "velocity", "tau", "kinetic_energy")
_EXTRA_PREFIX = "extra__"  # how the entries of BatchTrajectory.extra are named in an .npz file
_LABELS_PREFIX, _UNITS_PREFIX = "labels__", "units__"  # and the names of their entries, their units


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
    labels : mapping of str to tuple of str
        The names of the entries of (N, K, k) extras, where known (see :attr:`Trajectory.labels`;
        :meth:`labelled`). Default: none.
    units : mapping of str to str
        The unit of each extra, where known (see :attr:`Trajectory.units`). Default: none.
    """

    t: np.ndarray
    pose: np.ndarray
    velocity: np.ndarray
    tau: np.ndarray
    kinetic_energy: np.ndarray
    extra: Mapping[str, np.ndarray] = field(default_factory=dict)
    labels: Mapping[str, tuple] = field(default_factory=dict)
    units: Mapping[str, str] = field(default_factory=dict)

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
        labels, units = _checked_labels(self.labels, self.units, self.extra, 1)
        object.__setattr__(self, "labels", labels)
        object.__setattr__(self, "units", units)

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

    def _repr_html_(self) -> str:
        """A small table for notebooks: the robots, the samples, their time span, and each field's shape, unit and entries."""
        head = [("robots", str(self.pose.shape[0])), ("samples", str(len(self.t))), ("time", _span(self.t))]
        return _html_table("BatchTrajectory", _field_rows(self, ("robot",)), head)

    @property
    def n_robots(self) -> int:
        """N, the number of robots."""
        return self.pose.shape[0]

    def labelled(self, model) -> "BatchTrajectory":
        """This batch with the names of its signals' entries and their units, as ``model`` describes them
        (see :meth:`Trajectory.labelled`; the arrays are shared, not copied).

        Parameters
        ----------
        model : model or sequence of models
            The simulated model (for a sequence, the first: the robots of a batch share a structure).
        """
        labels, units = _described(model, self.extra, batch=True)
        return BatchTrajectory(self.t, self.pose, self.velocity, self.tau, self.kinetic_energy, extra=self.extra,
                               labels={**labels, **self.labels}, units={**units, **self.units})  # fmt: skip

    def plot(self, *, model=None, reference=None, robots=None, title: str | None = None):
        """A figure of the batch: every robot's path of B in I in one view, and its u, v and r over time.

        See :func:`wmrdyn.engine.plotting.batch_figure`; :meth:`robot` (i) ``.plot()`` draws one robot's
        every signal.

        Parameters
        ----------
        model : model or sequence of N models, optional
            The simulated model, whose footprint is drawn at each robot's start and end.
        reference : object or array_like, optional
            A reference path to draw (a controller that follows one, a reference, or points (n, 2) [m] in I).
        robots : sequence of int, optional
            Which robots to draw (default: all, up to the first 50).
        title : str, optional
            The figure's title.

        Returns
        -------
        matplotlib.figure.Figure
        """
        from .plotting import batch_figure

        return batch_figure(self, model=model, reference=reference, robots=robots, title=title)

    def to_xarray(self):
        """An xarray Dataset of the batch, dimensions ``robot`` and ``time`` (see :meth:`Trajectory.to_xarray`).

        Every variable has the dimensions (robot, time) or (robot, time, NAME_component); the coordinate
        ``robot`` numbers the robots 0 .. N-1, ``time`` holds t [s]. :meth:`from_xarray` reads it back
        to the same bits. Needs xarray (``pip install 'wmrdyn[analysis]'``).

        Returns
        -------
        xarray.Dataset
        """
        return _dataset(self, ("robot",))

    @classmethod
    def from_xarray(cls, dataset) -> "BatchTrajectory":
        """The batch of a Dataset written by :meth:`to_xarray` (the same arrays, names and units).

        Parameters
        ----------
        dataset : xarray.Dataset
            Dimensions ``robot`` and ``time`` (and ``NAME_component``), the variables of :meth:`to_xarray`.
        """
        return cls(**_from_dataset(cls, dataset, ("robot",)))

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
            labels=self.labels,
            units=self.units,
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
            arrays.update({_LABELS_PREFIX + name: np.array(v, dtype=str) for name, v in self.labels.items()})
            arrays.update({_UNITS_PREFIX + name: np.array(v, dtype=str) for name, v in self.units.items()})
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
            extra = {key[len(_EXTRA_PREFIX) :]: data[key] for key in data.files if key.startswith(_EXTRA_PREFIX)}
            labels = {key[len(_LABELS_PREFIX) :]: tuple(str(n) for n in data[key]) for key in data.files if key.startswith(_LABELS_PREFIX)}
            units = {key[len(_UNITS_PREFIX) :]: str(data[key]) for key in data.files if key.startswith(_UNITS_PREFIX)}
            return cls(**{name: data[name] for name in _FIELDS}, extra=extra, labels=labels, units=units)
