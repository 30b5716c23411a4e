"""
DC motors between the input and the wheels
==========================================

A wheel torque is what a motor gives. ``wmrdyn.DCMotor`` sits between the input and each driven wheel:
the input becomes a voltage, clipped to the supply; the back EMF, the current limit, the gear's ratio
and efficiency and the rotor's reflected inertia decide the torque at the wheel. Here a 10 kg
differential drive on two 12 V gear motors (from their datasheet: 2 N m stall torque and 20 rad/s
without load at the output, 10 A stall current) starts from rest at full voltage and turns left after
1 s, with and without a 4 A current limit: the limit caps the starting current and torque, and the robot
takes longer to reach the speed the back EMF allows. The electrical energy balances the kinetic energy
and the losses.
"""

import matplotlib.pyplot as plt

import wmrdyn


def robot(**limit):
    motor = wmrdyn.DCMotor.from_datasheet(12.0, 2.0, 20.0, stall_current=10.0, output=True, gear_ratio=20.0, **limit)
    return wmrdyn.DifferentialDrive(
        wmrdyn.RigidBody(10.0, 0.3), wheel_radius=0.08, half_track=0.2, wheel_mass=0.5, wheel_spin_inertia=2e-3, actuators=motor
    )


volts = ([0.0, 1.0, 1.001, 2.0], [[12.0, 12.0], [12.0, 12.0], [6.0, 12.0], [6.0, 12.0]])  # [left, right] [V]
# backend="numpy": the kernels' NumPy twin, the same numbers without a compile
runs = {
    name: wmrdyn.simulate(model, duration=2.0, dt=1e-3, wheel_voltages=volts, backend="numpy", progress=False)
    for name, model in {"no current limit": robot(), "4 A current limit": robot(current_limit=4.0)}.items()
}
print(robot(current_limit=4.0).actuators[0])  # k_t, R and k_e from the datasheet

fig, axes = plt.subplots(1, 3, figsize=(12, 3.6), sharex=True)
for name, traj in runs.items():
    axes[0].plot(traj.t, traj.velocity[:, 0], label=name)
    axes[1].plot(traj.t, traj.extra["motor_currents"][:, 1], label=name)
    axes[2].plot(traj.t, traj.extra["motor_torques"][:, 1], label=name)
axes[0].set(xlabel="t [s]", ylabel="u [m/s]", title="surge speed")
axes[1].set(xlabel="t [s]", ylabel="[A]", title="right motor's current")
axes[2].set(xlabel="t [s]", ylabel="[N m]", title="right wheel's torque")
for ax in axes:
    ax.legend(fontsize=8)
fig.tight_layout()

# the energy line: the electrical energy put in, less the copper and friction losses (traj.work), is the
# kinetic energy gained, to the trapezoid rule's error on the samples
for name, traj in runs.items():
    gained = traj.kinetic_energy[-1] - traj.kinetic_energy[0]
    print(f"{name}: electrical energy - losses = {traj.work[-1]:.5f} J, kinetic energy gained = {gained:.5f} J")
