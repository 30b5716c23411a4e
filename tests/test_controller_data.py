"""Controllers are data: a controller of wmrdyn.control is a law (a function of wmrdyn.control.laws) and
a row of numbers, so that its closed-loop kernel is compiled once per machine and library version and
loaded from the disk cache after that, whatever the gains, the reference or the object. Proven by
counting Numba's compiles (its ``numba:compile`` events), not by timing:

- a new controller with other gains, another reference (of another kind, or a table of another
  length) compiles nothing, in the same process or in a new one;
- a list of controllers of one kind gives each robot of a batch its own gains and reference, with the
  numbers of each robot run alone;
- a user's ``numba.njit`` law at the top level of an importable module is imported by the kernel
  (cached on disk); one defined elsewhere (a closure, ``__main__``) is passed to it (compiled per
  process);
- the compiled kernel gives the numbers of the NumPy twin and of the controller called in Python.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import wmrdyn
from wmrdyn.control import Circle, ComputedTorque, FigureEight, Line, TableReference, Tracking, VelocityPID
from wmrdyn.engine import kernel as K
from wmrdyn.engine.inputs import Compiled
from wmrdyn.engine.protocol import HAVE_NUMBA

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="the compiled kernels need Numba")

ROOT = Path(__file__).resolve().parents[1]
DRIVE = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.1, 0.0)), 0.07, 0.21, wheel_mass=0.5, wheel_spin_inertia=0.01)
RUN = dict(duration=0.3, dt=1e-3, pose=(0.2, -0.1, 0.1), progress=False, backend="numba")


def _table(n):
    t = np.linspace(0.0, 10.0, n)
    return TableReference(t, np.stack([np.cos(0.4 * t) * 2.0, np.sin(0.3 * t) + 0.5 * t], -1))


def _compiles(run) -> int:
    """How many functions Numba compiles (not loads from its cache) while ``run()`` runs."""
    from numba.core import event

    count = [0]

    class Counter(event.Listener):
        def on_start(self, ev):
            count[0] += 1

        def on_end(self, ev):
            pass

    with event.install_listener("numba:compile", Counter()):
        run()
    return count[0]


def test_new_gains_and_references_compile_nothing_in_the_same_process():
    first = Tracking(DRIVE, FigureEight(size=1.0, period=10.0))
    wmrdyn.simulate(DRIVE, wheel_torques=first, **RUN)  # compiles the kernel, or loads it
    others = [Tracking(DRIVE, Circle((0.0, 1.0), 2.0, 0.5), k=(1.0, 5.0, 3.0), kv=8.0),
              Tracking(DRIVE, Line((0.0, 0.0), 0.3, 0.8), kv=20.0), Tracking(DRIVE, _table(8)), Tracking(DRIVE, _table(40))]  # fmt: skip
    for ctrl in others:
        assert _compiles(lambda ctrl=ctrl: wmrdyn.simulate(DRIVE, wheel_torques=ctrl, **RUN)) == 0, ctrl.reference


def test_the_kernel_is_keyed_by_the_kind_of_law_never_by_its_data():
    a = ComputedTorque(wmrdyn.RigidBody(2.0, 0.5), Circle(), kp=3.0)
    b = ComputedTorque(wmrdyn.RigidBody(5.0, 0.7, (0.1, 0.0)), FigureEight(), kp=[1.0, 2.0, 3.0], kd=9.0)
    assert a.as_law()[0] is b.as_law()[0]
    assert not np.array_equal(a.as_law()[1], b.as_law()[1])
    closed = [(0, 3, True, 0, K.closed_source(wmrdyn.engine.inputs._law_input(c, "tau", 3))) for c in (a, b)]
    assert closed[0] == closed[1]
    source = K.kernel_source(wmrdyn.RigidBody(2.0, 0.5).dynamics("centroidal"), tuple(closed[:1]))
    assert "cache=True" in source and "cache=False" not in source
    assert "from wmrdyn.control.laws import computed_torque as _c0" in source


_CHILD = """
import json, sys
import numpy as np
sys.path.insert(0, sys.argv[1])
import test_controller_data as T
import compiled_laws
import wmrdyn
from wmrdyn.control import Circle, Tracking, VelocityPID
ctrl = Tracking(T.DRIVE, Circle((1.0, 0.0), 1.5, -0.4), k=(3.0, 6.0, 2.0), kv=12.0)
pid = VelocityPID(T.DRIVE, (0.4, 0.0, 0.2), kp=[9.0, 0.0, 3.0], ki=[2.0, 0.0, 1.0])
n = T._compiles(lambda: (wmrdyn.simulate(T.DRIVE, wheel_torques=ctrl, **T.RUN), wmrdyn.simulate(T.DRIVE, wheel_torques=pid, **T.RUN),
                         wmrdyn.simulate(wmrdyn.RigidBody(2.0, 0.5), tau=compiled_laws.push, **T.RUN)))
print(json.dumps(n))
"""


def test_a_new_process_loads_the_closed_loop_kernels_from_the_disk_cache():
    import compiled_laws

    # this process compiles (or loads) the kernels of each kind once...
    wmrdyn.simulate(DRIVE, wheel_torques=Tracking(DRIVE, FigureEight()), **RUN)
    wmrdyn.simulate(DRIVE, wheel_torques=VelocityPID(DRIVE, (0.5, 0.0, 0.0), kp=[5.0, 0.0, 1.0], ki=[1.0, 0.0, 0.5]), **RUN)
    wmrdyn.simulate(wmrdyn.RigidBody(2.0, 0.5), tau=compiled_laws.push, **RUN)
    # ... and a new process, with other gains and references, compiles nothing
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT / "src"), os.environ.get("PYTHONPATH", "")]))
    out = subprocess.run([sys.executable, "-c", _CHILD, str(ROOT / "tests")], capture_output=True, text=True, env=env, timeout=600)
    assert out.returncode == 0, out.stderr
    assert json.loads(out.stdout.strip().splitlines()[-1]) == 0


def test_an_importable_compiled_law_is_imported_and_a_closure_is_passed():
    import compiled_laws
    import numba

    imported = K.closed_source(Compiled(compiled_laws.push, "tau", 3))
    assert imported[:3] == ("call", "compiled_laws", "push")

    def local(t, pose, velocity):
        return 1.0, 0.0, 0.0

    assert K.closed_source(Compiled(numba.njit(local), "tau", 3)) is None  # a closure: compiled once per process
    body = wmrdyn.RigidBody(2.0, 0.5)
    kw = dict(RUN, velocity=(0.1, 0.0, 0.0))
    a = wmrdyn.simulate(body, tau=compiled_laws.push, **kw)
    b = wmrdyn.simulate(body, tau=compiled_laws.push.py_func, **dict(kw, backend="numpy"))
    np.testing.assert_allclose(a.pose, b.pose, rtol=0, atol=1e-13)
    np.testing.assert_allclose(a.tau, b.tau, rtol=0, atol=1e-13)


def test_a_list_of_controllers_gives_each_robot_its_own_gains_and_reference():
    ctrls = [Tracking(DRIVE, FigureEight(size=1.0, period=10.0)), Tracking(DRIVE, Circle((0.0, 1.0), 1.0, 0.4), k=(1.0, 4.0, 2.0), kv=6.0),
             Tracking(DRIVE, _table(12), kv=15.0)]  # fmt: skip
    poses = np.array([[0.2, -0.1, 0.1], [0.0, 0.0, 0.0], [1.5, 0.3, 0.4]])
    run = dict(RUN, duration=1.0)
    run.pop("pose")
    batch = wmrdyn.simulate_batch(DRIVE, wheel_torques=ctrls, pose=poses, **run)
    twin = wmrdyn.simulate_batch(DRIVE, wheel_torques=ctrls, pose=poses, **dict(run, backend="numpy"))
    for i, ctrl in enumerate(ctrls):
        alone = wmrdyn.simulate(DRIVE, wheel_torques=ctrl, pose=poses[i], **run)
        python = wmrdyn.simulate(DRIVE, wheel_torques=lambda t, p, v, c=ctrl: c(t, p, v), pose=poses[i], **dict(run, backend="numpy"))
        for other in (alone, python):
            np.testing.assert_allclose(batch.pose[i], other.pose, rtol=0, atol=1e-12)
            np.testing.assert_allclose(batch.extra["wheel_torques"][i], other.extra["wheel_torques"], rtol=0, atol=1e-10)
        np.testing.assert_allclose(twin.pose[i], batch.pose[i], rtol=0, atol=1e-12)
    assert np.abs(batch.pose[0, -1] - batch.pose[1, -1]).max() > 0.1


def test_a_batch_of_pids_starts_each_robot_from_its_own_state():
    ctrls = [
        VelocityPID(DRIVE, (0.5, 0.0, 0.1), kp=[5.0, 0.0, 1.0], ki=[1.0, 0.0, 0.5], initial=[0.1 * i, 0.0, -0.05 * i]) for i in range(3)
    ]
    run = dict(RUN)
    run.pop("pose")
    batch = wmrdyn.simulate_batch(DRIVE, wheel_torques=ctrls, **run)
    for i, ctrl in enumerate(ctrls):
        alone = wmrdyn.simulate(DRIVE, wheel_torques=ctrl, **run)
        np.testing.assert_allclose(batch.extra["controller_state"][i], alone.extra["controller_state"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(batch.pose[i], alone.pose, rtol=0, atol=1e-12)
    np.testing.assert_allclose(batch.extra["controller_state"][:, 0, 0], [0.0, 0.1, 0.2])


def test_a_batch_of_controllers_must_be_of_one_kind():
    with pytest.raises(ValueError, match="wheel_torques: a batch of controllers must be of one kind"):
        wmrdyn.simulate_batch(DRIVE, wheel_torques=[Tracking(DRIVE, Line()), VelocityPID(DRIVE, (0.5, 0.0, 0.0))], **RUN)
    with pytest.raises(ValueError, match="numbers of robots do not agree"):
        wmrdyn.simulate_batch(DRIVE, wheel_torques=[Tracking(DRIVE, Line())] * 3, **dict(RUN, pose=np.zeros((2, 3))))
