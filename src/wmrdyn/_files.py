"""Writing files so that a failure never leaves a half-written one behind.

:func:`atomic_paths` commits several files together: each is written to a temporary file beside it,
and only when every writer has finished are they renamed onto their targets, all of them, or, if
that fails, none (the targets that were already replaced get their old content back). Whatever goes
wrong, an exception, a ``KeyboardInterrupt`` or a signal turned into one, the temporary files are
removed. :func:`atomic_path` is the one-file case, which every writer of the package uses.

The temporary files are created with mode ``0o666`` less the umask, as ``open()`` would create the
file, so the files written get the usual permissions (``0o644`` under ``umask 022``), not the
private ``0o600`` of :func:`tempfile.mkstemp`.

Writers do not nest temporary files: a writer called with a path that an enclosing
:func:`atomic_paths` block handed out writes straight into it (the block commits it).
"""

from __future__ import annotations

import contextlib
import os
import secrets
import signal
import threading
from pathlib import Path

__all__ = ["atomic_path", "atomic_paths", "remove_temporaries"]

_MODE = 0o666  # less the umask, like open(path, "w")
_ATTEMPTS = 100

# the temporary paths handed out by open atomic_paths blocks: a writer given one writes into it directly
_active: set[str] = set()
_lock = threading.Lock()


_DEFERRED = tuple(getattr(signal, name) for name in ("SIGINT", "SIGTERM", "SIGHUP") if hasattr(signal, name))


# the main thread's open _signals_deferred blocks, and the signals that a handler deferred meanwhile
_deferral: dict = {"depth": 0, "pending": []}


def deferred_signal(signum: int) -> bool:
    """For a Python signal handler (which runs in the main thread): True while a deferring block runs
    there, with ``signum`` noted, to be raised again when the block ends (the handler then returns
    without acting); False otherwise."""
    if _deferral["depth"]:
        _deferral["pending"].append(signum)
        return True
    return False


@contextlib.contextmanager
def _signals_deferred():
    """Hold SIGINT, SIGTERM and SIGHUP back for a few system calls (creating a temporary file and
    noting it, renaming the files), so that an interrupt comes before or after them, not between.

    Blocking them in the main thread (``pthread_sigmask``) is not enough where the process has other
    threads (a kernel's thread pool, a progress bar): the kernel delivers a process's signal to a thread
    that does not block it, and Python then runs the handler in the main thread at its next bytecode,
    inside the block. So the handlers ask :func:`deferred_signal` too, and a signal they deferred is
    raised again here, once the block's calls are done."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    masked = hasattr(signal, "pthread_sigmask")
    old = signal.pthread_sigmask(signal.SIG_BLOCK, _DEFERRED) if masked else None
    _deferral["depth"] += 1
    try:
        yield
    finally:
        _deferral["depth"] -= 1
        if masked:
            signal.pthread_sigmask(signal.SIG_SETMASK, old)
        if not _deferral["depth"] and _deferral["pending"]:
            signum = _deferral["pending"][0]
            _deferral["pending"].clear()
            signal.raise_signal(signum)  # its handler runs now, after the block's calls


def _key(path: Path) -> str:
    return os.path.abspath(path)


def _create_temp(path: Path, suffix: str) -> Path:
    """Create an empty file ``.NAME.XXXXXXXX SUFFIX`` beside ``path`` (mode 0o666 less the umask)."""
    folder = path.parent
    for _ in range(_ATTEMPTS):
        tmp = folder / f".{path.name}.{secrets.token_hex(4)}{suffix}"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | getattr(os, "O_CLOEXEC", 0), _MODE)
        except FileExistsError:
            continue
        except OSError as exc:  # name the file the user asked for, not the temporary one
            raise type(exc)(exc.errno, exc.strerror, str(path)) from None
        os.close(fd)
        return tmp
    raise FileExistsError(f"{path}: cannot create a temporary file beside it ({_ATTEMPTS} names taken)")


def _remove(paths) -> None:
    for tmp in paths:
        with contextlib.suppress(OSError):
            os.unlink(tmp)


def remove_temporaries() -> None:
    """Remove the temporary file of every open :func:`atomic_paths` block, for a process that ends at
    once (``os._exit``), where the blocks' own cleanup does not run. The targets are left as they are:
    a block's renames run with the signals held back, so none is half done."""
    _remove(list(_active))


def _commit(pairs) -> None:
    """Rename every temporary file onto its target, or, if one rename fails, undo the ones done."""
    backups, done = {}, []
    try:
        for tmp, path in pairs:
            if path.is_dir():
                raise IsADirectoryError(21, "Is a directory", str(path))
        for tmp, path in pairs:
            if os.path.lexists(path):  # keep the old content by a hard link, to put it back on failure
                backup = path.parent / f".{path.name}.{secrets.token_hex(4)}.old"
                try:
                    os.link(path, backup, follow_symlinks=False)
                    backups[path] = backup
                except OSError:
                    pass  # no hard links here (or a race): that target cannot be restored
        for tmp, path in pairs:
            os.replace(tmp, path)
            done.append(path)
    except BaseException:
        for path in reversed(done):
            with contextlib.suppress(OSError):
                if path in backups:
                    os.replace(backups.pop(path), path)
                else:
                    os.unlink(path)
        raise
    finally:
        _remove(backups.values())


@contextlib.contextmanager
def atomic_paths(*paths, suffixes=None):
    """Yield temporary paths beside ``paths``; on success they replace ``paths``, all together.

    Parameters
    ----------
    *paths : str or Path
        The files to write. None of them may be an existing folder (checked before anything is
        written, and again at the commit).
    suffixes : sequence of str, optional
        The temporary files' suffixes, one per path (default: each path's own), so that writers
        that look at the extension (Matplotlib, NumPy) see the right one.

    Yields
    ------
    list of Path
        The temporary files, created empty, in the order of ``paths``. Write each one completely;
        when the block ends without an exception they are renamed onto their targets. If the block
        raises (``KeyboardInterrupt`` included) or a rename fails, every temporary file is removed,
        the targets already replaced get their old content back, and the exception propagates.
    """
    targets = [Path(p) for p in paths]
    if suffixes is None:
        suffixes = [p.suffix for p in targets]
    if len(suffixes) != len(targets):
        raise ValueError(f"suffixes: expected one per path ({len(targets)}), got {len(suffixes)}")
    if len({_key(p) for p in targets}) != len(targets):
        raise ValueError(f"paths: expected different files, got {[str(p) for p in targets]}")
    with _lock:
        nested = [_key(p) in _active for p in targets]
    if all(nested):  # inside an enclosing block that handed out these paths: write into them
        yield targets
        return
    if any(nested):
        raise ValueError("paths: some, not all, are temporary files of an enclosing atomic_paths block")
    for p in targets:
        if p.is_dir():
            raise IsADirectoryError(21, "Is a directory", str(p))
    temps: list[Path] = []
    keys: list[str] = []
    try:
        for p, suffix in zip(targets, suffixes):
            with _signals_deferred():
                temps.append(_create_temp(p, suffix))
                keys.append(_key(temps[-1]))
                with _lock:
                    _active.add(keys[-1])
        yield list(temps)
        with _signals_deferred():
            _commit(list(zip(temps, targets)))
    except BaseException:
        _remove(temps)
        raise
    finally:
        with _lock:
            _active.difference_update(keys)


@contextlib.contextmanager
def atomic_path(path, suffix: str | None = None):
    """Yield a temporary path beside ``path``; on success it replaces ``path``, on error it is removed.

    Parameters
    ----------
    path : str or Path
        The file to write.
    suffix : str, optional
        The temporary file's suffix (default: ``path``'s own), so that writers that look at the
        extension (Matplotlib, NumPy) see the right one.

    Yields
    ------
    Path
        The temporary file (or ``path`` itself where an enclosing :func:`atomic_paths` block handed
        ``path`` out: that block commits it).
    """
    with atomic_paths(path, suffixes=None if suffix is None else [suffix]) as (tmp,):
        yield tmp
