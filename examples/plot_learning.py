"""
Learning GoToPose with no deep-learning dependency
==================================================

``wmrdyn.envs.cross_entropy`` learns a linear policy, a = clip(phi(o) W + b, -1, 1), on five features
of the observation: the goal in polar coordinates about the robot (min(rho, 1) cos(alpha), alpha,
theta) and the body velocity (u, r). It uses the cross-entropy method, with NumPy alone. Each
iteration runs every candidate's episodes together in one vector environment of population x episodes
robots, then refits a Gaussian over the 12 parameters to the best fifth. The policy starts at zero (the
robot stands still) and is scored on 100 held-out seeds beside the task's baseline (Aicardi et al.'s
polar pose law).

This run is cut to a small budget (16 candidates x 4 episodes x 6 iterations, a few seconds) so that the
gallery builds fast. The full budget, the defaults (48 x 8 x 20), reaches the goal in all of 1000
held-out episodes, as the baseline does, in under a minute on two cores (``docs/envs.md``, Learning).
"""

import matplotlib.pyplot as plt
import numpy as np

import wmrdyn.envs

# backend="numpy": the environments on simulate_batch's NumPy twin, the same numbers without compiling
result = wmrdyn.envs.cross_entropy("wmrdyn/GoToPose-v0", population=16, episodes=4, iterations=6, seed=0, backend="numpy")
curve = result.curve
print(f"learned in {curve.seconds[-1]:.1f} s, {curve.env_steps[-1]:.0f} environment steps")
print("weights W (rows: the features) and bias b:")
print(np.round(result.policy.weights, 2), np.round(result.policy.bias, 2))

# held-out seeds (10^6 on), far from the training ones (0 to 23)
learned = wmrdyn.envs.evaluate(result.policy, "wmrdyn/GoToPose-v0", episodes=100, backend="numpy")
baseline = wmrdyn.envs.evaluate(wmrdyn.envs.baseline("wmrdyn/GoToPose-v0"), "wmrdyn/GoToPose-v0", episodes=100, backend="numpy")
print(f"held-out success: learned {learned.success_rate:.0%}, baseline {baseline.success_rate:.0%}")

k = np.arange(1, len(curve.mean_return) + 1)
fig, (ax_return, ax_success) = plt.subplots(1, 2, figsize=(10, 4))
ax_return.plot(k, curve.mean_return, "o-", label="the mean policy")
ax_return.plot(k, curve.elite_return, "s--", label="the elite candidates")
ax_return.plot(k, curve.population_return, ":", label="all the candidates")
ax_return.set(xlabel="iteration", ylabel="mean return per episode", title="return on the iteration's episodes")
ax_return.legend(fontsize=8)
ax_success.plot(k, curve.success_rate, "o-", label="the mean policy, on the iteration's 4 episodes")
ax_success.axhline(learned.success_rate, color="C0", ls="--", label=f"learned, 100 held-out episodes: {learned.success_rate:.0%}")
ax_success.axhline(baseline.success_rate, color="k", ls=":", label=f"baseline, 100 held-out episodes: {baseline.success_rate:.0%}")
ax_success.set(xlabel="iteration", ylabel="success rate", ylim=(-0.05, 1.05), title="reaching the goal pose")
ax_success.legend(fontsize=8, loc="lower right")
fig.suptitle("GoToPose-v0: the cross-entropy method on a linear policy (small budget)")
fig.tight_layout()
