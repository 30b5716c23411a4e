"""
A robot from its URDF
=====================

``wmrdyn.from_urdf`` reads a robot's description file (URDF, or xacro expanded; needs
``pip install 'wmrdyn[urdf]'``) into a wheeled robot: the wheels from the joints whose axes are
horizontal, their radii from the wheel links' geometry, their masses and inertias from the links'
``<inertial>``, a ball caster as a frictionless support, and the chassis as the composite of every
other link. ``robot.describe()`` (and ``wmrdyn inspect FILE`` on the command line) says what it
understood. Here the TurtleBot3-Burger-like description shipped with the package, first on ideal
rolling, then on tyres (where its ball caster carries part of the weight, since the centroid sits
behind the axle), both under the same wheel torques.
"""

import matplotlib.pyplot as plt
import numpy as np

import wmrdyn

source = "package://wmrdyn/data/robots/turtlebot3_burger.urdf"
robot = wmrdyn.from_urdf(source)
print(robot.describe())
on_tyres = wmrdyn.from_urdf(source, ground=wmrdyn.LinearTyre(10.0, 10.0))

torques = ([0.0, 1.0, 1.01, 3.0], [[0.02, 0.02], [0.02, 0.02], [0.01, 0.03], [0.01, 0.03]])  # [left, right] N m
# backend="numpy": the kernels' NumPy twin, the same numbers without compiling two kernels
ideal = wmrdyn.simulate(robot, duration=3.0, dt=5e-3, wheel_torques=torques, backend="numpy", progress=False)
slipping = wmrdyn.simulate(on_tyres, duration=3.0, dt=2e-3, method="ros2", wheel_torques=torques, backend="numpy", progress=False)

fig, (ax_top, ax) = plt.subplots(1, 2, figsize=(10, 4))
shape = robot.footprint()
ax_top.fill(*shape.outline.T, alpha=0.2)
for wheel in shape.solids:
    ax_top.fill(*np.asarray(wheel).T, color="0.2")
ax_top.plot(*robot.body.centroid, "o", color="tab:red", label="centroid C")
ax_top.plot(0.0, 0.0, "+", color="k", ms=10, label="B, on the axle")
ax_top.set(xlabel="x_B [m]", ylabel="y_B [m]", title="as read from its URDF", aspect="equal")
ax_top.legend(fontsize=8)
ax.plot(ideal.pose[:, 0], ideal.pose[:, 1], label="ideal rolling")
ax.plot(slipping.pose[:, 0], slipping.pose[:, 1], "--", label="LinearTyre(10, 10)")
ax.set(xlabel="x [m]", ylabel="y [m]", title="straight for 1 s, then a left turn", aspect="equal")
ax.legend(fontsize=8)
fig.tight_layout()
print("wheel loads on tyres [N]:", np.round(slipping.extra["normal_loads"][0], 3))
