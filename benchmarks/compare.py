"""The engine against itself before issue 9: the same public-API calls timed on a baseline revision and on this checkout.

    python benchmarks/compare.py [--baseline REV] [--smoke]   # the comparison alone (benchmarks/run.py
                                                             # runs it as one section of its report)

The baseline revision (default :data:`BASELINE`, the last commit before the engine's rewrite) is checked
out into a temporary git worktree, removed afterwards. Each workload is a call that exists in both
revisions (``wmrdyn.simulate_batch`` and ``wmrdyn.simulate`` of the rigid body and of two wheeled
presets, the sizes of run.py's rows), timed in a subprocess whose ``PYTHONPATH`` is the baseline's
``src`` or this checkout's: a warm-up call (which absorbs Numba's compile), then the median of the
repeats. Baseline and current subprocesses alternate, in alternating order, so that both share the
machine's noise; each rate is the median over the rounds.

This module is also the worker: ``python compare.py --worker JSON`` runs the workloads named in JSON
with whichever ``wmrdyn`` its ``PYTHONPATH`` gives, and prints their rates as JSON. It uses nothing
but the public API, and so defines the workloads that run.py's rows share (``BODY``, ``XI0``, ``DT``,
:func:`batch_tau`, :func:`wheeled_fleet`).
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

BASELINE = "4c7aac2"
"""The last commit before issue 9's rewrite of the engine."""

ROOT = Path(__file__).resolve().parents[1]

# -- the workloads, shared with run.py (public API only: they run on both revisions) ---------------


def _wmrdyn():
    import wmrdyn

    return wmrdyn


DT = 1e-3
XI0 = np.array([0.8, -0.3, 2.0])


def body():
    """The lecture's rigid body: m = 12 kg, I_cz = 0.7 kg m^2, centroid (0.15, -0.08) m."""
    return _wmrdyn().RigidBody(12.0, 0.7, (0.15, -0.08))


def batch_tau(N):
    """Constant random body-frame tau per robot of the rigid-body batch rows, shape (N, 3)."""
    return np.random.default_rng(0).normal(size=(N, 3))


def single_tau():
    """Constant random body-frame tau of the one-robot rows, shape (3,)."""
    return np.random.default_rng(1).normal(size=3)


def wheeled_fleet(kind, N):
    """(N robots of one preset with per-robot chassis, admissible xi0 (N, 3), wheel torques (N, n_inputs)).

    ``kind``: "differential drive", "mecanum" or "car-like" (the car-like fleet also gets constant
    steering rates, see run.py).
    """
    wmrdyn = _wmrdyn()
    rng = np.random.default_rng(2)
    chassis = wmrdyn.RigidBody(rng.uniform(8, 12, N), rng.uniform(0.4, 0.6, N), rng.uniform(-0.05, 0.05, (N, 2)))
    opts = dict(wheel_mass=0.5, wheel_spin_inertia=2e-3, wheel_yaw_inertia=1e-3)
    if kind == "differential drive":
        robot = wmrdyn.DifferentialDrive(chassis, 0.06, 0.2, **opts)
    elif kind == "mecanum":
        robot = wmrdyn.Mecanum(chassis, 0.05, 0.2, 0.15, **opts)
    elif kind == "car-like":
        robot = wmrdyn.CarLike(chassis, 0.06, 0.5, 0.2, **opts)
    else:
        raise ValueError(f"kind: expected differential drive, mecanum or car-like, got {kind!r}")
    S = robot.mobility_matrix()
    xi0 = np.broadcast_to(S @ (S.T @ XI0), (N, 3))  # XI0's admissible part
    return robot, xi0, 0.2 * rng.normal(size=(N, robot.n_inputs))


def workloads(size, threads_all):
    """The rows of the comparison: name -> (group, spec); a group's rows run in one subprocess.

    ``size`` is run.py's size dict (robots, steps, single_steps). Each spec names a model, a call and
    its size; :func:`_call` builds it.
    """
    N, steps, single = size["robots"], size["steps"], size["single_steps"]
    threads = sorted({1, threads_all})
    rows = {}
    for what, model in (("rigid body", "rigid"), ("differential drive", "differential drive"), ("mecanum", "mecanum")):
        for save_every, label in ((1, "full trajectory"), (0, "final state only")):
            group = f"{model}/{save_every}"
            for t in threads:
                rows[f"simulate_batch, {N} x {steps}, {what}, {label}"
                     + (f", {t} thread{'s' if t > 1 else ''}" if len(threads) > 1 else "")] = (
                    group, dict(model=model, call="batch", robots=N, steps=steps, save_every=save_every, threads=t))  # fmt: skip
        if model == "rigid":
            rows[f"simulate, one robot x {single}, rigid body"] = ("single", dict(model="rigid", call="single", steps=single))
    return rows


def _call(spec, backend):
    """The zero-argument call of one workload."""
    wmrdyn = _wmrdyn()
    steps = spec["steps"]
    duration = steps * DT
    if spec["call"] == "single":
        tau = single_tau()
        return lambda: wmrdyn.simulate(body(), duration=duration, dt=DT, velocity=XI0, tau=tau, progress=False, backend=backend)
    N = spec["robots"]
    kw = dict(duration=duration, dt=DT, save_every=spec["save_every"], threads=spec["threads"], progress=False, backend=backend)
    if spec["model"] == "rigid":
        model, kw["velocity"], kw["tau"] = body(), XI0, batch_tau(N)
    else:
        model, kw["velocity"], kw["wheel_torques"] = wheeled_fleet(spec["model"], N)
    if backend == "numpy":
        kw.pop("threads")
    return lambda: wmrdyn.simulate_batch(model, **kw)


def work(spec):
    """Robot-steps of one call."""
    return spec.get("robots", 1) * spec["steps"]


def worker(job) -> dict:
    """Time the workloads of ``job`` (a dict: specs, repeats, backend) with the wmrdyn on sys.path."""
    wmrdyn = _wmrdyn()
    rates = {}
    for name, spec in job["specs"].items():
        fn = _call(spec, job["backend"])
        fn()  # warm-up: Numba's compile or cache load
        times = []
        for _ in range(job["repeats"]):
            t0 = time.perf_counter()
            fn()
            times.append(time.perf_counter() - t0)
        rates[name] = work(spec) / statistics.median(times)
    return {"wmrdyn": str(Path(wmrdyn.__file__).resolve()), "rates": rates}


# -- the driver ----------------------------------------------------------------------------------


class Unavailable(Exception):
    """The comparison cannot run here (no git, no such revision, a worker failed): the reason."""


def _git(*args, check=True):
    return subprocess.run(["git", "-C", str(ROOT), *args], capture_output=True, text=True, check=check)


def _run_worker(src: Path, job: dict, timeout: float) -> dict:
    env = dict(os.environ, PYTHONPATH=str(src), WMRDYN_BACKGROUND_COMPILE="0")
    proc = subprocess.run([sys.executable, str(Path(__file__).resolve()), "--worker", json.dumps(job)],
                          capture_output=True, text=True, env=env, cwd=str(src.parent), timeout=timeout)  # fmt: skip
    if proc.returncode != 0:
        tail = (proc.stderr.strip().splitlines() or ["(no output)"])[-1]
        raise Unavailable(f"the worker on {src} failed: {tail}")
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    if not out["wmrdyn"].startswith(str(src.resolve())):
        raise Unavailable(f"the worker on {src} imported {out['wmrdyn']} instead")
    return out["rates"]


def compare(size, threads_all, *, baseline=BASELINE, rounds=5, repeats=7, backend="numba", grouped=True,
            timeout=1800.0) -> tuple[str, dict, dict]:  # fmt: skip
    """(baseline's commit, rates before, rates now) of :func:`workloads`, rates in robot-steps/s.

    ``grouped``: one subprocess per group of rows (alternating baseline and current for each group);
    False runs every row of a revision in one subprocess per round. Raises :class:`Unavailable`
    where git or the revision is missing or a worker fails.
    """
    if shutil.which("git") is None:
        raise Unavailable("git is not installed")
    found = _git("rev-parse", "--verify", "--quiet", f"{baseline}^{{commit}}", check=False)
    if found.returncode != 0:
        raise Unavailable(f"revision {baseline!r} is not in this repository")
    commit = found.stdout.strip()
    rows = workloads(size, threads_all)
    groups: dict[str, dict] = {}
    for name, (group, spec) in rows.items():
        groups.setdefault(group if grouped else "all", {})[name] = spec
    before: dict[str, list] = {name: [] for name in rows}
    now: dict[str, list] = {name: [] for name in rows}
    with tempfile.TemporaryDirectory(prefix="wmrdyn-baseline-") as tmp:
        tree = Path(tmp) / "tree"
        added = _git("worktree", "add", "--detach", "--quiet", str(tree), commit, check=False)
        if added.returncode != 0:
            raise Unavailable(f"git worktree add failed: {added.stderr.strip()}")
        try:
            sources = {"before": tree / "src", "now": ROOT / "src"}
            for specs in groups.values():
                job = dict(specs=specs, repeats=repeats, backend=backend)
                for r in range(rounds):
                    for which in ("before", "now") if r % 2 == 0 else ("now", "before"):
                        rates = _run_worker(sources[which], job, timeout)
                        for name, rate in rates.items():
                            (before if which == "before" else now)[name].append(rate)
        finally:
            _git("worktree", "remove", "--force", str(tree), check=False)
            _git("worktree", "prune", check=False)
    median = statistics.median
    return commit, {k: median(v) for k, v in before.items()}, {k: median(v) for k, v in now.items()}


def report(result, *, baseline, smoke, rounds, repeats):
    """The markdown section: ``result`` is what :func:`compare` returned, or the reason it did not run."""
    L = [
        "## Against the engine before issue 9",
        "",
        "The same public-API calls (`wmrdyn.simulate_batch` and `wmrdyn.simulate`, RK4 at dt = 1e-3 s, the",
        "workloads of the rows above: constant random tau or wheel torques per robot, per-robot chassis for",
        "the wheeled presets) timed on the engine before its rewrite (a git worktree of the revision below)",
        "and on this checkout, each in its own subprocess (`benchmarks/compare.py`): a warm-up call that",
        f"absorbs Numba's compile, then the median of {repeats} repeat{'s' if repeats > 1 else ''}; baseline and current subprocesses",
        f"alternate so that they share the machine's noise, each rate the median over {rounds} round{'s' if rounds > 1 else ''}.",
        "Target: every row at least 0.9x before (within 10%, or better).",
        "",
    ]
    if isinstance(result, str):
        return L + [f"Not run: {result}.", ""]
    commit, before, now = result
    L += [f"Baseline: `{commit[:10]}` (`--baseline {baseline}`)."
          + (" Smoke run: the NumPy twin at tiny sizes, so that nothing compiles; these ratios mean nothing."
             if smoke else ""), "",
          "| row | before [robot-steps/s] | now [robot-steps/s] | now/before |", "| --- | --- | --- | --- |"]  # fmt: skip
    for name in before:
        L.append(f"| {name} | {before[name]:.3g} | {now[name]:.3g} | {now[name] / before[name]:.2f}x |")
    ratios = [now[k] / before[k] for k in before]
    worst = min(ratios)
    L += ["", f"This run: now/before from {worst:.2f}x to {max(ratios):.2f}x"
          + ("" if smoke else (" (target met)." if worst >= 0.9 else f" (target missed: {sum(x < 0.9 for x in ratios)} rows below 0.9x).")), ""]  # fmt: skip
    return L


def section(size, threads_all, *, baseline=BASELINE, smoke=False, rounds=5, repeats=7, compiled=True):
    """The report's section; in a smoke run the NumPy twin at one round with every row in one subprocess.

    ``compiled``: whether Numba is there (without it only the smoke run's NumPy comparison runs).
    """
    if not baseline or baseline.lower() == "none":
        return report("`--baseline none`", baseline=baseline, smoke=smoke, rounds=rounds, repeats=repeats)
    if not (compiled or smoke):
        return report("Numba is missing or disabled", baseline=baseline, smoke=smoke, rounds=rounds, repeats=repeats)
    if smoke:
        rounds, repeats, threads_all = 1, 1, 1
    try:
        result = compare(size, threads_all, baseline=baseline, rounds=rounds, repeats=repeats,
                         backend="numpy" if smoke else "numba", grouped=not smoke)  # fmt: skip
    except (Unavailable, subprocess.SubprocessError, OSError, ValueError) as err:
        print(f"warning: the comparison against {baseline} did not run: {err}", file=sys.stderr)
        result = str(err)
    return report(result, baseline=baseline, smoke=smoke, rounds=rounds, repeats=repeats)


def main(argv=None):
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--worker", help=argparse.SUPPRESS)
    parser.add_argument("--baseline", default=BASELINE, help=f"the revision to compare against (default {BASELINE}; none: skip)")
    parser.add_argument("--smoke", action="store_true", help="tiny sizes on the NumPy twin (checks the plumbing)")
    args = parser.parse_args(argv)
    if args.worker is not None:
        print(json.dumps(worker(json.loads(args.worker))))
        return 0
    sys.path.insert(0, str(ROOT / "src"))
    from wmrdyn.engine.kernel import max_threads

    size = dict(robots=70, steps=40, single_steps=300) if args.smoke else dict(robots=1000, steps=1000, single_steps=10_000)
    print("\n".join(section(size, max_threads(), baseline=args.baseline, smoke=args.smoke)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
