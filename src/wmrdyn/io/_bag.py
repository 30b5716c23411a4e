"""The reader behind :meth:`wmrdyn.Log.from_bag`: a bag's messages to stamped arrays, through ``rosbags``.

rosbags separates the reader (``AnyReader``), the type store and the deserialization; this module takes
the reader's messages and knows only the mapping from the standard messages to the model's quantities
(see :mod:`wmrdyn.io.log`). Every refusal is one ``ValueError`` naming the topic and the time.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from dataclasses import dataclass

ROLES = ("odometry", "joints", "command", "imu")
"""The topics a bag's log is made of, by role (the keys of ``topics=``)."""

MESSAGE_TYPES = {
    "odometry": ("nav_msgs/msg/Odometry",),
    "joints": ("sensor_msgs/msg/JointState",),
    "command": ("geometry_msgs/msg/Twist", "geometry_msgs/msg/TwistStamped"),
    "imu": ("sensor_msgs/msg/Imu",),
}
"""The message types each role takes (ROS 2 names; a ROS 1 bag's ``nav_msgs/Odometry`` is the same type)."""


@dataclass
class _Stream:
    """One topic's messages: their stamps and values (rows)."""

    topic: str
    stamps: np.ndarray
    values: dict[str, np.ndarray]
    hold: bool = False  # commands: zero-order hold, not interpolated, not used for the grid
    names: tuple[str, ...] | None = None  # the joints, for a JointState stream


_MAX_MESSAGES = 10_000_000  # per topic: beyond it a log is not one run


def _rosbags():
    try:
        from rosbags.highlevel import AnyReader
        from rosbags.typesys import Stores, get_typestore
    except ImportError:
        raise ImportError("Log.from_bag needs rosbags, in the extra wmrdyn[ros]: pip install 'wmrdyn[ros]'") from None
    return AnyReader, get_typestore(Stores.ROS2_HUMBLE)


def _bag_paths(path: Path) -> list[Path]:
    if not path.exists():
        raise ValueError(f"{path}: no such bag")
    if path.is_file() and path.suffix in (".db3", ".mcap") and (path.parent / "metadata.yaml").is_file():
        return [path.parent]  # a rosbag2 storage file in its folder: the folder is the bag
    return [path]


def read_bag(path: Path, topics, frames, wheels) -> tuple[dict[str, _Stream], float]:
    """Each role's stream of the bag at ``path`` (stamps [s] from the odometry's first, and values, checked) and that
    first stamp [s]; see :meth:`Log.from_bag`."""
    unknown = sorted(set(topics) - set(ROLES))
    if unknown:
        raise ValueError(f"topics: unknown role {unknown[0]!r} (expected some of {', '.join(ROLES)})")
    frames = _checked_frames(frames)
    AnyReader, store = _rosbags()
    paths = _bag_paths(path)
    try:
        reader = AnyReader(paths, default_typestore=store)
        reader.open()
    except Exception as exc:  # rosbags' own errors (not a bag, a damaged index, an unknown storage)
        raise ValueError(f"{path}: cannot read it as a ROS bag ({type(exc).__name__}: {str(exc)[:200]})") from None
    try:
        chosen = _choose_topics(reader, topics, path)
        streams = {role: _read_topic(reader, chosen[role], role, frames, wheels) for role in ROLES if role in chosen}
        t0 = int(streams["odometry"].stamps[0])
        for s in streams.values():
            _check_time(s, t0)
            s.stamps = 1e-9 * (s.stamps - t0).astype(float)
        return streams, 1e-9 * t0
    finally:
        reader.close()


def _checked_frames(frames):
    if frames is None:
        return None
    out = {}
    for name, pose in dict(frames).items():
        try:
            x, y, yaw = (float(v) for v in pose)
        except (TypeError, ValueError):
            raise ValueError(f"frames: {name!r}: expected the pose (x [m], y [m], yaw [rad]) of B in that frame, got {pose!r}") from None
        if not all(math.isfinite(v) for v in (x, y, yaw)):
            raise ValueError(f"frames: {name!r}: expected finite numbers, got {pose!r}")
        out[str(name)] = (x, y, yaw)
    return out


def _choose_topics(reader, topics, path):
    by_topic = {}
    for c in reader.connections:
        by_topic.setdefault(c.topic, []).append(c)
    listing = ", ".join(f"{t} ({cs[0].msgtype})" for t, cs in sorted(by_topic.items())) or "none"
    chosen = {}
    for role in ROLES:
        types = MESSAGE_TYPES[role]
        if role in topics:
            name = topics[role]
            if name not in by_topic:
                raise ValueError(f"topic {name}: not in the bag {path} (its topics: {listing[:300]})")
            msgtype = by_topic[name][0].msgtype
            if msgtype not in types:
                raise ValueError(f"topic {name}: its messages are {msgtype}, expected {' or '.join(types)} for the {role}")
            chosen[role] = by_topic[name]
            continue
        found = [t for t, cs in sorted(by_topic.items()) if cs[0].msgtype in types]
        if len(found) > 1:
            raise ValueError(f"topics: the bag has {len(found)} topics of {types[0]} ({', '.join(found)}): name the {role} one, "
                             f"topics={{'{role}': ...}}")  # fmt: skip
        if found:
            chosen[role] = by_topic[found[0]]
        elif role == "odometry":
            raise ValueError(f"topic (odometry): the bag {path} has no nav_msgs/Odometry topic (its topics: {listing[:300]})")
    return chosen


def _stamp(msg, timestamp: int) -> int:
    """The message's time [ns]: its header's stamp, else its time of record."""
    header = getattr(msg, "header", None)
    if header is not None:
        return int(header.stamp.sec) * 1_000_000_000 + int(header.stamp.nanosec)
    return int(timestamp)


def _yaw(q) -> float:
    return math.atan2(2.0 * (q.w * q.z + q.x * q.y), 1.0 - 2.0 * (q.y * q.y + q.z * q.z))


def _read_topic(reader, conns, role, frames, wheels) -> _Stream:
    topic = conns[0].topic
    stamps, rows = [], []
    names = None
    first = None
    for conn, timestamp, raw in reader.messages(connections=conns):
        if len(stamps) >= _MAX_MESSAGES:
            raise ValueError(f"topic {topic}: more than {_MAX_MESSAGES} messages: split the run")
        try:
            msg = reader.deserialize(raw, conn.msgtype)
        except Exception as exc:
            at = "" if first is None else f" at t = {1e-9 * (timestamp - first):.6g} s"
            raise ValueError(f"topic {topic}: message {len(stamps)}{at} cannot be decoded ({type(exc).__name__})") from None
        stamp = _stamp(msg, timestamp)
        first = stamp if first is None else first
        where = f"topic {topic}: at t = {1e-9 * (stamp - first):.6g} s (message {len(stamps)})"
        if role == "odometry":
            rows.append(_odometry(msg, frames, where))
        elif role == "joints":
            if names is None:
                names, index = _match_joints(list(msg.name), wheels, where)
            rows.append(_joints(msg, names, index, where))
        elif role == "command":
            tw = msg.twist if hasattr(msg, "twist") and hasattr(msg.twist, "linear") else msg
            rows.append((tw.linear.x, tw.linear.y, tw.angular.z))
        else:
            rows.append((msg.angular_velocity.z,))
        stamps.append(stamp)
    if not stamps:
        raise ValueError(f"topic {topic}: no messages in the bag (the {role} topic is empty)")
    arr = np.asarray(rows, dtype=float)
    stamps = np.asarray(stamps, dtype=np.int64)  # [ns]; made seconds from the odometry's first stamp by read_bag
    if role == "joints":  # a field left empty in every message is not logged; one left empty in some is refused below
        n = len(names)
        empty = [np.isnan(arr[:, j * n : (j + 1) * n]).all() for j in range(3)]
        arr = np.where(np.repeat(empty, n)[None, :], 0.0, arr)
    bad = np.flatnonzero(~np.isfinite(arr).all(axis=1))
    if bad.size:
        raise ValueError(
            f"topic {topic}: a non-finite value at t = {1e-9 * (stamps[bad[0]] - stamps[0]):.6g} s (message {bad[0]}), {bad.size} such"
        )
    if role == "odometry":
        pose = arr[:, :3].copy()
        pose[:, 2] = np.unwrap(pose[:, 2])
        values = {"pose": pose, "velocity": arr[:, 3:]}
    elif role == "joints":
        keys = ("wheel_angles", "wheel_rates", "wheel_torques")
        values = {key: arr[:, j * n : (j + 1) * n] for j, key in enumerate(keys) if not empty[j]}
    elif role == "command":
        values = {"command": arr}
    else:
        values = {"yaw_rate": arr}
    return _Stream(topic=topic, stamps=stamps, values=values, hold=(role == "command"), names=None if names is None else tuple(names))


def _odometry(msg, frames, where):
    p, q = msg.pose.pose.position, msg.pose.pose.orientation
    lin, ang = msg.twist.twist.linear, msg.twist.twist.angular
    x, y, psi = p.x, p.y, _yaw(q)
    vx, vy, w = lin.x, lin.y, ang.z
    if frames is not None:
        child = msg.child_frame_id
        if child not in frames:
            raise ValueError(f"{where}: child_frame_id {child!r} is not in frames= (known: {', '.join(frames) or 'none'}): "
                             "say where B is in that frame")  # fmt: skip
        bx, by, yaw = frames[child]
        # v_B = v_O + omega x p_B (in O's axes), then rotated into B's axes (B turned by yaw from O)
        vbx, vby = vx - w * by, vy + w * bx
        c, s = math.cos(yaw), math.sin(yaw)
        vx, vy = c * vbx + s * vby, -s * vbx + c * vby
        # the pose of B: x_B = x_O + R(psi_O) p_B, psi_B = psi_O + yaw
        cp, sp = math.cos(psi), math.sin(psi)
        x, y, psi = x + cp * bx - sp * by, y + sp * bx + cp * by, psi + yaw
    return (x, y, psi, vx, vy, w)


def _match_joints(present, wheels, where):
    if wheels is None:
        if not present:
            raise ValueError(f"{where}: the JointState names no joints")
        return tuple(present), list(range(len(present)))
    index = []
    for wheel in wheels:
        if wheel in present:
            index.append(present.index(wheel))
            continue
        words = [k for k, name in enumerate(present) if wheel.lower() in _words(name)]
        if len(words) != 1:
            how = "no joint matches" if not words else f"{len(words)} joints match ({', '.join(present[k] for k in words)})"
            raise ValueError(f"{where}: {how} the wheel {wheel!r} (its joints: {', '.join(present) or 'none'}); give wheels=[joint names]")
        index.append(words[0])
    if len(set(index)) != len(index):
        raise ValueError(f"{where}: two wheels match the same joint ({', '.join(present[k] for k in index)}); give wheels=[joint names]")
    return tuple(present[k] for k in index), index


def _words(name: str) -> set[str]:
    import re

    return set(re.split(r"[^a-z0-9]+", name.lower()))


def _joints(msg, names, index, where):
    present = list(msg.name)
    if present and [present[k] if k < len(present) else None for k in index] != list(names):
        try:
            index = [present.index(n) for n in names]
        except ValueError:
            missing = [n for n in names if n not in present]
            raise ValueError(f"{where}: the joint {missing[0]!r} is missing from this JointState (it names {', '.join(present)})") from None
    out = []
    for field in ("position", "velocity", "effort"):
        values = np.asarray(getattr(msg, field), dtype=float)
        if values.size == 0:
            out.extend([math.nan] * len(index))
        elif values.size != len(present):
            raise ValueError(f"{where}: {field} has {values.size} entries for {len(present)} joints")
        else:
            out.extend(values[index])
    return out


def _check_time(stream: _Stream, t0: float) -> None:
    d = np.diff(stream.stamps)
    bad = np.flatnonzero(d <= 0)
    if bad.size:
        k = int(bad[0])
        what = "goes back in time" if d[k] < 0 else "repeats a stamp"
        raise ValueError(f"topic {stream.topic}: time {what} at t = {1e-9 * (stream.stamps[k + 1] - t0):.6g} s (message {k + 1}: "
                         f"stamp {1e-9 * stream.stamps[k + 1]:.9f} s after {1e-9 * stream.stamps[k]:.9f} s)")  # fmt: skip
    if stream.stamps.size < 2 and not stream.hold:
        raise ValueError(
            f"topic {stream.topic}: only one message (at t = {1e-9 * (stream.stamps[0] - t0):.6g} s); a log needs a run of them"
        )
