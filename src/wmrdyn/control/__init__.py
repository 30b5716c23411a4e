"""Control: controllers that run inside the compiled kernels and the references they follow.

- :mod:`wmrdyn.control.references`: ``Line``, ``Circle``, ``FigureEight``, ``TableReference``;
- :mod:`wmrdyn.control.controllers`: ``ComputedTorque`` (feedback linearization of D xi_dot + n = tau on
  a model that may differ from the plant) and ``Tracking`` (a differential drive with an offset centroid
  on a reference path, after Kanayama et al. 1990 and Fierro and Lewis 1997).
"""

from .controllers import ComputedTorque, Tracking
from .references import Circle, FigureEight, Line, TableReference

__all__ = ["ComputedTorque", "Tracking", "Line", "Circle", "FigureEight", "TableReference"]
