"""The wheels: wheel kinds and their constraints, steering linkages, the wheeled robot and its presets."""

from .._lazy import submodules as _submodules

__getattr__, __dir__ = _submodules(__name__, __path__)  # each module loads on first access (PEP 562)
