"""The engine: one simulator for any model that describes itself (see ``protocol``), its kernels and results."""

from .._lazy import submodules as _submodules

__getattr__, __dir__ = _submodules(__name__, __path__)  # each module loads on first access (PEP 562)
