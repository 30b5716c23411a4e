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

``python -c "import wmrdyn.engine._compile as c; c.compile_now()"`` compiles every kernel into the cache
and waits for it (what the background process runs, one kernel at a time).
"""

from __future__ import annotations

import contextlib
import hashlib
import os
import subprocess
import sys
import tempfile
import time
from dataclasses import dataclass
from importlib import import_module
from pathlib import Path

__all__ = ["KernelCost", "is_compiled", "pick_backend", "compile_in_background", "compile_now", "KERNELS"]

# a job whose NumPy twin would take at most this long runs there while its kernel is not compiled
SMALL_JOB_SECONDS = 3.0
_LOCK_STALE_SECONDS = 600.0
_announced: set[str] = set()
_spawned: set[str] = set()

KERNELS = ("wmrdyn.engine.kernels", "wmrdyn.engine.wheeled_kernels")
"""The modules whose ``advance_numba`` is a cached compiled kernel with a ``warm_up()`` function."""


@dataclass(frozen=True)
class KernelCost:
    """What a kernel costs on a two-core machine, for choosing where a job runs.

    Attributes
    ----------
    compile_seconds : float
        Numba's compile time of the kernel [s] (once per machine).
    numpy_step_seconds : float
        Time per step of the NumPy twin that does not depend on the number of robots [s].
    numpy_robot_step_seconds : float
        Further time per step and robot of the NumPy twin [s].
    """

    compile_seconds: float
    numpy_step_seconds: float
    numpy_robot_step_seconds: float

    def numpy_seconds(self, n_steps: int, n_robots: int) -> float:
        """Estimated wall time [s] of ``n_steps`` steps of ``n_robots`` robots on the NumPy twin."""
        return n_steps * (self.numpy_step_seconds + n_robots * self.numpy_robot_step_seconds)


def is_compiled(dispatcher, args) -> bool:
    """Whether the Numba ``dispatcher`` has a compiled version for ``args``, in memory or in its disk cache.

    Numba's cache index is read the way Numba reads it (keyed by signature, machine and bytecode; an
    index older than the source file counts as empty). Where that cannot be read (another Numba
    version), the answer is True, so that the job simply runs compiled as it always did.
    """
    try:
        sig = tuple(dispatcher.typeof_pyval(a) for a in args)
        if any(tuple(k) == sig for k in dispatcher.overloads):
            return True
        cache = dispatcher._cache
        key = cache._index_key(sig, dispatcher.targetctx.codegen())
        return key in cache._cache_file._load_index()
    except Exception:  # private Numba API: never let a change there break a simulation
        return True


def pick_backend(kernels, args, *, n_steps: int, n_robots: int, progress) -> str:
    """``"numba"`` or ``"numpy"`` for a job of backend ``"auto"`` on the module ``kernels``.

    Parameters
    ----------
    kernels : module
        A kernel module with ``advance_numba``, ``COST`` (a :class:`KernelCost`) and ``warm_up()``.
    args : tuple
        The arguments the job will pass to ``advance_numba`` (only their types matter).
    n_steps, n_robots : int
        The job's size.
    progress : bool or None
        The job's progress setting; False also silences the compile notice.
    """
    if not kernels.HAVE_NUMBA:
        return "numpy"
    if is_compiled(kernels.advance_numba, args):
        return "numba"
    cost = kernels.COST
    if cost.numpy_seconds(n_steps, n_robots) <= SMALL_JOB_SECONDS:
        compile_in_background(kernels.__name__)
        return "numpy"
    if progress is not False and kernels.__name__ not in _announced:
        _announced.add(kernels.__name__)
        print(f"wmrdyn: compiling the kernels, once per machine, about {cost.compile_seconds:.0f} s", file=sys.stderr, flush=True)
    return "numba"


def _lock_path(module: str) -> Path:
    source = import_module(module).__file__
    stamp = f"{source}:{os.stat(source).st_mtime_ns}:{sys.version_info[:2]}"
    return Path(tempfile.gettempdir()) / f"wmrdyn-compile-{hashlib.sha256(stamp.encode()).hexdigest()[:16]}.lock"


def compile_in_background(module: str) -> bool:
    """Start a detached process that compiles ``module``'s kernel into Numba's cache.

    At most one such process runs per kernel on the machine (a lock file in the temporary folder),
    and each process starts at most one per kernel. Returns whether one was started.
    """
    if module in _spawned or os.environ.get("WMRDYN_BACKGROUND_COMPILE", "1").strip().lower() in ("0", "false", "no"):
        return False
    _spawned.add(module)
    lock = _lock_path(module)
    with contextlib.suppress(FileNotFoundError):
        if time.time() - lock.stat().st_mtime > _LOCK_STALE_SECONDS:
            lock.unlink()
    try:
        fd = os.open(lock, os.O_CREAT | os.O_EXCL | os.O_WRONLY, 0o644)
    except OSError:  # another process is compiling it, or the folder is not writable
        return False
    os.close(fd)
    env = dict(os.environ, WMRDYN_COMPILE_LOCK=str(lock))
    try:
        subprocess.Popen(
            [sys.executable, "-c", _COMMAND, module],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            start_new_session=True, env=env, close_fds=True,
        )  # fmt: skip
    except OSError:
        with contextlib.suppress(OSError):
            lock.unlink()
        return False
    return True


def compile_now(modules=KERNELS) -> dict[str, float]:
    """Compile the kernels of ``modules`` into Numba's cache (loading them if already there).

    Returns the seconds each took.
    """
    times = {}
    for module in modules:
        start = time.perf_counter()
        import_module(module).warm_up()
        times[module] = time.perf_counter() - start
    return times


_COMMAND = "import sys; from wmrdyn.engine._compile import _main; sys.exit(_main(sys.argv[1:]))"


def _main(argv: list[str]) -> int:
    lock = os.environ.get("WMRDYN_COMPILE_LOCK")
    try:
        for module, seconds in compile_now(argv or KERNELS).items():
            if not lock:
                print(f"{module}: {seconds:.1f} s")
    finally:
        if lock:
            with contextlib.suppress(OSError):
                os.unlink(lock)
    return 0
