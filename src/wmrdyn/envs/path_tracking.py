"""``wmrdyn/PathTracking-v0``: a car-like robot on tyres follows a reference path at speed.

The car (10 kg, wheelbase 0.5 m, wheels of 0.08 m radius, rear-wheel drive, Ackermann steering behind a steering servo,
:class:`~wmrdyn.LinearTyre` with a friction limit) follows the path y = A sin(2 pi x / lambda) for
x from 0 to 20 m, with A from 0.3 to 1 m and lambda from 10 to 20 m, at a reference speed v_ref from 2
to 3.5 m/s. It starts near the path's start (0.2 m off it at most, 0.1 rad off its tangent), rolling
at 50-100 % of v_ref.

- **Action** (2,) in [-1, 1]: the drive torque (times 2 N m, on each rear wheel) and the steering
  command (times 0.5 rad, the servo's lock; :class:`~wmrdyn.SteeringServo` with a 0.05 s lag and 6 rad/s).
- **Observation** (20,): three points of the path, 1, 2 and 3 m ahead (in x) of the closest point, in B
  [m] (6); the cross-track error e [m] (left of the path positive) and the heading error
  psi - theta_path [rad]; the body velocity (u, v, r); the speed error u - v_ref and v_ref [m/s]; the
  steering state delta [rad]; the rear wheel rates [rad/s] (2); the rear wheels' slip ratios (2) and
  the front wheels' slip angles [rad] (2).
- **Reward**: the progress along x [m] in the step, minus (|e| + 0.2 |u - v_ref|) times the action's
  0.05 s, plus 5 on success and minus 5 on leaving the path.
- **Termination**: success when the closest point reaches x = 20 m; failure when |e| > 1.5 m.
- **Truncation**: after 300 actions (15 s).
- **Physics**: RK4 at dt = 0.0025 s, 20 steps per action (20 actions per second). The tyres'
  low-speed blend is 0.5 m/s (``min_speed``) and the wheels' spin inertia 0.01 kg m^2 (motor and gear
  included), which keeps the stable explicit step above 3.3e-3 s for every draw, so RK4 is stable.
- **Randomized** (defaults): mass 9-12 kg, yaw inertia 0.3-0.5 kg m^2, friction coefficient 0.6-1.0,
  cornering stiffness 6-10 per unit load.
"""

from __future__ import annotations

import numpy as np

from ..model.body import RigidBody
from ..wheeled.drives import CarLike
from ..wheeled.servo import SteeringServo
from ..wheeled.tyres import LinearTyre
from .core import Task, WheeledEnv, WheeledVectorEnv, wrap_angle

__all__ = ["PathTrackingTask", "PathTrackingEnv", "PathTrackingVectorEnv", "closest_point"]

WHEEL_RADIUS, WHEELBASE, HALF_TRACK = 0.08, 0.5, 0.2
MAX_TORQUE, MAX_STEER, PATH_LENGTH = 2.0, 0.5, 20.0
LOOK_AHEAD = (1.0, 2.0, 3.0)


def _path(x, amplitude, wavelength):
    """The path's point y(x), slope y'(x) and curvature term y''(x)."""
    k = 2 * np.pi / wavelength
    return amplitude * np.sin(k * x), amplitude * k * np.cos(k * x), -amplitude * k * k * np.sin(k * x)


def closest_point(x0, p, amplitude, wavelength, iterations: int = 4):
    """The abscissa x [m] of the path's point closest to ``p`` (n, 2) [m], by Newton's method on
    |(x, y(x)) - p|^2 from ``x0`` (n,) (the previous closest point).

    Parameters
    ----------
    x0 : ndarray, shape (n,)
        The start [m].
    p : ndarray, shape (n, 2)
        The points [m] in I.
    amplitude, wavelength : ndarray, shape (n,)
        A and lambda [m] of each path.
    iterations : int
        Newton steps (default 4).
    """
    x = np.array(x0, dtype=float)
    for _ in range(iterations):
        y, dy, ddy = _path(x, amplitude, wavelength)
        g = (x - p[:, 0]) + (y - p[:, 1]) * dy
        h = 1.0 + dy * dy + (y - p[:, 1]) * ddy
        x = x - g / np.maximum(h, 0.1)
    return x


class PathTrackingTask(Task):
    """The task (see the module): a car-like robot on tyres follows a sine path at speed."""

    parameters = {"mass": 10.0, "inertia": 0.4, "friction": 0.8, "cornering_stiffness": 8.0}
    randomization = {"mass": (9.0, 12.0), "inertia": (0.3, 0.5), "friction": (0.6, 1.0), "cornering_stiffness": (6.0, 10.0)}
    dt, steps_per_action, max_steps = 0.0025, 20, 300
    method = "rk4"  # within the stable step of every draw (min_speed 0.5 m/s, heavy wheel spins); see the module
    resumed = ("wheel_rates", "steering")
    observation_names = ("ahead_1_x_B", "ahead_1_y_B", "ahead_2_x_B", "ahead_2_y_B", "ahead_3_x_B", "ahead_3_y_B",
                         "cross_track_error", "heading_error", "u", "v", "r", "speed_error", "reference_speed",
                         "steering", "wheel_rate_rear_left", "wheel_rate_rear_right", "slip_ratio_rear_left",
                         "slip_ratio_rear_right", "slip_angle_front_left", "slip_angle_front_right")  # fmt: skip
    action_names = ("drive", "steer")

    def draw_episode(self, rng, params):
        v_ref = rng.uniform(2.0, 3.5)
        return {"amplitude": rng.uniform(0.3, 1.0), "wavelength": rng.uniform(10.0, 20.0), "speed": v_ref,
                "offset": rng.uniform(-0.2, 0.2), "heading": rng.uniform(-0.1, 0.1), "u0": v_ref * rng.uniform(0.5, 1.0)}  # fmt: skip

    def robot(self, params):
        chassis = RigidBody(params["mass"], params["inertia"], np.stack([0 * params["mass"] + 0.25, 0 * params["mass"]], -1))
        tyre = LinearTyre(10.0, params["cornering_stiffness"], friction=params["friction"], min_speed=0.5)
        servo = SteeringServo(0.05, 6.0, angle_limit=MAX_STEER)
        return CarLike(chassis, WHEEL_RADIUS, WHEELBASE, HALF_TRACK, wheel_mass=0.3, wheel_spin_inertia=1e-2,
                       ground=tyre, servo=servo)  # fmt: skip

    def start(self, episode, params):
        n = len(episode["speed"])
        theta = np.arctan(_path(0.0, episode["amplitude"], episode["wavelength"])[1])
        pose = np.column_stack([-np.sin(theta) * episode["offset"], np.cos(theta) * episode["offset"], theta + episode["heading"]])
        velocity = np.column_stack([episode["u0"], np.zeros((n, 2))])
        state = {"pose": pose, "velocity": velocity, "wheel_rates": np.repeat(episode["u0"][:, None] / WHEEL_RADIUS, 4, 1),
                 "steering": np.zeros((n, 1)), "slip": np.zeros((n, 4))}  # fmt: skip
        state["path_x"] = closest_point(np.zeros(n), pose[:, :2], episode["amplitude"], episode["wavelength"])
        return state

    def inputs(self, action, params):
        return {"wheel_torques": np.repeat(MAX_TORQUE * action[:, :1], 2, 1), "steering_commands": MAX_STEER * action[:, 1:]}

    def measure(self, run, state):
        slip = np.column_stack([run.extra["slip_ratios"][:, -1, :2], run.extra["slip_angles"][:, -1, 2:]])
        return {"pose": run.final_pose, "velocity": run.final_velocity, "wheel_rates": run.extra["wheel_rates"][:, -1],
                "steering": run.extra["steering"][:, -1], "slip": slip}  # fmt: skip

    def observe(self, state, episode, params):
        A, lam = episode["amplitude"], episode["wavelength"]
        x, y, psi = state["pose"].T
        c, s = np.cos(psi), np.sin(psi)
        ahead = []
        for d in LOOK_AHEAD:
            xa = state["path_x"] + d
            dx, dy = xa - x, _path(xa, A, lam)[0] - y
            ahead += [c * dx + s * dy, -s * dx + c * dy]
        e, e_psi = _errors(state, episode)
        u = state["velocity"][:, 0]
        return np.column_stack([*ahead, e, e_psi, state["velocity"], u - episode["speed"], episode["speed"],
                                state["steering"], state["wheel_rates"][:, :2], state["slip"]])  # fmt: skip

    def evaluate(self, old, new, episode, action):
        new["path_x"] = closest_point(old["path_x"], new["pose"][:, :2], episode["amplitude"], episode["wavelength"])
        e, _ = _errors(new, episode)
        success = new["path_x"] >= PATH_LENGTH
        failure = np.abs(e) > 1.5
        period = self.dt * self.steps_per_action
        speed_error = np.abs(new["velocity"][:, 0] - episode["speed"])
        reward = new["path_x"] - old["path_x"] - (np.abs(e) + 0.2 * speed_error) * period + 5.0 * success - 5.0 * failure
        return reward, success | failure, success

    def scene(self, state, episode, i):
        """The path from x = 0 to 20 m and its look-ahead points, in a 6 m square that follows the car."""
        A, lam = episode["amplitude"][i], episode["wavelength"][i]
        x = np.linspace(0.0, PATH_LENGTH, 801)
        ahead = state["path_x"][i] + np.array(LOOK_AHEAD)
        px, py = state["pose"][i, :2]
        return {"view": ((px - 3.0, px + 3.0), (py - 3.0, py + 3.0)), "path": np.column_stack([x, _path(x, A, lam)[0]]),
                "points": np.column_stack([ahead, _path(ahead, A, lam)[0]])}  # fmt: skip


def _errors(state, episode):
    """The cross-track error (n,) [m] (left of the path positive) and the heading error (n,) [rad]."""
    xc = state["path_x"]
    yc, slope, _ = _path(xc, episode["amplitude"], episode["wavelength"])
    theta = np.arctan(slope)
    x, y, psi = state["pose"].T
    return -np.sin(theta) * (x - xc) + np.cos(theta) * (y - yc), wrap_angle(psi - theta)


class PathTrackingEnv(WheeledEnv):
    """``wmrdyn/PathTracking-v0``, one environment (see the module).

    Parameters
    ----------
    randomize : dict or None
        Ranges replacing the defaults, by parameter name (``mass``, ``inertia``, ``friction``,
        ``cornering_stiffness``).
    backend : {"auto", "numba", "numpy"}
        The engine's backend.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: ``render()`` draws the robot and the task's scene (see :meth:`~wmrdyn.envs.core.Task.scene`).
    """

    def __init__(self, *, randomize=None, backend: str = "auto", render_mode=None):
        super().__init__(PathTrackingTask(), randomize=randomize, backend=backend, render_mode=render_mode)


class PathTrackingVectorEnv(WheeledVectorEnv):
    """``wmrdyn/PathTracking-v0``, N environments in one batch (see the module).

    Parameters
    ----------
    num_envs : int
        N >= 1.
    randomize : dict or None
        As for :class:`PathTrackingEnv`.
    backend : {"auto", "numba", "numpy"}
        The engine's backend.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: ``render()`` draws the robot and the task's scene (see :meth:`~wmrdyn.envs.core.Task.scene`).
    """

    def __init__(self, num_envs: int = 1, *, randomize=None, backend: str = "auto", render_mode=None):
        super().__init__(PathTrackingTask(), num_envs, randomize=randomize, backend=backend, render_mode=render_mode)
