"""
Replay a log, and judge a model by its drift
============================================

A log records a robot's run: its pose, its body velocity and the inputs it was given. ``wmrdyn.Log``
holds one, from arrays, a CSV, a DataFrame or a ROS bag (``Log.from_bag``, needs
``pip install 'wmrdyn[ros]'``). ``wmrdyn.replay`` drives a model with the log's inputs from the
logged states and measures how far it drifts over windows of 1 s, 5 s and the whole run: the test of a
model against the robot. Here the "robot" is a simulation, logged with a little noise; the model with
its parameters drifts little, one with a mass 20 % off and its centroid misplaced drifts far more.
"""

import matplotlib.pyplot as plt
import numpy as np

import wmrdyn


def drive(chassis):
    return wmrdyn.DifferentialDrive(chassis, wheel_radius=0.08, half_track=0.2, wheel_mass=0.6, wheel_spin_inertia=0.004)


robot = drive(wmrdyn.RigidBody(10.0, 0.3, (0.06, 0.0)))
times = np.linspace(0.0, 8.0, 9)
torques = np.column_stack([0.12 + 0.1 * np.sin(times), 0.12 + 0.1 * np.cos(0.7 * times)])  # [left, right] N m
# backend="numpy": the kernels' NumPy twin, the same numbers without a compile
run = wmrdyn.simulate(robot, duration=8.0, dt=2e-3, wheel_torques=(times, torques), save_every=5, backend="numpy", progress=False)
rng = np.random.default_rng(0)
log = wmrdyn.Log.from_arrays(
    run.t,
    pose=run.pose + 1e-3 * rng.standard_normal(run.pose.shape),
    velocity=run.velocity + 1e-3 * rng.standard_normal(run.velocity.shape),
    wheel_torques=run.extra["wheel_torques"],
    source="a simulated run",
)

models = {"its own parameters": robot, "20 % heavier, centroid 3 cm off": drive(wmrdyn.RigidBody(12.0, 0.3, (0.03, 0.0)))}
replays = {name: wmrdyn.replay(log, model, max_step=5e-3, backend="numpy") for name, model in models.items()}
for name, result in replays.items():
    print(name)
    print(result.table())

fig, ax = plt.subplots(figsize=(6.5, 5))
ax.plot(log.pose[:, 0], log.pose[:, 1], color="k", lw=2.5, alpha=0.3, label="the log")
for name, result in replays.items():
    ax.plot(result.simulated_pose[:, 0], result.simulated_pose[:, 1], label=f"replayed: {name}")
ax.set(xlabel="x [m]", ylabel="y [m]", title="the whole run replayed from its first state", aspect="equal")
ax.legend(fontsize=8)
fig.tight_layout()
