"""
Every robot type
================

The rigid body and the six kinds of wheeled robot, each on the chassis of its scenario template
(``wmrdyn scenario --robot NAME``), under the template's wheel torques: a differential drive, a
mecanum and an omni robot, a car with Ackermann steering, a layout of one's own (two driven wheels and
a castor), and a skid-steer, which turns only by slipping and so stands on a friction law. Each is drawn
at the end of its path by its own outline (``robot.footprint()``), wheels at their steering angles.
"""

import matplotlib.pyplot as plt
import numpy as np

import wmrdyn

# the runs are short: the NumPy twin of the kernels (backend="numpy") gives the compiled kernels'
# numbers without compiling one for each of the seven models
run = dict(backend="numpy", progress=False)

rigid = wmrdyn.RigidBody(mass=12.0, inertia=0.7, centroid=(0.15, -0.08))
drive = wmrdyn.DifferentialDrive(
    wmrdyn.RigidBody(8.0, 0.25, (0.08, 0.0)), wheel_radius=0.06, half_track=0.18, wheel_mass=0.4, wheel_spin_inertia=7.2e-4
)
mecanum = wmrdyn.Mecanum(
    wmrdyn.RigidBody(15.0, 0.6, (0.01, 0.0)),
    wheel_radius=0.05,
    half_length=0.2,
    half_width=0.17,
    wheel_mass=0.6,
    wheel_spin_inertia=7.5e-4,
    wheel_yaw_inertia=4e-4,
)
omni = wmrdyn.Omni3(
    wmrdyn.RigidBody(6.0, 0.15), wheel_radius=0.04, radius=0.15, wheel_mass=0.3, wheel_spin_inertia=2.4e-4, wheel_yaw_inertia=1.2e-4
)
car = wmrdyn.CarLike(
    wmrdyn.RigidBody(25.0, 1.2, (0.3, 0.0)),
    wheel_radius=0.08,
    wheelbase=0.6,
    half_track=0.22,
    wheel_mass=0.8,
    wheel_spin_inertia=2.6e-3,
    wheel_yaw_inertia=1.3e-3,
)
custom = wmrdyn.WheeledRobot(
    wmrdyn.RigidBody(5.0, 0.12, (0.05, 0.0)),
    [
        wmrdyn.FixedWheel((0.0, 0.15), 0.0, 0.05, mass=0.3, spin_inertia=3.75e-4, driven=True),
        wmrdyn.FixedWheel((0.0, -0.15), 0.0, 0.05, mass=0.3, spin_inertia=3.75e-4, driven=True),
        wmrdyn.CastorWheel((0.2, 0.0), 0.0, 0.02, offset=0.03),
    ],
)
skid = wmrdyn.SkidSteer(
    wmrdyn.RigidBody(20.0, 1.0),
    wheel_radius=0.1,
    half_length=0.25,
    half_track=0.3,
    wheel_mass=0.5,
    wheel_spin_inertia=0.01,
    cg_height=0.15,
    ground=wmrdyn.Coulomb(friction=0.6, slip_speed=0.01),
)

runs = {
    "rigid body": (rigid, wmrdyn.simulate(rigid, duration=3.0, dt=1e-2, velocity=(0.8, -0.3, 2.0), tau=(1.0, 0.0, 0.2), **run)),
    "differential drive": (drive, wmrdyn.simulate(drive, duration=5.0, dt=5e-3, wheel_torques=(0.3, 0.25), **run)),
    "mecanum": (
        mecanum,
        wmrdyn.simulate(
            mecanum,
            duration=5.0,
            dt=5e-3,
            **run,
            wheel_torques=([0.0, 2.0, 2.5, 5.0], [[-0.1, 0.1, 0.1, -0.1]] * 2 + [[0.08, 0.1, 0.08, 0.1]] * 2),
        ),
    ),
    "omni3": (omni, wmrdyn.simulate(omni, duration=4.0, dt=5e-3, velocity=(0.3, 0.0, 0.0), wheel_torques=(0.05, -0.02, 0.0), **run)),
    "car-like": (
        car,
        wmrdyn.simulate(
            car,
            duration=6.0,
            dt=5e-3,
            velocity=(0.5, 0.0, 0.0),
            **run,
            wheel_torques=([0.0, 1.0, 2.0, 3.0, 4.0], [[0.3, 0.3], [0.3, 0.3], [0.1, 0.1], [0.1, 0.1], [0.2, 0.2]]),
            steering_rates=([0.0, 1.0, 2.0, 3.0, 4.0], [[0.0], [0.3], [0.0], [-0.3], [0.0]]),
        ),
    ),
    "custom (castor)": (
        custom,
        wmrdyn.simulate(custom, duration=5.0, dt=5e-3, velocity=(0.2, 0.0, 0.0), wheel_torques=(0.03, 0.04), **run),
    ),
    "skid-steer (Coulomb)": (
        skid,
        wmrdyn.simulate(
            skid,
            duration=2.0,
            dt=2e-3,
            method="ros2",
            **run,
            wheel_torques=([0.0, 0.5, 0.55, 2.0], [[3.0, 3.0], [3.0, 3.0], [-2.0, 6.0], [-2.0, 6.0]]),
        ),
    ),
}


def draw(ax, robot, traj):
    """The path of B, and the robot's outline at the end of it."""
    steering = traj.extra["steering"][-1] if "steering" in traj.extra else None
    castor = traj.extra["castor_angles"][-1] if "castor_angles" in traj.extra else None
    shape = robot.footprint(steering, castor) if steering is not None or castor is not None else robot.footprint()
    x, y, psi = traj.pose[-1]
    R = np.array([[np.cos(psi), -np.sin(psi)], [np.sin(psi), np.cos(psi)]])
    place = lambda points: np.asarray(points) @ R.T + (x, y)  # noqa: E731  B to I
    ax.plot(traj.pose[:, 0], traj.pose[:, 1], color="tab:blue", lw=1)
    outline = place(shape.outline)
    ax.fill(outline[:, 0], outline[:, 1], color="tab:blue", alpha=0.15)
    ax.plot(*np.vstack([outline, outline[:1]]).T, color="tab:blue", lw=1)
    for solid in shape.solids:
        ax.fill(*place(solid).T, color="0.2")
    for line in shape.lines:
        ax.plot(*place(line).T, color="tab:blue", lw=1)
    ax.set_aspect("equal", adjustable="datalim")


fig, axes = plt.subplots(2, 4, figsize=(12, 6.5))
for ax, (name, (robot, traj)) in zip(axes.flat, runs.items()):
    draw(ax, robot, traj)
    ax.set_title(name, fontsize=10)
    ax.tick_params(labelsize=8)
axes.flat[-1].axis("off")
fig.supxlabel("x [m]")
fig.supylabel("y [m]")
fig.tight_layout()

for name, (robot, traj) in runs.items():
    print(f"{name:22s} type {getattr(robot, 'type', '-')!s:8s} final pose {np.round(traj.pose[-1], 3)}")
