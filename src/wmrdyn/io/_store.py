"""A sweep's results store (Zarr): its layout, made whole or not at all, its lock, and the check that
a store belongs to the design that resumes into it.

Layout (an xarray Dataset, ``xarray.open_zarr(path)``): dimension ``sample``; ``final_pose`` (sample,
pose_component) [m, m, rad], ``final_velocity`` (sample, velocity_component) [m/s, m/s, rad/s],
``final_kinetic_energy`` (sample) [J], ``path_length`` (sample) [m] (where path_samples > 0), where the
scenario's [controller] follows a path ``final_tracking_error`` and ``rms_tracking_error`` (sample) [m], and with
``save_every`` ``pose`` and ``velocity`` (sample, time, ...) with the coordinate ``time`` [s]; every
swept key a coordinate along ``sample`` under its own name; ``done`` (chunk): 1 once a chunk's data is
written, and ``checksum`` (chunk): the BLAKE2b-64 of the stored bytes of the chunk's files, written just
before its done flag. Zarr chunks along ``sample`` are the sweep's chunks, so that each chunk is written
by one task into files of its own. The store is made in a temporary folder beside the target and renamed
onto it once complete; the arrays are made before any data is written, so the store can be read while the
sweep runs (the samples not yet written read as NaN). The files written once, with the store (the
coordinates), have their checksums in the attribute ``static_checksums``.

:func:`inspect_store` checks a store from its stored bytes, without running anything: the metadata against
the consolidated metadata, the coordinates against ``static_checksums``, and each chunk marked done
against its checksum. A chunk whose files are missing, truncated or altered is *damaged*: the sweep
recomputes it. Damaged metadata or coordinates cannot be recomputed chunk by chunk: such a store is refused.
"""

from __future__ import annotations

import contextlib
import hashlib
import json
import os
import secrets
import shutil
import socket
import time as _time
import warnings
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._design import PER_ROBOT, UNITS, SweepDesign, SweepError

__all__ = ["locked", "create_store", "inspect_store", "StoreState", "clear_chunk", "record_chunk", "lock_path", "RESULT_UNITS"]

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


_CHECKSUM = "checksum"
_PER_CHUNK = ("done", _CHECKSUM)  # written by the chunks besides their results


def _hash(data: bytes = b""):
    """A BLAKE2b-64 of the store's checksums (``update`` it, or give the bytes)."""
    return hashlib.blake2b(data, digest_size=8, person=b"wmrdyn-sweep")


def _metadata(path: Path, name: str) -> dict:
    """The ``.zarray`` of the array ``name`` of the store at ``path`` (the store is Zarr format 2)."""
    return json.loads((path / name / ".zarray").read_text(encoding="utf-8"))


def _chunk_file(meta: dict, k: int) -> str:
    """The file name of chunk ``k`` along the first axis of an array of metadata ``meta`` (one chunk along
    the others)."""
    return (meta.get("dimension_separator") or ".").join([str(k)] + ["0"] * (len(meta["shape"]) - 1))


def _results_in(path: Path) -> list[str]:
    """The result variables of the store at ``path``, in a fixed order (the order their bytes are hashed in)."""
    return sorted(name for name in RESULT_UNITS if (path / name / ".zarray").is_file())


def _result_metas(path: Path) -> dict:
    """name -> ``.zarray`` of each result variable of the store at ``path`` (what :func:`chunk_digest` takes)."""
    return {name: _metadata(path, name) for name in _results_in(path)}


def chunk_digest(path: Path, k: int, metas: dict) -> tuple[int | None, str | None, int]:
    """The checksum of chunk ``k``'s stored files: (BLAKE2b-64 as an integer or None, what is missing or
    None, the bytes read).

    Parameters
    ----------
    path : Path
        The store.
    k : int
        The chunk.
    metas : dict
        name -> ``.zarray`` of each result variable (the files hashed, in sorted order).
    """
    h = _hash()
    read = 0
    for name in sorted(metas):
        key = f"{name}/{_chunk_file(metas[name], k)}"
        try:
            data = (path / key).read_bytes()
        except FileNotFoundError:
            return None, f"{key} missing", read
        except OSError as exc:
            return None, f"{key} unreadable ({exc.strerror or exc})", read
        read += len(data)
        h.update(name.encode() + b"\0" + len(data).to_bytes(8, "little"))
        h.update(data)
    return int.from_bytes(h.digest(), "little"), None, read


def clear_chunk(store: str, k: int) -> None:
    """Remove chunk ``k``'s result files, before it is written (again): Zarr reads a chunk file that a
    write covers only in part (the last chunk, past the samples' end), and one left damaged, truncated by
    a killed worker or altered on disk, could not be read.

    Parameters
    ----------
    store : str
        The store's folder.
    k : int
        The chunk.
    """
    path = Path(store)
    for name, meta in _result_metas(path).items():
        with contextlib.suppress(FileNotFoundError):
            os.unlink(path / name / _chunk_file(meta, k))


def record_chunk(store: str, group, k: int) -> None:
    """Record chunk ``k`` written: its checksum (of the files just written), then its done flag, last.

    Parameters
    ----------
    store : str
        The store's folder.
    group : zarr.Group
        The store, open for writing.
    k : int
        The chunk, whose results are all written.
    """
    path = Path(store)
    if _CHECKSUM in group:  # a store of an earlier wmrdyn has none
        digest, missing, _ = chunk_digest(path, k, _result_metas(path))
        if digest is None:  # pragma: no cover - a file removed under the writer
            raise OSError(f"chunk {k}: {missing} right after it was written")
        group[_CHECKSUM][k] = np.uint64(digest)
    group["done"][k] = 1


def _static_checksums(path: Path) -> dict:
    """relative file -> BLAKE2b-64 (hex) of every chunk file of the arrays written once (the coordinates)."""
    out = {}
    for meta in sorted(path.glob("*/.zarray")):
        name = meta.parent.name
        if name in RESULT_UNITS or name in _PER_CHUNK:
            continue
        for f in sorted(meta.parent.iterdir()):
            if not f.name.startswith("."):
                out[f"{name}/{f.name}"] = _hash(f.read_bytes()).hexdigest()
    return out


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
    data_vars[_CHECKSUM] = (("chunk",), np.zeros(design.n_chunks, dtype=np.uint64),
                            {"long_name": "BLAKE2b-64 of the chunk's stored files (its result variables, by name)"})  # fmt: skip
    ds = xr.Dataset(data_vars, coords=coords, attrs=_attrs(design))
    rows = min(C, n)  # a chunk larger than the sweep would be allocated whole by Zarr on every write
    encoding = {name: {"chunks": (rows,) + ds[name].shape[1:]} for name in variables}
    encoding["done"] = encoding[_CHECKSUM] = {"chunks": (1,)}
    tmp = path.with_name(f".{path.name}.{secrets.token_hex(4)}.tmp")
    try:
        import zarr

        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            ds.to_zarr(tmp, mode="w-", compute=False, encoding=encoding, consolidated=False, **_zarr_format())
            zarr.open_group(str(tmp), mode="r+").attrs["static_checksums"] = _static_checksums(tmp)
            zarr.consolidate_metadata(str(tmp), **_zarr_format())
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


@dataclass
class StoreState:
    """What :func:`inspect_store` found in a store.

    Attributes
    ----------
    attrs : dict
        The store's attributes (the design: ``design_hash``, ``n_chunks``, ``chunk_size``, ...).
    done : ndarray of bool
        Per chunk: marked done and its files sound (the chunks a resume skips).
    damaged : dict
        chunk -> what is wrong with it (a file missing, a checksum that differs, an unreadable flag): the
        chunks marked done whose stored bytes are not what was written; a resume recomputes them.
    checked : bool
        Whether the chunks have checksums (a store of an earlier wmrdyn has none: its chunks are decoded).
    bytes_read : int
        The bytes read to check them.
    seconds : float
        The time the check took [s].
    """

    attrs: dict
    done: np.ndarray
    damaged: dict = field(default_factory=dict)
    checked: bool = True
    bytes_read: int = 0
    seconds: float = 0.0


def _unrepairable(label: str, path: Path, what: str) -> SweepError:
    return SweepError(f"{label} {path}: {what}, which a rerun cannot recompute chunk by chunk: remove the store and run the sweep again")


def _flags(group, name: str, n: int, dtype) -> tuple[np.ndarray, set]:
    """The per-chunk array ``name`` read whole, or chunk by chunk where a chunk cannot be decoded."""
    try:
        values = np.asarray(group[name][:])
        if values.shape == (n,):
            return values, set()
    except Exception:  # a damaged chunk file: find which
        pass
    values, bad = np.zeros(n, dtype=dtype), set()
    for k in range(n):
        try:
            values[k] = group[name][k]
        except Exception:
            bad.add(k)
    return values, bad


def _check_metadata(path: Path, label: str) -> None:
    """Every metadata file equal to its entry in the consolidated metadata (``.zmetadata``)."""
    try:
        consolidated = json.loads((path / ".zmetadata").read_text(encoding="utf-8"))["metadata"]
    except (OSError, ValueError, KeyError, TypeError):
        raise _unrepairable(label, path, "its consolidated metadata (.zmetadata) is missing or unreadable") from None
    for key, value in consolidated.items():
        try:
            same = json.loads((path / key).read_text(encoding="utf-8")) == value
        except (OSError, ValueError):
            same = False
        if not same:
            raise _unrepairable(label, path, f"its metadata file {key} is missing, unreadable or altered")


def inspect_store(path: Path, design: SweepDesign | None = None, *, label: str = "--out") -> StoreState:
    """Check the store at ``path`` from its stored bytes, without running anything.

    The metadata must equal the consolidated metadata and the coordinates their checksums (else the store
    cannot be repaired); each chunk marked done is read back and its files' BLAKE2b-64 compared with the
    checksum recorded with its done flag (a store of an earlier wmrdyn, without checksums: its chunks are
    decoded and must be finite). Reading costs the store's size in bytes, hashed at about 1 GB/s.

    Parameters
    ----------
    path : Path
        An existing store.
    design : SweepDesign, optional
        The sweep that resumes into it: the store must be its (same design hash).
    label : str
        The option that named the store, for the messages (``--out`` or ``--verify``).

    Returns
    -------
    StoreState
        The chunks done and sound, and the damaged ones (the chunks marked done whose data is missing,
        truncated or altered, with what is wrong).

    Raises
    ------
    SweepError
        If ``path`` is not a wmrdyn sweep store, was made by another design (saying what changed), or its
        metadata or coordinates are damaged (it cannot be repaired).
    """
    import zarr

    t0 = _time.perf_counter()
    not_store = SweepError(f"{label} {path}: exists and is not a wmrdyn sweep store (use another {label}, or remove it)")
    try:  # a sweep store by its consolidated metadata: its own metadata files are checked before Zarr reads them
        ours = "design_hash" in json.loads((path / ".zmetadata").read_text(encoding="utf-8"))["metadata"][".zattrs"]
    except (OSError, ValueError, KeyError, TypeError):
        ours = False
    if ours:
        _check_metadata(path, label)
    try:
        group = zarr.open_group(str(path), mode="r")
        attrs = dict(group.attrs)
    except Exception:
        raise not_store from None
    if "design_hash" not in attrs or "done" not in group:
        raise not_store
    if design is not None and attrs["design_hash"] != design.digest:
        why = _difference(attrs.get("design_canonical"), design.canonical)
        raise SweepError(
            f"{label} {path}: holds the results of another sweep ({why}); refusing to resume into it: "
            f"use another {label}, or remove the store to start again"
        )
    checked = _CHECKSUM in group
    if not ours:  # checked above where the consolidated metadata names a sweep store
        _check_metadata(path, label)
    if checked:
        for key, digest in attrs.get("static_checksums", {}).items():
            try:
                data = (path / key).read_bytes()
            except OSError:
                raise _unrepairable(label, path, f"its coordinate file {key} is missing or unreadable") from None
            if _hash(data).hexdigest() != digest:
                raise _unrepairable(label, path, f"its coordinate file {key} is altered (its checksum differs)")
    n = int(group["done"].shape[0])
    try:
        metas = _result_metas(path)
    except (OSError, ValueError):
        raise _unrepairable(label, path, "the metadata of its result variables is unreadable") from None
    flags, unreadable = _flags(group, "done", n, np.int8)
    damaged = {k: "its done flag is unreadable" for k in sorted(unreadable)}
    damaged.update({int(k): f"its done flag reads {int(flags[k])}" for k in np.flatnonzero((flags != 0) & (flags != 1))})
    done = flags == 1
    read = 0
    if checked:
        sums, bad_sums = _flags(group, _CHECKSUM, n, np.uint64)
        for k in np.flatnonzero(done).tolist():
            if k in bad_sums:
                damaged[k] = "its checksum is unreadable"
                continue
            digest, missing, nbytes = chunk_digest(path, k, metas)
            read += nbytes
            if digest is None:
                damaged[k] = missing
            elif digest != int(sums[k]):
                damaged[k] = "its stored bytes differ from those written (checksum differs: altered or truncated)"
    else:
        rows = int(attrs.get("chunk_size", 1))
        for k in np.flatnonzero(done).tolist():
            for name in metas:
                try:
                    values = np.asarray(group[name][k * rows : (k + 1) * rows])
                except Exception:
                    damaged[k] = f"{name} cannot be decoded"
                    break
                read += values.nbytes
                if not np.all(np.isfinite(values)):
                    damaged[k] = f"{name} holds samples not written"
                    break
    for k in damaged:
        done[k] = False
    return StoreState(attrs=attrs, done=done, damaged=dict(sorted(damaged.items())), checked=checked, bytes_read=read,
                      seconds=_time.perf_counter() - t0)  # fmt: skip
