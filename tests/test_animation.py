"""Animations: the frame timing rule, the robot drawn where the trajectory puts it (B's magenta marker
against the world-to-pixel view, in the first and last frames of every example), a batch in one
view, ``wmrdyn simulate --animate`` (all files or none), and the refused options."""

import os
import re
import stat
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from PIL import Image

import wmrdyn
from wmrdyn.engine import animation
from wmrdyn.engine.animation import B_COLOUR, FrameClock, View
from wmrdyn.io.cli import main
from wmrdyn.io.scenario import TEMPLATES, load_scenario, template

SRC = Path(__file__).resolve().parents[1] / "src"


def short_scenario(tmp_path, name="rigid-body", duration="0.63", file="s.toml"):
    text = re.sub(r"^duration = [0-9.]+", f"duration = {duration}", template(name), count=1, flags=re.M)
    path = tmp_path / file
    path.write_text(text)
    return path


def frames_of(path):
    """Every frame of a GIF as an RGB array, with its delay [ms], and the view in its comment."""
    with Image.open(path) as im:
        view = View.from_comment(im.info["comment"])
        frames, delays = [], []
        for k in range(im.n_frames):
            im.seek(k)
            frames.append(np.asarray(im.convert("RGB")))
            delays.append(im.info["duration"])
    return frames, delays, view


def marker_pixels(frame):
    """(column, row) of every pixel of B's colour."""
    rows, cols = np.nonzero(np.all(frame == np.array(B_COLOUR, dtype=np.uint8), axis=-1))
    return np.column_stack([cols, rows]).astype(float)


def assert_marker_at(frame, view, xy, tol=1.0):
    """One 5 x 5 marker of B's exact colour, centred within ``tol`` pixels of (x, y) [m] mapped by the view."""
    pixels = marker_pixels(frame)
    assert len(pixels) == 25, f"{len(pixels)} pixels of B's colour (the marker is 5 x 5 and nothing else has it)"
    expected = view.to_pixels(xy)
    assert np.linalg.norm(pixels.mean(axis=0) - expected) <= tol, (pixels.mean(axis=0), expected)


# -- the frame timing rule ------------------------------------------------------------------------------


def test_frame_times_on_the_grid_and_the_final_state_where_it_falls_between():
    clock = FrameClock(fps=10, speed=1)
    np.testing.assert_allclose(clock.times(0.0, 1.0), np.linspace(0.0, 1.0, 11), atol=1e-12)  # 1.0 on the grid
    t = clock.times(0.0, 1.05)  # the last partial interval: one more frame at the final time
    assert len(t) == 12 and t[-1] == 1.05 and abs(t[-2] - 1.0) < 1e-12
    assert len(clock.times(0.0, 1.0 + 1e-9)) == 11  # within 1e-6 frame periods of the grid: no extra frame
    assert len(clock.times(0.0, 0.0)) == 1
    fast = FrameClock(fps=20, speed=4)  # h = 0.2 s of simulated time per frame
    assert fast.step == 0.2 and fast.count(0.0, 1.0) == 6 and fast.count(0.0, 1.1) == 7


def test_gif_delays_are_whole_hundredths_with_the_exact_average():
    assert FrameClock(fps=20).gif_delays(5) == [50] * 5
    assert FrameClock(fps=25).gif_delays(3) == [40] * 3
    delays = FrameClock(fps=30).gif_delays(30)  # 33.3 ms is no whole hundredth: 30 and 40 ms, 1 s in all
    assert set(delays) == {30, 40} and sum(delays) == 1000


@pytest.mark.parametrize("fps, speed, name", [(0, 1, "fps"), (-2, 1, "fps"), (float("nan"), 1, "fps"), (float("inf"), 1, "fps"),
                                              ("x", 1, "fps"), (20, 0, "speed"), (20, float("nan"), "speed")])  # fmt: skip
def test_bad_fps_or_speed_is_refused_naming_it(fps, speed, name):
    with pytest.raises(ValueError, match=rf"^{name}: expected"):
        FrameClock(fps, speed)


def test_too_many_frames_are_refused_with_what_fits():
    assert FrameClock(fps=1, speed=1).check(0.0, 9999.0) == 10000  # the limit, just
    assert FrameClock(fps=1, speed=1).count(0.0, 9999.5) == 10001
    with pytest.raises(ValueError) as refused:
        FrameClock(fps=50, speed=0.01).times(0.0, 10.0)
    text = str(refused.value)
    assert text.startswith("fps, speed: 10 s at 50 frames/s and speed 0.01 makes more than 10000 frames, the limit")
    speed, fps = map(float, re.search(r"use speed >= ([0-9.e+-]+) or fps <= ([0-9.e+-]+)$", text).groups())
    assert FrameClock(fps=50, speed=speed).count(0.0, 10.0) <= 10000 and FrameClock(fps=fps, speed=0.01).count(0.0, 10.0) <= 10000


# -- every example, drawn where its trajectory is -------------------------------------------------------


@pytest.mark.parametrize("name", list(TEMPLATES))
def test_wmrdyn_animate_draws_each_example_where_its_trajectory_is(tmp_path, name, capsys):
    scenario = short_scenario(tmp_path, name)
    out = tmp_path / "a.gif"
    assert main(["animate", str(scenario), "--out", str(out), "--fps", "20", "--speed", "1"]) == 0
    assert "frames:       14" in capsys.readouterr().out
    frames, delays, view = frames_of(out)
    # 0.63 s at h = 0.05 s: t = 0, 0.05, ..., 0.6 (13 frames), and 0.63, the final state
    assert len(frames) == 14
    assert delays == [50] * 14  # 1000 / fps ms
    s = load_scenario(scenario)
    traj = wmrdyn.simulate(s.robot, **s.simulation_options())
    assert traj.t[-1] == pytest.approx(0.63)
    assert view == animation.animation_view(traj, s.robot, fps=20, speed=1)
    assert_marker_at(frames[0], view, traj.pose[0, :2])
    assert_marker_at(frames[-1], view, traj.pose[-1, :2])
    # the robot moves on the view: somewhere between, B is where the interpolated trajectory puts it
    t7 = 7 * 0.05
    assert_marker_at(frames[7], view, [np.interp(t7, traj.t, traj.pose[:, j]) for j in (0, 1)])


def test_the_wheels_turn_with_the_recorded_steering(tmp_path):
    s = load_scenario(short_scenario(tmp_path, "car-like", duration="3.0"))
    traj = wmrdyn.simulate(s.robot, **s.simulation_options())
    assert np.ptp(traj.extra["steering"]) > 0.1
    start, steered = s.robot.footprint(steering=traj.extra["steering"][0]), s.robot.footprint(steering=[0.3])
    front = [2, 3]  # the steered front wheels turn, the rear ones do not
    assert not np.allclose(start.solids[front[0]], steered.solids[front[0]])
    np.testing.assert_allclose(start.solids[0], steered.solids[0])
    plan = animation._plan(animation._robots(traj, s.robot), FrameClock(10, 1), (640, 480))
    first, later = plan.shapes[0][0], plan.shapes[0][-1]
    assert not np.allclose(first.solids[2], later.solids[2])


# -- the footprints -----------------------------------------------------------------------------------


def test_a_rigid_body_draws_as_a_plate_of_its_inertia_with_a_heading_triangle():
    body = wmrdyn.RigidBody(12.0, 0.7, (0.15, -0.08))
    fp = body.footprint()
    a = np.sqrt(6 * 0.7 / 12.0)  # the square plate of the same m and I_cz
    np.testing.assert_allclose(np.ptp(fp.outline, axis=0), [a, a])
    np.testing.assert_allclose(fp.outline.mean(axis=0), fp.centroid)
    np.testing.assert_allclose(fp.centroid, (0.15, -0.08))
    tip = fp.solids[0][np.argmax(fp.solids[0][:, 0])]
    assert tip[0] > fp.centroid[0] and tip[1] == pytest.approx(fp.centroid[1])  # it points along x_B
    with pytest.raises(ValueError, match="footprint: expected one body"):
        wmrdyn.RigidBody([1.0, 2.0], 0.5).footprint()


def test_a_model_without_a_footprint_is_drawn_as_a_triangle(tmp_path):
    body = wmrdyn.RigidBody(2.0, 0.1)
    traj = wmrdyn.simulate(body, duration=1.0, dt=0.01, velocity=(1.0, 0.0, 0.5))
    result = traj.animate(tmp_path / "t.gif", fps=10, speed=1)  # no model
    frames, delays, view = frames_of(result.path)
    assert len(frames) == result.n_frames == 11 and delays == [100] * 11
    assert_marker_at(frames[-1], view, traj.pose[-1, :2])


# -- a batch in one view --------------------------------------------------------------------------------


def test_a_batch_draws_every_robot_in_one_view(tmp_path):
    body = wmrdyn.RigidBody(4.0, 0.2, (0.05, 0.0))
    starts = np.array([[0.0, 0.0, 0.0], [0.0, 3.0, 0.5], [3.0, 0.0, -1.0]])
    batch = wmrdyn.simulate_batch(body, duration=2.0, dt=0.01, pose=starts, velocity=(0.5, 0.0, 0.3))
    result = batch.animate(tmp_path / "b.gif", model=body, fps=10, speed=2)
    frames, delays, view = frames_of(result.path)
    assert len(frames) == 11 and delays == [100] * 11
    for frame, k in ((frames[0], 0), (frames[-1], -1)):
        pixels = marker_pixels(frame)
        assert len(pixels) == 3 * 25
        for xy in batch.pose[:, k, :2]:
            expected = view.to_pixels(xy)
            near = pixels[np.linalg.norm(pixels - expected, axis=1) < 5]
            assert len(near) == 25 and np.linalg.norm(near.mean(axis=0) - expected) <= 1.0
    with pytest.raises(ValueError, match=r"model: expected one model or one per robot \(3\), got 2"):
        batch.animate(tmp_path / "c.gif", model=[body, body])


# -- wmrdyn simulate --animate --------------------------------------------------------------------------


def test_simulate_animate_writes_the_gif_beside_the_csv_and_the_plot(tmp_path):
    out = tmp_path / "o"
    assert main(["simulate", str(short_scenario(tmp_path, "omni3")), "--out", str(out), "--animate", "--fps", "10", "-q"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["trajectory.csv", "trajectory.gif", "trajectory.png"]
    frames, delays, view = frames_of(out / "trajectory.gif")
    assert len(frames) == 8 and delays == [100] * 8  # t = 0, 0.1, ..., 0.6 and 0.63
    traj = wmrdyn.Trajectory.from_csv(out / "trajectory.csv")
    assert_marker_at(frames[-1], view, traj.pose[-1, :2])


def test_simulate_animate_writes_nothing_when_the_animation_fails(tmp_path, monkeypatch, capsys):
    def broken(*args, **kwargs):
        raise OSError(28, "No space left on device", str(args[1]))

    monkeypatch.setattr(animation, "animate", broken)
    out = tmp_path / "o"
    out.mkdir()
    assert main(["simulate", str(short_scenario(tmp_path)), "--out", str(out), "--animate", "-q"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and "cannot write trajectory.gif (No space left on device); nothing was written" in err
    assert list(out.iterdir()) == []  # no CSV, no PNG, no temporary file


def test_simulate_animate_refuses_a_folder_in_the_gif_s_place_before_the_run(tmp_path, capsys):
    out = tmp_path / "o"
    (out / "trajectory.gif").mkdir(parents=True)
    assert main(["simulate", str(short_scenario(tmp_path)), "--out", str(out), "--animate"]) == 2
    assert "trajectory.gif is a folder" in capsys.readouterr().err
    assert [p.name for p in out.iterdir()] == ["trajectory.gif"]


def test_fps_and_speed_need_animate_on_simulate(tmp_path, capsys):
    assert main(["simulate", str(short_scenario(tmp_path)), "--out", str(tmp_path / "o"), "--speed", "2"]) == 2
    assert "--speed: only with --animate" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()


# -- refused before the run -----------------------------------------------------------------------------


@pytest.fixture
def no_run(monkeypatch):
    """Any simulation fails the test: the refusals must come first."""
    from wmrdyn.io import cli

    def simulate(*args, **kwargs):
        raise AssertionError("simulated before refusing")

    monkeypatch.setattr(cli, "_simulate", simulate)


@pytest.mark.parametrize("options, message", [
    (["--fps", "60"], "--fps: a GIF plays at most 50 frames/s"),
    (["--speed", "1e-4"], "--fps, --speed: 0.63 s at 20 frames/s and speed 0.0001 makes more than 10000 frames"),
    (["--out", "{tmp}/a.png"], "--out {tmp}/a.png: expected a file ending in .gif or .mp4"),
    (["--out", "{tmp}/missing/a.gif"], "--out {tmp}/missing/a.gif: the folder {tmp}/missing does not exist"),
    (["--out", "{tmp}"], "expected a file ending in .gif or .mp4"),
])  # fmt: skip
def test_bad_options_are_refused_in_one_line_before_the_run(tmp_path, capsys, no_run, options, message):
    options = [o.replace("{tmp}", str(tmp_path)) for o in options]
    assert main(["animate", str(short_scenario(tmp_path)), *options]) == 2
    err = capsys.readouterr().err.strip()
    assert err.count("\n") == 0 and message.replace("{tmp}", str(tmp_path)) in err, err
    assert not list(tmp_path.glob("*.gif"))


@pytest.mark.parametrize("value", ["0", "-1", "nan", "inf", "fast"])
def test_non_positive_or_non_finite_fps_and_speed_are_usage_errors(tmp_path, capsys, no_run, value):
    for option in ("--fps", "--speed"):
        with pytest.raises(SystemExit) as exit_:
            main(["animate", str(short_scenario(tmp_path)), option, value])
        assert exit_.value.code == 2
        assert f"argument {option}: expected a number > 0" in capsys.readouterr().err


def run_cli(*args, env=None, cwd=None):
    env = dict(os.environ if env is None else env, PYTHONPATH=str(SRC))
    return subprocess.run([sys.executable, "-m", "wmrdyn", *map(str, args)], capture_output=True, text=True, env=env, cwd=cwd, timeout=300)


def test_mp4_without_ffmpeg_is_refused_saying_it_is_needed(tmp_path):
    empty = tmp_path / "bin"
    empty.mkdir()
    proc = run_cli("animate", "--out", tmp_path / "a.mp4", env=dict(os.environ, PATH=str(empty)))
    assert proc.returncode == 2
    assert proc.stderr.strip() == (f"wmrdyn animate: error: --out {tmp_path / 'a.mp4'}: writing a.mp4 (MP4) needs ffmpeg on the PATH, "
                                   "and there is none; install ffmpeg, or write a .gif")  # fmt: skip
    assert not (tmp_path / "a.mp4").exists()


def test_mp4_frames_go_to_ffmpeg_as_raw_rgb(tmp_path, monkeypatch):
    """A stand-in ffmpeg that counts the bytes it is given: every frame, whole, in RGB."""
    bin_ = tmp_path / "bin"
    bin_.mkdir()
    fake = bin_ / "ffmpeg"
    fake.write_text(f"#!{sys.executable}\nimport sys\nn = len(sys.stdin.buffer.read())\nopen(sys.argv[-1], 'w').write(str(n))\n")
    fake.chmod(fake.stat().st_mode | stat.S_IXUSR)
    monkeypatch.setenv("PATH", f"{bin_}{os.pathsep}{os.environ.get('PATH', '')}")
    traj = wmrdyn.simulate(wmrdyn.RigidBody(2.0, 0.1), duration=1.0, dt=0.01, velocity=(1.0, 0.0, 0.5))
    result = traj.animate(tmp_path / "a.mp4", fps=10, size=(320, 240))
    assert result.n_frames == 11
    assert (tmp_path / "a.mp4").read_text() == str(11 * 320 * 240 * 3)


def test_wmrdyn_animate_runs_the_default_scenario(tmp_path):
    proc = run_cli("animate", "--fps", "2", "--speed", "5", cwd=tmp_path)  # 10 s at 2.5 s a frame: 5 frames
    assert proc.returncode == 0, proc.stderr
    frames, delays, view = frames_of(tmp_path / "trajectory.gif")
    assert len(frames) == 5 and delays == [500] * 5
    assert "wrote:        trajectory.gif" in proc.stdout
    proc = run_cli("animate", "--help")
    assert proc.returncode == 0 and "--speed" in proc.stdout and "1000 / fps ms" in proc.stdout


def test_the_api_refuses_bad_files_and_sizes(tmp_path):
    traj = wmrdyn.simulate(wmrdyn.RigidBody(2.0, 0.1), duration=0.2, dt=0.01)
    with pytest.raises(ValueError, match=r"^path: expected a file ending in .gif or .mp4"):
        traj.animate(tmp_path / "a.png")
    with pytest.raises(ValueError, match=r"^size: expected \(width, height\)"):
        traj.animate(tmp_path / "a.gif", size=(641, 480))
    with pytest.raises(ValueError, match=r"^fps: a GIF plays at most 50"):
        traj.animate(tmp_path / "a.gif", fps=60)
    assert list(tmp_path.iterdir()) == []


def test_the_static_background_is_drawn_through_the_same_view(tmp_path):
    """Matplotlib draws the axes and the faint whole path once; Pillow draws the rest: both on one map."""
    body = wmrdyn.RigidBody(2.0, 0.01)
    traj = wmrdyn.simulate(body, duration=2.0, dt=0.01, pose=(0.0, 0.37, 0.0), velocity=(2.0, 0.0, 0.0))  # y = 0.37 m
    frames, _, view = frames_of(traj.animate(tmp_path / "line.gif", model=body, fps=5).path)
    column = int(round(view.to_pixels([3.0, 0.37])[0]))  # ahead of the robot in the first frame: the faint path only
    pixels = frames[0][:, column].astype(int)
    bluish = np.nonzero((pixels[:, 2] - pixels[:, 0] > 8) & (pixels.sum(axis=1) < 740))[0]
    expected_row = view.to_pixels([3.0, 0.37])[1]
    assert len(bluish) and abs(bluish.mean() - expected_row) <= 1.0, (bluish, expected_row)
