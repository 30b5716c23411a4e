"""Bags written from simulations, as a robot's drivers would record them: for tests/test_log.py and test_replay.py.

A differential drive is simulated at 1 ms; its drivers publish, each on its own clock phase:

- ``/odom`` (nav_msgs/Odometry) at 100 Hz, in a child frame ``base_footprint`` set off from B (a frame
  offset), its twist with white noise;
- ``/joint_states`` (sensor_msgs/JointState) at 200 Hz, stamped ``offset`` s after the odometry (a time
  offset between topics), wheel angles and rates with noise, efforts exact (the commanded torques);
- ``/imu`` (sensor_msgs/Imu) at 200 Hz, yaw rate with noise; ``/cmd_vel`` (geometry_msgs/Twist) at 10 Hz
  (the run's commands where it has them, :func:`simulate_controlled`; else its velocity);

and a share of the messages is dropped.

:func:`simulate_controlled` is a run under a velocity PID that follows a profile of commands, each held for
a while: one simulation per command, with the controller's own constant reference and its states carried
on (the public API alone, independent of :func:`wmrdyn.replay`'s own way of doing it).
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass, field
from pathlib import Path
from types import SimpleNamespace

import numpy as np

import wmrdyn
from wmrdyn.identification import multisine

FOOTPRINT = (0.08, 0.02, 0.15)  # the odometry child frame's pose in B: x [m], y [m], yaw [rad]
WHEEL_JOINTS = ("wheel_left_joint", "wheel_right_joint")


def b_in_footprint(offset=FOOTPRINT):
    """The pose of B in the child frame whose pose in B is ``offset``: the value of ``frames=``."""
    ox, oy, oyaw = offset
    c, s = math.cos(oyaw), math.sin(oyaw)
    return (-(c * ox + s * oy), -(-s * ox + c * oy), -oyaw)


def robot(scale: float = 1.0):
    """The differential drive of the fixtures (chassis mass and inertia times ``scale``)."""
    return wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0 * scale, 0.3 * scale, (0.06, 0.02)), 0.08, 0.2,
                                    wheel_mass=0.6, wheel_spin_inertia=0.004, wheel_yaw_inertia=0.002)  # fmt: skip


def simulate(duration=12.0, seed=1, dd=None):
    """A run of the fixture robot under multisine wheel torques, sampled at 1 ms (NumPy twin)."""
    dd = robot() if dd is None else dd
    torques = multisine(duration, [0.6, 0.6], offset=[0.1, 0.1], name="wheel_torques", seed=seed)
    return wmrdyn.simulate(dd, duration=duration, dt=1e-3, wheel_torques=torques, backend="numpy", progress=False)


GAINS = dict(kp=(30.0, 30.0, 3.0), ki=(20.0, 20.0, 2.0), kd=(0.3, 0.3, 0.03), derivative_bandwidth=30.0)
"""The velocity PID of :func:`simulate_controlled` (a bandwidth of about 2.5 rad/s on u and r)."""


def velocity_pid(model=None, **gains):
    """The fixtures' velocity PID, designed on ``model`` (default the fixture robot)."""
    from wmrdyn.control import VelocityPID

    return VelocityPID(model=robot() if model is None else model, **{**GAINS, **gains})


def command_profile(duration, seed=2, hold=0.5):
    """Commands (u [m/s], 0, r [rad/s]), each held for ``hold`` s: (K, 3), u in [0.2, 0.8], r in [-1, 1]."""
    rng = np.random.default_rng(seed)
    n = int(round(duration / hold))
    return np.column_stack([rng.uniform(0.2, 0.8, n), np.zeros(n), rng.uniform(-1.0, 1.0, n)])


def simulate_controlled(duration=6.0, seed=2, dd=None, controller=None, hold=0.5, dt=1e-3, backend="numpy"):
    """A run of ``dd`` (default the fixture robot) under ``controller`` (default :func:`velocity_pid` on it) following
    :func:`command_profile`, sampled every ``dt``: a namespace with ``t``, ``pose``, ``velocity``, ``extra`` (the
    trajectory's, concatenated) and ``command`` (T, 3), the command in force at each sample (a sample at a change
    has the new one)."""
    dd = robot() if dd is None else dd
    pid = velocity_pid(dd) if controller is None else controller
    cmds = command_profile(duration, seed, hold)
    steps = int(round(hold / dt))
    pose, velocity, z = np.zeros(3), np.zeros(3), pid.initial_state
    parts = []
    for k, cmd in enumerate(cmds):
        law = dataclasses.replace(pid, reference=tuple(float(c) for c in cmd), initial=z)
        traj = wmrdyn.simulate(dd, duration=hold, dt=dt, pose=pose, velocity=velocity, backend=backend, progress=False,
                               **{pid.input_name: law})  # fmt: skip
        keep = slice(0 if k == 0 else 1, steps + 1)
        parts.append((traj.t[keep] + k * hold, traj.pose[keep], traj.velocity[keep],
                      {key: v[keep] for key, v in traj.extra.items() if np.ndim(v) == 2 and len(v) == steps + 1},
                      np.repeat(cmd[None], steps + (k == 0), axis=0)))  # fmt: skip
        pose, velocity = traj.pose[-1], traj.velocity[-1]
        z = traj.extra["controller_state"][-1] if pid.n_states else z
    extra = {key: np.concatenate([p[3][key] for p in parts]) for key in parts[0][3]}
    command = np.concatenate([p[4] for p in parts])
    command[steps : len(cmds) * steps : steps] = cmds[1:]  # a sample at a change has the new command (the hold starts there)
    return SimpleNamespace(t=np.concatenate([p[0] for p in parts]), pose=np.concatenate([p[1] for p in parts]),
                           velocity=np.concatenate([p[2] for p in parts]), extra=extra, command=command)  # fmt: skip


@dataclass
class Recording:
    """What the drivers publish, before writing: stamps [s] and values per topic."""

    odom: dict = field(default_factory=dict)
    joints: dict = field(default_factory=dict)
    imu: dict = field(default_factory=dict)
    cmd: dict = field(default_factory=dict)


def record(run, *, noise=1e-3, wheel_noise=1e-3, offset=0.004, drop=0.01, seed=0, start=1_700_000_000.0,
           footprint=FOOTPRINT) -> Recording:  # fmt: skip
    """The messages of ``run`` (a 1 ms trajectory): sampled, set off in frame and time, noisy, some dropped."""
    rng = np.random.default_rng(seed)
    t = run.t
    ms = np.rint(t * 1000).astype(int)
    x, y, psi = run.pose.T
    u, v, r = run.velocity.T
    ox, oy, oyaw = footprint
    rec = Recording()

    def keep(index):
        return index[rng.random(index.size) >= drop] if drop else index

    k = keep(np.flatnonzero(ms % 10 == 0))  # 100 Hz
    # the child frame O at p_O in B: v_O = v_B + r x p_O (B's axes), then in O's axes
    vox, voy = u[k] - r[k] * oy, v[k] + r[k] * ox
    c, s = math.cos(oyaw), math.sin(oyaw)
    twist = np.column_stack([c * vox + s * voy, -s * vox + c * voy, r[k]]) + noise * rng.standard_normal((k.size, 3))
    cp, sp = np.cos(psi[k]), np.sin(psi[k])
    pose = np.column_stack([x[k] + cp * ox - sp * oy, y[k] + sp * ox + cp * oy, psi[k] + oyaw])
    rec.odom = dict(t=start + t[k], pose=pose, twist=twist)
    k = keep(np.flatnonzero(ms % 5 == round(offset * 1000) % 5))  # 200 Hz, set off by offset (modulo 5 ms)
    rates = run.extra["wheel_rates"][k] + wheel_noise * rng.standard_normal((k.size, 2))
    angles = np.cumsum(run.extra["wheel_rates"], axis=0)[k] * 1e-3 + wheel_noise * 1e-2 * rng.standard_normal((k.size, 2))
    rec.joints = dict(t=start + t[k], position=angles, velocity=rates, effort=run.extra["wheel_torques"][k])
    k = keep(np.flatnonzero(ms % 5 == 2))
    rec.imu = dict(t=start + t[k], yaw_rate=r[k] + noise * rng.standard_normal(k.size))
    k = np.flatnonzero(ms % 100 == 0)
    commanded = getattr(run, "command", None)
    rec.cmd = dict(t=start + t[k], twist=commanded[k] if commanded is not None else np.column_stack([u[k], v[k], r[k]]))
    return rec


def _time(types, seconds):
    sec = int(math.floor(seconds))
    return types["builtin_interfaces/msg/Time"](sec=sec, nanosec=int(round((seconds - sec) * 1e9)) % 1_000_000_000)


def _header(types, ros1, seconds, frame, seq=0):
    H = types["std_msgs/msg/Header"]
    if ros1:
        return H(seq=seq, stamp=_time(types, seconds), frame_id=frame)
    return H(stamp=_time(types, seconds), frame_id=frame)


def messages(rec: Recording, types, ros1=False, child_frame="base_footprint", topics=None):
    """(topic, msgtype, time of record [s], message) in the order of record (the odometry's ``recorded`` times
    where it has them, else its stamps)."""
    T = types
    V3, Q, P = T["geometry_msgs/msg/Vector3"], T["geometry_msgs/msg/Quaternion"], T["geometry_msgs/msg/Point"]
    Tw = T["geometry_msgs/msg/Twist"]
    names = topics or {"odom": "/odom", "joints": "/joint_states", "imu": "/imu", "cmd": "/cmd_vel"}
    out = []
    o = rec.odom
    for k, stamp in enumerate(o.get("t", ())):
        px, py, yaw = o["pose"][k]
        pose = T["geometry_msgs/msg/Pose"](
            position=P(x=px, y=py, z=0.0), orientation=Q(x=0.0, y=0.0, z=math.sin(yaw / 2), w=math.cos(yaw / 2))
        )
        tw = Tw(linear=V3(x=o["twist"][k, 0], y=o["twist"][k, 1], z=0.0), angular=V3(x=0.0, y=0.0, z=o["twist"][k, 2]))
        msg = T["nav_msgs/msg/Odometry"](
            header=_header(T, ros1, stamp, "odom", k), child_frame_id=child_frame,
            pose=T["geometry_msgs/msg/PoseWithCovariance"](pose=pose, covariance=np.zeros(36)),
            twist=T["geometry_msgs/msg/TwistWithCovariance"](twist=tw, covariance=np.zeros(36)))  # fmt: skip
        out.append((names["odom"], "nav_msgs/msg/Odometry", o.get("recorded", o["t"])[k], msg))
    j = rec.joints
    for k, stamp in enumerate(j.get("t", ())):
        msg = T["sensor_msgs/msg/JointState"](
            header=_header(T, ros1, stamp, "", k), name=list(WHEEL_JOINTS),
            position=np.asarray(j["position"][k], dtype=float), velocity=np.asarray(j["velocity"][k], dtype=float),
            effort=np.asarray(j["effort"][k], dtype=float))  # fmt: skip
        out.append((names["joints"], "sensor_msgs/msg/JointState", stamp, msg))
    m = rec.imu
    for k, stamp in enumerate(m.get("t", ())):
        msg = T["sensor_msgs/msg/Imu"](
            header=_header(T, ros1, stamp, "imu_link", k), orientation=Q(x=0.0, y=0.0, z=0.0, w=1.0),
            orientation_covariance=np.zeros(9), angular_velocity=V3(x=0.0, y=0.0, z=m["yaw_rate"][k]),
            angular_velocity_covariance=np.zeros(9), linear_acceleration=V3(x=0.0, y=0.0, z=9.81),
            linear_acceleration_covariance=np.zeros(9))  # fmt: skip
        out.append((names["imu"], "sensor_msgs/msg/Imu", stamp, msg))
    c = rec.cmd
    for k, stamp in enumerate(c.get("t", ())):
        msg = Tw(linear=V3(x=c["twist"][k, 0], y=c["twist"][k, 1], z=0.0), angular=V3(x=0.0, y=0.0, z=c["twist"][k, 2]))
        out.append((names["cmd"], "geometry_msgs/msg/Twist", stamp, msg))
    out.sort(key=lambda m: m[2])
    return out


def write(path: Path, rec: Recording, *, kind="mcap", empty=(), stamps_ns=None, compress=False, **options) -> Path:
    """Write ``rec`` to a bag at ``path``: ``kind`` "mcap" or "sqlite3" (rosbag2) or "ros1"; topics in
    ``empty`` are declared with no messages; ``compress``: a rosbag2's storage file compressed whole (zstd)."""
    from rosbags.typesys import Stores, get_typestore

    ros1 = kind == "ros1"
    store = get_typestore(Stores.ROS1_NOETIC if ros1 else Stores.ROS2_HUMBLE)
    msgs = messages(rec, store.types, ros1=ros1, **options)
    if ros1:
        from rosbags.rosbag1 import Writer

        writer = Writer(path)
    else:
        from rosbags.rosbag2 import StoragePlugin, Writer

        writer = Writer(path, version=9, storage_plugin=StoragePlugin.MCAP if kind == "mcap" else StoragePlugin.SQLITE3)
        if compress:
            from rosbags.rosbag2.enums import CompressionFormat, CompressionMode

            writer.set_compression(CompressionMode.FILE, CompressionFormat.ZSTD)
    with writer:
        conns = {}
        for topic, msgtype, _, _ in msgs:
            if topic not in conns:
                conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
        for topic, msgtype in empty:
            conns[topic] = writer.add_connection(topic, msgtype, typestore=store)
        serialize = store.serialize_ros1 if ros1 else store.serialize_cdr
        for topic, msgtype, stamp, msg in msgs:
            writer.write(conns[topic], int(round(stamp * 1e9)), serialize(msg, msgtype))
    return path
