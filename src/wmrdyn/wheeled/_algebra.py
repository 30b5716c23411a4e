"""Small linear algebra shared by the robot and its descriptions for the engine (batched over leading axes)."""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

_RANK_TOL = 1e-9  # relative singular-value cut-off: rows equal up to round-off count once
_GENERIC_STEERING = (0.4129, -0.7311, 0.2557)  # steering states far from any special configuration


def _mv(M, x):
    # M x, batched
    return (M @ x[..., None])[..., 0]


def _mtv(M, x):
    # M^T x, batched
    return (x[..., None, :] @ M)[..., 0, :]


def _rank(M: np.ndarray) -> int:
    if M.shape[-2] == 0:
        return 0
    s = np.linalg.svd(M, compute_uv=False)
    return int(np.sum(s > _RANK_TOL * max(s[0], 1e-300)))


class _Terms(NamedTuple):
    """What the dynamics need at one steering state (batched)."""

    H: np.ndarray  # (..., n_inertial, 3) wheel-rate rows of the wheels with spin inertia
    dH: np.ndarray  # (..., n_inertial, 3) dh/dbeta (zero rows for fixed wheels)
    A: np.ndarray  # (..., n_c, 3) no-slip rows
    dA: np.ndarray  # (..., n_c, 3) da/dbeta
    D: np.ndarray  # (..., 3, 3) D_w = D + H^T I_w H
    Dinv: np.ndarray  # (..., 3, 3)
    W: np.ndarray  # (..., n_c, n_c) (A D_w^-1 A^T)^+
