"""Reading a robot description (URDF, or xacro expanded to URDF) into a small tree of links and joints.

This module knows XML and nothing of wheels (Pinocchio's split: the parser reads a tree, a builder
makes the model from it; the builder is :mod:`wmrdyn.io.urdf_robot`). It keeps what the dynamics needs:

- each link's ``<inertial>``: its mass [kg], its centre of mass [m] and its inertia tensor about the
  centre of mass [kg m^2], both in the link's frame (the inertial origin's rpy already turned into it:
  I_link = R I R^T);
- each link's round shapes (cylinders and spheres, collision and visual) and their origins in the link
  frame, from which a wheel's radius and centre come; boxes and meshes are kept by kind only;
- each joint: its type, parent and child links, its origin (the child frame in the parent's, a 4x4
  homogeneous transform) and its axis (a unit vector in the child frame).

The XML is read by ``yourdfpy`` and xacro expanded by ``xacrodoc`` (the optional extra
``wmrdyn[urdf]``), both imported when a file is first read.

URDF conventions: ``<origin xyz rpy>`` places a child frame in its parent frame with
R = Rz(yaw) Ry(pitch) Rx(roll); a joint's axis is in the joint (= child) frame; units are SI.
"""

from __future__ import annotations

import io
import logging
import os
from dataclasses import dataclass
from xml.etree import ElementTree
from importlib import resources
from pathlib import Path

import numpy as np

__all__ = ["Inertial", "Shape", "Link", "Joint", "Description", "read_urdf", "resolve"]

_EXTRA = "pip install 'wmrdyn[urdf]'"
PACKAGE_PREFIX = "package://wmrdyn/"
"""A source that starts with this names a file shipped in the package (``package://wmrdyn/data/robots/...``)."""


@dataclass(frozen=True)
class Inertial:
    """A link's ``<inertial>``, in the link's frame.

    Attributes
    ----------
    mass : float
        [kg], >= 0.
    com : ndarray, shape (3,)
        The centre of mass [m] in the link frame.
    inertia : ndarray, shape (3, 3)
        The inertia tensor [kg m^2] about the centre of mass, in the link frame's axes.
    """

    mass: float
    com: np.ndarray
    inertia: np.ndarray


@dataclass(frozen=True)
class Shape:
    """One ``<collision>`` or ``<visual>`` geometry of a link.

    Attributes
    ----------
    kind : str
        ``"cylinder"``, ``"sphere"``, ``"box"`` or ``"mesh"``.
    origin : ndarray, shape (4, 4)
        The shape's frame in the link frame (a cylinder's axis is its own z).
    radius : float or None
        [m], for a cylinder or a sphere.
    length : float or None
        [m], for a cylinder.
    collision : bool
        True for a ``<collision>``, False for a ``<visual>``.
    """

    kind: str
    origin: np.ndarray
    radius: float | None
    length: float | None
    collision: bool


@dataclass(frozen=True)
class Link:
    """A link: its name, its ``<inertial>`` (None where the file gives none) and its shapes."""

    name: str
    inertial: Inertial | None
    shapes: tuple[Shape, ...]


@dataclass(frozen=True)
class Joint:
    """A joint: the child link's frame placed in the parent link's frame.

    Attributes
    ----------
    name, type, parent, child : str
        As in the file (type: ``continuous``, ``revolute``, ``prismatic``, ``fixed``, ``floating`` or
        ``planar``).
    origin : ndarray, shape (4, 4)
        The child frame in the parent frame at q = 0.
    axis : ndarray, shape (3,)
        The unit axis in the child frame (URDF's default (1, 0, 0) where the file gives none).
    """

    name: str
    type: str
    parent: str
    child: str
    origin: np.ndarray
    axis: np.ndarray


@dataclass(frozen=True)
class Description:
    """A robot description as a tree: links by name, joints in file order, the root link.

    Attributes
    ----------
    name : str
        The ``<robot name>``.
    links : dict of str to Link
        Every link.
    joints : tuple of Joint
        Every joint, in file order.
    root : str
        The one link that is no joint's child.
    source : str
        Where it was read from (a path, or ``"<string>"``).
    """

    name: str
    links: dict
    joints: tuple
    root: str
    source: str


def resolve(source, folder=None) -> Path:
    """The file that ``source`` names: ``package://wmrdyn/...`` in the installed package, else a path.

    Parameters
    ----------
    source : str or Path
        A path (relative paths against ``folder``) or ``package://wmrdyn/PATH``.
    folder : str or Path, optional
        The folder relative paths are taken from (default: the working directory).
    """
    text = os.fspath(source)
    if text.startswith(PACKAGE_PREFIX):
        return Path(str(resources.files("wmrdyn").joinpath(text[len(PACKAGE_PREFIX) :])))
    if text.startswith("package://"):
        raise ValueError(f"source: only package://wmrdyn/... is resolved without ROS, got {text!r}; give the file's path")
    path = Path(text).expanduser()
    return path if path.is_absolute() or folder is None else Path(folder) / path


def read_urdf(source) -> Description:
    """Read a URDF (or xacro) description into a :class:`Description`.

    Parameters
    ----------
    source : str or Path
        A path to a ``.urdf`` or ``.xacro`` file, ``package://wmrdyn/...`` (a shipped file), or the
        URDF text itself (a string that starts with ``<``).

    Raises
    ------
    ValueError
        A file that cannot be read or parsed, or a tree without one root; one line naming the file.
    ImportError
        Without ``yourdfpy`` (or, for xacro, ``xacrodoc``): install ``wmrdyn[urdf]``.
    """
    text, where, path = _text(source)
    if "xmlns:xacro" in text or where.endswith(".xacro"):
        text = _expand_xacro(text, where, path)
    try:
        import yourdfpy
    except ImportError:
        raise ImportError(f"reading URDF needs yourdfpy: {_EXTRA}") from None
    data = text.encode("utf-8")
    try:  # strictly first: yourdfpy logs a syntax error and reads on, "recovering" what it can
        root = ElementTree.fromstring(data)
    except ElementTree.ParseError as exc:
        raise ValueError(f"{where}: not valid XML ({exc})") from None
    if root.tag != "robot":
        raise ValueError(f"{where}: not a URDF: expected a <robot> element, got <{root.tag}>")
    quiet = logging.getLogger("yourdfpy")
    level = quiet.level
    quiet.setLevel(logging.CRITICAL + 1)  # its warnings would be lines of their own; what matters is reported
    try:
        urdf = yourdfpy.URDF.load(
            io.BytesIO(data),
            build_scene_graph=False,
            build_collision_scene_graph=False,
            load_meshes=False,
            load_collision_meshes=False,
        )
    except Exception as exc:  # yourdfpy's own (a missing attribute, a number that is none)
        raise ValueError(f"{where}: not a readable URDF ({_reason(exc)})") from None
    finally:
        quiet.setLevel(level)
    robot = urdf.robot
    links = {link.name: _link(link) for link in robot.links}
    joints = tuple(_joint(j, where) for j in robot.joints)
    for j in joints:
        for end in (j.parent, j.child):
            if end not in links:
                raise ValueError(f"{where}: joint {j.name!r} names link {end!r}, which the file does not define")
    children = {j.child for j in joints}
    roots = [name for name in links if name not in children]
    if len(roots) != 1:
        raise ValueError(
            f"{where}: expected one root link (a link that is no joint's child), got {len(roots)}: {', '.join(roots) or 'none'}"
        )
    return Description(name=str(robot.name), links=links, joints=joints, root=roots[0], source=where)


def _text(source) -> tuple[str, str, Path | None]:
    """(the XML text, where it came from, the file it was read from or None) of ``source``."""
    if isinstance(source, str) and source.lstrip().startswith("<"):
        return source, "<string>", None
    if not isinstance(source, (str, os.PathLike)):
        raise TypeError(f"source: expected a path or URDF text, got {type(source).__name__}")
    path = resolve(source)
    try:
        return path.read_text(encoding="utf-8"), str(source), path
    except FileNotFoundError:
        raise ValueError(f"source: no such file: {str(source)!r}") from None
    except (OSError, UnicodeDecodeError) as exc:
        raise ValueError(f"source: cannot read {str(source)!r} ({exc})") from None


def _reason(exc: Exception) -> str:
    """An exception of the parsers as ``Type: message``, on one line of at most 300 characters of message."""
    return f"{type(exc).__name__}: {' '.join(str(exc).split())[:300]}"


def _expand_xacro(text: str, where: str, path: Path | None) -> str:
    try:
        from xacrodoc import XacroDoc
    except ImportError:
        raise ImportError(f"reading xacro needs xacrodoc: {_EXTRA}") from None
    try:
        doc = XacroDoc.from_string(text) if path is None else XacroDoc.from_file(str(path))
        return doc.to_urdf_string()
    except Exception as exc:
        raise ValueError(f"{where}: xacro expansion failed ({_reason(exc)})") from None


def _matrix(origin) -> np.ndarray:
    return np.eye(4) if origin is None else np.array(origin, dtype=float)


def _link(link) -> Link:
    inertial = None
    if link.inertial is not None:
        T = _matrix(link.inertial.origin)
        R = T[:3, :3]
        I = np.zeros((3, 3)) if link.inertial.inertia is None else np.array(link.inertial.inertia, dtype=float)
        mass = 0.0 if link.inertial.mass is None else float(link.inertial.mass)
        inertial = Inertial(mass=mass, com=T[:3, 3].copy(), inertia=R @ I @ R.T)  # I_link = R I R^T
    shapes = tuple(_shape(s, True) for s in link.collisions) + tuple(_shape(s, False) for s in link.visuals)
    return Link(name=link.name, inertial=inertial, shapes=tuple(s for s in shapes if s is not None))


def _shape(element, collision: bool) -> Shape | None:
    g = element.geometry
    if g is None:
        return None
    origin = _matrix(element.origin)
    if g.cylinder is not None:
        return Shape("cylinder", origin, float(g.cylinder.radius), float(g.cylinder.length), collision)
    if g.sphere is not None:
        return Shape("sphere", origin, float(g.sphere.radius), None, collision)
    return Shape("box" if g.box is not None else "mesh", origin, None, None, collision)


def _joint(joint, where: str) -> Joint:
    axis = np.array([1.0, 0.0, 0.0]) if joint.axis is None else np.array(joint.axis, dtype=float)
    norm = float(np.linalg.norm(axis))
    if joint.type not in ("fixed", "floating", "planar") and not (np.isfinite(norm) and norm > 0):
        raise ValueError(f"{where}: joint {joint.name!r}: axis must be a nonzero vector, got {axis.tolist()}")
    return Joint(
        name=joint.name,
        type=joint.type,
        parent=joint.parent,
        child=joint.child,
        origin=_matrix(joint.origin),
        axis=axis / norm if norm > 0 else axis,
    )
