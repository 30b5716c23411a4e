"""
Identify a robot from a noisy log
=================================

``wmrdyn.identify`` recovers the mass, the centroid and the yaw inertia of a body from a log of its
velocity and of the force that moved it, by least squares on the equations of motion, which are linear
in those parameters. The velocities are smoothed and differentiated with Savitzky-Golay filters, the
bias the noise puts into the regressor is removed, and the standard errors follow the noise through the
filters. Here the log is a simulation of a known robot under a multisine force, with white noise added
to the logged velocity: the estimates should land within a few standard errors of the truth.
"""

import matplotlib.pyplot as plt
import numpy as np

import wmrdyn
from wmrdyn.identification import identify, multisine

truth = wmrdyn.RigidBody(12.0, 0.4, (0.08, -0.03))  # the robot to be recovered
tau = multisine(20.0, [10.0, 10.0, 0.6], offset=[3.0, 0.0, 0.0])  # F_x, F_y [N], M_z [N m]: rich enough to excite it all
# backend="numpy": the kernels' NumPy twin, the same numbers without a compile
log = wmrdyn.simulate(truth, duration=20.0, dt=2e-3, save_every=5, tau=tau, velocity=(0.5, 0.0, 0.2), backend="numpy", progress=False)
rng = np.random.default_rng(1)
noisy = wmrdyn.Trajectory(
    log.t, log.pose, log.velocity + 1e-3 * rng.standard_normal(log.velocity.shape), log.tau, log.kinetic_energy
)  # white noise of 1e-3 on u, v, r

fit = identify(noisy)
print(fit.summary())

true_values = {"mass": 12.0, "x_bc": 0.08, "y_bc": -0.03, "inertia": 0.4}
fig, (ax_fit, ax_err) = plt.subplots(1, 2, figsize=(11, 3.8), gridspec_kw={"width_ratios": [2, 1]})
ax_fit.plot(fit.t, fit.tau[:, 0], lw=0.8, label="F_x logged")
ax_fit.plot(fit.t, fit.tau_fit[:, 0], "--", lw=0.8, label="F_x of the fitted model")
ax_fit.plot(fit.t, fit.residuals[:, 0], lw=0.6, label="residual")
ax_fit.set(xlabel="t [s]", ylabel="[N]", title="the fit")
ax_fit.legend(fontsize=8)
names = list(true_values)
z = [(fit.parameters[n] - true_values[n]) / fit.stderr[n] for n in names]
ax_err.errorbar(z, range(len(names)), xerr=1.96, fmt="o", capsize=3)
ax_err.axvline(0.0, color="grey", lw=0.5)
ax_err.set(yticks=range(len(names)), yticklabels=names, xlabel="(estimate - truth) / standard error", title="95 % intervals")
fig.tight_layout()
