"""``wmrdyn/SkidTurn-v0``: a skid-steer turns in place on low friction, where it turns only by slipping.

The skid-steer (20 kg, wheels of 0.1 m radius at (+-0.25 m, +-0.3 m), each side's two wheels geared
together and driven by one motor, :class:`~wmrdyn.Coulomb` friction, isotropic) starts at rest and must turn to a
goal heading 45 to 180 degrees to the left or right, and stop there without drifting. Its wheels must
slide sideways to turn, so the torque it needs grows with the friction (``docs/slip.md``), which is
drawn per episode.

- **Action** (2,) in [-1, 1]: the torques [left, right] of the two sides, times 6 N m.
- **Observation** (17,): sin and cos of the heading error e_psi = psi_goal - psi; the start position
  in B [m] (the drift, 2); the body velocity (u, v, r); the two sides' wheel rates [rad/s]; the four
  wheels' slip ratios and slip angles [rad] (4 + 4; wheels [front_left, front_right, rear_left,
  rear_right]).
- **Reward**: the decrease of |e_psi| + |drift| over the step, minus 0.01 |a|^2, plus 5 on success.
- **Termination**: success when |e_psi| < 0.1 rad, |r| < 0.2 rad/s and the drift < 0.2 m; failure
  when the drift exceeds 1 m (reward -5).
- **Truncation**: after 120 actions (6 s).
- **Physics**: RK4 at dt = 0.0025 s, 20 steps per action (20 actions per second). The friction's
  regularization speed is 0.05 m/s (``slip_speed``), which keeps the stable explicit step above 4.1e-3 s
  for every draw.
- **Randomized** (defaults): mass 18-25 kg, yaw inertia 0.8-1.3 kg m^2, friction coefficient
  0.2-0.5 (wet grass to packed snow).
"""

from __future__ import annotations

import numpy as np

from ..model.body import RigidBody
from ..wheeled.drives import SkidSteer
from ..wheeled.tyres import Coulomb
from .core import Task, WheeledEnv, WheeledVectorEnv, wrap_angle

__all__ = ["SkidTurnTask", "SkidTurnEnv", "SkidTurnVectorEnv"]

WHEEL_RADIUS, HALF_LENGTH, HALF_TRACK, MAX_TORQUE = 0.1, 0.25, 0.3, 6.0


class SkidTurnTask(Task):
    """The task (see the module): a skid-steer turns in place to a goal heading on low friction."""

    parameters = {"mass": 20.0, "inertia": 1.0, "friction": 0.3}
    randomization = {"mass": (18.0, 25.0), "inertia": (0.8, 1.3), "friction": (0.2, 0.5)}
    dt, steps_per_action, max_steps = 0.0025, 20, 120
    method = "rk4"  # within the stable step of every draw (slip_speed 0.05 m/s); see the module
    resumed = ("wheel_rates",)
    observation_names = ("sin_heading_error", "cos_heading_error", "drift_x_B", "drift_y_B", "u", "v", "r",
                         "wheel_rate_left", "wheel_rate_right", "slip_ratio_front_left", "slip_ratio_front_right",
                         "slip_ratio_rear_left", "slip_ratio_rear_right", "slip_angle_front_left",
                         "slip_angle_front_right", "slip_angle_rear_left", "slip_angle_rear_right")  # fmt: skip
    action_names = ("torque_left", "torque_right")

    def draw_episode(self, rng, params):
        turn = rng.uniform(np.pi / 4, np.pi) * rng.choice([-1.0, 1.0])
        heading = rng.uniform(-np.pi, np.pi)
        return {"heading": heading, "goal": wrap_angle(heading + turn)}

    def robot(self, params):
        chassis = RigidBody(params["mass"], params["inertia"], np.zeros(np.shape(params["mass"]) + (2,)))
        return SkidSteer(chassis, WHEEL_RADIUS, HALF_LENGTH, HALF_TRACK, wheel_mass=0.5, wheel_spin_inertia=0.02,
                         ground=Coulomb(params["friction"], slip_speed=0.05))  # fmt: skip

    def start(self, episode, params):
        n = len(episode["heading"])
        pose = np.zeros((n, 3))
        pose[:, 2] = episode["heading"]
        state = {"pose": pose, "velocity": np.zeros((n, 3)), "wheel_rates": np.zeros((n, 2)), "slip": np.zeros((n, 8))}
        state["potential"] = _potential(state, episode)
        return state

    def inputs(self, action, params):
        return {"wheel_torques": MAX_TORQUE * action}

    def measure(self, run, state):
        rates = run.extra["wheel_rates"][:, -1]  # per wheel; the sides' spins are wheels 0 (left) and 1 (right)
        slip = np.column_stack([run.extra["slip_ratios"][:, -1], run.extra["slip_angles"][:, -1]])
        return {"pose": run.final_pose, "velocity": run.final_velocity, "wheel_rates": rates[:, :2], "slip": slip}

    def observe(self, state, episode, params):
        e_psi, drift = _errors(state, episode)
        return np.column_stack([np.sin(e_psi), np.cos(e_psi), drift, state["velocity"], state["wheel_rates"], state["slip"]])

    def evaluate(self, old, new, episode, action):
        new["potential"] = _potential(new, episode)
        e_psi, drift = _errors(new, episode)
        distance = np.hypot(drift[:, 0], drift[:, 1])
        success = (np.abs(e_psi) < 0.1) & (np.abs(new["velocity"][:, 2]) < 0.2) & (distance < 0.2)
        failure = distance > 1.0
        reward = new["potential"] - old["potential"] - 0.01 * np.sum(action**2, axis=1) + 5.0 * success - 5.0 * failure
        return reward, success | failure, success

    def scene(self, state, episode, i):
        """The goal heading at the start (the origin), the drift's 0.2 m tolerance and 1 m limit."""
        return {"view": ((-1.3, 1.3), (-1.3, 1.3)), "goal": (0.0, 0.0, episode["goal"][i]),
                "rings": [((0.0, 0.0), 0.2), ((0.0, 0.0), 1.0)]}  # fmt: skip


def _errors(state, episode):
    """The heading error (n,) [rad] and the start position in B (n, 2) [m]."""
    x, y, psi = state["pose"].T
    c, s = np.cos(psi), np.sin(psi)
    return wrap_angle(episode["goal"] - psi), np.column_stack([-(c * x + s * y), -(-s * x + c * y)])


def _potential(state, episode):
    e_psi, drift = _errors(state, episode)
    return -(np.abs(e_psi) + np.hypot(drift[:, 0], drift[:, 1]))


class SkidTurnEnv(WheeledEnv):
    """``wmrdyn/SkidTurn-v0``, one environment (see the module).

    Parameters
    ----------
    randomize : dict or None
        Ranges replacing the defaults, by parameter name (``mass``, ``inertia``, ``friction``).
    backend : {"auto", "numba", "numpy"}
        The engine's backend.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: ``render()`` draws the robot and the task's scene (see :meth:`~wmrdyn.envs.core.Task.scene`).
    """

    def __init__(self, *, randomize=None, backend: str = "auto", render_mode=None):
        super().__init__(SkidTurnTask(), randomize=randomize, backend=backend, render_mode=render_mode)


class SkidTurnVectorEnv(WheeledVectorEnv):
    """``wmrdyn/SkidTurn-v0``, N environments in one batch (see the module).

    Parameters
    ----------
    num_envs : int
        N >= 1.
    randomize : dict or None
        As for :class:`SkidTurnEnv`.
    backend : {"auto", "numba", "numpy"}
        The engine's backend.
    render_mode : {None, "rgb_array"}
        ``"rgb_array"``: ``render()`` draws the robot and the task's scene (see :meth:`~wmrdyn.envs.core.Task.scene`).
    """

    def __init__(self, num_envs: int = 1, *, randomize=None, backend: str = "auto", render_mode=None):
        super().__init__(SkidTurnTask(), num_envs, randomize=randomize, backend=backend, render_mode=render_mode)
