"""The benchmark script runs (tiny sizes) and finds the compiled and NumPy paths in agreement, a compiled
controller in agreement with the same Python callable, and the car-like runs with the single-robot
Python path of before issue 9; the environments' benchmark runs. No timing is asserted: speed is measured
by benchmarks/run.py and benchmarks/envs.py, not tested."""

import importlib.util
import os
import re
import shutil
import subprocess
import sys
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_benchmark_smoke_run(tmp_path):
    out = tmp_path / "bench.md"
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    run = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "run.py"), "--smoke", "--out", str(out)],
                         capture_output=True, text=True, env=env, timeout=300)  # fmt: skip
    assert run.returncode == 0, run.stderr
    text = out.read_text(encoding="utf-8")
    assert text.strip() == run.stdout.strip()
    for heading in (
        "## 70 robots x 40 steps",
        "## One robot x 300 steps",
        "## Wheeled robots: 70 robots x 40 steps",
        "## Car-like robots: one robot x 300 steps, 70 robots x 40 steps",
        "## Closed loops: one robot x 300 steps, 70 robots x 40 steps",
        "## Against the engine before issue 9",
        "## First run",
        "## Accuracy",
        "## Energy drift",
        "## Time to the first result",
    ):
        assert heading in text
    # LFDM built and timed (LFDM_SOURCE given, or a clone cached), or a line that says why not
    peer = text.split("## Tyres against LFDM", 1)[1].split("\n## ", 1)[0]
    row = "| LFDM 11-DoF (TMeasy), half-implicit Euler, C++ step loop | 1 |"
    assert row in peer if os.environ.get("LFDM_SOURCE") else (row in peer or "Not run: " in peer)  # given its source, it runs
    # the comparison ran (on the NumPy twin, in a worktree removed afterwards), or says why not
    against = text.split("## Against the engine before issue 9", 1)[1].split("\n## ", 1)[0]
    assert "| row | before [robot-steps/s] | now [robot-steps/s] | now/before |" in against or "Not run: " in against
    car = re.search(r"\|wmrdyn.simulate - Python path\| after \d+ steps: (\S+) \(", text)
    assert car is not None and float(car.group(1)) <= 1e-9
    loop = re.search(r"\|compiled - Python callable\| over the poses, velocities and tau of the one-robot runs: (\S+) \(", text)
    assert loop is not None or "Compiled controllers: n/a" in text
    if loop is not None:
        assert float(loop.group(1)) <= 1e-12
    gap = re.search(r"Largest \|compiled - NumPy\| over the poses and velocities of the runs above: ([^.]+\.\de[+-]\d+|n/a[^.]*)", text)
    assert gap is not None
    if not gap.group(1).startswith("n/a"):
        assert float(gap.group(1)) <= 1e-12
    assert not list(tmp_path.glob(".bench.md.*"))  # written atomically, no leftovers


def test_lfdm_without_cmake_and_gpp_or_its_source_says_why_and_runs_nothing(tmp_path):
    """benchmarks/lfdm.py --smoke skips its section with a clear message: no cmake and g++ on the PATH, or a
    --source that holds no LFDM (nothing is built, nothing cloned)."""
    script, cache = str(ROOT / "benchmarks" / "lfdm.py"), str(tmp_path / "cache")
    env = {k: v for k, v in os.environ.items() if k != "LFDM_SOURCE"}
    bare = subprocess.run([sys.executable, script, "--smoke", "--cache", cache], capture_output=True, text=True,
                          env=dict(env, PATH=str(tmp_path)), timeout=120)  # fmt: skip
    assert bare.returncode == 0, bare.stderr
    assert "Not run: cmake and g++ not found: building LFDM needs cmake and g++" in bare.stdout
    if shutil.which("cmake") and shutil.which("g++"):
        empty = tmp_path / "empty"
        empty.mkdir()
        run = subprocess.run([sys.executable, script, "--smoke", "--source", str(empty), "--cache", cache], capture_output=True, text=True,
                             env=env, timeout=120)  # fmt: skip
        assert run.returncode == 0, run.stderr
        assert f"Not run: {empty.resolve()} (from --source) holds no LFDM source" in run.stdout
    assert not (tmp_path / "cache").exists() or not any((tmp_path / "cache").glob("build-*"))


def test_the_environments_benchmark_runs():
    """benchmarks/envs.py's smoke (8 environments for a few steps on the NumPy twin, in this process: a couple
    of seconds): its two tables, the rates against SyncVectorEnv and the physics, have a row per task."""
    pytest.importorskip("gymnasium")
    spec = importlib.util.spec_from_file_location("benchmark_envs", ROOT / "benchmarks" / "envs.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    lines = module.section(smoke=True)
    tables = "\n".join(lines).split("\n\n| task | ")[1:]
    assert [t.split(" | ", 2)[:2] for t in tables] == [["physics steps per action", "vector env, N = 8 [env-steps/s]"],
                                                        ["vector env [robot-steps/s]", "simulate_batch, one action [robot-steps/s]"]]  # fmt: skip
    for table in tables:
        rows = table.split("\n\n")[0].splitlines()
        assert [row.split(" | ")[0] for row in rows[2:]] == ["| GoToPose", "| PathTracking", "| SkidTurn"]
        assert all(row.count(" | ") == rows[0].count(" | ") + 1 for row in rows[2:])  # the header lost its "| task"
