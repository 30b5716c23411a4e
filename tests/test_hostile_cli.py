"""``wmrdyn simulate`` under hostile input: bounded reading, the output folder, signals, sizes,
messages in the scenario's words, never a traceback (issue 8)."""

import os
import re
import signal
import stat
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import wmrdyn
from wmrdyn.io.cli import MAX_CSV_BYTES, main
from wmrdyn.io.scenario import TEMPLATES, template

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


def run_cli(*args, cwd=None, umask=None, timeout=120, preexec=None):
    env = {**os.environ, "PYTHONPATH": str(SRC) + os.pathsep + os.environ.get("PYTHONPATH", "")}

    def before():
        if umask is not None:
            os.umask(umask)
        if preexec is not None:
            preexec()

    return subprocess.run([sys.executable, "-m", "wmrdyn", *map(str, args)], capture_output=True, text=True,
                          cwd=cwd, env=env, timeout=timeout, preexec_fn=before)  # fmt: skip


def limited_memory():  # a regression that reads /dev/zero must fail, not eat the machine's memory
    import resource

    resource.setrlimit(resource.RLIMIT_AS, (2 * 2**30, 2 * 2**30))


def one_line(err: str) -> str:
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert "Traceback" not in err and "Warning" not in err
    return lines[0]


def short_scenario(tmp_path, name="rigid-body", duration="0.2", replace=(), file="s.toml"):
    text = template(name)
    text = re.sub(r"^duration = [0-9.]+", f"duration = {duration}", text, count=1, flags=re.M)
    for old, new in replace:
        assert old in text, old
        text = text.replace(old, new, 1)
    path = tmp_path / file
    path.write_text(text)
    return path


def leftovers(folder: Path):
    return sorted(p.name for p in folder.iterdir() if p.name.startswith("."))


# -- 1. reading the scenario is bounded ---------------------------------------------------------------


def test_dev_zero_is_refused_not_read(tmp_path):
    proc = run_cli("simulate", "/dev/zero", "--out", tmp_path / "o", timeout=60, preexec=limited_memory)
    assert proc.returncode == 2
    assert "/dev/zero" in one_line(proc.stderr) and "regular file" in proc.stderr
    assert not (tmp_path / "o").exists()


def test_a_fifo_is_refused_not_waited_on(tmp_path):
    fifo = tmp_path / "scenario.toml"
    os.mkfifo(fifo)
    proc = run_cli("simulate", fifo, "--out", tmp_path / "o", timeout=60)
    assert proc.returncode == 2
    line = one_line(proc.stderr)
    assert str(fifo) in line and "FIFO" in line


def test_a_folder_and_a_huge_file_are_refused(tmp_path, capsys):
    assert main(["simulate", str(tmp_path), "--out", str(tmp_path / "o")]) == 2
    assert "a folder" in one_line(capsys.readouterr().err)
    big = tmp_path / "big.toml"
    with open(big, "wb") as fh:
        fh.truncate(17 * 2**20)  # sparse: 17 MiB of nothing
    assert main(["simulate", str(big), "--out", str(tmp_path / "o")]) == 2
    line = one_line(capsys.readouterr().err)
    assert str(big) in line and "16 MiB" in line


def test_a_binary_file_is_named_as_not_utf8(tmp_path, capsys):
    binary = tmp_path / "photo.toml"
    binary.write_bytes(b"\x89PNG\r\n\x1a\n\x00\x00\xff\xfe" * 10)
    assert main(["simulate", str(binary), "--out", str(tmp_path / "o")]) == 2
    line = one_line(capsys.readouterr().err)
    assert str(binary) in line and "not UTF-8 text" in line


def test_an_integer_too_long_for_python_is_invalid_toml_naming_the_file(tmp_path, capsys):
    path = tmp_path / "digits.toml"
    path.write_text("[robot]\nmass = " + "9" * 5000 + "\n")
    assert main(["simulate", str(path), "--out", str(tmp_path / "o")]) == 2
    line = one_line(capsys.readouterr().err)
    assert f"{path}: not valid TOML" in line and len(line) < 300


# -- 2. --out is checked before simulating; the files are all or nothing --------------------------------


@pytest.fixture
def no_simulation(monkeypatch):
    """Fail the test if the run gets as far as simulating."""
    import importlib

    module = importlib.import_module("wmrdyn.engine.simulate")  # `import wmrdyn` loads it on first use

    def refuse(*args, **kwargs):
        raise AssertionError("simulated although the run should have been refused first")

    monkeypatch.setattr(module, "simulate", refuse)


@pytest.mark.parametrize(
    "out, words",
    [
        ("{tmp}/afile/sub", "cannot create the folder"),  # below a regular file
        ("/proc/wmrdyn-test/out", "cannot create the folder"),
        ("/proc", "cannot create files"),  # a folder no file can be created in
        ("", "expected a folder name"),
    ],
)
def test_bad_out_is_one_line_naming_it_before_simulating(tmp_path, capsys, no_simulation, out, words):
    (tmp_path / "afile").write_text("")
    scenario = short_scenario(tmp_path)
    out = out.format(tmp=tmp_path)
    assert main(["simulate", str(scenario), "--out", out]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"wmrdyn simulate: error: --out {out}") and words in line


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only folders")
def test_read_only_out_folder(tmp_path, capsys, no_simulation):
    folder = tmp_path / "ro"
    folder.mkdir()
    folder.chmod(0o555)
    try:
        assert main(["simulate", str(short_scenario(tmp_path)), "--out", str(folder)]) == 2
    finally:
        folder.chmod(0o755)
    assert f"--out {folder}" in one_line(capsys.readouterr().err)


def test_full_disk_is_refused_before_simulating(tmp_path, capsys, monkeypatch, no_simulation):
    real = os.statvfs

    class Full:
        def __init__(self, st):
            self.f_frsize, self.f_bavail = st.f_frsize, 10

    monkeypatch.setattr(os, "statvfs", lambda path: Full(real(path)))
    assert main(["simulate", str(short_scenario(tmp_path)), "--out", str(tmp_path / "o")]) == 2
    line = one_line(capsys.readouterr().err)
    assert f"--out {tmp_path / 'o'}" in line and "not enough free space" in line


def test_a_disk_full_while_writing_is_one_line_naming_out(tmp_path, capsys, monkeypatch):
    def full(*args, **kwargs):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(np, "savetxt", full)
    out = tmp_path / "o"
    assert main(["simulate", str(short_scenario(tmp_path)), "--out", str(out)]) == 1
    line = one_line(capsys.readouterr().err)
    assert f"--out {out}" in line and "No space left on device" in line
    assert list(out.iterdir()) == []


def test_csv_that_is_a_folder_fails_the_run_and_writes_no_png(tmp_path, capsys):
    out = tmp_path / "o"
    (out / "trajectory.csv").mkdir(parents=True)
    assert main(["simulate", str(short_scenario(tmp_path)), "--out", str(out)]) == 2
    assert "trajectory.csv" in one_line(capsys.readouterr().err)
    assert sorted(p.name for p in out.iterdir()) == ["trajectory.csv"]
    # and a folder that appears after the check: still neither file, no temporary one left
    from wmrdyn._files import atomic_paths

    csv, png = tmp_path / "late.csv", tmp_path / "late.png"
    with pytest.raises(IsADirectoryError):
        with atomic_paths(csv, png) as (a, b):
            a.write_text("x")
            b.write_text("y")
            csv.mkdir()
    assert not png.exists() and leftovers(tmp_path) == []


def test_writers_do_not_nest_temporary_files(tmp_path, monkeypatch):
    renames = []
    real = os.replace

    def spy(src, dst, *args, **kwargs):
        renames.append((Path(src).name, Path(dst).name))
        return real(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", spy)
    out = tmp_path / "o"
    assert main(["simulate", str(short_scenario(tmp_path)), "--out", str(out), "-q"]) == 0
    assert sorted(dst for _, dst in renames) == ["trajectory.csv", "trajectory.png"]
    assert all(re.fullmatch(rf"\.{re.escape(dst)}\.[0-9a-f]+{Path(dst).suffix}", src) for src, dst in renames), renames
    assert sorted(p.name for p in out.iterdir()) == ["trajectory.csv", "trajectory.png"]


def test_a_failed_commit_puts_the_old_files_back(tmp_path, monkeypatch):
    from wmrdyn._files import atomic_paths

    a, b = tmp_path / "a.csv", tmp_path / "b.png"
    a.write_text("old a")
    b.write_text("old b")
    real, calls = os.replace, []

    def second_fails(src, dst, *args, **kwargs):
        calls.append(dst)
        if len(calls) == 2:
            raise OSError(5, "Input/output error")
        return real(src, dst, *args, **kwargs)

    monkeypatch.setattr(os, "replace", second_fails)
    with pytest.raises(OSError):
        with atomic_paths(a, b) as (ta, tb):
            ta.write_text("new a")
            tb.write_text("new b")
    monkeypatch.setattr(os, "replace", real)
    assert (a.read_text(), b.read_text()) == ("old a", "old b")
    assert leftovers(tmp_path) == []


# -- 3. files honour the umask --------------------------------------------------------------------------


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_cli_files_honour_the_umask(tmp_path, mask, mode):
    out = tmp_path / "o"
    proc = run_cli("simulate", short_scenario(tmp_path), "--out", out, umask=mask)
    assert proc.returncode == 0, proc.stderr
    for name in ("trajectory.csv", "trajectory.png"):
        assert stat.S_IMODE((out / name).stat().st_mode) == mode, name


@pytest.mark.parametrize("mask, mode", [(0o022, 0o644), (0o077, 0o600)])
def test_api_files_honour_the_umask(tmp_path, mask, mode):
    from wmrdyn.io.plots import save_trajectory_plot

    body = wmrdyn.RigidBody(2.0, 0.1, (0.1, 0.0))
    traj = wmrdyn.simulate(body, duration=0.1, dt=0.01, velocity=(1.0, 0.0, 0.5))
    batch = wmrdyn.simulate_batch(body, duration=0.1, dt=0.01)
    old = os.umask(mask)
    try:
        files = [traj.to_csv(tmp_path / "t.csv"), traj.to_npz(tmp_path / "t.npz"), batch.to_npz(tmp_path / "b.npz"),
                 save_trajectory_plot(traj, tmp_path / "t.png")]  # fmt: skip
    finally:
        os.umask(old)
    for path in files:
        assert stat.S_IMODE(path.stat().st_mode) == mode, path.name
    assert leftovers(tmp_path) == []


# -- 4. signals clean up like SIGINT ---------------------------------------------------------------------


def _default_signals():  # the child takes the signals as a terminal's user sends them, even where
    for sig in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP):  # the test runs in the background
        signal.signal(sig, signal.SIG_DFL)


def _start(tmp_path, *args):
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    return subprocess.Popen([sys.executable, "-m", "wmrdyn", "simulate", *map(str, args)], env=env,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=_default_signals)  # fmt: skip


def _writing(out: Path):
    return out.is_dir() and any(p.name.startswith(".trajectory.csv.") for p in out.iterdir())


def _said(err: str) -> list[str]:
    """stderr's lines but the notice that a kernel is being compiled (on a machine where the
    layout's kernel is not compiled yet, a run says so first)."""
    return [line for line in err.splitlines() if not line.startswith("wmrdyn: compiling the kernels")]


def _wait_for(condition, proc, timeout=90.0):
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if condition():
            return
        if proc.poll() is not None:
            pytest.fail(f"the run ended before the signal: {proc.returncode} {proc.communicate()}")
        time.sleep(0.01)
    proc.kill()
    pytest.fail("the run never got there")


@pytest.mark.parametrize(
    "signals, status",
    [((signal.SIGTERM,), 143), ((signal.SIGHUP,), 129), ((signal.SIGINT,), 130), ((signal.SIGINT, signal.SIGINT), 130)],
    ids=["SIGTERM", "SIGHUP", "SIGINT", "SIGINT-twice"],
)
def test_a_signal_while_writing_leaves_no_temporary_file(tmp_path, signals, status):
    # 2 million samples: seconds of writing the CSV, the window for the signal
    scenario = short_scenario(tmp_path, duration="2000.0")
    out = tmp_path / "o"
    proc = _start(tmp_path, scenario, "--out", out, "--no-plot")
    _wait_for(lambda: _writing(out), proc)
    for sig in signals:  # a second one at once: while the first one's cleanup runs
        proc.send_signal(sig)
    _, err = proc.communicate(timeout=60)
    # 128 + N; or killed by N (what a shell reports as 128 + N too), where a second signal came after
    # main() had cleaned up, reported and put back the default handler
    assert proc.returncode == status or (len(signals) > 1 and proc.returncode == -signals[0]), err
    assert _said(err) == [f"wmrdyn simulate: interrupted ({signal.Signals(signals[0]).name})"]
    assert list(out.iterdir()) == []


def test_a_signal_while_simulating_exits_cleanly(tmp_path):
    # a castor layout coasting (no torque: it stays finite) for 2e7 steps: a minute compiled, far
    # longer in NumPy; with constant torques it would speed up until it diverged, within a second
    scenario = short_scenario(tmp_path, "custom", duration="100000.0",
                              replace=[("wheel_torques = [0.03, 0.04]", "wheel_torques = [0.0, 0.0]")])  # fmt: skip
    out = tmp_path / "o"
    proc = _start(tmp_path, scenario, "--out", out, "--save-every", "100000")
    _wait_for(out.is_dir, proc)  # made after the handlers are in place, just before the run
    time.sleep(0.5)
    proc.send_signal(signal.SIGTERM)
    _, err = proc.communicate(timeout=60)
    assert (proc.returncode, _said(err)) == (143, ["wmrdyn simulate: interrupted (SIGTERM)"])
    assert list(out.iterdir()) == []


def test_a_signal_that_lands_in_a_finalizer_is_not_lost():
    # Python reports an exception raised in a __del__ as "ignored" and goes on: the interrupt must still come
    from wmrdyn.io.cli import Interrupted, _signals_raise

    class Finalized:
        def __del__(self):
            signal.raise_signal(signal.SIGTERM)  # the handler runs here, inside the finalizer

    with pytest.raises(Interrupted) as caught:
        with _signals_raise():
            thing = Finalized()
            del thing  # the handler's exception is swallowed by the finalizer...
            end = time.monotonic() + 10
            while time.monotonic() < end:  # ...and delivered again once it has returned
                time.sleep(0.01)
    assert caught.value.signum == signal.SIGTERM and time.monotonic() < end


_IN_THE_COMPILER = """
import signal, sys
from pathlib import Path
from numba.core.compiler_lock import global_compiler_lock
from wmrdyn._files import atomic_path
from wmrdyn.io.cli import Interrupted, _signals_raise

target = Path(sys.argv[1])
try:
    with _signals_raise("wmrdyn simulate"):
        with atomic_path(target) as tmp:
            tmp.write_text("half written")
            print(tmp.name, flush=True)
            with global_compiler_lock:  # what Numba holds while it compiles or loads a kernel
                signal.raise_signal(signal.SIGTERM)
                print("the compile went on", flush=True)
except Interrupted:
    print("unwound through the compiler", flush=True)
"""


def test_a_signal_inside_numbas_compiler_ends_the_process_without_unwinding(tmp_path):
    # an exception unwinding through LLVM's half-built objects made their finalizers free memory twice
    # (CI: "free(): double free detected in tcache 2", status -6 instead of 143, after the report)
    target = tmp_path / "trajectory.csv"
    env = {**os.environ, "PYTHONPATH": str(SRC)}
    proc = subprocess.run([sys.executable, "-c", _IN_THE_COMPILER, str(target)], env=env, capture_output=True, text=True, timeout=120,
                          preexec_fn=_default_signals)  # fmt: skip
    assert proc.stdout, proc.stderr  # the child got as far as its temporary file
    temporary = proc.stdout.splitlines()[0]
    assert temporary.startswith(".trajectory.csv.")
    assert (proc.returncode, proc.stdout.splitlines()[1:], _said(proc.stderr)) == (143, [], ["wmrdyn simulate: interrupted (SIGTERM)"])
    assert list(tmp_path.iterdir()) == []  # the temporary file removed, the target never made


def test_a_signal_that_another_thread_receives_waits_for_the_deferred_calls():
    # the main thread blocks the signals for a few calls (a temporary file created and noted, the files
    # renamed); a process with other threads (a kernel's pool) gets a signal delivered to one of those,
    # and Python runs the handler in the main thread at its next bytecode: it must wait for the block's end
    import threading

    from wmrdyn._files import _signals_deferred
    from wmrdyn.io.cli import Interrupted, _signals_raise

    go, sent = threading.Event(), threading.Event()

    def pool_thread():  # made before the block, so that it does not inherit the block's mask
        go.wait()
        signal.raise_signal(signal.SIGTERM)  # delivered to this thread, which does not block it
        sent.set()

    other = threading.Thread(target=pool_thread, daemon=True)
    other.start()
    done = []
    with pytest.raises(Interrupted) as caught:
        with _signals_raise():
            with _signals_deferred():
                go.set()
                assert sent.wait(30)
                time.sleep(0.05)  # bytecodes and calls: where the handler ran before it asked whether to wait
                done.append("the block's calls")
    other.join(30)
    assert caught.value.signum == signal.SIGTERM and done == ["the block's calls"]


def test_main_restores_the_signal_handlers(tmp_path):
    before = {s: signal.getsignal(s) for s in (signal.SIGINT, signal.SIGTERM, signal.SIGHUP)}
    assert main(["simulate", str(short_scenario(tmp_path)), "--out", str(tmp_path / "o"), "-q", "--no-plot"]) == 0
    assert {s: signal.getsignal(s) for s in before} == before


# -- 5. the CSV size guard ---------------------------------------------------------------------------------


def test_a_csv_over_the_limit_is_refused_before_simulating(tmp_path, capsys, no_simulation):
    scenario = short_scenario(tmp_path, "differential-drive", duration="6.0", replace=[("dt = 0.005 ", "dt = 1e-6 ")])
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "o")]) == 2
    line = one_line(capsys.readouterr().err)
    assert f"{scenario}: [simulation] dt:" in line and "GB" in line
    assert "save_every" in line and "--save-every" in line
    assert not (tmp_path / "o").exists()


def test_the_csv_estimate_matches_the_files(tmp_path):
    from wmrdyn.io.cli import _csv_columns
    from wmrdyn.io.scenario import load_scenario

    for name in TEMPLATES:
        path = short_scenario(tmp_path, name, file=f"{name}.toml")
        scenario = load_scenario(path)
        traj = wmrdyn.simulate(scenario.robot, **scenario.simulation_options())
        names, table = traj.columns()
        assert _csv_columns(scenario.robot) == len(names), name
        assert len(traj) == scenario.n_steps + 1
    assert MAX_CSV_BYTES == 2**30


@pytest.mark.parametrize(
    "error, status, words",
    [
        (ValueError("duration: the saved output would need 40 GB, more than the memory"), 2, "[simulation] duration: the saved output"),
        (ValueError("dt, save_every: too many samples"), 2, "[simulation] dt, [simulation] save_every: too many"),
        (MemoryError(), 1, "[simulation] duration, dt: not enough memory"),
        (FloatingPointError("overflow encountered in multiply"), 1, "overflowed"),
    ],
)
def test_api_errors_in_the_scenarios_words(tmp_path, capsys, monkeypatch, error, status, words):
    def fail(*args, **kwargs):
        raise error

    monkeypatch.setattr(sys.modules["wmrdyn.engine.simulate"], "simulate", fail)
    scenario = short_scenario(tmp_path)
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "o")]) == status
    line = one_line(capsys.readouterr().err)
    assert f"{scenario}: " in line and words in line


# -- 6. messages in the user's language ----------------------------------------------------------------------


def test_an_inadmissible_velocity_names_the_file_and_the_key(tmp_path, capsys):
    scenario = short_scenario(tmp_path, "differential-drive", replace=[("velocity = [0.0, 0.0, 0.0]", "velocity = [0.0, 0.5, 0.0]")])
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "o")]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"wmrdyn simulate: error: {scenario}: [initial] velocity: ")
    assert "no-slip" in line and "(0, 0.5, 0)" in line and "wheel 0 (left)" in line and "wheel 1 (right)" in line


def test_huge_lists_are_never_echoed_whole(tmp_path, capsys):
    zeros = ", ".join(["0.0"] * 10**5)  # a list of 100000: its message is still one short line
    cases = [
        ("tau = [1.0, 0.0, 0.2]", f'tau = [{zeros}, "x"]', "[input] tau: expected a list of 3 numbers"),
        (
            "tau = [1.0, 0.0, 0.2]",
            "times = ["
            + ", ".join(map(str, range(10**5)))
            + "]\ntau = ["
            + ", ".join(["[0.0, 0.0, 0.0]"] * 50000)
            + ', [0.0, "x", 0.0]'
            + ", [0.0, 0.0, 0.0]" * 49999
            + "]",
            "[input] tau[50000][1]: expected a number, got 'x'",
        ),  # fmt: skip
        ("mass = 12.0", 'mass = "' + "heavy " * 10**5 + '"', "[robot] mass: expected a number"),
    ]
    for old, new, words in cases:
        scenario = short_scenario(tmp_path, replace=[(old, new)])
        assert main(["simulate", str(scenario), "--out", str(tmp_path / "o")]) == 2
        line = one_line(capsys.readouterr().err)
        assert words in line and len(line) < 400, line[:500]


HUGE = [
    ("rigid-body", "mass = 12.0", "mass = 1e-300", "[robot] mass"),
    ("rigid-body", "inertia = 0.7", "inertia = 1e308", "[robot] inertia"),
    ("rigid-body", "mass = 12.0", "mass = 1" + "0" * 400, "[robot] mass"),  # an integer beyond the floats
    ("rigid-body", "centroid = [0.15, -0.08]", "centroid = [1e308, 0.0]", "[robot] centroid[0]"),
    ("rigid-body", "velocity = [0.8, -0.3, 2.0]", "velocity = [1e200, 1e200, 1e200]", "[initial] velocity[0]"),
    ("rigid-body", "pose = [0.0, 0.0, 0.0]", "pose = [1e308, 0.0, 1e308]", "[initial] pose[0]"),
    ("rigid-body", "tau = [1.0, 0.0, 0.2]", "tau = [1e308, 1e308, 1e308]", "[input] tau[0]"),
    ("rigid-body", "duration = 0.2", "duration = 1e308", "[simulation] duration"),
    ("rigid-body", "dt = 0.001", "dt = 1e-300", "[simulation] dt"),
    ("differential-drive", "mass = 8.0", "mass = 1e-300", "[robot] mass"),
    ("differential-drive", "centroid = [0.08, 0.0]", "centroid = [1e308, 0.0]", "[robot] centroid[0]"),
    ("differential-drive", "wheel_radius = 0.06", "wheel_radius = 1e308", "[robot] wheel_radius"),
    ("differential-drive", "wheel_radius = 0.06", "wheel_radius = 1e-300", "[robot] wheel_radius"),
    ("differential-drive", "half_track = 0.18", "half_track = 1e308", "[robot] half_track"),
    ("differential-drive", "wheel_mass = 0.4", "wheel_mass = 1e308", "[robot] wheel_mass"),
    ("differential-drive", "wheel_spin_inertia = 7.2e-4", "wheel_spin_inertia = 1e308", "[robot] wheel_spin_inertia"),
    ("differential-drive", "velocity = [0.0, 0.0, 0.0]", "velocity = [1e308, 0.0, 0.0]", "[initial] velocity[0]"),
    ("custom", "offset = 0.03", "offset = 1e-300", "[wheels[2]] offset"),
    ("custom", "radius = 0.05", "radius = 1e-13", "[wheels[0]] radius"),
]


@pytest.mark.parametrize("name, old, new, field", HUGE, ids=[f"{n}:{new}" for n, _, new, _ in HUGE])
def test_huge_numbers_are_refused_naming_the_real_field(tmp_path, capsys, no_simulation, name, old, new, field):
    scenario = short_scenario(tmp_path, name, replace=[(old, new)])
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "o")]) == 2
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"wmrdyn simulate: error: {scenario}: {field}: "), line


@pytest.mark.parametrize(
    "name, old, new",
    [
        ("custom", "velocity = [0.2, 0.0, 0.0]", "velocity = [1e11, 0.0, 0.0]"),
        ("differential-drive", "velocity = [0.0, 0.0, 0.0]", "velocity = [1e11, 0.0, 0.0]"),
        ("rigid-body", 'method = "rk4"', 'method = "rk45"\nrtol = 1e-3'),
    ],  # fmt: skip
)
def test_numpy_warnings_never_reach_stderr(tmp_path, name, old, new):
    proc = run_cli("simulate", short_scenario(tmp_path, name, replace=[(old, new)]), "--out", tmp_path / "o")
    assert proc.returncode in (0, 1)
    if proc.returncode:
        assert "diverged" in one_line(proc.stderr) or "overflowed" in proc.stderr
    else:
        assert proc.stderr == ""


def test_an_unexpected_error_is_one_line_asking_for_a_report(tmp_path, capsys, monkeypatch):
    import wmrdyn.io.cli

    def broken(*args, **kwargs):
        raise KeyError("surprise")

    monkeypatch.setattr(wmrdyn.io.cli, "_print_summary", broken)
    assert main(["simulate", str(short_scenario(tmp_path)), "--out", str(tmp_path / "o")]) == 1
    line = one_line(capsys.readouterr().err)
    assert line.startswith("wmrdyn simulate: internal error: KeyError") and line.endswith("(please report)")


# -- 7. a subcommand's unknown option shows that subcommand's usage -------------------------------------------


def test_unknown_option_of_simulate_shows_simulate_usage():
    proc = run_cli("simulate", "--outdir", "x")
    assert proc.returncode == 2
    assert proc.stderr.startswith("usage: wmrdyn simulate ")
    assert "wmrdyn simulate: error: unrecognized arguments: --outdir" in proc.stderr
    with pytest.raises(SystemExit) as exc:
        main(["scenario", "--robots"])
    assert exc.value.code == 2


# -- 8. the summary says what was applied --------------------------------------------------------------------


def _summary(tmp_path, capsys, *args):
    assert main(["simulate", *map(str, args), "--out", str(tmp_path / "o"), "--no-plot"]) == 0
    return capsys.readouterr().out


def test_summary_says_which_input_was_applied(tmp_path, capsys):
    dd = "differential-drive"
    table = "times = [0.0, 1.0, 2.0, 4.0, 5.0, 6.0]"
    torques = "wheel_torques = [[0.3, 0.3], [0.3, 0.3], [0.1, 0.25], [0.1, 0.25], [-0.2, -0.2], [-0.2, -0.2]]"
    cases = [
        (
            dd,
            [(table + "\n" + torques, "tau = [1.0, 0.0, 0.2]")],
            "input:        no wheel torques; external force tau = [1, 0, 0.2] N, N, N m",
        ),
        (dd, [("[input]\n", ""), (table + "\n" + torques + "\n", "")], "input:        no wheel torques\n"),
        (dd, [(table + "\n" + torques, "wheel_torques = [0.1, 0.2]")], "input:        wheel torques = [0.1, 0.2] N m (constant)\n"),
        (dd, [], "input:        wheel torques [N m] (table of 6 rows, t = 0 to 6 s)\n"),
        ("car-like", [], "; steering rates [rad/s] (table of 5 rows"),
        ("rigid-body", [], "input:        tau = [1, 0, 0.2] N, N, N m (constant)\n"),
    ]
    for name, replace, words in cases:
        out = _summary(tmp_path, capsys, short_scenario(tmp_path, name, replace=replace))
        assert words in out, out


def test_summary_of_rk45_counts_output_samples_and_wraps_the_heading(tmp_path, capsys):
    scenario = short_scenario(tmp_path, replace=[('method = "rk4"', 'method = "rk45"'), ("velocity = [0.8, -0.3, 2.0]", "velocity = [0.0, 0.0, 0.0]"),
                                                 ("pose = [0.0, 0.0, 0.0]", "pose = [0.0, 0.0, 20.0]"), ("tau = [1.0, 0.0, 0.2]", "tau = [0.0, 0.0, 0.0]")])  # fmt: skip
    out = _summary(tmp_path, capsys, scenario)
    simulated = next(line for line in out.splitlines() if line.startswith("simulated:"))
    assert "201 output samples every 0.001 s" in simulated and "steps of" not in simulated
    assert "psi = 20.000000 rad (1.150444 rad wrapped to (-pi, pi])" in out


# -- 9. tipping --------------------------------------------------------------------------------------------


def test_a_centroid_outside_the_support_polygon_warns_that_the_robot_would_tip(tmp_path, capsys):
    scenario = short_scenario(tmp_path, "custom", replace=[("centroid = [0.05, 0.0]", "centroid = [0.5, 0.0]")])
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "o"), "-q"]) == 0
    line = one_line(capsys.readouterr().err)
    assert line.startswith(f"wmrdyn simulate: warning: {scenario}: [robot] centroid = [0.5, 0.0]: ")
    assert "tip" in line and "(0, -0.15), (0.17, 0), (0, 0.15)" in line
    # inside: no warning; a differential drive (2 wheels: a segment) never warns
    assert main(["simulate", str(short_scenario(tmp_path, "custom")), "--out", str(tmp_path / "o"), "-q"]) == 0
    dd = short_scenario(tmp_path, "differential-drive", replace=[("centroid = [0.08, 0.0]", "centroid = [0.5, 0.0]")])
    assert main(["simulate", str(dd), "--out", str(tmp_path / "o"), "-q"]) == 0
    assert capsys.readouterr().err == ""


def test_support_polygon():
    body = wmrdyn.RigidBody(5.0, 0.2, (0.0, 0.0))
    dd = wmrdyn.DifferentialDrive(body, 0.05, 0.2)
    np.testing.assert_allclose(dd.support_polygon(), [[0.0, -0.2], [0.0, 0.2]])
    mec = wmrdyn.Mecanum(body, 0.05, 0.3, 0.2)
    hull = mec.support_polygon()
    assert hull.shape == (4, 2) and {tuple(p) for p in hull} == {(0.3, 0.2), (0.3, -0.2), (-0.3, 0.2), (-0.3, -0.2)}
    x, y = hull[:, 0], hull[:, 1]
    assert 0.5 * np.sum(x * np.roll(y, -1) - np.roll(x, -1) * y) > 0  # counter-clockwise
    castor = wmrdyn.WheeledRobot(body, [wmrdyn.FixedWheel((0.0, 0.15), 0.0, 0.05), wmrdyn.FixedWheel((0.0, -0.15), 0.0, 0.05),
                                        wmrdyn.CastorWheel((0.2, 0.0), 0.0, 0.02, 0.03)])  # fmt: skip
    np.testing.assert_allclose(castor.support_polygon(), [[0.0, -0.15], [0.17, 0.0], [0.0, 0.15]])


# -- 10. save_every --------------------------------------------------------------------------------------------


def test_save_every_in_the_file_and_on_the_command_line(tmp_path, capsys):
    scenario = short_scenario(tmp_path, duration="1.0", replace=[('method = "rk4"', 'method = "rk4"\nsave_every = 10')])
    out = _summary(tmp_path, capsys, scenario)
    traj = wmrdyn.Trajectory.from_csv(tmp_path / "o" / "trajectory.csv")
    np.testing.assert_allclose(traj.t, np.linspace(0.0, 1.0, 101))
    assert "101 samples saved (every 10th step" in out
    full = wmrdyn.Trajectory.from_csv
    _summary(tmp_path, capsys, scenario, "--save-every", "250")
    np.testing.assert_allclose(full(tmp_path / "o" / "trajectory.csv").t, [0.0, 0.25, 0.5, 0.75, 1.0])
    # the same samples as every step, thinned
    _summary(tmp_path, capsys, scenario, "--save-every", "1")
    every = full(tmp_path / "o" / "trajectory.csv")
    assert len(every) == 1001
    np.testing.assert_allclose(traj.pose, every.pose[::10], rtol=1e-12, atol=1e-12)


def test_save_every_must_be_a_positive_integer(tmp_path, capsys):
    for value in ("0", "2.5", "true", '"10"'):
        scenario = short_scenario(tmp_path, replace=[('method = "rk4"', f'method = "rk4"\nsave_every = {value}')])
        assert main(["simulate", str(scenario), "--out", str(tmp_path / "o")]) == 2
        assert "[simulation] save_every: expected an integer from 1 to 2**53" in one_line(capsys.readouterr().err)
    for value in ("0", "-3", "x"):
        with pytest.raises(SystemExit) as exc:
            main(["simulate", "--save-every", value])
        assert exc.value.code == 2 and "usage: wmrdyn simulate" in capsys.readouterr().err


def test_a_long_run_thinned_writes_a_small_csv(tmp_path, capsys):
    scenario = short_scenario(tmp_path, duration="1000.0")
    _summary(tmp_path, capsys, scenario, "--save-every", "1000")
    assert (tmp_path / "o" / "trajectory.csv").stat().st_size < 200_000


# -- 11. templates -------------------------------------------------------------------------------------------


def test_scenario_list_names_every_template(capsys):
    assert main(["scenario", "--list"]) == 0
    names = [line.split()[0] for line in capsys.readouterr().out.splitlines()]
    assert (
        names
        == ["rigid-body", "differential-drive", "mecanum", "omni3", "car-like", "skid-steer", "custom", "turtlebot3", "husky"]
        == list(TEMPLATES)
    )


@pytest.mark.parametrize("name", list(TEMPLATES))
def test_every_template_runs_as_printed(tmp_path, capsys, name):
    assert main(["scenario", "--robot", name]) == 0
    text = capsys.readouterr().out
    assert text == template(name) and text.count("#") > 5  # commented
    path = tmp_path / f"{name}.toml"
    path.write_text(text)
    assert main(["simulate", str(path), "--out", str(tmp_path / "o"), "-q"]) == 0
    assert capsys.readouterr().err == ""


def test_templates_are_package_data():
    from importlib import resources

    if sys.version_info >= (3, 11):
        import tomllib
    else:  # pragma: no cover
        import tomli as tomllib

    folder = resources.files("wmrdyn") / "data" / "examples"
    assert sorted(p.name for p in folder.iterdir() if p.name.endswith(".toml")) == sorted(f"{n}.toml" for n in TEMPLATES)
    # and pyproject's package data ships every one of them
    patterns = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["setuptools"]["package-data"]["wmrdyn"]
    shipped = {p.relative_to(SRC / "wmrdyn").as_posix() for pattern in patterns for p in (SRC / "wmrdyn").glob(pattern)}
    assert {f"data/examples/{n}.toml" for n in TEMPLATES} <= shipped


# -- 13. .gitignore -------------------------------------------------------------------------------------------


def test_quick_start_outputs_are_git_ignored():
    try:
        proc = subprocess.run(["git", "check-ignore", "trajectory.csv", "trajectory.png"], cwd=ROOT, capture_output=True, text=True)
    except FileNotFoundError:
        pytest.skip("no git")
    if proc.returncode == 128:
        pytest.skip("not a git checkout")
    assert proc.stdout.split() == ["trajectory.csv", "trajectory.png"]


# -- found by an audit after the first round --------------------------------------------------------


def test_a_save_every_out_of_range_names_the_option_or_the_key_it_came_from(tmp_path, capsys):
    with pytest.raises(SystemExit) as stop:
        main(["simulate", "--out", str(tmp_path / "o"), "--save-every", str(10**20)])
    assert stop.value.code == 2
    assert "argument --save-every: expected an integer from 1 to 2**53" in capsys.readouterr().err
    scenario = short_scenario(tmp_path, replace=[('method = "rk4"', f'method = "rk4"\nsave_every = {10**20}')])
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "o")]) == 2
    assert "[simulation] save_every: expected an integer from 1 to 2**53" in one_line(capsys.readouterr().err)


def test_a_divergence_gives_its_advice_once_in_the_scenarios_words(tmp_path, capsys):
    scenario = short_scenario(tmp_path, "differential-drive", duration="1000.0", replace=[
        ("velocity = [0.0, 0.0, 0.0]", "velocity = [0.0, 0.0, 1e6]"), ('method = "rk4"', 'method = "euler"'),
        ("dt = 0.005", "dt = 0.1")])  # fmt: skip
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "o"), "--no-plot"]) == 1
    line = one_line(capsys.readouterr().err)
    assert "diverged" in line and "try a smaller dt" not in line and line.count("[simulation] dt") == 1
    assert not (tmp_path / "o" / "trajectory.csv").exists()


def test_a_stiff_rk45_scenario_fails_in_seconds_with_one_line(tmp_path):
    scenario = short_scenario(tmp_path, duration="10.0", replace=[
        ("mass = 12.0", "mass = 1e-12"), ("inertia = 0.7", "inertia = 1e-12"),
        ("tau = [1.0, 0.0, 0.2]", "tau = [1e12, 0.0, 1e12]"), ('method = "rk4"', 'method = "rk45"')])  # fmt: skip
    proc = run_cli("simulate", scenario, "--out", tmp_path / "o", timeout=60)
    assert proc.returncode == 1
    assert "too stiff" in one_line(proc.stderr)
