"""The Gymnasium environments (wmrdyn.envs): Gymnasium's checker passes on each single environment, the
vector environment equals N single environments step for step, autoreset is NEXT_STEP, seeding and
randomization follow the documented convention, each baseline reaches its goal, the cross-entropy
method learns GoToPose on a small budget, ``render_mode="rgb_array"`` draws frames, ``import wmrdyn``
loads no Gymnasium, and the engine's handle that steps the batch (``wmrdyn.engine._stepper.Stepper``) gives
``simulate_batch``'s numbers to the bit. Everything runs on the NumPy twin (the same numbers as the kernels)
except one slow test of the compiled path."""

import subprocess
import sys

import numpy as np
import pytest

gymnasium = pytest.importorskip("gymnasium")
from gymnasium.utils.env_checker import check_env  # noqa: E402

import wmrdyn.envs as E  # noqa: E402

IDS = sorted(E.ENV_IDS)


def single(env_id, **kwargs):
    return gymnasium.make(env_id, backend="numpy", **kwargs)


def vector(env_id, n, **kwargs):
    return gymnasium.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", backend="numpy", **kwargs)


@pytest.mark.parametrize("env_id", IDS)
def test_gymnasium_checker_passes(env_id):
    """The checker, its render checks included (it makes the environment again with each declared mode)."""
    env = single(env_id)
    check_env(env.unwrapped)
    check_env(single(env_id, render_mode="rgb_array").unwrapped)
    assert isinstance(env.unwrapped, E.WheeledEnv)
    task = env.unwrapped.task
    assert env.observation_space.shape == (len(task.observation_names),)
    assert env.action_space.shape == (len(task.action_names),)


@pytest.mark.parametrize("env_id", IDS)
def test_vector_env_is_native_and_has_the_single_spaces(env_id):
    venv = vector(env_id, 3)
    assert isinstance(venv, E.WheeledVectorEnv) and venv.num_envs == 3
    env = single(env_id)
    assert venv.single_observation_space == env.observation_space
    assert venv.single_action_space == env.action_space
    assert venv.metadata["autoreset_mode"] == gymnasium.vector.AutoresetMode.NEXT_STEP


@pytest.mark.parametrize("env_id", IDS)
def test_vector_equals_single_environments_step_for_step(env_id):
    """Environment i of a vector seeded s is a single environment seeded s + i: observations, rewards,
    terminations, truncations and the drawn parameters, through an autoreset (a short episode limit)."""
    n, steps, seed = 3, 14, 11
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, n, 2))
    venv = vector(env_id, n)
    venv.unwrapped.task.max_steps = 5  # an autoreset inside the run
    obs, info = venv.reset(seed=seed)
    got = [obs]
    rewards, terms, truncs, draws = [], [], [], [info["randomization"]]
    for k in range(steps):
        obs, reward, term, trunc, info = venv.step(actions[k])
        got.append(obs), rewards.append(reward), terms.append(term), truncs.append(trunc)
        draws.append(info.get("randomization"))
    for i in range(n):
        env = single(env_id).unwrapped
        env.task.max_steps = 5
        obs, info = env.reset(seed=seed + i)
        np.testing.assert_allclose(got[0][i], obs, rtol=0, atol=1e-12)
        for name, value in info["randomization"].items():
            assert draws[0][name][i] == value
        ended = False
        for k in range(steps):
            if ended:  # NEXT_STEP: this step resets the environment, as reset() would
                obs, info = env.reset()
                reward, term, trunc = 0.0, False, False
                for name, value in info["randomization"].items():
                    assert draws[k + 1][f"_{name}"][i] and draws[k + 1][name][i] == value
            else:
                obs, reward, term, trunc, _ = env.step(actions[k, i])
            np.testing.assert_allclose(got[k + 1][i], obs, rtol=0, atol=1e-12)
            assert abs(rewards[k][i] - reward) <= 1e-12
            assert (terms[k][i], truncs[k][i]) == (term, trunc)
            ended = term or trunc
    assert any(t.any() for t in truncs), "the run should cross an autoreset"


def test_autoreset_is_next_step():
    venv = vector("wmrdyn/SkidTurn-v0", 2)
    venv.unwrapped.task.max_steps = 3
    first, _ = venv.reset(seed=5)
    zero = np.zeros((2, 2))
    for _ in range(2):
        _, _, term, trunc, _ = venv.step(zero)
        assert not (term | trunc).any()
    obs, reward, term, trunc, info = venv.step(zero)
    assert trunc.all() and not term.any()
    obs, reward, term, trunc, info = venv.step(np.ones((2, 2)))  # the reset step: its action is ignored
    assert not (term | trunc).any() and (reward == 0).all()
    assert info["_randomization"].all()
    # the first observation of the next episode: the environments' generators went on from the seed
    env = single("wmrdyn/SkidTurn-v0").unwrapped
    env.reset(seed=5)
    again, _ = env.reset()
    np.testing.assert_array_equal(obs[0], again)
    assert not np.array_equal(obs, first)


def test_reset_with_a_seed_is_reproducible():
    venv = vector("wmrdyn/PathTracking-v0", 4)
    a, info_a = venv.reset(seed=3)
    venv.step(np.zeros((4, 2)))
    b, info_b = venv.reset(seed=3)
    np.testing.assert_array_equal(a, b)
    for name in info_a["randomization"]:
        np.testing.assert_array_equal(info_a["randomization"][name], info_b["randomization"][name])
    c, _ = venv.reset(seed=4)
    np.testing.assert_array_equal(c[:3], a[1:])  # environment i seeded s + i


def test_randomization_is_drawn_per_environment_and_reported():
    ranges = {"friction": (0.2, 0.3), "mass": 21.0}
    venv = vector("wmrdyn/SkidTurn-v0", 8, randomize=ranges)
    _, info = venv.reset(seed=0)
    drawn = info["randomization"]
    assert set(drawn) >= {"friction", "mass", "inertia"}
    assert np.all((0.2 <= drawn["friction"]) & (drawn["friction"] <= 0.3)) and len(set(drawn["friction"])) == 8
    assert np.all(drawn["mass"] == 21.0)
    model = venv.unwrapped.batch.model()  # one parameter row per environment
    np.testing.assert_array_equal(model.chassis.mass, drawn["mass"])
    env = single("wmrdyn/SkidTurn-v0", randomize={"friction": lambda rng: 0.25})
    _, info = env.reset(seed=1)
    assert info["randomization"]["friction"] == 0.25
    with pytest.raises(ValueError, match="randomize: unknown parameter 'mu'"):
        single("wmrdyn/SkidTurn-v0", randomize={"mu": (0.1, 0.2)})


def test_friction_changes_the_skid_turn():
    """Slip matters: the same torques turn a skid-steer on ice further than on a dry floor."""
    turned = []
    for mu in (0.2, 0.5):
        env = single("wmrdyn/SkidTurn-v0", randomize={"friction": mu}).unwrapped
        env.reset(seed=2)
        for _ in range(10):
            obs, *_ = env.step(np.array([-0.5, 0.5]))
        turned.append(obs[6])  # r [rad/s]
        assert np.any(obs[9:] != 0)  # the wheels slip
    assert turned[0] > turned[1] + 0.1


@pytest.mark.parametrize("env_id", IDS)
def test_the_baseline_succeeds(env_id):
    venv = vector(env_id, 4)
    policy = E.baseline(env_id)
    obs, _ = venv.reset(seed=100)
    done, success = np.zeros(4, bool), np.zeros(4, bool)
    for _ in range(venv.unwrapped.task.max_steps):
        obs, _, term, trunc, info = venv.step(policy(obs))
        policy.reset(term | trunc)
        success |= info["is_success"] & ~done
        done |= term | trunc
        if done.all():
            break
    assert success.all(), f"{env_id}: the baseline reached the goal in {success.sum()} of 4 episodes"


def test_import_wmrdyn_loads_no_gymnasium():
    code = "import sys, wmrdyn; wmrdyn.simulate_batch; print('gymnasium' in sys.modules)"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"
    code = "import sys, wmrdyn.envs; print('matplotlib' in sys.modules)"  # only a first frame loads it
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout
    assert out.strip() == "False"


@pytest.mark.parametrize("env_id", IDS)
def test_a_rendered_frame_shows_the_robot_moving(env_id):
    """rgb_array: a frame (400, 400, 3) of uint8 that changes as the robot moves; the vector gives a tuple
    of N such frames, environment i's drawn as the single environment seeded s + i draws it."""
    env = single(env_id, render_mode="rgb_array")
    assert "rgb_array" in env.metadata["render_modes"] and env.metadata["render_fps"] == 20
    policy = E.baseline(env_id)
    obs, _ = env.reset(seed=4)
    first = env.render()
    assert isinstance(first, np.ndarray) and first.shape == (400, 400, 3) and first.dtype == np.uint8
    for _ in range(10):
        obs, *_ = env.step(policy(obs))
    moved = env.render()
    assert moved.shape == first.shape and np.mean(np.any(moved != first, axis=-1)) > 0.002
    venv = vector(env_id, 2, render_mode="rgb_array")
    venv.reset(seed=3)
    frames = venv.render()
    assert isinstance(frames, tuple) and len(frames) == 2
    env.reset(seed=4)
    np.testing.assert_array_equal(frames[1], env.render())
    assert not np.array_equal(frames[0], frames[1])
    env.close(), venv.close()


def test_render_modes_are_checked():
    with pytest.raises(ValueError, match="render_mode: expected None or one of \\['rgb_array'\\], got 'human'"):
        E.GoToPoseEnv(render_mode="human")
    env = E.GoToPoseEnv(backend="numpy")
    env.reset(seed=0)
    with pytest.warns(UserWarning, match="render_mode=None"):
        assert env.render() is None
    with pytest.raises(RuntimeError, match="reset"):
        E.SkidTurnVectorEnv(2, backend="numpy", render_mode="rgb_array").render()


def test_cross_entropy_learns_go_to_pose_on_a_small_budget():
    """The learning example's method on a small budget (24 candidates x 4 episodes x 8 iterations, 13 s on
    the twin, 6 s in the kernel that test_compiled_path_equals_the_twin compiles, the same outcome): the
    learned linear policy reaches the goal in at least 90 of 100 held-out episodes, where the untrained one
    (theta = 0, the curve's first mean) reaches none."""
    from wmrdyn.engine.protocol import HAVE_NUMBA
    from wmrdyn.envs import learning

    backend = "numba" if HAVE_NUMBA else "numpy"
    result = E.cross_entropy("wmrdyn/GoToPose-v0", population=24, episodes=4, iterations=8, seed=0, backend=backend)
    curve = result.curve
    assert curve.mean_return.shape == curve.success_rate.shape == (8,)
    assert curve.mean_return[0] == 0 and curve.success_rate[0] == 0  # the first mean stands still
    assert curve.elite_return[-1] > curve.elite_return[0] and np.all(np.diff(curve.env_steps) > 0)
    assert result.policy.weights.shape == (len(learning.GO_TO_POSE_FEATURES), 2)
    np.testing.assert_array_equal(result.policy.parameters, result.mean)
    learned = E.evaluate(result.policy, episodes=100, backend=backend)  # seeds 10^6 to 10^6 + 99: held out
    untrained = E.evaluate(E.LinearPolicy(np.zeros((5, 2)), np.zeros(2), E.go_to_pose_features), episodes=100, backend=backend)
    assert untrained.success_rate == 0.0
    assert learned.success_rate >= 0.9, f"the learned policy reached the goal in {learned.success.sum()} of 100 episodes"
    assert learned.mean_return > untrained.mean_return + 15


def test_cross_entropy_is_reproducible_and_checks_its_arguments():
    runs = [E.cross_entropy(population=4, episodes=1, iterations=2, seed=7, backend="numpy") for _ in range(2)]
    np.testing.assert_array_equal(runs[0].mean, runs[1].mean)
    np.testing.assert_array_equal(runs[0].curve.mean_return, runs[1].curve.mean_return)
    policy = runs[0].policy
    assert policy(np.zeros(9)).shape == (2,) and np.all(np.abs(policy(np.ones((3, 9)))) <= 1)
    bad = {"population": 1, "episodes": 0, "iterations": 2.5, "elite_fraction": 0.0, "initial_std": -1.0, "seed": -1}
    for name, value in bad.items():
        with pytest.raises(ValueError, match=f"^{name}: expected .* got {value!r}"):
            E.cross_entropy(**{name: value}, backend="numpy")
    with pytest.raises(ValueError, match="env: expected a registered id"):
        E.cross_entropy("wmrdyn/GoToPoze-v0")
    with pytest.raises(ValueError, match="features: expected an array"):
        E.cross_entropy(features=lambda obs: obs[:, 0], population=2, episodes=1, backend="numpy")
    with pytest.raises(ValueError, match="env: expected a vector environment of 6"):
        E.cross_entropy(vector("wmrdyn/GoToPose-v0", 4), population=3, episodes=2)
    with pytest.raises(ValueError, match="bias: expected"):
        E.LinearPolicy(np.zeros((5, 2)), np.zeros(3))


def test_bad_arguments_are_named():
    with pytest.raises(ValueError, match="backend"):
        E.GoToPoseEnv(backend="cuda")
    with pytest.raises(ValueError, match="num_envs"):
        E.GoToPoseVectorEnv(0)
    with pytest.raises(ValueError, match="seed"):
        E.GoToPoseVectorEnv(2, backend="numpy").reset(seed=[1, 2, 3])


@pytest.mark.slow
def test_compiled_path_equals_the_twin():
    """The one compiled run: the vector environment on the kernels gives the twin's numbers, and its
    stepper gives simulate_batch's on the kernels, to the bit."""
    out = []
    for backend in ("numba", "numpy"):
        venv = E.GoToPoseVectorEnv(3, backend=backend)
        calls = _compare_with_simulate_batch(venv.unwrapped.batch)
        obs, _ = venv.reset(seed=0)
        for k in range(5):
            obs, *_ = venv.step(np.full((3, 2), 0.5))
        out.append(obs)
        assert len(calls) == 5 and (calls[0]._advance is not None) == (backend == "numba")  # the kernel itself ran, or the twin
    np.testing.assert_allclose(out[0], out[1], rtol=0, atol=1e-12)


def _compare_with_simulate_batch(batch) -> list:
    """Make ``batch`` check each of its steps: the stepper's run against one ``simulate_batch`` of the batch
    model from the same values (what a step was before the stepper), every field and name to the bit.
    Returns the list of the steppers that ran, one per call."""
    import wmrdyn

    calls, made = [], batch.stepper

    def stepper():
        handle = made()
        if "advance" in vars(handle):  # checked already
            return handle
        advance = handle.advance

        def checked(**values):
            got = advance(**values)
            task = batch.task
            ref = wmrdyn.simulate_batch(batch.model(), duration=task.dt * task.steps_per_action, dt=task.dt, method=task.method,
                                        save_every=0, progress=False, backend=batch.backend, **values)  # fmt: skip
            for name in ("t", "pose", "velocity", "tau", "kinetic_energy"):
                np.testing.assert_array_equal(getattr(got, name), getattr(ref, name), err_msg=name, strict=True)
            assert got.extra.keys() == ref.extra.keys()
            for name in ref.extra:
                np.testing.assert_array_equal(got.extra[name], ref.extra[name], err_msg=name, strict=True)
            assert (got.labels, got.units) == (ref.labels, ref.units)
            calls.append(handle)
            return got

        handle.advance = checked
        return handle

    batch.stepper = stepper
    return calls


@pytest.mark.parametrize("env_id", IDS)
def test_the_stepper_gives_simulate_batchs_run_to_the_bit(env_id):
    """Each step of the vector environment is one run of the engine's handle on the batch model
    (``Batch.stepper``), made again after each reset: every field of that run (pose, velocity, tau, kinetic
    energy, the extras, their names) equals one ``simulate_batch`` from the same values to the bit, through
    autoresets (new parameter rows) and a held row."""
    n = 3
    venv = vector(env_id, n)
    venv.unwrapped.task.max_steps = 3
    calls = _compare_with_simulate_batch(venv.unwrapped.batch)
    venv.reset(seed=21)
    actions = np.random.default_rng(3).uniform(-1, 1, (8, n, 2))
    for a in actions:
        _, _, term, trunc, _ = venv.step(a)
    assert len(calls) == len(actions) and len({id(c) for c in calls}) > 1, "the stepper is made again after a reset"
    assert len({id(c) for c in calls[:3]}) == 1, "and kept while no environment resets"


def test_the_stepper_takes_constant_inputs_and_names_what_it_refuses():
    """The stepper on a model of no task (a batch of rigid bodies, a last step shorter than dt) gives
    simulate_batch's numbers; it refuses inputs that are not constants, a keyword the model does not take and
    what simulate_batch refuses, in simulate_batch's words, and warns of a step past the stable one as it does."""
    import wmrdyn
    from wmrdyn.engine._stepper import Stepper
    from wmrdyn.envs.skid_turn import SkidTurnTask

    body = wmrdyn.RigidBody(np.array([10.0, 12.0]), 0.7, (0.15, -0.08))
    stepper = Stepper(body, duration=0.05, dt=0.02, backend="numpy")  # 3 steps, the last of 0.01 s
    tau = np.array([[1.0, 0.5, 0.2], [0.0, -1.0, 0.3]])
    got = stepper.advance(velocity=(1.0, 0.0, 0.5), tau=tau)
    ref = wmrdyn.simulate_batch(body, duration=0.05, dt=0.02, velocity=(1.0, 0.0, 0.5), tau=tau, save_every=0, backend="numpy")
    np.testing.assert_array_equal(got.t, [0.05])
    np.testing.assert_array_equal(got.pose, ref.pose, strict=True)
    np.testing.assert_array_equal(got.kinetic_energy, ref.kinetic_energy, strict=True)
    with pytest.raises(ValueError, match="^tau: a Stepper takes constant inputs"):
        stepper.advance(tau=lambda t, pose, velocity: np.zeros(3))
    with pytest.raises(ValueError, match="^tau: a Stepper takes constant inputs"):
        stepper.advance(tau=np.zeros((4, 2, 3)))
    with pytest.raises(TypeError, match="wheel_torques"):
        stepper.advance(wheel_torques=np.zeros(2))
    with pytest.raises(ValueError, match="^method"):
        Stepper(body, duration=0.05, dt=0.02, method="rk45")
    with pytest.raises(ValueError, match="^dt"):
        Stepper(body, duration=0.05, dt=0.1)
    with pytest.raises(ValueError, match="^pose: expected finite values"):
        stepper.advance(pose=(np.nan, 0.0, 0.0))
    # a step past the model's stable explicit step: simulate_batch's warning, once, when the stepper is made
    skid = SkidTurnTask().robot({"mass": np.array([20.0]), "inertia": np.array([1.0]), "friction": np.array([0.3])})
    with pytest.warns(RuntimeWarning) as caught:
        Stepper(skid, duration=0.1, dt=0.05, method="rk4", backend="numpy")
        wmrdyn.simulate_batch(skid, duration=0.1, dt=0.05, method="rk4", backend="numpy", save_every=0)
    assert len(caught) == 2 and str(caught[0].message) == str(caught[1].message) and "is longer than" in str(caught[0].message)
    assert Stepper(skid, duration=0.1, dt=0.05, backend="numpy").method == "ros2"  # what "auto" takes there
