"""A user's own compiled law in an importable module: the kernels import it by name and are cached on
disk (tests/test_controller_data.py)."""

import numba


@numba.njit
def push(t, pose, velocity):
    """tau [N, N, N m] in B: a forward push that fades with the speed, and a yaw rate held at 0.5 rad/s."""
    return 2.0 * (1.0 - velocity[0]), -velocity[1], 0.8 * (0.5 - velocity[2])
