"""A systematic, deterministic rerun of issue 20's hostile-input mutations: valid inputs, mutated one
field at a time with hostile values, on every surface the issue names.

- scenario files: each key of ``[ground]`` (coulomb, linear, magic-formula), of ``[controller]`` and
  ``[controller.reference]`` (tracking, computed-torque, velocity-pid), of ``[simulation]`` and
  ``[initial]``;
- sweep tables: the ``[sweep]`` settings and the swept keys' ranges (parsed only, with two runs end to end);
- identify logs: a small valid CSV mutated cell by cell and column by column, and the command's options;
- ``wmrdyn animate``'s options on a tiny trajectory;
- the API: ``simulate``, the tyre laws, the controllers, the references, ``linearize`` and ``discretize``.

Every mutant must either succeed with finite outputs, or be refused with exactly one line (exit 2, or 1
for a documented runtime failure) that names the mutated field; never a traceback, an "internal error",
or a Python warning's text on stderr (the API's mutants run under ``warnings.simplefilter("error")``).
Nothing here is random without a fixed seed. The CLI runs in-process, short, on the NumPy twin.

Defects this rerun found, fixed, and kept here as mutants: ``Line``/``Circle`` with ``speed = 5e-324``
(accepted, then "the simulation overflowed ... a smaller dt may help"); controller gains of 1e308 (accepted,
then a non-finite law naming no gain) and ``derivative_bandwidth = []`` (a raw NumPy TypeError);
``simulate(method=[])`` (unhashable list), ``backend=`` or ``progress=`` an array (NumPy's truth-value
error) and ``wheel_torques`` of two rows (blamed on ``model``); a sweep's first-sample error that named
the first swept key instead of the one at fault, and a grid too large that named no key; ``identify
--mass`` that makes the estimate unphysical, and ``--window`` longer than the log, named as the API's
``window =`` or not at all.
"""

from __future__ import annotations

import copy
import json
import math
import re
import tomllib
import warnings

import numpy as np
import pytest

import wmrdyn
from wmrdyn.io.cli import main
from wmrdyn.io.scenario import template

NAN, INF = math.nan, math.inf
HUGE = "<10**5 entries>"  # stands for [1.0] * 10**5 (kept out of the test ids and the parametrization)

# the hostile values of a scenario key (TOML can hold each of them)
HOSTILE = [
    ("zero", 0), ("minus-one", -1), ("denormal", 5e-324), ("1e308", 1e308), ("-1e308", -1e308), ("1e13", 1e12 * 10),
    ("nan", NAN), ("inf", INF), ("-inf", -INF), ("text", "x"), ("true", True), ("empty-list", []), ("three", [1.0, 1.0, 1.0]),
    ("table", {"a": 1.0}), ("huge-list", HUGE),
]  # fmt: skip
SCALARS = [h for h in HOSTILE if not isinstance(h[1], (list, dict)) and h[1] is not HUGE]


def value_of(v):
    return [1.0] * 10**5 if v is HUGE else copy.deepcopy(v)


# -- a small TOML writer (the scenario's tables, one sub-table [controller.reference]) -----------------------


def _toml_value(v) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):
        return "nan" if math.isnan(v) else "inf" if v == INF else "-inf" if v == -INF else repr(v)
    if isinstance(v, str):
        return json.dumps(v)
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    if isinstance(v, dict):
        return "{ " + ", ".join(f"{json.dumps(k)} = {_toml_value(x)}" for k, x in v.items()) + " }"
    raise TypeError(v)  # pragma: no cover


def dumps(data: dict) -> str:
    lines = []

    def table(name, t):
        lines.append(f"[{name}]")
        subs = [(k, v) for k, v in t.items() if k == "reference" and isinstance(v, dict) and "type" in v]
        lines.extend(f"{json.dumps(k)} = {_toml_value(v)}" for k, v in t.items() if (k, v) not in subs)
        for k, v in subs:
            table(f"{name}.{k}", v)

    for name, t in data.items():
        table(name, t)
    return "\n".join(lines) + "\n"


# -- the valid scenarios -----------------------------------------------------------------------------------


def _base(name: str, **simulation) -> dict:
    data = tomllib.loads(template(name))
    data["simulation"].update(simulation)
    return data


def _controlled(name: str, controller: dict, **simulation) -> dict:
    data = _base(name, **simulation)
    del data["input"]
    data["controller"] = controller
    return data


def _drive_on(ground: dict) -> dict:  # a differential drive on tyres: its centroid on the axle
    data = _base("differential-drive", duration=0.02, dt=1e-3, method="ros2")
    data["robot"]["centroid"] = [0.0, 0.0]
    data["ground"] = ground
    return data


SCENARIOS = {
    "skid-coulomb": lambda: _base("skid-steer", duration=0.02),
    "dd-linear": lambda: _drive_on(
        {"model": "linear", "longitudinal_stiffness": 2000.0, "cornering_stiffness": 2000.0, "friction": 0.8, "min_speed": 0.1}
    ),  # fmt: skip
    "dd-magic": lambda: _drive_on(
        {"model": "magic-formula", "B": 10.0, "C": 1.9, "D": 1.0, "E": 0.97, "lateral": [8.0, 1.3, 0.9, -0.5], "min_speed": 0.1}
    ),  # fmt: skip
    "dd": lambda: _base("differential-drive", duration=0.05),
    "tracking": lambda: _controlled(
        "differential-drive",
        {
            "type": "tracking",
            "k": [2.0, 8.0, 4.0],
            "kv": 10.0,
            "reference": {"type": "figure-eight", "centre": [0.0, 0.0], "size": 2.0, "period": 20.0},
        },
        duration=0.05,
    ),  # fmt: skip
    "tracking-line": lambda: _controlled(
        "differential-drive",
        {"type": "tracking", "reference": {"type": "line", "start": [0.0, 0.0], "heading": 0.0, "speed": 0.5}},
        duration=0.05,
    ),  # fmt: skip
    "computed-torque": lambda: _controlled(
        "mecanum",
        {
            "type": "computed-torque",
            "kp": [4.0, 4.0, 9.0],
            "kd": [4.0, 4.0, 6.0],
            "reference": {"type": "circle", "centre": [0.0, 0.0], "radius": 1.0, "speed": 0.5, "phase": 0.0},
        },
        duration=0.05,
    ),  # fmt: skip
    "velocity-pid": lambda: _controlled(
        "rigid-body",
        {
            "type": "velocity-pid",
            "kp": [30.0, 30.0, 6.0],
            "ki": [60.0, 60.0, 12.0],
            "kd": [0.0, 0.0, 0.0],
            "derivative_bandwidth": 50.0,
            "velocity": [0.5, 0.0, 0.4],
            "feedforward": False,
        },
        duration=0.05,
    ),  # fmt: skip
}

# (scenario, table path, key, entry index or None): the fields mutated
FIELDS = [
    *[("skid-coulomb", ("ground",), k, None) for k in ("model", "friction", "slip_speed", "combined")],
    *[("dd-linear", ("ground",), k, None) for k in ("model", "longitudinal_stiffness", "cornering_stiffness", "friction", "min_speed")],
    *[("dd-magic", ("ground",), k, None) for k in ("B", "C", "D", "E", "lateral", "min_speed")],
    ("dd-magic", ("ground",), "lateral", 2),
    *[("tracking", ("controller",), k, None) for k in ("type", "k", "kv")],
    ("tracking", ("controller",), "k", 1),
    *[("tracking", ("controller", "reference"), k, None) for k in ("type", "centre", "size", "period")],
    *[("tracking-line", ("controller", "reference"), k, None) for k in ("start", "heading", "speed")],
    *[("computed-torque", ("controller",), k, None) for k in ("kp", "kd")],
    ("computed-torque", ("controller",), "kd", 2),
    *[("computed-torque", ("controller", "reference"), k, None) for k in ("centre", "radius", "speed", "phase")],
    *[("velocity-pid", ("controller",), k, None) for k in ("kp", "ki", "kd", "derivative_bandwidth", "velocity", "feedforward")],
    ("velocity-pid", ("controller",), "velocity", 0),
    *[("dd", ("simulation",), k, None) for k in ("duration", "dt", "method", "save_every")],
    *[("skid-coulomb", ("simulation",), k, None) for k in ("duration", "dt")],
    *[("dd", ("initial",), k, None) for k in ("pose", "velocity")],
    ("dd", ("initial",), "pose", 2),
    ("dd", ("initial",), "velocity", 0),
    ("skid-coulomb", ("initial",), "velocity", 1),
]


def _field_name(path, key, index) -> str:
    return f"[{'.'.join(path)}] {key}" + ("" if index is None else f"[{index}]")


SCENARIO_MUTANTS = [
    pytest.param(scenario, path, key, index, value, id=f"{scenario}:{_field_name(path, key, index)}={label}")
    for scenario, path, key, index in FIELDS
    for label, value in (HOSTILE if index is None else SCALARS)
]


@pytest.fixture(autouse=True)
def numpy_twin(monkeypatch):
    """Every run on the NumPy twin: nothing compiles (a kernel in the cache would be used as well)."""
    import wmrdyn.engine._compile as compile_

    monkeypatch.setattr(compile_, "pick_backend", lambda *args, **kwargs: "numpy")


def no_leak(err: str) -> None:
    assert "Traceback" not in err and "internal error" not in err, err
    assert "Warning" not in err, err  # a Python warning's category (RuntimeWarning, ...): the CLI's own say "warning:"


def refusal(code: int, err: str, command: str) -> str:
    """The one line of a refused command (exit 2, or 1 for a runtime failure)."""
    no_leak(err)
    lines = err.strip().splitlines()
    assert code in (1, 2) and len(lines) == 1, (code, err)
    assert lines[0].startswith(f"wmrdyn {command}: {'error' if code == 2 else 'failed'}: "), lines[0]
    return lines[0]


def names(line: str, *fields: str) -> bool:
    return any(f in line for f in fields)


def finite_csv(path) -> np.ndarray:
    table = np.genfromtxt(path, delimiter=",", skip_header=1, ndmin=2)
    assert table.size and np.all(np.isfinite(table)), path
    return table


@pytest.mark.parametrize("scenario, path, key, index, value", SCENARIO_MUTANTS)
def test_a_scenario_mutant_runs_finite_or_is_refused_naming_the_field(tmp_path, capsys, scenario, path, key, index, value):
    data = SCENARIOS[scenario]()
    table = data
    for name in path:
        table = table[name]
    assert key in table or key in ("save_every", "combined"), (scenario, path, key)  # (optional keys the template leaves out)
    if index is None:
        table[key] = value_of(value)
    else:
        table[key][index] = value_of(value)
    file = tmp_path / "s.toml"
    file.write_text(dumps(data), encoding="utf-8")
    out = tmp_path / "o"
    code = main(["simulate", str(file), "--out", str(out), "--no-plot", "-q"])
    stdout, err = capsys.readouterr()
    if code == 0:
        no_leak(err)
        assert all(line.startswith("wmrdyn simulate: warning: ") for line in err.strip().splitlines()), err
        finite_csv(out / "trajectory.csv")
        return
    line = refusal(code, err, "simulate")
    field = _field_name(path, key, None)
    assert names(line, field, f"{field}[", *_ALSO.get((path, key), ())), line
    assert not (out / "trajectory.csv").exists()


# where a value is refused against another field, the message names both (e.g. dt against duration)
_ALSO = {
    (("simulation",), "duration"): ("duration=", "[simulation] dt"),
    (("controller", "reference"), "type"): ("[controller.reference] type",),
}


# -- sweep tables: parsed (their design), not run ------------------------------------------------------------

SWEEP_BASE = _base("rigid-body", duration=0.05, dt=1e-3)
GRID = {"robot.mass": [8.0, 9.0, 10.0, 11.0], "initial.velocity[0]": {"linspace": [0.0, 1.5, 4]}, "chunk_size": 5}
RANDOM = {"design": "random", "samples": 8, "seed": 1, "robot.mass": {"uniform": [8.0, 12.0]},
          "robot.inertia": {"normal": [0.5, 0.01]}, "initial.velocity[1]": {"geomspace": [0.1, 1.0, 3]}}  # fmt: skip

# (base, key, entry path or None, values): the [sweep] fields mutated
SWEEP_FIELDS = [
    ("grid", "design", None), ("grid", "chunk_size", None), ("grid", "save_every", None), ("grid", "path_samples", None),
    ("random", "samples", None), ("random", "seed", None), ("random", "chunk_size", None),
    ("grid", "robot.mass", None), ("grid", "robot.mass", 0),
    ("grid", "initial.velocity[0]", None), *[("grid", "initial.velocity[0]", ("linspace", i)) for i in range(3)],
    ("random", "robot.mass", ("uniform", 0)), ("random", "robot.mass", ("uniform", 1)),
    ("random", "robot.inertia", ("normal", 0)), ("random", "robot.inertia", ("normal", 1)),
    *[("random", "initial.velocity[1]", ("geomspace", i)) for i in range(3)],
]  # fmt: skip
SWEEP_EXTRA = [  # values beyond the scalars: sizes at and past the limits
    ("2**21", 2**21),
    ("2**24", 2**24),
    ("2**63", 2**63 - 1),
    ("-2**63", -(2**63)),
    ("1.5", 1.5),
]


def _sweep_mutants():
    for base, key, entry in SWEEP_FIELDS:
        values = HOSTILE + SWEEP_EXTRA if entry is None else SCALARS + SWEEP_EXTRA[:2]
        for label, value in values:
            where = key if entry is None else f"{key}{[entry] if isinstance(entry, int) else list(entry)}"
            yield pytest.param(base, key, entry, value, id=f"{base}:{where}={label}")
    # keys that name no field, or a field badly
    for key in ("robot.nonexistent", "robot.mass[0]", "robot", "nosuch.mass", "", "initial.velocity[3]", "initial.velocity[-1]",
                "simulation.duration", "simulation.dt", "simulation.method", "simulation.save_every", "ground.friction", "sweep.seed"):  # fmt: skip
        yield pytest.param("grid", key, None, [1.0, 2.0], id=f"grid:key {key!r}")


SWEEP_MUTANTS = list(_sweep_mutants())


@pytest.mark.parametrize("base, key, entry, value", SWEEP_MUTANTS)
def test_a_sweep_table_mutant_gives_a_finite_design_or_names_the_key(base, key, entry, value):
    pytest.importorskip("xarray")
    from wmrdyn.io.sweep import SweepError, parse_sweep

    data = copy.deepcopy(SWEEP_BASE)
    data["sweep"] = copy.deepcopy(GRID if base == "grid" else RANDOM)
    if entry is None:
        data["sweep"][key] = value_of(value)
    elif isinstance(entry, int):
        data["sweep"][key][entry] = value_of(value)
    else:
        data["sweep"][key][entry[0]][entry[1]] = value_of(value)
    data = tomllib.loads(dumps(data))  # what a file holds
    start = _reset_peak_memory()
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("error")
            design = parse_sweep(data, source="s.toml")
    except SweepError as exc:
        text = str(exc)
        assert "\n" not in text and "Traceback" not in text
        # the key, or chunk_size where the mutant's samples do not fit the base's chunk_size = 5
        assert names(text, key if key != "" else "''", "chunk_size"), text
        return
    finally:
        grown = _peak_memory() - start if start is not None else 0
    assert grown < 1024 * 2**20, f"parsing the sweep took {grown / 2**20:.0f} MiB more"  # bounded by MAX_SAMPLES
    assert 1 <= design.n_samples <= 2**21 and design.chunk_size >= 1
    for values in design.values.values():
        assert np.all(np.isfinite(np.asarray(values, dtype=float)))


def _status_kib(field: str) -> int:
    with open("/proc/self/status", encoding="ascii") as fh:
        return next(int(line.split()[1]) for line in fh if line.startswith(field + ":"))


def _reset_peak_memory() -> int | None:
    """The resident memory [bytes] now, with the peak reset to it (Linux's clear_refs 5); None elsewhere."""
    try:
        with open("/proc/self/clear_refs", "w", encoding="ascii") as fh:
            fh.write("5")
        return _status_kib("VmRSS") * 1024
    except (OSError, StopIteration):  # pragma: no cover - not Linux
        return None


def _peak_memory() -> int:
    return _status_kib("VmHWM") * 1024


def _sweep_file(tmp_path, table: str):
    text = re.sub(r"^duration = [0-9.]+", "duration = 0.05", template("rigid-body"), count=1, flags=re.M)
    path = tmp_path / "s.toml"
    path.write_text(text + "\n[sweep]\n" + table, encoding="utf-8")
    return path


@pytest.mark.parametrize("table, field", [
    ('"robot.mass" = [1e-3, 1e12]\n"initial.velocity[0]" = [-1e6, 1e6]\n"initial.pose[2]" = [1e12]\n', None),  # admissible extremes
    ('"robot.mass" = [8.0, 5e-324]\n', "robot.mass"),  # refused before a cluster starts
    ('chunk_size = 0\n"robot.mass" = [8.0, 9.0]\n', "chunk_size"),
])  # fmt: skip
def test_a_hostile_sweep_end_to_end(tmp_path, capsys, monkeypatch, table, field):
    pytest.importorskip("distributed")
    pytest.importorskip("xarray")
    import wmrdyn.io.sweep as sweep_module

    monkeypatch.setattr(sweep_module, "_backend", lambda: "numpy")
    store = tmp_path / "r.zarr"
    code = main(["sweep", str(_sweep_file(tmp_path, table)), "--out", str(store), "--workers", "1", "-q"])
    _, err = capsys.readouterr()
    if field is None:  # the admissible extremes run, to finite results
        assert code == 0, err
        no_leak(err)
        import xarray as xr

        with xr.open_zarr(store) as ds:
            for name in ("final_pose", "final_velocity", "final_kinetic_energy"):
                assert np.all(np.isfinite(ds[name].values)), name
        return
    line = refusal(code, err, "sweep")
    assert names(line, field), line
    assert not store.exists()


# -- identify logs ------------------------------------------------------------------------------------------

COLUMNS = ["t", "u", "v", "r", "Fx", "Fy", "Mz"]


@pytest.fixture(scope="module")
def log_rows():
    """A rigid body's 4 s log (401 rows) under a multisine, with white velocity noise of a fixed seed, as text cells."""
    from wmrdyn.identification import multisine

    body = wmrdyn.RigidBody(12.0, 0.4, (0.08, -0.03))
    log = wmrdyn.simulate(body, duration=4.0, dt=1e-3, save_every=10, tau=multisine(4.0, [10.0, 10.0, 0.6], offset=[3.0, 0.0, 0.0]),
                          velocity=(0.5, 0.0, 0.2), backend="numpy", progress=False)  # fmt: skip
    velocity = log.velocity + 1e-3 * np.random.default_rng(7).standard_normal(log.velocity.shape)
    table = np.column_stack([log.t, velocity, log.tau])
    return [[f"{x:.17g}" for x in row] for row in table]


def _write_log(path, header, rows, prefix=""):
    path.write_text(prefix + ",".join(header) + "\n" + "".join(",".join(r) + "\n" for r in rows), encoding="utf-8")
    return path


CELL_VALUES = [("nan", "nan"), ("inf", "inf"), ("-inf", "-inf"), ("text", "x"), ("empty", ""), ("1e308", "1e308"), ("denormal", "5e-324")]
CELL_ROWS = [0, 1, 200, 400]


def _log_mutants():
    for column in COLUMNS:
        for row in CELL_ROWS:
            for label, value in CELL_VALUES:
                yield pytest.param(("cell", column, row, value), id=f"cell {column}[{row}]={label}")
        yield pytest.param(("drop", column), id=f"column {column} removed")
        yield pytest.param(("duplicate", column), id=f"column {column} duplicated")
        yield pytest.param(("rename", column), id=f"column {column} renamed")
    for row in (0, 200, 400):
        yield pytest.param(("short-row", row), id=f"row {row} one cell short")
        yield pytest.param(("long-row", row), id=f"row {row} one cell long")
        yield pytest.param(("blank-row", row), id=f"row {row} blank")
    yield pytest.param(("header-only",), id="header only")
    yield pytest.param(("empty",), id="empty file")
    yield pytest.param(("bom",), id="byte-order mark")
    yield pytest.param(("one-row",), id="one row")
    yield pytest.param(("reversed-time",), id="time reversed")
    yield pytest.param(("constant-time",), id="time constant")


@pytest.mark.parametrize("mutation", list(_log_mutants()))
def test_an_identify_log_mutant_fits_finite_or_is_refused_naming_the_column(tmp_path, capsys, log_rows, mutation):
    header, rows, prefix = list(COLUMNS), copy.deepcopy(log_rows), ""
    kind, *what = mutation
    field = None
    if kind == "cell":
        column, row, value = what
        rows[row][COLUMNS.index(column)] = value
        field = column
    elif kind == "drop":
        (column,) = what
        i = header.index(column)
        header.pop(i)
        rows = [r[:i] + r[i + 1 :] for r in rows]
        field = column
    elif kind == "duplicate":
        (column,) = what
        i = header.index(column)
        header.append(column)
        rows = [r + [r[i]] for r in rows]
        field = column
    elif kind == "rename":
        (column,) = what
        header[header.index(column)] = column + "_"
        field = column
    elif kind in ("short-row", "long-row", "blank-row"):
        (row,) = what
        rows[row] = rows[row][:-1] if kind == "short-row" else rows[row] + ["1.0"] if kind == "long-row" else []
        field = ("row", "line", "column")
    elif kind == "header-only":
        rows = []
    elif kind == "empty":
        header = []
    elif kind == "bom":
        prefix = "\ufeff"
    elif kind == "one-row":
        rows = rows[:1]
    elif kind == "reversed-time":
        rows = rows[::-1]
        field = "t"
    elif kind == "constant-time":
        for r in rows:
            r[0] = "1.0"
        field = "t"
    path = _write_log(tmp_path / "log.csv", header, rows, prefix)
    code = main(["identify", str(path)])
    out, err = capsys.readouterr()
    if code == 0:
        no_leak(err)
        assert all(line.startswith("wmrdyn identify: warning: ") for line in err.strip().splitlines()), err
        assert not re.search(r"\b(nan|inf)\b", out, re.I), out
        return
    line = refusal(code, err, "identify")
    if field is not None:
        fields = field if isinstance(field, tuple) else (f"column {field}", f"columns {field}", f", {field}", f"{field},", f" {field}:",
                                                         f"({field})", f"column {COLUMNS.index(field) + 1}")  # fmt: skip
        assert names(line, *fields), line


OPTIONS = [
    ("--mass", ["0", "-1", "5e-324", "1e308", "1e13", "nan", "inf", "x", "", "1e-12", "12"]),
    ("--wheel-spin-inertia", ["0", "-1", "5e-324", "1e308", "nan", "inf", "x", "", "0.01"]),
    ("--window", ["0", "-1", "5e-324", "1e308", "1e-3", "nan", "inf", "x", "", "100", "0.5"]),
    ("--polyorder", ["0", "-1", "1", "11", "2", "10", "3.0", "1e1", "x", "", "99999999999999999999"]),
]


def _main_or_usage(args, capsys, option):
    """``main(args)``: (exit code, stdout, stderr), or None after checking argparse's usage error (exit 2,
    the usage, then one line naming ``option``, no traceback)."""
    try:
        code = main(args)
    except SystemExit as exc:
        _, err = capsys.readouterr()
        no_leak(err)
        assert exc.code == 2 and option in err.strip().splitlines()[-1], err
        return None
    out, err = capsys.readouterr()
    return code, out, err


@pytest.mark.parametrize("option, value", [pytest.param(o, v, id=f"{o}={v!r}") for o, vs in OPTIONS for v in vs])
def test_an_identify_option_mutant_fits_finite_or_is_refused_naming_it(tmp_path, capsys, log_rows, option, value):
    path = _write_log(tmp_path / "log.csv", COLUMNS, log_rows)
    args = ["identify", str(path), option, value]
    if option == "--wheel-spin-inertia":  # only a wheeled robot's log takes it
        dd = tmp_path / "dd.toml"
        dd.write_text(template("differential-drive"), encoding="utf-8")
        args += ["--scenario", str(dd)]
    ran = _main_or_usage(args, capsys, option)
    if ran is None:
        return
    code, out, err = ran
    if code == 0:
        no_leak(err)
        assert all(line.startswith("wmrdyn identify: warning: ") for line in err.strip().splitlines()), err
        assert not re.search(r"\b(nan|inf)\b", out, re.I), out
        return
    line = refusal(code, err, "identify")
    assert names(line, option, "--scenario", "column"), line


# -- animate options ---------------------------------------------------------------------------------------

ANIMATE = [
    ("--fps", ["0", "-1", "5e-324", "1e308", "nan", "inf", "x", "", "1e-9", "1001", "51", "50"]),
    ("--speed", ["0", "-1", "5e-324", "1e-300", "1e308", "nan", "inf", "x", "", "1e-6", "1e12"]),
    ("--save-every", ["0", "-1", "1e3", "1.5", "x", "", "9007199254740993", "1000000"]),
    ("--out", ["a.txt", "a", "nofolder/a.gif", ".", "a.GIF"]),
]


@pytest.fixture(scope="module")
def tiny(tmp_path_factory):
    path = tmp_path_factory.mktemp("animate") / "tiny.toml"
    text = re.sub(r"^duration = [0-9.]+", "duration = 0.1", template("rigid-body"), count=1, flags=re.M)
    path.write_text(text, encoding="utf-8")
    return path


@pytest.mark.parametrize("option, value", [pytest.param(o, v, id=f"{o}={v!r}") for o, vs in ANIMATE for v in vs])
def test_an_animate_option_mutant_writes_or_is_refused_naming_it(tmp_path, capsys, tiny, monkeypatch, option, value):
    monkeypatch.chdir(tmp_path)
    gif = tmp_path / "a.gif"
    args = ["animate", str(tiny), "-q"] + (["--out", str(gif)] if option != "--out" else []) + [option, value]
    ran = _main_or_usage(args, capsys, option)
    if ran is None:
        return
    code, out, err = ran
    if code == 0:
        no_leak(err)
        assert err == "" and out == ""
        written = gif if option != "--out" else tmp_path / value
        assert written.is_file() and written.stat().st_size > 0
        return
    line = refusal(code, err, "animate")
    assert names(line, option), line
    assert not gif.exists()


# -- API arguments --------------------------------------------------------------------------------------------

API_VALUES = [
    ("zero", 0.0), ("minus-one", -1.0), ("denormal", 5e-324), ("1e308", 1e308), ("-1e308", -1e308), ("1e13", 1e13),
    ("nan", NAN), ("inf", INF), ("text", "x"), ("true", True), ("none", None), ("empty", []), ("three", [1.0, 1.0, 1.0]),
    ("nan-vector", [NAN, 0.0, 0.0]), ("matrix", np.ones((2, 2))), ("object", object()),
]  # fmt: skip

BODY = wmrdyn.RigidBody(10.0, 0.5, (0.05, 0.0))
DRIVE = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(8.0, 0.25, (0.08, 0.0)), 0.06, 0.18, wheel_mass=0.4, wheel_spin_inertia=7.2e-4)
POSE, VELOCITY = (0.1, -0.2, 0.3), (0.4, 0.0, 0.1)


def _finite(x) -> None:
    arrays = x if isinstance(x, tuple) else (x,)
    for a in arrays:
        a = np.asarray(a, dtype=float)
        assert np.all(np.isfinite(a)), a


def _simulated(traj):
    _finite((traj.pose, traj.velocity, traj.tau, traj.t))


def _tyre(law):
    _finite(law.forces(0.05, 0.02, 100.0))


def _reference(ref):
    _finite(ref.at(np.array([0.0, 1.0, 7.5])))


def _controller(ctrl):
    _finite(ctrl(0.5, np.array(POSE), np.array(VELOCITY)))


def _control():
    import wmrdyn.control as control

    return control


def _simulate(**kw):
    args = dict(duration=0.02, dt=1e-3, tau=(1.0, 0.5, 0.1), backend="numpy", progress=False)
    if ("rtol" in kw or "atol" in kw) and "method" not in kw:  # the tolerances of the method that takes them
        args["method"] = "rk45"  # (on "auto" every value would be refused alike, as an option it takes none of)
    return wmrdyn.simulate(BODY, **{**args, **kw})


# name -> (the call with one argument replaced, the arguments replaced, the check of a result)
API = {
    "simulate": (
        _simulate,
        ["duration", "dt", "pose", "velocity", "tau", "method", "rtol", "atol", "save_every", "coordinates", "backend", "progress"],
        _simulated,
    ),  # fmt: skip
    "simulate-drive": (
        lambda **kw: wmrdyn.simulate(
            DRIVE, **{**dict(duration=0.02, dt=1e-3, wheel_torques=(0.3, 0.2), backend="numpy", progress=False), **kw}
        ),
        ["wheel_torques", "velocity"],
        _simulated,
    ),  # fmt: skip
    "LinearTyre": (
        lambda **kw: wmrdyn.LinearTyre(**{**dict(longitudinal_stiffness=12.0, cornering_stiffness=9.0, friction=0.8), **kw}),
        ["longitudinal_stiffness", "cornering_stiffness", "friction", "min_speed"],
        _tyre,
    ),  # fmt: skip
    "MagicFormula": (
        lambda **kw: wmrdyn.MagicFormula(**{**dict(B=10.0, C=1.9, D=1.0, E=0.97), **kw}),
        ["B", "C", "D", "E", "lateral", "min_speed"],
        _tyre,
    ),
    "Coulomb": (lambda **kw: wmrdyn.Coulomb(**{**dict(friction=0.7), **kw}), ["friction", "slip_speed", "combined"], _tyre),
    "Tracking": (
        lambda **kw: _control().Tracking(**{**dict(model=DRIVE, reference=_control().FigureEight()), **kw}),
        ["model", "reference", "k", "kv"],
        _controller,
    ),  # fmt: skip
    "VelocityPID": (
        lambda **kw: _control().VelocityPID(**{**dict(model=BODY, reference=(0.5, 0.0, 0.2), kp=3.0, ki=1.0), **kw}),
        ["model", "reference", "kp", "ki", "kd", "derivative_bandwidth", "feedforward", "initial"],
        _controller,
    ),  # fmt: skip
    "ComputedTorque": (
        lambda **kw: _control().ComputedTorque(**{**dict(model=BODY, reference=_control().Circle()), **kw}),
        ["model", "reference", "kp", "kd"],
        _controller,
    ),  # fmt: skip
    "Circle": (lambda **kw: _control().Circle(**kw), ["centre", "radius", "speed", "phase"], _reference),
    "FigureEight": (lambda **kw: _control().FigureEight(**kw), ["centre", "size", "period"], _reference),
    "Line": (lambda **kw: _control().Line(**kw), ["start", "heading", "speed"], _reference),
    "linearize": (
        lambda **kw: _control().linearize(**{**dict(model=BODY, pose=POSE, velocity=VELOCITY, tau=(1.0, 0.0, 0.0)), **kw}),
        ["model", "pose", "velocity", "tau", "dt"],
        _finite,
    ),  # fmt: skip
    "linearize-drive": (
        lambda **kw: _control().linearize(**{**dict(model=DRIVE, velocity=(0.4, 0.0, 0.1), wheel_torques=(0.1, 0.2)), **kw}),
        ["wheel_torques", "velocity", "dt"],
        _finite,
    ),  # fmt: skip
    "discretize": (
        lambda **kw: _control().discretize(**{**dict(A=-np.eye(3), B=np.ones((3, 1)), dt=0.01), **kw}),
        ["A", "B", "dt"],
        _finite,
    ),
}

API_MUTANTS = [
    pytest.param(name, arg, value, id=f"{name}({arg}={label})")
    for name, (_, args, _) in API.items()
    for arg in args
    for label, value in API_VALUES
]
# controllers also evaluated on hostile states
STATE_MUTANTS = [
    pytest.param(name, which, value, id=f"{name}.__call__({which}={label})")
    for name in ("Tracking", "VelocityPID", "ComputedTorque")
    for which in ("t", "pose", "velocity")
    for label, value in API_VALUES
]


@pytest.mark.parametrize("name, arg, value", API_MUTANTS)
def test_an_api_argument_mutant_is_refused_naming_it_or_finite(name, arg, value):
    call, _, check = API[name]
    value = value.copy() if isinstance(value, np.ndarray) else copy.deepcopy(value) if type(value) is not object else value
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            result = call(**{arg: value})
        except (TypeError, ValueError, FloatingPointError) as exc:
            text = str(exc)
            assert re.search(rf"(?<![A-Za-z_]){re.escape(arg)}(?![A-Za-z_])", text), f"{type(exc).__name__}: {text}"
            return
        try:
            check(result)
        except (TypeError, ValueError, FloatingPointError) as exc:  # a lazily checked argument, at first use
            assert re.search(rf"(?<![A-Za-z_]){re.escape(arg)}(?![A-Za-z_])", str(exc)), f"{type(exc).__name__}: {exc}"


@pytest.mark.parametrize("name, which, value", STATE_MUTANTS)
def test_a_controller_on_a_hostile_state_is_refused_naming_it_or_finite(name, which, value):
    ctrl = API[name][0]()
    state = {"t": 0.5, "pose": np.array(POSE), "velocity": np.array(VELOCITY)}
    state[which] = value
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        try:
            result = ctrl(state["t"], state["pose"], state["velocity"])
        except (TypeError, ValueError, FloatingPointError) as exc:
            assert re.search(rf"(?<![A-Za-z_]){which}(?![A-Za-z_])", str(exc)), f"{type(exc).__name__}: {exc}"
            return
    _finite(result)
