"""
Tracking a figure eight
=======================

``wmrdyn.control.Tracking`` steers a differential drive along a reference path (after Kanayama et al.
and Fierro and Lewis): the controller is the input, a law that the engine runs at every stage of
every step. Its model of the robot need not be the plant: here one controller, designed on the
nominal robot, drives the nominal robot, a robot 30 % heavier than it thinks, and the nominal robot on
soft tyres (a controller given a robot on a tyre law is designed on its ideal-rolling counterpart). All
three start 0.2 m off the path.
"""

import matplotlib.pyplot as plt
import numpy as np

import wmrdyn
from wmrdyn.control import FigureEight, Tracking

geometry = dict(wheel_radius=0.1, half_track=0.3, wheel_mass=0.5, wheel_spin_inertia=0.01)
nominal = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.0, 0.0)), **geometry)
heavier = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(13.0, 0.65, (0.0, 0.0)), **geometry)
on_tyres = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.0, 0.0)), **geometry, ground=wmrdyn.LinearTyre(10.0, 10.0))

path = FigureEight(size=2.0, period=20.0)  # lobes of 2 m, once round in 20 s
controller = Tracking(nominal, path)  # default gains k = (2, 8, 4), kv = 10
start = dict(
    pose=(0.0, 0.2, 0.0), duration=10.0, save_every=2, progress=False, backend="numpy"
)  # the kernels' NumPy twin: the compiled loop's numbers, without its compile
runs = {
    "nominal": wmrdyn.simulate(nominal, dt=1e-2, wheel_torques=controller, **start),
    "30 % heavier": wmrdyn.simulate(heavier, dt=1e-2, wheel_torques=controller, **start),
    # on tyres the stiff slip dynamics take the linearly implicit ROS2 step
    "on LinearTyre(10, 10)": wmrdyn.simulate(on_tyres, dt=5e-3, method="ros2", wheel_torques=Tracking(on_tyres, path), **start),
}

fig, (ax, ax_error) = plt.subplots(1, 2, figsize=(11, 4))
x_ref, y_ref = path.at(np.linspace(0.0, 20.0, 400))[:2]
ax.plot(x_ref, y_ref, ":", color="grey", label="reference")
for name, traj in runs.items():
    ax.plot(traj.pose[:, 0], traj.pose[:, 1], label=name)
    ax_error.semilogy(traj.t[1:], controller.tracking_error(traj.t, traj.pose)[1:], label=name)
ax.set(xlabel="x [m]", ylabel="y [m]", title="B's path in the first 10 s", aspect="equal")
ax.legend(fontsize=8, loc="lower left")
ax_error.set(xlabel="t [s]", ylabel="distance from the reference point [m]", title="tracking error")
ax_error.legend(fontsize=8)
fig.tight_layout()

for name, traj in runs.items():
    print(f"{name:22s} error after 10 s: {controller.tracking_error(traj.t, traj.pose)[-1]:.2e} m")
