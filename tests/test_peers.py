"""The peers (MuJoCo, Pinocchio) hold the same body as wmrdyn, and wmrdyn's default integrator is at
least as accurate as MuJoCo's RK4 at the same step."""

import numpy as np
import pytest

import wmrdyn
import peers
from wmrdyn.model.closed_form import constant_force_motion, torque_free_motion

BODY = wmrdyn.RigidBody(12.0, 0.7, (0.15, -0.08))
XI0 = np.array([0.8, -0.3, 2.0])
TAU = np.array([1.0, 0.5, 0.2])


def _random_states(n, seed):
    rng = np.random.default_rng(seed)
    pose = np.column_stack([rng.normal(size=(n, 2)), rng.uniform(-np.pi, np.pi, n)])
    return rng, pose, rng.normal(size=(n, 3)), rng.normal(size=(n, 3))


def test_mujoco_model_has_the_same_dynamics():
    mujoco = pytest.importorskip("mujoco")
    model = peers.mujoco_model(BODY, 1e-3)
    data = mujoco.MjData(model)
    _, pose, xi, tau = _random_states(20, seed=1)
    for eta, v, f in zip(pose, xi, tau):
        data.qpos[:] = eta
        data.qvel[:] = wmrdyn.pose_rate(eta, v)
        data.ctrl[:] = f
        mujoco.mj_forward(model, data)
        expected = BODY.inertial_forward_dynamics(eta, data.qvel, f)
        np.testing.assert_allclose(data.qacc, expected, rtol=1e-10, atol=1e-10)


def test_pinocchio_model_has_the_same_D_n_and_forward_dynamics():
    pin = pytest.importorskip("pinocchio")
    model, data = peers.pinocchio_model(BODY)
    _, pose, xi, tau = _random_states(20, seed=2)
    for eta, v, f in zip(pose, xi, tau):
        q = np.array([eta[0], eta[1], np.cos(eta[2]), np.sin(eta[2])])
        np.testing.assert_allclose(pin.crba(model, data, q), BODY.inertia_matrix(), atol=1e-12)
        np.testing.assert_allclose(pin.nonLinearEffects(model, data, q, v), BODY.nonlinear_forces(v), atol=1e-12)
        np.testing.assert_allclose(pin.aba(model, data, q, v, f), BODY.forward_dynamics(v, f), atol=1e-12)


def test_pinocchio_rk4_loop_is_body_frame_rk4():
    pytest.importorskip("pinocchio")
    eta, xi = peers.pinocchio_rk4(BODY, dt=1e-2, n_steps=100, pose=(0, 0, 0), velocity=XI0, tau=TAU)
    run = wmrdyn.simulate(BODY, duration=1.0, dt=1e-2, velocity=XI0, tau=TAU, coordinates="body")
    np.testing.assert_allclose(eta, run.pose[-1], atol=1e-12)
    np.testing.assert_allclose(xi, run.velocity[-1], atol=1e-12)


def _mujoco_final(dt, tau, threads=1):
    n = int(round(10.0 / dt))
    return peers.mujoco_rollout(BODY, dt=dt, n_steps=n, pose=(0, 0, 0), velocity=XI0, tau=tau, threads=threads)[0][0]


def _error(pose, exact):
    return float(np.linalg.norm(pose[:2] - exact[:2]))


def test_torque_free_default_beats_mujoco_rk4():
    # the issue's case: MuJoCo's RK4 reaches 2.2e-10 m at dt = 1e-2 over 10 s
    pytest.importorskip("mujoco")
    exact, _ = torque_free_motion(BODY, [10.0], (0, 0, 0), XI0)
    ours = _error(wmrdyn.simulate(BODY, duration=10.0, dt=1e-2, velocity=XI0).pose[-1], exact[0])
    theirs = _error(_mujoco_final(1e-2, np.zeros(3)), exact[0])
    assert ours < 2.2e-10 and ours <= theirs
    assert 1e-10 < theirs < 1e-9  # MuJoCo is what the issue measured: the comparison is live


def test_forced_default_beats_mujoco_rk4_against_rk45():
    # constant body-frame tau; reference: adaptive RK45 at rtol = 1e-13 in the lecture's body state
    pytest.importorskip("mujoco")
    ref = wmrdyn.simulate(BODY, duration=10.0, dt=1e-2, velocity=XI0, tau=TAU, method="rk45", rtol=1e-13,
                          atol=1e-14, coordinates="body").pose[-1]  # fmt: skip
    ours = _error(wmrdyn.simulate(BODY, duration=10.0, dt=1e-2, velocity=XI0, tau=TAU).pose[-1], ref)
    theirs = _error(_mujoco_final(1e-2, TAU), ref)
    assert ours <= theirs and ours < 1e-10


@pytest.mark.parametrize("dt", [1e-2, 1e-3])
def test_forced_default_beats_mujoco_rk4_against_quadrature(dt):
    pytest.importorskip("mujoco")
    exact, _ = constant_force_motion(BODY, [10.0], (0, 0, 0), XI0, TAU)
    ours = _error(wmrdyn.simulate(BODY, duration=10.0, dt=dt, velocity=XI0, tau=TAU).pose[-1], exact[0])
    theirs = _error(_mujoco_final(dt, TAU), exact[0])
    assert ours <= theirs


def test_body_frame_rk4_is_the_issue_figure():
    # plain RK4 on body-frame velocities: about 1.3e-7 m on the torque-free case at dt = 1e-2
    exact, _ = torque_free_motion(BODY, [10.0], (0, 0, 0), XI0)
    err = _error(wmrdyn.simulate(BODY, duration=10.0, dt=1e-2, velocity=XI0, coordinates="body").pose[-1], exact[0])
    assert 1.2e-7 < err < 1.4e-7
