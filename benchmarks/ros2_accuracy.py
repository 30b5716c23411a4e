"""How accurate the linearly implicit step (``method="ros2"``) is on stiff tyres: the table of docs/slip.md.

    python benchmarks/ros2_accuracy.py     # prints the two tables (a few minutes once the kernels are compiled)

A skid-steer (chassis 20 kg, 0.8 kg m^2, centroid (0.03, 0.01) m, centroid height 0.1 m; wheels R = 0.08 m
at (+-0.2, +-0.25) m, 0.5 kg and 2e-3 kg m^2 each) drives 4 s under a piecewise-linear torque table
(forward, a turn, braking into reverse, a turn the other way, letting go) from rest, on each tyre law.
The reference is SciPy's Radau at rtol 1e-10, atol 1e-12, sampled every 1e-3 s. The table gives the
largest distance from it of the position of B over the run, for ROS2 at several steps and for RK4 at
1e-3 s (past its stable step) and at the stable step estimate, and the stable step itself. The second
table times a batch of 1000 of them over 0.5 s (final state only, the machine's threads, best of 3):
ROS2 at 1e-3 s against RK4 at its stable step, in the same run.
"""

from __future__ import annotations

import time
import warnings

import numpy as np

import wmrdyn

TORQUES = wmrdyn.InputTable([0, 1, 2, 3, 4], [[2, 2], [2, -1], [-3, -3], [1, 2], [0, 0]], name="wheel_torques")
LAWS = {
    "LinearTyre(10, 8)": wmrdyn.LinearTyre(10.0, 8.0),
    "MagicFormula(10, 1.9, 1, 0.97)": wmrdyn.MagicFormula(10, 1.9, 1.0, 0.97),
    "Coulomb(0.6)": wmrdyn.Coulomb(0.6),
}
STEPS = (4e-3, 2e-3, 1e-3, 5e-4)


def robot(law):
    chassis = wmrdyn.RigidBody(mass=20.0, inertia=0.8, centroid=(0.03, 0.01))
    return wmrdyn.SkidSteer(chassis, 0.08, 0.2, 0.25, wheel_mass=0.5, wheel_spin_inertia=2e-3, ground=law, cg_height=0.1)


def distance(got, ref) -> float:
    every = int(round((ref.t[1] - ref.t[0]) / (got.t[1] - got.t[0]))) if len(got) > len(ref) else 1
    skip = int(round((got.t[1] - got.t[0]) / (ref.t[1] - ref.t[0]))) if len(got) < len(ref) else 1
    a, b = got.pose[::every, :2], ref.pose[::skip, :2]
    return float(np.max(np.linalg.norm(a - b, axis=-1)))


def table() -> list[str]:
    L = ["| law | stable step of RK4 [s] | " + " | ".join(f"ROS2 {h:g} s" for h in STEPS) + " | RK4 1e-3 s | RK4 at the stable step |",
         "| --- | --- | " + " | ".join("---" for _ in STEPS) + " | --- | --- |"]  # fmt: skip
    kw = dict(duration=4.0, wheel_torques=TORQUES, progress=False)
    for name, law in LAWS.items():
        r = robot(law)
        stable = r.dynamics(None, batch=False).options["stable_step"]
        ref = wmrdyn.simulate(r, dt=1e-3, method="radau", rtol=1e-10, atol=1e-12, **kw)
        row = [distance(wmrdyn.simulate(r, dt=h, method="ros2", **kw), ref) for h in STEPS]
        with warnings.catch_warnings():
            warnings.simplefilter("ignore", RuntimeWarning)
            row.append(distance(wmrdyn.simulate(r, dt=1e-3, method="rk4", **kw), ref))
        h = 1e-3 / np.ceil(1e-3 / stable)  # the longest step under the stable one that divides the output step
        row.append(distance(wmrdyn.simulate(r, dt=h, save_every=int(round(1e-3 / h)), method="rk4", **kw), ref))
        L.append(f"| {name} | {stable:.2g} | " + " | ".join(f"{e:.2g} m" for e in row) + " |")
    return L


def speed(n: int = 1000, duration: float = 0.5) -> list[str]:
    L = ["| law | RK4 at its stable step [robot-steps/s] | ROS2 at 1e-3 s [robot-steps/s] | simulated seconds per second, ROS2 / RK4 |",
         "| --- | --- | --- | --- |"]  # fmt: skip
    for name, law in LAWS.items():
        chassis = wmrdyn.RigidBody(np.full(n, 20.0), np.full(n, 0.8), np.tile([0.03, 0.01], (n, 1)))
        r = wmrdyn.SkidSteer(chassis, 0.08, 0.2, 0.25, wheel_mass=0.5, wheel_spin_inertia=2e-3, ground=law, cg_height=0.1)
        stable = robot(law).dynamics(None, batch=False).options["stable_step"]
        rates = []
        for method, h in (("rk4", 1e-3 / np.ceil(1e-3 / stable)), ("ros2", 1e-3)):

            def run():
                wmrdyn.simulate_batch(r, duration=duration, dt=h, method=method, save_every=0, wheel_torques=TORQUES, progress=False)

            run()  # the compile or the cache load
            wall = min(_timed(run) for _ in range(3))
            rates.append((n * duration / h / wall, duration / wall))
        L.append(f"| {name} | {rates[0][0]:.3g} | {rates[1][0]:.3g} | {rates[1][1] / rates[0][1]:.3g}x |")
    return L


def _timed(fn) -> float:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        start = time.perf_counter()
        fn()
        return time.perf_counter() - start


if __name__ == "__main__":
    print("\n".join(table()))
    print()
    print("\n".join(speed()))
