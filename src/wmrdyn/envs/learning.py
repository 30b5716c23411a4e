"""Learning with no deep-learning dependency: the cross-entropy method on a linear policy, every
candidate's episodes run together in one vector environment.

The policy is linear in a few features of the observation and clipped to the action box,

    a = clip(phi(o) W + b, -1, 1),

with W (F, m) and b (m,) its parameters theta (F m + m numbers, W's rows first, then b). The
cross-entropy method (Rubinstein 1999; with the noise floor of Szita and Lorincz 2006) keeps a Gaussian
N(mu, diag(sigma^2)) over theta. Each iteration it draws ``population`` candidates, the first of them
mu itself. It runs every candidate for ``episodes`` episodes, and refits mu and sigma to the elite
candidates, those with the highest mean return:

    mu <- mean(elite),   sigma^2 <- var(elite) + noise^2.

One iteration is one vector environment of ``population x episodes`` environments. Candidate c's
episodes are rows c episodes to (c + 1) episodes - 1, and every candidate meets the same episodes
(seeds s + k episodes + j for iteration k, episode j: common random numbers). The weights are gathered
per row once per iteration, so a step is one batched product and one ``step`` of the vector, with no
loop over the environments. An episode ends at its first termination or truncation; the autoreset
episodes that follow it are run but not counted.

:func:`go_to_pose_features` gives ``wmrdyn/GoToPose-v0`` its features (the default for that task);
another task takes its observation as the features unless given others. :func:`evaluate` scores any
policy of the observations (a learned one, or a baseline of :mod:`wmrdyn.envs.baselines`) on seeded
episodes. See ``docs/envs.md`` (Learning) for the measured run.
"""

from __future__ import annotations

import math
import operator
import time
from dataclasses import dataclass
from typing import Callable

import numpy as np

import gymnasium

from .. import _validate as check
from .core import wrap_angle

__all__ = [
    "GO_TO_POSE_FEATURES", "go_to_pose_features", "observation_features", "LinearPolicy", "LearningCurve",
    "CrossEntropyResult", "Evaluation", "cross_entropy", "evaluate", "HELD_OUT_SEED",
]  # fmt: skip

GO_TO_POSE_FEATURES = ("rho_cos_alpha", "alpha", "theta", "u", "r")
"""The names of :func:`go_to_pose_features`'s columns."""

HELD_OUT_SEED = 1_000_000
"""The first seed of :func:`evaluate`'s episodes by default, far from the training seeds of
:func:`cross_entropy` (from its ``seed`` to ``seed + iterations x episodes``)."""


def go_to_pose_features(observations) -> np.ndarray:
    """The features (N, 5) of ``wmrdyn/GoToPose-v0``'s observations (N, 9): the goal in polar coordinates
    about the robot, and the body velocity.

    With (e_x, e_y) [m] the goal in B and e_psi [rad] the heading error (the observation's first four
    entries), rho = |(e_x, e_y)| [m] is the goal's distance, alpha = atan2(e_y, e_x) [rad] its bearing
    in B and theta = alpha - e_psi [rad] its bearing in the goal's frame (the coordinates of Aicardi et
    al. 1995, as the baseline's). The columns (:data:`GO_TO_POSE_FEATURES`) are

        min(rho, 1) cos(alpha) [m],  alpha [rad],  theta [rad],  u [m/s],  r [rad/s],

    (u, r) the forward speed and the yaw rate in B.

    Parameters
    ----------
    observations : array_like, shape (N, 9) or (9,)
        GoToPose's observations.
    """
    obs = np.atleast_2d(np.asarray(observations, dtype=float))
    if obs.shape[-1] != 9:
        raise ValueError(f"observations: expected GoToPose's (N, 9), got shape {obs.shape}")
    ex, ey = obs[:, 0], obs[:, 1]
    e_psi = np.arctan2(obs[:, 2], obs[:, 3])
    rho, alpha = np.hypot(ex, ey), np.arctan2(ey, ex)
    theta = wrap_angle(alpha - e_psi)
    return np.column_stack([np.minimum(rho, 1.0) * np.cos(alpha), alpha, theta, obs[:, 4], obs[:, 6]])


def observation_features(observations) -> np.ndarray:
    """The observations themselves (N, d), as features: the default of a task without features of its own.

    Parameters
    ----------
    observations : array_like, shape (N, d) or (d,)
        The observations, in the task's units.
    """
    return np.atleast_2d(np.asarray(observations, dtype=float))


FEATURES = {"wmrdyn/GoToPose-v0": go_to_pose_features}
"""The default features of a task, by id (:func:`observation_features` for the others)."""


@dataclass(frozen=True, eq=False)
class LinearPolicy:
    """The linear policy a = clip(phi(o) W + b, -1, 1) on the features phi of the observation o.

    It is called as a baseline is, ``policy(observations) -> actions``, on (N, d) or (d,), and has a
    ``reset(mask)`` that does nothing (it keeps no state).

    Parameters
    ----------
    weights : array_like, shape (F, m)
        W: the action's units per feature's unit.
    bias : array_like, shape (m,)
        b [-] (the actions are scaled to [-1, 1]).
    features : callable
        phi: observations (N, d) -> features (N, F) (default :func:`observation_features`).
    """

    weights: np.ndarray
    bias: np.ndarray
    features: Callable = observation_features

    def __post_init__(self):
        w, b = np.asarray(self.weights, dtype=float), np.asarray(self.bias, dtype=float)
        if w.ndim != 2 or not np.all(np.isfinite(w)):
            raise ValueError(f"weights: expected a finite array (F, m), got shape {w.shape}")
        if b.shape != (w.shape[1],) or not np.all(np.isfinite(b)):
            raise ValueError(f"bias: expected a finite array ({w.shape[1]},) for weights {w.shape}, got shape {b.shape}")
        if not callable(self.features):
            raise ValueError(f"features: expected a callable of the observations, got {self.features!r}")
        object.__setattr__(self, "weights", check.frozen(w))
        object.__setattr__(self, "bias", check.frozen(b))

    @property
    def parameters(self) -> np.ndarray:
        """theta (F m + m,): W's rows, then b."""
        return np.concatenate([self.weights.ravel(), self.bias])

    @classmethod
    def from_parameters(cls, theta, n_features: int, n_actions: int, features: Callable = observation_features):
        """The policy of the parameters ``theta`` (see :attr:`parameters`).

        Parameters
        ----------
        theta : array_like, shape (F m + m,)
            W's rows, then b.
        n_features, n_actions : int
            F and m.
        features : callable
            phi (default :func:`observation_features`).
        """
        theta = np.asarray(theta, dtype=float)
        size = n_features * n_actions + n_actions
        if theta.shape != (size,):
            raise ValueError(f"theta: expected shape ({size},) for {n_features} features and {n_actions} actions, got {theta.shape}")
        return cls(theta[:-n_actions].reshape(n_features, n_actions), theta[-n_actions:], features)

    def __call__(self, observations) -> np.ndarray:
        obs = np.asarray(observations, dtype=float)
        actions = np.clip(self.features(np.atleast_2d(obs)) @ self.weights + self.bias, -1.0, 1.0)
        return actions.reshape(obs.shape[:-1] + (self.weights.shape[1],))

    def reset(self, mask=None) -> None:
        """Nothing to clear (the policy has no state); here so that it is called as a baseline is."""


@dataclass(frozen=True, eq=False)
class LearningCurve:
    """The cross-entropy method's progress, one entry per iteration k (each an array (iterations,)).

    Attributes
    ----------
    mean_return : ndarray
        The mean return of the distribution's mean mu (candidate 0, the policy that iteration would
        return) over the iteration's episodes.
    success_rate : ndarray
        mu's fraction of those episodes that reached the goal.
    population_return : ndarray
        The mean return over all the candidates.
    elite_return : ndarray
        The mean return over the elite candidates.
    env_steps : ndarray
        Environment steps taken so far, every row of the vector counted (the autoreset rows included).
    seconds : ndarray
        Wall time so far [s], from the first reset (building the vector environment excluded).
    """

    mean_return: np.ndarray
    success_rate: np.ndarray
    population_return: np.ndarray
    elite_return: np.ndarray
    env_steps: np.ndarray
    seconds: np.ndarray


@dataclass(frozen=True, eq=False)
class CrossEntropyResult:
    """What :func:`cross_entropy` learned.

    Attributes
    ----------
    policy : LinearPolicy
        The policy of the final mean mu (after the last iteration's refit).
    mean, std : ndarray, shape (F m + m,)
        The final distribution: mu and sigma over theta (:attr:`LinearPolicy.parameters`).
    curve : LearningCurve
        The progress per iteration.
    env_id : str
        The task's id.
    """

    policy: LinearPolicy
    mean: np.ndarray
    std: np.ndarray
    curve: LearningCurve
    env_id: str


@dataclass(frozen=True, eq=False)
class Evaluation:
    """A policy's score on seeded episodes, one episode per seed.

    Attributes
    ----------
    success_rate : float
        The fraction of the episodes that reached the goal (``info["is_success"]`` at their end).
    mean_return : float
        The mean undiscounted return.
    returns : ndarray, shape (n,)
        Each episode's return.
    success : ndarray of bool, shape (n,)
        Whether each reached the goal.
    lengths : ndarray of int, shape (n,)
        Each episode's actions.
    seeds : ndarray of int, shape (n,)
        The seeds (episode i's is ``seed + i``).
    """

    success_rate: float
    mean_return: float
    returns: np.ndarray
    success: np.ndarray
    lengths: np.ndarray
    seeds: np.ndarray


def _integer(name: str, value, low: int) -> int:
    try:
        out = operator.index(value)
    except TypeError:
        out = None
    if out is None or isinstance(value, bool) or out < low:
        raise ValueError(f"{name}: expected an integer >= {low}, got {value!r}")
    return int(out)


def _vector(env, n: int, backend: str, randomize):
    """The vector environment of ``n`` rows: made from an id, or ``env`` itself where it has ``n``."""
    if isinstance(env, str):
        if env not in gymnasium.registry:
            ours = sorted(k for k in gymnasium.registry if k.startswith("wmrdyn/"))
            raise ValueError(f"env: expected a registered id such as {ours}, got {env!r}")
        return gymnasium.make_vec(env, num_envs=n, vectorization_mode="vector_entry_point", backend=backend, randomize=randomize)
    if not isinstance(env, gymnasium.vector.VectorEnv):
        raise ValueError(f"env: expected an id or a gymnasium VectorEnv, got {type(env).__name__}")
    if env.num_envs != n:
        raise ValueError(f"env: expected a vector environment of {n} environments, got num_envs={env.num_envs}")
    return env


def _env_id(env) -> str:
    if isinstance(env, str):
        return env
    spec = getattr(env, "spec", None) or getattr(env.unwrapped, "spec", None)
    return spec.id if spec is not None else type(env.unwrapped).__name__


def _episodes(venv, act: Callable, seeds: list) -> tuple:
    """One episode per row of ``venv`` from ``seeds`` under ``act(observations) -> actions``: (returns (N,),
    success (N,), lengths (N,), env steps taken)."""
    n = venv.num_envs
    obs, _ = venv.reset(seed=seeds)
    returns, success = np.zeros(n), np.zeros(n, dtype=bool)
    done, lengths = np.zeros(n, dtype=bool), np.zeros(n, dtype=np.int64)
    limit = getattr(getattr(venv.unwrapped, "task", None), "max_steps", 1000)
    steps = 0
    while not done.all() and steps < limit:
        obs, reward, terminated, truncated, info = venv.step(act(obs))
        live = ~done
        returns += np.where(live, reward, 0.0)
        lengths += live
        success |= live & np.asarray(info.get("is_success", np.zeros(n, dtype=bool)), dtype=bool)
        done |= terminated | truncated
        steps += 1
    return returns, success, lengths, steps * n


def _rows_policy(features: Callable, weights: np.ndarray, bias: np.ndarray) -> Callable:
    """Row n's linear policy with its own W (N, F, m) and b (N, m): one batched product for every row."""

    def act(observations):
        return np.clip(np.einsum("nf,nfa->na", features(observations), weights) + bias, -1.0, 1.0)

    return act


def cross_entropy(
    env="wmrdyn/GoToPose-v0",
    features: Callable | None = None,
    *,
    population: int = 48,
    episodes: int = 8,
    iterations: int = 20,
    elite_fraction: float = 0.2,
    initial_std: float = 1.0,
    noise: float = 0.1,
    seed: int = 0,
    backend: str = "auto",
    randomize=None,
) -> CrossEntropyResult:
    """Learn a :class:`LinearPolicy` for a task by the cross-entropy method, batched (see the module).

    The first mean is theta = 0 (every action 0: the robot stays where it is), so the curve starts from
    a policy that never reaches the goal. The run is reproducible: the candidates are drawn from
    ``numpy.random.default_rng(seed)`` and iteration k's episodes are seeded ``seed + k episodes + j``.

    Parameters
    ----------
    env : str or gymnasium.vector.VectorEnv
        A registered id (default ``"wmrdyn/GoToPose-v0"``), made here into one vector environment of
        ``population x episodes`` environments, or such a vector environment.
    features : callable or None
        phi: observations (N, d) -> features (N, F). None: the task's own (:data:`FEATURES`:
        :func:`go_to_pose_features` for GoToPose), else the observation itself.
    population : int
        Candidates per iteration, >= 2 (default 48), the first of them the mean.
    episodes : int
        Episodes per candidate and iteration, >= 1 (default 8).
    iterations : int
        Iterations, >= 1 (default 20).
    elite_fraction : float
        The fraction of the candidates refitted to, in (0, 1] (default 0.2); at least 2 candidates.
    initial_std : float
        sigma of the first distribution, > 0 (default 1), in theta's units (action per feature unit).
    noise : float
        The noise floor added to sigma in quadrature at each refit, >= 0 (default 0.1).
    seed : int
        The seed of the candidates' draws and of the episodes, >= 0 (default 0).
    backend : {"auto", "numba", "numpy"}
        The environments' engine backend, where ``env`` is an id (default ``"auto"``).
    randomize : dict or None
        The environments' ranges, where ``env`` is an id (:mod:`wmrdyn.envs.randomization`).

    Returns
    -------
    CrossEntropyResult
        The learned policy (the final mean), the final distribution and the learning curve.
    """
    population = _integer("population", population, 2)
    episodes = _integer("episodes", episodes, 1)
    iterations = _integer("iterations", iterations, 1)
    seed = _integer("seed", seed, 0)
    checks = (("elite_fraction", elite_fraction, lambda x: 0 < x <= 1, "in (0, 1]"),
              ("initial_std", initial_std, lambda x: x > 0, "> 0"), ("noise", noise, lambda x: x >= 0, ">= 0"))  # fmt: skip
    for name, value, ok, want in checks:
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or not ok(value):
            raise ValueError(f"{name}: expected a finite number {want}, got {value!r}")
    env_id = _env_id(env)
    if features is None:
        features = FEATURES.get(env_id, observation_features)
    if not callable(features):
        raise ValueError(f"features: expected a callable of the observations, got {features!r}")
    venv = _vector(env, population * episodes, backend, randomize)
    n_actions = int(np.prod(venv.single_action_space.shape))
    probe = np.asarray(features(np.zeros((2, *venv.single_observation_space.shape))))
    if probe.ndim != 2 or probe.shape[0] != 2:
        raise ValueError(f"features: expected an array (N, F) of the observations (N, d), got shape {probe.shape} for N = 2")
    n_features = probe.shape[1]
    size = n_features * n_actions + n_actions
    n_elite = max(2, int(round(elite_fraction * population)))
    rng = np.random.default_rng(seed)
    mean, std = np.zeros(size), np.full(size, float(initial_std))
    candidate = np.repeat(np.arange(population), episodes)  # row -> its candidate
    curve = {k: np.zeros(iterations) for k in LearningCurve.__dataclass_fields__}
    steps_so_far, t0 = 0, time.perf_counter()
    for k in range(iterations):
        theta = mean + std * rng.standard_normal((population, size))
        theta[0] = mean
        weights = theta[:, : n_features * n_actions].reshape(population, n_features, n_actions)[candidate]
        bias = theta[:, n_features * n_actions :][candidate]
        seeds = [seed + k * episodes + j for j in range(episodes)] * population
        returns, success, _, taken = _episodes(venv, _rows_policy(features, weights, bias), seeds)
        score = returns.reshape(population, episodes).mean(axis=1)
        elite = np.argsort(-score, kind="stable")[:n_elite]
        mean = theta[elite].mean(axis=0)
        std = np.sqrt(theta[elite].var(axis=0) + noise**2)
        steps_so_far += taken
        curve["mean_return"][k] = score[0]
        curve["success_rate"][k] = success.reshape(population, episodes)[0].mean()
        curve["population_return"][k] = score.mean()
        curve["elite_return"][k] = score[elite].mean()
        curve["env_steps"][k] = steps_so_far
        curve["seconds"][k] = time.perf_counter() - t0
    for v in curve.values():
        v.setflags(write=False)
    policy = LinearPolicy.from_parameters(mean, n_features, n_actions, features)
    return CrossEntropyResult(policy=policy, mean=check.frozen(mean), std=check.frozen(std), curve=LearningCurve(**curve), env_id=env_id)


def evaluate(policy: Callable, env="wmrdyn/GoToPose-v0", *, episodes: int = 100, seed: int = HELD_OUT_SEED,
             backend: str = "auto", randomize=None) -> Evaluation:  # fmt: skip
    """Score ``policy`` on ``episodes`` seeded episodes, all run at once in one vector environment.

    Parameters
    ----------
    policy : callable
        ``policy(observations (N, d)) -> actions (N, m)``; its ``reset(mask)``, where it has one, is
        called once before the episodes (a baseline's integral cleared).
    env : str or gymnasium.vector.VectorEnv
        A registered id (default ``"wmrdyn/GoToPose-v0"``), or a vector environment of ``episodes`` rows.
    episodes : int
        The number of episodes, >= 1 (default 100); episode i is seeded ``seed + i``.
    seed : int
        The first seed, >= 0 (default :data:`HELD_OUT_SEED`, away from the training seeds).
    backend : {"auto", "numba", "numpy"}
        The engine's backend, where ``env`` is an id.
    randomize : dict or None
        The environments' ranges, where ``env`` is an id.
    """
    if not callable(policy):
        raise ValueError(f"policy: expected a callable of the observations, got {policy!r}")
    episodes = _integer("episodes", episodes, 1)
    seed = _integer("seed", seed, 0)
    venv = _vector(env, episodes, backend, randomize)
    if hasattr(policy, "reset"):
        policy.reset()
    seeds = [seed + i for i in range(episodes)]
    returns, success, lengths, _ = _episodes(venv, policy, seeds)
    return Evaluation(success_rate=float(success.mean()), mean_return=float(returns.mean()), returns=check.frozen(returns),
                      success=success, lengths=lengths, seeds=np.array(seeds))  # fmt: skip
