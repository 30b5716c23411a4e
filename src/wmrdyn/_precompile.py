"""Compile the built-in models' kernels ahead of time, and the background compile's entry point.

    python -c "import wmrdyn._precompile as p; p.main([])"      # every built-in model's kernel

``main([KERNEL_FILE, ARGS_FILE])`` is what :func:`wmrdyn.engine._compile.compile_in_background` runs in a
detached process; ``main(NAMES)`` compiles the kernels of the named built-in models
(:func:`builtin_models`). This module sits above the models and the engine, so that neither imports the
other to compile.
"""

from __future__ import annotations

import contextlib
import os
import time
from pathlib import Path

from .engine._compile import _compile_file

__all__ = ["builtin_models", "compile_now", "KERNELS", "main"]


def builtin_models() -> dict:
    """The library's models whose kernels :func:`compile_now` compiles: name -> (model, its simulate_batch keywords)."""
    from .model.body import RigidBody
    from .wheeled.drives import CarLike, DifferentialDrive, Mecanum, Omni3

    body = RigidBody(1.0, 1.0, (0.1, 0.0))
    return {
        "rigid body (centroidal)": (RigidBody(1.0, 1.0, (0.1, 0.0)), {}),
        "rigid body (body)": (RigidBody(1.0, 1.0, (0.1, 0.0)), {"coordinates": "body"}),
        "differential drive": (DifferentialDrive(body, 0.07, 0.21), {}),
        "mecanum": (Mecanum(body, 0.07, 0.23, 0.17), {}),
        "omni3": (Omni3(body, 0.07, 0.19), {}),
        "car-like": (CarLike(body, 0.07, 0.55, 0.2), {}),
    }


def compile_now(models=None) -> dict[str, float]:
    """Compile the kernels of the built-in models (or of ``models``, names of :func:`builtin_models`) into
    Numba's cache (loading them if already there). Returns the seconds each took."""
    from .engine.simulate import simulate_batch

    known = builtin_models()
    times = {}
    for name in models or known:
        model, keywords = known[name]
        start = time.perf_counter()
        simulate_batch(model, duration=2e-3, dt=1e-3, backend="numba", progress=False, **keywords)
        times[name] = time.perf_counter() - start
    return times


KERNELS = tuple(("rigid body (centroidal)", "rigid body (body)", "differential drive", "mecanum", "omni3", "car-like"))
"""The built-in models whose kernels ``compile_now()`` compiles."""


def main(argv: list[str]) -> int:
    """The command line of the background compile and of ahead-of-time compiling (see the module)."""
    lock = os.environ.get("WMRDYN_COMPILE_LOCK")
    try:
        if len(argv) == 2 and argv[0].endswith(".py"):
            _compile_file(*argv)
        else:
            for name, seconds in compile_now(argv or None).items():
                if not lock:
                    print(f"{name}: {seconds:.1f} s")
    finally:
        if lock:
            with contextlib.suppress(OSError):
                os.unlink(lock)
                os.unlink(Path(lock).with_suffix(".args"))
    return 0
