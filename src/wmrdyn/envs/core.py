"""What every wmrdyn task shares: the :class:`Task` protocol, the batch of robots advanced by one
engine call per step (:class:`Batch`), the single environment (:class:`WheeledEnv`) and the native
vector environment (:class:`WheeledVectorEnv`) on it.

The batch holds the state of N environments as arrays, one row each: the pose and body velocity, the
initial values that resume the model (wheel spins on a tyre law, steering states), the task's own
quantities (its goal, its progress) and each environment's parameter row. A step runs
``steps_per_action`` physics steps from that state under the action held constant (zero-order hold)
and keeps only the final state, which becomes the next start: what ``simulate_batch(...,
save_every=0)`` gives, to the bit, through a :class:`~wmrdyn.engine._stepper.Stepper` made once per
batch model (again after a reset, which changes the parameter rows), so that a step does not pay
``simulate_batch``'s fixed cost again. The single environment is the same batch with N = 1, so that
the two cannot drift apart.
"""

from __future__ import annotations

from typing import Any

import numpy as np

import gymnasium
from gymnasium import spaces
from gymnasium.utils import seeding
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from ..engine._stepper import Stepper
from .randomization import draw_parameters, parse_randomization

__all__ = ["Task", "Batch", "WheeledEnv", "WheeledVectorEnv", "wrap_angle"]


def wrap_angle(a):
    """The angle ``a`` [rad] wrapped to [-pi, pi)."""
    return (np.asarray(a, dtype=float) + np.pi) % (2 * np.pi) - np.pi


class Task:
    """A task for a batch of N environments: all arrays have a leading axis of N.

    A subclass sets the class attributes and the methods below; :class:`Batch` does the rest.

    Attributes
    ----------
    parameters : dict of str to float
        The physical parameters that may be randomized, with their nominal values.
    randomization : dict
        The default ranges (:mod:`wmrdyn.envs.randomization`), by parameter name.
    dt : float
        The physics step [s].
    steps_per_action : int
        Physics steps per action (the action is held for ``dt * steps_per_action`` seconds).
    max_steps : int
        Actions per episode before truncation.
    method : str
        The integration method (``"auto"``: RK4 or, on stiff tyres, ROS2).
    resumed : tuple of str
        The model's initial values besides pose and velocity that a step resumes from (e.g.
        ``("wheel_rates",)``); each is a key of the state.
    observation_names, action_names : tuple of str
        The entries of an observation and of an action.
    """

    parameters: dict = {}
    randomization: dict = {}
    dt: float = 0.01
    steps_per_action: int = 5
    max_steps: int = 200
    method: str = "auto"
    resumed: tuple = ()
    observation_names: tuple = ()
    action_names: tuple = ()

    def draw_episode(self, rng, params: dict) -> dict:
        """One environment's start and goal, drawn from ``rng`` after its parameters ``params``."""
        raise NotImplementedError

    def robot(self, params: dict):
        """The batch model, from ``params`` (name -> array (N,))."""
        raise NotImplementedError

    def start(self, episode: dict, params: dict) -> dict:
        """The initial state of the rows ``episode`` and ``params`` (name -> array (n, ...)): a dict with
        ``pose`` (n, 3), ``velocity`` (n, 3), the ``resumed`` values and the task's own quantities."""
        raise NotImplementedError

    def inputs(self, action: np.ndarray, params: dict) -> dict:
        """The inputs of ``simulate_batch`` for ``action`` (N, m) in [-1, 1]."""
        raise NotImplementedError

    def measure(self, run, state: dict) -> dict:
        """The new state after ``run`` (a BatchTrajectory with only its final sample), from the old ``state``."""
        raise NotImplementedError

    def observe(self, state: dict, episode: dict, params: dict) -> np.ndarray:
        """The observations (N, d)."""
        raise NotImplementedError

    def evaluate(self, old: dict, new: dict, episode: dict, action: np.ndarray) -> tuple:
        """(reward (N,), terminated (N,), success (N,)) of the step from ``old`` to ``new`` under
        ``action``; it may add the task's quantities to ``new``."""
        raise NotImplementedError

    def scene(self, state: dict, episode: dict, i: int) -> dict:
        """What a rendered frame of environment ``i`` shows besides the robot, in I [m]: ``"view"``
        ((x_min, x_max), (y_min, y_max)), and where the task has them ``"goal"`` (a pose (3,) [m, m, rad],
        drawn as the robot's faint outline), ``"path"`` (a polyline (n, 2)), ``"rings"`` (pairs (centre
        (2,), radius): tolerances) and ``"points"`` (k, 2). By default a 4 m square around the robot."""
        x, y = state["pose"][i, :2]
        return {"view": ((x - 2.0, x + 2.0), (y - 2.0, y + 2.0))}


def _rows(dicts: list[dict]) -> dict:
    return {k: np.array([d[k] for d in dicts], dtype=float) for k in dicts[0]}


class Batch:
    """N environments of one task, as arrays, advanced together by one engine call per step.

    Parameters
    ----------
    task : Task
        The task.
    num_envs : int
        N >= 1.
    randomize : dict or None
        Ranges that replace the task's defaults (:func:`~wmrdyn.envs.randomization.parse_randomization`).
    backend : {"auto", "numba", "numpy"}
        The engine's backend: the compiled kernels or their NumPy twin (the same numbers).
    """

    def __init__(self, task: Task, num_envs: int, randomize=None, backend: str = "auto"):
        if not isinstance(num_envs, (int, np.integer)) or num_envs < 1:
            raise ValueError(f"num_envs: expected an integer >= 1, got {num_envs!r}")
        if backend not in ("auto", "numba", "numpy"):
            raise ValueError(f"backend: expected 'auto', 'numba' or 'numpy', got {backend!r}")
        self.task, self.n, self.backend = task, int(num_envs), backend
        self.draws = parse_randomization(task.parameters, task.randomization, randomize)
        self.params: dict = {}
        self.episode: dict = {}
        self.state: dict = {}
        self.steps = np.zeros(self.n, dtype=np.int64)
        self._model = None
        self._stepper = None

    def draw(self, rng) -> tuple[dict, dict]:
        """One environment's (parameters, episode) from its generator ``rng``."""
        params = draw_parameters(self.draws, rng)
        return params, self.task.draw_episode(rng, params)

    def reset_rows(self, rows: np.ndarray, rngs) -> dict:
        """Reset the environments ``rows`` (indices), each drawing from its generator in ``rngs``
        (one per row); returns their drawn parameters (name -> array (len(rows),))."""
        drawn = [self.draw(rng) for rng in rngs]  # one small draw per resetting environment
        params, episode = _rows([p for p, _ in drawn]), _rows([e for _, e in drawn])
        start = self.task.start(episode, params)
        for target, new in ((self.params, params), (self.episode, episode), (self.state, start)):
            for k, v in new.items():
                if k not in target:
                    target[k] = np.zeros((self.n, *v.shape[1:]))
                target[k][rows] = v
        self.steps[rows] = 0
        self._model = self._stepper = None  # the parameter rows changed
        return params

    def model(self):
        """The batch model of the current parameter rows (built again after a reset)."""
        if self._model is None:
            self._model = self.task.robot(self.params)
        return self._model

    def stepper(self) -> Stepper:
        """The engine's handle on the batch model: one action's run, ready to repeat (made again after a reset)."""
        if self._stepper is None:
            task = self.task
            self._stepper = Stepper(self.model(), duration=task.dt * task.steps_per_action, dt=task.dt, method=task.method,
                                    backend=self.backend)  # fmt: skip
        return self._stepper

    def observe(self) -> np.ndarray:
        """The observations (N, d)."""
        return self.task.observe(self.state, self.episode, self.params)

    def step(self, action, hold=None):
        """Advance every environment by one action; rows where ``hold`` (N,) is True keep their state
        (they were just reset). Returns (reward, terminated, success), each (N,)."""
        task = self.task
        action = np.clip(np.asarray(action, dtype=float).reshape(self.n, -1), -1.0, 1.0)
        values = {k: self.state[k] for k in task.resumed}
        run = self.stepper().advance(pose=self.state["pose"], velocity=self.state["velocity"], **values,
                                     **task.inputs(action, self.params))  # fmt: skip
        new = task.measure(run, self.state)
        reward, terminated, success = task.evaluate(self.state, new, self.episode, action)
        if hold is not None and hold.any():
            for k, v in new.items():
                new[k] = np.where(hold.reshape((-1,) + (1,) * (v.ndim - 1)), self.state[k], v)
        self.state.update(new)
        self.steps += 1
        return np.asarray(reward, dtype=float), np.asarray(terminated, dtype=bool), np.asarray(success, dtype=bool)


RENDER_MODES = ("rgb_array",)


def _render_mode(render_mode):
    if render_mode is not None and render_mode not in RENDER_MODES:
        raise ValueError(f"render_mode: expected None or one of {list(RENDER_MODES)}, got {render_mode!r}")
    return render_mode


def _metadata(cls_metadata: dict, task: Task) -> dict:
    return {**cls_metadata, "render_fps": 1.0 / (task.dt * task.steps_per_action)}


class _Rendering:
    """The frames of ``render_mode="rgb_array"`` (``wmrdyn.envs._render``; Matplotlib loads on the first)."""

    render_size: tuple = (400, 400)
    """A frame's (width, height) [pixels], each from 64 to 4096; the next ``render()`` draws at a new value."""

    _renderer = None

    def _frame(self, i: int) -> np.ndarray:
        from . import _render

        batch, task = self.batch, self.task
        if not batch.state:
            raise RuntimeError("render: call reset() first")
        if self._renderer is None or self._renderer.size != tuple(self.render_size):
            self._renderer = _render.Renderer(self.render_size)
        fp = _render.footprint(task, batch.params, batch.state, i)
        t = batch.steps[i] * task.dt * task.steps_per_action
        title = f"{type(task).__name__.removesuffix('Task')}   t = {t:.2f} s"
        return self._renderer.frame(task.scene(batch.state, batch.episode, i), fp, batch.state["pose"][i], title)

    def _no_mode(self) -> None:
        gymnasium.logger.warn("render: the environment was made with render_mode=None; pass render_mode='rgb_array'")

    def _close_renderer(self) -> None:
        self._renderer = None


def _spaces(task: Task):
    action = spaces.Box(-1.0, 1.0, shape=(len(task.action_names),), dtype=np.float64)
    observation = spaces.Box(-np.inf, np.inf, shape=(len(task.observation_names),), dtype=np.float64)
    return observation, action


class WheeledEnv(_Rendering, gymnasium.Env):
    """A single environment of a task: a :class:`Batch` of one.

    Parameters
    ----------
    task : Task
        The task (each task module gives its environment as a subclass that makes its own).
    randomize : dict or None
        Ranges or distributions that replace the task's defaults, by parameter name
        (:mod:`wmrdyn.envs.randomization`); the drawn values come back in ``info["randomization"]`` at
        every reset.
    backend : {"auto", "numba", "numpy"}
        The engine's backend (default ``"auto"``); ``"numpy"`` gives the same numbers without compiling.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: :meth:`render` returns the current frame, an array (height, width, 3) of uint8
        (``render_size``, default 400 x 400 pixels), drawn with Matplotlib (``docs/envs.md``).
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 20.0}

    def __init__(self, task: Task, *, randomize=None, backend: str = "auto", render_mode=None):
        self.render_mode = _render_mode(render_mode)
        self.task = task
        self.batch = Batch(task, 1, randomize, backend)
        self.observation_space, self.action_space = _spaces(task)
        self.metadata = _metadata(type(self).metadata, task)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        """Start an episode: draw the parameters and the episode from the environment's generator
        (seeded by ``seed`` where given; ``options`` is not used). Returns (observation, info)."""
        super().reset(seed=seed)
        params = self.batch.reset_rows(np.array([0]), [self.np_random])
        info = {"randomization": {k: float(v[0]) for k, v in params.items()}}
        return self.batch.observe()[0], info

    def step(self, action):
        """One action (shape (m,), in [-1, 1]; clipped there). Returns (observation, reward,
        terminated, truncated, info), ``info["is_success"]`` saying whether the goal was reached."""
        reward, terminated, success = self.batch.step(np.asarray(action)[None])
        truncated = bool(self.batch.steps[0] >= self.task.max_steps) and not terminated[0]
        return self.batch.observe()[0], float(reward[0]), bool(terminated[0]), truncated, {"is_success": bool(success[0])}

    def render(self):
        """The current frame (height, width, 3) uint8 under ``render_mode="rgb_array"``: the robot's outline
        at its pose, the goal or the path, in the plane (I, metres); None (with a warning) without a mode."""
        if self.render_mode is None:
            return self._no_mode()
        return self._frame(0)

    def close(self):
        """Release the figure that rendering holds."""
        self._close_renderer()
        super().close()


class WheeledVectorEnv(_Rendering, VectorEnv):
    """N environments of a task stepped together: one engine call per step for all of them (:meth:`Batch.step`).

    Autoreset is Gymnasium's default, NEXT_STEP: the step after an environment ends resets it and
    returns its first observation, with reward 0 and neither terminated nor truncated (its action is
    ignored). ``reset(seed=s)`` seeds environment i with s + i, so that it draws what a single environment
    reset with seed s + i draws, its parameters included.

    Parameters
    ----------
    task : Task
        The task.
    num_envs : int
        N >= 1.
    randomize : dict or None
        As for :class:`WheeledEnv`; each environment draws its own row at each of its resets.
    backend : {"auto", "numba", "numpy"}
        The engine's backend (default ``"auto"``).
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: :meth:`render` returns a tuple of N frames, one per environment (Gymnasium's
        convention for a vector environment), each as :class:`WheeledEnv` draws it.
    """

    metadata = {"render_modes": list(RENDER_MODES), "render_fps": 20.0, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(self, task: Task, num_envs: int = 1, *, randomize=None, backend: str = "auto", render_mode=None):
        self.render_mode = _render_mode(render_mode)
        self.task = task
        self.metadata = _metadata(type(self).metadata, task)
        self.batch = Batch(task, num_envs, randomize, backend)
        self.num_envs = self.batch.n
        self.single_observation_space, self.single_action_space = _spaces(task)
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)
        self._rngs = None
        self._autoreset = np.zeros(self.num_envs, dtype=bool)

    def _info(self, success, reset_rows=None, params=None) -> dict[str, Any]:
        info: dict[str, Any] = {}
        if success is not None:
            info["is_success"], info["_is_success"] = success, np.ones(self.num_envs, dtype=bool)
        if reset_rows is not None and len(reset_rows):
            mask = np.zeros(self.num_envs, dtype=bool)
            mask[reset_rows] = True
            drawn = {}
            for k, v in params.items():
                full = np.zeros(self.num_envs)
                full[reset_rows] = v
                drawn[k], drawn[f"_{k}"] = full, mask
            info["randomization"], info["_randomization"] = drawn, mask
        return info

    def reset(self, *, seed: int | list | None = None, options: dict | None = None):
        """Reset every environment. ``seed``: an int s (environment i seeded s + i), a list (or array) of N seeds,
        or None (fresh entropy the first time, else each environment's generator goes on); ``options``
        is not used. Returns (observations (N, d), info)."""
        if seed is not None:
            seeds = list(seed) if isinstance(seed, (list, tuple, np.ndarray)) else [int(seed) + i for i in range(self.num_envs)]
            if len(seeds) != self.num_envs:
                raise ValueError(f"seed: expected {self.num_envs} seeds, got {len(seeds)}")
            super().reset(seed=int(seeds[0]))
            self._rngs = [seeding.np_random(int(s))[0] for s in seeds]
        elif self._rngs is None:
            self._rngs = [seeding.np_random(None)[0] for _ in range(self.num_envs)]
        rows = np.arange(self.num_envs)
        params = self.batch.reset_rows(rows, self._rngs)
        self._autoreset[:] = False
        return self.batch.observe(), self._info(None, rows, params)

    def step(self, actions):
        """One action per environment, (N, m) in [-1, 1] (clipped there). Returns (observations,
        rewards, terminations, truncations, info), each with a leading axis of N; ``info["is_success"]``
        (N,), and ``info["randomization"]`` for the environments reset in this step."""
        rows = np.flatnonzero(self._autoreset)
        params = self.batch.reset_rows(rows, [self._rngs[i] for i in rows]) if len(rows) else None
        reward, terminated, success = self.batch.step(actions, hold=self._autoreset)
        truncated = (self.batch.steps >= self.task.max_steps) & ~terminated
        hold = self._autoreset
        reward[hold], terminated[hold], truncated[hold], success[hold] = 0.0, False, False, False
        self.batch.steps[hold] = 0
        self._autoreset = terminated | truncated
        return self.batch.observe(), reward, terminated, truncated, self._info(success, rows, params)

    def render(self):
        """The current frames under ``render_mode="rgb_array"``: a tuple of N arrays (height, width, 3) of
        uint8, environment i's at i (each frame takes a few tens of milliseconds: render a few
        environments); None (with a warning) without a mode."""
        if self.render_mode is None:
            return self._no_mode()
        return tuple(self._frame(i) for i in range(self.num_envs))

    def close_extras(self, **kwargs):
        """Release the figure that rendering holds."""
        self._close_renderer()
