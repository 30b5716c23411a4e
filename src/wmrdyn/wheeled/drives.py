"""Drive presets: wheeled robots built from the parameters people know.

Each preset is a :class:`~wmrdyn.wheeled.robot.WheeledRobot` whose wheels it lays out. Each takes the chassis
``RigidBody`` (its own mass [kg], yaw inertia about its own centroid [kg m^2] and centroid [m] in B)
and the wheel parameters ``wheel_mass`` [kg] (at each wheel centre), ``wheel_spin_inertia`` [kg m^2]
(about the axle) and ``wheel_yaw_inertia`` [kg m^2] (about the vertical diameter), all defaulting to 0.
A :class:`DifferentialDrive` also takes castors (``castor=(x, y)`` or a list of pivots in B), which carry
the part of the weight that its axle cannot: a centroid off the axle then goes on a tyre law.
Nothing here is a per-robot formula: the dynamics all come from the general mechanism of the robot.
"""

from __future__ import annotations

import numpy as np

from .. import _validate as check
from ..model.body import RigidBody
from .robot import WheeledRobot
from .slip_dynamics import GRAVITY
from .steering import AckermannSteering
from .wheels import CastorWheel, FixedWheel, SteerableWheel, SwedishWheel, _nonnegative, _positive

__all__ = ["DifferentialDrive", "Mecanum", "Omni3", "CarLike", "SkidSteer"]


def _wheel_options(wheel_mass, wheel_spin_inertia, wheel_yaw_inertia) -> dict:
    return dict(
        mass=_nonnegative("wheel_mass", wheel_mass),
        spin_inertia=_nonnegative("wheel_spin_inertia", wheel_spin_inertia),
        yaw_inertia=_nonnegative("wheel_yaw_inertia", wheel_yaw_inertia),
    )


_WHEEL_FIELDS = {"radius": "wheel_radius", "mass": "wheel_mass", "spin_inertia": "wheel_spin_inertia", "yaw_inertia": "wheel_yaw_inertia"}


class _Preset(WheeledRobot):
    _params: tuple[str, ...] = ()
    _optional: tuple[str, ...] = ()  # keywords shown (and passed on by ideal_rolling) where not None

    def __repr__(self) -> str:
        args = ", ".join(f"{name}={getattr(self, name)!r}" for name in self._params)
        args += "".join(f", {name}={getattr(self, name)!r}" for name in self._optional if getattr(self, name) is not None)
        return f"{type(self).__name__}(chassis={self.chassis!r}, {args}{self._ground_repr()})"

    def _keep(self, **values) -> None:
        for name, value in values.items():
            object.__setattr__(self, name, value)

    def ideal_rolling(self) -> WheeledRobot:
        """The same preset with the same arguments and no ground (see :meth:`WheeledRobot.ideal_rolling`)."""
        if self.ground is None:
            return self
        positional = [getattr(self, name) for name in self._params[:-3]]
        wheel = {name: getattr(self, name) for name in self._params[-3:] + self._optional}
        servo = {"servo": self.servo} if self.servo is not None else {}
        return type(self)(self.chassis, *positional, **wheel, gravity=self.gravity, actuators=self.actuators, **servo)


class DifferentialDrive(_Preset):
    """Two coaxial driven wheels, B at the centre of their axle, x_B forward; type (2, 0).

    Wheels (and wheel torques) ordered [left, right]: left at (0, +half_track), right at
    (0, -half_track), both rolling along x_B; positive torques drive forward. The chassis centroid may
    sit anywhere (ahead of and beside the axle). Wheel rates: R phi_dot = [u - L r, u + L r].

    Castors (``castor=``) follow as wheels 2, 3, ...: each a :class:`~wmrdyn.wheeled.wheels.CastorWheel`
    with its pivot at the given (x, y) in B, orientation 0 (at castor angle 0 it rolls along x_B, its
    contact ``castor_offset`` behind the pivot: trailing a forward motion), not driven and massless.
    A castor constrains nothing: on ideal rolling the robot keeps its type (2, 0) and gains one state per
    castor, its angle (``extra["castor_angles"]``, from 0 at the start), and one wheel rate (it then runs as
    a castored layout, :mod:`~wmrdyn.wheeled.steered_dynamics`, whose body motion is the castor-less
    drive's; :func:`~wmrdyn.identification.identify` takes the castor-less drive). On a tyre law
    a castor is a frictionless support at its pivot: it carries part of the weight (the normal loads of
    the wheels and the castors balance m g and its moment about the centroid,
    :func:`~wmrdyn.wheeled.slip_dynamics.normal_loads`) and no horizontal force, and its swivel is not
    modelled (no castor angle; ``castor_radius`` and ``castor_offset`` do not enter). This is what lets a
    centroid off the axle go on a tyre law. ``DifferentialDrive(..., castor=p)`` is the
    :class:`~wmrdyn.WheeledRobot` on the same wheels, ``[left, right, CastorWheel(p, 0, castor_radius,
    castor_offset)]``.

    Parameters
    ----------
    chassis : RigidBody
        The chassis alone (mass [kg], yaw inertia about its centroid [kg m^2], centroid [m] in B).
    wheel_radius : float
        R [m], > 0.
    half_track : float
        L [m], > 0: half the distance between the wheels.
    wheel_mass, wheel_spin_inertia, wheel_yaw_inertia : float
        Per wheel [kg, kg m^2, kg m^2], >= 0 (default 0). Castors are massless.
    castor : (float, float), sequence of (float, float) or None
        The pivot (x, y) [m] in B of one castor, or a list of pivots, one per castor (default None:
        no castor). A centroid off the axle needs a castor off the axle to go on a tyre law.
    castor_radius : float or None
        The castors' wheel radius [m], > 0 (default: half the wheel radius); only with ``castor``.
    castor_offset : float or None
        d [m], > 0: how far each castor's contact trails its pivot (default: the castor radius); only
        with ``castor``.
    ground : tyre law, sequence of tyre laws or None
        None: ideal rolling (the default); a law of :mod:`wmrdyn.wheeled.tyres`: wheels that slip
        (see :class:`~wmrdyn.WheeledRobot`; needs ``wheel_spin_inertia > 0``); a sequence gives one law
        per wheel [left, right] (the castors take none).
    cg_height : float
        h [m] from 0 to 1e12, the centroid's height above the ground, for the load transfer on a tyre law
        (default 0: static loads).
    gravity : float
        g [m/s^2] from 1e-12 to 1e12, for the normal loads on a tyre law (default 9.81).
    actuators : DCMotor, sequence of DCMotor or None
        The driven wheels' DC motors (one for all, or one per driven wheel in their order): the input is then
        ``wheel_voltages`` or ``duty`` (see :class:`~wmrdyn.WheeledRobot` and :mod:`wmrdyn.wheeled.motors`).
        Default None: wheel torques.

    Attributes
    ----------
    castor : tuple of (float, float) or None
        The castors' pivots [m] in B, one pair per castor (None without castors).
    castor_radius, castor_offset : float or None
        As used [m] (None without castors).
    """

    _params = ("wheel_radius", "half_track", "wheel_mass", "wheel_spin_inertia", "wheel_yaw_inertia")
    _optional = ("castor", "castor_radius", "castor_offset")
    _wheel_names = ("left", "right")
    _field_names = {**_WHEEL_FIELDS, "position": (None, "half_track")}
    _support_advice = (
        "give the DifferentialDrive a castor off its axle, castor=(x, y) [m] in B (a CastorWheel: on a tyre law it "
        "carries load as a frictionless support), or move the centroid onto the axle"
    )

    def __init__(self, chassis: RigidBody, wheel_radius, half_track, *, wheel_mass=0.0, wheel_spin_inertia=0.0, wheel_yaw_inertia=0.0,
                 castor=None, castor_radius=None, castor_offset=None, ground=None, cg_height=0.0, gravity=GRAVITY, actuators=None):  # fmt: skip
        R = _positive("wheel_radius", wheel_radius)
        L = _positive("half_track", half_track)
        opts = _wheel_options(wheel_mass, wheel_spin_inertia, wheel_yaw_inertia)
        pivots = _castor_pivots(castor)
        if pivots is None:
            for name, value in (("castor_radius", castor_radius), ("castor_offset", castor_offset)):
                if value is not None:
                    raise ValueError(f"{name}: {check._show(value)} given without castor; give castor=(x, y) too, or leave {name} out")
            Rc = d = None
        else:
            Rc = 0.5 * R if castor_radius is None else _positive("castor_radius", castor_radius)
            d = Rc if castor_offset is None else _positive("castor_offset", castor_offset)
        self._keep(wheel_radius=R, half_track=L, wheel_mass=opts["mass"], wheel_spin_inertia=opts["spin_inertia"], wheel_yaw_inertia=opts["yaw_inertia"],
                   castor=pivots, castor_radius=Rc, castor_offset=d)  # fmt: skip
        wheels = [FixedWheel((0.0, L), 0.0, R, **opts), FixedWheel((0.0, -L), 0.0, R, **opts)]
        if pivots is not None:
            wheels += [CastorWheel(p, 0.0, Rc, d) for p in pivots]
            names = ("castor",) if len(pivots) == 1 else tuple(f"castor {j}" for j in range(len(pivots)))
            self._keep(_wheel_names=("left", "right") + names)
        super().__init__(chassis, wheels, ground=ground, cg_height=cg_height, gravity=gravity, actuators=actuators)

    def _parameter(self, i: int, field: str, coordinate: int = 0) -> tuple[str, float]:
        """A castor's parameters by this preset's own arguments (``castor``, ``castor_radius``, ``castor_offset``)."""
        if not self.wheels[i].is_castor:
            return super()._parameter(i, field, coordinate)
        if field == "position":
            j = i - 2
            return ("castor" if len(self.castor) == 1 else f"castor[{j}]") + f"[{coordinate}]", self.castor[j][coordinate]
        name = {"radius": "castor_radius", "offset": "castor_offset"}.get(field)
        return (name, getattr(self, name)) if name else super()._parameter(i, field, coordinate)


def _castor_pivots(castor) -> tuple[tuple[float, float], ...] | None:
    """``castor`` of :class:`DifferentialDrive` as a tuple of pivots (x, y) [m] in B (None: no castor), or
    a one-line error naming it."""
    if castor is None:
        return None
    arr = check.bounded("castor", castor, "m")
    if arr.ndim == 1 and arr.shape == (2,):
        arr = arr[None, :]
    if arr.ndim != 2 or arr.shape[0] == 0 or arr.shape[1] != 2:
        raise ValueError(
            f"castor: expected a pivot (x, y) [m] in B or a list of them, shape (2,) or (n, 2) with n >= 1, got shape {arr.shape}"
        )
    return tuple((float(x) + 0.0, float(y) + 0.0) for x, y in arr)


class Mecanum(_Preset):
    """Four mecanum wheels at (+-half_length, +-half_width) around B, x_B forward; type (3, 0).

    Wheels (and torques) ordered [front_left, front_right, rear_left, rear_right], each rolling along
    x_B, with roller angles [-45, +45, +45, -45] deg, so that with l = half_length + half_width

        R phi_dot = [u - v - l r,  u + v + l r,  u + v - l r,  u - v + l r].

    Parameters
    ----------
    chassis : RigidBody
        The chassis alone (mass [kg], yaw inertia about its centroid [kg m^2], centroid [m] in B).
    wheel_radius : float
        R [m], > 0.
    half_length : float
        [m], > 0: from B forward to the front axle (and back to the rear one).
    half_width : float
        [m], > 0: from B to the left (and right) wheels.
    wheel_mass, wheel_spin_inertia, wheel_yaw_inertia : float
        Per wheel [kg, kg m^2, kg m^2], >= 0 (default 0).
    ground : tyre law, sequence of tyre laws or None
        None: ideal rolling (the default); a law of :mod:`wmrdyn.wheeled.tyres`: wheels that slip
        (see :class:`~wmrdyn.WheeledRobot`; needs ``wheel_spin_inertia > 0``).
    cg_height : float
        h [m] from 0 to 1e12, the centroid's height above the ground, for the load transfer on a tyre law
        (default 0: static loads).
    gravity : float
        g [m/s^2] from 1e-12 to 1e12, for the normal loads on a tyre law (default 9.81).
    actuators : DCMotor, sequence of DCMotor or None
        The driven wheels' DC motors (one for all, or one per driven wheel in their order): the input is then
        ``wheel_voltages`` or ``duty`` (see :class:`~wmrdyn.WheeledRobot` and :mod:`wmrdyn.wheeled.motors`).
        Default None: wheel torques.
    """

    _params = ("wheel_radius", "half_length", "half_width", "wheel_mass", "wheel_spin_inertia", "wheel_yaw_inertia")
    _wheel_names = ("front_left", "front_right", "rear_left", "rear_right")
    _field_names = {**_WHEEL_FIELDS, "position": ("half_length", "half_width")}

    def __init__(
        self,
        chassis: RigidBody,
        wheel_radius,
        half_length,
        half_width,
        *,
        wheel_mass=0.0,
        wheel_spin_inertia=0.0,
        wheel_yaw_inertia=0.0,
        ground=None,
        cg_height=0.0,
        gravity=GRAVITY,
        actuators=None,
    ):
        R = _positive("wheel_radius", wheel_radius)
        a = _positive("half_length", half_length)
        b = _positive("half_width", half_width)
        opts = _wheel_options(wheel_mass, wheel_spin_inertia, wheel_yaw_inertia)
        self._keep(
            wheel_radius=R,
            half_length=a,
            half_width=b,
            wheel_mass=opts["mass"],
            wheel_spin_inertia=opts["spin_inertia"],
            wheel_yaw_inertia=opts["yaw_inertia"],
        )
        q = np.pi / 4
        layout = [((a, b), -q), ((a, -b), q), ((-a, b), q), ((-a, -b), -q)]
        wheels = [SwedishWheel(p, 0.0, R, gamma, **opts) for p, gamma in layout]
        super().__init__(chassis, wheels, ground=ground, cg_height=cg_height, gravity=gravity, actuators=actuators)


class Omni3(_Preset):
    """Three omni wheels 120 deg apart on a circle of ``radius`` around B; type (3, 0).

    Wheel i sits at angle theta_i = i 120 deg from x_B (wheel 0 on the x_B axis) and rolls
    counter-clockwise, tangent to the circle; positive torques all turn the robot to the left.
    Wheel rates: R phi_dot_i = -sin(theta_i) u + cos(theta_i) v + radius r.

    Parameters
    ----------
    chassis : RigidBody
        The chassis alone (mass [kg], yaw inertia about its centroid [kg m^2], centroid [m] in B).
    wheel_radius : float
        R [m], > 0.
    radius : float
        [m], > 0: from B to each wheel centre.
    wheel_mass, wheel_spin_inertia, wheel_yaw_inertia : float
        Per wheel [kg, kg m^2, kg m^2], >= 0 (default 0).
    ground : tyre law, sequence of tyre laws or None
        None: ideal rolling (the default); a law of :mod:`wmrdyn.wheeled.tyres`: wheels that slip
        (see :class:`~wmrdyn.WheeledRobot`; needs ``wheel_spin_inertia > 0``).
    cg_height : float
        h [m] from 0 to 1e12, the centroid's height above the ground, for the load transfer on a tyre law
        (default 0: static loads).
    gravity : float
        g [m/s^2] from 1e-12 to 1e12, for the normal loads on a tyre law (default 9.81).
    actuators : DCMotor, sequence of DCMotor or None
        The driven wheels' DC motors (one for all, or one per driven wheel in their order): the input is then
        ``wheel_voltages`` or ``duty`` (see :class:`~wmrdyn.WheeledRobot` and :mod:`wmrdyn.wheeled.motors`).
        Default None: wheel torques.
    """

    _params = ("wheel_radius", "radius", "wheel_mass", "wheel_spin_inertia", "wheel_yaw_inertia")
    _field_names = {**_WHEEL_FIELDS, "position": ("radius", "radius")}

    def __init__(
        self,
        chassis: RigidBody,
        wheel_radius,
        radius,
        *,
        wheel_mass=0.0,
        wheel_spin_inertia=0.0,
        wheel_yaw_inertia=0.0,
        ground=None,
        cg_height=0.0,
        gravity=GRAVITY,
        actuators=None,
    ):
        R = _positive("wheel_radius", wheel_radius)
        rho = _positive("radius", radius)
        opts = _wheel_options(wheel_mass, wheel_spin_inertia, wheel_yaw_inertia)
        self._keep(
            wheel_radius=R,
            radius=rho,
            wheel_mass=opts["mass"],
            wheel_spin_inertia=opts["spin_inertia"],
            wheel_yaw_inertia=opts["yaw_inertia"],
        )
        wheels = []
        for i in range(3):
            theta = 2 * np.pi * i / 3
            wheels.append(SwedishWheel((rho * np.cos(theta), rho * np.sin(theta)), theta + np.pi / 2, R, 0.0, **opts))
        super().__init__(chassis, wheels, ground=ground, cg_height=cg_height, gravity=gravity, actuators=actuators)


class CarLike(_Preset):
    """Rear-wheel drive and Ackermann front steering; B at the centre of the rear axle; type (1, 1).

    Wheels ordered [rear_left, rear_right, front_left, front_right]: the rear ones fixed and driven at
    (0, +-half_track), the front ones steerable, not driven, at (wheelbase, +-half_track). Wheel torques
    ordered [rear_left, rear_right], positive forward. One steering state, delta [rad], the angle of a
    virtual front wheel on the centre line (:class:`~wmrdyn.wheeled.steering.AckermannSteering`), with its rate
    as the steering input. The admissible motions are xi = u (1, 0, tan(delta) / wheelbase).

    Parameters
    ----------
    chassis : RigidBody
        The chassis alone (mass [kg], yaw inertia about its centroid [kg m^2], centroid [m] in B).
    wheel_radius : float
        R [m], > 0.
    wheelbase : float
        [m], > 0: from the rear axle to the front axle.
    half_track : float
        [m], > 0: half the distance between the left and right wheels.
    wheel_mass, wheel_spin_inertia, wheel_yaw_inertia : float
        Per wheel [kg, kg m^2, kg m^2], >= 0 (default 0).
    ground : tyre law, sequence of tyre laws or None
        None: ideal rolling (the default); a law of :mod:`wmrdyn.wheeled.tyres`: wheels that slip
        (see :class:`~wmrdyn.WheeledRobot`; needs ``wheel_spin_inertia > 0``).
    cg_height : float
        h [m] from 0 to 1e12, the centroid's height above the ground, for the load transfer on a tyre law
        (default 0: static loads).
    gravity : float
        g [m/s^2] from 1e-12 to 1e12, for the normal loads on a tyre law (default 9.81).
    actuators : DCMotor, sequence of DCMotor or None
        The driven wheels' DC motors (one for all, or one per driven wheel in their order): the input is then
        ``wheel_voltages`` or ``duty`` (see :class:`~wmrdyn.WheeledRobot` and :mod:`wmrdyn.wheeled.motors`).
        Default None: wheel torques.
    servo : SteeringServo or None
        The steering servo of delta (:mod:`wmrdyn.wheeled.servo`): the input is then ``steering_commands``
        [rad], the commanded delta, instead of ``steering_rates``. Default None.
    """

    _params = ("wheel_radius", "wheelbase", "half_track", "wheel_mass", "wheel_spin_inertia", "wheel_yaw_inertia")
    _wheel_names = ("rear_left", "rear_right", "front_left", "front_right")
    _field_names = {**_WHEEL_FIELDS, "position": ("wheelbase", "half_track")}

    def __init__(
        self,
        chassis: RigidBody,
        wheel_radius,
        wheelbase,
        half_track,
        *,
        wheel_mass=0.0,
        wheel_spin_inertia=0.0,
        wheel_yaw_inertia=0.0,
        ground=None,
        cg_height=0.0,
        gravity=GRAVITY,
        actuators=None,
        servo=None,
    ):
        R = _positive("wheel_radius", wheel_radius)
        L = _positive("wheelbase", wheelbase)
        t = _positive("half_track", half_track)
        opts = _wheel_options(wheel_mass, wheel_spin_inertia, wheel_yaw_inertia)
        self._keep(
            wheel_radius=R,
            wheelbase=L,
            half_track=t,
            wheel_mass=opts["mass"],
            wheel_spin_inertia=opts["spin_inertia"],
            wheel_yaw_inertia=opts["yaw_inertia"],
        )
        wheels = [
            FixedWheel((0.0, t), 0.0, R, **opts),
            FixedWheel((0.0, -t), 0.0, R, **opts),
            SteerableWheel((L, t), 0.0, R, driven=False, **opts),
            SteerableWheel((L, -t), 0.0, R, driven=False, **opts),
        ]
        super().__init__(
            chassis,
            wheels,
            linkage=AckermannSteering(L, t),
            ground=ground,
            cg_height=cg_height,
            gravity=gravity,
            actuators=actuators,
            servo=servo,
        )


class SkidSteer(_Preset):
    """Four wheels at (+-half_length, +-half_track) around B, all rolling along x_B, each side's two geared
    together; it turns by slipping, so it needs a tyre law.

    Wheels ordered [front_left, front_right, rear_left, rear_right]; the two on each side spin at one
    rate (``coupled`` [(0, 2), (1, 3)]), driven by one motor: ``wheel_torques = [left, right]``
    [N m]. With ideal rolling the four fixed wheels would allow straight motion alone (their no-slip
    rows v + r x = 0 at x = +-half_length leave v = r = 0), so ``ground=None`` is refused. The model
    of Kozlowski and Pazderski (2004): each wheel's lateral slip is what lets it turn.

    Parameters
    ----------
    chassis : RigidBody
        The chassis alone (mass [kg], yaw inertia about its centroid [kg m^2], centroid [m] in B).
    wheel_radius : float
        R [m], > 0.
    half_length : float
        a [m], > 0: from B forward to the front axle (and back to the rear one).
    half_track : float
        b [m], > 0: from B to the left (and right) wheels.
    wheel_mass, wheel_spin_inertia, wheel_yaw_inertia : float
        Per wheel [kg, kg m^2, kg m^2]: mass and yaw inertia >= 0 (default 0), spin inertia > 0.
    ground : tyre law or sequence of tyre laws
        The law of every wheel, or one per wheel (:mod:`wmrdyn.wheeled.tyres`); required.
    cg_height : float
        h [m] from 0 to 1e12, the centroid's height above the ground, for the load transfer (default 0).
    gravity : float
        g [m/s^2] from 1e-12 to 1e12, for the normal loads (default 9.81).
    actuators : DCMotor, sequence of DCMotor or None
        The driven wheels' DC motors (one for all, or one per driven wheel in their order): the input is then
        ``wheel_voltages`` or ``duty`` (see :class:`~wmrdyn.WheeledRobot` and :mod:`wmrdyn.wheeled.motors`).
        Default None: wheel torques.
    """

    _params = ("wheel_radius", "half_length", "half_track", "wheel_mass", "wheel_spin_inertia", "wheel_yaw_inertia")
    _wheel_names = ("front_left", "front_right", "rear_left", "rear_right")
    _input_names = ("left", "right")  # each torque drives one side's pair
    _field_names = {**_WHEEL_FIELDS, "position": ("half_length", "half_track")}

    def __init__(
        self,
        chassis: RigidBody,
        wheel_radius,
        half_length,
        half_track,
        *,
        wheel_mass=0.0,
        wheel_spin_inertia=0.0,
        wheel_yaw_inertia=0.0,
        ground=None,
        cg_height=0.0,
        gravity=GRAVITY,
        actuators=None,
    ):
        if ground is None:
            raise ValueError(
                "ground: a skid-steer turns only by slipping (with ideal rolling its fixed wheels at +-half_length allow "
                "straight motion alone); give it a tyre law, e.g. ground=wmrdyn.Coulomb(0.6) or wmrdyn.LinearTyre(10, 8)"
            )
        R = _positive("wheel_radius", wheel_radius)
        a = _positive("half_length", half_length)
        b = _positive("half_track", half_track)
        opts = _wheel_options(wheel_mass, wheel_spin_inertia, wheel_yaw_inertia)
        self._keep(
            wheel_radius=R,
            half_length=a,
            half_track=b,
            wheel_mass=opts["mass"],
            wheel_spin_inertia=opts["spin_inertia"],
            wheel_yaw_inertia=opts["yaw_inertia"],
        )
        wheels = [FixedWheel((a, b), 0.0, R, **opts), FixedWheel((a, -b), 0.0, R, **opts),
                  FixedWheel((-a, b), 0.0, R, driven=False, **opts), FixedWheel((-a, -b), 0.0, R, driven=False, **opts)]  # fmt: skip
        super().__init__(
            chassis, wheels, ground=ground, cg_height=cg_height, gravity=gravity, actuators=actuators, coupled=[(0, 2), (1, 3)]
        )

    def ideal_rolling(self) -> DifferentialDrive:
        """The skid-steer's equivalent :class:`DifferentialDrive`: on ideal rolling its four fixed wheels
        allow straight motion alone, so the counterpart a controller is designed on has the same chassis,
        wheel radius R and half track b, its two wheels each carrying one side's pair (twice the wheel
        mass, spin and yaw inertia) at (0, +-b), and the pairs' moment of inertia about the axle's normal,
        4 m_w a^2 (a the half length), added to the chassis' inertia. Its D_w, n(xi) (along xi = (u, 0, r))
        and input matrix B equal the skid-steer's own; only the kinematics differ (the differential drive
        turns without the lateral slip a skid-steer turns by)."""
        c, a, mw = self.chassis, self.half_length, self.wheel_mass
        chassis = RigidBody(c.mass, np.asarray(c.inertia) + 4.0 * mw * a * a, np.asarray(c.centroid))
        return DifferentialDrive(chassis, self.wheel_radius, self.half_track, wheel_mass=2.0 * mw,
                                 wheel_spin_inertia=2.0 * self.wheel_spin_inertia, wheel_yaw_inertia=2.0 * self.wheel_yaw_inertia,
                                 gravity=self.gravity, actuators=self.actuators)  # fmt: skip

    def centres_of_rotation(self, velocity, wheel_rates) -> dict[str, np.ndarray]:
        """The instantaneous centres of rotation of Kozlowski and Pazderski (2004), in B [m].

        The body's ICR is the point of B at rest, (x_ICR, y_ICR) = (-v / r, u / r); each side's is the
        point of B that moves along x_B at its tread's speed R omega (the tread's ICR),
        y_ICR,left = (u - R omega_left) / r and likewise on the right, at the same x_ICR. Rolling without
        slip would put the side ICRs on the wheels (y = +-half_track); a turning skid-steer's lie beyond,
        and |x_ICR| < half_length while it turns steadily (the lateral forces of the front and rear
        wheels must balance about the centroid).

        Parameters
        ----------
        velocity : array_like, shape (..., 3)
            xi = (u [m/s], v [m/s], r [rad/s]) in B, e.g. ``trajectory.velocity``.
        wheel_rates : array_like, shape (..., 4) or (..., 2)
            The spin rates [rad/s] per wheel in the robot's order (``trajectory.extra["wheel_rates"]``),
            or per side [left, right].

        Returns
        -------
        dict of ndarray, shape (...)
            ``x``, ``y``, ``y_left``, ``y_right`` [m]; +-inf (or NaN) where r = 0 (straight motion: the
            centres at infinity).
        """
        xi = np.asarray(velocity, dtype=float)
        w = np.asarray(wheel_rates, dtype=float)
        if xi.shape[-1:] != (3,):
            raise ValueError(f"velocity: expected shape (..., 3), got {xi.shape}")
        if w.shape[-1:] not in ((4,), (2,)):
            raise ValueError(f"wheel_rates: expected shape (..., 4) (per wheel) or (..., 2) (per side), got {w.shape}")
        u, v, r = xi[..., 0], xi[..., 1], xi[..., 2]
        R = self.wheel_radius
        with np.errstate(divide="ignore", invalid="ignore"):
            return {"x": -v / r, "y": u / r, "y_left": (u - R * w[..., 0]) / r, "y_right": (u - R * w[..., 1]) / r}
