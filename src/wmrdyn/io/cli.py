"""The ``wmrdyn`` command line: ``wmrdyn simulate``, ``wmrdyn animate``, ``wmrdyn sweep``, ``wmrdyn scenario``, ``wmrdyn inspect``, ``wmrdyn derive``, ``wmrdyn identify``, ``wmrdyn replay``.

Exit status: 0 on success; 2 on bad input (a bad scenario, log, option or output folder: one line on
stderr, no traceback, no files written); 1 when the computation itself fails (e.g. a diverging
simulation, or a file that cannot be written after the run); 128 + the signal's number when
SIGINT (130), SIGTERM (143) or SIGHUP (129) stops it, with no temporary file left behind.
Results go to stdout, messages to stderr.

``wmrdyn simulate`` refuses, before simulating, a run whose CSV would be larger than
:data:`MAX_CSV_BYTES` (1 GiB, estimated at :data:`CSV_BYTES_PER_VALUE` bytes a value):
``--save-every N`` or ``[simulation] save_every = N`` keeps every Nth sample only.
"""

from __future__ import annotations

import argparse
import contextlib
import math
import os
import signal
import sys
import tempfile
import threading
import time
import warnings
from pathlib import Path

from .. import __version__
from .._files import deferred_signal, remove_temporaries

EXIT_OK, EXIT_FAILURE, EXIT_USAGE = 0, 1, 2

MAX_CSV_BYTES = 2**30
"""The largest trajectory.csv that ``wmrdyn simulate`` writes (estimated before the run) [bytes]."""
CSV_BYTES_PER_VALUE = 24
"""The estimate of one CSV value's size [bytes]: 17 significant digits, sign, exponent and comma."""
_PNG_BYTES = 1 << 20  # room kept for the plot when checking the free space


class UsageError(Exception):
    """Bad input from the user: reported as one line, exit status 2."""


class RunError(Exception):
    """The computation failed, or its files could not be written: one line, exit status 1."""


class InternalError(Exception):
    """Something the command did not expect: one line asking for a report, exit status 1."""


class Interrupted(KeyboardInterrupt):
    """SIGINT, SIGTERM or SIGHUP, raised where the program is, so that every cleanup runs.

    Parameters
    ----------
    signum : int
        The signal's number; the command exits with status 128 + signum.
    """

    def __init__(self, signum: int):
        super().__init__(signum)
        self.signum = signum


def _one_line(text, limit: int = 300) -> str:
    text = " ".join(str(text).split())
    return text if len(text) <= limit else text[: limit - 3] + "..."


@contextlib.contextmanager
def _numerics():
    """NumPy's floating-point warnings become exceptions (FloatingPointError), other warnings are
    silenced: nothing reaches stderr but the command's own one-line messages."""
    import numpy as np

    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        warnings.simplefilter("error", RuntimeWarning)
        with np.errstate(over="raise", divide="raise", invalid="raise", under="ignore"):
            yield


# -- wmrdyn simulate ---------------------------------------------------------------------------------


def _integer_option(low: int, high: int, shown_high: str | None = None):
    """An argparse ``type``: an integer from ``low`` to ``high`` written as one (no sign games, no
    ``1e3``), else a usage error that says the range."""

    def parse(text: str) -> int:
        try:
            value = int(text)
        except ValueError:
            value = low - 1
        if not low <= value <= high or str(value) != text.strip():
            raise argparse.ArgumentTypeError(f"expected an integer from {low} to {shown_high or high}, got {text[:40]!r}")
        return value

    return parse


_save_every_option = _integer_option(1, 2**53, "2**53")


def _add_simulate(sub) -> None:
    p = sub.add_parser(
        "simulate",
        help="simulate a scenario and write trajectory.csv and trajectory.png",
        description="Simulate a scenario file (or the built-in default) and write DIR/trajectory.csv "
        "and DIR/trajectory.png, both or neither; print a summary. The output folder is created and "
        f"checked before the run; a CSV over {MAX_CSV_BYTES // 2**30} GiB is refused (use --save-every).",
    )
    p.add_argument("scenario", nargs="?", type=Path, help="scenario file (TOML); the built-in default if omitted")
    p.add_argument("--out", default=".", metavar="DIR", help="output folder, created if missing (default: the current folder)")
    p.add_argument("--save-every", type=_save_every_option, metavar="N",
                   help="keep every Nth step's sample (and the last) in the output; overrides [simulation] save_every")  # fmt: skip
    p.add_argument("--no-plot", action="store_true", help="write the CSV only")
    p.add_argument(
        "--animate", action="store_true", help="also write DIR/trajectory.gif, the robot moving (with the CSV and plot: all or none)"
    )
    _add_frame_options(p, " (with --animate)")
    p.add_argument("-q", "--quiet", action="store_true", help="print no summary")
    p.set_defaults(run=_run_simulate, parser=p)


def _add_frame_options(p, what: str = "") -> None:
    p.add_argument("--fps", type=_positive_option, metavar="N",
                   help=f"frames per second of the animation{what} (default 20; at most 50 for a GIF)")  # fmt: skip
    p.add_argument("--speed", type=_positive_option, metavar="X",
                   help=f"simulated seconds per second of the animation{what} (default 1: real time)")  # fmt: skip


# the API's argument names -> the scenario's "[table] key"
_API_FIELDS = {
    "duration": "[simulation] duration", "dt": "[simulation] dt", "save_every": "[simulation] save_every",
    "method": "[simulation] method", "rtol": "[simulation] rtol", "atol": "[simulation] atol",
    "coordinates": "[simulation] coordinates", "pose": "[initial] pose", "velocity": "[initial] velocity",
    "steering": "[initial] steering", "tau": "[input] tau", "wheel_torques": "[input] wheel_torques",
    "wheel_voltages": "[input] wheel_voltages", "duty": "[input] duty",
    "steering_rates": "[input] steering_rates", "mass": "[robot] mass", "inertia": "[robot] inertia",
    "centroid": "[robot] centroid", "model": "[robot]", "robot": "[robot]",
}  # fmt: skip


def _api_message(exc: BaseException) -> str | None:
    """An API error ``"dt: expected ..."`` (or ``"duration, dt: ..."``) in the scenario's words,
    ``"[simulation] dt: expected ..."``; None where it names no argument the scenario sets."""
    text = _one_line(exc)
    head, sep, rest = text.partition(": ")
    if not sep:
        return None
    names = [name.strip() for name in head.split(",")]
    first = [name.split()[0] if name else "" for name in names]
    if not all(name in _API_FIELDS for name in first):
        return None
    fields = ", ".join(_API_FIELDS[f] + name[len(f) :] for f, name in zip(first, names))
    return f"{fields}: {rest}"


def _prefix(scenario) -> str:
    return "" if scenario.source == "<default>" else f"{scenario.source}: "


def _csv_columns(robot, coordinates=None) -> int:
    """The number of trajectory.csv columns a run of ``robot`` writes: the base columns and the
    signals its model declares it records (:attr:`wmrdyn.engine.protocol.Dynamics.extras`)."""
    from ..engine.simulate import describe
    from ..engine.trajectory import BASE_COLUMNS

    return len(BASE_COLUMNS) + sum(size for _, size in describe(robot, coordinates, batch=False).extras)


def _saved_samples(n_steps: int, save_every: int) -> int:
    """Samples kept of a run of ``n_steps``: t = 0, every ``save_every``-th step, and the last."""
    return n_steps // save_every + 1 + (1 if n_steps % save_every else 0)


def _csv_estimate(scenario, save_every: int) -> tuple[int, int, int]:
    """(rows, columns, bytes) of the CSV a run writes."""
    rows = _saved_samples(scenario.n_steps, save_every)
    columns = _csv_columns(scenario.robot)
    return rows, columns, rows * columns * CSV_BYTES_PER_VALUE


def _size(n: float) -> str:
    for unit, scale in (("GB", 1e9), ("MB", 1e6), ("kB", 1e3)):
        if n >= scale:
            return f"{n / scale:.3g} {unit}"
    return f"{int(n)} bytes"


def _check_csv_size(scenario, save_every: int, given: str | None) -> int:
    """Refuse a CSV over MAX_CSV_BYTES, naming [simulation] dt / duration and the save_every that fits."""
    rows, columns, nbytes = _csv_estimate(scenario, save_every)
    if nbytes <= MAX_CSV_BYTES:
        return nbytes
    max_rows = MAX_CSV_BYTES // (columns * CSV_BYTES_PER_VALUE)
    fits = max(2, math.ceil(scenario.n_steps / max(max_rows - 2, 1)))
    while _csv_estimate(scenario, fits)[2] > MAX_CSV_BYTES:
        fits += 1
    what = f"with {given} {save_every} still makes" if given else "makes"
    raise UsageError(
        f"{_prefix(scenario)}[simulation] dt: duration = {scenario.duration:g} s in steps of dt = {scenario.dt:g} s "
        f"{what} {rows} samples x {columns} columns, a CSV of about {_size(nbytes)}, over the limit of "
        f"{MAX_CSV_BYTES // 2**30} GiB; keep every Nth sample with [simulation] save_every = N or --save-every N "
        f"(N >= {fits} fits), or use a larger dt or a shorter duration"
    )


class _OutputFolder:
    """``--out DIR``: created and checked before the run (the folders it made are removed again
    where the check fails)."""

    def __init__(self, text: str, names, need_bytes: int):
        if text == "":
            raise UsageError("--out '': expected a folder name (--out . for the current folder)")
        self.text, self.path, self.created = text, Path(text), []
        label = f"--out {text}"
        if os.path.lexists(self.path) and not self.path.is_dir():
            raise UsageError(f"{label}: not a folder")
        missing, p = [], self.path
        while not os.path.lexists(p) and p != p.parent:
            missing.append(p)
            p = p.parent
        try:
            for folder in reversed(missing):
                folder.mkdir()
                self.created.append(folder)
        except OSError as exc:
            self.remove_created()
            raise UsageError(f"{label}: cannot create the folder {folder} ({exc.strerror or exc})") from None
        try:
            self._check(label, names, need_bytes)
        except BaseException:
            self.remove_created()
            raise

    def _check(self, label: str, names, need_bytes: int) -> None:
        for name in names:
            target = self.path / name
            if target.is_dir():
                raise UsageError(f"{label}: {target} is a folder, so the file {name} cannot be written")
        try:  # can a file be created here? (a temporary one, gone when closed)
            with tempfile.TemporaryFile(dir=self.path):
                pass
        except OSError as exc:
            raise UsageError(f"{label}: cannot create files in this folder ({exc.strerror or exc})") from None
        try:
            st = os.statvfs(self.path)
        except (OSError, AttributeError):
            return
        free = st.f_bavail * st.f_frsize
        if free < need_bytes:
            raise UsageError(f"{label}: not enough free space: the output needs about {_size(need_bytes)}, {_size(free)} free")

    def remove_created(self) -> None:
        """Remove the folders this made, where they are still empty."""
        for folder in reversed(self.created):
            with contextlib.suppress(OSError):
                folder.rmdir()
        self.created = []


_DIVERGED_HINT = "a smaller [simulation] dt may help, or smaller values in [initial] velocity and [input]"


def _stiffness_advice(diagnosis) -> str | None:
    """The engine's advice on a stiff model (``exc.diagnosis``, see
    :func:`wmrdyn.engine.simulate.divergence_advice`) in the scenario's words."""
    from ..engine.simulate import divergence_advice

    def key(name: str) -> str:
        head, _, coefficient = name.partition(" ")  # "lateral B": the list's entry
        return f"[ground] lateral[{'BCDE'.index(coefficient)}]" if head == "lateral" and len(coefficient) == 1 else f"[ground] {name}"

    return divergence_advice(diagnosis, name=key, method=lambda m: f'[simulation] method = "{m}"', dt="[simulation] dt",
                             others="the [robot] and [ground] values, [initial] velocity and [input]")  # fmt: skip


def _simulate(scenario, save_every: int):
    """Run the scenario: its errors in the scenario's words (UsageError, RunError)."""
    from ..engine.simulate import simulate

    options = scenario.simulation_options()
    options["save_every"] = save_every
    where = _prefix(scenario)
    try:
        with _numerics():
            traj = simulate(scenario.robot, **options)
    except MemoryError as exc:
        mapped = _api_message(exc) if str(exc) else None
        rows = _saved_samples(scenario.n_steps, save_every)
        raise RunError(
            f"{where}{mapped or '[simulation] duration, dt'}: not enough memory for a run of {scenario.n_steps} steps "
            f"({rows} samples); keep fewer samples with --save-every N, or use a larger dt or a shorter duration"
        ) from None
    except (ArithmeticError, RuntimeWarning) as exc:  # FloatingPointError, OverflowError, ZeroDivisionError
        text = _one_line(exc)
        diagnosis = getattr(exc, "diagnosis", None)
        advice = _stiffness_advice(diagnosis) if diagnosis else None
        if advice and isinstance(exc, RuntimeWarning):  # an explicit method past the stable step: refused, not run
            raise UsageError(f"{where}{advice}") from None
        if advice:  # the model's stable step says whether the step or a parameter is to blame
            raise RunError(f"{where}{text.rsplit('; ', 1)[0]}; {advice}") from None
        if "diverged" not in text:
            text = f"the simulation overflowed ({text})"
        else:  # the API's own advice speaks of arguments: give the scenario's instead
            text = text.rsplit("; ", 1)[0]
        raise RunError(f"{where}{text}; {_DIVERGED_HINT}") from None
    except (ValueError, TypeError) as exc:
        if "Maximum allowed size exceeded" in str(exc):  # NumPy: an array too large to describe
            raise RunError(f"{where}[simulation] duration, dt: a run of {scenario.n_steps} steps is too large to hold; "
                           "use a larger dt or a shorter duration") from None  # fmt: skip
        raise UsageError(f"{where}{_api_message(exc) or _one_line(exc)}") from None
    return traj


def _write(traj, scenario, folder: _OutputFolder, plot: bool, clock=None) -> list[Path]:
    """trajectory.csv, trajectory.png (with ``plot``) and trajectory.gif (with a ``clock``): all or none."""
    from .._files import atomic_paths

    names = ["trajectory.csv"] + (["trajectory.png"] if plot else []) + (["trajectory.gif"] if clock is not None else [])
    paths = [folder.path / name for name in names]
    try:
        with atomic_paths(*paths) as temps:
            named = traj.labelled(scenario.robot)  # the columns and legends say the robot's wheels (wheel_torques_left)
            named.to_csv(temps[0])  # writes straight into the temporary file: no nested one
            if plot:
                from .plots import save_trajectory_plot

                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    save_trajectory_plot(named, temps[1], draw_robot=scenario.robot, reference=scenario.controller, title=_title(scenario))
            if clock is not None:
                _animate(traj, scenario, temps[-1], clock)
    except OSError as exc:
        name = Path(exc.filename).name if getattr(exc, "filename", None) else "the output"
        for written in names:
            if name.startswith(f".{written}"):
                name = written
        raise RunError(f"--out {folder.text}: cannot write {name} ({exc.strerror or _one_line(exc)}); nothing was written") from None
    except (Interrupted, KeyboardInterrupt, RunError, UsageError):
        raise
    except Exception as exc:
        raise InternalError(f"writing the output: {type(exc).__name__}: {_one_line(exc)}") from exc
    return paths


def _load(args):
    """The scenario file named on the command line, or the built-in default: its errors as UsageError."""
    from .scenario import ScenarioError, default_scenario, load_scenario

    try:
        with _numerics():
            return load_scenario(args.scenario) if args.scenario is not None else default_scenario()
    except ScenarioError as exc:
        raise UsageError(_one_line(exc, 400)) from None
    except ArithmeticError as exc:
        raise UsageError(f"{args.scenario or '<default>'}: a number in the scenario is out of range ({_one_line(exc)})") from None


def _save_every(args, scenario) -> tuple[int, str | None]:
    if args.save_every is not None:
        return args.save_every, "--save-every"
    return scenario.save_every or 1, "[simulation] save_every =" if scenario.save_every else None


_GIF_FRAME_BYTES = 40_000  # room kept per animation frame when checking the free space (a full-size frame, LZW)


def _frame_clock(args, scenario, path: Path, label: str):
    """The animation's FrameClock, refused before the run where its frames would be too many or the
    file cannot be written as asked (one line naming the option)."""
    from ..engine.animation import FrameClock, check_output

    try:
        clock = FrameClock(20.0 if args.fps is None else args.fps, 1.0 if args.speed is None else args.speed)
        check_output(path, clock.fps)
        n = clock.check(0.0, scenario.duration)
    except ValueError as exc:
        text = _one_line(exc)
        for api, option in (("path: ", f"{label}: "), ("fps, speed: ", "--fps, --speed: "), ("fps: ", "--fps: "),
                            ("use speed >=", "use --speed >="), ("or fps <=", "or --fps <="), ("use fps <=", "use --fps <=")):  # fmt: skip
            text = text.replace(api, option)
        raise UsageError(text) from None
    return clock, n


def _title(scenario) -> str:
    """What the figures call the run: the scenario file's name."""
    return "wmrdyn: default scenario" if scenario.source == "<default>" else f"wmrdyn: {Path(scenario.source).name}"


def _animate(traj, scenario, path: Path, clock):
    """Draw the animation into ``path`` (the robot's footprint from the scenario's model)."""
    from ..engine.animation import animate

    title = _title(scenario)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return animate(traj, path, model=scenario.robot, fps=clock.fps, speed=clock.speed, title=title, progress=None)


def _run_simulate(args) -> int:
    scenario = _load(args)
    save_every, given = _save_every(args, scenario)
    if not args.animate and (args.fps is not None or args.speed is not None):
        raise UsageError(
            f"{'--fps' if args.fps is not None else '--speed'}: only with --animate (wmrdyn animate writes an animation alone)"
        )
    clock, frames = _frame_clock(args, scenario, Path("trajectory.gif"), "--animate") if args.animate else (None, 0)
    names = ["trajectory.csv"] + ([] if args.no_plot else ["trajectory.png"]) + (["trajectory.gif"] if args.animate else [])
    need = _check_csv_size(scenario, save_every, given) + (0 if args.no_plot else _PNG_BYTES) + frames * _GIF_FRAME_BYTES
    folder = _OutputFolder(args.out, names, need)
    for line in scenario.warnings:
        print(f"wmrdyn simulate: warning: {_prefix(scenario)}{line}", file=sys.stderr)
    traj = _simulate(scenario, save_every)
    written = _write(traj, scenario, folder, plot=not args.no_plot, clock=clock)
    if not args.quiet:
        _print_summary(scenario, traj, written, save_every)
    return EXIT_OK


def _vector(values) -> str:
    return "[" + ", ".join(f"{float(v):g}" for v in values) + "]"


def _signal_text(signal_, unit: str) -> str:
    from ..engine.inputs import Constant, InputTable

    if isinstance(signal_, Constant):
        return f"= {_vector(signal_.value)} {unit} (constant)"
    if isinstance(signal_, InputTable):
        times = signal_.times
        return f"[{unit}] (table of {len(times)} rows, t = {times[0]:g} to {times[-1]:g} s)"
    return f"[{unit}] (a function)"


_INPUT_WORDS = {"wheel_torques": ("wheel torques", "N m", ""), "steering_rates": ("steering rates", "rad/s", " (steering held)"),
                "wheel_voltages": ("motor voltages", "V", ""), "duty": ("motor duties", "of the supply", "")}  # fmt: skip


def _input_text(scenario) -> str:
    """What the run applies, in plain words: each input the model takes (wheel torques, steering rates,
    the force tau), by the model's own list of inputs."""
    from ..engine.simulate import describe

    given = set(scenario.inputs)
    names = [name for name, _ in describe(scenario.robot, batch=False).inputs]
    computed = {c.input_name: f"from the [controller] ({type(c).__name__})" for c in (scenario.controller, scenario.drive) if c is not None}
    driven, closed = next(iter(computed.items()), (None, ""))
    if names == ["tau"]:
        if driven == "tau":
            return f"tau {closed}"
        return f"tau {_signal_text(scenario.tau, 'N, N, N m')}" if "tau" in given else "no force (tau = 0)"
    parts = []
    for name in names:
        if name == "tau":
            continue
        words, unit, held = _INPUT_WORDS.get(name, (name, "", ""))
        if name in computed:
            parts.append(f"{words} {computed[name]}")
        else:
            parts.append(f"{words} {_signal_text(getattr(scenario, name), unit)}" if name in given else f"no {words}{held}")
    if "tau" in given:
        parts.append(f"external force tau {_signal_text(scenario.tau, 'N, N, N m')}")
    return "; ".join(parts)


def _wrapped(angle: float) -> float:
    """``angle`` [rad] wrapped to (-pi, pi]."""
    w = math.remainder(angle, 2 * math.pi)
    return math.pi if w <= -math.pi else w


def _print_summary(scenario, traj, written, save_every: int = 1) -> None:
    x, y, psi = traj.pose[-1]
    dT = traj.kinetic_energy[-1] - traj.kinetic_energy[0]
    work = traj.work[-1]
    samples = len(traj)
    if scenario.method in ("rk45", "radau"):
        tolerances = "".join(f", {k} = {v:g}" for k, v in (("rtol", scenario.rtol), ("atol", scenario.atol)) if v is not None)
        kept = f", every {save_every}th kept" if save_every > 1 else ""
        run = f"{traj.t[-1]:g} s, {samples} output samples every {scenario.dt:g} s{kept} ({scenario.method}, adaptive steps{tolerances})"
    else:
        method = scenario.method
        if method == "auto":
            from ..engine.simulate import resolve_method

            ran = resolve_method(scenario.robot, scenario.dt)
            method = f"auto: {ran}" + (", the tyres being too stiff for rk4 at this step" if ran == "ros2" else "")
        run = f"{traj.t[-1]:g} s in {scenario.n_steps} steps of {scenario.dt:g} s ({method})"
        if save_every > 1:
            run += f"; {samples} samples saved (every {save_every}th step and the last)"
    wrapped = _wrapped(float(psi))
    heading = f"psi = {psi:.6f} rad" + (f" ({wrapped:.6f} rad wrapped to (-pi, pi])" if abs(wrapped - psi) > 1e-12 else "")
    basis = f" (trapezoid rule on the {samples} saved samples)" if save_every > 1 else ""
    print(f"scenario:     {scenario.source}")
    print(f"robot:        {scenario.robot!r}")
    print(f"input:        {_input_text(scenario)}")
    print(f"simulated:    {run}")
    print(f"final pose:   x = {x:.6f} m, y = {y:.6f} m, {heading}")
    print(f"final xi:     u = {traj.velocity[-1, 0]:.6f} m/s, v = {traj.velocity[-1, 1]:.6f} m/s, r = {traj.velocity[-1, 2]:.6f} rad/s")
    if "electrical_power" in traj.extra:  # DC motors: the supply's energy against T, the motors' losses and the tyres'
        import numpy as np

        e = traj.extra
        supplied = _integral(traj.t, e["electrical_power"].sum(axis=-1))
        losses = _integral(traj.t, (e["copper_losses"] + e["friction_losses"]).sum(axis=-1))
        tyres = _integral(traj.t, e["tyre_dissipation"].sum(axis=-1)) if "tyre_dissipation" in e else 0.0
        # the energy in the windings' inductance (motors with L > 0: the current a state), 1/2 L i^2
        magnetic, stored = 0.0, ""
        if "magnetic_energy" in e:
            magnetic = float((e["magnetic_energy"][-1] - e["magnetic_energy"][0]).sum())
            stored = f", magnetic energy stored = {magnetic:.9g} J"
        # the work of a constant external force tau besides the wheels (a table's is not counted here)
        f = getattr(scenario.tau, "value", None)
        external = _integral(traj.t, traj.velocity @ np.asarray(f, dtype=float)) if f is not None and np.any(f) else 0.0
        difference = dT + magnetic - supplied - external + losses + tyres
        print(f"energy:       T(end) - T(0) = {dT:.9g} J, electrical energy = {supplied:.9g} J, copper and friction losses = {losses:.9g} J, "
              f"dissipated by the tyres = {tyres:.9g} J{stored} (difference {difference:.3g} J){basis}")  # fmt: skip
        return _print_written(written)
    if "tyre_dissipation" in traj.extra:  # wheels that slip: the power put in less what the tyres dissipate
        lost = _integral(traj.t, traj.extra["tyre_dissipation"].sum(axis=-1))
        work = _integral(traj.t, traj.extra["input_power"])
        print(f"energy:       T(end) - T(0) = {dT:.9g} J, work of the wheel torques and tau = {work:.9g} J, "
              f"dissipated by the tyres = {lost:.9g} J (difference {dT - work + lost:.3g} J){basis}")  # fmt: skip
        return _print_written(written)
    if "steering_torques" in traj.extra:  # the steering actuators turn wheels that have yaw inertia: their work too
        import numpy as np

        beta_dot = scenario.robot.steering_angle_rates(traj.extra["steering"], traj.extra["steering_rates"])
        steer = _integral(traj.t, np.sum(traj.extra["steering_torques"] * beta_dot, axis=-1))
        print(f"energy:       T(end) - T(0) = {dT:.9g} J, work of the wheel torques and tau = {work:.9g} J, "
              f"of the steering = {steer:.9g} J (difference {dT - work - steer:.3g} J){basis}")  # fmt: skip
        return _print_written(written)
    print(f"energy:       T(end) - T(0) = {dT:.9g} J, work of tau = {work:.9g} J (difference {dT - work:.3g} J){basis}")
    _print_written(written)


def _integral(t, values) -> float:
    """The trapezoid rule's integral of ``values`` over the sample times ``t``."""
    import numpy as np

    values = np.asarray(values, dtype=float)
    return float(np.sum(0.5 * (values[1:] + values[:-1]) * np.diff(t)))


def _print_written(written) -> None:
    for path in written:
        print(f"wrote:        {path}")


# -- wmrdyn animate ----------------------------------------------------------------------------------


def _add_animate(sub) -> None:
    p = sub.add_parser(
        "animate",
        help="simulate a scenario and write an animation of the robot moving (GIF, or MP4 with ffmpeg)",
        description="Simulate a scenario file (or the built-in default), as wmrdyn simulate does, and write an "
        "animation of the robot moving: its footprint, its wheels at their steering and castor angles, the path "
        "traced behind it and a time stamp. Frame k shows t = k * speed / fps (and the final time where it falls "
        "between two frames); each frame lasts 1000 / fps ms. An .mp4 needs ffmpeg on the PATH. "
        "See docs/animation.md.",
    )
    p.add_argument("scenario", nargs="?", type=Path, help="scenario file (TOML); the built-in default if omitted")
    p.add_argument("--out", default="trajectory.gif", type=Path, metavar="FILE",
                   help="the animation, .gif or .mp4; its folder must exist (default: trajectory.gif)")  # fmt: skip
    _add_frame_options(p)
    p.add_argument("--save-every", type=_save_every_option, metavar="N",
                   help="keep every Nth step's sample (and the last); overrides [simulation] save_every")  # fmt: skip
    p.add_argument("-q", "--quiet", action="store_true", help="print nothing but errors")
    p.set_defaults(run=_run_animate, parser=p)


def _run_animate(args) -> int:
    scenario = _load(args)
    save_every, given = _save_every(args, scenario)
    label = f"--out {args.out}"
    clock, frames = _frame_clock(args, scenario, args.out, label)
    _check_file_path(args.out, label)
    _check_csv_size(scenario, save_every, given)  # the samples held in memory, as simulate's CSV would hold them
    for line in scenario.warnings:
        print(f"wmrdyn animate: warning: {_prefix(scenario)}{line}", file=sys.stderr)
    traj = _simulate(scenario, save_every)
    try:
        result = _animate(traj, scenario, args.out, clock)
    except OSError as exc:
        raise RunError(f"{label}: cannot write the animation ({exc.strerror or _one_line(exc)}); nothing was written") from None
    except (Interrupted, KeyboardInterrupt, RunError, UsageError):
        raise
    except Exception as exc:
        raise InternalError(f"writing the animation: {type(exc).__name__}: {_one_line(exc)}") from exc
    if not args.quiet:
        print(f"scenario:     {scenario.source}")
        print(f"robot:        {scenario.robot!r}")
        print(f"frames:       {result.n_frames}, t = {result.times[0]:g} .. {result.times[-1]:g} s at {clock.fps:g} frames/s, "
              f"speed {clock.speed:g} (rendered in {result.seconds:.2f} s)")  # fmt: skip
        print(f"wrote:        {args.out}")
    return EXIT_OK


# -- wmrdyn scenario ---------------------------------------------------------------------------------


def _add_scenario(sub) -> None:
    from .scenario import TEMPLATES

    p = sub.add_parser(
        "scenario",
        help="print a commented scenario template (one per robot type)",
        description="Print a commented TOML scenario template to start from, one per robot type: "
        "wmrdyn scenario --robot mecanum > my.toml. Each runs as printed.",
    )
    p.add_argument("--robot", choices=list(TEMPLATES), default="rigid-body", metavar="NAME",
                   help=f"the robot type: {', '.join(TEMPLATES)} (default: rigid-body)")  # fmt: skip
    p.add_argument("--list", action="store_true", help="list the templates' names and what each shows")
    p.set_defaults(run=_run_scenario, parser=p)


def _run_scenario(args) -> int:
    from .scenario import TEMPLATES, template

    if args.list:
        width = max(map(len, TEMPLATES))
        for name, what in TEMPLATES.items():
            print(f"{name:<{width}}  {what}")
        return EXIT_OK
    sys.stdout.write(template(args.robot))
    return EXIT_OK


# -- wmrdyn inspect -----------------------------------------------------------------------------------


def _add_inspect(sub) -> None:
    p = sub.add_parser(
        "inspect",
        help="print what a URDF or xacro description gives as a wheeled robot",
        description="Read a robot description (URDF, or xacro; needs wmrdyn[urdf]) as wmrdyn.from_urdf does and print "
        "what it understood: each wheel's kind, position, radius and inertias, the castors and supports, the "
        "chassis and the composite body, the robot's type, and every link or joint it did not model as the file has it.",
    )
    p.add_argument("description", help="a .urdf or .xacro file, or package://wmrdyn/data/robots/NAME")
    p.add_argument("--base-link", metavar="LINK", help="the link whose frame is B (default: the root link)")
    p.set_defaults(run=_run_inspect, parser=p)


def _run_inspect(args) -> int:
    from .urdf_robot import from_urdf

    try:
        robot = from_urdf(args.description, base_link=args.base_link)
    except ImportError as exc:
        raise RunError(str(exc)) from None
    sys.stdout.write(robot.describe())
    return EXIT_OK


# -- wmrdyn derive ------------------------------------------------------------------------------------


def _add_derive(sub) -> None:
    p = sub.add_parser(
        "derive",
        help="derive D and n(xi) symbolically (Newton-Euler, Lagrange-Euler)",
        description="Derive the equations of motion D xi_dot + n(xi) = tau with SymPy, the lecture's way, "
        "and print D and n. With --method both, also prove that the two derivations agree "
        "(exit status 1 if they do not).",
    )
    p.add_argument(
        "--method",
        choices=["newton-euler", "lagrange-euler", "both"],
        default="newton-euler",
        help="which derivation (default: newton-euler); both also compares them",
    )
    p.add_argument("--spatial", action="store_true", help="the 6-DOF rigid body in nu = (u, v, w, p, q, r)")
    p.add_argument("--steps", action="store_true", help="print every intermediate step with its lecture name")
    p.add_argument(
        "--format",
        choices=["text", "latex", "python"],
        default="text",
        help="plain text (default), a LaTeX align* block (amsmath), or a NumPy module for D and n",
    )
    p.set_defaults(run=_run_derive, parser=p)


def _run_derive(args) -> int:
    from .. import symbolic  # SymPy is loaded only for this command

    methods = {"newton-euler": symbolic.newton_euler, "lagrange-euler": symbolic.lagrange_euler}
    names = list(methods) if args.method == "both" else [args.method]
    results = [methods[name](spatial=args.spatial).simplify() for name in names]
    comment = {"text": "", "latex": "% ", "python": "# "}[args.format]

    chunks = []
    if args.format == "python":
        chunks.append('"""D and n generated by `wmrdyn derive`; batched over leading dims."""\n\nimport numpy\n')
    for eom in results:
        if args.format == "text":
            chunks.append(eom.text(steps=args.steps))
        elif args.format == "latex":
            chunks.append(f"% {eom.title}\n" + eom.latex(steps=args.steps))
        else:
            notes = "".join(f"# {line}\n" for line in eom.text(steps=True).splitlines()) if args.steps else ""
            chunks.append(notes + "\n" + eom.to_python())
    sys.stdout.write("\n".join(chunks))
    if len(results) < 2:
        return EXIT_OK
    agree = results[0].equals(results[1])
    verdict = "agree: D and n are identical (their difference expands to zero)" if agree else "DISAGREE"
    print(f"\n{comment}Newton-Euler and Lagrange-Euler {verdict}")
    if not agree:
        dD, dn = results[0].difference(results[1])
        print(f"{comment}D_NE - D_LE = {dD.tolist()}\n{comment}n_NE - n_LE = {list(dn)}")
        return EXIT_FAILURE
    return EXIT_OK


# -- wmrdyn identify ----------------------------------------------------------------------------------

_PLOT_FORMATS = (".png", ".pdf", ".svg")


def _positive_option(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0 < value < math.inf:
        raise argparse.ArgumentTypeError(f"expected a number > 0, got {text[:40]!r}")
    return value


def _nonnegative_option(text: str) -> float:
    """A number >= 0, as the API takes it (a wheel's spin inertia may be 0)."""
    try:
        value = float(text)
    except ValueError:
        value = math.nan
    if not 0 <= value < math.inf:
        raise argparse.ArgumentTypeError(f"expected a number >= 0, got {text[:40]!r}")
    return value + 0.0  # (-0 as 0)


_polyorder_option = _integer_option(2, 10)


def _add_identify(sub) -> None:
    p = sub.add_parser(
        "identify",
        help="estimate the mass, centroid and yaw inertia from a log, with their standard errors",
        description="Estimate a robot's inertial parameters (m, the centroid x_bc, y_bc, the yaw inertia about C and "
        "about B; for a wheeled robot the wheel spin inertia) from a log by least squares on D xi_dot + n(xi) = tau, "
        "with Savitzky-Golay derivatives, and print each as value +- standard error with the regressor's condition "
        "number. The log is a CSV with a header naming t, u, v, r and Fx, Fy, Mz (as wmrdyn simulate writes it), or a ROS bag "
        "(.mcap, .db3, .bag, or a rosbag2 folder: odometry, joint states; docs/logs.md), which also gives the effective "
        "wheel radius and track of a differential drive. For a robot with DC motors ([actuators]) and a CSV with the motors' "
        "currents (currents_0, ... or motor_currents_...; and voltages), it also estimates the torque constant, the "
        "friction, the resistance and the back-EMF constant.",
    )
    p.add_argument("log", type=Path, help="the log (CSV, or a ROS bag)")
    p.add_argument(
        "--plot", type=Path, metavar="FIT.png", help="write the fit (logged and fitted forces, residuals) to this PNG, PDF or SVG"
    )
    p.add_argument("--window", type=_positive_option, metavar="SECONDS",
                   help="the Savitzky-Golay window [s] (default 0.25 s, at least 2 polyorder + 1 samples)")  # fmt: skip
    p.add_argument("--polyorder", type=_polyorder_option, default=5, metavar="N", help="the Savitzky-Golay polynomial order (default 5)")
    p.add_argument("--mass", type=_positive_option, metavar="KG", help="the mass where it is known (weighed): fixed, not estimated")
    p.add_argument("--wheel-spin-inertia", type=_nonnegative_option, metavar="KG_M2",
                   help="with --scenario: each wheel's spin inertia about its axle where it is known")  # fmt: skip
    p.add_argument("--scenario", type=Path, metavar="FILE.toml",
                   help="for a wheeled robot's log: the scenario file of the robot (its wheel geometry is used, not its masses; "
                   "only [robot], [[wheels]], [ground] and [actuators] are read)")  # fmt: skip
    p.add_argument("--no-motors", action="store_true",
                   help="for a robot with DC motors: fit the logged wheel torques, not the motors' currents (no motor estimates)")  # fmt: skip
    _add_log_options(p)
    p.set_defaults(run=_run_identify, parser=p)


def _has_currents(path: Path) -> bool:
    """Whether a CSV log's header names motor currents (``currents_...`` or ``motor_currents_...``)."""
    from ..identification.logs import _read_header

    try:
        header = _read_header(path)
    except ValueError:
        return False  # (identify reads it again, and says what is wrong)
    return any(n.startswith(("currents_", "motor_currents_")) for n in header)


# -- logs: ROS bags as well as CSV (wmrdyn identify, wmrdyn replay) -------------------------------------------

_BAG_SUFFIXES = (".mcap", ".db3", ".bag")


def _add_log_options(p) -> None:
    p.add_argument("--robot", metavar="FILE", help="the robot: a scenario file (.toml) or a description (.urdf, .xacro, "
                   "package://wmrdyn/data/robots/NAME); for identify the same as --scenario, and URDF as well")  # fmt: skip
    p.add_argument("--topics", nargs="+", metavar="ROLE=TOPIC", help="a bag's topics by role: odometry, joints, command, imu "
                   "(default: the one topic of each message type)")  # fmt: skip
    p.add_argument("--frames", nargs="+", metavar="FRAME=X,Y,YAW", help="the pose of B [m, m, rad] in an odometry child frame: "
                   "the odometry is moved to B")  # fmt: skip
    p.add_argument("--wheels", nargs="+", metavar="JOINT", help="a bag's joint names, one per wheel in the robot's order")


def _pairs(option: str, items, parse):
    out = {}
    for item in items or ():
        name, sep, value = item.partition("=")
        if not sep or not name:
            raise UsageError(f"{option} {item}: expected NAME=VALUE")
        out[name] = parse(value, item)
    return out


def _frame_pose(value: str, item: str):
    try:
        pose = tuple(float(v) for v in value.split(","))
    except ValueError:
        pose = ()
    if len(pose) != 3 or not all(math.isfinite(v) for v in pose):
        raise UsageError(f"--frames {item}: expected FRAME=X,Y,YAW (three numbers: m, m, rad)")
    return pose


def _log_robot(args):
    """The robot of --robot (a scenario or a description) or --scenario; None for neither."""
    given = getattr(args, "robot", None)
    if given is not None and getattr(args, "scenario", None) is not None:
        raise UsageError("--robot and --scenario: give one")
    if given is None:
        return None if getattr(args, "scenario", None) is None else _scenario_robot(args.scenario)
    if given.endswith(".toml"):
        return _scenario_robot(Path(given))
    from .urdf_robot import from_urdf

    try:
        return from_urdf(given)
    except ImportError as exc:
        raise RunError(str(exc)) from None
    except (ValueError, TypeError, OSError) as exc:
        raise UsageError(f"--robot {given}: {_one_line(exc, 400)}") from None


def _is_bag(path: Path) -> bool:
    return path.suffix.lower() in _BAG_SUFFIXES or path.is_dir()


def _read_bag_log(path: Path, args, robot):
    from .log import Log

    try:
        with _numerics():
            return Log.from_bag(path, topics=_pairs("--topics", args.topics, lambda v, i: v),
                                frames=_pairs("--frames", args.frames, _frame_pose) or None, robot=robot, wheels=args.wheels)  # fmt: skip
    except ImportError as exc:
        raise RunError(_one_line(exc)) from None
    except (ValueError, TypeError) as exc:
        text = _one_line(exc, 600)
        for api, option in (("topics={", "--topics {"), ("frames=", "--frames"), ("wheels=[joint names]", "--wheels JOINT ...")):
            text = text.replace(api, option)
        raise UsageError(text) from None


def _check_plot_path(path: Path) -> None:
    label = f"--plot {path}"
    if path.suffix.lower() not in _PLOT_FORMATS:
        raise UsageError(f"{label}: expected a file ending in {', '.join(_PLOT_FORMATS)}")
    _check_file_path(path, label)


def _check_file_path(path: Path, label: str) -> None:
    """A file to write: not a folder, in a folder that exists and takes new files."""
    if path.is_dir():
        raise UsageError(f"{label}: is a folder")
    folder = path.parent
    if not folder.is_dir():
        raise UsageError(f"{label}: the folder {folder} does not exist")
    try:
        with tempfile.TemporaryFile(dir=folder):
            pass
    except OSError as exc:
        raise UsageError(f"{label}: cannot create files in {folder} ({exc.strerror or exc})") from None


def _scenario_robot(path: Path):
    """The robot of a scenario file and nothing else: identification needs its [robot], [[wheels]] and
    [ground], not its [simulation], [initial] or [input] (which need not be there)."""
    import numpy as np

    from .scenario import ScenarioError, _robot, read_toml

    try:
        with _numerics():
            data = read_toml(path)
            try:
                return _robot(data)
            except ScenarioError as exc:
                raise ScenarioError(f"{path}: {exc}") from None
            except np.linalg.LinAlgError:  # (a ValueError) D + H^T I_w H, numerically singular
                raise ScenarioError(
                    f"{path}: [robot]: the robot's inertia matrix cannot be inverted (singular to machine precision)"
                ) from None
            except ValueError as exc:  # a model's own validation names its field
                raise ScenarioError(f"{path}: [robot] {exc}") from None
    except ScenarioError as exc:
        raise UsageError(_one_line(exc, 400)) from None
    except ArithmeticError as exc:
        raise UsageError(f"{path}: a number in the scenario is out of range ({_one_line(exc)})") from None


def _run_identify(args) -> int:
    from ..identification import IdentificationWarning, identify

    if args.plot is not None:
        _check_plot_path(args.plot)
    if not args.log.exists():
        raise UsageError(f"{args.log}: no such file")
    if not args.log.is_file() and not _is_bag(args.log):
        raise UsageError(f"{args.log}: not a file")
    from ..identification.regressor import is_body

    robot = _log_robot(args)
    robot = None if is_body(robot) else robot  # a rigid body's scenario: the rigid body's equations
    log = _read_bag_log(args.log, args, robot) if _is_bag(args.log) else args.log
    motors = False if args.no_motors else None
    import numpy as np

    try:
        if not _is_bag(args.log) and not args.no_motors and getattr(robot, "actuators", None) and _has_currents(args.log):
            from .log import Log

            log = Log.from_csv(args.log)  # the motors' currents and voltages, which identify's own CSV reader does not take
        with _numerics(), warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always", IdentificationWarning)
            result = identify(log, window=args.window, polyorder=args.polyorder, robot=robot, mass=args.mass,
                              wheel_spin_inertia=args.wheel_spin_inertia, motors=motors)  # fmt: skip
    except np.linalg.LinAlgError as exc:  # (a ValueError, but not the user's)
        raise RunError(f"{args.log}: the least-squares solve failed ({_one_line(exc)})") from None
    except (ValueError, TypeError) as exc:  # the API names its argument: give the option instead
        text = _one_line(exc, 600)
        for name, option in (("window", "--window"), ("mass", "--mass"), ("polyorder", "--polyorder"),
                             ("wheel_spin_inertia", "--wheel-spin-inertia"), ("motors", "--no-motors")):  # fmt: skip
            if text.startswith(f"{name}: "):
                text = f"{option} {text[len(name) + 2 :]}"
        if text.startswith("robot: "):
            text = f"{'--scenario ' + str(args.scenario) if args.scenario is not None else '--robot ' + str(args.robot)}: {text}"
        for api, option in (("give robot=", "give --scenario FILE.toml"), ("give mass=", "give --mass"),
                            ("or wheel_spin_inertia=", "or --wheel-spin-inertia"), ("check mass=", "check --mass"),
                            ("give wheel_spin_inertia=", "give --wheel-spin-inertia"), ("without robot=", "without --scenario"),
                            (", window = ", ", --window "), ("both mass= (weighed) and wheel_spin_inertia=",
                             "both --mass (weighed) and --wheel-spin-inertia"), ("mass= (weighed)", "--mass (weighed)")):  # fmt: skip
            text = text.replace(api, option)
        raise UsageError(text) from None
    except (ArithmeticError, RuntimeWarning) as exc:
        raise RunError(f"{args.log}: the least-squares solve failed ({_one_line(exc)})") from None
    for w in caught:
        if issubclass(w.category, IdentificationWarning):
            print(f"wmrdyn identify: warning: {_one_line(w.message)}", file=sys.stderr)
    print(result.summary())
    if args.plot is not None:
        from .plots import save_identification_plot

        try:
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                save_identification_plot(result, args.plot)
        except OSError as exc:
            raise RunError(f"--plot {args.plot}: cannot write the plot ({exc.strerror or _one_line(exc)}); nothing was written") from None
        print(f"wrote: {args.plot}")
    return EXIT_OK


# -- wmrdyn replay ------------------------------------------------------------------------------------


def _add_replay(sub) -> None:
    p = sub.add_parser(
        "replay",
        help="drive the model with a log's inputs from its logged states, and report the drift",
        description="Replay a log (a ROS bag: rosbag2 with sqlite3 or MCAP storage, or ROS 1; or a CSV) through the "
        "model of --robot, open loop under the logged wheel torques (or voltages, for a robot with motors), or with "
        "--inputs command under the logged commands through the velocity controller of a [controller] table, started "
        "from the logged state at the start of each window of 1 s, 5 s and the whole run; print the position, "
        "heading and velocity errors (docs/logs.md), and with --out write the overlay and the table.",
    )
    p.add_argument("log", type=Path, help="the log: a bag (.mcap, .db3, .bag, or a rosbag2 folder) or a CSV")
    p.add_argument("--out", type=Path, metavar="DIR", help="write replay.png (the overlay) and drift.csv (the table) into DIR")
    p.add_argument(
        "--horizons",
        type=_positive_option,
        nargs="+",
        metavar="SECONDS",
        help="the horizons [s] (default 1 5; the whole run is always added)",
    )
    p.add_argument("--inputs", choices=("tau", "wheel_torques", "wheel_voltages", "command"),
                   help="what drives the model (default: the logged input the robot takes, open loop; with --controller, "
                   "command): command replays the logged commands (cmd_vel) through a velocity controller")  # fmt: skip
    p.add_argument("--controller", type=Path, metavar="FILE.toml",
                   help="with --inputs command: a scenario file whose [controller] table (type = \"velocity-pid\", its gains) "
                   "is the robot's velocity controller, designed on its [robot] (default: the --robot file)")  # fmt: skip
    _add_log_options(p)
    p.set_defaults(run=_run_replay, parser=p)


def _replay_controller(args):
    """The velocity controller of --controller (or the --robot file): its [controller] table on its [robot] (that of
    the --robot file where it has none)."""
    from .scenario import ScenarioError, _controller, read_toml

    path = args.controller
    if path is None and args.robot.endswith(".toml"):
        path = Path(args.robot)
    if path is None:
        raise UsageError("--inputs command: the velocity controller comes from a [controller] table: give --controller FILE.toml")
    try:
        with _numerics():
            data = read_toml(path)
            if "controller" not in data:
                raise ScenarioError(f'{path}: no [controller] table: --inputs command replays the logged commands through the '
                                    'velocity controller: add [controller] type = "velocity-pid" with its gains kp, ki, kd')  # fmt: skip
            if "robot" not in data and args.robot.endswith(".toml"):  # the controller designed on the --robot file's robot
                data = {**{k: v for k, v in read_toml(Path(args.robot)).items() if k in ("robot", "wheels", "ground", "actuators")}, **data}
            try:
                return _controller(data)[0]  # (a pure pursuit's speed PI is not a velocity controller)
            except ScenarioError as exc:
                raise ScenarioError(f"{path}: {exc}") from None
    except ScenarioError as exc:
        raise UsageError(_one_line(exc, 400)) from None
    except ArithmeticError as exc:
        raise UsageError(f"{path}: a number in the scenario is out of range ({_one_line(exc)})") from None


def _run_replay(args) -> int:
    if args.robot is None:
        raise UsageError("--robot FILE is needed: the model to replay (a scenario .toml or a .urdf)")
    if not args.log.exists():
        raise UsageError(f"{args.log}: no such file")
    if args.controller is not None and args.inputs not in (None, "command"):
        raise UsageError(f"--controller: given with --inputs {args.inputs}, which drives the model open loop; give --inputs command")
    robot = _log_robot(args)
    inputs = "command" if args.controller is not None else args.inputs
    controller = _replay_controller(args) if inputs == "command" else None
    # made and checked before the replay, as for simulate: a folder that cannot take the files fails first
    folder = None if args.out is None else _OutputFolder(str(args.out), _REPLAY_FILES, _PNG_BYTES + (1 << 16))
    from .log import Log
    from .replay import DEFAULT_HORIZONS, replay

    try:
        log = _read_bag_log(args.log, args, robot) if _is_bag(args.log) else Log.from_csv(args.log)
        horizons = tuple(args.horizons) + (None,) if args.horizons else DEFAULT_HORIZONS
        with _numerics():
            result = replay(log, robot, inputs=inputs, controller=controller, horizons=horizons)
    except (ValueError, TypeError) as exc:
        text = _one_line(exc, 600)
        for api, option in (("inputs='command'", "--inputs command"), ("controller=wmrdyn.control.VelocityPID(model, kp=..., ki=..., kd=...)",
                            "--controller FILE.toml"), ("inputs=", "--inputs "), ("controller: ", "--controller: ")):  # fmt: skip
            text = text.replace(api, option)
        raise UsageError(text) from None
    except (ArithmeticError, FloatingPointError) as exc:
        raise RunError(f"{args.log}: the replay failed ({_one_line(exc)})") from None
    print(result.summary())
    if folder is not None:
        from .._files import atomic_paths

        written = [folder.path / name for name in _REPLAY_FILES]
        try:
            with atomic_paths(*written) as temps:  # both files or neither
                with warnings.catch_warnings():
                    warnings.simplefilter("ignore")
                    result.plot(temps[0])
                result.to_csv(temps[1])
        except OSError as exc:
            raise RunError(f"--out {args.out}: cannot write ({exc.strerror or _one_line(exc)}); nothing was written") from None
        except ImportError as exc:
            raise RunError(_one_line(exc)) from None
        print("wrote: " + ", ".join(map(str, written)))
    return EXIT_OK


_REPLAY_FILES = ("replay.png", "drift.csv")  # what wmrdyn replay --out writes


# -- wmrdyn sweep ------------------------------------------------------------------------------------


_workers_option = _integer_option(1, 1024)


def _add_sweep(sub) -> None:
    p = sub.add_parser(
        "sweep",
        help="run a scenario over a design of parameters into a Zarr store, on a Dask cluster",
        description="Run a sweep file (a scenario plus a [sweep] table, see docs/sweeps.md) chunk by chunk on a "
        "Dask cluster into the Zarr store RESULTS.zarr; run again with the same file, it checks the chunks "
        "already done against their checksums, skips the sound ones and recomputes the damaged ones. Open the "
        "results with xarray.open_zarr. 'wmrdyn sweep --verify RESULTS.zarr' checks a store without running "
        "anything (exit status 0 if it is sound, 1 if chunks are damaged, 2 if it cannot be repaired).",
    )
    p.add_argument("sweep", type=Path, nargs="?", help="sweep file (TOML); with --verify, optional: the store must hold its results")
    p.add_argument("--out", metavar="RESULTS.zarr", help="the Zarr store (made, or resumed)")
    p.add_argument("--verify", metavar="RESULTS.zarr", help="check this store's stored bytes against their checksums and run nothing")
    where = p.add_mutually_exclusive_group()
    where.add_argument("--scheduler", metavar="ADDRESS", help="a running Dask scheduler (tcp://host:8786) instead of a local cluster")
    where.add_argument("--workers", type=_workers_option, metavar="N",
                       help="worker processes of the local cluster, one thread each (default: the number of CPUs)")  # fmt: skip
    p.add_argument("-q", "--quiet", action="store_true", help="no progress bar, no summary")
    p.set_defaults(run=_run_sweep, parser=p)


def _run_sweep(args) -> int:
    from .sweep import SweepError, load_sweep, sweep

    if args.verify is not None:
        return _verify_sweep(args)
    if args.sweep is None or args.out is None:
        args.parser.error("the following arguments are required: " + ", ".join(
            name for name, value in (("sweep", args.sweep), ("--out", args.out)) if value is None))  # fmt: skip
    try:
        with _numerics():
            design = load_sweep(args.sweep)
    except SweepError as exc:
        raise UsageError(_one_line(exc, 500)) from None
    if args.out == "":
        raise UsageError("--out '': expected a store name, e.g. --out results.zarr")
    try:
        run = sweep(design, args.out, scheduler=args.scheduler, workers=args.workers, progress=not args.quiet)
    except SweepError as exc:
        raise UsageError(_one_line(exc, 500)) from None
    except RuntimeError as exc:
        raise RunError(f"{args.sweep}: {_one_line(exc, 500)}; the chunks done are kept in {args.out}") from None
    if run.repaired:  # on stderr, even with -q: the store was damaged
        print(f"wmrdyn sweep: repaired: recomputed {_chunk_list(run.repaired)} of {args.out}, whose stored files were damaged "
              f"({_damage(run.damage)})", file=sys.stderr)  # fmt: skip
    if not args.quiet:
        ran = run.n_chunks - run.skipped
        skipped = f", {run.skipped} skipped (already in the store)" if run.skipped else ""
        print(f"sweep:    {args.sweep}: {run.n_samples} samples in {run.n_chunks} chunks of {design.chunk_size}")
        print(f"ran:      {ran} chunks{skipped}")
        print(f"wrote:    {args.out} (xarray.open_zarr)")
    return EXIT_OK


def _chunk_list(chunks) -> str:
    chunks = list(chunks)
    shown = ", ".join(map(str, chunks[:20])) + (f" and {len(chunks) - 20} more" if len(chunks) > 20 else "")
    return f"chunk{'s' if len(chunks) > 1 else ''} {shown}"


def _damage(damage: dict) -> str:
    items = list(damage.items())
    text = "; ".join(f"chunk {k}: {why}" for k, why in items[:5])
    return text + (f"; {len(items) - 5} more" if len(items) > 5 else "")


def _verify_sweep(args) -> int:
    """``wmrdyn sweep --verify STORE [SWEEP]``: the store checked from its stored bytes; nothing runs."""
    from .sweep import SweepError, verify_store

    for name, value in (("--out", args.out), ("--scheduler", args.scheduler), ("--workers", args.workers)):
        if value is not None:
            raise UsageError(f"{name}: --verify checks a store and runs nothing; give {name} to the sweep command instead")
    try:
        with _numerics():
            state = verify_store(args.verify, args.sweep)
    except SweepError as exc:
        raise UsageError(_one_line(exc, 500)) from None
    attrs = state.attrs
    title = str(attrs.get("title", "wmrdyn sweep")).removeprefix("wmrdyn ")
    n_chunks = len(state.done)
    source = args.sweep or title.removeprefix("sweep of ")
    if state.damaged:
        raise RunError(
            f"--verify {args.verify}: {len(state.damaged)} of the chunks marked done {'is' if len(state.damaged) == 1 else 'are'} "
            f"damaged ({_damage(state.damaged)}); running the sweep again (wmrdyn sweep {source} --out {args.verify}) "
            f"recomputes {'it' if len(state.damaged) == 1 else 'them'}"
        )
    done = int(state.done.sum())
    how = ("their files equal their checksums" if state.checked
           else "decoded and finite (a store of an earlier wmrdyn: no checksums)")  # fmt: skip
    rest = f"; the sweep command runs the other {n_chunks - done}" if done < n_chunks else ""
    print(f"store:    {args.verify}: {title}, {n_chunks} chunks of {attrs.get('chunk_size')}")
    print(f"chunks:   {done} of {n_chunks} done, {how}{rest}")
    print(f"checked:  metadata, coordinates and {state.bytes_read / 1e6:.3g} MB of chunk files in {state.seconds:.3g} s: sound")
    return EXIT_OK


# -- entry point -------------------------------------------------------------------------------------

COMMANDS = [_add_simulate, _add_animate, _add_sweep, _add_scenario, _add_inspect, _add_derive, _add_identify, _add_replay]
_SIGNALS = ("SIGINT", "SIGTERM", "SIGHUP")


class _Parser(argparse.ArgumentParser):
    """argparse's parser, whose errors suggest the nearest name for a misspelled command, option or choice
    (its subcommands' parsers are of this class too)."""

    def error(self, message):
        super().error(message + _suggestion(self, message))


def _suggestion(parser, message: str) -> str:
    """``"; did you mean NAME?"`` for argparse's ``invalid choice: 'NAME'`` (among the parser's choices: its
    commands, a --robot's templates) and ``unrecognized arguments: --NAME`` (among its options)."""
    import re

    from .._suggest import did_you_mean

    choice = re.search(r"invalid choice: '?([^'\s]+)'?", message)
    if choice:
        names = [str(c) for action in parser._actions if action.choices for c in action.choices]
        return did_you_mean(choice.group(1), names)
    unknown = re.match(r"unrecognized arguments: (-\S+)", message)
    if unknown:
        return did_you_mean(unknown.group(1).split("=")[0], [o for o in parser._option_string_actions if o.startswith("--")])
    return ""


def build_parser() -> argparse.ArgumentParser:
    """The ``wmrdyn`` argument parser, with its subcommands."""
    parser = _Parser(
        prog="wmrdyn",
        description="Dynamics of wheeled mobile robots: D xi_dot + n(xi) = tau, eta_dot = J(psi) xi.",
    )
    parser.add_argument("--version", action="version", version=f"wmrdyn {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for add in COMMANDS:
        add(sub)
    return parser


def _in_compiler() -> bool:
    """Whether this thread is inside Numba's compiler (compiling a function, or loading one from the disk
    cache), where an exception raised by a signal handler would unwind through LLVM's half-built objects:
    their finalizers then free memory twice, and the process crashes at exit ("double free detected")."""
    lock = sys.modules.get("numba.core.compiler_lock")
    try:
        return lock is not None and bool(lock.global_compiler_lock.is_locked())
    except Exception:  # private Numba API: where it changes, signals raise as everywhere else
        return False


def _end_now(name: str, signum: int) -> None:
    """End the process at once, for a signal inside Numba's compiler: report it, remove the temporary
    files of the blocks being written, and exit with 128 + ``signum`` without unwinding (``os._exit``)."""
    with contextlib.suppress(Exception):
        print(f"{name}: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
    with contextlib.suppress(Exception):
        remove_temporaries()
    for stream in (sys.stdout, sys.stderr):
        with contextlib.suppress(Exception):
            stream.flush()
    os._exit(128 + int(signum))


@contextlib.contextmanager
def _signals_raise(name: str = "wmrdyn"):
    """While the command runs, SIGINT, SIGTERM and SIGHUP raise :class:`Interrupted`: the cleanup
    of the files being written runs, whichever comes. A second signal while that exception unwinds is
    ignored, so the cleanup finishes. Signals the caller ignores (``nohup``) stay ignored; the
    previous handlers come back at the end. A signal that lands in a finalizer (a ``__del__``, a weakref
    callback: Python reports an exception raised there as "ignored" and goes on) is delivered again once
    the finalizer has returned, so it is never lost.

    A signal that comes while Numba compiles a kernel (or loads one from its disk cache) in this thread
    ends the process at once, with the same report (``name: interrupted (SIGTERM)``), the same status and
    no temporary file left (:func:`_end_now`): an exception must not unwind through the compiler's
    native objects, and waiting for the compile to finish would take seconds."""
    state = {"active": True, "raised": False, "in_hook": False, "missed": False}
    handled = threading.Event()  # set by every run of the handler (the sender of a signal again waits for it)

    def handler(signum, frame):
        handled.set()
        if not state["active"] or state["raised"] or deferred_signal(signum):  # deferred: raised again at a block's end
            return
        if _in_compiler():
            _end_now(name, signum)
        if state["in_hook"]:  # it came back while the hook below still runs: the sender sends it once more
            state["missed"] = True
            return
        state["raised"] = True
        raise Interrupted(signum)

    def send_again(signum):
        # from a thread, until the handler has run outside the hook (where its exception propagates): the
        # handler runs in the main thread at its next bytecode, which may still be inside the hook
        while state["active"]:
            handled.clear()
            state["missed"] = False
            signal.raise_signal(signum)
            handled.wait()
            if not state["missed"]:
                return
            time.sleep(0.01)

    previous_hook = sys.unraisablehook

    def unraisable(info):
        if isinstance(info.exc_value, Interrupted) and state["active"]:
            state["in_hook"] = True
            state["raised"] = False
            threading.Thread(target=send_again, args=(info.exc_value.signum,), daemon=True).start()
            state["in_hook"] = False  # no bytecode between here and the return runs a handler
            return
        previous_hook(info)

    previous = {}
    if threading.current_thread() is threading.main_thread():
        for signal_name in _SIGNALS:
            number = getattr(signal, signal_name, None)
            if number is None or signal.getsignal(number) is signal.SIG_IGN:
                continue
            try:
                previous[number] = signal.signal(number, handler)
            except (ValueError, OSError):  # pragma: no cover - not settable here
                pass
    sys.unraisablehook = unraisable
    try:
        yield
    finally:
        state["active"] = False
        sys.unraisablehook = previous_hook
        for number, old in previous.items():
            signal.signal(number, signal.SIG_DFL if old is None else old)


def _parse(parser, argv):
    """Parse ``argv``; an unknown option of a subcommand is reported with that subcommand's usage."""
    args, extra = parser.parse_known_args(argv)
    if extra:
        sub = getattr(args, "parser", None)
        tokens = list(sys.argv[1:] if argv is None else argv)
        after = tokens.index(args.command) + 1 if args.command in tokens else 0
        if sub is not None and all(t in tokens[after:] for t in extra):
            sub.error(f"unrecognized arguments: {' '.join(extra)}")
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    return args


def _command_name(argv) -> str:
    """``"wmrdyn COMMAND"`` from the raw arguments (the first that is not an option), else ``"wmrdyn"``."""
    tokens = sys.argv[1:] if argv is None else list(argv)
    first = next((str(t) for t in tokens if not str(t).startswith("-")), None)
    return f"wmrdyn {first}" if first in _COMMAND_NAMES else "wmrdyn"


_COMMAND_NAMES = ("simulate", "animate", "sweep", "scenario", "inspect", "derive", "identify", "replay")


def main(argv=None) -> int:
    """Run the command line; returns the exit status.

    Parameters
    ----------
    argv : list of str, optional
        The arguments (default: ``sys.argv[1:]``).

    Raises
    ------
    SystemExit
        For ``--help`` and ``--version`` (status 0) and for bad options (status 2), which argparse
        reports with the usage of the command at fault.
    """
    name = _command_name(argv)  # for a signal that comes before the arguments are parsed
    try:
        with _signals_raise(name):  # first: the imports that follow (NumPy, Numba, the models) take seconds
            parser = build_parser()
            args = _parse(parser, argv)  # --help, --version and usage errors raise SystemExit, as argparse does
            if getattr(args, "run", None) is None:
                parser.print_help(sys.stderr)
                return EXIT_USAGE
            name = f"wmrdyn {args.command}"
            try:
                return args.run(args)
            except UsageError as exc:
                print(f"{name}: error: {_one_line(exc, 600)}", file=sys.stderr)
                return EXIT_USAGE
            except RunError as exc:
                print(f"{name}: failed: {_one_line(exc, 600)}", file=sys.stderr)
                return EXIT_FAILURE
            except InternalError as exc:
                print(f"{name}: internal error: {_one_line(exc)} (please report)", file=sys.stderr)
                return EXIT_FAILURE
            except (ValueError, TypeError) as exc:
                print(f"{name}: error: {_one_line(exc, 600)}", file=sys.stderr)
                return EXIT_USAGE
            except (FloatingPointError, RuntimeError) as exc:
                print(f"{name}: failed: {_one_line(exc, 600)}", file=sys.stderr)
                return EXIT_FAILURE
            except OSError as exc:
                print(f"{name}: error: {_one_line(exc, 600)}", file=sys.stderr)
                return EXIT_FAILURE
            except MemoryError:
                print(f"{name}: failed: out of memory", file=sys.stderr)
                return EXIT_FAILURE
            except Exception as exc:  # the last guard: never a traceback
                print(f"{name}: internal error: {type(exc).__name__}: {_one_line(exc)} (please report)", file=sys.stderr)
                return EXIT_FAILURE
    except KeyboardInterrupt as exc:
        signum = getattr(exc, "signum", signal.SIGINT)
        with contextlib.suppress(Exception):
            print(f"{name}: interrupted ({signal.Signals(signum).name})", file=sys.stderr)
        return 128 + int(signum)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
