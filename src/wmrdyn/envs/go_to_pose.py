"""``wmrdyn/GoToPose-v0``: a differential drive driven by two DC motors reaches a goal pose.

The robot (4 kg, wheels of 0.05 m radius 0.15 m off the centre line, ideal rolling) starts at rest at
the origin with a random heading; the goal is 0.5 to 2 m away in any direction, with any heading.

- **Action** (2,) in [-1, 1]: the duty cycles [left, right] of the wheels' DC motors
  (:class:`~wmrdyn.DCMotor` with ``input="duty"``: the voltage is the duty times the supply), held for
  one action.
- **Observation** (9,): the goal in B, (e_x, e_y) [m] = R(psi)^T (p_goal - p); sin and cos of the
  heading error e_psi = psi_goal - psi; the body velocity (u, v, r) [m/s, m/s, rad/s] (v = 0 on ideal
  rolling); the wheel rates (omega_left, omega_right) [rad/s]. No slip: the wheels roll ideally.
- **Reward**: the decrease of the potential 10 d + |e_psi| over the step (d = |p_goal - p| [m]),
  minus 0.01 |a|^2, plus 10 on success and minus 10 on leaving the arena.
- **Termination**: success when d < 0.1 m and |e_psi| < 0.2 rad; failure when d > 4 m.
- **Truncation**: after 200 actions (10 s).
- **Physics**: RK4 at dt = 0.01 s, 5 steps per action (20 actions per second).
- **Randomized** (defaults): chassis mass 3.5-5 kg, yaw inertia 0.04-0.07 kg m^2, centroid 0 to 3 cm
  ahead of the axle, motor resistance 6.5-8 ohm, supply voltage 10.5-12.6 V (a battery's charge).
"""

from __future__ import annotations

import numpy as np

from ..model.body import RigidBody
from ..wheeled.drives import DifferentialDrive
from ..wheeled.motors import DCMotor
from .core import Task, WheeledEnv, WheeledVectorEnv, wrap_angle

__all__ = ["GoToPoseTask", "GoToPoseEnv", "GoToPoseVectorEnv"]

WHEEL_RADIUS, HALF_TRACK, TORQUE_CONSTANT = 0.05, 0.15, 1.2


class GoToPoseTask(Task):
    """The task (see the module): a differential drive on DC motors reaches a goal pose."""

    parameters = {"mass": 4.0, "inertia": 0.05, "centroid_x": 0.0, "motor_resistance": 7.2, "supply_voltage": 12.0}
    randomization = {"mass": (3.5, 5.0), "inertia": (0.04, 0.07), "centroid_x": (0.0, 0.03),
                     "motor_resistance": (6.5, 8.0), "supply_voltage": (10.5, 12.6)}  # fmt: skip
    dt, steps_per_action, max_steps = 0.01, 5, 200
    observation_names = ("goal_x_B", "goal_y_B", "sin_heading_error", "cos_heading_error", "u", "v", "r",
                         "wheel_rate_left", "wheel_rate_right")  # fmt: skip
    action_names = ("duty_left", "duty_right")

    def draw_episode(self, rng, params):
        distance, direction = rng.uniform(0.5, 2.0), rng.uniform(-np.pi, np.pi)
        return {"goal": (distance * np.cos(direction), distance * np.sin(direction), rng.uniform(-np.pi, np.pi)),
                "heading": rng.uniform(-np.pi, np.pi)}  # fmt: skip

    def robot(self, params):
        chassis = RigidBody(params["mass"], params["inertia"], np.stack([params["centroid_x"], 0 * params["mass"]], -1))
        motor = DCMotor(TORQUE_CONSTANT, params["motor_resistance"], params["supply_voltage"], input="duty")
        return DifferentialDrive(chassis, WHEEL_RADIUS, HALF_TRACK, wheel_mass=0.2, wheel_spin_inertia=1e-4, actuators=motor)

    def start(self, episode, params):
        n = len(episode["heading"])
        pose = np.zeros((n, 3))
        pose[:, 2] = episode["heading"]
        state = {"pose": pose, "velocity": np.zeros((n, 3)), "wheel_rates": np.zeros((n, 2))}
        state["potential"] = _potential(state, episode)
        return state

    def inputs(self, action, params):
        return {"duty": action}

    def measure(self, run, state):
        return {"pose": run.final_pose, "velocity": run.final_velocity, "wheel_rates": run.extra["wheel_rates"][:, -1]}

    def observe(self, state, episode, params):
        e, e_psi = _errors(state, episode)
        return np.column_stack([e, np.sin(e_psi), np.cos(e_psi), state["velocity"], state["wheel_rates"]])

    def evaluate(self, old, new, episode, action):
        new["potential"] = _potential(new, episode)
        e, e_psi = _errors(new, episode)
        d = np.hypot(e[:, 0], e[:, 1])
        success = (d < 0.1) & (np.abs(e_psi) < 0.2)
        failure = d > 4.0
        reward = new["potential"] - old["potential"] - 0.01 * np.sum(action**2, axis=1) + 10.0 * success - 10.0 * failure
        return reward, success | failure, success

    def scene(self, state, episode, i):
        """The goal pose, its 0.1 m tolerance and the start (the origin), in a square around both."""
        goal = episode["goal"][i]
        half = max(0.5 * float(np.hypot(goal[0], goal[1])) + 0.6, 1.2)
        cx, cy = 0.5 * goal[0], 0.5 * goal[1]
        return {"view": ((cx - half, cx + half), (cy - half, cy + half)), "goal": goal, "rings": [(goal[:2], 0.1)],
                "points": [(0.0, 0.0)]}  # fmt: skip


def _errors(state, episode):
    """The goal's position in B (n, 2) [m] and the heading error (n,) [rad]."""
    x, y, psi = state["pose"].T
    dx, dy = episode["goal"][:, 0] - x, episode["goal"][:, 1] - y
    c, s = np.cos(psi), np.sin(psi)
    return np.column_stack([c * dx + s * dy, -s * dx + c * dy]), wrap_angle(episode["goal"][:, 2] - psi)


def _potential(state, episode):
    e, e_psi = _errors(state, episode)
    return -(10.0 * np.hypot(e[:, 0], e[:, 1]) + np.abs(e_psi))


class GoToPoseEnv(WheeledEnv):
    """``wmrdyn/GoToPose-v0``, one environment (see the module).

    Parameters
    ----------
    randomize : dict or None
        Ranges replacing the defaults, by parameter name (``mass``, ``inertia``, ``centroid_x``,
        ``motor_resistance``, ``supply_voltage``).
    backend : {"auto", "numba", "numpy"}
        The engine's backend.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: ``render()`` draws the robot and the task's scene (see :meth:`~wmrdyn.envs.core.Task.scene`).
    """

    def __init__(self, *, randomize=None, backend: str = "auto", render_mode=None):
        super().__init__(GoToPoseTask(), randomize=randomize, backend=backend, render_mode=render_mode)


class GoToPoseVectorEnv(WheeledVectorEnv):
    """``wmrdyn/GoToPose-v0``, N environments in one batch (see the module and :class:`~wmrdyn.envs.core.WheeledVectorEnv`).

    Parameters
    ----------
    num_envs : int
        N >= 1.
    randomize : dict or None
        As for :class:`GoToPoseEnv`.
    backend : {"auto", "numba", "numpy"}
        The engine's backend.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: ``render()`` draws the robot and the task's scene (see :meth:`~wmrdyn.envs.core.Task.scene`).
    """

    def __init__(self, num_envs: int = 1, *, randomize=None, backend: str = "auto", render_mode=None):
        super().__init__(GoToPoseTask(), num_envs, randomize=randomize, backend=backend, render_mode=render_mode)
