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
    runs = [
        wmrdyn.simulate_batch(LaggedUnicycle([0.3, 0.4], 0.5), duration=T, dt=1e-2, commands=table, backend=b) for b in ("numpy", "numba")
    ]
    np.testing.assert_array_equal(runs[0].pose, runs[1].pose)
    np.testing.assert_array_equal(runs[0].velocity, runs[1].velocity)


def test_the_unicycle_says_what_it_refuses():
    with pytest.raises(ValueError, match="velocity: a unicycle does not slip sideways"):
        wmrdyn.simulate(LaggedUnicycle(0.3, 0.5), duration=1.0, dt=1e-2, velocity=(0, 1.0, 0))
    with pytest.raises(TypeError, match="wheel_torques: a lagged unicycle takes no wheel_torques"):
        wmrdyn.simulate(LaggedUnicycle(0.3, 0.5), duration=1.0, dt=1e-2, wheel_torques=(1.0,))


# -- what the layers above the engine take from a model's description --------------------------------------
#
# control and identification ask the model's description (Dynamics.chassis, .mobility, .state_kinds, the
# inputs' names) for what they need, never its class: a model of the user's is linearized, and refused
# where it states too little, with a message that names what it lacks.


def test_the_unicycle_is_linearized_exactly():
    from wmrdyn.control import linearize, state_equations

    Tv, Tw, psi, v, w = 0.3, 0.5, 0.7, 0.8, -0.4
    eq = state_equations(LaggedUnicycle(Tv, Tw))
    assert eq.states == ("x", "y", "psi", "v", "w") and eq.inputs == ("commands[0]", "commands[1]") and eq.derived == "traced"
    A, B = linearize(LaggedUnicycle(Tv, Tw), pose=(1.0, 2.0, psi), velocity=(v, 0.0, w), commands=CMD)
    # by hand: f = (v cos psi, v sin psi, w, (v_c - v) / T_v, (w_c - w) / T_w)
    A_hand = np.array([[0, 0, -v * np.sin(psi), np.cos(psi), 0], [0, 0, v * np.cos(psi), np.sin(psi), 0], [0, 0, 0, 0, 1],
                       [0, 0, 0, -1 / Tv, 0], [0, 0, 0, 0, -1 / Tw]])  # fmt: skip
    B_hand = np.array([[0, 0], [0, 0], [0, 0], [1 / Tv, 0], [0, 1 / Tw]])
    np.testing.assert_allclose(A, A_hand, rtol=0, atol=1e-15)
    np.testing.assert_allclose(B, B_hand, rtol=0, atol=1e-15)


def test_the_unicycle_is_refused_naming_what_its_description_lacks():
    from wmrdyn.control import Line, Tracking
    from wmrdyn.identification import identify

    unicycle = LaggedUnicycle(0.3, 0.5)
    log = wmrdyn.simulate(unicycle, duration=2.0, dt=1e-2, commands=CMD, backend="numpy")
    with pytest.raises(
        ValueError,
        match=r"^robot: identification takes .*it states no admissible velocities xi = S z "
        r"\(Dynamics\.mobility\) and no mobility coordinates \(Dynamics\.state_kinds\)",
    ):
        identify(log, robot=unicycle)
    with pytest.raises(
        TypeError,
        match=r"^model: a controller is designed on a model's D_w and n\(xi\), which a lagged unicycle "
        r"\(LaggedUnicycle\) does not state: it has no chassis \(Dynamics.chassis\), no inertia_matrix\(\)",
    ):
        Tracking(unicycle, Line())


class Renamed:
    """A model of the user's: a differential drive's description with its states named as the user likes
    (the padding coordinate too): what stays a state is what ``state_kinds`` says, not what it is called."""

    def __init__(self, robot, names):
        self.robot, self.names = robot, names

    def dynamics(self, coordinates=None, *, batch=True, **options):
        import dataclasses

        return dataclasses.replace(self.robot.dynamics(coordinates, batch=batch, **options), state=self.names)


def test_the_states_kept_are_those_the_description_calls_states_whatever_their_names():
    from wmrdyn.control import linearize, state_equations

    dd = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.1, 0.0)), 0.1, 0.3, wheel_spin_inertia=0.01)
    renamed = Renamed(dd, ("x", "y", "psi", "speed", "turn", "z_0"))
    assert state_equations(renamed).states == ("x", "y", "psi", "speed", "turn")  # the padding left out, named z_0 or not
    assert state_equations(dd).states[:3] == ("x", "y", "psi") and state_equations(dd).n == 5
    for at in ({"velocity": (1.0, 0.0, 0.3)}, {"velocity": (0.5, 0.0, -1.0), "wheel_torques": (0.2, -0.1)}):
        np.testing.assert_allclose(linearize(renamed, **at)[0], linearize(dd, **at)[0], rtol=1e-14, atol=1e-14)


class OnItsDescription:
    """A model of the user's that is a differential drive by its description alone: none of the robot's
    methods (no wheel_rate_matrix, constraint_matrix or input_matrix), only its Dynamics."""

    def __init__(self, robot):
        self.robot = robot

    def dynamics(self, coordinates=None, *, batch=True, **options):
        return self.robot.dynamics(coordinates, batch=batch, **options)


@pytest.mark.filterwarnings("ignore::wmrdyn.identification.IdentificationWarning")  # noise-free: the filters' own error
def test_a_model_identified_from_its_description_alone():
    from wmrdyn.identification import identify, multisine

    # wheels of no spin inertia: the equations without I_s (the model gives no wheel_rate_matrix) are exact
    dd = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.3, (0.06, 0.02)), 0.08, 0.2, wheel_mass=0.6)
    mine = OnItsDescription(dd)
    torques = multisine(20.0, [0.6, 0.6], name="wheel_torques", seed=1)
    log = wmrdyn.simulate(mine, duration=20.0, dt=1e-3, save_every=10, wheel_torques=torques, backend="numpy", progress=False)
    fit = identify(log, robot=mine)
    assert fit.rows == ("F_x", "M_z") and fit.theta_names == ("m", "m_x_bc", "m_y_bc", "I_B")
    body = dd.body  # the composite body, chassis and wheels
    for name, value in (("mass", body.mass), ("x_bc", body.x_bc), ("y_bc", body.y_bc), ("inertia", body.inertia)):
        assert fit.parameters[name] == pytest.approx(float(value), rel=1e-5), name
    # its no-slip rows come from its description (the directions S does not admit): a sliding log is refused
    sliding = wmrdyn.Trajectory(log.t, log.pose, log.velocity + [0.0, 0.05, 0.0], log.tau, log.kinetic_energy)
    with pytest.raises(ValueError, match=r"breaks the no-slip constraint of row 0 of A \(A S = 0\)"):
        identify(sliding, robot=mine)


def test_a_description_keeps_no_model_alive():
    # a rigid body is its own chassis: the engine's cache of descriptions (weak in the model) must not keep it
    import gc
    import weakref

    from wmrdyn.engine.simulate import describe

    body = wmrdyn.RigidBody(np.full(1000, 2.0), 0.5)
    assert describe(body).chassis is body
    alive = weakref.ref(body)
    del body
    gc.collect()
    assert alive() is None
