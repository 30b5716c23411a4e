#!/usr/bin/env python
"""wmrdyn against MuJoCo and Pinocchio, in one run on one machine: speed, accuracy, energy drift.

    python benchmarks/run.py            # the full run (a minute or two); prints the tables and
                                        # writes docs/benchmarks.md
    python benchmarks/run.py --smoke    # a tiny run (about a minute): checks that the script works,
                                        # that the compiled and NumPy paths agree and that the wheeled
                                        # batch agrees with the single-robot path; writes nothing
    python benchmarks/run.py --baseline REV   # compare against REV instead of the engine before
                                        # issue 9 (benchmarks/compare.py; "none": skip that section)
    LFDM_SOURCE=DIR python benchmarks/run.py  # LFDM's source for its section (benchmarks/lfdm.py;
                                        # without it a full run clones it from GitHub)

Speed is the median of several timed repeats after an untimed warm-up (which also excludes Numba's
compile time), in robot-steps per second: robots x steps / wall time of the call. Exit status 1 if
the compiled and reference paths disagree beyond 1e-12 (the compiled and NumPy paths, a compiled
controller and the same controller as a Python callable), or the wheeled runs and the single-robot
Python path beyond 1e-9.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))  # benchmark the checkout this script lives in
sys.path.insert(0, str(ROOT / "tests"))  # the MuJoCo and Pinocchio reference models (tests/peers.py)

import numpy as np  # noqa: E402

import closed_loop_laws  # noqa: E402  (benchmarks/closed_loop_laws.py: the PD laws, importable so that their kernels are cached)
import compare  # noqa: E402  (benchmarks/compare.py: the workloads, and the run against the engine before issue 9)
import peers  # noqa: E402
import skid_steer  # noqa: E402  (benchmarks/skid_steer.py: the skid-steer against MuJoCo's contacts)
import lfdm  # noqa: E402  (benchmarks/lfdm.py: robots on tyres against LFDM's vehicle models, built from source)
import tracking  # noqa: E402  (benchmarks/tracking.py: a Monte Carlo batch tracking a figure eight)
import first_result  # noqa: E402  (benchmarks/first_result.py: time to the first result, cold and warm)
import sweep as sweep_bench  # noqa: E402  (benchmarks/sweep.py: a sweep on 2 worker processes against one simulate_batch)
import wmrdyn  # noqa: E402
from wmrdyn._files import atomic_path  # noqa: E402
from wmrdyn.engine import _compile  # noqa: E402
from wmrdyn.engine.integrators import RK4  # noqa: E402
from wmrdyn.engine.kernel import max_threads  # noqa: E402
from wmrdyn.engine.protocol import HAVE_NUMBA, numba  # noqa: E402
from wmrdyn.engine.simulate import time_grid  # noqa: E402
from wmrdyn.model.closed_form import constant_force_motion, torque_free_motion  # noqa: E402

# the wheeled, car-like and closed-loop rows' compiled path: off in a smoke run (main), whose point is the
# script; those kernels' agreement with the twin is the tests' own (test_wheeled_batch, test_kernels,
# test_closed_loop), and compiling them took about 40 s of the smoke's 100 s
WHEELED_COMPILED = {"on": HAVE_NUMBA, "why": "Numba missing"}

BODY = compare.body()  # m = 12 kg, I_cz = 0.7 kg m^2, centroid (0.15, -0.08) m
XI0 = compare.XI0
TAU = np.array([1.0, 0.5, 0.2])  # the forced accuracy case: constant, in B
DT = compare.DT
wheeled_fleet = compare.wheeled_fleet
FULL = "wmrdyn simulate_batch, compiled, full trajectory"
FINAL = "wmrdyn simulate_batch, compiled, final state only"

SIZES = {
    "full": dict(
        robots=1000,
        steps=1000,
        single_steps=10_000,
        repeats=7,
        slow_repeats=3,
        pin_robots=10,
        drift_steps=1_000_000,
        drift_every=1000,
        wheeled_python_robots=3,
        first_runs=3,
        legacy_steps=2000,
        compare_rounds=5,
    ),  # fmt: skip
    "smoke": dict(
        robots=70,
        steps=40,
        single_steps=300,
        repeats=1,
        slow_repeats=1,
        pin_robots=2,
        drift_steps=3000,
        drift_every=100,
        wheeled_python_robots=2,
        first_runs=0,
        legacy_steps=300,
        compare_rounds=1,
    ),  # fmt: skip
}


def _optional(name):
    try:
        return __import__(name)
    except ImportError:
        return None


mujoco = _optional("mujoco")
pinocchio = _optional("pinocchio")


def timed(fn, repeats, slow=None):
    """(median seconds, result of the last call) over ``repeats`` calls after one warm-up call
    (``slow`` calls instead where ``slow`` is given and the warm-up call took over a second)."""
    t0 = time.perf_counter()
    fn()
    if slow is not None and time.perf_counter() - t0 > 1.0:
        repeats = slow
    times, out = [], None
    for _ in range(repeats):
        t0 = time.perf_counter()
        out = fn()
        times.append(time.perf_counter() - t0)
    return statistics.median(times), out


# -- speed ----------------------------------------------------------------------------------------


def speed_batch(size, threads_all):
    """Rows for N robots x steps RK4 steps at DT, constant random body-frame tau per robot."""
    N, steps, R, R_slow = size["robots"], size["steps"], size["repeats"], size["slow_repeats"]
    tau = compare.batch_tau(N)
    duration = steps * DT
    work = N * steps
    rows, results = [], {}

    def ours(threads, save_every, backend="numba"):
        return lambda: wmrdyn.simulate_batch(BODY, duration=duration, dt=DT, velocity=XI0, tau=tau, save_every=save_every,
                                             threads=threads, progress=False, backend=backend)  # fmt: skip

    if HAVE_NUMBA:
        for threads in sorted({1, threads_all}):
            sec, out = timed(ours(threads, 1), R)
            rows.append((FULL, threads, work / sec))
            results["fast"] = out
        for threads in sorted({1, threads_all}):
            sec, _ = timed(ours(threads, 0), R)
            rows.append((FINAL, threads, work / sec))
    sec, out = timed(ours(None, 1, "numpy"), R_slow)
    rows.append(("wmrdyn simulate_batch, NumPy path, full trajectory", 1, work / sec))
    results["numpy"] = out

    def write_only():
        # the memory floor of a full trajectory: allocate and fill what save_every=1 returns
        pose, vel, energy = np.empty((N, steps + 1, 3)), np.empty((N, steps + 1, 3)), np.empty((N, steps + 1))
        pose.fill(1.0), vel.fill(1.0), energy.fill(1.0)

    sec, _ = timed(write_only, R)
    rows.append(("(memory floor: allocating and filling the saved arrays alone)", 1, work / sec))
    if mujoco is not None:
        from mujoco import rollout

        model = peers.mujoco_model(BODY, DT)
        state0 = peers.mujoco_state(model, np.zeros((N, 3)), np.broadcast_to(XI0, (N, 3)))
        control = np.ascontiguousarray(tau[:, None, :])
        for threads in sorted({1, threads_all}):
            datas = [mujoco.MjData(model) for _ in range(threads)]
            if threads == 1:

                def call():
                    return rollout.rollout(model, datas[0], state0, control, nstep=steps)

                sec, _ = timed(call, R_slow)
            else:
                with rollout.Rollout(nthread=threads) as pool:
                    sec, _ = timed(lambda: pool.rollout(model, datas, state0, control, nstep=steps), R_slow)
            rows.append(("mujoco.rollout (RK4), full trajectory", threads, work / sec))
    else:
        rows.append(("mujoco.rollout: MuJoCo not installed", 1, float("nan")))
    if pinocchio is not None:
        n_pin = size["pin_robots"]

        def pin_loop():
            for i in range(n_pin):
                peers.pinocchio_rk4(BODY, dt=DT, n_steps=steps, pose=(0, 0, 0), velocity=XI0, tau=tau[i])

        sec, _ = timed(pin_loop, R_slow)
        rows.append((f"Pinocchio aba in a Python RK4 loop ({n_pin} of the robots)", 1, n_pin * steps / sec))
    else:
        rows.append(("Pinocchio: not installed", 1, float("nan")))
    return rows, results


def speed_single(size):
    """Rows for one robot x single_steps RK4 steps at DT."""
    steps, R, R_slow = size["single_steps"], size["repeats"], size["slow_repeats"]
    tau = compare.single_tau()
    duration = steps * DT
    rows, results = [], {}

    def ours(backend):
        return lambda: wmrdyn.simulate(BODY, duration=duration, dt=DT, velocity=XI0, tau=tau, progress=False, backend=backend)

    if HAVE_NUMBA:
        sec, results["fast"] = timed(ours("numba"), R)
        rows.append(("wmrdyn.simulate, compiled (returns a Trajectory)", 1, steps / sec))
    sec, results["numpy"] = timed(ours("numpy"), R_slow)
    rows.append(("wmrdyn.simulate, NumPy path", 1, steps / sec))
    if mujoco is not None:
        from mujoco import rollout

        model = peers.mujoco_model(BODY, DT)
        data = mujoco.MjData(model)
        spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
        state0 = peers.mujoco_state(model, (0, 0, 0), XI0)

        def loop():
            mujoco.mj_setState(model, data, state0[0], spec)
            data.ctrl[:] = tau
            for _ in range(steps):
                mujoco.mj_step(model, data)

        sec, _ = timed(loop, R)
        rows.append(("MuJoCo mj_step in a Python loop", 1, steps / sec))
        results["mj_step"] = steps / sec
        sec, _ = timed(lambda: rollout.rollout(model, data, state0, tau[None, None, :], nstep=steps), R)
        rows.append(("mujoco.rollout, one robot", 1, steps / sec))
    else:
        rows.append(("MuJoCo: not installed", 1, float("nan")))
    if pinocchio is not None:
        n = min(steps, 2000)
        sec, _ = timed(lambda: peers.pinocchio_rk4(BODY, dt=DT, n_steps=n, pose=(0, 0, 0), velocity=XI0, tau=tau), R_slow)
        rows.append(("Pinocchio aba in a Python RK4 loop", 1, n / sec))
    else:
        rows.append(("Pinocchio: not installed", 1, float("nan")))
    return rows, results


def legacy_python_path(robot, duration, dt, velocity, wheel_torques, steering_rates=None):
    """The single-robot Python path of a wheeled robot before issue 9, y (T, 6 + k) on ``time_grid(duration, dt)``.

    What ``wmrdyn.engine.wheeled_simulate.simulate_wheeled`` did (that module is gone): RK4 in Python
    on y = (x, y, psi, u, v, r, s) from the pose 0 and no steering, eta_dot = J(psi) xi,
    xi_dot = ``robot.forward_dynamics(xi, w, steering=s, steering_rates=s_dot)`` (the KKT solve, once
    per RK4 stage), s_dot constant; constant wheel torques w.
    """
    k = robot.steering_size
    w = np.asarray(wheel_torques, dtype=float)
    s_dot = np.zeros(k) if steering_rates is None else np.asarray(steering_rates, dtype=float).reshape(k)

    def f(t, y):
        c, sn = np.cos(y[2]), np.sin(y[2])
        xi = y[3:6]
        y_dot = np.empty_like(y)
        # eta_dot = J(psi) xi
        y_dot[0] = c * xi[0] - sn * xi[1]
        y_dot[1] = sn * xi[0] + c * xi[1]
        y_dot[2] = xi[2]
        if k:
            y_dot[3:6] = robot.forward_dynamics(xi, w, steering=y[6:], steering_rates=s_dot)
            y_dot[6:] = s_dot
        else:
            y_dot[3:6] = robot.forward_dynamics(xi, w)
        return y_dot

    y0 = np.concatenate([np.zeros(3), np.asarray(velocity, dtype=float), np.zeros(k)])
    return RK4().integrate(f, time_grid(duration, dt), y0)


def _one_robot(robot, i):
    """Robot ``i`` of a batched preset, as a robot of its own."""
    c = robot.chassis
    chassis = wmrdyn.RigidBody(c.mass[i], c.inertia[i], c.centroid[i])
    return type(robot)(chassis, *(getattr(robot, name) for name in robot._params[:-3]), wheel_mass=robot.wheel_mass,
                       wheel_spin_inertia=robot.wheel_spin_inertia, wheel_yaw_inertia=robot.wheel_yaw_inertia)  # fmt: skip


def speed_wheeled(size, threads_all):
    """Rows for N wheeled robots x steps RK4 steps at DT (differential drive and mecanum, per-robot chassis
    and constant wheel torques): simulate_batch against the single-robot Python path one robot at a time."""
    N, steps, R, R_slow, n_py = size["robots"], size["steps"], size["repeats"], size["slow_repeats"], size["wheeled_python_robots"]
    duration = steps * DT
    work = N * steps
    rows, results = [], {}
    for kind in ("differential drive", "mecanum"):
        robot, xi0, torques = wheeled_fleet(kind, N)

        def ours(threads, save_every, backend="numba"):
            return lambda: wmrdyn.simulate_batch(robot, duration=duration, dt=DT, velocity=xi0, wheel_torques=torques, save_every=save_every,
                                                 threads=threads, progress=False, backend=backend)  # fmt: skip

        if WHEELED_COMPILED["on"]:
            for threads in sorted({1, threads_all}):
                sec, out = timed(ours(threads, 1), R)
                rows.append((kind, f"wmrdyn simulate_batch, {kind}, compiled, full trajectory", threads, work / sec))
                results[kind, "fast"] = out
            for threads in sorted({1, threads_all}):
                sec, _ = timed(ours(threads, 0), R)
                rows.append((kind, f"wmrdyn simulate_batch, {kind}, compiled, final state only", threads, work / sec))
        sec, out = timed(ours(None, 1, "numpy"), R_slow)
        rows.append((kind, f"wmrdyn simulate_batch, {kind}, NumPy twin, full trajectory", 1, work / sec))
        results[kind, "numpy"] = out
        singles = [_one_robot(robot, i) for i in range(n_py)]

        def python_path():
            return [legacy_python_path(one, duration, DT, xi0[i], torques[i]) for i, one in enumerate(singles)]

        sec, out = timed(python_path, R_slow)
        rows.append(
            (kind, f"single-robot Python path of before issue 9, one robot at a time, {kind} ({n_py} of the robots)", 1, n_py * steps / sec)
        )
        results[kind, "python"] = out
    return rows, results


def wheeled_gaps(results):
    """(largest |compiled - NumPy twin|, largest |batch - single-robot Python path|) of the wheeled runs, pose and velocity."""
    twin, python = [], []
    for kind in ("differential drive", "mecanum"):
        batch = results.get((kind, "fast"), results[kind, "numpy"])
        if (kind, "fast") in results:
            twin += [float(np.max(np.abs(getattr(batch, n) - getattr(results[kind, "numpy"], n)))) for n in ("pose", "velocity")]
        for i, Y in enumerate(results[kind, "python"]):
            python += [float(np.max(np.abs(batch.pose[i] - Y[:, :3]))), float(np.max(np.abs(batch.velocity[i] - Y[:, 3:6])))]
    return (max(twin) if twin else None), max(python)


# -- car-like robots (steered layout) -------------------------------------------------------------

CAR_TORQUES = np.array([0.3, 0.2])  # [N m], rear left and right
CAR_STEERING_RATE = 0.05  # [rad/s]: the steering reaches 0.5 rad in 10 s


def car_like(chassis=BODY):
    """The car-like robot of the rows: R = 0.06 m, wheelbase 0.5 m, half track 0.2 m, wheel mass 0.5 kg."""
    return wmrdyn.CarLike(chassis, 0.06, 0.5, 0.2, wheel_mass=0.5, wheel_spin_inertia=2e-3, wheel_yaw_inertia=1e-3)


def speed_carlike(size, threads_all):
    """Rows for one car-like robot x single_steps and N car-like robots x steps (RK4, dt = DT, constant
    wheel torques and steering rates): compiled against the single-robot Python path of before issue 9."""
    steps, N, batch_steps = size["single_steps"], size["robots"], size["steps"]
    R, R_slow, n_py = size["repeats"], size["slow_repeats"], size["wheeled_python_robots"]
    n_legacy = min(steps, size["legacy_steps"])
    robot = car_like()
    S = robot.mobility_matrix()
    xi0 = S @ (S.T @ XI0)  # XI0's admissible part at zero steering: (0.8, 0, 0)
    rate = (CAR_STEERING_RATE,)
    single, batch, results = [], [], {}

    def one(n, backend, save_every=1):
        return lambda: wmrdyn.simulate(robot, duration=n * DT, dt=DT, velocity=xi0, wheel_torques=CAR_TORQUES, steering_rates=rate,
                                       save_every=save_every, progress=False, backend=backend)  # fmt: skip

    if WHEELED_COMPILED["on"]:
        sec, _ = timed(one(steps, "numba"), R)
        single.append(("wmrdyn.simulate, car-like, compiled", 1, steps / sec))
        sec, _ = timed(one(steps, "numba", 100), R)
        single.append(("wmrdyn.simulate, car-like, compiled, every 100th step saved", 1, steps / sec))
        final = lambda: wmrdyn.simulate_batch(robot, duration=steps * DT, dt=DT, velocity=xi0, wheel_torques=CAR_TORQUES,  # noqa: E731
                                              steering_rates=rate, save_every=0, progress=False, backend="numba")  # fmt: skip
        sec, _ = timed(final, R)
        single.append(("wmrdyn.simulate_batch, one car-like robot, compiled, final state only", 1, steps / sec))
    sec, _ = timed(one(steps, "numpy"), R_slow)
    single.append(("wmrdyn.simulate, car-like, NumPy twin", 1, steps / sec))
    sec, legacy = timed(lambda: legacy_python_path(robot, n_legacy * DT, DT, xi0, CAR_TORQUES, rate), R_slow)
    single.append((f"single-robot Python path of before issue 9, car-like ({n_legacy} steps)", 1, n_legacy / sec))
    check = one(n_legacy, "numba" if WHEELED_COMPILED["on"] else "numpy")()
    results["single gap"] = float(np.max(np.abs(check.pose[-1] - legacy[-1, :3])))

    fleet, xi0s, torques = wheeled_fleet("car-like", N)
    rates = np.random.default_rng(3).uniform(-0.3, 0.3, (N, 1))  # constant steering rates [rad/s] per robot

    def ours(threads, save_every, backend="numba"):
        return lambda: wmrdyn.simulate_batch(fleet, duration=batch_steps * DT, dt=DT, velocity=xi0s, wheel_torques=torques, steering_rates=rates,
                                             save_every=save_every, threads=threads, progress=False, backend=backend)  # fmt: skip

    work = N * batch_steps
    runs = {}
    if WHEELED_COMPILED["on"]:
        for save_every, label in ((1, "full trajectory"), (0, "final state only")):
            for threads in sorted({1, threads_all}):
                sec, runs[save_every] = timed(ours(threads, save_every), R, slow=R_slow)
                batch.append((f"wmrdyn simulate_batch, car-like, compiled, {label}", threads, work / sec))
    sec, runs["numpy"] = timed(ours(None, 1, "numpy"), R_slow)
    batch.append(("wmrdyn simulate_batch, car-like, NumPy twin, full trajectory", 1, work / sec))
    singles = [_one_robot(fleet, i) for i in range(n_py)]

    def python_path():
        return [legacy_python_path(r, batch_steps * DT, DT, xi0s[i], torques[i], rates[i]) for i, r in enumerate(singles)]

    sec, out = timed(python_path, R_slow)
    batch.append(
        (f"single-robot Python path of before issue 9, one robot at a time, car-like ({n_py} of the robots)", 1, n_py * batch_steps / sec)
    )
    full = runs.get(1, runs["numpy"])
    results["batch gap"] = max(max(float(np.max(np.abs(full.pose[i] - Y[:, :3]))), float(np.max(np.abs(full.velocity[i] - Y[:, 3:6]))))
                               for i, Y in enumerate(out))  # fmt: skip
    results["twin gap"] = (None if 1 not in runs else
                           max(float(np.max(np.abs(getattr(runs[1], n) - getattr(runs["numpy"], n)))) for n in ("pose", "velocity")))  # fmt: skip
    return single, batch, results


def _times(x):
    return f"{x:.0f}x" if x >= 100 else f"{x:.3g}x"


def carlike_report(size, single, batch, results, mj_step):
    """The markdown section of the car-like rows."""
    legacy = next(r for name, _, r in single if "Python path" in name)
    legacy_batch = next(r for name, _, r in batch if "Python path" in name)
    L = [
        f"## Car-like robots: one robot x {size['single_steps']} steps, {size['robots']} robots x {size['steps']} steps",
        "",
        "A car-like robot (`wmrdyn.CarLike`: rear-wheel drive, Ackermann steering, R = 0.06 m, wheelbase 0.5 m, half",
        "track 0.2 m, wheel mass 0.5 kg, spin inertia 2e-3 kg m^2, yaw inertia 1e-3 kg m^2) with constant wheel torques",
        "and a constant steering rate, RK4 at dt = 1e-3 s: one robot on the lecture's rigid body as chassis (torques",
        f"{tuple(CAR_TORQUES.tolist())} N m, steering rate {CAR_STEERING_RATE} rad/s), and a batch with per-robot chassis, torques and",
        "steering rates. The compiled kernel integrates the steering states and solves the KKT system as scalar",
        "arithmetic specialized to the layout; the single-robot Python path of before issue 9 (`legacy_python_path`,",
        "see the wheeled section) solves the KKT system per RK4 stage. MuJoCo's row is the rigid body's step loop of",
        "the one-robot table above (MuJoCo has no model of these wheels). Targets: one robot compiled >= 5x MuJoCo's",
        "Python step loop; the compiled batch >= 100x the Python path one robot at a time. The rows saving every 100th",
        "step and keeping the final state show what the recorded fields cost (B w + tau, kinetic energy, constraint",
        "forces and steering torques from the model's compiled `records` at the samples, wheel rates in NumPy);",
        "MuJoCo's loop records nothing.",
        "",
        "| contender | threads | robot-steps/s | vs MuJoCo mj_step loop | vs the Python path |",
        "| --- | --- | --- | --- | --- |",
    ]
    rows = list(single)
    if mj_step:
        rows.append(("MuJoCo mj_step in a Python loop (the rigid body, from the one-robot table)", 1, mj_step))
    for name, threads, rate in rows:
        vs_mj = _times(rate / mj_step) if mj_step else "n/a"
        L.append(f"| {name} | {threads} | {_fmt_rate(rate)} | {vs_mj} | {_times(rate / legacy)} |")
    L += ["", "| contender | threads | robot-steps/s | vs the Python path one at a time |", "| --- | --- | --- | --- |"]
    for name, threads, rate in batch:
        L.append(f"| {name} | {threads} | {_fmt_rate(rate)} | {_times(rate / legacy_batch)} |")
    compiled = next((r for name, _, r in single if name.endswith("compiled")), None)
    sparse = next((r for name, _, r in single if name.endswith("saved")), None)
    final = next((r for name, _, r in single if name.endswith("final state only")), None)
    best = max((r for name, _, r in batch if "compiled" in name), default=None)
    this_run = []
    if compiled and mj_step:
        this_run.append(
            f"one robot {compiled / mj_step:.1f}x MuJoCo's step loop with every sample and its recorded fields, "
            f"{sparse / mj_step:.1f}x saving every 100th step, {final / mj_step:.1f}x keeping the final state"
        )
    if best:
        this_run.append(f"the batch up to {best / legacy_batch:.0f}x the Python path")
    twin = results["twin gap"]
    L += [
        "",
        ("This run: " + ", ".join(this_run) + ". " if this_run else "")
        + f"Final pose of the one robot, |wmrdyn.simulate - Python path| after {min(size['single_steps'], size['legacy_steps'])} steps: "
        f"{results['single gap']:.1e} (must be <= 1e-9); |batch - Python path| over the poses and velocities of the robots run"
        f" both ways: {results['batch gap']:.1e}; |compiled - NumPy twin|: "
        + (f"n/a ({WHEELED_COMPILED['why']})" if twin is None else f"{twin:.1e}")
        + ".",
        "",
    ]
    return L


# -- closed loops: a controller compiled into the kernel ------------------------------------------

pd_controller = closed_loop_laws.pd_controller
assert closed_loop_laws.ROBOTS == SIZES["full"]["robots"]


def speed_closed_loop(size, threads_all):
    """Rows for the PD controller on BODY: a Python callable (the NumPy path) against numba.njit (in the kernel)."""
    steps, N, batch_steps, R, R_slow = size["single_steps"], size["robots"], size["steps"], size["repeats"], size["slow_repeats"]
    rows, batch, results = [], [], {}

    def one(tau, backend):
        return lambda: wmrdyn.simulate(BODY, duration=steps * DT, dt=DT, velocity=XI0, tau=tau, progress=False, backend=backend)

    sec, python = timed(one(pd_controller, "auto"), R_slow)
    rows.append(("wmrdyn.simulate, tau a Python callable (the NumPy path)", 1, steps / sec))
    results["gap"] = None
    if not WHEELED_COMPILED["on"]:
        return rows, batch, results
    sec, compiled = timed(one(closed_loop_laws.pd_controller_compiled, "numba"), R)
    rows.append(("wmrdyn.simulate, tau the same function under numba.njit (compiled into the kernel)", 1, steps / sec))
    results["gap"] = max(float(np.max(np.abs(getattr(compiled, n) - getattr(python, n)))) for n in ("pose", "velocity", "tau"))
    controller = closed_loop_laws.pd_controller_per_robot_compiled
    fleet = wmrdyn.RigidBody(np.full(N, float(BODY.mass)), float(BODY.inertia), BODY.centroid)  # N robots, one per gain
    work = N * batch_steps
    for save_every, label in ((1, "full trajectory"), (0, "final state only")):
        for threads in sorted({1, threads_all}):
            sec, _ = timed(lambda: wmrdyn.simulate_batch(fleet, duration=batch_steps * DT, dt=DT, velocity=XI0, tau=controller, save_every=save_every,
                                                         threads=threads, progress=False, backend="numba"), R)  # fmt: skip
            batch.append(
                (
                    f"wmrdyn simulate_batch, {N} robots, tau numba.njit f(t, pose, velocity, i) with per-robot gains, {label}",
                    threads,
                    work / sec,
                )
            )
    return rows, batch, results


def closed_loop_report(size, rows, batch, results):
    """The markdown section of the closed-loop rows."""
    python = rows[0][2]
    L = [
        f"## Closed loops: one robot x {size['single_steps']} steps, {size['robots']} robots x {size['steps']} steps",
        "",
        "The rigid body under a PD controller, tau(t, pose, velocity) = (2 (1 - u), -v, 0.5 (0.3 - psi) - 0.2 r),",
        "RK4 at dt = 1e-3 s: as a plain Python function through `wmrdyn.simulate` (which runs it on the NumPy path,",
        "once per RK4 stage), and as the same function under `numba.njit` through `wmrdyn.simulate(...,",
        'backend="numba")`, where it is compiled into the kernel (a closed loop; the warm-up call excludes the',
        "compile, or the load from the disk cache: the laws live in `benchmarks/closed_loop_laws.py`). The batch rows run a per-robot-gain controller",
        "f(t, pose, velocity, i) (robot i's speed gain 1 + i / 1000) through `simulate_batch`. Target: compiled >= 100x",
        "the Python callable.",
        "",
        "| contender | threads | robot-steps/s | vs the Python callable |",
        "| --- | --- | --- | --- |",
    ]
    for name, threads, rate in [*rows, *batch]:
        L.append(f"| {name} | {threads} | {_fmt_rate(rate)} | {_times(rate / python)} |")
    gap = results["gap"]
    if gap is None:
        L += ["", f"Compiled controllers: n/a ({WHEELED_COMPILED['why']}).", ""]
        return L
    best = max(r for _, _, r in batch)
    L += [
        "",
        f"This run: one robot {rows[1][2] / python:.0f}x the Python callable, the batch up to {best / python:.0f}x. Largest",
        f"|compiled - Python callable| over the poses, velocities and tau of the one-robot runs: {gap:.1e} (must be <= 1e-12).",
        "",
    ]
    return L


# -- accuracy and drift ---------------------------------------------------------------------------


def accuracy():
    """Position error of B after 10 s [m], for the torque-free and the forced case, at two steps."""
    table = []
    exact_free, _ = torque_free_motion(BODY, [10.0], (0, 0, 0), XI0)
    exact_forced, _ = constant_force_motion(BODY, [10.0], (0, 0, 0), XI0, TAU)
    rk45 = wmrdyn.simulate(BODY, duration=10.0, dt=1e-2, velocity=XI0, tau=TAU, method="rk45", rtol=1e-13, atol=1e-14,
                           coordinates="body", progress=False).pose[-1]  # fmt: skip
    for case, tau, exact in (("torque-free", np.zeros(3), exact_free[0]), ("forced", TAU, exact_forced[0])):
        for dt in (1e-2, 1e-3):
            n = int(round(10.0 / dt))
            row = {"case": case, "dt": dt}
            for name, coordinates in (("wmrdyn default (centroidal RK4)", "centroidal"), ("wmrdyn body-frame RK4", "body")):
                pose = wmrdyn.simulate(BODY, duration=10.0, dt=dt, velocity=XI0, tau=tau, coordinates=coordinates,
                                       progress=False).pose[-1]  # fmt: skip
                row[name] = float(np.linalg.norm(pose[:2] - exact[:2]))
            if mujoco is not None:
                pose = peers.mujoco_rollout(BODY, dt=dt, n_steps=n, pose=(0, 0, 0), velocity=XI0, tau=tau)[0][0]
                row["MuJoCo RK4"] = float(np.linalg.norm(pose[:2] - exact[:2]))
            table.append(row)
    reference_gap = float(np.linalg.norm(rk45[:2] - exact_forced[0, :2]))
    return table, reference_gap


def energy_drift(size):
    """max |T(t) - T(0)| / T(0) over torque-free motion sampled every drift_every steps."""
    steps, every = size["drift_steps"], size["drift_every"]
    T0 = float(BODY.kinetic_energy(XI0))
    out = {}
    for name, coordinates in (("wmrdyn default (centroidal RK4)", "centroidal"), ("wmrdyn body-frame RK4", "body")):
        run = wmrdyn.simulate_batch(BODY, duration=steps * DT, dt=DT, velocity=XI0, save_every=every, progress=False,
                                    coordinates=coordinates)  # fmt: skip
        T = BODY.kinetic_energy(run.velocity[0])
        out[name] = (float(np.max(np.abs(T - T0)) / T0), float(abs(T[-1] - T0) / T0))
    if mujoco is not None:
        from mujoco import rollout

        model = peers.mujoco_model(BODY, DT)
        state0 = peers.mujoco_state(model, (0, 0, 0), XI0)
        state, _ = rollout.rollout(model, mujoco.MjData(model), state0, np.zeros((1, 1, 3)), nstep=steps)
        qpos, qvel = state[0, every - 1 :: every, 1:4], state[0, every - 1 :: every, 4:7]
        T = BODY.kinetic_energy(wmrdyn.world_to_body_velocity(qpos, qvel))
        out["MuJoCo RK4"] = (float(np.max(np.abs(T - T0)) / T0), float(abs(T[-1] - T0) / T0))
    return out


def agreement(batch_results, single_results):
    """Largest |compiled - NumPy| over the batch and single runs (pose and velocity), or None."""
    if "fast" not in batch_results:
        return None
    gaps = []
    for res in (batch_results, single_results):
        for name in ("pose", "velocity"):
            gaps.append(float(np.max(np.abs(getattr(res["fast"], name) - getattr(res["numpy"], name)))))
    return max(gaps)


# -- the first run on a machine -------------------------------------------------------------------


def _cli_seconds(args, env, cwd):
    """Wall time [s] of ``python -m wmrdyn ARGS`` in a fresh process (imports included)."""
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "wmrdyn", *args], env=env, cwd=cwd, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    return time.perf_counter() - t0


def first_run(size):
    """Seconds of ``wmrdyn simulate`` on the built-in scenario: cold (empty Numba cache) and warm.

    The cold run gets an empty ``NUMBA_CACHE_DIR`` and no background compile (so that nothing else
    runs beside it); then the kernel is compiled into that cache (timed: what a job that waits for it
    pays once) and the warm runs load it. With ``first_runs = 0`` (smoke) the warm run uses the
    cache as it is and nothing is compiled.
    """
    with tempfile.TemporaryDirectory() as tmp:
        env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]),
                   NUMBA_CACHE_DIR=str(Path(tmp) / "numba-cache"), WMRDYN_BACKGROUND_COMPILE="0")  # fmt: skip
        args = ["simulate", "--out", str(Path(tmp) / "out"), "-q"]
        cold = _cli_seconds(args, env, tmp)
        compile_s = float("nan")
        if size["first_runs"] and HAVE_NUMBA:
            t0 = time.perf_counter()
            subprocess.run([sys.executable, "-c", _compile._COMMAND, "rigid body (centroidal)"], env=env, check=True,
                           stdout=subprocess.DEVNULL)  # fmt: skip
            compile_s = time.perf_counter() - t0
        else:
            env.pop("NUMBA_CACHE_DIR")
        warm = statistics.median(_cli_seconds(args, env, tmp) for _ in range(max(size["first_runs"], 1)))
    return cold, warm, compile_s


def first_run_report(cold, warm, compile_s):
    return [
        "## First run",
        "",
        "`wmrdyn simulate` on the built-in scenario (one robot, 10^4 RK4 steps, CSV and PNG written), wall",
        "time of the whole command in a fresh process. Cold: Numba's cache empty, so the job runs on the",
        "kernels' NumPy twin (the same numbers) instead of waiting for the compile (`wmrdyn.engine._compile`); warm:",
        "the kernel loaded from the cache. Target: cold at most twice warm.",
        "",
        "| run | seconds | vs warm |",
        "| --- | --- | --- |",
        f"| cold (empty cache) | {cold:.2f} | {cold / warm:.2f}x |",
        f"| warm (kernel cached), median | {warm:.2f} | 1x |",
        f"| (compiling the rigid-body kernel, what a job that waits pays once) | {compile_s:.1f} | |"
        if np.isfinite(compile_s)
        else "| (compile not timed in this run) | n/a | |",
        "",
    ]


# -- report ---------------------------------------------------------------------------------------


def _fmt_rate(x):
    return "n/a" if not np.isfinite(x) else f"{x:.3g}"


def _ratio_rows(rows, reference):
    """Markdown rows with a ratio column against ``reference(threads) -> rate``."""
    lines = []
    for name, threads, rate in rows:
        ref = reference(threads)
        ratio = f"{rate / ref:.3g}x" if ref and np.isfinite(rate) and not name.startswith("(") else ""
        lines.append(f"| {name} | {threads} | {_fmt_rate(rate)} | {ratio} |")
    return lines


def machine():
    cpu = platform.processor() or platform.machine()
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            cpu = next((ln.split(":", 1)[1].strip() for ln in fh if ln.startswith("model name")), cpu)
    except OSError:
        pass
    versions = [f"Python {platform.python_version()}", f"NumPy {np.__version__}"]
    if HAVE_NUMBA:
        versions.append(f"Numba {numba.__version__}")
    if mujoco is not None:
        versions.append(f"MuJoCo {mujoco.__version__}")
    if pinocchio is not None:
        versions.append(f"Pinocchio {pinocchio.__version__}")
    return f"{cpu}, {os.cpu_count()} logical CPUs, {platform.system()}; " + ", ".join(versions)


def wheeled_report(size, rows, gaps):
    """The markdown section of the wheeled rows: ratios to the single-robot Python path of the same preset."""
    python = {kind: rate for kind, name, _, rate in rows if "Python path" in name}
    L = [
        f"## Wheeled robots: {size['robots']} robots x {size['steps']} steps",
        "",
        "A differential drive and a mecanum platform (wheel mass 0.5 kg, spin inertia 2e-3 kg m^2, per-robot chassis",
        "mass, yaw inertia and centroid, constant random wheel torques per robot, RK4 at dt = 1e-3 s).",
        "`simulate_batch` runs them in the engine's compiled kernels, built from each model's description of itself",
        "(`wmrdyn.engine.kernel`), or in their NumPy twin. The reference is the single-robot Python path of before",
        "issue 9 (the old `wheeled_simulate.simulate_wheeled`, gone with the rewrite and reproduced as",
        "`legacy_python_path` in benchmarks/run.py: RK4 in Python, `WheeledRobot.forward_dynamics`, a KKT solve,",
        f"per stage), run on {size['wheeled_python_robots']} of the robots and scaled. `simulate_batch` records poses, velocities, B w,",
        "kinetic energy and wheel rates; the reference only the state.",
        "",
        "| contender | threads | robot-steps/s | vs the Python path one at a time |",
        "| --- | --- | --- | --- |",
    ]
    for kind, name, threads, rate in rows:
        ref = python.get(kind)
        ratio = "" if not (ref and np.isfinite(rate)) else (f"{rate / ref:.0f}x" if rate / ref >= 100 else f"{rate / ref:.3g}x")
        L.append(f"| {name} | {threads} | {_fmt_rate(rate)} | {ratio} |")
    twin, single = gaps
    L += [
        "",
        "Largest |batch - single-robot path| over the poses and velocities of the robots run both ways: "
        f"{single:.1e}; |compiled - NumPy twin|: " + (f"n/a ({WHEELED_COMPILED['why']})" if twin is None else f"{twin:.1e}") + ".",
        "",
    ]
    return L


def report(size, batch_rows, single_rows, acc, ref_gap, drift, gap, threads_all, seconds, wheeled=(), first=(), sections=()):
    rollout = {t: r for name, t, r in batch_rows if name.startswith("mujoco.rollout (RK4)")}
    mj_step = next((r for name, _, r in single_rows if name.startswith("MuJoCo mj_step")), None)
    full = {t: r for name, t, r in batch_rows if name == FULL}
    final = {t: r for name, t, r in batch_rows if name == FINAL}
    single_fast = next((r for name, _, r in single_rows if name.startswith("wmrdyn.simulate, compiled")), None)
    L = [
        "# Benchmarks",
        "",
        "Written by `python benchmarks/run.py` (rerun it to refresh this page; `--smoke` runs a tiny version).",
        f"Machine: {machine()}. Total run time {seconds:.0f} s.",
        "",
        "Speed is the median over repeats after a warm-up call (which excludes Numba's compile time), in",
        "robot-steps per second. Every contender runs the classical RK4 at dt = 1e-3 s on the lecture's",
        "rigid body (m = 12 kg, I_cz = 0.7 kg m^2, centroid (0.15, -0.08) m) with a constant body-frame tau.",
        "The MuJoCo model: slide x, slide y, hinge z at B, inertial at the centroid, three motors on a site at",
        "B with body-frame gears, integrator RK4 (`mujoco_xml` in tests/peers.py). The wmrdyn calls are the public",
        "API end to end (input checks, allocation of the saved arrays, the kinetic energy); `mujoco.rollout`",
        "gets its initial states prepared, and records the full state at every step, like `save_every=1`.",
        "",
        f"## {size['robots']} robots x {size['steps']} steps",
        "",
        "| contender | threads | robot-steps/s | vs mujoco.rollout, same threads |",
        "| --- | --- | --- | --- |",
        *_ratio_rows(batch_rows, lambda t: rollout.get(t)),
        "",
        f"## One robot x {size['single_steps']} steps",
        "",
        "| contender | threads | robot-steps/s | vs MuJoCo mj_step loop |",
        "| --- | --- | --- | --- |",
        *_ratio_rows(single_rows, lambda t: mj_step),
        "",
    ]
    if full and rollout and single_fast and mj_step:

        def ratios(ours):
            return ", ".join(f"{ours[t] / rollout[t]:.0f}x at {t} thread{'s' if t > 1 else ''}" for t in sorted(ours) if t in rollout)

        L += [
            "Targets: compiled batch >= 100x `mujoco.rollout` at equal threads (this run: final state only",
            f"{ratios(final)}; full trajectory {ratios(full)}), one robot >= 10x MuJoCo's Python step loop (this run:",
            f"{single_fast / mj_step:.0f}x). A full trajectory of {size['robots']} x {size['steps']} steps is"
            f" {7 * 8 * size['robots'] * (size['steps'] + 1) / 1e6:.0f} MB of float64; the memory-floor row shows",
            "what writing that much costs on this machine alone.",
            "",
        ]
    L += list(wheeled)
    for section in sections:
        L += list(section)
    L += list(first)
    L += [
        "## Accuracy",
        "",
        "Position error of B after 10 s [m], torque-free case against the closed form, forced case",
        f"(tau = {tuple(TAU.tolist())} in B) against `wmrdyn.model.closed_form.constant_force_motion` (yaw exact,",
        "centroid by Gauss-Legendre quadrature; it agrees with an RK45 run at rtol = 1e-13 to "
        f"{ref_gap:.1e} m, the RK45 run's own error). Initial xi0 = (0.8, -0.3, 2.0).",
        "",
    ]
    names = [k for k in acc[0] if k not in ("case", "dt")]
    L += ["| case | dt [s] | " + " | ".join(names) + " |", "| --- | --- |" + " --- |" * len(names)]
    for row in acc:
        L.append(f"| {row['case']} | {row['dt']:g} | " + " | ".join(f"{row[n]:.2e}" for n in names) + " |")
    L += [
        "",
        "The default integrator runs RK4 on the centroid's position and velocity in the inertial frame",
        "(with psi and r), where torque-free motion is linear and RK4 exact, and sums its updates with Kahan",
        'compensation; the body-frame RK4 is the lecture\'s state (eta, xi), `coordinates="body"`.',
        "",
        "## Energy drift",
        "",
        f"Torque-free motion, {size['drift_steps']:,} RK4 steps of {DT:g} s: relative change of the kinetic energy",
        f"T = 1/2 xi^T D xi, sampled every {size['drift_every']} steps.",
        "",
        "| integrator | max over the run | at the end |",
        "| --- | --- | --- |",
    ]
    for name, (worst, end) in drift.items():
        L.append(f"| {name} | {worst:.2e} | {end:.2e} |")
    L += [
        "",
        "## Agreement of the two wmrdyn paths",
        "",
        "Largest |compiled - NumPy| over the poses and velocities of the runs above: "
        + ("n/a (Numba missing)" if gap is None else f"{gap:.1e}")
        + ".",
        "",
    ]
    return "\n".join(L)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="a tiny run that checks the script and path agreement")
    parser.add_argument("--out", type=Path, default=None, help="where to write the report (default docs/benchmarks.md; none for --smoke)")
    parser.add_argument(
        "--baseline",
        default=compare.BASELINE,
        help=f"the revision of the section against the engine before issue 9 (default {compare.BASELINE}; none: skip it)",
    )
    args = parser.parse_args(argv)
    size = SIZES["smoke" if args.smoke else "full"]
    if args.smoke:
        WHEELED_COMPILED.update(on=False, why="the smoke run takes the NumPy twin for these rows")
    threads_all = max_threads()
    start = time.perf_counter()
    batch_rows, batch_results = speed_batch(size, threads_all)
    single_rows, single_results = speed_single(size)
    wheeled_rows, wheeled_results = speed_wheeled(size, threads_all)
    gaps = wheeled_gaps(wheeled_results)
    mj_step = single_results.get("mj_step")
    car_single, car_batch, car_results = speed_carlike(size, threads_all)
    loop_rows, loop_batch, loop_results = speed_closed_loop(size, threads_all)
    against = compare.section(size, threads_all, baseline=args.baseline, smoke=args.smoke, rounds=size["compare_rounds"],
                              repeats=size["repeats"], compiled=HAVE_NUMBA)  # fmt: skip
    acc, ref_gap = accuracy()
    drift = energy_drift(size)
    gap = agreement(batch_results, single_results)
    first = first_run_report(*first_run(size))
    for twin in (gaps[0], car_results["twin gap"]):
        if gap is not None and twin is not None:
            gap = max(gap, twin)
    skid = skid_steer.section(smoke=args.smoke, threads_all=threads_all)
    against_lfdm = lfdm.section(smoke=args.smoke, threads_all=threads_all)
    tracked = tracking.section(smoke=args.smoke, threads_all=threads_all)
    swept = sweep_bench.section(smoke=args.smoke) if _optional("distributed") and _optional("xarray") and _optional("zarr") else []
    firsts = first_result.section(smoke=args.smoke)
    sections = (carlike_report(size, car_single, car_batch, car_results, mj_step), closed_loop_report(size, loop_rows, loop_batch, loop_results),
                tracked, swept, skid, against_lfdm, firsts, against)  # fmt: skip
    text = report(size, batch_rows, single_rows, acc, ref_gap, drift, gap, threads_all, time.perf_counter() - start,
                  wheeled=wheeled_report(size, wheeled_rows, gaps), first=first, sections=sections)  # fmt: skip
    print(text)
    out = args.out if args.out is not None else (None if args.smoke else ROOT / "docs" / "benchmarks.md")
    if out is not None:
        out.parent.mkdir(parents=True, exist_ok=True)
        with atomic_path(out) as tmp:
            tmp.write_text(text + "\n", encoding="utf-8")
        print(f"\nwrote {out}", file=sys.stderr)
    if gap is not None and gap > 1e-12:
        print(f"error: the compiled and NumPy paths differ by {gap:.2e} (> 1e-12)", file=sys.stderr)
        return 1
    if gaps[1] > 1e-9:
        print(f"error: the wheeled batch and the single-robot path differ by {gaps[1]:.2e} (> 1e-9)", file=sys.stderr)
        return 1
    print(f"car-like robot, final pose |wmrdyn.simulate - single-robot Python path of before issue 9|: {car_results['single gap']:.2e}",
          file=sys.stderr)  # fmt: skip
    if not car_results["single gap"] <= 1e-9 or not car_results["batch gap"] <= 1e-9:
        print(f"error: the car-like runs and the single-robot Python path differ by {car_results['single gap']:.2e} (one robot) and "
              f"{car_results['batch gap']:.2e} (the batch) (> 1e-9)", file=sys.stderr)  # fmt: skip
        return 1
    if loop_results["gap"] is not None and not loop_results["gap"] <= 1e-12:
        print(f"error: the compiled controller and the Python callable differ by {loop_results['gap']:.2e} (> 1e-12)", file=sys.stderr)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
