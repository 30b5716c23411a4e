"""
A Gymnasium environment on the batch
====================================

``wmrdyn.envs`` registers Gymnasium environments whose physics is the library's (needs
``pip install 'wmrdyn[envs]'``). A native vector environment steps all of its N robots in one
``simulate_batch`` call, each with its own randomized mass, inertia, centroid and motors. Here
``wmrdyn/GoToPose-v0``, a differential drive on DC motors that must reach a goal pose, driven by the
task's baseline controller (Aicardi et al.'s polar pose law) in 12 environments at once, each from its
own seed. Each path is drawn until its episode ends.
"""

import gymnasium
import matplotlib.pyplot as plt
import numpy as np

import wmrdyn.envs

N = 12
# backend="numpy": simulate_batch's NumPy twin, the same numbers without compiling the kernel first
envs = gymnasium.make_vec("wmrdyn/GoToPose-v0", num_envs=N, vectorization_mode="vector_entry_point", backend="numpy")
policy = wmrdyn.envs.baseline("wmrdyn/GoToPose-v0")
obs, info = envs.reset(seed=0)  # environment i seeded 0 + i
print("randomized masses [kg]:", np.round(info["randomization"]["mass"], 2))

pose = envs.unwrapped.batch.state["pose"]  # (N, 3): each robot's pose in I
start = pose.copy()
psi = start[:, 2]
goal = start[:, :2] + np.column_stack(
    [np.cos(psi) * obs[:, 0] - np.sin(psi) * obs[:, 1], np.sin(psi) * obs[:, 0] + np.cos(psi) * obs[:, 1]]
)  # obs[:, :2]: the goal in B
paths, running, success = [start[:, :2].copy()], np.ones(N, dtype=bool), np.zeros(N, dtype=bool)
while running.any():
    obs, reward, terminated, truncated, info = envs.step(policy(obs))
    ended = running & (terminated | truncated)
    success |= ended & info["is_success"]
    position = envs.unwrapped.batch.state["pose"][:, :2].copy()
    paths.append(np.where(running[:, None], position, np.nan))  # an ended episode resets at the next step
    running &= ~ended
paths = np.array(paths)
print(f"reached the goal: {success.sum()} of {N}, in {len(paths) - 1} actions at most")

fig, ax = plt.subplots(figsize=(6, 6))
for i in range(N):
    (line,) = ax.plot(paths[:, i, 0], paths[:, i, 1], lw=1)
    ax.plot(*goal[i], "*", color=line.get_color(), ms=10)
ax.plot(0.0, 0.0, "ko", label="start (the origin, a random heading)")
ax.set(xlabel="x [m]", ylabel="y [m]", title="GoToPose-v0 under its baseline: paths to the goals (stars)", aspect="equal")
ax.legend(fontsize=8, loc="lower left")
fig.tight_layout()
