"""The PD controllers of run.py's closed-loop rows, in an importable module: their ``numba.njit``
versions are imported by name by the kernels, which are then cached on disk like any other (a
function defined in the script itself, ``__main__``, would be compiled once per process)."""

from __future__ import annotations

import numpy as np

try:
    import numba
except ImportError:  # the rows that need it say so
    numba = None

ROBOTS = 1000
GAINS = 1.0 + np.arange(ROBOTS) / ROBOTS  # per-robot speed gains, 1 .. 2


def pd_controller(t, pose, velocity):
    """tau = (2 (1 - u), -v, 0.5 (0.3 - psi) - 0.2 r): drive at 1 m/s without side slip, heading 0.3 rad."""
    return np.array([2.0 * (1.0 - velocity[0]), -velocity[1], 0.5 * (0.3 - pose[2]) - 0.2 * velocity[2]])


def pd_controller_per_robot(t, pose, velocity, i):
    """The PD law with robot i's own speed gain GAINS[i]."""
    return np.array([GAINS[i] * (1.0 - velocity[0]), -velocity[1], 0.5 * (0.3 - pose[2]) - 0.2 * velocity[2]])


if numba is not None:
    pd_controller_compiled = numba.njit(pd_controller)
    pd_controller_per_robot_compiled = numba.njit(pd_controller_per_robot)
