"""Speed of the symbolic layer: derivation times (cold SymPy cache) and generated code vs hand-written models.

PYTHONPATH=src python benchmarks/bench_symbolic.py [--batch N]
"""

from __future__ import annotations

import argparse
import time

import numpy as np
from sympy.core.cache import clear_cache

from wmrdyn import RigidBody, SpatialRigidBody
from wmrdyn.symbolic import lagrange_euler, newton_euler


def best_of(fn, repeat=5):
    times = []
    for _ in range(repeat):
        start = time.perf_counter()
        fn()
        times.append(time.perf_counter() - start)
    return min(times)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--batch", type=int, default=100_000, help="states per evaluation (default 100000)")
    N = ap.parse_args().batch

    derived = {}
    print("derivation (cold cache)               seconds")
    for spatial in (False, True):
        for method in (newton_euler, lagrange_euler):
            clear_cache()
            start = time.perf_counter()
            eom = method(spatial=spatial)
            derived[eom.method, spatial] = eom
            print(f"  {eom.title:<36s} {time.perf_counter() - start:7.3f}")
    start = time.perf_counter()
    same = derived["newton-euler", True].equals(derived["lagrange-euler", True])
    print(f"  proof NE == LE, spatial ({same})        {time.perf_counter() - start:7.3f}")

    rng = np.random.default_rng(0)
    print(f"\nevaluating D and n for {N} states      ms (best of 5)")
    body = RigidBody(2.0, 0.5, (0.1, -0.2))
    xi = rng.normal(size=(N, 3))
    f = derived["newton-euler", False].to_numpy()
    print(f"  generated planar (D, n)               {1e3 * best_of(lambda: f(2.0, 0.5, 0.1, -0.2, *xi.T)):7.2f}")
    print(f"  RigidBody.inertia_matrix + nonlinear  {1e3 * best_of(lambda: (body.inertia_matrix(), body._n(xi))):7.2f}")
    I = np.array([[0.4, 0.01, -0.02], [0.01, 0.5, 0.03], [-0.02, 0.03, 0.6]])
    sbody = SpatialRigidBody(2.0, I, (0.1, -0.2, 0.05))
    nu = rng.normal(size=(N, 6))
    g = derived["newton-euler", True].to_numpy()
    args = (2.0, I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2], 0.1, -0.2, 0.05)
    print(f"  generated spatial (D, n)              {1e3 * best_of(lambda: g(*args, *nu.T)):7.2f}")
    print(f"  SpatialRigidBody.nonlinear_forces     {1e3 * best_of(lambda: sbody._n(nu)):7.2f}")


if __name__ == "__main__":
    main()
