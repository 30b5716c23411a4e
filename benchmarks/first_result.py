#!/usr/bin/env python
"""Time to the first result: what a user waits for, a whole ``wmrdyn simulate`` of a template and a Python
``simulate`` call, for each model family (the rigid body, every preset, on ideal rolling and on tyre
laws) and each controller.

    python benchmarks/first_result.py            # every row (several minutes: each row compiles its kernels once)
    python benchmarks/first_result.py --smoke    # one row, short (checks the script)
    python benchmarks/first_result.py --rows 6,7,8 --cli-only --repeat 3   # some rows, the command alone, medians

Each row is timed in fresh processes:

- **cold**: an empty kernel folder (``WMRDYN_KERNEL_DIR``), as on a new machine or after an upgrade. The
  run takes ``backend="auto"``: a job small enough for the NumPy twin runs there while a detached
  process compiles the kernel (``wmrdyn.engine._compile``);
- **compile**: how long that detached compile took (what a job too large for the twin waits, once per
  machine and library version);
- **warm**: a new process with the kernel folder as the cold run left it (the CLI's: the median of three, one in the smoke run);
- **again**: in the warm process, the same run with new inputs, or for a controller new gains and
  another reference (a new object), which compiles nothing.

The CLI rows time the whole command (imports, CSV and PNG included); the Python rows time the
``simulate`` call alone (the import of wmrdyn, about 0.5 s, is left out).
"""

from __future__ import annotations

import argparse
import json
import math
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT / "src"))

from wmrdyn.io.scenario import template  # noqa: E402

TRACKING = """
[controller]
type = "tracking"
k = [2.0, 8.0, 4.0]
kv = 10.0

[controller.reference]
type = "figure-eight"
size = 2.0
period = 20.0
"""
COMPUTED_TORQUE = """
[controller]
type = "computed-torque"
kp = [4.0, 4.0, 9.0]
kd = [4.0, 4.0, 6.0]

[controller.reference]
type = "circle"
radius = 1.0
speed = 0.5
"""
PID = """
[controller]
type = "velocity-pid"
kp = [30.0, 30.0, 6.0]
ki = [60.0, 60.0, 12.0]
velocity = [0.5, 0.0, 0.4]
"""
PURE_PURSUIT = """
[controller]
type = "pure-pursuit"
lookahead_time = 0.5
kp = 20.0
ki = 10.0

[controller.reference]
type = "circle"
centre = [0.0, 2.0]
radius = 2.0
speed = 0.8
phase = -1.5707963267948966
"""
POSE_REGULATION = """
[controller]
type = "pose-regulation"
goal = [1.5, 1.0, 1.5707963267948966]
kv = 10.0
"""
TURN_IN_PLACE = """
[controller]
type = "turn-in-place"
heading = 2.0
"""


def _ground(law: str) -> str:
    return {"linear": '\n[ground]\nmodel = "linear"\nlongitudinal_stiffness = 2000.0\ncornering_stiffness = 2000.0\n',
            "magic-formula": '\n[ground]\nmodel = "magic-formula"\nB = 10.0\nC = 1.9\nD = 1.0\nE = 0.97\n',
            "coulomb": '\n[ground]\nmodel = "coulomb"\nfriction = 0.6\n'}[law]  # fmt: skip


def _without_input(text: str) -> str:
    """A template with its [input] table removed (a controller sets the input)."""
    out, skip = [], False
    for line in text.splitlines():
        if line.strip().startswith("["):
            skip = line.strip() == "[input]"
        if not skip:
            out.append(line)
    return "\n".join(out) + "\n"


def _with_simulation(text: str, **values) -> str:
    lines = []
    for line in text.splitlines():
        key = line.split("=")[0].strip()
        if key in values:
            line = f"{key} = {values[key]!r}".replace("'", '"')
        lines.append(line)
    return "\n".join(lines) + "\n"


def cases(smoke: bool) -> list[tuple[str, str]]:
    """(label, scenario text) of every row."""
    rows = [("rigid body", template("rigid-body")), ("differential drive", template("differential-drive")),
            ("mecanum", template("mecanum")), ("omni3", template("omni3")), ("car-like", template("car-like")),
            ("custom layout (castor)", template("custom"))]  # fmt: skip
    mecanum_on = _with_simulation(template("mecanum"), method="ros2", dt=1e-3)
    rows += [(f"mecanum on {law}", mecanum_on + _ground(law)) for law in ("linear", "magic-formula", "coulomb")]
    # a differential drive on tyres needs its centroid on the axle (the preset has no castor)
    drive_on = _with_simulation(template("differential-drive"), method="ros2", dt=1e-3).replace(
        "centroid = [0.08, 0.0]", "centroid = [0.0, 0.0]"
    )
    rows += [("differential drive on linear", drive_on + _ground("linear")),
             ("car-like on magic-formula", _with_simulation(template("car-like"), method="ros2", dt=1e-3) + _ground("magic-formula")),
             ("skid-steer on coulomb", template("skid-steer"))]  # fmt: skip
    rows += [("differential drive + tracking", _without_input(template("differential-drive")) + TRACKING),
             ("mecanum + computed torque", _without_input(template("mecanum")) + COMPUTED_TORQUE),
             ("rigid body + velocity PID", _without_input(template("rigid-body")) + PID),
             ("car-like + pure pursuit", _without_input(template("car-like")) + PURE_PURSUIT),
             ("differential drive + pose regulation", _without_input(template("differential-drive")) + POSE_REGULATION),
             ("skid-steer on coulomb + turn in place", _without_input(template("skid-steer")) + TURN_IN_PLACE)]  # fmt: skip
    if smoke:
        rows = [rows[0]]
        rows = [(label, _with_simulation(text, duration=0.2)) for label, text in rows]
    return rows


_PYTHON = """
import json, sys, time
t0 = time.perf_counter()
import wmrdyn
from wmrdyn.io.scenario import load_scenario
t1 = time.perf_counter()
sc = load_scenario(sys.argv[1])
t2 = time.perf_counter()
wmrdyn.simulate(sc.robot, **sc.simulation_options(), progress=False)
t3 = time.perf_counter()
again = load_scenario(sys.argv[2])  # other inputs, or other gains and reference: a new object
t4 = time.perf_counter()
wmrdyn.simulate(again.robot, **again.simulation_options(), progress=False)
t5 = time.perf_counter()
print(json.dumps({"import": t1 - t0, "first": t3 - t2, "again": t5 - t4}))
"""


def _variant(text: str) -> str:
    """The same structure with other inputs, or other gains and another reference size."""
    return (text.replace("kv = 10.0", "kv = 14.0").replace("size = 2.0", "size = 3.0").replace("kp = [4.0, 4.0, 9.0]", "kp = [5.0, 5.0, 8.0]")
            .replace("radius = 1.0", "radius = 1.5").replace("velocity = [0.5, 0.0, 0.4]", "velocity = [0.3, 0.0, 0.2]")
            .replace("0.3, 0.3", "0.35, 0.3").replace("[3.0, 3.0]", "[3.5, 3.0]").replace("lookahead_time = 0.5", "lookahead_time = 0.6")
            .replace("radius = 2.0", "radius = 2.5").replace("heading = 2.0", "heading = 1.5").replace("goal = [1.5, 1.0", "goal = [1.0, 1.5"))  # fmt: skip


def _wait_for_background(before: float, limit: float = 600.0) -> float:
    """Wait until no background compile of wmrdyn holds a lock; returns when the last lock went [s since epoch]."""
    tmp = Path(tempfile.gettempdir())
    end = time.time() + limit
    while time.time() < end:
        if not [p for p in tmp.glob("wmrdyn-compile-*.lock") if p.stat().st_mtime >= before - 1.0]:
            return time.time()
        time.sleep(0.1)
    raise RuntimeError("a background compile ran past its limit")


def _env(folder: Path, background: bool = True) -> dict:
    # the background compile as a user has it by default (the test suite turns it off for itself)
    return dict(
        os.environ,
        WMRDYN_KERNEL_DIR=str(folder),
        WMRDYN_BACKGROUND_COMPILE="1" if background else "0",
        PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]),
    )


def _cli(path: Path, env: dict, out: Path) -> float:
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "wmrdyn", "simulate", str(path), "--out", str(out), "-q"], env=env, check=True,
                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)  # fmt: skip
    return time.perf_counter() - t0


def _python(path: Path, variant: Path, env: dict) -> dict:
    out = subprocess.run([sys.executable, "-c", _PYTHON, str(path), str(variant)], env=env, check=True, capture_output=True, text=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def measure(label: str, text: str, work: Path, *, one_folder: bool = False, kinds=("cli", "python")) -> dict:
    """The row of one case (see the module). ``one_folder`` (the smoke run): the Python rows use the
    CLI's kernel folder, and no background compile starts (every run takes the NumPy twin; the compile
    column is n/a): the smoke checks the script, and the suite's own tests time no compile. ``kinds``:
    ``("cli",)`` leaves the Python columns out (n/a)."""
    work.mkdir(parents=True, exist_ok=True)
    path, variant = work / "scenario.toml", work / "variant.toml"
    path.write_text(text, encoding="utf-8")
    variant.write_text(_variant(text), encoding="utf-8")
    row = {"label": label, "python cold": math.nan, "python warm": math.nan, "python again": math.nan}
    for kind in kinds:
        folder = work / f"kernels-{'cli' if one_folder else kind}"
        env = _env(folder, background=not one_folder)
        before = time.time()
        t_cold = _cli(path, env, work / "out") if kind == "cli" else _python(path, variant, env)["first"]
        ended = time.time()
        done = ended if one_folder else _wait_for_background(before)
        row[f"{kind} cold"] = t_cold
        row[f"{kind} compile"] = float("nan") if one_folder else done - ended
        if kind == "cli":
            row["cli warm"] = statistics.median(_cli(path, env, work / "out") for _ in range(1 if one_folder else 3))  # the smoke: once
        else:
            warm = _python(path, variant, env)
            row["python warm"], row["python again"] = warm["first"], warm["again"]
    return row


def _seconds(value: float, digits: int = 1) -> str:
    return "n/a" if math.isnan(value) else f"{value:.{digits}f}"


def median_row(rows: list[dict]) -> dict:
    """The median of each column over repeated measurements of one row."""
    out = {"label": rows[0]["label"]}
    for key in rows[0]:
        if key != "label":
            values = [r[key] for r in rows if not math.isnan(r[key])]
            out[key] = statistics.median(values) if values else math.nan
    return out


def report(rows: list[dict]) -> list[str]:
    L = [
        "## Time to the first result",
        "",
        "`python benchmarks/first_result.py`: what a user waits for, in fresh processes. *cold*: an empty kernel",
        'folder (a new machine, or a new library version), `backend="auto"`: a job small enough for the NumPy',
        "twin runs there while a detached process compiles the kernel; *compile*: how long that detached",
        "compile took (what a job too large for the twin waits, once per machine); *warm*: a new process",
        "with the kernel cached; *again*: the same structure with new inputs (a controller: new gains and",
        "another reference, a new object) in the warm process. CLI: the whole `wmrdyn simulate` of the",
        "template (imports, CSV and PNG included); Python: the `simulate` call alone.",
        "",
        "| model | CLI cold [s] | CLI warm [s] | compile [s] | Python cold [s] | Python warm [s] | Python again [s] |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for r in rows:
        L.append(f"| {r['label']} | {r['cli cold']:.2f} | {r['cli warm']:.2f} | {_seconds(r['cli compile'])} | {_seconds(r['python cold'], 2)} | "
                 f"{_seconds(r['python warm'], 3)} | {_seconds(r['python again'], 3)} |")  # fmt: skip
    return L + [""]


def section(smoke: bool = False, *, start: int = 0, before=(), rows=None, cli_only: bool = False, repeat: int = 1) -> list[str]:
    """The markdown section: the rows from ``start`` on (or the rows of index ``rows``) measured now,
    after the rows ``before`` (dicts printed by an earlier run, one JSON object a line on stderr);
    ``repeat`` times each, the median of each column (each time a new empty kernel folder)."""
    kinds = ("cli",) if cli_only else ("cli", "python")
    with tempfile.TemporaryDirectory() as tmp:
        out = list(before)
        for k, (label, text) in enumerate(cases(smoke)):
            if k < start or (rows is not None and k not in rows):
                continue
            runs = [measure(label, text, Path(tmp) / f"case{k}-{i}", one_folder=smoke, kinds=kinds) for i in range(repeat)]
            for run in runs:
                print(json.dumps(run), file=sys.stderr, flush=True)
            out.append(median_row(runs))
    return report(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="one short row: checks the script")
    parser.add_argument("--start", type=int, default=0, help="measure the rows from this one on (default 0)")
    parser.add_argument("--before", type=Path, help="the rows before --start: the JSON lines an earlier run printed on stderr")
    parser.add_argument(
        "--rows", type=lambda text: {int(k) for k in text.split(",")}, help="measure only these rows (indices from 0, comma-separated)"
    )
    parser.add_argument("--cli-only", action="store_true", help="time the command alone (the Python columns n/a)")
    parser.add_argument("--repeat", type=int, default=1, help="measure each row this many times, each column's median (default 1)")
    args = parser.parse_args(argv)
    before = [json.loads(line) for line in args.before.read_text().splitlines() if line.startswith("{")] if args.before else []
    print("\n".join(section(args.smoke, start=args.start, before=before, rows=args.rows, cli_only=args.cli_only, repeat=args.repeat)))
    return 0


if __name__ == "__main__":
    sys.exit(main())
