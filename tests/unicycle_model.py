"""A model of the user's: a unicycle whose speed and turn rate follow their commands with a lag.

State y = (x [m], y [m], psi [rad], v [m/s], w [rad/s]); input ``commands`` = (v_c [m/s], w_c [rad/s]):

    x_dot = v cos psi,  y_dot = v sin psi,  psi_dot = w,  v_dot = (v_c - v) / T_v,  w_dot = (w_c - w) / T_w

Parameters per robot P = (1/T_v [1/s], 1/T_w [1/s], m [kg], I [kg m^2]). It records the pose, the
body velocity (v, 0, w), the kinetic energy 1/2 m v^2 + 1/2 I w^2 and, as tau, the force and moment
the actuators apply, (m v_dot, 0, I w_dot). Nothing in the engine knows about it.
"""

import numpy as np

from wmrdyn.engine.protocol import Dynamics, register_jitable


@register_jitable
def rate(Z, P, y, u, du, c, s):
    return y[3] * c, y[3] * s, y[4], (u[0] - y[3]) * P[0], (u[1] - y[4]) * P[1]


@register_jitable
def saved(Z, P, y, c, s):
    return y[0], y[1], y[2], y[3], 0.0 * y[3], y[4], 0.5 * (P[2] * y[3] * y[3] + P[3] * y[4] * y[4])


@register_jitable
def observe(Z, P, y, c, s):
    return y[0], y[1], y[2], y[3], 0.0 * y[3], y[4]


class LaggedUnicycle:
    """Lags T_v, T_w [s] > 0, mass m [kg] and yaw inertia I [kg m^2]: scalars, or arrays of N robots."""

    def __init__(self, T_v, T_w, mass=1.0, inertia=1.0):
        self.params = np.stack(np.broadcast_arrays(1 / np.asarray(T_v, float), 1 / np.asarray(T_w, float), mass, inertia), -1).reshape(
            -1, 4
        )

    def dynamics(self, coordinates=None, *, batch=True, **options):
        P = self.params

        def start(values):  # (x, y, psi) and (v, w) from pose and velocity (u, v, r): v = u, w = r
            pose, xi = np.atleast_2d(values["pose"]), np.atleast_2d(values["velocity"])
            if np.any(xi[:, 1] != 0):
                raise ValueError(f"velocity: a unicycle does not slip sideways, expected v = 0, got {xi[:, 1].tolist()}")
            n = max(len(pose), len(xi))
            return np.concatenate([np.broadcast_to(pose, (n, 3)), np.broadcast_to(xi[:, [0, 2]], (n, 2))], -1)

        def finish(t, samples, inputs, slopes):
            v, w = samples[..., 3], samples[..., 5]
            cmd = np.broadcast_to(inputs["commands"], v.shape + (2,))
            force = P[:, None, 2] * (cmd[..., 0] - v) * P[:, None, 0]
            moment = P[:, None, 3] * (cmd[..., 1] - w) * P[:, None, 1]
            return {"tau": np.stack([force, 0 * v, moment], -1), "kinetic_energy": samples[..., 6], "extra": {"commands": cmd}}

        return Dynamics(
            name="a lagged unicycle",
            state=("x", "y", "psi", "v", "w"),
            heading=2,
            layout=(),
            params=P,
            inputs=(("commands", 2),),
            start=start,
            rate=rate,
            saved=saved,
            observe=observe,
            finish=finish,
            n_saved=7,
            values_per_sample=18,
        )
