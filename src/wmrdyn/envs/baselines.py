"""Baseline controllers of the tasks: plain NumPy policies of the observation, batched over environments.

Each is called as ``policy(observations) -> actions`` on arrays of shape (N, d) (or (d,) for one
environment) and keeps what state it needs per environment (an integral), cleared by ``reset(mask)``.
They are the scores a learned policy should beat (``docs/envs.md``). They run in Python on the
observations, at the action rate; their laws are also controllers of :mod:`wmrdyn.control` compiled
into the kernels (:class:`~wmrdyn.control.PoseRegulation`, :class:`~wmrdyn.control.PurePursuit` with
:class:`~wmrdyn.control.SpeedPI`, :class:`~wmrdyn.control.TurnInPlace`), which drive ``simulate``.
"""

from __future__ import annotations

import numpy as np

from . import go_to_pose, path_tracking, skid_turn
from .core import wrap_angle

__all__ = ["GoToPoseBaseline", "PurePursuit", "SkidTurnBaseline", "baseline"]


class _Policy:
    integral: np.ndarray | None = None

    def reset(self, mask=None):
        """Clear the state of the environments where ``mask`` (N,) is True (all where None)."""
        if self.integral is not None:
            if mask is None:
                self.integral = None
            else:
                self.integral[np.asarray(mask, dtype=bool)] = 0.0

    def __call__(self, observations):
        obs = np.asarray(observations, dtype=float)
        return self.act(np.atleast_2d(obs)).reshape(obs.shape[:-1] + (2,))

    def _integrate(self, error, period):
        if self.integral is None or self.integral.shape != error.shape:
            self.integral = np.zeros_like(error)
        self.integral = self.integral + error * period
        return self.integral


class GoToPoseBaseline(_Policy):
    """The differential drive's pose controller of Aicardi et al. (1995) and a wheel-rate P law.

    In polar coordinates about the goal (rho the distance, alpha the goal's bearing in B, theta = alpha -
    e_psi the bearing in the goal's frame):

        u_d = gamma cos(alpha) rho,   omega_d = k alpha + gamma cos(alpha) sin(alpha) (alpha + h theta) / alpha

    (globally asymptotically stable on the kinematics), u_d clipped to ``max_speed``; then the wheel
    rates (u_d -+ b omega_d) / R, reached by the duty d = (omega_w,d + k_w (omega_w,d - omega_w)) / omega_nl
    with the nominal no-load speed omega_nl.

    Parameters
    ----------
    gamma, k, h : float
        The pose law's gains [1/s, 1/s, -] (default 2, 3, 1).
    max_speed : float
        |u_d| at most [m/s] (default 0.4).
    wheel_gain : float
        k_w [-] (default 0.5).
    """

    def __init__(self, gamma=2.0, k=3.0, h=1.0, max_speed=0.4, wheel_gain=0.5):
        self.gamma, self.k, self.h, self.max_speed, self.wheel_gain = gamma, k, h, max_speed, wheel_gain

    def act(self, obs):
        ex, ey, e_psi = obs[:, 0], obs[:, 1], np.arctan2(obs[:, 2], obs[:, 3])
        rho, alpha = np.hypot(ex, ey), np.arctan2(ey, ex)
        theta = wrap_angle(alpha - e_psi)
        u = np.clip(self.gamma * np.cos(alpha) * rho, -self.max_speed, self.max_speed)
        omega = self.k * alpha + self.gamma * np.cos(alpha) * np.sinc(alpha / np.pi) * (alpha + self.h * theta)
        omega = np.clip(omega, -3.0, 3.0)
        R, b = go_to_pose.WHEEL_RADIUS, go_to_pose.HALF_TRACK
        target = np.column_stack([(u - b * omega) / R, (u + b * omega) / R])
        no_load = go_to_pose.GoToPoseTask.parameters["supply_voltage"] / go_to_pose.TORQUE_CONSTANT
        return np.clip((target + self.wheel_gain * (target - obs[:, 7:9])) / no_load, -1.0, 1.0)


class PurePursuit(_Policy):
    """Pure-pursuit steering (Coulter 1992) with a speed PI, for the car of ``PathTracking``.

    It aims at the observed path point 2 m ahead, at (x_a, y_a) in B, l_d = |(x_a, y_a)| away:
    delta = atan(2 L sin(alpha) / l_d) with alpha = atan2(y_a, x_a) (L the wheelbase), and drives the
    rear wheels with T = k_p (v_ref - u) + k_i integral of (v_ref - u) dt.

    Parameters
    ----------
    kp : float
        Speed gain [N m s/m] (default 2).
    ki : float
        Integral gain [N m/m] (default 2).
    """

    def __init__(self, kp=2.0, ki=2.0):
        self.kp, self.ki = kp, ki

    def act(self, obs):
        xa, ya = obs[:, 2], obs[:, 3]
        delta = np.arctan(2 * path_tracking.WHEELBASE * np.sin(np.arctan2(ya, xa)) / np.hypot(xa, ya))
        error = -obs[:, 11]  # v_ref - u
        task = path_tracking.PathTrackingTask
        torque = self.kp * error + self.ki * self._integrate(error, task.dt * task.steps_per_action)
        return np.column_stack([np.clip(torque / path_tracking.MAX_TORQUE, -1, 1), np.clip(delta / path_tracking.MAX_STEER, -1, 1)])


class SkidTurnBaseline(_Policy):
    """A yaw-rate PI for the skid-steer's turn, with a hold on the drift.

    r_d = clip(k_psi e_psi, -r_max, r_max); the two sides get -+ T_r + T_x with
    T_r = k_p (r_d - r) + k_i integral of (r_d - r) dt (the integral finds the friction's moment, which
    the policy does not know) and T_x = k_x x_drift - k_u u along B's x axis.

    Parameters
    ----------
    k_psi : float
        [1/s] (default 2).
    r_max : float
        [rad/s] (default 1.5).
    kp, ki : float
        [N m s, N m] (default 4, 20).
    """

    def __init__(self, k_psi=2.0, r_max=1.5, kp=4.0, ki=20.0):
        self.k_psi, self.r_max, self.kp, self.ki = k_psi, r_max, kp, ki

    def act(self, obs):
        e_psi = np.arctan2(obs[:, 0], obs[:, 1])
        r_d = np.clip(self.k_psi * e_psi, -self.r_max, self.r_max)
        error = r_d - obs[:, 6]
        task = skid_turn.SkidTurnTask
        turn = self.kp * error + self.ki * self._integrate(error, task.dt * task.steps_per_action)
        hold = 10.0 * obs[:, 2] - 5.0 * obs[:, 4]
        return np.clip(np.column_stack([hold - turn, hold + turn]) / skid_turn.MAX_TORQUE, -1.0, 1.0)


def baseline(env_id: str):
    """The baseline policy of a registered task, e.g. ``baseline("wmrdyn/PathTracking-v0")``.

    Parameters
    ----------
    env_id : str
        One of ``wmrdyn.envs.ENV_IDS``.
    """
    policies = {"wmrdyn/GoToPose-v0": GoToPoseBaseline, "wmrdyn/PathTracking-v0": PurePursuit,
                "wmrdyn/SkidTurn-v0": SkidTurnBaseline}  # fmt: skip
    if env_id not in policies:
        raise ValueError(f"env_id: expected one of {sorted(policies)}, got {env_id!r}")
    return policies[env_id]()
