"""The first run on a machine: small jobs do not wait for Numba's compile, large ones say that they do.

Each test runs in fresh processes with an empty ``NUMBA_CACHE_DIR``, as on a machine where wmrdyn was
just installed. No timing is asserted (that is ``benchmarks/run.py``'s "First run" table); what is
checked is where each job runs, what it prints, and that the numbers do not depend on it.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import pytest

from wmrdyn.engine.protocol import HAVE_NUMBA

ROOT = Path(__file__).resolve().parents[1]

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="Numba is not installed or disabled")

# what a job chose: every decision of wmrdyn.engine._compile.pick_backend, printed as JSON at exit
_SPY = """
import atexit, json, sys
import wmrdyn.engine._compile as c
chosen = []
_pick = c.pick_backend
def spy(dyn, kernel, args, **kw):
    chosen.append((dyn.name, _pick(dyn, kernel, args, **kw)))
    return chosen[-1][1]
c.pick_backend = spy
atexit.register(lambda: print("CHOSEN=" + json.dumps(chosen)))
"""


RIGID = "a rigid body (centroidal coordinates)"
FIXED = "a wheeled robot of fixed geometry (mobility coordinates)"


def _env(cache: Path, background: bool = False) -> dict:
    return dict(
        os.environ,
        NUMBA_CACHE_DIR=str(cache),
        WMRDYN_BACKGROUND_COMPILE="1" if background else "0",
        PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]),
    )


def _python(code: str, env: dict, cwd: Path) -> tuple[list, str, str]:
    done = subprocess.run([sys.executable, "-c", _SPY + code], env=env, cwd=cwd, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    line = next(ln for ln in done.stdout.splitlines() if ln.startswith("CHOSEN="))
    return json.loads(line[len("CHOSEN=") :]), done.stdout, done.stderr


def _cached_kernels(cache: Path) -> list[str]:
    return sorted(p.name for p in cache.rglob("*.nbi"))


SMALL = """
import numpy as np, wmrdyn
from wmrdyn.io.scenario import default_scenario
s = default_scenario()
traj = wmrdyn.simulate(s.robot, **s.simulation_options())
np.save("small.npy", np.hstack([traj.pose, traj.velocity, traj.kinetic_energy[:, None]]))
"""

LARGE = """
import numpy as np, wmrdyn
robots = wmrdyn.RigidBody(mass=np.linspace(8, 16, 20000), inertia=0.7, centroid=(0.15, -0.08))
wmrdyn.simulate_batch(robots, duration=1.0, dt=1e-3, velocity=(0.8, -0.3, 2.0), tau=(1.0, 0.0, 0.2), save_every=0)
"""


WARM_JOBS = """
robot = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(8.0, 0.25, (0.08, 0.0)), wheel_radius=0.06, half_track=0.18,
                                 wheel_mass=0.4, wheel_spin_inertia=7.2e-4)
wmrdyn.simulate(robot, duration=1.0, dt=1e-3, velocity=(0.3, 0.0, 0.1), wheel_torques=[0.3, 0.25])
wmrdyn.simulate_batch(robot, duration=0.1, dt=1e-3, wheel_torques=np.array([[[0.3, 0.25]]] * 101), save_every=10)
"""


def test_small_jobs_take_the_numpy_twin_until_a_large_job_compiles_and_a_warm_up_compiles_what_they_use(tmp_path):
    """A small job takes the twin and compiles nothing; a large one compiles, and the small one then runs
    compiled, to the same bits. Then ``_compile._main`` with the models' names (what ``compile_now`` runs)
    compiles the differential drive's kernel, for the signature that its jobs use: they find it compiled
    (one cache for both parts, so that the rigid body's kernel is compiled once)."""
    cache = tmp_path / "cache"
    env = _env(cache)
    chosen, _, err = _python(SMALL, env, tmp_path)
    assert chosen == [[RIGID, "numpy"]]
    assert err == ""  # nothing to say: the job did not wait
    assert _cached_kernels(cache) == []  # and nothing was compiled
    first = (tmp_path / "small.npy").read_bytes()

    chosen, _, err = _python(LARGE, env, tmp_path)
    assert chosen == [[RIGID, "numba"]]
    assert err.count("compiling the kernels of a rigid body (centroidal coordinates), once per machine, about") == 1
    assert len(_cached_kernels(cache)) == 1

    chosen, _, err = _python(SMALL, env, tmp_path)
    assert chosen == [[RIGID, "numba"]]  # now loaded from the cache
    assert err == ""
    assert (tmp_path / "small.npy").read_bytes() == first  # the same numbers to the bit on both paths

    from wmrdyn.engine._compile import _COMMAND

    names = ["rigid body (centroidal)", "differential drive"]
    done = subprocess.run([sys.executable, "-c", _COMMAND, *names], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0, done.stderr
    assert len(_cached_kernels(cache)) == 2
    chosen, _, err = _python(SMALL + WARM_JOBS, env, tmp_path)
    assert chosen == [[RIGID, "numba"], [FIXED, "numba"], [FIXED, "numba"]]
    assert len(_cached_kernels(cache)) == 2 and err == ""


def test_a_small_job_compiles_the_kernel_in_the_background(tmp_path):
    cache = tmp_path / "cache"
    env = _env(cache, background=True)
    chosen, _, _ = _python(SMALL, env, tmp_path)
    assert chosen == [[RIGID, "numpy"]]
    deadline = time.monotonic() + 240
    while not _cached_kernels(cache) and time.monotonic() < deadline:
        time.sleep(0.5)
    assert _cached_kernels(cache), "the background compile wrote nothing"
    # the detached process may still be writing (a loaded machine): the next jobs run compiled once it is
    # done, whenever that is; the same job is asked again until then (no timing luck)
    while True:
        chosen, _, _ = _python(SMALL, env, tmp_path)
        if chosen == [[RIGID, "numba"]] or time.monotonic() > deadline:
            break
        time.sleep(0.5)
    assert chosen == [[RIGID, "numba"]]


def test_is_compiled_answers_true_where_numbas_cache_cannot_be_read():
    from wmrdyn.engine._compile import is_compiled

    class Opaque:  # a dispatcher of another Numba, whose typing API differs
        def typeof_pyval(self, value):
            raise RuntimeError("another Numba")

    class Kernel:  # what kernel.compiled gives: a dispatcher and the arguments of one call
        dispatcher = Opaque()

        def arguments(self, args):
            return (0, 1) + tuple(args)

    assert is_compiled(Kernel(), (1,)) is True


def test_is_compiled_remembers_a_yes_for_arguments_of_the_same_kinds():
    import numpy as np

    from wmrdyn.engine._compile import is_compiled

    class Counting:  # a dispatcher compiled for the types of its overloads, counting its typings
        __name__ = "advance"

        def __init__(self):
            self.typed, self.overloads, self._cache = 0, {}, None

        def typeof_pyval(self, value):
            self.typed += 1
            return (type(value), getattr(value, "dtype", None), np.ndim(value))

    class Kernel:
        module_name = "test_first_run_counting_kernel"

        def __init__(self):
            self.dispatcher = Counting()

        def arguments(self, args):
            return (0, 1) + tuple(args)

    k = Kernel()
    args = (np.zeros((3, 2)), 1e-3, 4)
    assert is_compiled(k, args) is True  # no overload and no cache to read: the answer is yes, not remembered
    assert k.dispatcher.typed == 5
    k.dispatcher.overloads = {tuple(k.dispatcher.typeof_pyval(a) for a in k.arguments(args)): None}
    k.dispatcher.typed = 0
    assert is_compiled(k, args) is True and k.dispatcher.typed == 5  # typed once, then remembered
    assert is_compiled(k, (np.ones((5, 2)), 2e-3, 7)) is True and k.dispatcher.typed == 5  # the same kinds: not typed
    is_compiled(k, (np.zeros((3, 2), dtype=np.float32), 1e-3, 4))  # another dtype is typed again
    assert k.dispatcher.typed == 10
    other = Kernel()  # another kernel of the same module and function name shares what was found
    assert is_compiled(other, (np.zeros((3, 2)), 1e-3, 4)) is True and other.dispatcher.typed == 0


_COUNT = """
import json, sys
from numba.core import event
compiled = []
class Counter(event.Listener):
    def on_start(self, ev):
        compiled.append(ev.data["dispatcher"].py_func.__name__)
    def on_end(self, ev):
        pass
event.register("numba:compile", Counter())
open(sys.argv[1], "w").close()  # started
import wmrdyn
wmrdyn.simulate(wmrdyn.RigidBody(3.0, 0.4, (0.05, 0.02)), duration=0.05, dt=1e-3, tau=[0.2, 0.1, 0.05], backend="numba", progress=False)
print("COMPILED=" + json.dumps(compiled))
"""


def test_processes_that_need_one_kernel_at_once_compile_it_once(tmp_path):
    # two processes start the same new kernel together: one compiles it, the other waits for it and
    # loads it from the disk cache (whichever comes first; the sum is what is certain)
    env = _env(tmp_path / "cache")
    procs = [subprocess.Popen([sys.executable, "-c", _COUNT, str(tmp_path / f"started{k}")], env=env, stdout=subprocess.PIPE,
                              stderr=subprocess.PIPE, text=True) for k in range(2)]  # fmt: skip
    outs = [p.communicate(timeout=600) for p in procs]
    assert all(p.returncode == 0 for p in procs), [err for _, err in outs]
    counts = [json.loads(next(ln for ln in out.splitlines() if ln.startswith("COMPILED="))[len("COMPILED=") :]) for out, _ in outs]
    assert sorted(c.count("advance") for c in counts) == [0, 1], counts
