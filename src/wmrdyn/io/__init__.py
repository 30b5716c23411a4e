"""Input and output: scenario files, the command line, plots and files written whole."""

from .._lazy import submodules as _submodules

__getattr__, __dir__ = _submodules(__name__, __path__)  # each module loads on first access (PEP 562)
