"""Parameter sweeps: a scenario run over a design of samples, chunk by chunk on a Dask cluster, into Zarr.

:func:`sweep` reads a sweep file (a scenario plus a ``[sweep]`` table, :func:`load_sweep`), splits its
samples into chunks of ``chunk_size`` robots and runs each chunk as one
:func:`~wmrdyn.simulate_batch` (one per group of samples it holds, see :mod:`wmrdyn.io._design`) in the
compiled kernels, as a task of a ``dask.distributed`` cluster: a ``LocalCluster`` of worker processes of
one thread each, or a running scheduler. Each task writes its chunk's region of the Zarr store (the
workers write: the results never travel through the client, and the regions are the Zarr chunks,
so no two tasks write one file), then the checksum of the files it wrote and its ``done`` flag. A chunk
retried after a worker died writes the same bits again. A sweep started again with the same file checks
the chunks marked done against their checksums (the stored bytes, not a recomputation), skips the sound
ones and recomputes the damaged ones (:attr:`SweepRun.repaired`); :func:`verify_store` checks a store
without running anything.

The file format, the results' layout and the measured throughput: ``docs/sweeps.md``. Dask, xarray
and Zarr are imported inside the functions (``pip install 'wmrdyn[sweep]'``), never by
``import wmrdyn``.
"""

from __future__ import annotations

import logging
import os
import sys
import threading
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from ._design import SweepDesign, SweepError, parse_sweep
from ._store import StoreState, clear_chunk, create_store, inspect_store, locked, record_chunk
from .scenario import ScenarioError, parse_scenario, read_toml

__all__ = ["sweep", "verify_store", "load_sweep", "parse_sweep", "SweepDesign", "SweepError", "SweepRun", "StoreState", "run_chunk"]


@dataclass(frozen=True)
class SweepRun:
    """What :func:`sweep` did.

    Attributes
    ----------
    store : Path
        The Zarr store.
    n_samples, n_chunks : int
        The design's samples and chunks.
    skipped : int
        The chunks already in the store (marked done, their checksums sound), not run again.
    repaired : tuple of int
        The chunks marked done whose stored files were missing, truncated or altered, recomputed.
    damage : dict
        chunk -> what was wrong with it, for each repaired chunk.
    """

    store: Path
    n_samples: int
    n_chunks: int
    skipped: int
    repaired: tuple = ()
    damage: dict = field(default_factory=dict)


def load_sweep(path) -> SweepDesign:
    """Read and validate a sweep file (TOML: a scenario plus a ``[sweep]`` table).

    Parameters
    ----------
    path : str or Path
        The file: a regular file of at most 16 MiB of UTF-8 text.

    Raises
    ------
    SweepError
        If the file cannot be read, is not TOML, or is not a valid sweep; the message starts with the
        file's name and names the key and value at fault.
    """
    path = Path(path)
    try:
        data = read_toml(path)
    except ScenarioError as exc:
        raise SweepError(str(exc)) from None
    try:
        return parse_sweep(data, source=str(path))
    except ScenarioError as exc:
        raise SweepError(f"{path}: {exc}") from None


def _backend() -> str:
    from ..engine.protocol import HAVE_NUMBA

    return "numba" if HAVE_NUMBA else "numpy"


def _design_of(source) -> SweepDesign:
    """The design of ``source``: a design as it is, a dict parsed, else a sweep file read."""
    return source if isinstance(source, SweepDesign) else (parse_sweep(source) if isinstance(source, dict) else load_sweep(source))


def _results(traj, controller=None) -> dict:
    """The summaries of a batch: final pose and velocity, final kinetic energy, path length of B and,
    under a controller that follows a path, B's distance from its reference point (final, and RMS
    over the saved samples)."""
    out = {
        "final_pose": traj.pose[:, -1], "final_velocity": traj.velocity[:, -1],
        "final_kinetic_energy": traj.kinetic_energy[:, -1],
    }  # fmt: skip
    if traj.pose.shape[1] > 1:
        step = np.diff(traj.pose[:, :, :2], axis=1)
        out["path_length"] = np.sum(np.hypot(step[..., 0], step[..., 1]), axis=1)
    error = getattr(controller, "tracking_error", None)
    if error is not None:
        e = error(traj.t, traj.pose)
        out["final_tracking_error"] = e[:, -1]
        if e.shape[1] > 1:
            out["rms_tracking_error"] = np.sqrt(np.mean(e * e, axis=1))
    return out


def run_chunk(design: SweepDesign, k: int, store: str | None = None, *, backend: str | None = None) -> dict:
    """Run chunk ``k`` of ``design`` (one ``simulate_batch`` per group it holds), and write it into ``store``.

    The task of a sweep: the chunk's data is written first, then the checksum of the files written, its
    ``done`` flag last, so that a chunk cut short (a worker killed, an interrupt) is run again, whole.

    Parameters
    ----------
    design : SweepDesign
        The sweep.
    k : int
        The chunk, 0 <= k < ``design.n_chunks``.
    store : str, optional
        The Zarr store to write into; None: return the results only.
    backend : {"numba", "numpy"}, optional
        Where the steps run (default: the compiled kernels where Numba is installed).

    Returns
    -------
    dict
        name -> array of the chunk's samples: ``final_pose`` (n, 3) [m, m, rad], ``final_velocity``
        (n, 3) [m/s, m/s, rad/s], ``final_kinetic_energy`` (n,) [J], ``path_length`` (n,) [m] and,
        with ``save_every``, ``pose`` and ``velocity`` (n, K, 3); empty when written to ``store``.
    """
    from ..engine.simulate import simulate_batch

    start, stop = design.chunk(k)
    parts = []
    for g, a, b in design.segments(start, stop):
        model, kwargs = design.batch(g, a, b, threads=1, progress=False, backend=backend or _backend())
        with np.errstate(all="ignore"):
            traj = simulate_batch(model, **kwargs)
        res = _results(traj, next((v for v in kwargs.values() if hasattr(v, "as_compiled")), None))
        if design.save_every:
            res["pose"], res["velocity"] = traj.pose, traj.velocity
        parts.append(res)
    results = {name: np.concatenate([p[name] for p in parts]) for name in parts[0]}
    if store is None:
        return results
    import zarr

    group = zarr.open_group(store, mode="r+")
    clear_chunk(store, k)  # what a killed worker or a damaged disk left is not read back
    for name, values in results.items():
        group[name][start:stop] = values
    record_chunk(store, group, k)  # its checksum, then its done flag: the record that the chunk's data is all there
    return {}


def _close(client, cluster) -> None:
    for thing in (client, cluster):
        if thing is not None:
            try:
                thing.close()
            except Exception:  # pragma: no cover - a cluster that is already gone
                pass


def _time(design: SweepDesign) -> np.ndarray | None:
    if not design.save_every:
        return None
    from ..engine.simulate import time_grid

    sim = design.groups[0].data["simulation"]
    t = time_grid(float(sim["duration"]), float(sim["dt"]))
    n = len(t) - 1
    index = np.arange(0, n + 1, min(design.save_every, n))
    return t[index if index[-1] == n else np.append(index, n)]


def _warm(design: SweepDesign, backend: str) -> None:
    """Compile (or load from Numba's disk cache) each group's kernel once here, on one robot and one
    step, so that the workers find it compiled. A closed loop's kernel is compiled in each process
    that runs it (it is not cached on disk): its first step is tried on the NumPy twin."""
    if backend != "numba":
        return
    from ..engine.simulate import simulate_batch

    for g, G in enumerate(design.groups):
        closed = parse_scenario(G.data, source=design.source).controller is not None
        model, kwargs = design.batch(g, G.start, G.start + 1, progress=False, backend="numpy" if closed else backend)
        kwargs.update(duration=float(G.data["simulation"]["dt"]), save_every=0)
        with np.errstate(all="ignore"):
            simulate_batch(model, **kwargs)


def sweep(source, out, *, scheduler: str | None = None, workers: int | None = None, client=None, progress: bool = False,
          on_chunk=None, backend: str | None = None) -> SweepRun:  # fmt: skip
    """Run a sweep into a Zarr store, chunk by chunk on a Dask cluster; resume where a store is partly done.

    Parameters
    ----------
    source : str, Path, dict or SweepDesign
        A sweep file, its content as ``tomllib`` reads it, or a design from :func:`load_sweep`.
    out : str or Path
        The Zarr store (a folder). Made whole, or not at all; if it exists it must hold this sweep's
        results (same design: the chunks done are skipped), else it is refused.
    scheduler : str, optional
        The address of a running Dask scheduler (``tcp://host:8786``); its workers must import this
        wmrdyn and see ``out``.
    workers : int, optional
        The worker processes of the ``LocalCluster`` made when neither ``scheduler`` nor ``client``
        is given, one thread each (default: the number of CPUs).
    client : distributed.Client, optional
        A client to use (and leave open), instead of ``scheduler`` or ``workers``.
    progress : bool
        Show Dask's progress bar (default False).
    on_chunk : callable, optional
        ``on_chunk(k)``, called in this process as each chunk ``k`` is done (an exception from it stops
        the sweep as an interrupt would).
    backend : {"numba", "numpy"}, optional
        Where the chunks run: the compiled kernels (the default where Numba is installed) or their NumPy
        twin, which gives the same numbers without compiling (a small sweep need not wait for a compile).

    Returns
    -------
    SweepRun
        The store, the numbers of samples and chunks, the chunks skipped (already done, their stored
        bytes equal to their checksums) and those repaired (marked done but damaged: recomputed).

    Raises
    ------
    SweepError
        For a bad sweep file, a store of another sweep, a store locked by another sweep (naming its
        host and pid), a store whose metadata or coordinates are damaged (it cannot be repaired) or bad
        options; raised before anything is run or written.
    RuntimeError
        When a chunk fails (e.g. a diverging run): naming the chunk and its samples.
    """
    if sum(x is not None for x in (scheduler, workers, client)) > 1:
        raise SweepError("scheduler, workers, client: give at most one of them")
    if workers is not None and (isinstance(workers, bool) or not isinstance(workers, int) or not 1 <= workers <= 1024):
        raise SweepError(f"workers: expected an integer from 1 to 1024, got {workers!r}")
    design = _design_of(source)
    try:
        import dask  # noqa: F401
        import distributed
        import xarray  # noqa: F401
        import zarr  # noqa: F401
    except ImportError as exc:
        raise SweepError(f"a sweep needs distributed, xarray and zarr ({exc}): pip install 'wmrdyn[sweep]'") from None
    out = Path(out)
    if str(out) == "":
        raise SweepError("--out '': expected a store name, e.g. --out results.zarr")
    if not out.parent.is_dir():
        raise SweepError(f"--out {out}: the folder {out.parent} does not exist")
    if os.path.lexists(out) and not out.is_dir():
        raise SweepError(f"--out {out}: exists and is not a folder (a Zarr store is one)")
    if backend not in (None, "numba", "numpy"):
        raise SweepError(f"backend: expected 'numba' or 'numpy', got {backend!r}")
    if backend == "numba" and _backend() != "numba":
        raise SweepError("backend 'numba': Numba is not installed (or WMRDYN_DISABLE_NUMBA=1); give backend='numpy'")
    backend = backend or _backend()
    damage = {}
    with locked(out):
        if os.path.lexists(out):
            state = inspect_store(out, design)
            done, damage = state.done, state.damaged
            if damage:  # no longer marked done, so that a reader (or an interrupted repair) sees them as not written
                import zarr

                flags = zarr.open_group(str(out), mode="r+")["done"]
                for k in damage:
                    flags[k] = 0
            if not done.all():
                _warm(design, backend)
        else:
            _warm(design, backend)  # a diverging first step or a compile failure shows before the store is made
            create_store(out, design, _time(design))
            done = np.zeros(design.n_chunks, dtype=bool)
        todo = [k for k in range(design.n_chunks) if not done[k]]
        run = SweepRun(store=out, n_samples=design.n_samples, n_chunks=design.n_chunks, skipped=int(np.sum(done)),
                       repaired=tuple(damage), damage=dict(damage))  # fmt: skip
        if not todo:
            return run
        own_cluster = own_client = None
        try:
            if client is None:
                if scheduler is not None:
                    client = own_client = distributed.Client(scheduler)
                else:
                    # the cluster's processes share this process's multiprocessing resource tracker, which
                    # cleans up after a worker stopped mid-chunk (an interrupt) and would say so on stderr
                    # in a warning: the interrupt's one line is all the user needs
                    quiet = "ignore:resource_tracker:UserWarning"
                    if quiet not in sys.warnoptions:
                        sys.warnoptions.append(quiet)
                    own_cluster = distributed.LocalCluster(
                        n_workers=workers or os.cpu_count() or 1, threads_per_worker=1, processes=True,
                        dashboard_address=None, silence_logs=logging.ERROR,
                    )  # fmt: skip
                    client = own_client = distributed.Client(own_cluster)
            _run(client, design, todo, str(out.resolve()), backend, progress, on_chunk)
        finally:
            _close(own_client, own_cluster)
    return run


def verify_store(store, source=None) -> StoreState:
    """Check a sweep's store without running anything: its metadata, its coordinates and every chunk
    marked done against the checksum recorded with its flag (the stored bytes are read, not recomputed).

    Parameters
    ----------
    store : str or Path
        The Zarr store.
    source : str, Path, dict or SweepDesign, optional
        The sweep file: the store must then hold its results.

    Returns
    -------
    StoreState
        The chunks done and sound (``done``), and the damaged ones (``damaged``: chunk -> what is wrong),
        which running the sweep again recomputes.

    Raises
    ------
    SweepError
        If ``store`` is not a sweep store, holds another sweep's results, or cannot be repaired (its
        metadata or coordinates are damaged).
    """
    design = None
    if source is not None:
        design = _design_of(source)
    try:
        import zarr  # noqa: F401
    except ImportError as exc:
        raise SweepError(f"checking a sweep store needs zarr ({exc}): pip install 'wmrdyn[sweep]'") from None
    store = Path(store)
    if not store.is_dir():
        raise SweepError(f"--verify {store}: {'is not a folder (a Zarr store is one)' if store.exists() else 'no such store'}")
    return inspect_store(store, design, label="--verify")


def _run(client, design: SweepDesign, todo, store: str, backend: str, progress: bool, on_chunk) -> None:
    import distributed

    import secrets

    shared = client.scatter(design, broadcast=True, hash=False)
    run_id = secrets.token_hex(4)  # a new key per run: a resumed sweep on one client never meets its old, cancelled tasks
    futures = {
        client.submit(run_chunk, shared, k, store, backend=backend, key=f"wmrdyn-sweep-{design.digest[:12]}-{run_id}-{k}", pure=False): k
        for k in todo
    }  # fmt: skip
    bar = None
    if progress:
        from distributed.diagnostics.progressbar import TextProgressBar

        bar = threading.Thread(target=_bar, args=(TextProgressBar, list(futures), client), daemon=True)
        bar.start()
    try:
        for future in distributed.as_completed(list(futures)):
            k = futures[future]
            try:
                future.result()
            except (ArithmeticError, ValueError) as exc:
                a, b = design.chunk(k)
                raise RuntimeError(f"chunk {k} (samples {a} to {b - 1}): {' '.join(str(exc).split())}") from None
            if on_chunk is not None:
                on_chunk(k)
    finally:
        client.cancel(list(futures), force=True)
        if bar is not None:
            bar.join(timeout=1.0)
            print(file=sys.stdout, flush=True)


def _bar(cls, futures, client) -> None:
    try:
        cls(futures, scheduler=client.scheduler.address, complete=True)
    except Exception:  # the bar is a display only: a cluster closing under it ends it
        pass
