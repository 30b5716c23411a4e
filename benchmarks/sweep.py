"""A sweep against one simulate_batch over the same design: one section of ``benchmarks/run.py``'s report.

    python benchmarks/sweep.py [--smoke]     # the section alone, printed

The design: 10^5 rigid bodies (the lecture's, mass uniform in 8..12 kg, centroid uniform within 0.1 m,
initial velocity uniform in +-(1 m/s, 1 m/s, 2 rad/s), a random design), RK4 at dt = 1e-3 s for 5 s
(5000 steps: a short study's run; the work per chunk then outweighs the store's fixed cost of writing a
chunk, which does not grow with the steps). The sweep runs on a LocalCluster of 2 worker processes of 1 thread each into a Zarr
store, timed from the call of ``wmrdyn.sweep`` to the closed store (the cluster is started, and each
worker's kernel loaded, before: an untimed sweep on the same cluster); the reference is one
``simulate_batch`` over the same design with 2 threads, with the same samples (the sweep's summaries
keep ``path_samples`` samples per robot for the path length; ``path_samples = 0`` keeps the final state
alone, as the final-state reference does). Both are checked equal, bit for bit.
"""

from __future__ import annotations

import copy
import shutil
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SIZES = {"full": dict(robots=100_000, duration=5.0, repeats=2), "smoke": dict(robots=300, duration=0.05, repeats=1)}


def design(robots: int, duration: float, path_samples: int):
    from wmrdyn.io.scenario import template, tomllib
    from wmrdyn.io.sweep import parse_sweep

    data = tomllib.loads(template("rigid-body"))
    data["simulation"].update(duration=duration, dt=1e-3)
    data["sweep"] = {"design": "random", "samples": robots, "seed": 1, "path_samples": path_samples,
                     "robot.mass": {"uniform": [8.0, 12.0]}, "robot.centroid": {"uniform": [[-0.1, -0.1], [0.1, 0.1]]},
                     "initial.velocity": {"uniform": [[-1.0, -1.0, -2.0], [1.0, 1.0, 2.0]]}}  # fmt: skip
    return parse_sweep(copy.deepcopy(data))


def _median(values):
    return sorted(values)[len(values) // 2]


def measure(d, client, repeats: int, threads: int = 2, backend: str = "numba") -> dict:
    """(seconds of the single batch, seconds of the sweep, whether they agree bit for bit), best of ``repeats``,
    both on ``backend`` (the smoke run takes the NumPy twin: it checks the script, and compiles nothing)."""
    import xarray as xr

    import wmrdyn

    model, kwargs = d.batch(0, backend=backend, progress=False, threads=threads)
    wmrdyn.simulate_batch(model, **dict(kwargs, duration=kwargs["dt"]))  # compiled before
    single, swept, equal = [], [], True
    folder = Path(tempfile.mkdtemp(prefix="wmrdyn-sweep-bench-"))
    try:
        warm = design(4 * d.chunk_size, 0.01, d.path_samples)  # the same kernel, little work
        wmrdyn.sweep(warm, folder / "warm.zarr", client=client, backend=backend)  # each worker's kernel loaded
        for r in range(repeats):
            t0 = time.perf_counter()
            ref = wmrdyn.simulate_batch(model, **kwargs)
            single.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            wmrdyn.sweep(d, folder / f"run{r}.zarr", client=client, backend=backend)
            swept.append(time.perf_counter() - t0)
            ds = xr.open_zarr(folder / f"run{r}.zarr")
            equal &= bool(
                np.array_equal(ds.final_pose.values, ref.pose[:, -1]) and np.array_equal(ds.final_velocity.values, ref.velocity[:, -1])
            )
            del ref, ds
    finally:
        shutil.rmtree(folder, ignore_errors=True)
    return {"single": min(single), "sweep": min(swept), "equal": equal}


def section(smoke: bool = False) -> list[str]:
    """The report's section: robot-steps per second of both, their ratio, the bitwise check."""
    import logging

    import distributed

    size = SIZES["smoke" if smoke else "full"]
    cluster = distributed.LocalCluster(
        n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None, silence_logs=logging.ERROR
    )
    client = distributed.Client(cluster)
    rows = []
    try:
        for path_samples, label in (
            (100, "summaries (final state, energy, path length of 100 chords)"),
            (0, "final state only (path_samples = 0)"),
        ):
            d = design(size["robots"], size["duration"], path_samples)
            steps = d.groups[0].n_steps
            m = measure(d, client, size["repeats"], backend="numpy" if smoke else "numba")
            rows.append((label, d, steps, m))
    finally:
        client.close()
        cluster.close()
    L = [
        f"## Sweeps: {size['robots']} robots x {rows[0][2]} steps",
        "",
        "`wmrdyn.sweep` on a LocalCluster of 2 worker processes of 1 thread each, into a Zarr store (from the call",
        "to the closed store; the cluster started and the workers' kernels loaded before), against one",
        "`simulate_batch` over the same design with 2 threads and the same saved samples (benchmarks/sweep.py).",
        "Best of the repeats." + (" (Smoke run: both on the NumPy twin.)" if smoke else ""),
        "",
        "| what is kept | chunk | single batch [robot-steps/s] | sweep [robot-steps/s] | sweep / single | bit for bit |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for label, d, steps, m in rows:
        work = d.n_samples * steps
        L.append(f"| {label} | {d.chunk_size} | {work / m['single']:.3g} | {work / m['sweep']:.3g} | {m['single'] / m['sweep']:.2f} | "
                 f"{'yes' if m['equal'] else 'NO'} |")  # fmt: skip
    L.append("")
    return L


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "src"))
    print("\n".join(section(smoke="--smoke" in sys.argv)))
