"""wmrdyn's robots on tyres against UW-SBEL's LFDM, the low-fidelity vehicle models of
github.com/uwsbel/low-fidelity-dynamic-models (MIT): one section of ``benchmarks/run.py``'s report.

    python benchmarks/lfdm.py [--smoke] [--source DIR] [--write]

LFDM's source: ``--source DIR`` (a checkout, or a git repository to clone from), else the environment
variable ``LFDM_SOURCE``, else a clone in the cache folder, made from GitHub when the network allows (a
full run only; ``--smoke`` never goes to the network). Its CPU 11-DoF and 18-DoF models are built with
cmake and g++ into the cache folder (``--cache``, default ``~/.cache/wmrdyn/lfdm``), with LFDM's own
release flags (``-O3``), together with ``benchmarks/lfdm_driver.cpp``, a driver of ours that times LFDM's
step loop (``IntegrateStep`` of its half-implicit solver) without output. Without cmake, g++ or the source
the section says so and runs nothing. ``--smoke``: a run of seconds (wmrdyn on its NumPy twin), printed;
``--write``: the section replaces its own in docs/benchmarks.md.

The same work on both sides: an HMMWV from rest at dt = 1e-3 s for 5 s (the batch of 1000: its first
second), a constant drive and a steering angle held from t = 0, on one core (the batch also on two
threads). LFDM: the manoeuvre of its
demo_hmmwv_hi_step (throttle 0.5, steering 0.1 of the maximum, here from t = 0) on its HMMWV data
(TMeasy tyres). wmrdyn: the car-like robot and the single-track model (a rear ``FixedWheel`` and a front
``SteerableWheel`` on the centre line) of the same size and masses, on ``MagicFormula(10, 1.9, 1, 0.97)``
with the ``cg_height`` load transfer, 900 N m on each rear wheel (the car-like; 1800 N m on the single
track's one) and the front wheels at LFDM's steering angle, 0.0582 rad. Speed in vehicle-steps per
second: robots x steps over the median wall time of the repeats after a warm-up, the contenders taking
turns in each round of repeats (LFDM 3 repeats a round), so that they share the machine's load.
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import shutil
import statistics
import subprocess
import sys
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
DRIVER = Path(__file__).resolve().parent / "lfdm_driver.cpp"
URL = "https://github.com/uwsbel/low-fidelity-dynamic-models"
HEADING = "## Tyres against LFDM, the field's fast vehicle models"
DT = 1e-3
SIZES = {"full": dict(duration=5.0, batch_duration=1.0, robots=1000, repeats=7, batch_repeats=2, lfdm_repeats=3),
         "smoke": dict(duration=0.02, batch_duration=0.02, robots=3, repeats=1, batch_repeats=1, lfdm_repeats=1)}  # fmt: skip

# the HMMWV of LFDM's 11dof/data/json/HMMWV (vehicle.json, tmeasy.json)
MASS, YAW_INERTIA = 2097.85, 4519.0  # sprung mass [kg], yaw inertia [kg m^2]
FRONT, REAR = 1.6889, 1.6889  # centroid to the front and to the rear axle [m]
CG_HEIGHT, WHEEL_RADIUS, SPIN_INERTIA = 0.713, 0.4699, 6.5  # [m], [m], per wheel [kg m^2]
AXLE_MASS, HALF_TRACK = 139.133, 0.91  # unsprung mass per axle [kg]; the 18-DoF's track 1.82 m, halved
STEER = 0.1 * 0.582178801  # LFDM's steering input 0.1 of maxSteer [rad]
TORQUE = 900.0  # per driven rear wheel [N m]
LAW = (10.0, 1.9, 1.0, 0.97)  # MagicFormula(B, C, D, E), lateral the same


class Unavailable(Exception):
    """LFDM cannot be built or run here; the message says why."""


# -- LFDM: the source, the build, the run -----------------------------------------------------------


def _is_checkout(path: Path) -> bool:
    return (path / "wheeled_vehicle_models" / "11dof" / "dof11.cpp").is_file()


def _git(*args, timeout=300):
    return subprocess.run(["git", *args], capture_output=True, text=True, timeout=timeout)


def find_source(source, cache: Path, *, network: bool) -> Path:
    """The root of an LFDM checkout: ``source`` (or ``LFDM_SOURCE``) itself, a clone of it into ``cache``
    where it is a git repository without the files (a bare one), or a clone of GitHub's (``network``)."""
    given = source or os.environ.get("LFDM_SOURCE")
    if given:
        path = Path(given).expanduser().resolve()
        if _is_checkout(path):
            return path
        if _is_checkout(path.parent):  # the wheeled_vehicle_models folder itself
            return path.parent
        if shutil.which("git") and path.is_dir() and _git("--git-dir", str(path), "rev-parse", "HEAD").returncode == 0:
            clone = cache / f"source-{hashlib.sha256(str(path).encode()).hexdigest()[:12]}"
            if not _is_checkout(clone):
                shutil.rmtree(clone, ignore_errors=True)
                done = _git("clone", "--quiet", str(path), str(clone))
                if done.returncode != 0 or not _is_checkout(clone):
                    raise Unavailable(f"cloning the LFDM repository {path} failed: {done.stderr.strip()[-300:]}")
            return clone
        raise Unavailable(f"{path} (from {'--source' if source else 'LFDM_SOURCE'}) holds no LFDM source "
                          "(wheeled_vehicle_models/11dof/dof11.cpp) and is no git repository of it")  # fmt: skip
    clone = cache / "source-github"
    if _is_checkout(clone):
        return clone
    if not network:
        raise Unavailable(f"no LFDM source: pass --source DIR or set LFDM_SOURCE to a checkout of {URL} "
                          "(the smoke run does not clone it)")  # fmt: skip
    if not shutil.which("git"):
        raise Unavailable(f"no LFDM source and no git to clone {URL}: pass --source DIR or set LFDM_SOURCE")
    shutil.rmtree(clone, ignore_errors=True)
    try:
        done = _git("clone", "--quiet", "--depth", "1", URL, str(clone), timeout=180)
    except subprocess.TimeoutExpired:
        done = None
    if done is None or done.returncode != 0 or not _is_checkout(clone):
        shutil.rmtree(clone, ignore_errors=True)
        why = "timed out" if done is None else done.stderr.strip()[-300:]
        raise Unavailable(f"no LFDM source: cloning {URL} failed ({why}); pass --source DIR or set LFDM_SOURCE")
    return clone


def _project(src: Path) -> str:
    """The CMakeLists.txt that builds the driver against LFDM's CPU 11-DoF and 18-DoF sources."""
    w = (src / "wheeled_vehicle_models").as_posix()
    return f"""cmake_minimum_required(VERSION 3.10)
project(lfdm_bench LANGUAGES CXX)
set(CMAKE_CXX_STANDARD 17)
set(CMAKE_CXX_STANDARD_REQUIRED ON)
add_compile_options(-O3)  # LFDM's release flags (its CMakeLists.txt)
foreach(dof 11 18)
  add_executable(lfdm${{dof}} "{DRIVER.as_posix()}" "{w}/${{dof}}dof/dof${{dof}}.cpp"
                 "{w}/${{dof}}dof/dof${{dof}}_halfImplicit.cpp" "{w}/utils/utils.cpp")
  target_include_directories(lfdm${{dof}} PRIVATE "{w}/${{dof}}dof" "{w}/utils" "{w}/third_party")
endforeach()
target_compile_definitions(lfdm18 PRIVATE LFDM_18DOF)
"""


def _compiler() -> str:
    try:
        return subprocess.run(["g++", "--version"], capture_output=True, text=True, timeout=30).stdout.splitlines()[0]
    except (OSError, IndexError, subprocess.SubprocessError):
        return "g++"


def build(src: Path, cache: Path) -> dict:
    """{11: path, 18: path (where it built)} of the driver's executables, built once per source, driver and
    compiler into ``cache`` (cmake, then g++ through it)."""
    text = _project(src)
    key = hashlib.sha256()
    for part in [text, DRIVER.read_text(encoding="utf-8"), _compiler()]:
        key.update(part.encode())
    for dof in (11, 18):
        for name in (f"dof{dof}.cpp", f"dof{dof}.h", f"dof{dof}_halfImplicit.cpp", f"dof{dof}_halfImplicit.h"):
            key.update((src / "wheeled_vehicle_models" / f"{dof}dof" / name).read_bytes())
    here = cache / f"build-{key.hexdigest()[:16]}"
    exes = {dof: here / "build" / f"lfdm{dof}" for dof in (11, 18)}
    if not exes[11].is_file():
        (here / "project").mkdir(parents=True, exist_ok=True)
        (here / "project" / "CMakeLists.txt").write_text(text, encoding="utf-8")
        steps = [["cmake", "-S", str(here / "project"), "-B", str(here / "build"), "-DCMAKE_BUILD_TYPE=Release", "-DCMAKE_CXX_COMPILER=g++"],
                 ["cmake", "--build", str(here / "build"), "--parallel", "2", "--", "-k"]]  # fmt: skip
        for cmd in steps:
            done = subprocess.run(cmd, capture_output=True, text=True, timeout=900)
            if done.returncode != 0 and not exes[11].is_file():
                raise Unavailable(f"building LFDM failed ({' '.join(cmd[:2])}): {(done.stderr or done.stdout).strip()[-400:]}")
    return {dof: exe for dof, exe in exes.items() if exe.is_file()}


def run_lfdm(exe: Path, src: Path, dof: int, duration: float, repeats: int) -> dict:
    """The driver's JSON: steps, each repeat's seconds, the final (x, y, psi, u, v, r)."""
    data = src / "wheeled_vehicle_models" / f"{dof}dof" / "data" / "json" / "HMMWV"
    cmd = [str(exe), str(data / "vehicle.json"), str(data / "tmeasy.json"), repr(duration), str(repeats)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=600)
    if done.returncode != 0:
        raise Unavailable(f"LFDM's {dof}-DoF driver failed: {done.stderr.strip()[-300:]}")
    return json.loads(done.stdout.strip().splitlines()[-1])


# -- wmrdyn: the closest models -----------------------------------------------------------------------


def car_like(n: int = 1):
    """The car-like robot of LFDM's HMMWV (B at the rear axle; n robots, the same each)."""
    import wmrdyn

    return wmrdyn.CarLike(_chassis(n), WHEEL_RADIUS, FRONT + REAR, HALF_TRACK, wheel_mass=AXLE_MASS / 2, wheel_spin_inertia=SPIN_INERTIA,
                          ground=wmrdyn.MagicFormula(*LAW), cg_height=CG_HEIGHT)  # fmt: skip


def single_track(n: int = 1):
    """The single-track model of LFDM's HMMWV: one wheel per axle on the centre line, each with its
    axle's mass and both wheels' spin inertia."""
    import wmrdyn

    axle = dict(mass=AXLE_MASS, spin_inertia=2 * SPIN_INERTIA)
    wheels = [
        wmrdyn.FixedWheel((0.0, 0.0), 0.0, WHEEL_RADIUS, **axle),
        wmrdyn.SteerableWheel((FRONT + REAR, 0.0), 0.0, WHEEL_RADIUS, driven=False, **axle),
    ]
    return wmrdyn.WheeledRobot(_chassis(n), wheels, ground=wmrdyn.MagicFormula(*LAW), cg_height=CG_HEIGHT)


def _chassis(n: int):
    import wmrdyn

    if n == 1:
        return wmrdyn.RigidBody(MASS, YAW_INERTIA, (REAR, 0.0))
    return wmrdyn.RigidBody(np.full(n, MASS), np.full(n, YAW_INERTIA), np.tile([REAR, 0.0], (n, 1)))


def _inputs(robot) -> dict:
    torques = (TORQUE, TORQUE) if robot.n_inputs == 2 else (2 * TORQUE,)
    return dict(wheel_torques=torques, steering=[STEER], steering_rates=[0.0])


def ours(robot, duration: float, *, method="auto", batch=False, threads=None, backend="numba"):
    """One run from rest: ``simulate`` (its first and final samples) or ``simulate_batch`` (final state only)."""
    import wmrdyn

    steps = int(round(duration / DT))
    with warnings.catch_warnings():  # RK4 past the stable-step estimate: run as asked (the section says so)
        warnings.simplefilter("ignore", RuntimeWarning)
        if batch:
            return wmrdyn.simulate_batch(robot, duration=duration, dt=DT, method=method, save_every=0, threads=threads, progress=False,
                                         backend=backend, **_inputs(robot))  # fmt: skip
        return wmrdyn.simulate(
            robot, duration=duration, dt=DT, method=method, save_every=steps, progress=False, backend=backend, **_inputs(robot)
        )


def _load() -> float:
    try:
        return os.getloadavg()[0]
    except OSError:
        return float("nan")


def _seconds(fn) -> float:
    """Wall seconds of one call of ``fn``."""
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def evaluations(robot) -> dict:
    """Rate evaluations per step in the compiled kernel: RK4 4 (its stages); ROS2 2 (its stages) and,
    every ROS2_REFRESH-th step, one per stiff state (the forward-difference Jacobian), with constant
    inputs (no f_t); ``stiff``: the size of the Jacobian block (its LU's)."""
    from wmrdyn.engine.integrators import ROS2_REFRESH
    from wmrdyn.engine.kernel import stiff_states
    from wmrdyn.engine.simulate import describe

    dyn = describe(robot)
    ms = len(stiff_states(dyn))
    return {"rk4": 4, "ros2": 2 + ms / ROS2_REFRESH, "stiff": ms, "refresh": ROS2_REFRESH, "states": dyn.size}


# -- the section --------------------------------------------------------------------------------------


def section(smoke: bool = False, threads_all: int = 2, *, source=None, cache=None) -> list[str]:
    """The report's section: the rows, or a line saying why LFDM did not run."""
    L = [HEADING, ""]
    size = SIZES["smoke" if smoke else "full"]
    if cache is None:
        cache = Path(os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache") / "wmrdyn" / "lfdm"
    cache = Path(cache)
    missing = [tool for tool in ("cmake", "g++") if shutil.which(tool) is None]
    try:
        if missing:
            raise Unavailable(f"{' and '.join(missing)} not found: building LFDM needs cmake and g++ (e.g. apt-get install cmake g++)")
        cache.mkdir(parents=True, exist_ok=True)
        src = find_source(source, cache, network=not smoke)
        exes = build(src, cache)
        return L + _rows(src, exes, smoke, size, threads_all)
    except (Unavailable, OSError, subprocess.SubprocessError) as err:
        print(f"warning: LFDM did not run: {err}", file=sys.stderr)
        return L + [f"Not run: {err}.", ""]


def _rows(src, exes, smoke, size, threads_all) -> list[str]:
    from wmrdyn.engine.simulate import resolve_method

    D, DB, N, R = size["duration"], size["batch_duration"], size["robots"], size["repeats"]
    steps, batch_steps = int(round(D / DT)), int(round(DB / DT))
    backend = "numpy" if smoke else "numba"
    lfdm, ends = {dof: [] for dof in exes}, {}

    def time_lfdm():
        for dof, exe in exes.items():
            got = run_lfdm(exe, src, dof, D, size["lfdm_repeats"])
            lfdm[dof] += got["seconds"]
            ends[dof] = got["final"]

    load = [_load()]
    car, track, fleet = car_like(), single_track(), car_like(N)
    auto = {name: resolve_method(robot, DT) for name, robot in (("car-like", car), ("single-track", track))}
    # every contender, LFDM too, takes its turn in each round, so that a change in the machine's load hits them alike:
    # (label, threads, vehicle-steps, repeats, duration [s], the run of duration d)
    runs = []
    for name, robot in (("car-like", car), ("single-track", track)):
        for method in ("auto", "rk4"):
            label = f"auto (= {auto[name].upper()})" if method == "auto" else "RK4"
            runs.append((f"wmrdyn.simulate, {name}, one robot, {label}", 1, steps, R, D,
                         lambda d, robot=robot, method=method: ours(robot, d, method=method, backend=backend)))  # fmt: skip
    for threads in sorted({1, min(2, threads_all)}):
        th = threads if backend == "numba" else None
        runs.append((f"wmrdyn.simulate_batch, {N} car-like robots x {DB:g} s, auto (= {auto['car-like'].upper()}), final state only",
                     threads, N * batch_steps, size["batch_repeats"], DB, lambda d, th=th: ours(fleet, d, batch=True, threads=th, backend=backend)))  # fmt: skip
    for *_, fn in runs:
        fn(10 * DT)  # warm-up: the compile or the cache load
    times = [[] for _ in runs]
    for r in range(R):
        time_lfdm()
        for (_, _, _, repeats, duration, fn), seconds in zip(runs, times):
            if r < repeats:
                seconds.append(_seconds(lambda: fn(duration)))
    rows = [(label, threads, work / statistics.median(seconds)) for (label, threads, work, *_), seconds in zip(runs, times)]
    finals = {(name, method): ours(robot, D, method=method, backend=backend).pose[-1] for name, robot in (("car-like", car), ("single-track", track))
              for method in ("auto", "rk4")}  # fmt: skip
    load.append(_load())
    rates = {dof: steps / statistics.median(sec) for dof, sec in lfdm.items()}
    lfdm_rows = [(f"LFDM {dof}-DoF (TMeasy), half-implicit Euler, C++ step loop", 1, rates[dof]) for dof in sorted(rates)]
    base = rates[11]
    counts = {name: evaluations(robot) for name, robot in (("car-like", car), ("single-track", track))}
    L = [
        __doc__.split("\n\n")[3].replace("\n", " ").strip(),
        "",
        "| contender | threads | vehicle-steps/s | vs LFDM 11-DoF |",
        "| --- | --- | --- | --- |",
    ]
    L += [f"| {name} | {t} | {v:.3g} | {v / base:.3g}x |" for name, t, v in lfdm_rows + rows]
    gap = {name: float(np.max(np.abs(finals[(name, "rk4")][:2] - finals[(name, "auto")][:2]))) for name in ("car-like", "single-track")}

    def pose(p):
        return f"({p[0]:.3f} m, {p[1]:.3f} m, {p[2]:.4f} rad)"

    c, s = counts["car-like"], counts["single-track"]
    L += [
        "",
        f"After {D:g} s, (x, y, psi): LFDM 11-DoF {pose(ends[11])}"
        + (f", 18-DoF {pose(ends[18])}" if 18 in ends else "")
        + f"; wmrdyn car-like {pose(finals[('car-like', 'auto')])}, single-track {pose(finals[('single-track', 'auto')])}. "
        f"RK4 ends {gap['car-like']:.1g} m (car-like) and {gap['single-track']:.1g} m (single-track) from ROS2; it runs past the "
        "models' stable-step estimate, whose warning the benchmark silences.",
        "",
        f"The machine's load average (1 min) was {load[0]:.1f} at the start and {load[1]:.1f} at the end, on {os.cpu_count()} logical CPUs"
        + (
            "."
            if max(load) < 0.5 * (os.cpu_count() or 1)
            else ": other work shared the cores, so every row is slower than on an idle machine, the 2-thread row most."
        ),
        "",
        "How comparable the two are:",
        "",
        "- **Powertrain.** LFDM's HMMWV has an engine map (torque against crank speed, with losses), a torque "
        "converter (the crank's spin a state), a three-speed gearbox that shifts on engine speed and a "
        "four-wheel drive split; the throttle is its input. wmrdyn's robots take wheel torques: "
        f"{TORQUE:g} N m on each rear wheel of the car-like, {2 * TORQUE:g} N m on the single track's rear wheel.",
        "- **Tyres.** LFDM: TMeasy (Rill), piecewise polynomials of the combined slip (branches), six hypot, "
        "one atan2 and one tan per tyre, and the tyres' deflections as states. wmrdyn: Pacejka's magic "
        "formula on the friction ellipse, two atan and a sin per direction per tyre plus the slip angle's "
        "atan, and no tyre states.",
        f"- **States.** LFDM's 11-DoF: 13 continuous states (3-DoF chassis with its pose, 2 wheel spins, "
        f"2 x 2 tyre deflections, the crank); the 18-DoF adds roll and two more wheels. wmrdyn: the car-like "
        f"{c['states']} (pose, body velocity, the steering angle, 4 wheel spins), the single track "
        f"{s['states']} (pose, velocity, the steering angle, 2 spins).",
        "- **Load transfer.** LFDM: longitudinal, from the previous step's acceleration (the 18-DoF with its roll). "
        "wmrdyn: longitudinal and lateral, exact within each evaluation (a 2 x 2 solve).",
        f"- **Integrator.** LFDM: half-implicit (semi-implicit) Euler, order 1, one evaluation of the rate a step. "
        f"wmrdyn: ROS2 (order 2, L-stable; `auto` picks it here, the step being past the RK4 stable-step "
        f"estimate), {c['ros2']:.3g} evaluations a step on average for the car-like and {s['ros2']:.3g} for the "
        f"single track (its two stages, and every {c['refresh']}th step one per stiff state for the "
        f"forward-difference Jacobian and an LU of {c['stiff']} x {c['stiff']} and {s['stiff']} x {s['stiff']}, "
        f"whose factors the steps between reuse); RK4 {c['rk4']}.",
        "- **Code.** LFDM is C++ built with its own flags (`-O3`, no `-march`), its step called from C++; "
        "wmrdyn's rows are the public API from Python, each call's checks and allocations included, and "
        "its kernels compiled by Numba for the host CPU.",
        "",
    ]
    if smoke:
        L += ["(A smoke run: wmrdyn on its NumPy twin, a few steps; the numbers mean nothing.)", ""]
    return L


def write(lines: list[str], path: Path = ROOT / "docs" / "benchmarks.md") -> None:
    """Put the section in docs/benchmarks.md: in place of its own, else before the time to the first result."""
    text = path.read_text(encoding="utf-8")
    new = "\n".join(lines).rstrip("\n") + "\n\n"
    if HEADING in text:
        head, rest = text.split(HEADING, 1)
        tail = rest.split("\n## ", 1)
        text = head + new + ("## " + tail[1] if len(tail) > 1 else "")
    else:
        anchor = "## Time to the first result"
        text = text.replace(anchor, new + anchor, 1) if anchor in text else text.rstrip("\n") + "\n\n" + new
    from wmrdyn._files import atomic_path

    with atomic_path(path) as tmp:
        tmp.write_text(text, encoding="utf-8")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="a run of seconds (wmrdyn on its NumPy twin); never clones")
    parser.add_argument("--source", help="a checkout of LFDM (or a git repository of it); default $LFDM_SOURCE, else a clone")
    parser.add_argument("--cache", help="where LFDM is cloned and built (default ~/.cache/wmrdyn/lfdm)")
    parser.add_argument("--write", action="store_true", help="put the section into docs/benchmarks.md")
    args = parser.parse_args(argv)
    sys.path.insert(0, str(ROOT / "src"))
    from wmrdyn.engine.kernel import max_threads

    lines = section(smoke=args.smoke, threads_all=max_threads(), source=args.source, cache=args.cache)
    print("\n".join(lines))
    if args.write:
        if not args.smoke:
            lines = lines + [
                "This section was run on its own (`python benchmarks/lfdm.py --source DIR --write`), later than",
                "the rest of the page, on the same machine.",
                "",
            ]
        write(lines)
        print("\nwrote docs/benchmarks.md", file=sys.stderr)
    return 0


if __name__ == "__main__":
    sys.exit(main())
