"""
Linearize and design an LQR
===========================

``wmrdyn.control.linearize`` gives the exact Jacobians A = df/dx and B = df/du of a model's state
equations x_dot = f(x, u), here a differential drive whose centroid sits 0.1 m ahead of its axle,
along a straight run at 1 m/s on the x axis. Along that line A and B are constant, so one LQR gain
(from SciPy's Riccati solver; python-control's ``lqr`` gives the same) brings the robot onto it from
0.5 m aside and 0.3 rad off its heading. The law runs in ``simulate`` as a Python function of the pose
and body velocity.
"""

import matplotlib.pyplot as plt
import numpy as np
from scipy.linalg import solve_continuous_are

import wmrdyn
from wmrdyn.control import linearize, state_equations

chassis = wmrdyn.RigidBody(10.0, 0.5, (0.1, 0.0))
robot = wmrdyn.DifferentialDrive(chassis, wheel_radius=0.1, half_track=0.3, wheel_spin_inertia=0.01)
eq = state_equations(robot)  # x: the pose, then the mobility coordinates
print(eq.states)

speed = 1.0  # m/s along the x axis
A, B = linearize(robot, velocity=(speed, 0.0, 0.0))
B_w = B[:, eq.input_slice("wheel_torques")]  # the columns of the two wheel torques
Q, R = np.diag([10.0, 10.0, 10.0, 1.0, 1.0]), np.diag([1.0, 1.0])
K = np.linalg.solve(R, B_w.T @ solve_continuous_are(A, B_w, Q, R))
print("closed-loop poles [1/s]:", np.round(np.linalg.eigvals(A - B_w @ K), 3))

x_ref0 = eq.state(velocity=(speed, 0.0, 0.0))  # the reference state at t = 0


def wheel_torques(t, pose, velocity):
    error = eq.state(pose, velocity) - (x_ref0 + [speed * t, 0.0, 0.0, 0.0, 0.0])
    return -K @ error  # [left, right] N m


traj = wmrdyn.simulate(
    robot, duration=10.0, dt=0.01, pose=(0.0, 0.5, 0.3), velocity=(speed, 0.0, 0.0), wheel_torques=wheel_torques, progress=False
)
print("final pose:", np.round(traj.pose[-1], 6))

fig, (ax, ax_torque) = plt.subplots(2, 1, figsize=(8, 5), sharex=True)
ax.plot(traj.t, traj.pose[:, 1], label="y [m]")
ax.plot(traj.t, traj.pose[:, 2], label="psi [rad]")
ax.axhline(0.0, color="grey", lw=0.5)
ax.set(title="onto the line y = 0 at 1 m/s")
ax.legend()
ax_torque.plot(traj.t, traj.extra["wheel_torques"], label=["left", "right"])
ax_torque.set(xlabel="t [s]", ylabel="wheel torque [N m]")
ax_torque.legend()
fig.tight_layout()
