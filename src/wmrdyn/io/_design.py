"""The design of a sweep: a scenario plus its ``[sweep]`` table, read into the samples it runs.

A sweep file is a scenario (:mod:`wmrdyn.io.scenario`) with a ``[sweep]`` table. Its quoted keys with a
dot name scenario keys (``"robot.mass"``, ``"initial.velocity"``, one entry of a vector
``"initial.velocity[0]"``, a wheel's ``"wheels.0.radius"``); the bare keys are the settings (``design``,
``samples``, ``seed``, ``chunk_size``, ``save_every``, ``path_samples``). Each swept key takes

- a list of values: ``[8, 10, 12]``, ``[[0.1, 0.0], [0.2, 0.0]]`` for a vector key;
- a range: ``{ linspace = [start, stop, num] }`` or ``{ geomspace = [start, stop, num] }`` (start and
  stop numbers, or vectors of the key's length, entry by entry);
- in a random design only, a distribution: ``{ uniform = [low, high] }``, ``{ normal = [mean, std] }``
  (numbers, or vectors of the key's length).

``design = "grid"`` (the default) runs every combination of the values; ``design = "random"`` draws
``samples`` samples with NumPy's ``default_rng(seed)``, each key in the file's order, a list or a range
drawn from uniformly. The keys that vary per robot inside one :func:`~wmrdyn.simulate_batch`
(:data:`PER_ROBOT`: the chassis' mass, inertia and centroid, the initial pose, velocity and steering, the
constant inputs) just vary; every other key (the time grid, the method, the robot type, the wheels, the
ground...) **groups** the samples: each group is a scenario of its own, validated whole by
:func:`~wmrdyn.io.scenario.parse_scenario`, and runs in batches of its own. Such a key takes a list or a
range, not a distribution. The samples are ordered with the grouping keys varying slowest (a grid puts
them first, a random design sorts its draws by group, stably), so that a group is one run of samples.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
import math
import re
from dataclasses import dataclass
from typing import Any

import numpy as np

from .._suggest import did_you_mean
from .scenario import LARGEST, SMALLEST, ScenarioError, build_robot, parse_scenario, short

__all__ = [
    "SweepError",
    "SweepDesign",
    "Group",
    "parse_sweep",
    "PER_ROBOT",
    "SETTINGS",
    "MAX_SAMPLES",
    "MAX_GROUPS",
    "MAX_CHUNK_BYTES",
    "MAX_CHUNKS",
    "MIN_CHUNK",
    "SMALL_CHUNKS",
]

MAX_SAMPLES = 2**21
"""The most samples in one sweep (2,097,152): every sample's values are held in memory by the client and
by each worker, and the store's coordinates grow with them; a larger study runs as several sweeps."""
MAX_GROUPS = 4096
"""The most groups (distinct values of the grouping keys) in one sweep."""
DEFAULT_PATH_SAMPLES = 100
"""The chords of the path length [m] of a summary, by default."""
CHUNK_BYTES = 64 * 2**20
"""The default chunk holds about this much of samples [bytes] on a worker."""
MAX_CHUNK = 2048
"""The largest default chunk [robots]."""
MAX_CHUNK_BYTES = 512 * 2**20
"""The most samples one chunk may hold on a worker [bytes]: its robots times the samples kept per robot
times 128 bytes (a robot's saved values and the fields made of them, at one time)."""
MAX_CHUNKS = 4096
"""The most chunks in one sweep: each writes a file per result variable, its done flag and its checksum."""
MIN_CHUNK = 32
"""The fewest robots in a chunk (one block of the kernels), where a sweep has more than :data:`SMALL_CHUNKS`
chunks: smaller chunks cost a task and several small files each for little work."""
SMALL_CHUNKS = 64
"""The most chunks of fewer than :data:`MIN_CHUNK` robots in one sweep."""
_BYTES_PER_SAMPLE = 16 * 8  # a robot's saved values and the fields finish makes of them, at one time

SETTINGS = ("design", "samples", "seed", "chunk_size", "save_every", "path_samples")
"""The bare keys of ``[sweep]``."""
_RANGES = ("linspace", "geomspace")
_DISTRIBUTIONS = ("uniform", "normal")
BATCH_METHODS = ("auto", "euler", "rk4", "ros2")

# key -> (units, the name of its component dimension and the components' labels, or None for a scalar)
PER_ROBOT: dict[str, tuple[str, Any]] = {
    "robot.mass": ("kg", None),
    "robot.inertia": ("kg m^2", None),
    "robot.centroid": ("m", ("centroid_component", ("x_bc", "y_bc"))),
    "initial.pose": ("m, m, rad", ("pose_component", ("x", "y", "psi"))),
    "initial.velocity": ("m/s, m/s, rad/s", ("velocity_component", ("u", "v", "r"))),
    "initial.steering": ("rad", ("steering_component", None)),
    "input.tau": ("N, N, N m", ("tau_component", ("F_x", "F_y", "M_z"))),
    "input.wheel_torques": ("N m", ("wheel_torques_component", None)),
    "input.steering_rates": ("rad/s", ("steering_rates_component", None)),
}
"""The keys that vary per robot inside one batch: key -> (units, (component dimension, labels) or None)."""
UNITS = {"simulation.dt": "s", "simulation.duration": "s", "robot.wheel_radius": "m", "robot.half_track": "m",
         "robot.wheelbase": "m", "robot.half_length": "m", "robot.half_width": "m", "robot.radius": "m",
         "robot.wheel_mass": "kg", "robot.wheel_spin_inertia": "kg m^2", "robot.wheel_yaw_inertia": "kg m^2",
         "robot.cg_height": "m"}  # fmt: skip
_SIZES = {"robot.mass", "robot.inertia"}  # divided by: at least SMALLEST
_DEFAULTS = {"initial.pose": [0.0, 0.0, 0.0], "initial.velocity": [0.0, 0.0, 0.0], "input.tau": [0.0, 0.0, 0.0]}
_KEY = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z0-9_]+)+)(?:\[(\d+)\])?$")


class SweepError(ScenarioError):
    """A sweep that cannot run: the message names the key (or setting) and the value at fault."""


def _err(key: str, text: str) -> SweepError:
    return SweepError(f'[sweep] "{key}": {text}')


# -- the parts ---------------------------------------------------------------------------------------


@dataclass(frozen=True)
class Axis:
    """One swept key: as written, its path in the scenario, the entry of a vector, and what it takes."""

    key: str
    path: tuple
    index: int | None
    per_robot: bool
    spec: Any

    @property
    def base(self) -> str:
        """The key without its entry (``"initial.velocity"`` for ``"initial.velocity[0]"``)."""
        return ".".join(self.path)


@dataclass(frozen=True)
class Group:
    """The samples ``start:stop`` of a sweep, which share one scenario (the values of the grouping keys).

    Attributes
    ----------
    data : dict
        The scenario of these samples (the file's, with the grouping keys' values set in).
    values : dict
        The grouping keys' values: key -> value.
    start, stop : int
        The samples' range.
    n_steps : int
        The steps of ``[simulation] dt`` of its run.
    """

    data: dict
    values: dict
    start: int
    stop: int
    n_steps: int


@dataclass(frozen=True, eq=False)
class SweepDesign:
    """A validated sweep: the scenario, the swept keys and every sample's values, the groups and the chunks.

    Attributes
    ----------
    source : str
        Where it came from.
    axes : tuple of Axis
        The swept keys, in the file's order.
    values : dict
        key -> ndarray (n_samples,) or (n_samples, k): every sample's value of each swept key (a
        grouping key's as floats where they are numbers, else as strings).
    groups : tuple of Group
        The samples by the scenario they run (one group when no grouping key is swept).
    n_samples, chunk_size : int
        The samples and the robots per chunk (one ``simulate_batch`` per group a chunk holds).
    save_every : int
        0: summaries only; else full trajectories, every ``save_every``-th step and the last.
    path_samples : int
        Chords of the path length of B (0: none; with ``save_every`` the saved samples').
    design, seed : str, int
        ``"grid"`` or ``"random"``, and the random design's seed.
    canonical : str
        The design as canonical JSON (the scenario, the swept keys in order, the settings).
    digest : str
        SHA-256 of ``canonical``: a store made by another design refuses to take this one.
    """

    source: str
    axes: tuple
    values: dict
    groups: tuple
    n_samples: int
    chunk_size: int
    save_every: int
    path_samples: int
    design: str
    seed: int
    canonical: str
    digest: str

    @functools.cached_property
    def tracks(self) -> bool:
        """Whether every group's scenario has a controller that follows a path (a ``[controller]`` whose
        law has a ``tracking_error``): then the results record it."""
        return all(getattr(parse_scenario(G.data, source=self.source).controller, "tracking_error", None) is not None
                   for G in self.groups)  # fmt: skip

    @property
    def n_chunks(self) -> int:
        """The number of chunks."""
        return -(-self.n_samples // self.chunk_size)

    def chunk(self, k: int) -> tuple[int, int]:
        """(start, stop) of chunk ``k``'s samples.

        Parameters
        ----------
        k : int
            The chunk, 0 <= k < :attr:`n_chunks`.
        """
        return k * self.chunk_size, min((k + 1) * self.chunk_size, self.n_samples)

    def segments(self, start: int, stop: int) -> list[tuple[int, int, int]]:
        """The (group, start, stop) pieces of the samples ``start:stop``, one per group they touch.

        Parameters
        ----------
        start, stop : int
            A range of samples.
        """
        return [(g, max(start, G.start), min(stop, G.stop)) for g, G in enumerate(self.groups) if G.start < stop and start < G.stop]

    def sample_every(self, group: int) -> int:
        """The ``save_every`` of a group's runs: the trajectories', the path length's, or 0 (final state only).

        Parameters
        ----------
        group : int
            The group's index in :attr:`groups`.
        """
        if self.save_every:
            return self.save_every
        if self.path_samples:
            return max(1, math.ceil(self.groups[group].n_steps / self.path_samples))
        return 0

    def batch(self, group: int = 0, start: int | None = None, stop: int | None = None, **options) -> tuple[Any, dict]:
        """(model, keyword arguments) of one :func:`~wmrdyn.simulate_batch` over samples of one group.

        The sweep runs exactly these calls, chunk by chunk; over a whole group they are the single
        batch that the sweep's results equal, sample for sample.

        Parameters
        ----------
        group : int
            The group's index in :attr:`groups` (default the first).
        start, stop : int, optional
            The samples (default the group's all); they must lie in the group.
        **options
            Further ``simulate_batch`` arguments (``threads``, ``backend``, ``progress``, ...).

        Returns
        -------
        tuple
            The model (its chassis with the swept masses [kg], inertias [kg m^2] and centroids [m]) and
            the arguments: duration and dt [s], method, the initial pose [m, m, rad] and velocity
            [m/s, m/s, rad/s] and the inputs, per robot where swept, and ``save_every``.
        """
        G = self.groups[group]
        start = G.start if start is None else start
        stop = G.stop if stop is None else stop
        if not G.start <= start < stop <= G.stop:
            raise ValueError(f"start, stop: expected {G.start} <= start < stop <= {G.stop} (group {group}), got {start}, {stop}")
        n = stop - start
        scenario = parse_scenario(G.data, source=self.source)
        data = G.data
        chassis = {}
        swept = {}
        for axis in self.axes:
            if not axis.per_robot:
                continue
            column = self.values[axis.key][start:stop]
            if axis.index is None:
                swept[axis.base] = column
            else:
                whole = swept.get(axis.base)
                if whole is None:
                    given = np.asarray(_get(data, axis.path, axis.base), dtype=float)
                    whole = np.array(np.broadcast_to(given, (n,) + given.shape))
                whole[:, axis.index] = column
                swept[axis.base] = whole
        robot = data["robot"]
        if any(key.startswith("robot.") for key in swept):
            from ..model.body import RigidBody

            chassis = RigidBody(
                mass=swept.get("robot.mass", float(robot["mass"])),
                inertia=swept.get("robot.inertia", float(robot["inertia"])),
                centroid=swept.get("robot.centroid", np.asarray(robot["centroid"], dtype=float)),
            )
            model = build_robot(data, chassis=chassis)
        else:
            model = scenario.robot
        kwargs = scenario.simulation_options()
        for name in ("rtol", "atol", "save_every"):
            kwargs.pop(name, None)
        for key, column in swept.items():
            table, name = key.split(".")
            if table in ("initial", "input"):
                kwargs[name] = np.ascontiguousarray(column, dtype=float)
        kwargs["save_every"] = self.sample_every(group)
        kwargs.update(options)
        return model, kwargs


# -- reading the [sweep] table -----------------------------------------------------------------------


def _get(data, path, key):
    node = data
    for part in path:
        if isinstance(node, list):
            node = node[int(part)]
        elif isinstance(node, dict) and part in node:
            node = node[part]
        elif key in _DEFAULTS:
            return _DEFAULTS[key]
        else:
            raise _err(key, f"sets one entry of [{'.'.join(path[:-1])}] {path[-1]}, which the scenario does not give")
    return node


def _set(data: dict, axis: Axis, value) -> None:
    """Put ``value`` at the axis' key of the scenario ``data`` (in place; missing tables are made)."""
    node = data
    for i, part in enumerate(axis.path[:-1]):
        nxt = axis.path[i + 1]
        if isinstance(node, list):
            if not part.isdigit() or int(part) >= len(node):
                raise _err(axis.key, f"the scenario has {len(node)} [[{'.'.join(axis.path[:i])}]] tables, no entry {short(part)}")
            node = node[int(part)]
        elif isinstance(node, dict):
            if part not in node:
                node[part] = [] if nxt.isdigit() else {}
            node = node[part]
        else:
            raise _err(axis.key, f"[{'.'.join(axis.path[:i])}] is not a table")
    last = axis.path[-1]
    if isinstance(node, list):
        if not last.isdigit() or int(last) >= len(node):
            raise _err(axis.key, f"the scenario's list {'.'.join(axis.path[:-1])} has {len(node)} entries, no entry {short(last)}")
        last = int(last)
    elif not isinstance(node, dict):
        raise _err(axis.key, f"[{'.'.join(axis.path[:-1])}] is not a table")
    if axis.index is None:
        node[last] = value
        return
    current = node.get(last, _DEFAULTS.get(axis.base)) if isinstance(node, dict) else node[last]
    if not isinstance(current, list) or axis.index >= len(current):
        raise _err(axis.key, f"sets entry {axis.index} of {axis.base}, whose value in the scenario is {short(current)}")
    current = list(current)
    current[axis.index] = value
    node[last] = current


def _axis(key, spec) -> Axis:
    if not isinstance(key, str) or "." not in key:
        raise SweepError(f"[sweep] {short(key)}: unknown setting (expected one of {', '.join(SETTINGS)}, or a scenario key in quotes, "
                         f"e.g. \"robot.mass\"){did_you_mean(key, SETTINGS)}")  # fmt: skip
    m = _KEY.match(key)
    if m is None:
        raise _err(key, "expected a scenario key: TABLE.KEY, TABLE.KEY[i] for one entry of a vector, or wheels.I.KEY")
    path, index = tuple(m.group(1).split(".")), (None if m.group(2) is None else int(m.group(2)))
    base = ".".join(path)
    tables = ("robot", "wheels", "ground", "actuators", "initial", "input", "simulation")
    if path[0] not in tables:
        raise _err(key, f"unknown table [{path[0]}] (expected {', '.join(tables)}){did_you_mean(path[0], tables)}")
    if base == "simulation.save_every":
        raise _err(key, "cannot be swept: a sweep keeps summaries, or the trajectories of [sweep] save_every")
    return Axis(key=key, path=path, index=index, per_robot=base in PER_ROBOT, spec=spec)


def _numbers(key: str, what: str, value) -> np.ndarray:
    """A number or a list of numbers (finite, at most LARGEST in magnitude) as an array."""
    ok = isinstance(value, (int, float)) and not isinstance(value, bool)
    ok = ok or (isinstance(value, list) and value and all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value))
    if not ok:
        raise _err(key, f"{what}: expected a number or a list of numbers, got {short(value)}")
    arr = np.asarray(value, dtype=float)
    if not np.all(np.isfinite(arr)) or np.any(np.abs(arr) > LARGEST):
        raise _err(key, f"{what}: expected finite numbers of magnitude at most {LARGEST:g}, got {short(value)}")
    return arr


def _count(key: str, form: str, value) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not 1 <= value <= MAX_SAMPLES:
        raise _err(key, f"{{ {form} = [start, stop, num] }}: expected num an integer from 1 to {MAX_SAMPLES}, got {short(value)}")
    return value


def _choices(axis: Axis, random: bool):
    """The values a key takes: a list (grid, or drawn from uniformly), or ("uniform"|"normal", a, b)."""
    key, spec = axis.key, axis.spec
    if isinstance(spec, list):
        if not spec:
            raise _err(key, "expected at least one value, got an empty list")
        if len(spec) > MAX_SAMPLES:
            raise _err(key, f"expected at most {MAX_SAMPLES} values, got {len(spec)}")
        return list(spec)
    forms = ", ".join(f"{{ {f} = [...] }}" for f in _RANGES + (_DISTRIBUTIONS if random else ()))
    if not isinstance(spec, dict) or len(spec) != 1:
        raise _err(key, f"expected a list of values or one of {forms}, got {short(spec)}")
    ((form, args),) = spec.items()
    if form in _DISTRIBUTIONS:
        if not random:
            raise _err(
                key, f'{{ {form} = ... }} is a distribution, which needs design = "random" (a grid takes a list or {", ".join(_RANGES)})'
            )
        if not axis.per_robot:
            raise _err(
                key,
                f"{{ {form} = ... }}: this key groups the samples (it changes the structure or the time grid); it takes a list or a range, not a distribution",
            )
        if not isinstance(args, list) or len(args) != 2:
            raise _err(key, f"{{ {form} = [a, b] }}: expected two entries, got {short(args)}")
        a, b = (_numbers(key, f"{{ {form} }}", x) for x in args)
        if a.shape != b.shape and a.ndim and b.ndim:
            raise _err(key, f"{{ {form} = [a, b] }}: a and b have different lengths, {a.size} and {b.size}")
        if form == "uniform" and np.any(a > b):
            raise _err(key, f"{{ uniform = [low, high] }}: expected low <= high, got {short(args)}")
        if form == "normal" and np.any(b < 0):
            raise _err(key, f"{{ normal = [mean, std] }}: expected std >= 0, got {short(args[1])}")
        return (form, a, b)
    if form not in _RANGES:
        raise _err(key, f"unknown form {{ {short(form)} = ... }} (expected a list of values or one of {forms})")
    if not isinstance(args, list) or len(args) != 3:
        raise _err(key, f"{{ {form} = [start, stop, num] }}: expected three entries, got {short(args)}")
    a, b = (_numbers(key, f"{{ {form} }}", x) for x in args[:2])
    n = _count(key, form, args[2])
    if a.shape != b.shape:
        raise _err(key, f"{{ {form} }}: start and stop have different lengths, {short(args[0])} and {short(args[1])}")
    if form == "geomspace" and (np.any(a == 0) or np.any(b == 0) or np.any(np.sign(a) != np.sign(b))):
        raise _err(key, f"{{ geomspace = [start, stop, num] }}: expected start and stop nonzero and of one sign, got {short(args[:2])}")
    values = (np.linspace if form == "linspace" else np.geomspace)(a, b, n)
    return values.tolist()


def _int_setting(table: dict, name: str, default, minimum: int, maximum: int = MAX_SAMPLES):
    if name not in table:
        return default
    value = table[name]
    if isinstance(value, bool) or not isinstance(value, int) or not minimum <= value <= maximum:
        raise SweepError(f"[sweep] {name}: expected an integer from {minimum} to {maximum}, got {short(value)}")
    return value


def _per_robot_array(axis: Axis, values, shape: tuple, where: str, what: str = "sample") -> np.ndarray:
    """Values of a per-robot key as an (n, *shape) array, checked: finite, magnitude, sizes."""
    try:
        arr = np.asarray(values, dtype=float)
    except (TypeError, ValueError):
        arr = None
    if arr is None or arr.shape[1:] != shape:
        items = list(values)
        bad = next((v for v in items if np.shape(v) != shape), items[0])
        want = "a number" if not shape else f"a list of {shape[0]} numbers"
        raise _err(
            axis.key, f"expected each value {want}, got {short(np.asarray(bad).tolist() if isinstance(bad, np.ndarray) else bad)}{where}"
        )
    with np.errstate(all="ignore"):
        low = SMALLEST if axis.base in _SIZES and axis.index is None else -LARGEST
        broken = ~np.isfinite(arr) | (arr > LARGEST) | (arr < low)
    if np.any(broken):
        i = int(np.flatnonzero(broken.reshape(len(arr), -1).any(axis=1))[0])
        want = f"numbers from {SMALLEST:g} to {LARGEST:g}" if low > 0 else f"finite numbers of magnitude at most {LARGEST:g}"
        raise _err(axis.key, f"expected {want} (SI units), got {short(arr[i].tolist())} at {what} {i}{where}")
    return arr


def _canonical(data: dict, axes, settings: dict) -> str:
    scenario = {k: v for k, v in data.items() if k != "sweep"}
    return json.dumps({"format": 1, "scenario": scenario, "sweep": [[a.key, a.spec] for a in axes], "settings": settings},
                      sort_keys=True, separators=(",", ":"), default=str)  # fmt: skip


def parse_sweep(data: dict, *, source: str = "<string>") -> SweepDesign:
    """Validate a sweep file's content (a scenario plus a ``[sweep]`` table) into its design.

    Every error names the key (or setting) and the value at fault, before anything runs or is written.

    Parameters
    ----------
    data : dict
        The tables that ``tomllib`` reads: a scenario's and ``sweep``.
    source : str
        Where it came from, for the messages and the store's attributes.

    Returns
    -------
    SweepDesign
        The samples, their groups and chunks.

    Raises
    ------
    SweepError
        Naming the ``[sweep]`` key, or the scenario's ``[table] key``, and the value.
    """
    if not isinstance(data, dict):
        raise SweepError(f"expected the tables of a sweep file, got {short(data)}")
    table = data.get("sweep")
    if not isinstance(table, dict):
        raise SweepError("[sweep]: missing table" if table is None else f"[sweep]: expected a table, got {short(table)}")
    for name, value in table.items():
        if name in ("robot", "wheels", "ground", "actuators", "initial", "input", "simulation") and isinstance(value, dict):
            raise SweepError(f'[sweep] {name}: a scenario key goes in quotes, as one key: "{name}.KEY" = ... (not {name}.KEY = ...)')
    sim = data.get("simulation") if isinstance(data.get("simulation"), dict) else {}
    if "save_every" in sim:
        raise SweepError("[simulation] save_every: a sweep keeps summaries; for trajectories set [sweep] save_every")
    design = table.get("design", "grid")
    if design not in ("grid", "random"):
        raise SweepError(f"[sweep] design: expected one of 'grid', 'random', got {short(design)}")
    random = design == "random"
    if random and "samples" not in table:
        raise SweepError('[sweep] samples: missing key (design = "random" draws this many samples)')
    for name in ("samples", "seed"):
        if not random and name in table:
            raise SweepError(f'[sweep] {name}: only design = "random" takes {name} (a grid runs every combination)')
    if (
        "samples" in table
        and isinstance(table["samples"], int)
        and not isinstance(table["samples"], bool)
        and table["samples"] > MAX_SAMPLES
    ):
        raise SweepError(
            f"[sweep] samples: at most {MAX_SAMPLES} (every sample's values are held in memory; run a larger "
            f"study as several sweeps of other seeds), got {table['samples']}: e.g. samples = {MAX_SAMPLES} fits"
        )
    samples = _int_setting(table, "samples", 0, 1)
    seed = _int_setting(table, "seed", 0, 0, 2**63 - 1)
    save_every = _int_setting(table, "save_every", 0, 1, 2**53)
    path_samples = _int_setting(table, "path_samples", DEFAULT_PATH_SAMPLES, 0, 10**6)
    axes = tuple(_axis(k, v) for k, v in table.items() if k not in SETTINGS)
    if not axes:
        raise SweepError('[sweep]: no key to sweep (add e.g. "robot.mass" = [8, 10, 12])')
    seen = {}
    for axis in axes:
        for other in seen.values():
            if other.base == axis.base and (other.index is None or axis.index is None or other.index == axis.index):
                raise _err(axis.key, f'overlaps "{other.key}": sweep a vector whole or its entries, not both')
        seen[axis.key] = axis
    choices = {axis.key: _choices(axis, random) for axis in axes}
    base = {k: v for k, v in data.items() if k != "sweep"}

    # the samples: each key's index into its list of choices (or its drawn values)
    grouping = [a for a in axes if not a.per_robot]
    robots = [a for a in axes if a.per_robot]
    drawn: dict[str, Any] = {}
    if not random:
        order = grouping + robots  # the grouping keys vary slowest
        lengths = [len(choices[a.key]) for a in order]
        total = math.prod(lengths)
        if total > MAX_SAMPLES:
            shown = " x ".join(f'"{a.key}"' for a in order)
            raise SweepError(f"[sweep]: the grid of {shown} has {' x '.join(map(str, lengths))} = {total} samples, more than {MAX_SAMPLES}")
        index = dict(zip((a.key for a in order), np.unravel_index(np.arange(total), lengths)))
        n = total
    else:
        n = samples
        rng = np.random.default_rng(seed)
        index = {}
        for axis in axes:
            c = choices[axis.key]
            if isinstance(c, tuple):
                form, a, b = c
                drawn[axis.key] = (rng.uniform if form == "uniform" else rng.normal)(a, b, (n,) + a.shape)
            else:
                index[axis.key] = rng.integers(0, len(c), n)
    # the groups: the distinct combinations of the grouping keys' choices, in order of first appearance
    if grouping:
        codes = np.stack([index[a.key] for a in grouping], axis=-1)
        _, first, inverse = np.unique(codes, axis=0, return_index=True, return_inverse=True)
        rank = np.argsort(np.argsort(first))
        gid = rank[inverse.reshape(-1)]
        if len(first) > MAX_GROUPS:
            raise SweepError(
                f"[sweep]: the grouping keys ({', '.join(a.key for a in grouping)}) make {len(first)} groups, more than {MAX_GROUPS}"
            )
        perm = np.argsort(gid, kind="stable")
        if random:
            index = {k: v[perm] for k, v in index.items()}
            drawn = {k: v[perm] for k, v in drawn.items()}
        gid = gid[perm]
        bounds = np.flatnonzero(np.diff(gid)) + 1
        starts = np.concatenate([[0], bounds]).astype(int)
        stops = np.concatenate([bounds, [n]]).astype(int)
    else:
        starts, stops = np.array([0]), np.array([n])

    groups = []
    for g, (start, stop) in enumerate(zip(starts.tolist(), stops.tolist())):
        group_data = copy.deepcopy(base)
        values = {}
        for axis in grouping:
            value = choices[axis.key][int(index[axis.key][start])]
            values[axis.key] = value
            _set(group_data, axis, value)
        shown = ", ".join(f'"{k}" = {short(v)}' for k, v in values.items())
        where = f" (with {shown})" if values else ""
        for axis in robots:
            if axis.path[0] == "input" and isinstance(group_data.get("input"), dict) and "times" in group_data["input"]:
                raise _err(
                    axis.key, f"varies per robot only as a constant input, but the scenario's [input] is a table ([input] times){where}"
                )
        probe = copy.deepcopy(group_data)
        for axis in robots:  # the first sample's values, so that the scenario's own checks see them
            value = drawn[axis.key][start] if axis.key in drawn else choices[axis.key][int(index[axis.key][start])]
            _set(probe, axis, np.asarray(value).tolist())
        try:
            scenario = parse_scenario(probe, source=source)
        except ScenarioError as exc:
            named = _mentioned(exc, robots)  # the swept key the scenario's message is about, not merely the first
            head = f"[sweep] {shown}: " if values else (f'[sweep] "{named.key}" (its first sample): ' if named is not None else "")
            raise SweepError(f"{head}{exc}") from None
        if scenario.method not in BATCH_METHODS:
            where_ = f"[sweep] {shown}: " if "simulation.method" in values else ""
            raise SweepError(
                f"{where_}[simulation] method: a sweep runs simulate_batch, which takes {', '.join(map(repr, BATCH_METHODS))}, got {short(scenario.method)}"
            )
        groups.append(Group(data=group_data, values=values, start=start, stop=stop, n_steps=scenario.n_steps))
        _check_robot_keys(robots, scenario, group_data, where)
    if save_every and len({(G.data["simulation"]["duration"], G.data["simulation"]["dt"]) for G in groups}) > 1:
        raise SweepError(
            "[sweep] save_every: full trajectories need one time grid, but the sweep varies [simulation] duration or dt (keep summaries, or run one sweep per grid)"
        )

    # every sample's values, checked
    values = {}
    for axis in axes:
        c = choices[axis.key]
        if axis.key in drawn:
            raw = drawn[axis.key]
        else:
            idx = index[axis.key]
            if axis.per_robot:
                table_ = _per_robot_array(axis, c, _shape(axis, groups, base), "", what="value")
                raw = table_[idx]
            else:
                raw = _coordinate(c)[idx]
        if axis.per_robot:
            raw = _per_robot_array(axis, raw, _shape(axis, groups, base), f" (drawn from {short(axis.spec)})" if axis.key in drawn else "")
        values[axis.key] = raw
    max_k = max(
        _samples_kept(G.n_steps, save_every or (max(1, math.ceil(G.n_steps / path_samples)) if path_samples else 0)) for G in groups
    )
    chunk_size = _chunk_size(table, n, max_k, save_every)
    settings = {
        "design": design,
        "samples": samples,
        "seed": seed,
        "chunk_size": chunk_size,
        "save_every": save_every,
        "path_samples": path_samples,
    }
    canonical = _canonical(data, axes, settings)
    design_ = SweepDesign(
        source=source, axes=axes, values=values, groups=tuple(groups), n_samples=n, chunk_size=chunk_size, save_every=save_every,
        path_samples=path_samples, design=design, seed=seed, canonical=canonical, digest=hashlib.sha256(canonical.encode()).hexdigest(),
    )  # fmt: skip
    _preflight(design_)
    return design_


def _chunk_size(table: dict, n: int, kept: int, save_every: int) -> int:
    """The robots per chunk: ``[sweep] chunk_size`` checked against the limits, or the default.

    A chunk of C robots holds min(C, n) robots x ``kept`` saved samples x 128 bytes on a worker (at most
    :data:`MAX_CHUNK_BYTES`); the sweep has ceil(n / C) chunks (at most :data:`MAX_CHUNKS`, and at most
    :data:`SMALL_CHUNKS` of fewer than :data:`MIN_CHUNK` robots). The default is whole blocks of 32 robots,
    at most :data:`MAX_CHUNK` and about :data:`CHUNK_BYTES` of samples, enlarged where the sweep would
    otherwise have more than :data:`MAX_CHUNKS` chunks.
    """
    per_robot = kept * _BYTES_PER_SAMPLE
    largest = MAX_CHUNK_BYTES // per_robot  # the most robots a chunk may hold
    fewest = -(-n // MAX_CHUNKS)  # the fewest robots per chunk within MAX_CHUNKS chunks
    if n > SMALL_CHUNKS:
        fewest = max(fewest, min(MIN_CHUNK, -(-n // SMALL_CHUNKS)))
    low = min(n, -(-fewest // MIN_CHUNK) * MIN_CHUNK)  # in whole blocks, where they fit
    low = low if low <= largest else fewest
    if fewest > largest:
        what = f"save_every = {save_every}" if save_every else "path_samples"
        if largest == 0:
            raise SweepError(
                f"[sweep] {'save_every' if save_every else 'path_samples'}: one robot keeps {kept} samples "
                f"({kept * _BYTES_PER_SAMPLE / 2**20:.0f} MiB), more than a chunk may hold "
                f"({MAX_CHUNK_BYTES // 2**20} MiB); keep fewer samples per robot ({what})"
            )
        raise SweepError(
            f"[sweep] {'save_every' if save_every else 'samples'}: {n} samples of {kept} saved samples each do not fit in "
            f"{MAX_CHUNKS} chunks of at most {MAX_CHUNK_BYTES // 2**20} MiB ({kept * _BYTES_PER_SAMPLE} bytes per robot, "
            f"{largest} robots per chunk); keep fewer samples per robot ({what}) or run fewer samples, e.g. samples = "
            f"{max(1, largest * MAX_CHUNKS)} fits"
        )
    if "chunk_size" not in table:
        default = max(MIN_CHUNK, min(MAX_CHUNK, CHUNK_BYTES // per_robot) // MIN_CHUNK * MIN_CHUNK)
        return min(max(default, low), max(largest // MIN_CHUNK * MIN_CHUNK, low))
    value = table["chunk_size"]
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SweepError(f"[sweep] chunk_size: expected an integer from 1 (robots per chunk), got {short(value)}")
    fit = max(low, min(largest, MAX_CHUNK) // MIN_CHUNK * MIN_CHUNK)
    robots = min(value, n)
    if robots > largest:
        raise SweepError(
            f"[sweep] chunk_size: a chunk of {robots} robots holds about {robots * per_robot / 2**20:.0f} MiB of samples on a "
            f"worker ({kept} saved samples per robot), more than the limit of {MAX_CHUNK_BYTES // 2**20} MiB: chunk_size = {fit} fits "
            f"(at most {largest})"
        )
    chunks = -(-n // value)
    if chunks > MAX_CHUNKS:
        raise SweepError(
            f"[sweep] chunk_size: {value} cuts the {n} samples into {chunks} chunks, more than the limit of "
            f"{MAX_CHUNKS} (each writes its own files): chunk_size = {low} fits"
        )
    if value < MIN_CHUNK and chunks > SMALL_CHUNKS:
        raise SweepError(
            f"[sweep] chunk_size: {value} cuts the {n} samples into {chunks} chunks of fewer robots than a block of "
            f"the kernels ({MIN_CHUNK}), more than the limit of {SMALL_CHUNKS} such chunks (each a task and files "
            f"of its own): chunk_size = {low} fits"
        )
    return value


def _mentioned(exc, axes) -> Axis | None:
    """The first of ``axes`` whose scenario key (``[table] key``) the message names, else None."""
    text = str(exc)
    return next((a for a in axes if f"[{a.path[0]}] {a.path[-1]}" in text), None)


def _samples_kept(n_steps: int, every: int) -> int:
    if every == 0:
        return 1
    every = min(every, n_steps)
    return n_steps // every + 1 + (1 if n_steps % every else 0)


def _shape(axis: Axis, groups, base) -> tuple:
    if axis.index is not None:
        return ()
    sizes = {len(v) for G in groups for v in [_get(G.data, axis.path, axis.base)] if isinstance(v, list)}
    fixed = {
        "robot.mass": (),
        "robot.inertia": (),
        "robot.centroid": (2,),
        "initial.pose": (3,),
        "initial.velocity": (3,),
        "input.tau": (3,),
    }
    if axis.base in fixed:
        return fixed[axis.base]
    if len(sizes) != 1:
        raise _err(axis.key, "its length differs between the groups of the sweep (sweep it in one sweep per robot type)")
    return (sizes.pop(),)


def _check_robot_keys(robots, scenario, data: dict, where: str) -> None:
    """A per-robot input must be a constant: a table's rows are shared by the batch."""
    from ..engine.simulate import describe

    inputs = dict(describe(scenario.robot, batch=True).inputs)
    initial = dict(describe(scenario.robot, batch=True).initial)
    for axis in robots:
        table, name = axis.path
        if table == "input":
            if name not in inputs:
                raise _err(axis.key, f"this robot takes no {name}{where}")
            if "times" in data.get("input", {}):
                raise _err(
                    axis.key, f"varies per robot only as a constant input, but the scenario's [input] is a table ([input] times){where}"
                )
        if table == "initial" and name not in ("pose", "velocity") and name not in initial:
            raise _err(axis.key, f"this robot takes no initial {name}{where}")


def _coordinate(choices: list) -> np.ndarray:
    """A grouping key's choices as a coordinate: floats where they are all numbers, else strings."""
    if all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in choices):
        return np.asarray(choices, dtype=float)
    return np.asarray([v if isinstance(v, str) else json.dumps(v) for v in choices], dtype=object)


def _preflight(design: SweepDesign) -> None:
    """Each group's whole batch, built and asked for its initial state: the models' own checks (the
    chassis' sizes, the wheels' no-slip constraints on the initial velocities) before anything runs."""
    from ..engine.simulate import describe

    for g, G in enumerate(design.groups):
        shown = ", ".join(f'"{k}" = {short(v)}' for k, v in G.values.items())
        head = f"[sweep] {shown}: " if shown else "[sweep]: "
        try:
            model, kwargs = design.batch(g)
            dyn = describe(model, kwargs.get("coordinates"), batch=True)
            dyn.parameters()
            initial = {"pose": np.asarray(kwargs["pose"], dtype=float), "velocity": np.asarray(kwargs["velocity"], dtype=float)}
            if "steering" in kwargs:
                initial["steering"] = np.asarray(kwargs["steering"], dtype=float)
            with np.errstate(all="ignore"):
                dyn.start(initial)
        except (ValueError, TypeError, ArithmeticError) as exc:
            text = re.sub(r"\brobot (\d+)", lambda m: f"sample {G.start + int(m.group(1))}", str(exc))
            name, sep, rest = text.partition(": ")
            keys = [a.key for a in design.axes if a.per_robot and a.path[-1] == name.strip()]
            if sep and keys:
                head, text = head.rstrip(": ") + f' "{keys[0]}": ', rest
            raise SweepError(f"{head}{text}") from None
