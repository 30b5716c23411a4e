"""Submodules that load on first access as attributes of their package (PEP 562): ``wmrdyn.io.scenario``
after ``import wmrdyn``, without the package importing them all up front."""

from __future__ import annotations

import importlib
import importlib.util
import pkgutil


def submodules(package: str, path) -> tuple:
    """``(__getattr__, __dir__)`` for the package named ``package`` whose ``__path__`` is ``path``: an
    attribute that names one of its modules imports it (once: the import binds it in the package)."""

    def __getattr__(name: str):
        if not name.startswith("__") and importlib.util.find_spec(f"{package}.{name}") is not None:
            return importlib.import_module(f"{package}.{name}")
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    def __dir__():
        found = {m.name for m in pkgutil.iter_modules(path) if not m.name.startswith("_")}
        return sorted(set(vars(importlib.import_module(package))) | found)

    return __getattr__, __dir__
