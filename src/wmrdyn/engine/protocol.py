"""The model protocol: what a model tells the engine so that the engine can simulate it.

A model (a :class:`~wmrdyn.RigidBody`, a :class:`~wmrdyn.WheeledRobot`, or any object of the user's)
has one method, ``dynamics(coordinates, *, batch, **options) -> Dynamics``, and describes itself
there once:

- its **state** y: names, and a function ``start`` that builds y from the user's initial values
  (``pose``, ``velocity`` and any others the model declares, such as ``steering``);
- its **parameters** as one array, one row per robot (a single row is shared by every robot);
- its **inputs**: names and sizes, in the order of the input vector u the rate function receives;
- its **time derivative** ``rate``, plain scalar arithmetic written once: Numba compiles it into
  the engine's kernels, and NumPy runs the very same function on arrays of all the robots;
- what it **records**: ``saved`` values written at every sample, optionally ``records``, values
  that need the inputs too and are evaluated at the samples after the run (compiled or on NumPy
  arrays, as the run was), and ``finish``, which turns the saved samples (and the inputs at the
  samples) into the trajectory's fields.

The functions all take the model's ``layout`` Z first: a tuple of integers fixed for the model's
structure (a number of wheels, a kind of linkage), which the compiled kernel sees as constants.

    rate(Z, P, y, u, du, c, s)  -> tuple of the first ``n_core`` entries of y_dot
    aux_rate(Z, P, y, u, du, c, s, i) -> y_dot[i] for i >= n_core (states of a length set by Z)
    saved(Z, P, y, c, s)        -> tuple of the values saved at each sample
    observe(Z, P, y, c, s)      -> (x, y, psi, u, v, r): the pose and body velocity a controller sees
    project(Z, P, u_user)       -> tuple u: the rate's inputs from the user's (None: the same)
    records(Z, P, v, u, du)     -> tuple of ``n_records`` values at a sample (None: none), from the
                                   sample's saved values v and the user's inputs u and their rates du

P, y, u, du are tuples (of floats in the kernels, of arrays over the robots in NumPy); c and s are
cos and sin of the state's heading y[heading] (the engine evaluates them once per step and turns them
by each stage's small angle, see :mod:`wmrdyn.engine.kernel`); du is the rate of the inputs over the
step (for a tabulated input the slope of its segment, 0 for a constant or a controller). No function
may branch on the values of P, y or u (NumPy runs them on arrays): use ``np.where`` style arithmetic.
The one exception is a **selector**: an entry of P that picks a branch (a tyre law's kind) and is the
same for every robot of a model. The functions read it through :func:`selector`, which gives an
integer (the first robot's, on NumPy arrays), and the model lists it in ``options["selectors"]``. It
is a parameter rather than part of Z so that the models that differ only in it share one compiled
kernel; the symbolic tracer of :mod:`wmrdyn.control` takes its value rather than a symbol.

Beyond what the engine runs, a model may say what it is, for the layers above the engine (control,
identification, the scenario files and the command line), which then never ask for its class:

- its **chassis**, the :class:`~wmrdyn.RigidBody` whose mass, yaw inertia and centroid it is built on
  (the body itself for a rigid body: ``chassis is model`` says that the model *is* a rigid body);
- its **mobility**: S (3, k), the body velocities xi = S z it admits where its wheels roll without
  slipping (k mobility coordinates z); the identity where every velocity is admissible;
- what each **state** entry is (``state_kinds``, one of :data:`STATE_KINDS` each), e.g. that a fixed
  layout's padding mobility coordinates stay 0 and are no states of the model (``"unused"``);
- the **kind of each input** is its name: ``tau`` (F_x [N], F_y [N], M_z [N m] in B), ``wheel_torques``
  [N m], ``wheel_voltages`` [V] or ``duty`` (DC motors), ``steering_rates`` [rad/s], ``steering_commands``
  [rad] (a steering servo); any other name is the model's own (a lagged unicycle's ``commands``).

All of these have defaults that state nothing (None, ``()``): a model of the user's that gives none of
them still runs, is linearized (:mod:`wmrdyn.control`), and is refused where a layer needs what it did
not state, with a message that names it. A model with a chassis may also have a method
``with_chassis(chassis) -> model``, the same model on another chassis (python-control's parameters of
:func:`wmrdyn.control.to_nlsys`).

A model may also have a method ``footprint(**joints) -> Footprint``: its outline in B, for drawing
(:mod:`wmrdyn.engine.animation` and :mod:`wmrdyn.engine.plotting` ask for it; ``joints`` are the
keywords ``steering`` and ``castor`` where the trajectory records them). A model without one is drawn
as a heading triangle (in an animation) or not at all (in a figure, whose path has heading arrows).

``register_jitable`` marks such functions: under Numba they are compiled where the kernels call them,
without Numba (or with ``WMRDYN_DISABLE_NUMBA=1``) they stay plain Python.
"""

from __future__ import annotations

import hashlib
import importlib
import os
import sys
import tempfile
import time
import weakref
from dataclasses import dataclass, field
from pathlib import Path
from typing import Callable

import numpy as np

__all__ = [
    "Dynamics",
    "STATE_KINDS",
    "Footprint",
    "KernelCost",
    "HAVE_NUMBA",
    "register_jitable",
    "selector",
    "numba",
    "generated_module",
    "kernel_folder",
]

_DISABLED = os.environ.get("WMRDYN_DISABLE_NUMBA", "").strip().lower() not in ("", "0", "false", "no")

numba = None
if not _DISABLED:
    try:
        import numba
    except ImportError:  # the NumPy path serves
        numba = None

HAVE_NUMBA = numba is not None
"""Whether Numba is installed and not disabled by ``WMRDYN_DISABLE_NUMBA=1``."""

if HAVE_NUMBA:
    import numba.extending
    from numba.extending import register_jitable as _register_jitable

    def register_jitable(fn=None, *, inline="never"):
        """Mark ``fn`` as plain arithmetic that Numba may compile into the kernels (see the module)."""
        # a fresh options dict each time: Numba's decorator pops "inline" from the one it is given
        if fn is None:
            return lambda f: _register_jitable(inline=inline)(f)
        return _register_jitable(inline=inline)(fn)

else:

    def register_jitable(fn=None, *, inline="never"):
        """Mark ``fn`` as plain arithmetic that Numba may compile into the kernels (see the module)."""
        return (lambda f: f) if fn is None else fn


def selector(value) -> int:
    """The integer of a selector entry of P (see the module): ``value`` itself in the kernels and on one
    robot's floats, the first robot's on NumPy's arrays (a selector is the same for every robot)."""
    if isinstance(value, (int, float, np.integer, np.floating)):
        return int(value)
    return int(np.ravel(value)[0])


if HAVE_NUMBA:

    @numba.extending.overload(selector)
    def _selector_compiled(value):  # pragma: no cover - compiled
        return lambda value: int(value)


class _Weak:
    """A field of :class:`Dynamics` held by a weak reference where the value takes one: a rigid body's
    description names the body itself as its chassis, and a strong reference would keep every body alive
    in the engine's cache of descriptions (keyed weakly by the model). The value is there as long as the
    model is, which is as long as anyone asks the model for it."""

    def __set_name__(self, owner, name):
        self._slot = f"_{name}_ref"

    def __get__(self, obj, objtype=None):
        if obj is None:  # the dataclass's default
            return None
        value = obj.__dict__.get(self._slot)
        return value() if isinstance(value, weakref.ref) else value

    def __set__(self, obj, value):
        try:
            value = weakref.ref(value) if value is not None else None
        except TypeError:  # not weakly referable: held as it is
            pass
        obj.__dict__[self._slot] = value


STATE_KINDS = {
    "position": "x or y [m] in I (of B, or of the centroid C in centroidal coordinates)",
    "heading": "psi [rad], the heading of B in I",
    "velocity": "an entry of the body velocity in B (u, v [m/s], r [rad/s]; of C in centroidal coordinates)",
    "mobility": "a mobility coordinate z_j, with xi = S z (S the model's mobility)",
    "unused": "an entry that stays 0 and is no state of the model (a fixed layout pads z to three entries)",
    "steering": "a steering state [rad]",
    "castor": "a castor's angle [rad]",
    "spin": "a wheel's spin rate [rad/s]",
    "own": "a state of the model's own (a lag, a filter)",
}
"""What an entry of a model's state may be (:attr:`Dynamics.state_kinds`), with its meaning."""


@dataclass(frozen=True, eq=False)
class Dynamics:
    """A model's description of itself for the engine (see the module).

    Attributes
    ----------
    name : str
        What the model is, for messages ("rigid body, centroidal coordinates").
    state : tuple of str
        The names of the state's entries, in order (their count is the state's size n).
    heading : int
        The index of the heading psi [rad] in the state, whose cos and sin the rate takes; -1 if none.
    layout : tuple of int
        Z, the model's structure: constants of the compiled kernel.
    params : ndarray, shape (N or 1, p), or a function returning it
        P, one row per robot (one row: shared by every robot). A function is called only once the
        run's size has been checked against the memory (for models whose parameters take memory in
        proportion to N); ``params_shape`` then gives (N or 1, p).
    inputs : tuple of (str, int)
        The user's inputs (name, size), in the order of the user's input vector.
    initial : tuple of (str, int)
        The initial values the model takes besides ``pose`` and ``velocity`` (name, size).
    start : callable
        ``start(values) -> ndarray (N or 1, n)``: the initial state from a dict of the initial values
        (``pose``, ``velocity`` and those of ``initial``, each shape (size,) or (N, size)); raises a
        ValueError naming the value for an inadmissible one.
    rate, aux_rate, saved, observe, project : callable
        The arithmetic (see the module); ``aux_rate`` and ``project`` may be None.
    n_core : int
        How many entries of y_dot ``rate`` returns (the rest come from ``aux_rate``); default n.
    saves_state : bool
        Whether each sample also keeps the state y itself (before the ``saved`` values).
    n_saved : int
        How many values ``saved`` returns.
    finish : callable
        ``finish(t, samples, inputs, slopes) -> dict`` with ``pose``, ``velocity``, ``tau``,
        ``kinetic_energy`` and ``extra`` (see :class:`~wmrdyn.BatchTrajectory`): ``samples`` is the
        saved array (N, K, n_state_saved + n_saved); ``inputs`` maps each input name to its values at
        the samples, shape (N or 1, K, size); ``slopes`` the same for the inputs' rates du. A model
        with ``records`` gets them too: ``finish(t, samples, inputs, slopes, records)``, records of
        shape (N, K, n_records).
    values_per_sample : int
        float64 values the finished trajectory keeps per robot and sample (for the memory check).
    compiled : bool
        Whether the arithmetic runs under Numba (False: the NumPy path only, e.g. a linkage of the
        user's that is written in NumPy).
    certified : tuple of str
        The fields of ``finish`` made of the samples' values alone: the kernels keep a sum of every
        saved value per robot, and when that sum is finite these fields are not read again to be
        checked (the others, computed after the run, always are).
    extras : tuple of (str, int)
        The signals ``finish`` records in ``extra`` (name, values per sample), in order.
    labels : dict of str to tuple of str
        The names of the entries of a signal of several values, an input or an extra, where the model
        knows them: ``{"wheel_torques": ("left", "right")}`` (identifiers: a letter first, then letters,
        digits and underscores; unique within the signal). A signal left out is numbered (0, 1, ...).
        The CSV columns (``wheel_torques_left``), the plots' legends and
        :func:`wmrdyn.control.state_equations` say them (see :meth:`Trajectory.labelled
        <wmrdyn.engine.trajectory.Trajectory.labelled>`).
    units : dict of str to str
        The unit of each extra and input, where the model states it (``{"wheel_rates": "rad/s"}``;
        ``"1"`` for a ratio): the attributes of :meth:`~wmrdyn.engine.trajectory.Trajectory.to_xarray`.
    aux_saved : callable or None
        ``aux_saved(Z, P, y, c, s, i)``: saved value i for i >= ``n_saved_core`` (values whose number Z
        sets, such as one wheel rate per wheel), one at a time.
    n_saved_core : int or None
        How many values ``saved`` returns (the rest come from ``aux_saved``); default ``n_saved``.
    saved_names : tuple of str
        What each of ``saved``'s values is, for messages (default: ``saved_0``, ``saved_1``, ...).
    records : callable or None
        ``records(Z, P, v, u, du)``: the values a sample records that need its inputs (see the
        module); v is the sample's row of ``samples``, u the user's input vector at the sample and du
        its rate (the slope of the input's segment after the sample, 0 for a constant or a controller).
    n_records : int
        How many values ``records`` returns.
    chassis : RigidBody or None
        The rigid body whose mass m [kg], yaw inertia I_cz [kg m^2] and centroid (x_bc, y_bc) [m] the
        model is built on: the model itself for a rigid body, a wheeled robot's chassis (see the module).
        None: the model states none. Held by a weak reference, so that a description does not keep
        its model alive (it is there while the model is).
    mobility : ndarray, shape (3, k), or None
        S: the body velocities xi = S z (u [m/s], v [m/s], r [rad/s] in B) that the model admits where
        its wheels roll without slipping, z its k mobility coordinates; the identity (k = 3) where every
        velocity is admissible (a rigid body, a mecanum platform). A robot on a tyre law states its
        wheels' S too (a controller is designed on it), while its state holds xi and the wheel spins
        rather than z (``state_kinds``). None where S is not constant (steering or castors: it depends
        on their state) or where the model does not state it.
    state_kinds : tuple of str
        What each entry of ``state`` is, one of :data:`STATE_KINDS` each (``()``: not stated, every
        entry a state of the model's own).
    options : dict
        Optional hints: ``"cost"`` (a :class:`KernelCost`, for the first run), ``"refuse"`` (a function
        of (name, value) giving the exception for an input the model does not take),
        ``"array_params"`` (the kernel passes P as an array row), ``"selectors"`` (the indices of P's
        selector entries, see the module), ``"project_shared"`` (``project``
        reads shared parameters only), ``"stable_step"`` (the longest step [s] at which the explicit
        methods follow the model's fastest mode: a longer ``dt`` gets a ``RuntimeWarning``), ``"stiffness"``
        (None, or a dict ``{"parameter": name, "value": v, "change": "smaller" | "larger"}``: the
        parameter that makes the stable step short and the change that lengthens it, which a
        divergence's message names), ``"stiff"``
        (the indices of the states whose block of the Jacobian ``method="ros2"`` forms and treats
        implicitly; default every state: any choice keeps ROS2's order 2, the fast modes' states make
        it stable at long steps).
    """

    name: str
    state: tuple
    heading: int
    layout: tuple
    params: np.ndarray
    inputs: tuple
    start: Callable
    rate: Callable
    saved: Callable
    observe: Callable
    finish: Callable
    n_saved: int
    values_per_sample: int
    initial: tuple = ()
    aux_rate: Callable | None = None
    project: Callable | None = None
    n_core: int | None = None
    saves_state: bool = False
    compiled: bool = True
    certified: tuple = ("pose", "velocity")
    n_kernel_inputs: int | None = None
    params_shape: tuple | None = None
    extras: tuple = ()
    aux_saved: Callable | None = None
    n_saved_core: int | None = None
    saved_names: tuple = ()
    records: Callable | None = None
    n_records: int = 0
    options: dict = field(default_factory=dict)
    labels: dict = field(default_factory=dict)
    units: dict = field(default_factory=dict)
    chassis: object = _Weak()
    mobility: np.ndarray | None = None
    state_kinds: tuple = ()

    def __post_init__(self):
        kinds = tuple(self.state_kinds)
        if kinds and (len(kinds) != len(self.state) or any(k not in STATE_KINDS for k in kinds)):
            raise ValueError(f"state_kinds: expected one of {sorted(STATE_KINDS)} for each of the {len(self.state)} "
                             f"state entries {self.state}, got {kinds}")  # fmt: skip
        object.__setattr__(self, "state_kinds", kinds)
        if self.mobility is not None:
            S = np.array(self.mobility, dtype=float)
            if S.ndim != 2 or S.shape[0] != 3 or not 0 < S.shape[1] <= 3 or not np.all(np.isfinite(S)):
                raise ValueError(f"mobility: expected a finite matrix S of shape (3, k), 1 <= k <= 3, got shape {S.shape}")
            S.setflags(write=False)
            object.__setattr__(self, "mobility", S)

    @property
    def parameter_shape(self) -> tuple:
        """(rows, p) of P: rows is N or 1."""
        return tuple(self.params_shape) if callable(self.params) else self.params.shape

    def parameters(self) -> np.ndarray:
        """P as an array (the function's result, computed once, for deferred parameters)."""
        if not callable(self.params):
            return self.params
        cached = self.__dict__.get("_parameters")
        if cached is None:
            cached = np.asarray(self.params(), dtype=np.float64)
            if cached.shape != self.parameter_shape:
                raise ValueError(f"model: its parameters have shape {cached.shape}, it declared {self.parameter_shape}")
            object.__setattr__(self, "_parameters", cached)
        return cached

    @property
    def size(self) -> int:
        """n, the number of state entries."""
        return len(self.state)

    @property
    def input_size(self) -> int:
        """The length of the user's input vector (all inputs, in order)."""
        return sum(size for _, size in self.inputs)

    @property
    def kernel_input_size(self) -> int:
        """The length of the rate's input vector u (after ``project``)."""
        return self.input_size if self.n_kernel_inputs is None else self.n_kernel_inputs

    @property
    def sample_names(self) -> tuple:
        """What each value of a sample is: the state's names (if it is saved), then the saved values'."""
        saved = self.saved_names or tuple(f"saved_{j}" for j in range(self.n_saved))
        return (self.state if self.saves_state else ()) + saved

    @property
    def saved_core(self) -> int:
        """How many values ``saved`` returns."""
        return self.n_saved if self.n_saved_core is None else self.n_saved_core

    @property
    def core(self) -> int:
        """How many entries of y_dot ``rate`` returns."""
        return self.size if self.n_core is None else self.n_core


def _points(name: str, value, count: int | None = None) -> np.ndarray:
    a = np.array(value, dtype=float)
    if a.ndim != 2 or a.shape[1] != 2 or (count is not None and a.shape[0] < count) or not np.all(np.isfinite(a)):
        raise ValueError(f"{name}: expected finite points of shape (n, 2){f' with n >= {count}' if count else ''}, got shape {a.shape}")
    a.setflags(write=False)
    return a


@dataclass(frozen=True, eq=False)
class Footprint:
    """A robot's outline in its body frame B, for drawing: what ``model.footprint(...)`` returns.

    Every point is (x, y) [m] in B axes, relative to B; the drawing places it in I by the pose
    eta = (x, y, psi) of B. The arrays are validated and made read-only at construction.

    Parameters
    ----------
    outline : array_like, shape (n, 2)
        The chassis outline, a closed polygon (n >= 3), drawn as a line [m].
    solids : sequence of array_like, shape (n_i, 2)
        Filled polygons: the wheels (at their steering or castor angles), or a rigid body's heading
        triangle [m].
    lines : sequence of array_like, shape (n_i, 2)
        Polylines drawn in the chassis colour: a castor's trailing arm [m].
    marks : sequence of array_like, shape (n_i, 2)
        Polylines drawn light over the solids: a Swedish wheel's roller axis [m].
    centroid : array_like, shape (2,)
        The centroid C, P = (x_bc, y_bc) [m] in B, drawn as a small circle.
    """

    outline: np.ndarray
    solids: tuple = ()
    lines: tuple = ()
    marks: tuple = ()
    centroid: np.ndarray = field(default_factory=lambda: np.zeros(2))

    def __post_init__(self):
        object.__setattr__(self, "outline", _points("outline", self.outline, 3))
        for name in ("solids", "lines", "marks"):
            shapes = tuple(_points(f"{name}[{i}]", s, 3 if name == "solids" else 2) for i, s in enumerate(getattr(self, name)))
            object.__setattr__(self, name, shapes)
        c = _points("centroid", np.reshape(np.asarray(self.centroid, dtype=float), (1, -1)))
        object.__setattr__(self, "centroid", c[0])

    @property
    def radius(self) -> float:
        """The largest distance of any drawn point from B [m]."""
        shapes = (self.outline, *self.solids, *self.lines, *self.marks, self.centroid[None])
        return float(max(np.max(np.hypot(s[:, 0], s[:, 1])) for s in shapes))


@dataclass(frozen=True)
class KernelCost:
    """What a kernel costs on a two-core machine, for choosing where a job runs.

    Attributes
    ----------
    compile_seconds : float
        Numba's compile time of the kernel [s] (once per machine).
    numpy_step_seconds : float
        Time per step of the NumPy twin that does not depend on the number of robots [s].
    numpy_robot_step_seconds : float
        Further time per step and robot of the NumPy twin [s].
    numpy_one_step_seconds : float
        Time per step of the NumPy twin for one robot, which it runs in Python floats [s].
    """

    compile_seconds: float
    numpy_step_seconds: float
    numpy_robot_step_seconds: float
    numpy_one_step_seconds: float

    def numpy_seconds(self, n_steps: int, n_robots: int) -> float:
        """Estimated wall time [s] of ``n_steps`` steps of ``n_robots`` robots on the NumPy twin."""
        if n_robots == 1:
            return n_steps * self.numpy_one_step_seconds
        return n_steps * (self.numpy_step_seconds + n_robots * self.numpy_robot_step_seconds)


def kernel_folder() -> Path:
    """Where generated code is written: ``WMRDYN_KERNEL_DIR``, else ``wmrdyn-kernels`` in Numba's cache
    folder (``NUMBA_CACHE_DIR``) or the user's cache (``XDG_CACHE_HOME``, ``~/.cache``)."""
    folder = os.environ.get("WMRDYN_KERNEL_DIR")
    if folder:
        return Path(folder)
    base = os.environ.get("NUMBA_CACHE_DIR") or os.environ.get("XDG_CACHE_HOME") or str(Path.home() / ".cache")
    return Path(base) / "wmrdyn-kernels"


_GENERATED: dict[str, object] = {}
_LIBRARY_STAMP: list[str] = []


def library_stamp() -> str:
    """A hash of every Python file of the installed wmrdyn package (computed once per process).

    Generated modules carry it, so that a changed library (an upgrade, an edit) writes and compiles new
    ones: Numba's on-disk cache checks only the file of the function it compiled, not the library
    functions that function calls (a tyre law, a wheel's rows), so a kernel cached before the change
    would otherwise go on running the old arithmetic. Numba's optimization level (``NUMBA_OPT``) enters it
    too: Numba's cache does not tell kernels of one level from another's, and a process at the default
    level must not load the kernels a process at another level compiled (the test suite's, for one)."""
    if not _LIBRARY_STAMP:
        root = Path(__file__).resolve().parents[1]
        digest = hashlib.sha256()
        if HAVE_NUMBA:
            digest.update(f"NUMBA_OPT={numba.config.OPT}\0".encode())
        for path in sorted(root.rglob("*.py")):
            digest.update(path.relative_to(root).as_posix().encode() + b"\0")
            try:
                digest.update(path.read_bytes())
            except OSError:
                digest.update(b"unreadable")
        _LIBRARY_STAMP.append(digest.hexdigest()[:16])
    return _LIBRARY_STAMP[0]


PRUNE_AFTER_SECONDS = 7 * 24 * 3600.0
"""Generated modules of other library versions untouched this long are removed (:func:`prune_kernel_folder`)."""
_PRUNED: list[bool] = []


def prune_kernel_folder(folder: Path, *, older_than: float = PRUNE_AFTER_SECONDS) -> list[str]:
    """Remove from ``folder`` the generated modules of other versions of the library (another
    :func:`library_stamp`, or none) written more than ``older_than`` seconds ago, with their Numba and
    bytecode caches, so that upgrades do not pile kernels up. Once per process (the first module this
    process writes calls it); the current version's modules are never touched, and a removed module of
    a version still in use is only written and compiled again. Returns the names removed."""
    if _PRUNED:
        return []
    _PRUNED.append(True)
    mine = f"# wmrdyn library {library_stamp()}\n"
    cutoff = time.time() - older_than
    removed = []
    try:
        candidates = sorted(folder.glob("wmrdyn_*.py"))
    except OSError:
        return removed
    for path in candidates:
        try:
            if path.stat().st_mtime > cutoff:
                continue
            with open(path, encoding="utf-8", errors="replace") as f:
                if f.readline() == mine:
                    continue
            path.unlink()
            path.with_suffix(".compiling").unlink(missing_ok=True)  # the compile lock (engine._compile.compile_once)
            for cached in (folder / "__pycache__").glob(f"{path.stem}.*"):
                cached.unlink()
            removed.append(path.stem)
        except OSError:  # another process removed it first, or the folder is read-only: leave it
            continue
    return removed


def generated_module(prefix: str, source: str):
    """The module of Python ``source`` (generated code: a kernel, or a model's arithmetic specialized to
    its layout), written once to the kernel folder as ``PREFIX_HASH.py`` and imported by that name.

    The file starts with the :func:`library_stamp`, which enters the hash: each version of the library
    has generated modules (and Numba caches) of its own.

    The folder is put on ``sys.path``, so that one generated module can import another by name, in this
    process and in the ones that load the compiled code from Numba's cache. Where the folder cannot be
    written, a private temporary folder serves (compiled, but not cached for the next process).
    """
    source = f"# wmrdyn library {library_stamp()}\n{source}"
    name = f"{prefix}_{hashlib.sha256(source.encode()).hexdigest()[:20]}"
    module = _GENERATED.get(name) or sys.modules.get(name)
    if module is not None:
        return module
    folder = kernel_folder()
    path = folder / f"{name}.py"
    try:
        folder.mkdir(parents=True, exist_ok=True)
        if not path.exists() or path.read_text() != source:
            fd, tmp = tempfile.mkstemp(dir=folder, suffix=".tmp")
            with os.fdopen(fd, "w") as f:
                f.write(source)
            os.replace(tmp, path)
            prune_kernel_folder(folder)
    except OSError:
        folder = Path(tempfile.mkdtemp(prefix="wmrdyn-kernels-"))
        path = folder / f"{name}.py"
        path.write_text(source)
    if str(folder) not in sys.path:
        sys.path.append(str(folder))
    importlib.invalidate_caches()
    module = importlib.import_module(name)
    _GENERATED[name] = module
    return module
