"""``wmrdyn animate`` under hostile options and signals (issue 20, the smaller ones): a frame rate out
of what a file can hold is refused in one line naming ``--fps`` and its bounds, and a Ctrl-C while
the command is still importing NumPy, Numba and the models exits 130 with one line, as later."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

from wmrdyn.engine.animation import MAX_FPS, MIN_FPS, FrameClock
from wmrdyn.io.cli import main
from wmrdyn.io.scenario import template

ROOT = Path(__file__).resolve().parents[1]
SRC = ROOT / "src"


@pytest.fixture
def short(tmp_path):
    """The rigid-body example, 1 s long."""
    path = tmp_path / "short.toml"
    path.write_text(template("rigid-body").replace("duration = 10.0", "duration = 1.0"), encoding="utf-8")
    assert "duration = 1.0" in path.read_text()
    return path


@pytest.mark.parametrize("fps", ["1e-9", "0.001", "5e-3", "1001", "1e300"])
def test_a_frame_rate_out_of_bounds_is_refused_in_one_line(fps, short, tmp_path, capsys):
    # 1e-9 frames/s was "internal error: ... OverflowError" (a GIF's delay is 16 bits of 1/100 s)
    code = main(["animate", str(short), "--out", str(tmp_path / "a.gif"), "--fps", fps])
    out, err = capsys.readouterr()
    assert code == 2 and out == "", err
    assert err.strip().splitlines() == [
        f"wmrdyn animate: error: --fps: expected a frame rate from 0.01 to 1000 frames/s (at most 50 for a GIF), got {float(fps)!r}"
    ]
    assert not (tmp_path / "a.gif").exists()
    with pytest.raises(ValueError, match=r"^fps: expected a frame rate from 0.01 to 1000 frames/s"):
        FrameClock(float(fps))


def test_the_bounds_are_what_the_files_hold(short, tmp_path, capsys):
    assert FrameClock(MIN_FPS).fps == MIN_FPS and FrameClock(MAX_FPS).fps == MAX_FPS
    # the slowest GIF: a frame held 100 s, within the 655.35 s its 16-bit delay holds
    assert FrameClock(MIN_FPS).gif_delays(2) == [100_000, 100_000]
    out = tmp_path / "slow.gif"
    code = main(["animate", str(short), "--out", str(out), "--fps", str(MIN_FPS), "-q"])
    assert code == 0, capsys.readouterr().err
    from PIL import Image

    with Image.open(out) as gif:
        assert gif.info["duration"] == 100_000  # ms: the first frame, at t = 0, then the final state
        assert gif.n_frames == 2


# -- a Ctrl-C during the imports -----------------------------------------------------------------------------

_HOLD = """
# loaded at start-up: the first import of WMRDYN_TEST_HOLD (e.g. numpy) marks WMRDYN_TEST_INSIDE and
# then waits, so that the test's SIGINT always comes while the command is inside its imports, however
# fast or loaded the machine (no sleep of the right length to guess)
import os, pathlib, sys, time


class _Hold:
    def find_spec(self, name, path=None, target=None):
        if name == os.environ["WMRDYN_TEST_HOLD"]:
            sys.meta_path.remove(self)
            pathlib.Path(os.environ["WMRDYN_TEST_INSIDE"]).touch()
            end = time.monotonic() + 120
            while time.monotonic() < end:
                time.sleep(0.02)
        return None


sys.meta_path.insert(0, _Hold())
"""


def _default_signals():  # the child takes SIGINT as a terminal's user sends it, even where the
    signal.signal(signal.SIGINT, signal.SIG_DFL)  # tests run in the background (SIGINT ignored)


@pytest.mark.parametrize("module", ["numpy", "matplotlib"], ids=["start-up imports", "the animation's imports"])
def test_sigint_during_the_imports_exits_130_with_one_line(module, short, tmp_path):
    # numpy: the first heavy import, which came before the signal handlers (a traceback, exit -2);
    # matplotlib: imported to draw, after the run
    hook = tmp_path / "hook"
    hook.mkdir()
    (hook / "sitecustomize.py").write_text(_HOLD, encoding="utf-8")
    inside = tmp_path / "inside"
    env = dict(os.environ, WMRDYN_TEST_HOLD=module, WMRDYN_TEST_INSIDE=str(inside),
               PYTHONPATH=os.pathsep.join([str(hook), str(SRC), os.environ.get("PYTHONPATH", "")]))  # fmt: skip
    cmd = [sys.executable, "-m", "wmrdyn", "animate", str(short), "--out", str(tmp_path / "a.gif"), "-q"]
    proc = subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, env=env, preexec_fn=_default_signals)
    try:
        end = time.monotonic() + 120
        while not inside.exists() and proc.poll() is None and time.monotonic() < end:
            time.sleep(0.01)
        assert inside.exists() and proc.poll() is None, proc.communicate()
        proc.send_signal(signal.SIGINT)
        out, err = proc.communicate(timeout=60)
    finally:
        if proc.poll() is None:
            proc.kill()
            proc.wait()
    assert proc.returncode == 130, (proc.returncode, err)
    assert err.strip().splitlines() == ["wmrdyn animate: interrupted (SIGINT)"], err
    assert out == "" and not (tmp_path / "a.gif").exists()
