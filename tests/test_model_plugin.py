"""A model plugs in: the lagged unicycle of ``unicycle_model.py`` (one file, under 80 lines) runs through
``simulate`` and ``simulate_batch``, compiled and in NumPy, with no change to the engine.

References: the lag's closed form, v(t) = v_c (1 - exp(-t / T_v)), w likewise, and psi(t) = psi_0 +
w_c (t - T_w (1 - exp(-t / T_w))); the position from SciPy's DOP853 at tight tolerances.
"""

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from unicycle_model import LaggedUnicycle

import wmrdyn
from wmrdyn.engine.protocol import HAVE_NUMBA

BACKENDS = ["numpy"] + (["numba"] if HAVE_NUMBA else [])
CMD = (0.8, 0.5)
T = 2.0


def reference(Tv, Tw, t):
    def f(_, y):
        return [y[3] * np.cos(y[2]), y[3] * np.sin(y[2]), y[4], (CMD[0] - y[3]) / Tv, (CMD[1] - y[4]) / Tw]

    return solve_ivp(f, (0, t[-1]), [0, 0, 0, 0, 0], t_eval=t, method="DOP853", rtol=1e-13, atol=1e-13).y.T


@pytest.mark.parametrize("backend", BACKENDS)
def test_one_unicycle_follows_the_closed_form_and_the_reference(backend):
    traj = wmrdyn.simulate(LaggedUnicycle(0.3, 0.5), duration=T, dt=1e-3, commands=CMD, backend=backend)
    t = traj.t
    np.testing.assert_allclose(traj.velocity[:, 0], CMD[0] * (1 - np.exp(-t / 0.3)), atol=1e-12)
    np.testing.assert_allclose(traj.velocity[:, 2], CMD[1] * (1 - np.exp(-t / 0.5)), atol=1e-12)
    np.testing.assert_allclose(traj.pose[:, 2], CMD[1] * (t - 0.5 * (1 - np.exp(-t / 0.5))), atol=1e-12)
    np.testing.assert_allclose(traj.pose[:, :2], reference(0.3, 0.5, t)[:, :2], atol=1e-11)
    assert np.all(traj.velocity[:, 1] == 0)
    # tau = (m v_dot, 0, I w_dot): its work (trapezoid rule over dt) is the kinetic energy gained
    np.testing.assert_allclose(traj.work[-1], traj.kinetic_energy[-1] - traj.kinetic_energy[0], rtol=1e-5)
    np.testing.assert_array_equal(traj.extra["commands"][-1], CMD)


@pytest.mark.parametrize("backend", BACKENDS)
def test_a_batch_of_unicycles_is_each_one_alone(backend):
    Tv = np.array([0.2, 0.3, 0.5, 1.0])
    batch = wmrdyn.simulate_batch(LaggedUnicycle(Tv, 0.5), duration=T, dt=1e-3, commands=CMD, backend=backend)
    assert batch.pose.shape == (4, 2001, 3)
    for i, tv in enumerate(Tv):
        alone = wmrdyn.simulate(LaggedUnicycle(tv, 0.5), duration=T, dt=1e-3, commands=CMD, backend="numpy")
        np.testing.assert_allclose(batch.pose[i], alone.pose, rtol=0, atol=1e-14)
        np.testing.assert_allclose(batch.pose[i, :, :2], reference(tv, 0.5, batch.t)[:, :2], atol=1e-11)


@pytest.mark.skipif(not HAVE_NUMBA, reason="Numba is not installed or is disabled")
def test_both_backends_give_the_same_numbers_and_a_table_input_works():
    times = np.array([0.0, 1.0, 2.0])
    table = wmrdyn.InputTable(times, np.array([[0.0, 0.0], [1.0, 0.4], [0.5, -0.2]]), name="commands")
    runs = [wmrdyn.simulate_batch(LaggedUnicycle([0.3, 0.4], 0.5), duration=T, dt=1e-2, commands=table, backend=b) for b in ("numpy", "numba")]
    np.testing.assert_array_equal(runs[0].pose, runs[1].pose)
    np.testing.assert_array_equal(runs[0].velocity, runs[1].velocity)


def test_the_unicycle_says_what_it_refuses():
    with pytest.raises(ValueError, match="velocity: a unicycle does not slip sideways"):
        wmrdyn.simulate(LaggedUnicycle(0.3, 0.5), duration=1.0, dt=1e-2, velocity=(0, 1.0, 0))
    with pytest.raises(TypeError, match="wheel_torques: a lagged unicycle takes no wheel_torques"):
        wmrdyn.simulate(LaggedUnicycle(0.3, 0.5), duration=1.0, dt=1e-2, wheel_torques=(1.0,))
