"""The first run on a machine: whether a compiled kernel is ready, and what to do while it is not.

Numba compiles each kernel once per machine (about 10 s on two cores) and keeps it in its on-disk
cache; later processes load it in a fraction of a second. A job that would wait for that compile
although it is small, such as the built-in scenario (10^4 steps of one robot), runs on the kernels'
NumPy twin instead, which gives the same numbers, while a detached process compiles the kernel into
the cache for the next job (:func:`compile_in_background`). A job too large for the NumPy twin
waits for the compile and says so on stderr, once per process.

``backend="numba"`` or ``"numpy"`` bypass all of this. ``WMRDYN_BACKGROUND_COMPILE=0`` stops the
background compile (small jobs then stay on the NumPy twin until a large job, or an explicit
``backend="numba"``, compiles the kernel).

``python -c "import wmrdyn._precompile as p; p.main([])"`` compiles every built-in model's kernel into the cache
and waits for it (:mod:`wmrdyn._precompile`, which also runs the background compile).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import pickle
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

from .protocol import KernelCost

__all__ = ["KernelCost", "is_compiled", "pick_backend", "compile_in_background", "compile_once"]

# a job whose NumPy twin would take at most this long runs there while its kernel is not compiled
SMALL_JOB_SECONDS = 3.0
_LOCK_STALE_SECONDS = 600.0
_announced: set[str] = set()
_spawned: set[str] = set()


def is_compiled(kernel, args) -> bool:
    """Whether ``kernel`` (a :class:`~wmrdyn.engine.kernel.Kernel`) has a compiled version for ``args``, in
    memory or in its disk cache.

    Numba's cache index is read the way Numba reads it (keyed by signature, machine and bytecode; an
    index older than the source file counts as empty). Where that cannot be read (another Numba
    version), the answer is True, so that the job simply runs compiled as it always did. A yes is
    remembered for the process, keyed by the arguments' kinds (:func:`_kinds`): typing the 16-18
    arguments took about 0.1 ms, twice a call (the backend's choice, then the compile lock), a tenth of
    a 10 000-step run of one rigid body.
    """
    kinds = _kinds(args)
    key = (getattr(kernel, "module_name", None), getattr(getattr(kernel, "dispatcher", None), "__name__", None), kinds)
    if kinds is not None and key in _known:
        return True
    try:
        dispatcher = kernel.dispatcher
        sig = tuple(dispatcher.typeof_pyval(a) for a in kernel.arguments(args))
        if any(tuple(k) == sig for k in dispatcher.overloads):
            found = True
        else:
            cache = dispatcher._cache
            found = cache._index_key(sig, dispatcher.targetctx.codegen()) in cache._cache_file._load_index()
    except Exception:  # private Numba API: never let a change there break a simulation
        return True
    if found and kinds is not None:
        _known.add(key)
    return found


_known: set = set()
"""The (kernel module, function, argument kinds) that :func:`is_compiled` found compiled in this process."""


def _kinds(args) -> tuple | None:
    """What Numba's types of ``args`` are made of, cheaply: an array's dtype, dimensions, layout and
    flags, a number's Python type; None where an argument is anything else (a closed loop's function,
    whose type is its identity), so that such calls are typed every time."""
    out = []
    for a in args:
        if isinstance(a, np.ndarray):
            f = a.flags
            out.append((a.dtype.str, a.ndim, f.c_contiguous, f.f_contiguous, f.writeable, f.aligned))
        elif isinstance(a, (bool, int, float, np.number, np.bool_)):
            out.append(type(a))
        else:
            return None
    return tuple(out)


DEFAULT_COST = KernelCost(compile_seconds=15.0, numpy_step_seconds=3e-4, numpy_robot_step_seconds=2e-6, numpy_one_step_seconds=1e-4)
"""What a model's kernel costs where the model does not say (``Dynamics.options["cost"]``)."""


def pick_backend(dyn, kernel, args, *, n_steps: int, n_robots: int, progress) -> str:
    """``"numba"`` or ``"numpy"`` for a job of backend ``"auto"`` of the model ``dyn``.

    Parameters
    ----------
    dyn : Dynamics
        The model (its ``options["cost"]``, a :class:`KernelCost`, if it has one).
    kernel : Kernel
        The model's compiled kernel (:func:`wmrdyn.engine.kernel.compiled`).
    args : tuple
        The arguments the job will pass to the kernel (only their types matter).
    n_steps, n_robots : int
        The job's size.
    progress : bool or None
        The job's progress setting; False also silences the compile notice.
    """
    if is_compiled(kernel, args):
        return "numba"
    cost = dyn.options.get("cost", DEFAULT_COST)
    if cost.numpy_seconds(n_steps, n_robots) <= SMALL_JOB_SECONDS:
        compile_in_background(kernel, args)
        return "numpy"
    if progress is not False and kernel.module_name not in _announced:
        _announced.add(kernel.module_name)
        print(f"wmrdyn: compiling the kernels of {dyn.name}, once per machine, about {cost.compile_seconds:.0f} s",
              file=sys.stderr, flush=True)  # fmt: skip
    return "numba"


def compile_once(kernel, args) -> None:
    """Compile ``kernel`` (a generated kernel) for the types of ``args`` while no other process compiles it.

    Processes that need the same kernel at the same time (the workers of a test run, of a sweep, of a
    user's pool) take turns on a lock file beside the kernel's module: the first compiles it into
    Numba's disk cache, the others then load it from there instead of compiling it again. The kernel
    is called on one robot for one step (a warm-up: the run itself then takes no lock). Where the lock
    cannot be taken (no ``fcntl``, a read-only folder), each process compiles on its own, as before.
    """
    if is_compiled(kernel, args):
        return
    try:
        import fcntl

        source = Path(sys.modules[kernel.module_name].__file__)
        handle = open(source.with_suffix(".compiling"), "a")
    except (ImportError, OSError, AttributeError, KeyError):
        return
    with handle:
        try:
            fcntl.flock(handle, fcntl.LOCK_EX)
        except OSError:
            return
        try:
            kernel(*_one_robot(args))  # compiles, or loads what the process before us compiled
        finally:
            fcntl.flock(handle, fcntl.LOCK_UN)


def _lock_path(source: str) -> Path:
    stamp = f"{source}:{os.stat(source).st_mtime_ns}:{sys.version_info[:2]}"
    return Path(tempfile.gettempdir()) / f"wmrdyn-compile-{hashlib.sha256(stamp.encode()).hexdigest()[:16]}.lock"


def _one_robot(args) -> tuple:
    """The arguments of a one-step, one-robot call of the same types as ``args``."""
    params, state, comp, nodes, mids, method, n, h, h_last, every, final, out, slot, k0, dt, sums = args[:16]
    # after them, a closed loop's arguments: a controller's parameters (one row is enough), a placeholder
    rest = tuple(a[:1].copy() if isinstance(a, np.ndarray) else a for a in args[16:])
    return (params[:1].copy(), state[:1].copy(), comp[:1].copy(), nodes[:2, :1].copy(), mids[:1, :1].copy(), method, 1,
            h, h, 2, 1, np.empty((1, 2, out.shape[2])), 0, 0, dt, np.zeros(1)) + rest  # fmt: skip


def compile_in_background(kernel, args) -> bool:
    """Start a detached process that compiles ``kernel`` (a generated kernel) into Numba's cache.

    At most one such process runs per kernel on the machine (a lock file in the temporary folder),
    and each process starts at most one per kernel. Returns whether one was started.
    """
    source = sys.modules[kernel.module_name].__file__
    if source in _spawned or os.environ.get("WMRDYN_BACKGROUND_COMPILE", "1").strip().lower() in ("0", "false", "no"):
        return False
    _spawned.add(source)
    lock = _lock_path(source)
    with contextlib.suppress(FileNotFoundError):
        if time.time() - lock.stat().st_mtime > _LOCK_STALE_SECONDS:
            lock.unlink()
    try:
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except OSError:  # another process is compiling it, or the folder is not writable
        return False
    os.close(fd)
    warm = lock.with_suffix(".args")
    try:
        with open(warm, "wb") as f:
            pickle.dump(_one_robot(args), f)
    except OSError:
        with contextlib.suppress(OSError):
            lock.unlink()
        return False
    env = dict(os.environ, WMRDYN_COMPILE_LOCK=str(lock), PYTHONPATH=os.pathsep.join(p for p in sys.path if p))
    try:
        subprocess.Popen(
            [sys.executable, "-c", _COMMAND, source, str(warm)],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True, env=env, close_fds=True,
        )  # fmt: skip
    except OSError:
        with contextlib.suppress(OSError):
            lock.unlink()
        return False
    return True


def _compile_file(source: str, warm: str) -> float:
    """Load the generated kernel ``source`` and call it on the pickled arguments ``warm``."""
    import importlib.util

    start = time.perf_counter()
    if str(Path(source).parent) not in sys.path:  # where the kernel's generated model code lives too
        sys.path.append(str(Path(source).parent))
    name = Path(source).stem
    spec = importlib.util.spec_from_file_location(name, source)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    spec.loader.exec_module(module)
    with open(warm, "rb") as f:
        args = pickle.load(f)
    module.run(*args)
    if hasattr(module, "warm_records"):  # the model's records, which a compiled run evaluates after it
        module.warm_records()
    return time.perf_counter() - start


_COMMAND = "import sys; from wmrdyn._precompile import main; sys.exit(main(sys.argv[1:]))"
"""What the background compile runs: ``python -c _COMMAND KERNEL_FILE ARGS_FILE`` (see :mod:`wmrdyn._precompile`)."""
