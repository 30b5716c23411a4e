"""
A thousand robots in one call
=============================

``simulate_batch`` runs N robots at once, each with its own parameters: here a thousand rigid bodies
whose mass, yaw inertia and centroid are drawn at random, all started alike and pushed by the same
body-frame force and moment. Where the centroid sits decides where each robot goes: the force acts at
B, away from C, so it also turns the body.
"""

import matplotlib.pyplot as plt
import numpy as np

import wmrdyn

N = 1000
rng = np.random.default_rng(1)
robots = wmrdyn.RigidBody(mass=rng.uniform(8, 16, N), inertia=rng.uniform(0.4, 1.0, N), centroid=rng.uniform(-0.2, 0.2, (N, 2)))
# one call for all of them; backend="numpy" runs the kernels' NumPy twin (the same numbers), which is
# quick for a job this small: leave it out and large jobs run in the compiled kernels
batch = wmrdyn.simulate_batch(
    robots, duration=3.0, dt=1e-2, velocity=(0.5, 0.0, 0.0), tau=(2.0, 0.0, 0.0), save_every=5, backend="numpy", progress=False
)
print(batch.pose.shape)  # (N, K, 3): robots, saved samples, (x, y, psi)

fig, (ax, ax_final) = plt.subplots(1, 2, figsize=(10, 4.2))
for i in range(0, N, 20):
    ax.plot(batch.pose[i, :, 0], batch.pose[i, :, 1], lw=0.7, color=plt.cm.coolwarm((robots.centroid[i, 1] + 0.2) / 0.4))
ax.set(xlabel="x [m]", ylabel="y [m]", title="every 20th path, coloured by y_bc", aspect="equal")
final = batch.pose[:, -1]
points = ax_final.scatter(robots.centroid[:, 0], robots.centroid[:, 1], c=np.degrees(final[:, 2]), s=6, cmap="viridis")
ax_final.set(xlabel="x_bc [m]", ylabel="y_bc [m]", title="heading after 3 s, by centroid", aspect="equal")
fig.colorbar(points, ax=ax_final, label="psi [deg]")
fig.tight_layout()
