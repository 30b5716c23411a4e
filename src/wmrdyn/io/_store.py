"""A sweep's results store (Zarr): its layout, made whole or not at all, its lock, and the check that
a store belongs to the design that resumes into it.

Layout (an xarray Dataset, ``xarray.open_zarr(path)``): dimension ``sample``; ``final_pose`` (sample,
pose_component) [m, m, rad], ``final_velocity`` (sample, velocity_component) [m/s, m/s, rad/s],
``final_kinetic_energy`` (sample) [J], ``path_length`` (sample) [m] (where path_samples > 0), where the
scenario's [controller] follows a path ``final_tracking_error`` and ``rms_tracking_error`` (sample) [m], and with
``save_every`` ``pose`` and ``velocity`` (sample, time, ...) with the coordinate ``time`` [s]; every
swept key a coordinate along ``sample`` under its own name; ``done`` (chunk): 1 once a chunk's data is
written. Zarr chunks along ``sample`` are the sweep's chunks, so that each chunk is written by one task
into files of its own. The store is made in a temporary folder beside the target and renamed onto it
once complete; the arrays are made before any data is written, so the store can be read while the
sweep runs (the samples not yet written read as NaN).
"""

from __future__ import annotations

import contextlib
import json
import os
import secrets
import shutil
import socket
import warnings
from pathlib import Path

import numpy as np

from ._design import PER_ROBOT, UNITS, SweepDesign, SweepError

__all__ = ["locked", "create_store", "open_store", "lock_path", "RESULT_UNITS"]

RESULT_UNITS = {
    "final_pose": ("m, m, rad", "final pose eta = (x, y, psi) of B in I"),
    "final_velocity": ("m/s, m/s, rad/s", "final body velocity xi = (u, v, r) in B"),
    "final_kinetic_energy": ("J", "final kinetic energy"),
    "path_length": ("m", "length of the path of B in the plane (chords between the saved samples)"),
    "final_tracking_error": ("m", "final distance of B from the controller's reference point"),
    "rms_tracking_error": ("m", "root mean square over the saved samples of the distance of B from the controller's reference point"),
    "pose": ("m, m, rad", "pose eta = (x, y, psi) of B in I"),
    "velocity": ("m/s, m/s, rad/s", "body velocity xi = (u, v, r) in B"),
}
"""Result variable -> (units, long name)."""
_COMPONENTS = {"pose_component": ("x", "y", "psi"), "velocity_component": ("u", "v", "r")}


def lock_path(store: Path) -> Path:
    """The lock file of ``store``: ``NAME.lock`` beside it.

    Parameters
    ----------
    store : Path
        The store's folder.
    """
    return store.with_name(store.name + ".lock")


def _alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


@contextlib.contextmanager
def locked(store: Path):
    """Hold ``store``'s lock for the block: a file created with O_EXCL holding ``host pid``.

    A lock left by a dead process of this host is broken; a live holder's is refused with a message
    naming it.

    Parameters
    ----------
    store : Path
        The store's folder (it need not exist yet).
    """
    lock = lock_path(store)
    me = f"{socket.gethostname()} {os.getpid()}\n"
    for _ in range(3):
        try:
            fd = os.open(lock, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), 0o644)
        except FileExistsError:
            try:
                holder = lock.read_text(encoding="utf-8").split()
            except OSError:
                holder = []
            host, pid = (holder + ["?", "0"])[:2] if len(holder) >= 2 else ("?", "0")
            pid = int(pid) if pid.isdigit() else 0
            if host == socket.gethostname() and pid and not _alive(pid):
                with contextlib.suppress(FileNotFoundError):
                    os.unlink(lock)  # stale: its process is gone
                continue
            raise SweepError(
                f"--out {store}: another sweep is writing into it (the lock {lock} is held by pid {pid} on host {host}); "
                f"wait for it to finish, or remove {lock} if that process is gone"
            ) from None
        except OSError as exc:
            raise SweepError(f"--out {store}: cannot create the lock file {lock} ({exc.strerror or exc})") from None
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(me)
        break
    else:  # pragma: no cover - a lock broken and retaken three times
        raise SweepError(f"--out {store}: cannot take the lock {lock} (other sweeps keep taking it)")
    try:
        yield lock
    finally:
        with contextlib.suppress(OSError):
            if lock.read_text(encoding="utf-8") == me:
                os.unlink(lock)


def _version() -> str:
    from importlib.metadata import PackageNotFoundError, version

    try:
        return version("wmrdyn")
    except PackageNotFoundError:  # pragma: no cover - run from a checkout that is not installed
        return "unknown"


def _attrs(design: SweepDesign) -> dict:
    __version__ = _version()
    return {
        "title": f"wmrdyn sweep of {design.source}", "wmrdyn_version": __version__, "design": design.design,
        "design_hash": design.digest, "design_canonical": design.canonical, "chunk_size": design.chunk_size,
        "n_chunks": design.n_chunks, "save_every": design.save_every, "path_samples": design.path_samples,
        "tracking_error": ("final_tracking_error and rms_tracking_error: the distance of B from the [controller]'s reference point"
                           if design.tracks else "not recorded: the scenario has no [controller] that follows a path"),
    }  # fmt: skip


def _coordinates(design: SweepDesign) -> dict:
    coords = {"sample": np.arange(design.n_samples), **{k: list(v) for k, v in _COMPONENTS.items()}}
    for axis in design.axes:
        values = design.values[axis.key]
        units, components = PER_ROBOT.get(axis.base, (UNITS.get(axis.base), None))
        if axis.index is not None:
            components = None
            units = units.split(", ")[axis.index] if units and ", " in units else units
        attrs = {"units": units} if units else {}
        if values.ndim == 1:
            coords[axis.key] = (("sample",), values if values.dtype != object else values.astype(str), attrs)
        else:
            dim, labels = components
            coords[axis.key] = (("sample", dim), values, attrs)
            if dim not in coords:
                coords[dim] = list(labels) if labels is not None else list(range(values.shape[1]))
    return coords


def _zarr_format() -> dict:
    import zarr

    return {"zarr_format": 2} if int(zarr.__version__.split(".")[0]) >= 3 else {}


def create_store(path: Path, design: SweepDesign, time=None) -> None:
    """Make the empty store of ``design`` at ``path`` (absent): whole, or nothing at all.

    Parameters
    ----------
    path : Path
        The store's folder, which must not exist.
    design : SweepDesign
        The sweep.
    time : ndarray, optional
        The saved times [s] of the trajectories (with ``save_every``).
    """
    import dask.array as da
    import xarray as xr

    n, C = design.n_samples, design.chunk_size
    nan = lambda *shape: da.full(shape, np.nan, chunks=(C,) + shape[1:], dtype=np.float64)  # noqa: E731
    variables = {
        "final_pose": (("sample", "pose_component"), nan(n, 3)),
        "final_velocity": (("sample", "velocity_component"), nan(n, 3)),
        "final_kinetic_energy": (("sample",), nan(n)),
    }
    if design.path_samples or design.save_every:
        variables["path_length"] = (("sample",), nan(n))
    if design.tracks:
        variables["final_tracking_error"] = (("sample",), nan(n))
        if design.path_samples or design.save_every:
            variables["rms_tracking_error"] = (("sample",), nan(n))
    coords = _coordinates(design)
    if design.save_every:
        K = len(time)
        variables["pose"] = (("sample", "time", "pose_component"), nan(n, K, 3))
        variables["velocity"] = (("sample", "time", "velocity_component"), nan(n, K, 3))
        coords["time"] = (("time",), np.asarray(time, dtype=float), {"units": "s"})
    data_vars = {}
    for name, (dims, arr) in variables.items():
        units, long_name = RESULT_UNITS[name]
        data_vars[name] = (dims, arr, {"units": units, "long_name": long_name})
    data_vars["done"] = (("chunk",), np.zeros(design.n_chunks, dtype=np.int8),
                         {"long_name": "1 once the chunk's samples are written", "chunk_size": C})  # fmt: skip
    ds = xr.Dataset(data_vars, coords=coords, attrs=_attrs(design))
    encoding = {name: {"chunks": (C,) + ds[name].shape[1:]} for name in variables}
    encoding["done"] = {"chunks": (1,)}
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ds.to_zarr(tmp, mode="w-", compute=False, encoding=encoding, consolidated=True, **_zarr_format())
        os.rename(tmp, path)
    except BaseException:
        shutil.rmtree(tmp, ignore_errors=True)
        raise


def _difference(old: str, new: str) -> str:
    """What changed between two canonical designs, in the file's words."""
    try:
        a, b = json.loads(old), json.loads(new)
    except (TypeError, ValueError):
        return "its design is unreadable"
    for table in sorted(set(a.get("scenario", {})) | set(b.get("scenario", {}))):
        x, y = a.get("scenario", {}).get(table), b.get("scenario", {}).get(table)
        if x != y:
            if isinstance(x, dict) and isinstance(y, dict):
                key = next(k for k in sorted(set(x) | set(y)) if x.get(k) != y.get(k))
                return f"[{table}] {key} was {json.dumps(x.get(key))}, is now {json.dumps(y.get(key))}"
            return f"[{table}] changed"
    sa, sb = dict((k, v) for k, v in a.get("sweep", [])), dict((k, v) for k, v in b.get("sweep", []))
    for key in list(sa) + [k for k in sb if k not in sa]:
        if sa.get(key) != sb.get(key):
            return f'[sweep] "{key}" was {json.dumps(sa.get(key))}, is now {json.dumps(sb.get(key))}'
    if list(sa) != list(sb):
        return "[sweep] the order of the swept keys changed (it orders the samples)"
    for key in sorted(set(a.get("settings", {})) | set(b.get("settings", {}))):
        if a["settings"].get(key) != b["settings"].get(key):
            return f"[sweep] {key} was {json.dumps(a['settings'].get(key))}, is now {json.dumps(b['settings'].get(key))}"
    return "its design differs"


def open_store(path: Path, design: SweepDesign) -> np.ndarray:
    """The ``done`` flags of the existing store at ``path``, once it is checked to be ``design``'s.

    Parameters
    ----------
    path : Path
        An existing store.
    design : SweepDesign
        The sweep that resumes into it.

    Raises
    ------
    SweepError
        If ``path`` is not a wmrdyn sweep store, or was made by another design (saying what changed).
    """
    import zarr

    try:
        group = zarr.open_group(str(path), mode="r")
        attrs = dict(group.attrs)
    except Exception:
        raise SweepError(f"--out {path}: exists and is not a wmrdyn sweep store (use another --out, or remove it)") from None
    if "design_hash" not in attrs or "done" not in group:
        raise SweepError(f"--out {path}: exists and is not a wmrdyn sweep store (use another --out, or remove it)")
    if attrs["design_hash"] != design.digest:
        why = _difference(attrs.get("design_canonical"), design.canonical)
        raise SweepError(
            f"--out {path}: holds the results of another sweep ({why}); refusing to resume into it: "
            f"use another --out, or remove the store to start again"
        )
    return np.asarray(group["done"][:]) == 1
