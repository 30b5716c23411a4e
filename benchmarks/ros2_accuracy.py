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

    python benchmarks/ros2_accuracy.py presets   # the third table alone (a few minutes, most of it compiles)

The third table takes every preset's template (``wmrdyn scenario --robot NAME``: its robot and its
input table, the last row held to the end) on each tyre law, with the scenarios' coefficients of
``benchmarks/first_result.py`` (the differential drive with its centroid on the axle, which a robot
without a castor needs on tyres), for 4 s: the largest distance of B over the run between the default
method (``"auto"``) at dt = 1e-3 s and the default method at dt = 1e-5 s, sampled every 1e-3 s, and
the same for ROS2 with its Jacobian formed at every step rather than every ``ROS2_REFRESH``-th.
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


PRESETS = ("differential-drive", "mecanum", "omni3", "car-like", "skid-steer")
GROUNDS = {
    "linear": {"model": "linear", "longitudinal_stiffness": 2000.0, "cornering_stiffness": 2000.0},
    "magic-formula": {"model": "magic-formula", "B": 10.0, "C": 1.9, "D": 1.0, "E": 0.97},
    "coulomb": {"model": "coulomb", "friction": 0.6},
}


def preset_scenario(name: str, law: str, dt: float, duration: float = 4.0):
    """The template of preset ``name`` on ``law`` (:data:`GROUNDS`), for ``duration`` at ``dt`` by the
    default method, its input table's last row held to the end."""
    import tomllib

    from wmrdyn.io.scenario import parse_scenario, template

    data = tomllib.loads(template(name))
    if name == "differential-drive":  # no castor: on tyres the centroid goes on the axle
        data["robot"]["centroid"] = [0.0, 0.0]
    data["ground"] = dict(GROUNDS[law])
    table = data.get("input", {})
    if "times" in table and table["times"][-1] < duration:
        for key, rows in table.items():
            if key != "times":
                rows.append(rows[-1])
        table["times"].append(duration)
    data["simulation"] = {"duration": duration, "dt": dt, "method": "auto"}
    return parse_scenario(data, source=f"{name} on {law}")


def presets(duration: float = 4.0) -> list[str]:
    """The third table: the default method at 1e-3 s against itself at 1e-5 s, every preset on every law;
    beside it ROS2 with W formed at every step (the twin's run on floats, generated with
    ``kernel.ROS2_REFRESH`` at 1), what keeping W for ten steps costs in accuracy."""
    from wmrdyn.engine import kernel
    from wmrdyn.engine.simulate import resolve_method

    L = ["| preset | law | method at 1e-3 s / 1e-5 s | distance of B [m] | W every step: distance [m] | ratio |",
         "| --- | --- | --- | --- | --- | --- |"]  # fmt: skip
    for name in PRESETS:
        for law in GROUNDS:
            coarse, fine = (preset_scenario(name, law, dt, duration) for dt in (1e-3, 1e-5))
            got = wmrdyn.simulate(coarse.robot, progress=False, **coarse.simulation_options())
            ref = wmrdyn.simulate(fine.robot, progress=False, save_every=100, **fine.simulation_options())
            options = dict(coarse.simulation_options(), method="ros2", backend="numpy")
            runs, refresh = kernel._FLOAT_RUNS, kernel.ROS2_REFRESH
            try:
                kernel.ROS2_REFRESH, kernel._FLOAT_RUNS = 1, {}
                every = wmrdyn.simulate(coarse.robot, progress=False, **options)
            finally:
                kernel.ROS2_REFRESH, kernel._FLOAT_RUNS = refresh, runs
            methods = " / ".join(resolve_method(sc.robot, sc.dt) for sc in (coarse, fine))
            d, e = (float(np.max(np.linalg.norm(x.pose[:, :2] - ref.pose[:, :2], axis=-1))) for x in (got, every))
            L.append(f"| {name} | {law} | {methods} | {d:.2g} | {e:.2g} | {d / e:.2g} |")
            print(L[-1], flush=True)
    return L


if __name__ == "__main__":
    import sys

    if sys.argv[1:] == ["presets"]:
        print("\n".join(presets()))
    else:
        print("\n".join(table()))
        print()
        print("\n".join(speed()))
