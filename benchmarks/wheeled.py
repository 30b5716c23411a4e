"""Time wmrdyn.simulate for each drive preset (one robot, RK4, the NumPy reference path).

    PYTHONPATH=src python benchmarks/wheeled.py [--steps N]

Prints steps per second and the energy balance error |T(end) - T(0) - work| / |T(end) - T(0)|.
"""

import argparse
import time

import numpy as np

import wmrdyn


def robots():
    body = wmrdyn.RigidBody(10.0, 0.5, (0.05, -0.02))
    opts = dict(wheel_mass=0.5, wheel_spin_inertia=2e-3, wheel_yaw_inertia=1e-3)
    yield "differential-drive", wmrdyn.DifferentialDrive(body, 0.06, 0.2, **opts), {}
    yield "mecanum", wmrdyn.Mecanum(body, 0.05, 0.2, 0.15, **opts), {}
    yield "omni3", wmrdyn.Omni3(body, 0.05, 0.2, **opts), {}
    yield "car-like", wmrdyn.CarLike(body, 0.06, 0.5, 0.2, **opts), dict(steering_rates=lambda t, p, x: [0.3 * np.cos(t)])


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--steps", type=int, default=2000)
    args = parser.parse_args()
    dt = 1e-3
    print(f"{'robot':<20} {'steps/s':>10} {'energy error':>14}")
    for name, robot, extra in robots():
        torques = lambda t, p, x, n=robot.n_inputs: 0.2 + 0.1 * np.sin(t + np.arange(n))  # noqa: E731
        start = time.perf_counter()
        traj = wmrdyn.simulate(robot, duration=args.steps * dt, dt=dt, wheel_torques=torques, **extra)
        elapsed = time.perf_counter() - start
        dT = traj.kinetic_energy[-1] - traj.kinetic_energy[0]
        print(f"{name:<20} {args.steps / elapsed:>10.0f} {abs(dT - traj.work[-1]) / abs(dT):>14.2e}")


if __name__ == "__main__":
    main()
