"""Robots and states for the wheeled tests: every preset and a few custom layouts, drawn by hypothesis.

Independent references used by several test files live here too: the velocity of a point of the body
from rigid-body kinematics (v_p = v_B + omega x p, with numpy's cross product), not from the wheel rows.
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

import wmrdyn
from wmrdyn import CastorWheel, FixedWheel, SteerableWheel, SwedishWheel, WheeledRobot

PRESETS = ("differential-drive", "mecanum", "omni3", "car-like")
CUSTOM = ("castor-drive", "tricycle", "two-steer", "steer-omni")
ALL = PRESETS + CUSTOM


def point_velocity(xi, p) -> np.ndarray:
    """v_p = v_B + omega x p in B, from 3D cross products: shape (..., 2)."""
    xi = np.asarray(xi, dtype=float)
    p = np.asarray(p, dtype=float)
    v = np.concatenate([xi[..., :2], np.zeros(xi.shape[:-1] + (1,))], axis=-1)
    omega = np.zeros(xi.shape[:-1] + (3,))
    omega[..., 2] = xi[..., 2]
    p3 = np.concatenate([p, np.zeros(p.shape[:-1] + (1,))], axis=-1)
    return (v + np.cross(omega, np.broadcast_to(p3, omega.shape)))[..., :2]


def unit(theta) -> np.ndarray:
    return np.stack([np.cos(theta), np.sin(theta)], axis=-1)


finite = dict(allow_nan=False, allow_infinity=False)


@st.composite
def chassis(draw, centred=False):
    m = draw(st.floats(1.0, 30.0, **finite))
    inertia = draw(st.floats(0.05, 2.0, **finite))
    c = (0.0, 0.0) if centred else (draw(st.floats(-0.2, 0.2, **finite)), draw(st.floats(-0.2, 0.2, **finite)))
    return wmrdyn.RigidBody(m, inertia, c)


@st.composite
def wheel_options(draw):
    return dict(
        wheel_mass=draw(st.floats(0.0, 2.0, **finite)),
        wheel_spin_inertia=draw(st.floats(0.0, 0.02, **finite)),
        wheel_yaw_inertia=draw(st.floats(0.0, 0.01, **finite)),
    )


def make(kind: str, body, R=0.07, opts=None) -> WheeledRobot:
    """One robot of each kind; ``opts`` are the preset wheel keywords."""
    opts = opts or {}
    w = dict(
        mass=opts.get("wheel_mass", 0.0), spin_inertia=opts.get("wheel_spin_inertia", 0.0), yaw_inertia=opts.get("wheel_yaw_inertia", 0.0)
    )
    if kind == "differential-drive":
        return wmrdyn.DifferentialDrive(body, R, 0.21, **opts)
    if kind == "mecanum":
        return wmrdyn.Mecanum(body, R, 0.23, 0.17, **opts)
    if kind == "omni3":
        return wmrdyn.Omni3(body, R, 0.19, **opts)
    if kind == "car-like":
        return wmrdyn.CarLike(body, R, 0.55, 0.2, **opts)
    if kind == "castor-drive":  # (2, 0): two fixed driven wheels and a castor
        return WheeledRobot(
            body, [FixedWheel((0.02, 0.2), 0.0, R, **w), FixedWheel((0.02, -0.2), 0.0, R, **w), CastorWheel((-0.25, 0.01), 0.3, 0.03, 0.04)]
        )
    if kind == "tricycle":  # (1, 1): two fixed passive rear wheels, a driven steerable front wheel
        return WheeledRobot(
            body,
            [
                FixedWheel((0.0, 0.2), 0.0, R, driven=False, **w),
                FixedWheel((0.0, -0.2), 0.0, R, driven=False, **w),
                SteerableWheel((0.5, 0.0), 0.0, R, **w),
            ],
        )
    if kind == "two-steer":  # (1, 2): two driven steerable wheels and a castor
        return WheeledRobot(
            body,
            [
                SteerableWheel((0.3, 0.05), 0.1, R, **w),
                SteerableWheel((-0.3, -0.05), -0.2, R, **w),
                CastorWheel((0.0, 0.25), 0.0, 0.03, 0.03),
            ],
        )
    if kind == "steer-omni":  # (2, 1): a driven steerable wheel and two driven omni wheels
        return WheeledRobot(
            body,
            [
                SteerableWheel((0.3, 0.0), 0.0, R, **w),
                SwedishWheel((-0.2, 0.2), 0.4, R, 0.0, **w),
                SwedishWheel((-0.2, -0.2), -0.4, R, 0.3, **w),
            ],
        )
    raise KeyError(kind)


@st.composite
def robots(draw, kinds=ALL):
    kind = draw(st.sampled_from(kinds))
    R = draw(st.floats(0.03, 0.15, **finite))
    return make(kind, draw(chassis()), R, draw(wheel_options()))


@st.composite
def states(draw, robot: WheeledRobot):
    """(xi admissible, wheel torques, steering, steering rates, tau) for ``robot``."""
    k = robot.steering_size
    s = np.array(draw(st.lists(st.floats(-0.6, 0.6, **finite), min_size=k, max_size=k)))
    s_dot = np.array(draw(st.lists(st.floats(-1.5, 1.5, **finite), min_size=k, max_size=k)))
    eta_m = np.array(draw(st.lists(st.floats(-2.0, 2.0, **finite), min_size=robot.degree_of_mobility, max_size=robot.degree_of_mobility)))
    xi = robot.mobility_matrix(s if k else None) @ eta_m
    w = np.array(draw(st.lists(st.floats(-3.0, 3.0, **finite), min_size=robot.n_inputs, max_size=robot.n_inputs)))
    tau = np.array(draw(st.lists(st.floats(-2.0, 2.0, **finite), min_size=3, max_size=3)))
    return xi, w, (s if k else None), (s_dot if k else None), tau
