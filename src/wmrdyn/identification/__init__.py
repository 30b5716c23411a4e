"""Identification: a robot's inertial parameters from a log, by least squares on D xi_dot + n(xi) = tau.

The equations of motion of the rigid body (:class:`~wmrdyn.model.body.RigidBody`) are linear in the
inertial parameters theta = (m, m x_bc, m y_bc, I_B), with I_B = I_cz + m (x_bc^2 + y_bc^2) the yaw
inertia about B (Atkeson, An and Hollerbach 1986 for the idea on manipulators):

    tau = Y(xi, xi_dot) theta

    F_x = m (u_dot - r v) - (m x_bc) r^2      - (m y_bc) r_dot
    F_y = m (v_dot + r u) + (m x_bc) r_dot    - (m y_bc) r^2
    M_z = I_B r_dot + (m x_bc)(v_dot + r u)   - (m y_bc)(u_dot - r v)

(:func:`regressor`; the same numbers as :meth:`RigidBody.inverse_dynamics`). A log gives xi at
evenly spaced times and tau; :func:`identify` smooths xi and differentiates it with Savitzky-Golay
filters (Savitzky and Golay 1964), stacks Y over the samples and solves for theta. For a wheeled robot
on ideal rolling with a fixed wheel layout the equations are the admissible projections Sigma^T of
D_w xi_dot + n_w = B w + tau, linear in (theta, I_s) with I_s the wheels' spin inertia.

**The noise model and the estimator.** Each velocity channel c carries white noise of variance
sigma_c^2, and each force row white noise of variance sigma_tau^2 (zero for a commanded input); both
are estimated from the log, from the fourth differences of each channel (var 70 sigma^2 for white
noise), which a smooth signal sampled well above its bandwidth hardly changes: their mean square over
those within five robust standard deviations, so that isolated jumps (a step input) do not count.
The smoothed velocity and its derivative are then xi_s = c0 * xi and xi_dot_s = c1 * xi (the
filters' central coefficients), and the noise enters the regressor itself: least squares on
Y(xi_s, xi_dot_s) is biased towards zero (errors in variables), by E[dY^T dY] theta, which for the
derivative noise (variance sigma^2 |c1|^2, large for short windows) amounts to several standard errors.
:func:`identify` removes that bias in closed form (corrected least squares):

    (Y^T Y - E[dY^T dY] - sum_k (Y_k^T E[dY_k] + E[dY_k]^T Y_k)) theta = Y^T tau - sum_k E[dY_k]^T tau_k

with the expectations from the filters' coefficients and the estimated sigma_c^2. Its covariance
follows the noise through the whole chain instead of treating the residuals as independent (they are
not: the smoothing correlates them over a window, and their own noise is in the regressor): to first
order, theta_hat - theta = -H^-1 sum_m G_m e_m with e_m the raw velocity noise at sample m and G_m its
weight through both filters and the regressor,

    Cov(theta_hat) = H^-1 (sum_m G_m S G_m^T + sum_k Y_k^T S_tau Y_k + M_2) H^-1,

where S = diag(sigma_c^2), H the corrected Y^T Y, and M_2 the variance of the leading second-order term
(the derivative noise times itself, 2 L tr(P_a S P_b S), L the sum of the squared autocorrelations of
c1). The naive sigma^2 (Y^T Y)^-1 is wrong here: the residuals' variance is that of the derivative
noise, but Y^T projects most of it away (the derivative filter's noise is at high frequencies, the
regressor at low ones), so it overstates the spread 2 to 12 times, while ignoring the bias would
leave intervals centred up to 4 standard errors off. A Newey-West (1987) estimate with a Bartlett
kernel over two windows also overstates it (about twice), and a truncated kernel scatters by 45 % from
log to log. ``docs/identification.md`` has the measurements and the coverage test (95 % intervals
over 1000 noisy logs: 94 to 96 % hold the truth).

What the standard errors leave out: the Savitzky-Golay filters' own error on the noise-free signal
(their polynomial does not follow a signal that changes too fast within the window), which shrinks
as the window does; model error (friction, a tyre that slips: :attr:`Identification.misfit` compares
the residuals with what the noise explains); noise that is not white. At noise well above 1e-3 the
expansion's next terms make the standard errors err on the large side (7 to 35 % at 3 to 100
times the noise, measured). Choose the
window short enough for the signal and long enough for the noise: the share of noise in the
regressor (:attr:`Identification.regressor_noise`) grows as the window shortens, and :func:`identify`
warns above 10 %, since the correction is then large and the result rests on the noise model.

**Physical consistency.** A body needs m > 0 and I_cz = I_B - ((m x_bc)^2 + (m y_bc)^2) / m > 0
(D positive definite), and a wheel I_s >= 0. When the unconstrained estimate meets these, it is also
the constrained least-squares estimate (the constraint is not active); when it does not, the
constrained optimum lies on the boundary, where no body exists (m = 0 or I_cz = 0), so
:func:`identify` refuses the log with a ``ValueError`` that shows the estimate, rather than
returning a degenerate body with meaningless standard errors.

**DC motors.** Where the robot has DC motors (``actuators=``) and the log their currents, the wheel
torques are w = eta N (k_t i - b N omega - tau_c s(N omega)), linear in the torque constant and the
friction: three more columns of the same regressor, estimated jointly with theta (one of m and I_s given
fixes the scale, both for a differential drive), and with the voltages, V = R i + k_e N omega gives the
resistance and the back-EMF constant in a second least-squares step (:mod:`.motors`).

The subpackage's modules, in the order of the work: ``excitation`` (an input that excites every
parameter), ``regressor`` (Y, and the rows a model's log is fitted to), ``logs`` (reading and checking
a log), ``filters`` (the Savitzky-Golay filters and the noise estimate), ``estimate`` (:func:`identify`:
the corrected least squares and its covariance), ``checks`` (what a log must show, refused in its
words), ``result`` (:class:`Identification`), ``geometry`` (:func:`wheel_geometry`, from the
kinematics alone) and ``motors`` (the DC motors' columns and the electrical step, :class:`MotorEstimate`).
"""

from .estimate import identify
from .excitation import MULTISINE_FREQUENCIES, multisine
from .filters import DEFAULT_POLYORDER, DEFAULT_WINDOW
from .geometry import WheelGeometry, wheel_geometry
from .motors import MotorEstimate
from .regressor import THETA, inertial_parameters, regressor
from .result import POOR_EXCITATION, Identification, IdentificationWarning

__all__ = [
    "identify",
    "Identification",
    "IdentificationWarning",
    "regressor",
    "inertial_parameters",
    "multisine",
    "wheel_geometry",
    "WheelGeometry",
    "MotorEstimate",
    "MULTISINE_FREQUENCIES",
    "THETA",
    "DEFAULT_WINDOW",
    "DEFAULT_POLYORDER",
    "POOR_EXCITATION",
]
