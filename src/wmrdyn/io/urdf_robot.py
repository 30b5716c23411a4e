"""A wheeled robot from its description file: which joints are wheels, castors and supports, and the chassis.

The reader (:mod:`wmrdyn.io.urdf`) gives a tree of links and joints; this module knows wheels. B is the
base link's frame (x forward, z up, REP 103); every link is placed in B at q = 0 by composing the joint
origins along the chain. What it reads:

- **wheels**: a ``continuous`` or ``revolute`` joint whose axis a is horizontal in B (|a_z| < 1e-9).
  The wheel centre p is the joint origin, moved along the axle to the centre of its round shape; its
  rolling direction is e = a x z_B (where the centre goes when the joint turns positively); its radius
  is that of a cylinder along the axle or a sphere of the wheel link (collision before visual), or an
  override. Its mass, spin inertia a^T I_p a about the axle and yaw inertia z^T I_p z about the vertical
  through p come from the ``<inertial>`` of the wheel link and the links fixed to it, each tensor turned
  into B (R I R^T) and moved to p by the parallel-axis theorem, I_p = sum(I_c + m (|d|^2 E - d d^T)),
  d = c - p. The planar model puts the wheel's mass at p; where a centre of mass is off p, the first and
  second moments of the difference (m d and 2 m p . d, in the plane) go into the chassis, so that the
  composite D is exact at q = 0.
- **castors**: a passive joint with a vertical axis that carries a wheel. The wheel's centre off the
  pivot axis by d > 0 makes a :class:`~wmrdyn.wheeled.wheels.CastorWheel` with that offset (massless in
  the model: its links' mass goes into the chassis); on the axis it is a centred
  :class:`~wmrdyn.wheeled.wheels.SteerableWheel` carrying the mass of everything that yaws with it.
- **supports**: a sphere (a ball caster) on a link fixed to the base whose lowest point is on the ground
  the wheels stand on, or any sphere on a link or joint named ``caster``/``castor``. WheeledRobot has no
  frictionless support of its own, and on ideal rolling a frictionless support constrains nothing, so a
  support adds no wheel: its mass is in the chassis and :meth:`UrdfRobot.describe` lists it. On a tyre law
  (``ground=``) each support becomes a massless castor at its centre, which the tyre model takes as a
  frictionless support carrying its share of the weight, so that a robot whose centroid is off its axle
  (a TurtleBot3 on its ball caster) stands.
- **the chassis**: every other link, rigidly attached to the base or beyond a joint that is not a wheel
  (held at q = 0: a camera's tilt, a sensor's spin, an arm), as one body: its mass, its centroid in B
  and its yaw inertia about that centroid, I_zz of each link's rotated tensor plus m |c - P|^2.

What URDF cannot say (a mecanum wheel's rollers, a motor that is missing) comes by joint name:
``wheels={"front_left_wheel_joint": {"kind": "swedish", "roller_angle": pi / 4}}``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ..model.body import RigidBody
from ..wheeled.robot import WheeledRobot
from ..wheeled.wheels import WHEEL_KINDS, CastorWheel
from .urdf import Description, read_urdf

__all__ = ["from_urdf", "build_robot", "UrdfRobot", "Support", "WHEEL_OVERRIDES"]

_HORIZONTAL = 1e-9  # |a_z| of a unit axis below this: horizontal; |a_z| above 1 - this: vertical
_ON_AXIS = 1e-9  # [m] a castor wheel closer than this to its pivot's axis is centred: a steerable wheel
_CASTOR_NAMES = ("caster", "castor")
_WHEEL_TYPES = tuple(WHEEL_KINDS.values())  # a wheel object given in wheels=, used as it is

WHEEL_OVERRIDES: dict[str, tuple[str, ...]] = {
    "fixed": ("position", "orientation", "radius", "mass", "spin_inertia", "yaw_inertia", "driven"),
    "steerable": ("position", "orientation", "radius", "mass", "spin_inertia", "yaw_inertia", "driven"),
    "swedish": ("position", "orientation", "radius", "roller_angle", "mass", "spin_inertia", "yaw_inertia", "driven"),
    "castor": ("position", "orientation", "radius", "offset"),
    "support": (),
}
"""The keys a ``wheels=`` override table may give for each ``kind`` (besides ``kind`` itself)."""


@dataclass(frozen=True)
class Support:
    """A frictionless support (a ball caster): it carries load and no constraint.

    Attributes
    ----------
    name : str
        The link (or joint) it was read from.
    position : (float, float)
        Its centre (x, y) [m] in B.
    radius : float
        The sphere's radius [m].
    mass : float
        Its mass [kg], counted in the chassis.
    """

    name: str
    position: tuple[float, float]
    radius: float
    mass: float


@dataclass
class _Part:
    """A link's mass in B: m [kg], centre c [m] and tensor I [kg m^2] about c in B axes."""

    name: str
    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass
class _Found:
    """A wheel as the file describes it, before overrides."""

    joint: str
    pivot: str | None
    kind: str  # fixed, steerable, castor, support
    centre: np.ndarray  # p [m] in B, 3D
    axis: np.ndarray  # a in B, unit, horizontal
    radius: float | None
    spin: list = field(default_factory=list)  # parts that spin with the wheel
    yaw: list = field(default_factory=list)  # parts that only yaw with it (a steering knuckle)
    pivot_at: np.ndarray | None = None  # the pivot axis' point [m] in B
    offset: float = 0.0


class UrdfRobot(WheeledRobot):
    """A :class:`~wmrdyn.wheeled.robot.WheeledRobot` read from a description file (:func:`from_urdf`).

    The same robot, plus what the import understood: the joint of each wheel, the supports, and what
    it left out. Construct it with :func:`from_urdf`.

    Parameters
    ----------
    chassis : RigidBody
        The chassis: every link that is not a wheel (mass [kg], yaw inertia about its centroid
        [kg m^2], centroid [m] in B).
    wheels : sequence of wheels
        The wheels, in the file's joint order.
    joints : sequence of str
        The joint of each wheel (a castor's or steerable wheel's: its pivot joint).
    supports : sequence of Support
        The frictionless supports.
    ignored : sequence of (str, str)
        (link or joint, why) for everything not modelled as it is in the file.
    source : str
        Where the description came from.
    **options
        ``linkage``, ``ground``, ``gravity``, ``cg_height``, ``coupled``: as for WheeledRobot.

    Attributes
    ----------
    joints : tuple of str
        As given.
    supports : tuple of Support
        As given.
    ignored : tuple of (str, str)
        As given.
    source : str
        As given.
    """

    def __init__(self, chassis, wheels, *, joints=(), supports=(), ignored=(), source="<string>", **options):
        super().__init__(chassis, wheels, **options)
        set_ = object.__setattr__
        set_(self, "joints", tuple(joints))
        set_(self, "_wheel_names", self.joints)
        set_(self, "supports", tuple(supports))
        set_(self, "ignored", tuple(ignored))
        set_(self, "source", source)

    def _describe_head(self) -> list[str]:
        return [f"from:     {self.source}"]

    def _describe_tail(self) -> list[str]:
        lines = []
        if self.supports:
            lines.append("supports (frictionless: they carry load and no constraint; their mass is in the chassis):")
            for s in self.supports:
                lines.append(
                    f"  {s.name}: sphere of radius {s.radius:.6g} m at ({s.position[0]:.6g}, {s.position[1]:.6g}) m in B, mass {s.mass:.6g} kg"
                )
        else:
            lines.append("supports: none")
        if self.ignored:
            lines.append("not modelled as in the file:")
            lines.extend(f"  {name}: {why}" for name, why in self.ignored)
        else:
            lines.append("not modelled as in the file: nothing")
        return lines


# -- the entry point ------------------------------------------------------------------------------


def from_urdf(source, *, base_link=None, wheels=None, ground=None, actuators=None, **options) -> UrdfRobot:
    """A wheeled robot from a URDF or xacro description (see the module docstring for what is read).

    Parameters
    ----------
    source : str or Path
        A ``.urdf`` or ``.xacro`` file, ``package://wmrdyn/data/robots/NAME`` (a shipped description),
        or the URDF text itself.
    base_link : str, optional
        The link whose frame is B (default: the root link).
    wheels : dict, optional
        Overrides by joint name (a wheel's joint, or a castor's or steerable wheel's pivot joint):
        a wheel object (``FixedWheel``, ``SwedishWheel``, ..., used as given: its mass and inertias
        replace those of its links); a dict of a ``kind`` (``"fixed"``, ``"steerable"``,
        ``"swedish"``, ``"castor"``, ``"support"``) and the fields to change (:data:`WHEEL_OVERRIDES`:
        ``radius`` [m], ``roller_angle`` [rad], ``offset`` [m], ``driven``, ...; without ``kind`` the
        kind read stays); or None: the joint is no wheel (held at q = 0, its links in the chassis).
    ground : tyre law or None
        As for :class:`~wmrdyn.wheeled.robot.WheeledRobot` (default None: ideal rolling).
    actuators : DCMotor, sequence of DCMotor or None
        The driven wheels' DC motors, in the file's order of the driven wheels (one for all, or one
        each), as for :class:`~wmrdyn.wheeled.robot.WheeledRobot` (default None: wheel torques).
    **options
        ``linkage``, ``gravity`` [m/s^2], ``cg_height`` [m], ``coupled`` (groups of wheel indices or
        joint names geared together): as for WheeledRobot.

    Returns
    -------
    UrdfRobot
        A WheeledRobot whose :meth:`~wmrdyn.wheeled.robot.WheeledRobot.describe` reports what was read.

    Raises
    ------
    ValueError
        A file that cannot be read, a ``base_link`` or an override's joint that is not in it (the
        message lists those that are), a wheel without a radius, a layout that cannot move.
    ImportError
        Without the optional extra ``wmrdyn[urdf]`` (yourdfpy; xacrodoc for xacro).
    """
    return build_robot(read_urdf(source), base_link=base_link, wheels=wheels, ground=ground, actuators=actuators, **options)


def build_robot(description: Description, *, base_link=None, wheels=None, ground=None, **options) -> UrdfRobot:
    """The robot of a :class:`~wmrdyn.io.urdf.Description` already read: :func:`from_urdf`'s builder.

    Parameters
    ----------
    description : Description
        The tree that :func:`wmrdyn.io.urdf.read_urdf` gives.
    base_link, wheels, ground, **options
        As for :func:`from_urdf`.
    """
    allowed = {"linkage", "gravity", "cg_height", "coupled", "actuators"}
    unknown = sorted(set(options) - allowed)
    if unknown:
        raise TypeError(f"from_urdf: unknown option {unknown[0]!r} (expected one of: {', '.join(sorted(allowed))})")
    d = description
    base = d.root if base_link is None else base_link
    if base not in d.links:
        raise ValueError(f"base_link: no link {base!r} in {d.source} (its links: {', '.join(d.links)})")
    if not isinstance(wheels, (dict, type(None))):
        raise TypeError(f"wheels: expected a dict of joint name -> wheel, dict or None, got {type(wheels).__name__}")
    overrides = dict(wheels or {})
    names = [j.name for j in d.joints]
    for name in overrides:
        if name not in names:
            raise ValueError(f"wheels: no joint {name!r} in {d.source} (its joints: {', '.join(names) or 'none'})")

    tree = _Tree(d, base)
    ignored = list(tree.ignored)
    chassis_parts = [p for p in (tree.part(name) for name in tree.rigid) if p is not None]
    found: list[_Found] = []
    for joint, T in tree.moving:
        setaside = joint.name in overrides and overrides[joint.name] is None
        wheel = None if setaside else _classify(tree, joint, T, overrides, ignored)
        if wheel is None:
            held = tree.held(joint.child, T)
            chassis_parts += held.parts
            why = "set aside by wheels=None" if setaside else _held_reason(joint, T)
            ignored.append((joint.name, f"{why}: held at q = 0, its links ({', '.join(held.links)}) counted in the chassis"))
            ignored.extend(held.notes)
        else:
            found.append(wheel)
    used = {w.joint for w in found} | {w.pivot for w in found if w.pivot}
    for name, value in overrides.items():
        if value is not None and name not in used:
            raise ValueError(f"wheels: joint {name!r} is not a wheel of {d.source} (its wheel joints: {', '.join(sorted(used)) or 'none'})")

    # the wheels: kinds and fields after the overrides; castors and supports put their mass in the chassis
    final, joints, supports = [], [], []
    first, second = np.zeros(2), 0.0  # the chassis' corrections: sum m d, sum 2 m p . d in the plane
    for w in found:
        label = w.pivot or w.joint
        value = overrides.get(w.joint, overrides.get(w.pivot))
        if isinstance(value, _WHEEL_TYPES):
            final.append(value)
            joints.append(label)
            ignored.append((label, f"replaced by the {value.kind} wheel given in wheels=: its links' mass and inertias are not counted"))
            continue
        spec = _spec(label, w, value)
        kind = spec.pop("kind")
        if kind == "support":
            parts = w.spin + w.yaw
            chassis_parts += parts
            supports.append(Support(label, (float(w.centre[0]), float(w.centre[1])), float(w.radius or 0.0), sum(p.mass for p in parts)))
            continue
        if kind == "castor":
            chassis_parts += w.spin + w.yaw
            final.append(_make(label, CastorWheel, spec))
            joints.append(label)
            continue
        mass, spin, yaw, d1, d2 = _wheel_mass(w, np.asarray(spec["position"], dtype=float))
        given = {key for key in ("mass", "spin_inertia", "yaw_inertia") if key in spec}
        spec.setdefault("mass", mass)
        spec.setdefault("spin_inertia", spin)
        spec.setdefault("yaw_inertia", yaw)
        if "mass" not in given:  # the file's mass placed exactly; an override's mass sits at the centre
            first, second = first + d1, second + d2
        final.append(_make(label, WHEEL_KINDS[kind], spec))
        joints.append(label)
    supports += _fixed_supports(tree, found)
    if not final:
        raise ValueError(
            f"{d.source}: no wheels found (a wheel is a continuous or revolute joint with a horizontal axis in the frame of {base!r})"
        )
    if ground is not None:  # on a tyre law a support carries its share of the weight: a massless castor, a
        for s in supports:  # frictionless support at its pivot there (its mass stays in the chassis)
            size = max(s.radius, 1e-3)
            final.append(CastorWheel(s.position, 0.0, size, size))
            joints.append(f"{s.name} (support)")

    chassis = _chassis(chassis_parts, first, second, base, d.source)
    if "coupled" in options:
        options["coupled"] = [[_wheel_index(i, joints) for i in group] for group in options["coupled"]]
    return UrdfRobot(chassis, final, joints=joints, supports=supports, ignored=ignored, source=d.source, ground=ground, **options)


# -- the tree placed in B -------------------------------------------------------------------------


@dataclass
class _Held:
    links: list
    parts: list
    notes: list


class _Tree:
    """The description's links placed in B at q = 0: those rigidly attached to the base, and the moving
    joints that leave them."""

    def __init__(self, d: Description, base: str):
        self.d = d
        self.children: dict[str, list] = {}
        self.parent: dict[str, object] = {}
        for j in d.joints:
            self.children.setdefault(j.parent, []).append(j)
            self.parent[j.child] = j
        self.rigid: dict[str, np.ndarray] = {base: np.eye(4)}
        self.moving: list = []
        self.ignored: list = []
        queue = [base]
        while queue:
            name = queue.pop(0)
            T = self.rigid[name]
            for j in self.children.get(name, []):
                if j.child in self.rigid:
                    continue
                if j.type == "fixed":
                    self.rigid[j.child] = T @ j.origin
                    queue.append(j.child)
                else:
                    self.moving.append((j, T @ j.origin))
            up = self.parent.get(name)
            if up is not None and up.parent not in self.rigid:
                if up.type == "fixed":  # the base's parent, welded on (base_footprint above base_link)
                    self.rigid[up.parent] = T @ np.linalg.inv(up.origin)
                    queue.append(up.parent)
                else:
                    self.ignored.append((up.name, f"a {up.type} joint above {base!r}: the links beyond it are left out"))
        order = {j.name: k for k, j in enumerate(d.joints)}
        self.moving.sort(key=lambda item: order[item[0].name])
        for name in self.rigid:
            if d.links[name].inertial is None:
                self.ignored.append((name, "no <inertial>: massless"))

    def part(self, name: str, T=None) -> _Part | None:
        """Link ``name``'s mass placed in B by T (default: its rigid placement), or None if massless."""
        T = self.rigid[name] if T is None else T
        inertial = self.d.links[name].inertial
        if inertial is None or inertial.mass == 0:
            return None
        R = T[:3, :3]
        # c_B = R c + t;  I_B = R I R^T (the full tensor turned into B)
        return _Part(name, inertial.mass, R @ inertial.com + T[:3, 3], R @ inertial.inertia @ R.T)

    def held(self, name: str, T: np.ndarray) -> _Held:
        """Link ``name`` (placed by T) and every link below it, all joints held at q = 0."""
        out = _Held([], [], [])
        stack = [(name, T)]
        while stack:
            link, U = stack.pop()
            out.links.append(link)
            p = self.part(link, U)
            if p is not None:
                out.parts.append(p)
            elif self.d.links[link].inertial is None:
                out.notes.append((link, "no <inertial>: massless"))
            for j in self.children.get(link, []):
                stack.append((j.child, U @ j.origin))
                if j.type != "fixed":
                    out.notes.append((j.name, f"a {j.type} joint below {name!r}: held at q = 0"))
        return out


def _axis(joint, T) -> np.ndarray:
    return T[:3, :3] @ joint.axis


def _held_reason(joint, T) -> str:
    a = _axis(joint, T)
    if joint.type in ("continuous", "revolute"):
        if abs(a[2]) < _HORIZONTAL:
            return f"a {joint.type} joint with a horizontal axis but no cylinder or sphere on its link: not a wheel"
        if abs(a[2]) > 1 - _HORIZONTAL:
            return f"a {joint.type} joint with a vertical axis that carries no wheel"
        return f"a {joint.type} joint whose axis {np.round(a, 6).tolist()} in B is neither horizontal nor vertical"
    return f"a {joint.type} joint: not a wheel"


def _round_shape(tree: _Tree, frames: dict, a: np.ndarray, origin: np.ndarray):
    """(radius, centre in B, kind) of the first sphere, or cylinder along a, of the links placed by
    ``frames`` (collision before visual), or None."""
    for collision in (True, False):
        for link in frames:
            for s in tree.d.links[link].shapes:
                if s.collision != collision or s.kind not in ("cylinder", "sphere"):
                    continue
                S = frames[link] @ s.origin
                if s.kind == "cylinder" and abs(abs(float(S[:3, 2] @ a)) - 1) > 1e-9:
                    continue  # a cylinder across the axle is no tyre
                centre = origin + float((S[:3, 3] - origin) @ a) * a  # on the axle, at the shape's centre
                return s.radius, centre, s.kind
    return None


def _wheel_links(tree: _Tree, name: str, T: np.ndarray):
    """The links rigidly fixed to link ``name`` (placed by T), with their frames; the moving joints below."""
    frames, below, stack = {}, [], [(name, T)]
    while stack:
        link, U = stack.pop()
        frames[link] = U
        for j in tree.children.get(link, []):
            if j.type == "fixed":
                stack.append((j.child, U @ j.origin))
            else:
                below.append((j, U @ j.origin))
    return frames, below


def _classify(tree: _Tree, joint, T, overrides, ignored) -> _Found | None:
    """The wheel that moving joint ``joint`` (child placed by T) carries, or None if it is no wheel."""
    if joint.type not in ("continuous", "revolute"):
        return None
    a = _axis(joint, T)
    if abs(a[2]) < _HORIZONTAL:
        return _wheel(tree, joint, T, overrides, ignored)
    if abs(a[2]) <= 1 - _HORIZONTAL:
        return None
    # a vertical pivot: the first wheel below it makes a castor (off its axis) or a steerable wheel (on it)
    frames, below = _wheel_links(tree, joint.child, T)
    for inner, U in below:
        if inner.type in ("continuous", "revolute") and abs(_axis(inner, U)[2]) < _HORIZONTAL:
            w = _wheel(tree, inner, U, overrides, ignored)
            if w is None:
                continue
            w.pivot = joint.name
            w.yaw = [p for p in (tree.part(n, F) for n, F in frames.items()) if p is not None]
            pivot = T[:3, 3]
            h = w.centre[:2] - pivot[:2]
            w.pivot_at = pivot
            w.offset = float(np.hypot(*h))
            w.kind = "castor" if w.offset > _ON_AXIS else "steerable"
            for other, V in below:
                if other is not inner:
                    held = tree.held(other.child, V)
                    w.yaw += held.parts
                    ignored.append((other.name, f"a {other.type} joint on the pivot {joint.name!r}: held at q = 0, counted with it"))
            return w
    return None


def _wheel(tree: _Tree, joint, T, overrides, ignored) -> _Found | None:
    a = _axis(joint, T)
    a = a / np.linalg.norm(a)
    frames, below = _wheel_links(tree, joint.child, T)
    shape = _round_shape(tree, frames, a, T[:3, 3])
    value = overrides.get(joint.name)
    given_radius = isinstance(value, dict) and "radius" in value
    if shape is None and not given_radius and not isinstance(value, _WHEEL_TYPES):
        if joint.type == "continuous" and not (isinstance(value, dict) and value.get("kind") == "support"):
            raise ValueError(
                f"joint {joint.name!r}: a continuous joint with a horizontal axis (a wheel), but its link {joint.child!r} has no "
                f"cylinder along the axle or sphere to give its radius: give it, wheels={{{joint.name!r}: {{'radius': R}}}}, "
                f"or set the joint aside, wheels={{{joint.name!r}: None}}"
            )
        return None
    radius, centre, kind = shape if shape is not None else (None, T[:3, 3].copy(), "")
    spin = [p for p in (tree.part(n, F) for n, F in frames.items()) if p is not None]
    for link, F in frames.items():
        if tree.d.links[link].inertial is None:
            ignored.append((link, "no <inertial>: massless"))
    for inner, U in below:
        held = tree.held(inner.child, U)
        spin += held.parts
        ignored.append((inner.name, f"a {inner.type} joint on the wheel {joint.name!r}: held at q = 0, its links spin with the wheel"))
    found = "support" if kind == "sphere" and _castor_named(joint.name, joint.child) else "fixed"
    return _Found(joint.name, None, found, centre, a, radius, spin=spin)


def _castor_named(*names: str) -> bool:
    """Whether one of ``names`` says caster or castor."""
    return any(word in name.lower() for word in _CASTOR_NAMES for name in names)


def _spec(label: str, w: _Found, value) -> dict:
    """The wheel's kind and fields: the file's, changed by the override table ``value``."""
    e = np.cross(w.axis, [0.0, 0.0, 1.0])  # e = a x z: where the centre goes at a positive joint rate
    spec = {"kind": w.kind, "position": (float(w.centre[0]), float(w.centre[1])), "orientation": math.atan2(e[1], e[0])}
    if w.radius is not None:
        spec["radius"] = float(w.radius)
    if w.kind == "castor":
        h = w.centre[:2] - w.pivot_at[:2]
        spec.update(position=(float(w.pivot_at[0]), float(w.pivot_at[1])), orientation=math.atan2(-h[1], -h[0]), offset=w.offset)
    elif w.kind == "steerable":
        spec["position"] = (float(w.pivot_at[0]), float(w.pivot_at[1]))
    if value is None:
        return spec
    if not isinstance(value, dict):
        raise TypeError(f"wheels[{label!r}]: expected a wheel, a dict of its fields or None, got {type(value).__name__}")
    kind = value.get("kind", w.kind)
    if kind not in WHEEL_OVERRIDES:
        raise ValueError(f"wheels[{label!r}] kind: expected one of {', '.join(WHEEL_OVERRIDES)}, got {kind!r}")
    for key in value:
        if key != "kind" and key not in WHEEL_OVERRIDES[kind]:
            raise ValueError(
                f"wheels[{label!r}]: unknown key {key!r} for a {kind} wheel (expected: {', '.join(WHEEL_OVERRIDES[kind]) or 'none'})"
            )
    if kind == "castor" and w.kind != "castor" and "offset" not in value:
        raise ValueError(f"wheels[{label!r}] offset: a castor needs its offset [m]; the file's wheel is on no pivot")
    if kind == "swedish" and "roller_angle" not in value:
        raise ValueError(f"wheels[{label!r}] roller_angle: a swedish wheel needs its roller angle [rad]")
    spec["kind"] = kind
    spec.update({key: v for key, v in value.items() if key != "kind"})
    return spec


def _wheel_index(name, joints: list):
    """A wheel's index for ``coupled``: an index as it is, a joint name looked up."""
    if not isinstance(name, str):
        return name
    if name not in joints:
        raise ValueError(f"coupled: no wheel joint {name!r} (the wheels: {', '.join(joints)})")
    return joints.index(name)


def _make(label: str, cls, spec: dict):
    fields = {key: spec[key] for key in ("position", "orientation", "radius") if key in spec}
    if "radius" not in fields:
        raise ValueError(f"wheels[{label!r}] radius: the file gives none; give it [m]")
    extra = {key: v for key, v in spec.items() if key not in fields and key in WHEEL_OVERRIDES[cls.kind]}
    try:
        return cls(**fields, **extra)
    except (ValueError, TypeError) as exc:
        raise ValueError(f"wheels[{label!r}] {exc}") from None


def _wheel_mass(w: _Found, position: np.ndarray):
    """(mass, spin inertia, yaw inertia, first, second) of wheel w with its mass put at ``position``
    (x, y) in B; first and second are the chassis' corrections."""
    p = np.array([position[0], position[1], w.centre[2]])
    mass, spin, yaw, first, second = 0.0, 0.0, 0.0, np.zeros(2), 0.0
    for k, part in enumerate(w.spin + w.yaw):
        d = part.com - p
        mass += part.mass
        yaw += _about(part, d)[2, 2]
        if k < len(w.spin):  # the axle passes through the file's centre
            spin += float(w.axis @ _about(part, part.com - w.centre) @ w.axis)
        first = first + part.mass * d[:2]
        second += 2.0 * part.mass * float(p[:2] @ d[:2])
    # the plane's model: m at p with yaw inertia I_p,zz; the true second moment about z_B is
    # I_c,zz + m |p + d|^2 = (m |p|^2 + I_p,zz) + 2 m p . d: the difference (m d, 2 m p . d) goes to the chassis
    return mass, spin, yaw, first, second


def _about(part: _Part, d: np.ndarray) -> np.ndarray:
    """The tensor of ``part`` about the point its centre of mass is ``d`` from (parallel-axis theorem):
    I_p = I_c + m (|d|^2 E - d d^T)."""
    return part.inertia + part.mass * (float(d @ d) * np.eye(3) - np.outer(d, d))


def _fixed_supports(tree: _Tree, found: list) -> list:
    """The ball casters on links fixed to the base: spheres whose lowest point is on the wheels' ground,
    or on links named caster/castor."""
    grounds = [w.centre[2] - w.radius for w in found if w.radius is not None and w.kind != "support"]
    ground = min(grounds) if grounds else None
    out = []
    for name, T in tree.rigid.items():
        named = _castor_named(name)
        for s in tree.d.links[name].shapes:
            if s.kind != "sphere":
                continue
            c = (T @ s.origin)[:3, 3]
            touches = ground is not None and abs(c[2] - s.radius - ground) <= max(1e-3, 0.05 * s.radius)
            if named or touches:
                part = tree.part(name)
                out.append(Support(name, (float(c[0]), float(c[1])), float(s.radius), 0.0 if part is None else part.mass))
                break
    return out


def _chassis(parts: list, first: np.ndarray, second: float, base: str, source: str) -> RigidBody:
    """The chassis as one planar body: m = sum m_k, P = (sum m_k c_k + first) / m,
    I_cz = sum (I_k,zz + m_k |c_k|^2) + second - m |P|^2."""
    m = sum(p.mass for p in parts)
    if not m > 0:
        raise ValueError(f"{source}: the links that are not wheels (rigidly attached to {base!r}) carry no mass")
    S = sum((p.mass * p.com[:2] for p in parts), np.zeros(2)) + first
    J = sum(p.inertia[2, 2] + p.mass * float(p.com[:2] @ p.com[:2]) for p in parts) + second
    P = S / m
    inertia = J - m * float(P @ P)
    if not inertia > 0:
        raise ValueError(f"{source}: the chassis' yaw inertia about its centroid is {inertia:.6g} kg m^2, not > 0")
    return RigidBody(mass=m, inertia=inertia, centroid=P)
