"""The model: the rigid body of the lecture (planar and 6-DOF), its kinematics and its exact motions."""

from .._lazy import submodules as _submodules

__getattr__, __dir__ = _submodules(__name__, __path__)  # each module loads on first access (PEP 562)
