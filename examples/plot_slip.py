"""
Wheels that slip
================

The same differential drive rolling ideally and on linear tyre laws of three stiffnesses, under the
same wheel torques. On a tyre law each wheel's spin is a state, and the ground pushes each contact with
a force that grows with the wheel's slip: the stiffer the tyre, the less it slips to carry the force
the motion needs, and the closer the path comes to ideal rolling's. The tyres only take energy out
(their dissipated power is never negative).
"""

import matplotlib.pyplot as plt

import wmrdyn

chassis = wmrdyn.RigidBody(mass=10.0, inertia=0.5, centroid=(0.0, 0.0))
geometry = dict(wheel_radius=0.06, half_track=0.2, wheel_mass=0.3, wheel_spin_inertia=2e-3)
torques = (0.3, 0.2)  # [left, right] N m: a right turn
# method="auto" (the default) takes ROS2, the linearly implicit step, where a stiff tyre is past the
# explicit step's stability; backend="numpy": the kernels' NumPy twin, no compile for four short runs
run = dict(duration=2.0, dt=2e-3, wheel_torques=torques, backend="numpy", progress=False)

ideal = wmrdyn.simulate(wmrdyn.DifferentialDrive(chassis, **geometry), **run)
on_tyres = {
    C: wmrdyn.simulate(wmrdyn.DifferentialDrive(chassis, **geometry, ground=wmrdyn.LinearTyre(C, C)), **run) for C in (3.0, 10.0, 30.0)
}

fig, (ax, ax_slip, ax_loss) = plt.subplots(1, 3, figsize=(12, 3.8))
ax.plot(ideal.pose[:, 0], ideal.pose[:, 1], "k--", label="ideal rolling")
for C, traj in on_tyres.items():
    ax.plot(traj.pose[:, 0], traj.pose[:, 1], label=f"LinearTyre({C:g}, {C:g})")
    ax_slip.plot(traj.t, traj.extra["slip_ratios"][:, 0], label=f"C = {C:g}")
    ax_loss.plot(traj.t, traj.extra["tyre_dissipation"].sum(axis=1), label=f"C = {C:g}")
ax.set(xlabel="x [m]", ylabel="y [m]", title="paths", aspect="equal")
ax.legend(fontsize=8)
ax_slip.set(xlabel="t [s]", ylabel="slip ratio [-]", title="left wheel's slip")
ax_slip.legend(fontsize=8)
ax_loss.set(xlabel="t [s]", ylabel="[W]", title="power the tyres dissipate")
fig.tight_layout()

for C, traj in on_tyres.items():
    gap = ((traj.pose[-1, :2] - ideal.pose[-1, :2]) ** 2).sum() ** 0.5
    never_negative = bool((traj.extra["tyre_dissipation"] >= 0).all())
    print(f"C = {C:4g}: {gap * 1e3:6.1f} mm from ideal rolling after 2 s; dissipation >= 0 throughout: {never_negative}")
