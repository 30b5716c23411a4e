"""The wmrdyn command line: the default run, its files, and bad input."""

import subprocess
import sys

import numpy as np
import pytest

import wmrdyn
from wmrdyn.io.cli import main
from wmrdyn.io.scenario import DEFAULT_SCENARIO_TOML


def run_cli(*args, cwd=None):
    return subprocess.run([sys.executable, "-m", "wmrdyn", *map(str, args)], capture_output=True, text=True, cwd=cwd)


def test_default_scenario_runs_and_writes_both_files(tmp_path):
    proc = run_cli("simulate", "--out", tmp_path / "out")
    assert proc.returncode == 0, proc.stderr
    csv, png = tmp_path / "out" / "trajectory.csv", tmp_path / "out" / "trajectory.png"
    assert csv.stat().st_size > 0 and png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert "final pose" in proc.stdout and "work of tau" in proc.stdout
    traj = wmrdyn.Trajectory.from_csv(csv)
    assert len(traj) == 10001 and traj.t[-1] == 10.0
    # the file holds the same numbers as the library computes
    from wmrdyn.io.scenario import default_scenario

    s = default_scenario()
    ref = wmrdyn.simulate(s.robot, **s.simulation_options())
    np.testing.assert_array_equal(traj.pose, ref.pose)
    np.testing.assert_array_equal(traj.kinetic_energy, ref.kinetic_energy)


def test_default_out_is_the_current_folder(tmp_path):
    scenario = tmp_path / "short.toml"
    scenario.write_text(DEFAULT_SCENARIO_TOML.replace("duration = 10.0", "duration = 0.1"))
    proc = run_cli("simulate", scenario, "--no-plot", cwd=tmp_path)
    assert proc.returncode == 0, proc.stderr
    assert (tmp_path / "trajectory.csv").exists() and not (tmp_path / "trajectory.png").exists()


def test_scenario_command_prints_a_template_that_runs(tmp_path):
    proc = run_cli("scenario")
    assert proc.returncode == 0 and proc.stdout == DEFAULT_SCENARIO_TOML
    path = tmp_path / "mine.toml"
    path.write_text(proc.stdout.replace("duration = 10.0", "duration = 0.05"))
    assert main(["simulate", str(path), "--out", str(tmp_path / "o"), "-q"]) == 0
    assert (tmp_path / "o" / "trajectory.png").exists()


BAD = [
    ("mass = 12.0", "mass = -3.0", "[robot] mass"),
    ("inertia = 0.7", "inertia = 'big'", "[robot] inertia"),
    ("centroid = [0.15, -0.08]", "centroid = [0.15, -0.08]\nwheels = 4", "[robot] wheels: unknown key"),
    ("dt = 0.001", "", "[simulation] dt: missing key"),
    ('method = "rk4"', "method = 4", "[simulation] method"),
    ("[initial]", "[initial\n", "not valid TOML"),
]


@pytest.mark.parametrize("old, new, key", BAD)
def test_bad_scenario_exit_2_names_key_writes_nothing(tmp_path, old, new, key):
    assert old in DEFAULT_SCENARIO_TOML
    path = tmp_path / "bad.toml"
    path.write_text(DEFAULT_SCENARIO_TOML.replace(old, new, 1))
    out = tmp_path / "out"
    proc = run_cli("simulate", path, "--out", out)
    assert proc.returncode == 2
    assert key in proc.stderr
    assert len(proc.stderr.strip().splitlines()) == 1 and "Traceback" not in proc.stderr
    assert not out.exists()


def test_missing_file_and_bad_out(tmp_path):
    proc = run_cli("simulate", tmp_path / "nope.toml", "--out", tmp_path / "o")
    assert proc.returncode == 2 and "cannot read" in proc.stderr and not (tmp_path / "o").exists()
    afile = tmp_path / "file"
    afile.write_text("")
    proc = run_cli("simulate", "--out", afile)
    assert proc.returncode == 2 and "not a folder" in proc.stderr


def test_failed_plot_leaves_no_csv(tmp_path, monkeypatch):
    import wmrdyn.io.plots

    def boom(*a, **k):
        raise OSError("no space left on device")

    monkeypatch.setattr(wmrdyn.io.plots, "save_trajectory_plot", boom)
    scenario = tmp_path / "short.toml"
    scenario.write_text(DEFAULT_SCENARIO_TOML.replace("duration = 10.0", "duration = 0.1"))
    assert main(["simulate", str(scenario), "--out", str(tmp_path / "o"), "-q"]) == 1
    assert list((tmp_path / "o").iterdir()) == []


def test_help_and_usage():
    assert run_cli("--help").returncode == 0
    assert run_cli("simulate", "--help").returncode == 0
    assert run_cli().returncode == 2
    proc = run_cli("simulate", "--bogus")
    assert proc.returncode == 2 and "unrecognized arguments" in proc.stderr
    assert run_cli("--version").stdout.startswith("wmrdyn ")
