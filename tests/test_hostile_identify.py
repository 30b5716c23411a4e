"""``wmrdyn identify`` and :func:`wmrdyn.identification.identify` under hostile logs (issue 20,
"Identification that cannot be fooled"): every reproduction of the issue is an input here, refused in
one line that names the column or option (exit 2 on the command line), or read correctly."""

from __future__ import annotations

import dataclasses
import re
import time
import tracemalloc
import warnings

import numpy as np
import pytest

import wmrdyn
from wmrdyn.identification import IdentificationWarning, identify, multisine
from wmrdyn.io.cli import main

BODY = wmrdyn.RigidBody(12.0, 0.4, (0.08, -0.03))
CENTRED = wmrdyn.RigidBody(12.0, 0.4)  # centroid at B: forces through B do not turn it
SIGMA = 1e-3  # velocity noise [m/s, m/s, rad/s]
COLUMNS = "t,u,v,r,Fx,Fy,Mz"

# the robot of the wheeled logs, as the API builds it and as a scenario file names it (no [simulation])
DD_TOML = """\
[robot]
type = "differential-drive"
mass = 10.0
inertia = 0.3
centroid = [0.06, 0.02]
wheel_radius = 0.08
half_track = 0.2
wheel_mass = 0.6
wheel_spin_inertia = 0.004
wheel_yaw_inertia = 0.002
"""


def dd_robot():
    return wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.3, (0.06, 0.02)), 0.08, 0.2,
                                    wheel_mass=0.6, wheel_spin_inertia=0.004, wheel_yaw_inertia=0.002)  # fmt: skip


def simulate(body, tau, velocity=(0.5, 0.0, 0.2), duration=10.0):
    return wmrdyn.simulate(body, duration=duration, dt=1e-3, save_every=10, tau=tau, velocity=velocity, backend="numpy", progress=False)


def noisy(log, seed, sigma=SIGMA):
    rng = np.random.default_rng(seed)
    return dataclasses.replace(log, velocity=log.velocity + sigma * rng.standard_normal(log.velocity.shape))


def write_csv(path, header, table, prefix=""):
    rows = "\n".join(",".join(f"{x:.17g}" for x in row) for row in np.atleast_2d(table))
    path.write_text(prefix + header + "\n" + rows + ("\n" if rows else ""), encoding="utf-8")
    return path


def table_of(log):
    return np.column_stack([log.t, log.velocity, log.tau])


def cli(capsys, *args):
    code = main([str(a) for a in args])
    out, err = capsys.readouterr()
    return code, out, err


def refused(capsys, *args) -> str:
    """The one line ``wmrdyn identify ARGS`` gives on stderr, with exit status 2."""
    code, out, err = cli(capsys, "identify", *args)
    lines = err.strip().splitlines()
    assert code == 2 and len(lines) == 1 and lines[0].startswith("wmrdyn identify: error: "), (code, err)
    assert "Traceback" not in err and out == ""
    return lines[0]


@pytest.fixture(scope="module")
def rigid():
    """10 s of a rigid body under a multisine on F_x, F_y, M_z, with white velocity noise: it slides sideways."""
    return noisy(simulate(BODY, multisine(10.0, [10.0, 10.0, 0.6], offset=[3.0, 0.0, 0.0])), 1)


@pytest.fixture(scope="module")
def rigid_csv(rigid, tmp_path_factory):
    return write_csv(tmp_path_factory.mktemp("rigid") / "log.csv", COLUMNS, table_of(rigid))


@pytest.fixture(scope="module")
def dd():
    """A differential drive's noise-free 10 s log under multisine wheel torques (it never slides)."""
    robot = dd_robot()
    torques = multisine(10.0, [0.6, 0.6], name="wheel_torques", seed=1)
    log = wmrdyn.simulate(robot, duration=10.0, dt=1e-3, save_every=10, wheel_torques=torques, backend="numpy", progress=False)
    return robot, log


@pytest.fixture
def dd_toml(tmp_path):
    path = tmp_path / "dd.toml"
    path.write_text(DD_TOML, encoding="utf-8")
    return path


# -- 1. a column named twice --------------------------------------------------------------------------


def test_a_column_named_twice_is_refused_naming_it(rigid, tmp_path, capsys):
    # the second u (zeros) was read silently, the first ignored
    table = np.column_stack([table_of(rigid), np.zeros(rigid.t.size)])
    path = write_csv(tmp_path / "log.csv", COLUMNS + ",u", table)
    with pytest.raises(ValueError, match=r"log.csv: column u appears 2 times in the header \(columns 2, 8\); name each column once$"):
        identify(path)
    assert "column u appears 2 times" in refused(capsys, path)
    # a column the log does not use may repeat: nothing is ambiguous
    plain = identify(write_csv(tmp_path / "plain.csv", COLUMNS, table_of(rigid)))
    extra = write_csv(tmp_path / "extra.csv", COLUMNS + ",note,note", np.column_stack([table_of(rigid), table[:, -1:], table[:, -1:]]))
    assert np.array_equal(identify(extra).theta, plain.theta)


# -- 2. a log that slides sideways, given as a wheeled robot's ----------------------------------------------


def test_a_rigid_bodys_sliding_log_is_refused_for_a_differential_drive(rigid, rigid_csv, dd_toml, capsys):
    robot = dd_robot()
    assert np.max(np.abs(rigid.velocity[:, 1])) > 0.05  # it slides: v != 0, which no wheel of the robot allows
    with pytest.raises(ValueError) as caught:
        identify(rigid, robot=robot, mass=float(robot.body.mass))
    text = str(caught.value)
    assert re.match(r"log.velocity: the velocity \(.*\) in sample \d+ \(t = .* s\) breaks the no-slip constraints of "
                    r"wheel 0 \(left\), wheel 1 \(right\): n . v_p = ", text), text  # fmt: skip
    assert "more than the log's noise allows" in text and "the nearest admissible velocity is" in text
    assert "a rigid body's log is identified without robot=" in text
    # the sample named is the largest violation, and the count is of the samples that break it
    k = int(re.search(r"in sample (\d+)", text).group(1))
    v = np.abs(rigid.velocity[:, 1])
    assert v[k] >= 0.99 * v.max()
    n = int(re.search(r"among the (\d+) of \d+ samples that break it", text).group(1))
    assert 0.5 * rigid.t.size < n <= rigid.t.size
    line = refused(capsys, rigid_csv, "--scenario", dd_toml, "--mass", robot.body.mass)
    assert "columns u, v, r: the velocity" in line and re.search(r"in row \d+ \(t = ", line)
    assert "identified without --scenario" in line


@pytest.mark.filterwarnings("ignore::wmrdyn.identification.IdentificationWarning")
@pytest.mark.parametrize("sigma", [1e-3, 1e-2])
def test_a_noisy_log_that_rolls_is_not_refused(dd, sigma):
    # the tolerance is the log's own noise: white noise on u, v and r, v's included, is no slip
    robot, log = dd
    fit = identify(noisy(log, 2, sigma), robot=robot, mass=float(robot.body.mass))
    assert np.isfinite(fit.parameters["wheel_spin_inertia"]) and fit.rows == ("F_x", "M_z")
    # and a slip of a few times the noise, on one sample, is one
    bad = noisy(log, 2, sigma).velocity.copy()
    bad[300, 1] += 20 * sigma + 0.01
    with pytest.raises(
        ValueError,
        match=r"log.velocity: the velocity .* in sample 300 .* breaks the no-slip constraints.* among the 1 of 1001 samples that break it",
    ):
        identify(dataclasses.replace(log, velocity=bad), robot=robot, mass=float(robot.body.mass))


# -- 3. messages that say what happened -----------------------------------------------------------------


def test_a_header_without_rows_says_so(tmp_path, capsys):
    path = write_csv(tmp_path / "log.csv", "t,x,y,psi,u,v,r,Fx,Fy,Mz,kinetic_energy", np.zeros((0, 11)))
    with pytest.raises(ValueError, match=r"log.csv: the file has a header \(11 columns\) but no rows: a log needs its samples"):
        identify(path)
    assert "but no rows" in refused(capsys, path)


def test_zero_forces_are_no_excitation(rigid, tmp_path, capsys):
    still = dataclasses.replace(rigid, tau=np.zeros_like(rigid.tau))
    with pytest.raises(ValueError, match=r"^log: tau: zero throughout, while the velocity changes: no force excites the robot"):
        identify(still)
    path = write_csv(tmp_path / "log.csv", COLUMNS, table_of(still))
    line = refused(capsys, path)
    assert "columns Fx, Fy, Mz: zero throughout" in line and "least-squares" not in line
    # a wheeled robot's log of wheel torques that are all zero: named as such
    header = "t,u,v,r,wheel_torques_0,wheel_torques_1"
    torques = write_csv(tmp_path / "dd.csv", header, np.column_stack([rigid.t, rigid.velocity * [1, 0, 1], np.zeros((rigid.t.size, 2))]))
    with pytest.raises(ValueError, match=r"columns wheel_torques_0, wheel_torques_1: zero throughout"):
        identify(torques, robot=dd_robot(), mass=11.0)


def test_a_mass_out_of_bounds_is_refused_with_the_bounds(rigid, rigid_csv, capsys):
    for mass in (1e300, 1e13, 1e-13):
        with pytest.raises(ValueError, match=r"^mass: expected a value from 1e-12 to 1e\+12 kg, got "):
            identify(rigid, mass=mass)
    line = refused(capsys, rigid_csv, "--mass", "1e300")
    assert line == "wmrdyn identify: error: --mass expected a value from 1e-12 to 1e+12 kg, got 1e+300"
    with pytest.raises(ValueError, match=r"^wheel_spin_inertia: expected a value of magnitude at most 1e\+12 kg m\^2"):
        identify(rigid, robot=dd_robot(), wheel_spin_inertia=1e300)


def test_log_values_out_of_bounds_are_refused_naming_the_column(rigid, tmp_path, capsys):
    huge = rigid.velocity.copy()
    huge[5, 2] = 1e200  # r^2 overflows float64
    with pytest.raises(ValueError, match=r"^log.velocity\[:, 2\] \(r\): value 1e\+200 in sample 5 \(t = 0.05 s\) is out of bounds"):
        identify(dataclasses.replace(rigid, velocity=huge))
    table = table_of(rigid)
    table[7, 4] = -3e15  # Fx
    line = refused(capsys, write_csv(tmp_path / "log.csv", COLUMNS, table))
    assert "column Fx: value -3e+15 in row 8 (t = 0.07 s) is out of bounds (expected a finite value of magnitude at most 1e+12)" in line


def test_the_wheel_spin_inertia_option_takes_zero_as_the_api_does(dd, dd_toml, tmp_path, capsys):
    robot, log = dd
    with pytest.raises(SystemExit) as exit_:
        main(["identify", str(tmp_path / "any.csv"), "--scenario", str(dd_toml), "--wheel-spin-inertia", "-1"])
    assert exit_.value.code == 2
    assert "argument --wheel-spin-inertia: expected a number >= 0, got '-1'" in capsys.readouterr().err
    path = tmp_path / "dd.csv"
    log.to_csv(path)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", IdentificationWarning)  # noise-free: the filters' own error
        fit = identify(path, robot=robot, wheel_spin_inertia=0.0)
    code, out, err = cli(capsys, "identify", path, "--scenario", dd_toml, "--wheel-spin-inertia", "0")
    assert code == 0, err
    assert "I_s (each wheel)  = 0 +- 0 kg m^2  (given)" in out
    assert float(re.search(r"^  m +  = (\S+) ", out, re.M).group(1)) == pytest.approx(fit.parameters["mass"], rel=1e-5)


# -- 4. a byte-order mark ------------------------------------------------------------------------------------


def test_a_utf8_byte_order_mark_is_read(rigid, tmp_path, capsys):
    plain = write_csv(tmp_path / "plain.csv", COLUMNS, table_of(rigid))
    marked = write_csv(tmp_path / "marked.csv", COLUMNS, table_of(rigid), prefix="\ufeff")
    assert marked.read_bytes()[:3] == b"\xef\xbb\xbf"
    assert np.array_equal(identify(marked).theta, identify(plain).theta)
    code, out, err = cli(capsys, "identify", marked)
    assert code == 0, err


# -- 5. a scenario file of the robot alone -----------------------------------------------------------------


def test_a_scenario_without_a_simulation_table_gives_the_robot(dd, dd_toml, tmp_path, capsys):
    robot, log = dd
    assert "[simulation]" not in dd_toml.read_text()
    path = tmp_path / "dd.csv"
    log.to_csv(path)
    code, out, err = cli(capsys, "identify", path, "--scenario", dd_toml, "--mass", robot.body.mass)
    assert code == 0, err
    assert "I_s (each wheel)" in out and "0.004" in out
    # a rigid body's [robot] alone: identified as a rigid body
    rigid_toml = tmp_path / "body.toml"
    rigid_toml.write_text("[robot]\nmass = 12.0\ninertia = 0.4\ncentroid = [0.08, -0.03]\n", encoding="utf-8")
    plain = write_csv(
        tmp_path / "log.csv", COLUMNS, table_of(noisy(simulate(BODY, multisine(10.0, [10.0, 10.0, 0.6], offset=[3.0, 0.0, 0.0])), 1))
    )
    code, out, err = cli(capsys, "identify", plain, "--scenario", rigid_toml)
    assert code == 0 and "I_s" not in out, err
    # what the robot needs is still checked, in the file's words
    (tmp_path / "none.toml").write_text("[initial]\npose = [0.0, 0.0, 0.0]\n", encoding="utf-8")
    assert refused(capsys, path, "--scenario", tmp_path / "none.toml").endswith("none.toml: [robot]: missing table")
    (tmp_path / "bad.toml").write_text(DD_TOML.replace("wheel_radius = 0.08", "wheel_radius = -0.08"), encoding="utf-8")
    assert "bad.toml: [robot] wheel_radius" in refused(capsys, path, "--scenario", tmp_path / "bad.toml")


# -- 6. a header of megabytes ------------------------------------------------------------------------------


def test_a_huge_header_is_refused_before_it_is_read(tmp_path, capsys):
    path = tmp_path / "log.csv"
    with open(path, "w", encoding="utf-8") as fh:
        fh.write(COLUMNS + "," + ",".join(f"c{i}" for i in range(6_000_000)) + "\n0,0,0,0,0,0,0\n")  # 50 MB in one line
    assert path.stat().st_size > 45e6
    tracemalloc.start()
    start = time.perf_counter()
    try:
        with pytest.raises(ValueError, match=r"log.csv: the header line is longer than 65536 bytes .*: not a CSV log$"):
            identify(path)
        peak = tracemalloc.get_traced_memory()[1]
    finally:
        tracemalloc.stop()
    assert peak < 2**20 and time.perf_counter() - start < 2.0  # 64 KiB read, not 50 MB (was 1 GB and 30 s)
    assert "longer than 65536 bytes" in refused(capsys, path)
    wide = tmp_path / "wide.csv"  # short names, but more columns than any log: 17 kB of header
    wide.write_text(COLUMNS + "," + ",".join(f"c{i}" for i in range(3000)) + "\n", encoding="utf-8")
    with pytest.raises(ValueError, match=r"wide.csv: 3007 columns in the header, more than a log has \(at most 1024\)"):
        identify(wide)


# -- 7. a parameter the log cannot identify ------------------------------------------------------------------


@pytest.mark.parametrize("tau, velocity, parameter, motion", [
    # no yaw motion at all: F_x, F_y through the centroid at B, no M_z; r = 0 but for its noise
    ([10.0, 10.0, 0.0], (0.5, 0.0, 0.0), r"I_B: the log cannot identify I_B \(the yaw inertia about B\): its column of the "
     r"regressor \(r_dot\) carries no more than the velocity noise", "the log has no yaw acceleration: turn the robot"),
    # no linear motion at all: only M_z, at rest, about the centroid at B; u = v = 0 but for their noise
    ([0.0, 0.0, 0.6], (0.0, 0.0, 0.2), r"m: the log cannot identify the mass m: its column of the regressor "
     r"\(u_dot - r v, v_dot \+ r u\)", "the log has no linear acceleration: speed the robot up and slow it down"),
], ids=["no-yaw", "no-linear-motion"])  # fmt: skip
def test_a_parameter_the_log_cannot_identify_is_named_with_the_motion_it_needs(tau, velocity, parameter, motion, tmp_path, capsys):
    clean = simulate(CENTRED, multisine(10.0, tau, offset=[3.0 * (tau[0] > 0), 0.0, 0.0]), velocity=velocity)
    still = [2] if tau[2] == 0 else [0, 1]
    assert np.all(clean.velocity[:, still] == 0)  # the motion the log lacks, exactly
    log = noisy(clean, 3)
    with pytest.raises(ValueError) as caught:
        identify(log)
    text = str(caught.value)
    assert re.match(rf"log: {parameter}", text) and motion in text, text
    line = refused(capsys, write_csv(tmp_path / "log.csv", COLUMNS, table_of(log)))
    assert motion in line
    # the same log with the missing motion added is identified: it is the motion, not the check, that decides
    turned = noisy(simulate(CENTRED, multisine(10.0, [10.0, 10.0, 0.6], offset=[3.0, 0.0, 0.0]), velocity=(0.5, 0.0, 0.2)), 3)
    with warnings.catch_warnings():
        warnings.simplefilter("error", IdentificationWarning)
        fit = identify(turned)
    assert fit.parameters["inertia_about_body"] == pytest.approx(0.4, rel=0.01)
    assert fit.parameters["mass"] == pytest.approx(12.0, rel=0.01)
