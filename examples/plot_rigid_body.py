"""
A rigid body under a constant force
===================================

The lecture's robot: a planar body of mass m and yaw inertia I_cz whose centroid C sits at
P = (x_bc, y_bc) in its body frame B, pushed by a constant force and moment tau along B's axes.
The power principle says the kinetic energy changes by the work of tau.
"""

import matplotlib.pyplot as plt

import wmrdyn

robot = wmrdyn.RigidBody(mass=12.0, inertia=0.7, centroid=(0.15, -0.08))  # kg, kg m^2, m
# backend="numpy": the NumPy twin of the compiled kernel, the same numbers without a compile
traj = wmrdyn.simulate(robot, duration=10.0, dt=1e-3, velocity=(0.8, -0.3, 2.0), tau=(1.0, 0.0, 0.2), save_every=10, backend="numpy")

fig, (ax, ax_energy) = plt.subplots(1, 2, figsize=(9, 4))
ax.plot(traj.pose[:, 0], traj.pose[:, 1])
ax.set(xlabel="x [m]", ylabel="y [m]", title="path of B", aspect="equal")
ax_energy.plot(traj.t, traj.kinetic_energy - traj.kinetic_energy[0], label="T - T(0)")
ax_energy.plot(traj.t, traj.work, "--", label="work of tau")
ax_energy.set(xlabel="t [s]", ylabel="[J]", title="the power principle")
ax_energy.legend()
fig.tight_layout()
print(f"dT = {traj.kinetic_energy[-1] - traj.kinetic_energy[0]:.6f} J, work = {traj.work[-1]:.6f} J")
