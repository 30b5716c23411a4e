"""A figure eight tracked by 10^4 differential drives with randomized mass and centroid, in one compiled
batch; and the same controller as a Python callable: one section of ``benchmarks/run.py``'s report and
the figure of docs/controllers.md.

    python benchmarks/tracking.py [--smoke]     # the section alone, printed (and the figure written)

The controller (``wmrdyn.control.Tracking``) holds the nominal model: chassis 10 kg, yaw inertia 0.5 kg m^2
about its centroid, centroid 0.1 m ahead of the axle; wheels R = 0.07 m at +-0.21 m, 0.5 kg and 0.01 kg m^2
each. Each plant draws its chassis mass uniformly within +-20 % (the yaw inertia in proportion) and its
centroid within 0.05 m of the nominal one in x and y. Reference: Gerono's figure eight of size 2 m and
period 20 s; every robot starts 0.5 m off it, at rest. RK4 at dt = 2e-3 s for 20 s, a sample every
0.1 s. The tracking error is the distance of B from the reference point; its steady state is taken
over the last 10 s.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SIZES = {"full": dict(robots=10_000, duration=20.0, timed=2.0, repeats=3), "smoke": dict(robots=8, duration=0.2, timed=0.1, repeats=1)}
DT = 2e-3


def nominal(mass=10.0, centroid=(0.1, 0.0)):
    import wmrdyn

    m = np.asarray(mass, dtype=float)
    return wmrdyn.DifferentialDrive(wmrdyn.RigidBody(m, 0.05 * m, centroid), 0.07, 0.21, wheel_mass=0.5, wheel_spin_inertia=0.01)


def fleet(n: int, seed: int = 7):
    rng = np.random.default_rng(seed)
    mass = 10.0 * (1.0 + 0.2 * rng.uniform(-1.0, 1.0, n))
    centroid = np.stack([0.1 + 0.05 * rng.uniform(-1.0, 1.0, n), 0.05 * rng.uniform(-1.0, 1.0, n)], axis=-1)
    return nominal(mass, centroid), mass, centroid


def controller():
    from wmrdyn.control import FigureEight, Tracking

    return Tracking(nominal(), FigureEight(size=2.0, period=20.0))


def run(robots, ctrl, duration, save_every=50, backend="numba"):
    import wmrdyn

    return wmrdyn.simulate_batch(robots, duration=duration, dt=DT, pose=(0.5, 0.0, 0.0), wheel_torques=ctrl, save_every=save_every,
                                 backend=backend, progress=False)  # fmt: skip


def section(smoke: bool = False, threads_all: int = 1) -> list[str]:
    """The report's section (and, in a full run, docs/figures/tracking_monte_carlo.png)."""
    import wmrdyn

    size = SIZES["smoke" if smoke else "full"]
    N = size["robots"]
    L = ["## Closed loop: a figure eight tracked by a Monte Carlo batch", "", __doc__.split("\n\n")[2].replace("\n", " ").strip(), ""]
    ctrl = controller()
    robots, mass, centroid = fleet(N)
    backend = "numpy" if smoke else "numba"
    # speed: the batch in the kernels against one robot with the controller as a Python callable
    run(robots, ctrl, size["timed"], save_every=0, backend=backend)  # warm-up: the compile
    wall = min(_timed(lambda: run(robots, ctrl, size["timed"], save_every=0, backend=backend)) for _ in range(size["repeats"]))
    steps = int(round(size["timed"] / DT))
    compiled = N * steps / wall
    callable_ = lambda t, p, v: ctrl(t, p, v)  # noqa: E731  (the same law, called from Python)
    one = nominal()
    kw = dict(duration=size["timed"], dt=DT, pose=(0.5, 0.0, 0.0), progress=False)
    wall_py = min(_timed(lambda: wmrdyn.simulate(one, wheel_torques=callable_, **kw)) for _ in range(size["repeats"]))
    python = steps / wall_py
    a = wmrdyn.simulate(one, wheel_torques=ctrl, backend=backend, **kw)
    b = wmrdyn.simulate(one, wheel_torques=callable_, **kw)
    gap = float(np.max(np.abs(a.pose - b.pose)))
    L += [
        "| contender | robots | robot-steps per second | vs the Python callable |",
        "| --- | --- | --- | --- |",
        f"| `Tracking` compiled into the kernels, `simulate_batch` | {N} | {compiled:.3g} | {compiled / python:.3g}x |",
        f"| the same law as a Python callable, `simulate` | 1 | {python:.3g} | 1x |",
        "",
        f"The two give the same trajectory of one robot to {gap:.1g} m.",
        "",
    ]
    # the Monte Carlo run: the distribution of tracking errors
    res = run(robots, ctrl, size["duration"], backend=backend)
    ref = ctrl.reference.at(res.t)
    err = np.hypot(res.pose[..., 0] - ref[0], res.pose[..., 1] - ref[1])
    steady = res.t >= res.t[-1] / 2
    worst, rms = err[:, steady].max(axis=1), np.sqrt(np.mean(err[:, steady] ** 2, axis=1))
    exact = run(nominal(), ctrl, size["duration"], backend=backend)
    e_exact = np.hypot(exact.pose[0, :, 0] - ref[0], exact.pose[0, :, 1] - ref[1])[steady].max()
    q = np.percentile(worst, [50, 95, 100])
    L += [
        f"Steady-state tracking error over the last {size['duration'] / 2:g} s: with the exact model {e_exact:.2g} m; over the "
        f"{N} randomized robots the largest error is {q[0] * 1e3:.3g} mm in the median robot, {q[1] * 1e3:.3g} mm at the 95th "
        f"percentile and {q[2] * 1e3:.3g} mm in the worst (RMS median {np.median(rms) * 1e3:.3g} mm).",
        "",
    ]
    if not smoke:
        _figure(res, ref, err, worst, mass, centroid)
        L += ["![Tracking errors](figures/tracking_monte_carlo.png)", ""]
    return L


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _figure(res, ref, err, worst, mass, centroid) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from wmrdyn._files import atomic_path

    fig, ax = plt.subplots(1, 3, figsize=(15, 4.4))
    ax[0].plot(ref[0], ref[1], "k--", lw=1, label="reference")
    for i in range(5):
        ax[0].plot(res.pose[i, :, 0], res.pose[i, :, 1], lw=0.8)
    ax[0].set_aspect("equal")
    ax[0].set_xlabel("x [m]")
    ax[0].set_ylabel("y [m]")
    ax[0].set_title("Five of the robots from 0.5 m off the path")
    ax[0].legend(loc="upper right")
    lo, mid, hi = np.percentile(err, [5, 50, 95], axis=0)
    ax[1].fill_between(res.t, lo, hi, alpha=0.3, label="5-95 %")
    ax[1].plot(res.t, mid, label="median")
    ax[1].set_yscale("log")
    ax[1].set_xlabel("t [s]")
    ax[1].set_ylabel("tracking error [m]")
    ax[1].set_title(f"Tracking error of {err.shape[0]} robots")
    ax[1].legend()
    sc = ax[2].scatter((mass - 10.0) / 10.0 * 100, worst * 1e3, c=np.hypot(centroid[:, 0] - 0.1, centroid[:, 1]) * 1e3, s=2, cmap="viridis")
    fig.colorbar(sc, ax=ax[2], label="centroid's distance from the model's [mm]")
    ax[2].set_xlabel("mass error [%]")
    ax[2].set_ylabel("steady-state error, largest [mm]")
    ax[2].set_title("How the model's errors show")
    fig.tight_layout()
    with atomic_path(ROOT / "docs" / "figures" / "tracking_monte_carlo.png") as tmp:
        fig.savefig(tmp, format="png", dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "src"))
    print("\n".join(section(smoke="--smoke" in sys.argv)))
