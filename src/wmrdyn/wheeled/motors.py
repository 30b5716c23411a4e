"""DC motors and gearboxes between the user's input and a driven wheel (``actuators=``).

A :class:`DCMotor` is a small immutable parameter object (batched: array parameters describe one robot
per entry). It drives a wheel through a gear of ratio N (motor turns per wheel turn) and efficiency eta.
With omega the wheel's spin rate [rad/s] and omega_m = N omega the motor's:

    V   = clip(V_cmd, -V_s, V_s)           (input "voltage": V_cmd [V];  input "duty": V_cmd = d V_s)
    i   = clip((V - k_e omega_m) / R, -i_max, i_max)                        the winding current [A]
    tau_f = b omega_m + tau_c omega_m / sqrt(omega_m^2 + omega_eps^2)       friction at the motor shaft [N m]
    w   = eta N (k_t i - tau_f)                                             the torque at the wheel [N m]

and the rotor's inertia J_r adds N^2 J_r to the wheel's spin inertia.

With an inductance L > 0 the winding current i is a state of the robot (one per motor) instead:

    i*    = clip((V - k_e omega_m) / R, -i_max, i_max)           the current of the L = 0 motor [A]
    di/dt = (R / L) (i* - i)                                   [A/s]

which is L di/dt = V - R i - k_e omega_m where the current limit does not bind. The limit is the driver's:
it lowers the voltage at the winding to R i_max + k_e omega_m (or -R i_max + k_e omega_m), so that the
current settles at +-i_max and never passes it (the rate is a first-order lag towards a target within
+-i_max). The torque is w = eta N (k_t i - tau_f) of that state. As L -> 0 the lag's time constant L / R
goes to 0 and the current is the L = 0 motor's, so that model is this one's limit.

Power, per motor: the supply puts in P_el = V i [W]; the winding turns R i^2 (the copper losses) into
heat; the rest, k_e i omega_m, is converted, of which w omega reaches the wheel and
P_f = k_e i omega_m - w omega = (k_e - eta k_t) i omega_m + eta tau_f omega_m is lost to friction and to the
gear (0 for an ideal motor, k_t = k_e and eta = 1, without friction). So P_el = R i^2 + P_f + w omega at
every instant, and the robot's energy balance reads

    int P_el dt + int tau . xi dt = Delta T + int (R i^2 + P_f) dt + int (tyre dissipation) dt.

With L > 0 the winding stores the magnetic energy E_L = 1/2 L i^2 [J] too: P_el = R i^2 + P_f + w omega +
d E_L / dt, and Delta E_L joins Delta T on the right. (Where the current limit binds, at either L, the
supply's V i also holds what the driver drops, (V - R i - k_e omega_m) i with L = 0, and the balance is
short by it.)

The motor's arithmetic, :func:`motor_torque` (L = 0) and :func:`current_torque` and :func:`current_rate`
(L > 0), is plain scalar code that the kernels compile and NumPy runs on arrays
(:mod:`wmrdyn.engine.protocol`), branch-free; its parameters are :data:`MOTOR_PARAMETERS` entries of a
robot's P per driven wheel (:meth:`DCMotor.parameters`), and with L > 0 one more per driven wheel after
all of them, L (:func:`inductances`).
"""

from __future__ import annotations

from dataclasses import dataclass, fields

import numpy as np

from .. import _validate as check
from ..engine.protocol import register_jitable

__all__ = [
    "DCMotor",
    "MOTOR_PARAMETERS",
    "motor_torque",
    "current_torque",
    "current_rate",
    "motor_stable_rates",
    "rk4_stable_step",
    "INPUTS",
]

MOTOR_PARAMETERS = 11
"""Entries of P per motor: the input's gain, V_s, i_max, k_t, k_e, R, N, eta, b, tau_c, omega_eps."""

INPUTS = {"voltage": "wheel_voltages", "duty": "duty"}
"""A motor's ``input`` -> the name of the robot's input vector (one entry per driven wheel)."""

_NO_LIMIT = np.finfo(np.float64).max  # the current limit of a motor without one (the clip's bound)


@register_jitable(inline="always")
def motor_torque(P, b, command, omega):
    """(w [N m] at the wheel, i [A], V [V] applied) of the motor whose parameters start at P[b], under the
    user's ``command`` (volts or duty, see the module) at the wheel's spin rate ``omega`` [rad/s]."""
    wm = P[b + 6] * omega  # omega_m = N omega
    vs = P[b + 1]
    V = np.minimum(np.maximum(P[b] * command, -vs), vs)
    imax = P[b + 2]
    i = np.minimum(np.maximum((V - P[b + 4] * wm) / P[b + 5], -imax), imax)  # (V - k_e omega_m) / R, clipped
    eps = P[b + 10]
    tf = P[b + 8] * wm + P[b + 9] * wm / np.sqrt(wm * wm + eps * eps)  # viscous + smooth Coulomb
    return P[b + 7] * P[b + 6] * (P[b + 3] * i - tf), i, V


@register_jitable(inline="always")
def current_torque(P, b, current, omega):
    """w [N m] at the wheel of the motor (L > 0) whose parameters start at P[b], carrying the winding current
    ``current`` [A] (its state) at the wheel's spin rate ``omega`` [rad/s]: eta N (k_t i - tau_f)."""
    wm = P[b + 6] * omega
    eps = P[b + 10]
    tf = P[b + 8] * wm + P[b + 9] * wm / np.sqrt(wm * wm + eps * eps)  # viscous + smooth Coulomb
    return P[b + 7] * P[b + 6] * (P[b + 3] * current - tf)


@register_jitable(inline="always")
def current_rate(P, b, inductance, command, omega, current):
    """di/dt [A/s] of the winding current ``current`` [A] of the motor whose parameters start at P[b] and
    whose inductance is ``inductance`` [H] > 0, under the user's ``command`` (volts or duty) at the wheel's
    spin rate ``omega`` [rad/s]: (R / L) (i* - i), i* the L = 0 motor's current (see the module)."""
    wm = P[b + 6] * omega
    vs = P[b + 1]
    V = np.minimum(np.maximum(P[b] * command, -vs), vs)
    imax = P[b + 2]
    target = np.minimum(np.maximum((V - P[b + 4] * wm) / P[b + 5], -imax), imax)  # (V - k_e omega_m) / R, clipped
    return P[b + 5] / inductance * (target - current)


def _field(name, value, kind):
    if kind == "size":
        return check.bounded_size(name, value)
    arr = check.bounded(name, value)
    if np.any(arr < 0):
        raise ValueError(f"{name}: expected a value >= 0, got {check._show(arr)}")
    return arr


def _inductance(value) -> np.ndarray:
    """L [H]: 0, or every entry from SMALLEST to LARGEST (then R / L is a finite rate)."""
    arr = _field("inductance", value, "nonnegative")
    if np.any(arr > 0) and (np.any(arr < check.SMALLEST) or np.any(arr > check.LARGEST)):
        raise ValueError(
            f"inductance: expected 0 (the current follows the voltage at once) or values from {check.SMALLEST:g} to {check.LARGEST:g} H "
            f"(the current a state, for every robot of a batch), got {check._show(arr)}"
        )
    return arr


@dataclass(frozen=True, init=False, eq=False, repr=False)
class DCMotor:
    """A DC motor and its gearbox, driving one wheel (see the module for the equations).

    Parameters
    ----------
    torque_constant : float or array_like
        k_t [N m/A] from 1e-12 to 1e12: the motor's torque per unit current.
    resistance : float or array_like
        R [ohm] from 1e-12 to 1e12: the winding's resistance.
    voltage_limit : float or array_like
        V_s [V] from 1e-12 to 1e12: the supply; a commanded voltage is clipped to [-V_s, V_s], and a duty
        d in [-1, 1] gives V = d V_s.
    back_emf_constant : float or array_like, optional
        k_e [V s/rad] from 1e-12 to 1e12 (default: k_t, as for an ideal motor in SI units).
    inductance : float or array_like
        L [H]: 0 (the default: the current follows the voltage at once) or from 1e-12 to 1e12 (the current
        is a state of the robot, see the module). The motors of a robot, and of a batch, are all L = 0 or
        all L > 0.
    gear_ratio : float
        N from 1e-12 to 1e12: motor turns per wheel turn (default 1). One value for all robots.
    efficiency : float or array_like
        eta in (0, 1]: the gear's efficiency (default 1), w = eta N (k_t i - tau_f).
    rotor_inertia : float
        J_r [kg m^2] >= 0 about the motor shaft (default 0); N^2 J_r adds to the wheel's spin inertia.
        One value for all robots.
    viscous_friction : float or array_like
        b [N m s/rad] >= 0 at the motor shaft (default 0).
    coulomb_friction : float or array_like
        tau_c [N m] >= 0 at the motor shaft (default 0), smoothed below ``friction_speed``.
    friction_speed : float or array_like
        omega_eps [rad/s] from 1e-12 to 1e12 at the motor shaft (default 1): the Coulomb friction is
        tau_c omega_m / sqrt(omega_m^2 + omega_eps^2), which reaches 71 % of tau_c at omega_eps.
    current_limit : float, array_like or None
        i_max [A] from 1e-12 to 1e12: the driver caps |i| (None, the default: no cap).
    input : {"voltage", "duty"}
        What the robot's input is: ``wheel_voltages`` [V] (default) or ``duty`` in [-1, 1] of the supply.
        All the motors of a robot take the same kind.

    Attributes
    ----------
    stall_torque : ndarray
        eta N k_t min(V_s / R, i_max) [N m]: the torque at the wheel at rest under the full supply.
    no_load_speed : ndarray
        V_s / (k_e N) [rad/s]: the wheel's speed under the full supply without load or friction.
    stall_current : ndarray
        min(V_s / R, i_max) [A].
    electrical_time_constant : ndarray
        L / R [s] (0 for L = 0): the lag of the current behind the voltage.
    """

    torque_constant: np.ndarray
    resistance: np.ndarray
    voltage_limit: np.ndarray
    back_emf_constant: np.ndarray
    inductance: np.ndarray
    gear_ratio: float
    efficiency: np.ndarray
    rotor_inertia: float
    viscous_friction: np.ndarray
    coulomb_friction: np.ndarray
    friction_speed: np.ndarray
    current_limit: np.ndarray | None
    input: str

    def __init__(self, torque_constant, resistance, voltage_limit, *, back_emf_constant=None, inductance=0.0, gear_ratio=1.0,
                 efficiency=1.0, rotor_inertia=0.0, viscous_friction=0.0, coulomb_friction=0.0, friction_speed=1.0,
                 current_limit=None, input="voltage"):  # fmt: skip
        set_ = object.__setattr__
        kt = _field("torque_constant", torque_constant, "size")
        values = {
            "torque_constant": kt,
            "resistance": _field("resistance", resistance, "size"),
            "voltage_limit": _field("voltage_limit", voltage_limit, "size"),
            "back_emf_constant": kt if back_emf_constant is None else _field("back_emf_constant", back_emf_constant, "size"),
            "efficiency": _field("efficiency", efficiency, "size"),
            "viscous_friction": _field("viscous_friction", viscous_friction, "nonnegative"),
            "coulomb_friction": _field("coulomb_friction", coulomb_friction, "nonnegative"),
            "friction_speed": _field("friction_speed", friction_speed, "size"),
            "inductance": _inductance(inductance),
        }
        if np.any(values["efficiency"] > 1):
            raise ValueError(f"efficiency: expected a value in (0, 1], got {check._show(values['efficiency'])}")
        limit = None if current_limit is None else _field("current_limit", current_limit, "size")
        scalars = {}
        for name, value, kind in (
            ("gear_ratio", gear_ratio, "size"),
            ("rotor_inertia", rotor_inertia, "nonnegative"),
        ):
            arr = _field(name, value, kind)
            if arr.ndim:
                raise ValueError(
                    f"{name}: expected one number (it enters the robot's mass matrix, the same for every robot), got shape {arr.shape}"
                )
            scalars[name] = float(arr)
        if input not in INPUTS:
            raise ValueError(f"input: expected 'voltage' or 'duty', got {check._show(input)}")
        arrays = list(values.values()) + ([] if limit is None else [limit])
        try:
            np.broadcast_shapes(*(a.shape for a in arrays))
        except ValueError:
            shapes = ", ".join(
                f"{n} {a.shape}" for n, a in list(values.items()) + ([("current_limit", limit)] if limit is not None else [])
            )
            raise ValueError(f"DCMotor: the parameters' batch shapes do not broadcast: {shapes}") from None
        for name, value in values.items():
            set_(self, name, check.frozen(value))
        set_(self, "current_limit", None if limit is None else check.frozen(limit))
        for name, value in scalars.items():
            set_(self, name, value)
        set_(self, "input", input)

    @classmethod
    def from_datasheet(
        cls, voltage, stall_torque, no_load_speed, *, stall_current=None, output=False, gear_ratio=1.0, efficiency=1.0, **options
    ) -> "DCMotor":
        """The motor of a datasheet's torque-speed line at its rated voltage (no friction and L = 0 unless
        ``options`` give them).

        stall torque tau_s = k_t V / R and no-load speed omega_nl = V / k_e. With the stall current
        i_s: R = V / i_s, k_t = tau_s / i_s; without it k_t = k_e (an ideal motor) and R = k_t V / tau_s.

        Parameters
        ----------
        voltage : float or array_like
            The rated voltage [V], which becomes ``voltage_limit`` unless ``options`` give one.
        stall_torque : float or array_like
            tau_s [N m] at that voltage: at the motor shaft, or at the gear's output with ``output=True``.
        no_load_speed : float or array_like
            omega_nl [rad/s] at that voltage, at the shaft or at the output likewise.
        stall_current : float, array_like or None
            i_s [A] at that voltage (None: the ideal motor, k_t = k_e).
        output : bool
            Whether ``stall_torque`` and ``no_load_speed`` are measured at the gear's output (a gearmotor's or
            a servo's datasheet): then tau_s / (eta N) and N omega_nl are the motor's own.
        gear_ratio, efficiency : float or array_like
            N and eta, as for :class:`DCMotor`.
        **options
            The other keywords of :class:`DCMotor` (``current_limit``, ``rotor_inertia``, friction,
            ``inductance``, ``input``, ``voltage_limit``).
        """
        V = _field("voltage", voltage, "size")
        tau = _field("stall_torque", stall_torque, "size")
        omega = _field("no_load_speed", no_load_speed, "size")
        if not isinstance(output, (bool, np.bool_)):
            raise TypeError(f"output: expected True or False, got {check._show(output)}")
        N = _field("gear_ratio", gear_ratio, "size")
        eta = _field("efficiency", efficiency, "size")
        if output:
            tau, omega = tau / (eta * N), omega * N
        ke = V / omega
        if stall_current is None:
            kt = ke
            R = kt * V / tau
        else:
            i_s = _field("stall_current", stall_current, "size")
            R, kt = V / i_s, tau / i_s
        options.setdefault("voltage_limit", V)
        return cls(kt, R, back_emf_constant=ke, gear_ratio=gear_ratio, efficiency=efficiency, **options)

    # -- what follows from the parameters -------------------------------------------------------------

    @property
    def batch_shape(self) -> tuple[int, ...]:
        """The broadcast shape of the parameters (``()`` for one motor)."""
        return np.broadcast_shapes(self.parameters().shape[:-1], self.inductance.shape)

    @property
    def input_name(self) -> str:
        """The name of the robot's input that this motor takes (``wheel_voltages`` or ``duty``)."""
        return INPUTS[self.input]

    @property
    def stall_current(self) -> np.ndarray:
        return np.minimum(self.voltage_limit / self.resistance, _NO_LIMIT if self.current_limit is None else self.current_limit)

    @property
    def stall_torque(self) -> np.ndarray:
        return self.efficiency * self.gear_ratio * self.torque_constant * self.stall_current

    @property
    def no_load_speed(self) -> np.ndarray:
        return self.voltage_limit / (self.back_emf_constant * self.gear_ratio)

    @property
    def inductive(self) -> bool:
        """Whether the motor has an inductance L > 0 (its current a state of the robot)."""
        return bool(np.all(self.inductance > 0))

    @property
    def electrical_time_constant(self) -> np.ndarray:
        return self.inductance / self.resistance

    @property
    def friction_damping(self) -> np.ndarray:
        """The largest d w / d omega of the friction alone, in magnitude [N m s/rad] at the wheel:
        eta N^2 (b + tau_c / omega_eps) (for the stable step with L > 0, where the back EMF acts through the current)."""
        N = self.gear_ratio
        return self.efficiency * N * N * (self.viscous_friction + self.coulomb_friction / self.friction_speed)

    @property
    def reflected_inertia(self) -> float:
        """N^2 J_r [kg m^2]: the rotor's inertia seen at the wheel."""
        return self.gear_ratio**2 * self.rotor_inertia

    @property
    def damping(self) -> np.ndarray:
        """The largest d w / d omega in magnitude [N m s/rad] at the wheel: eta N^2 (k_t k_e / R + b + tau_c / omega_eps),
        the back EMF's and the friction's damping of the wheel's spin (for the stable step)."""
        N = self.gear_ratio
        return (
            self.efficiency
            * N
            * N
            * (
                self.torque_constant * self.back_emf_constant / self.resistance
                + self.viscous_friction
                + self.coulomb_friction / self.friction_speed
            )
        )

    def parameters(self) -> np.ndarray:
        """The motor's entries of P, shape (..., :data:`MOTOR_PARAMETERS`) (see :func:`motor_torque`)."""
        gain = self.voltage_limit if self.input == "duty" else np.ones(())
        limit = _NO_LIMIT if self.current_limit is None else self.current_limit
        cols = np.broadcast_arrays(gain, self.voltage_limit, limit, self.torque_constant, self.back_emf_constant, self.resistance,
                                   self.gear_ratio, self.efficiency, self.viscous_friction, self.coulomb_friction, self.friction_speed)  # fmt: skip
        return check.frozen(np.stack([np.asarray(c, dtype=float) for c in cols], axis=-1))

    def evaluate(self, command, wheel_rate):
        """(w [N m] at the wheel, i [A], V [V] applied) under ``command`` (volts or duty) at the wheel's spin
        rate ``wheel_rate`` [rad/s]; arrays broadcast against each other and the motor's batch shape. With
        L > 0 this is the steady state of the current at that rate (the L = 0 motor's law)."""
        c = check.finite("command", command)
        omega = check.finite("wheel_rate", wheel_rate)
        P = self.parameters()
        return tuple(np.asarray(x, dtype=float) for x in motor_torque(tuple(P[..., j] for j in range(MOTOR_PARAMETERS)), 0, c, omega))

    def __repr__(self) -> str:
        def show(value):
            if isinstance(value, np.ndarray):
                return repr(value.item()) if value.ndim == 0 else repr(value.tolist())
            return repr(value)

        parts = []
        for f in fields(self):
            value = getattr(self, f.name)
            default = _DEFAULTS.get(f.name, ...)
            if f.name == "back_emf_constant":
                default = self.torque_constant
            if default is not ... and (value is default or (value is not None and default is not None and not isinstance(value, str)
                                                            and np.array_equal(value, default))):  # fmt: skip
                continue
            parts.append(f"{f.name}={show(value)}")
        return f"DCMotor({', '.join(parts)})"


_DEFAULTS = {"inductance": np.zeros(()), "gear_ratio": 1.0, "efficiency": 1.0, "rotor_inertia": 0.0, "viscous_friction": 0.0,
             "coulomb_friction": 0.0, "friction_speed": 1.0, "current_limit": None, "input": "voltage"}  # fmt: skip


def check_actuators(robot, actuators) -> tuple | None:
    """``actuators`` as one :class:`DCMotor` per driven wheel (None: none), or a TypeError / ValueError
    naming it."""
    if actuators is None:
        return None
    n = robot.n_inputs
    motors = check.one_each("actuators", actuators, DCMotor, n, "driven wheel")
    if n == 0:
        raise ValueError("actuators: the robot has no driven wheel to put a motor on")
    kinds = {m.input for m in motors}
    if len(kinds) > 1:
        raise ValueError(f"actuators: every motor of a robot takes the same input ('voltage' or 'duty'), got {sorted(kinds)}")
    inductive = [m.inductive for m in motors]
    if any(inductive) and not all(inductive):
        shown = [m.inductance.tolist() for m in motors]
        raise ValueError(f"actuators: the motors of a robot are all L = 0 or all L > 0 (the current a state of each or of none), "
                         f"got inductance {shown} H")  # fmt: skip
    chassis = tuple(robot.body.batch_shape)
    for j, m in enumerate(motors):
        shape = m.batch_shape
        if shape and shape != chassis:
            label = "actuators" if isinstance(actuators, DCMotor) else f"actuators[{j}]"
            raise ValueError(f"{label}: a batch of motors must match the chassis' batch shape {chassis}, got {shape}")
    return motors


def motor_parameters(motors, N: int) -> np.ndarray:
    """The motors' entries of P, shape (N, n_motors * :data:`MOTOR_PARAMETERS`)."""
    blocks = [np.broadcast_to(m.parameters().reshape(-1, MOTOR_PARAMETERS), (N, MOTOR_PARAMETERS)) for m in motors]
    return np.concatenate(blocks, axis=-1) if blocks else np.zeros((N, 0))


def motor_kind(motors) -> int:
    """The motors' entry of a robot's layout Z: 0 without motors, 1 with L = 0, 2 with L > 0 (a current state each)."""
    if motors is None:
        return 0
    return 2 if motors[0].inductive else 1


def inductances(motors, N: int) -> np.ndarray:
    """L [H] of each motor, shape (N, n_motors): the entries of P after the motors' blocks where L > 0."""
    return np.stack([np.broadcast_to(np.asarray(m.inductance, dtype=float).reshape(-1), (N,)) for m in motors], axis=-1)


def initial_currents(motors, values, N) -> np.ndarray:
    """The motors' initial currents [A] (``motor_currents``, default 0), shape (n,) or (N, n), each within its
    current limit (a ValueError naming the value otherwise)."""
    i0 = np.asarray(values.get("motor_currents", np.zeros(len(motors))), dtype=float)
    limit = np.stack([np.broadcast_to(np.asarray(np.inf if m.current_limit is None else m.current_limit, dtype=float).reshape(-1), (N,))
                      for m in motors], axis=-1)  # fmt: skip
    if np.any(np.abs(i0) > limit):
        shown = limit[0].tolist() if np.all(limit == limit[0]) else limit.tolist()
        raise ValueError(f"motor_currents: expected initial currents within the motors' current limits {shown} A, got {i0.tolist()}")
    return i0


def motor_records(motors, P_motors: np.ndarray, commands: np.ndarray, omega: np.ndarray, currents=None) -> dict:
    """What a trajectory records of its motors (NumPy, after the run), each of shape (N, K, n_motors):
    ``motor_voltages`` [V], ``motor_currents`` [A], ``motor_torques`` [N m] at the wheel, ``electrical_power``
    V i [W], ``copper_losses`` R i^2 [W] and ``friction_losses`` [W] (friction and gear, see the module),
    from the commands and the driven wheels' spin rates at the samples (both (N or 1, K, n_motors)) and
    the motors' P (N, n_motors * MOTOR_PARAMETERS). With L > 0 ``currents`` are the current states at the
    samples (N, K, n_motors), and ``magnetic_energy`` 1/2 L i^2 [J] is recorded too."""
    n = len(motors)
    Nr, K = omega.shape[:2]
    names = MOTOR_EXTRAS + (("magnetic_energy",) if currents is not None else ())
    out = {name: np.empty((Nr, K, n)) for name in names}
    commands = np.broadcast_to(commands, (Nr, K, n))
    if currents is not None:
        L = inductances(motors, Nr)  # (N, n)
    for j in range(n):
        Pj = P_motors[:, MOTOR_PARAMETERS * j : MOTOR_PARAMETERS * (j + 1)]
        P = tuple(Pj[:, q : q + 1] for q in range(MOTOR_PARAMETERS))  # (N or 1, 1): broadcast over the samples
        w, i, V = motor_torque(P, 0, commands[:, :, j], omega[:, :, j])
        if currents is not None:  # the current is the state: the torque is its, V the supply's clip as above
            i = currents[:, :, j]
            w = current_torque(P, 0, i, omega[:, :, j])
            out["magnetic_energy"][:, :, j] = 0.5 * L[:, j : j + 1] * i * i
        out["motor_voltages"][:, :, j] = V
        out["motor_currents"][:, :, j] = i
        out["motor_torques"][:, :, j] = w
        out["electrical_power"][:, :, j] = V * i
        out["copper_losses"][:, :, j] = P[5] * i * i
        # (k_e - eta k_t) i omega_m + eta tau_f omega_m, from its parts (not as the difference)
        wm = P[6] * omega[:, :, j]
        tf = P[8] * wm + P[9] * wm / np.sqrt(wm * wm + P[10] * P[10])
        out["friction_losses"][:, :, j] = (P[4] - P[7] * P[3]) * i * wm + P[7] * tf * wm
    return out


MOTOR_EXTRAS = ("motor_voltages", "motor_currents", "motor_torques", "electrical_power", "copper_losses", "friction_losses")
"""The signals a robot with motors records in ``extra``, one value per motor each."""


def motor_extras(motors) -> tuple:
    """:data:`MOTOR_EXTRAS`, and ``magnetic_energy`` with L > 0."""
    return MOTOR_EXTRAS + (("magnetic_energy",) if motor_kind(motors) == 2 else ())


def motor_stable_rates(motors, N: int) -> np.ndarray:
    """d w_j / d omega_j bounds per motor, shape (N, n_motors) [N m s/rad] (:attr:`DCMotor.damping`)."""
    return np.stack([np.broadcast_to(np.asarray(m.damping, dtype=float).reshape(-1), (N,)) for m in motors], axis=-1)


def rk4_stable_step(eigenvalues) -> float:
    """The longest step h [s] at which RK4 is stable on a linear mode of each of ``eigenvalues`` lambda
    [1/s]: h lambda within |R(z)| <= 1, R(z) = 1 + z + z^2/2 + z^3/6 + z^4/24, along lambda's ray
    (2.785 / |lambda| on the negative real axis, 2.828 / |lambda| on the imaginary axis). Eigenvalues at 0,
    in the right half-plane (a mode that grows of itself) or not finite set no bound; inf where none does."""
    lam = np.unique(np.ravel(np.asarray(eigenvalues, dtype=complex)))  # a batch of equal robots: one ray each
    size = np.abs(lam)
    keep = np.isfinite(size) & (size > 0) & (lam.real <= 1e-12 * size)
    if not np.any(keep):
        return float("inf")
    d = lam[keep] / size[keep]  # the rays' directions

    def stable(r):  # |R(r d)| <= 1 for each ray, r (rays,)
        z = r * d
        return np.abs(1 + z * (1 + z * (0.5 + z * (1 / 6 + z / 24)))) <= 1 + 1e-13

    # the first r on a grid past which R leaves the unit disc, then bisection to the boundary
    # (RK4's region lies within |z| < 3.5)
    grid = np.linspace(0.0, 3.5, 351)[1:]
    ok = np.stack([stable(np.full(d.shape, r)) for r in grid])  # (grid, rays)
    first = np.argmin(ok, axis=0)  # the first unstable point on each ray
    lo = np.where(first > 0, grid[np.maximum(first - 1, 0)], 0.0)
    hi = grid[first]
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        good = stable(mid)
        lo, hi = np.where(good, mid, lo), np.where(good, hi, mid)
    return float(np.min(lo / size[keep]))


def inductive_stable_step(M: np.ndarray, HS: np.ndarray, motors, N: int) -> float:
    """The longest RK4 step [s] on the electromechanical modes of N robots on ideal rolling with motors of
    L > 0 (:func:`rk4_stable_step`), for the robot of the batch with the shortest step: the eigenvalues of
    the linear system in (z, i), M z_dot = (H S)^T (eta N k_t i - c z-part), L di/dt = -R i - k_e N (H S) z,

        A = [[-M^-1 (H S)^T C (H S),  M^-1 (H S)^T diag(eta N k_t)],
             [-diag(k_e N / L) (H S), -diag(R / L)]]

    with M (N, k, k) the reduced mass matrix, HS (n_motors, k) the driven wheels' rows (H S)_j and
    C = diag(c_j) the friction's damping at the wheels (:attr:`DCMotor.friction_damping`). Without
    friction and at L << the mechanical time constant, the electrical mode -R / L sets it: 2.785 L / R."""
    k = HS.shape[1]
    n = len(motors)

    def per_robot(values):
        return np.stack([np.broadcast_to(np.asarray(v, dtype=float).reshape(-1), (N,)) for v in values], axis=-1)  # (N, n)

    c = per_robot([m.friction_damping for m in motors])
    gain = per_robot([m.efficiency * m.gear_ratio * m.torque_constant for m in motors])
    emf = per_robot([m.back_emf_constant * m.gear_ratio / m.inductance for m in motors])
    rate = per_robot([m.resistance / m.inductance for m in motors])
    Mi = np.linalg.inv(np.broadcast_to(M, (N, k, k)))
    A = np.zeros((N, k + n, k + n))
    A[:, :k, :k] = -Mi @ np.einsum("ja,nj,jb->nab", HS, c, HS)
    A[:, :k, k:] = Mi @ (HS.T[None] * gain[:, None, :])
    A[:, k:, :k] = -emf[:, :, None] * HS[None]
    A[:, k:, k:] = -rate[:, :, None] * np.eye(n)
    with np.errstate(all="ignore"):
        return rk4_stable_step(np.linalg.eigvals(A))
