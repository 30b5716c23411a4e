"""wmrdyn.symbolic: the lecture's two derivations of D xi_dot + n(xi) = tau, in SymPy.

    >>> from wmrdyn.symbolic import newton_euler, lagrange_euler
    >>> ne, le = newton_euler(), lagrange_euler()
    >>> ne.equals(le)                     # a symbolic proof: D_NE - D_LE and n_NE - n_LE expand to zero
    True
    >>> f = ne.to_numpy()                 # f(m, I_cz, x_bc, y_bc, u, v, r) -> (D, n), batched

``newton_euler(spatial=True)`` and ``lagrange_euler(spatial=True)`` derive the 6-DOF rigid body in
nu = (u, v, w, p, q, r); ``.planar()`` restricts it to the plane. Symbols: :mod:`wmrdyn.symbolic.symbols`.
Importing this subpackage imports SymPy; ``import wmrdyn`` alone does not.
"""

from .equations import EquationsOfMotion, Step, to_latex
from .lagrange_euler import lagrange_euler
from .newton_euler import newton_euler
from .symbols import SymbolSet, planar_symbols, spatial_symbols

__all__ = [
    "newton_euler",
    "lagrange_euler",
    "EquationsOfMotion",
    "Step",
    "SymbolSet",
    "planar_symbols",
    "spatial_symbols",
    "to_latex",
]
