"""A car-like robot with steering dynamics, checked against a constrained multibody model in Pinocchio.

The reference is a kinematic tree built with Pinocchio, sharing no code with :mod:`wmrdyn.wheeled`:

- root: ``JointModelPlanar`` (x, y, psi of B in I; its velocity is (u, v, r) in the local frame B),
  carrying the chassis (mass, centroid offset, a 3D inertia whose z moment is the yaw inertia);
- each front wheel: a revolute-Z steering joint at the wheel centre (a massless link), then a
  revolute-Y spin joint about the axle carrying the wheel: mass at its centre, inertia
  diag(I_yaw, I_spin, I_yaw) in (rolling direction, axle, vertical), axisymmetric about the axle;
- each rear wheel: the spin joint alone, on the chassis.

M(q) comes from ``pin.crba``, h(q, v) from ``pin.nonLinearEffects`` (3D: the gyroscopic torques of the
spinning wheels are horizontal and no joint takes them). The constraints on the accelerations a:

- imposed steering: a_steer = beta_ddot, with beta(delta) of the Ackermann linkage differentiated
  here with SymPy; the multiplier of this row is the steering actuator's torque;
- rolling without slip: the in-plane velocity of each wheel's contact point is zero,
  P (v_c + omega x (-R z)) = G(q) v = 0, with v_c the wheel centre's velocity and omega the wheel's
  angular velocity (``getJointJacobian``, world-aligned). Its derivative is G a + P (a_c + alpha x (-R z)),
  the drift from ``getClassicalAcceleration``/``getAcceleration`` at a = 0. (The acceleration of the
  material point in contact is not it: that point leaves the ground, and its centripetal part
  -R phi_dot (r + beta_dot) n would be a spurious lateral term.)

The KKT system [[M, -C^T], [C, 0]] [a; lambda] = [Q - h; c] is solved by least squares (the coaxial
rear wheels give dependent rows). Q: the wheel torques on the rear spin joints and tau on the root.
"""

import numpy as np
import pytest
import sympy as sp

pin = pytest.importorskip("pinocchio")

import wmrdyn  # noqa: E402
from wmrdyn import RigidBody  # noqa: E402
from wmrdyn.wheeled.drives import CarLike  # noqa: E402

L_, T_, R_ = 1.25, 0.42, 0.22
M_W, I_SPIN, I_YAW = 2.5, 0.05, 0.08
M_C, I_C, XB, YB = 18.0, 3.5, 0.6, -0.05
WHEELS = [(0.0, T_, False), (0.0, -T_, False), (L_, T_, True), (L_, -T_, True)]  # RL, RR, FL, FR


def _ackermann():
    d = sp.symbols("d")
    funcs = []
    for sign in (-1, 1):  # left, right
        beta = sp.atan2(L_ * sp.sin(d), L_ * sp.cos(d) + sign * T_ * sp.sin(d))
        funcs.append(sp.lambdify(d, [beta, sp.diff(beta, d), sp.diff(beta, d, 2)], "math"))

    def link(s, s_dot, s_ddot):
        """(beta, beta_dot, beta_ddot) of the left and right front wheels."""
        b = np.array([f(s) for f in funcs])
        return b[:, 0], b[:, 1] * s_dot, b[:, 1] * s_ddot + b[:, 2] * s_dot**2

    return link


LINK = _ackermann()


class Reference:
    """The Pinocchio model; ``yaw`` the wheels' yaw inertias (to break it on purpose)."""

    def __init__(self, yaw=(I_YAW,) * 4):
        model = pin.Model()
        model.gravity = pin.Motion.Zero()
        root = model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "chassis")
        model.appendBodyToJoint(root, pin.Inertia(M_C, np.array([XB, YB, 0.0]), np.diag([1.3, 2.1, I_C])), pin.SE3.Identity())
        self.steer, self.spin = [], []
        for i, (x, y, steered) in enumerate(WHEELS):
            place, parent = pin.SE3(np.eye(3), np.array([x, y, 0.0])), root
            if steered:
                parent = model.addJoint(root, pin.JointModelRZ(), place, f"steer{i}")
                self.steer.append(parent)
                place = pin.SE3.Identity()
            j = model.addJoint(parent, pin.JointModelRY(), place, f"spin{i}")
            model.appendBodyToJoint(j, pin.Inertia(M_W, np.zeros(3), np.diag([yaw[i], I_SPIN, yaw[i]])), pin.SE3.Identity())
            self.spin.append(j)
        self.model, self.data = model, model.createData()
        self.iv_steer = [model.joints[j].idx_v for j in self.steer]
        self.iq_steer = [model.joints[j].idx_q for j in self.steer]
        self.iv_spin = [model.joints[j].idx_v for j in self.spin]

    def _contact(self, q, v):
        """G (8, nv) and the drift G_dot v (8,): contact-point velocities in world x, y."""
        model, data, LWA = self.model, self.data, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        pin.forwardKinematics(model, data, q, v, np.zeros(model.nv))
        pin.computeJointJacobians(model, data, q)
        rz = np.array([[0.0, -R_, 0.0], [R_, 0.0, 0.0]])  # x, y rows of (-R z) x w = R z x w
        G, drift = [], []
        for j in self.spin:
            J = pin.getJointJacobian(model, data, j, LWA)
            G.append(J[:2] + rz @ J[3:])
            a_c = pin.getClassicalAcceleration(model, data, j, LWA).linear
            alpha = pin.getAcceleration(model, data, j, LWA).angular
            drift.append(a_c[:2] + rz @ alpha)
        return np.vstack(G), np.concatenate(drift)

    def state(self, psi, xi, s, s_dot):
        """(q, v): the steering angles and rates imposed, the spin rates from G v = 0."""
        beta, beta_dot, _ = LINK(s, s_dot, 0.0)
        q = pin.neutral(self.model)
        q[2:4] = np.cos(psi), np.sin(psi)
        q[self.iq_steer] = beta
        v = np.zeros(self.model.nv)
        v[:3], v[self.iv_steer] = xi, beta_dot
        G, _ = self._contact(q, v)
        rest = [i for i in range(self.model.nv) if i not in self.iv_spin]
        v[self.iv_spin] = np.linalg.lstsq(G[:, self.iv_spin], -G[:, rest] @ v[rest], rcond=None)[0]
        return q, v

    def solve(self, psi, xi, s, s_dot, s_ddot, w, tau=np.zeros(3)):
        """(u_dot, v_dot, r_dot), the steering torques (2,) and the constraint residual |C v|."""
        model, data = self.model, self.data
        q, v = self.state(psi, xi, s, s_dot)
        _, _, beta_ddot = LINK(s, s_dot, s_ddot)
        G, drift = self._contact(q, v)
        M = pin.crba(model, data, q)
        M = np.triu(M) + np.triu(M, 1).T
        h = pin.nonLinearEffects(model, data, q, v)
        Q = np.zeros(model.nv)
        Q[:3], Q[self.iv_spin[:2]] = tau, w
        S = np.eye(model.nv)[self.iv_steer]
        C, c = np.vstack([S, G]), np.concatenate([beta_ddot, -drift])
        K = np.block([[M, -C.T], [C, np.zeros((len(C), len(C)))]])
        sol = np.linalg.lstsq(K, np.concatenate([Q - h, c]), rcond=None)[0]
        a, lam = sol[: model.nv], sol[model.nv :]
        return a[:3], lam[:2], np.max(np.abs(G @ v))


@pytest.fixture(scope="module")
def robot():
    chassis = RigidBody(mass=M_C, inertia=I_C, centroid=(XB, YB))
    return CarLike(chassis, R_, L_, T_, wheel_mass=M_W, wheel_spin_inertia=I_SPIN, wheel_yaw_inertia=I_YAW)


@pytest.fixture(scope="module")
def ref():
    return Reference()


def _random_states(robot, n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        s = rng.uniform(-0.6, 0.6)
        xi = robot.mobility_matrix([s]) @ rng.uniform(-2.5, 2.5, robot.degree_of_mobility)
        yield s, xi, rng.uniform(-2, 2), rng.uniform(-4, 4), rng.uniform(-5, 5, 2), rng.uniform(-3, 3, 3), rng.uniform(-np.pi, np.pi)


def test_accelerations_and_steering_torques_agree_with_pinocchio(robot, ref):
    worst = worst_torque = 0.0
    for s, xi, s_dot, s_ddot, w, tau, psi in _random_states(robot, 25, seed=11):
        got = robot.forward_dynamics(xi, w, steering=[s], steering_rates=[s_dot], steering_accelerations=[s_ddot], tau=tau)
        acc, lam, slip = ref.solve(psi, xi, s, s_dot, s_ddot, w, tau)
        assert slip < 1e-12  # the library's admissible xi satisfies Pinocchio's contact constraints
        worst = max(worst, np.max(np.abs(got - acc)))
        # the library's steering torques, I_yaw (r_dot + beta_ddot), against the multipliers of the steering rows
        torque = I_YAW * (got[2] + LINK(s, s_dot, s_ddot)[2])
        worst_torque = max(worst_torque, np.max(np.abs(torque - lam)))
    assert worst < 1e-10, worst
    assert worst_torque < 1e-10, worst_torque


def test_the_reference_sees_one_sided_yaw_inertia(robot):
    # the comparison can fail: without the front-left wheel's yaw inertia it is off by far more than 1e-10
    broken = Reference(yaw=(I_YAW, I_YAW, 0.0, I_YAW))
    s, xi, s_dot, s_ddot, w, tau, psi = next(_random_states(robot, 1, seed=3))
    got = robot.forward_dynamics(xi, w, steering=[s], steering_rates=[s_dot], steering_accelerations=[s_ddot], tau=tau)
    assert np.max(np.abs(got - broken.solve(psi, xi, s, s_dot, s_ddot, w, tau)[0])) > 1e-4


# the trajectory: s_dot constant (s_ddot = 0, beta_ddot from the linkage alone) or a ramp (s_ddot = its slope);
# the ramp's table runs past the duration, so that every RK4 stage (t = 2 included) sees the slope
DT, DURATION, S0, U0, W = 1e-3, 2.0, -0.25, 1.4, np.array([1.8, 1.1])
POSE0 = np.array([0.3, -0.4, 0.7])
INPUTS = {
    "constant": (lambda t: 0.4, lambda t: 0.0, [0.4]),
    "ramp": (lambda t: 0.5 - 0.3 * t, lambda t: -0.3, (np.array([0.0, 3.0]), np.array([[0.5], [0.5 - 0.9]]))),
}


def _reference_run(ref, xi0, rate, slope):
    def f(t, y):
        psi, xi, s = y[2], y[3:6], y[6]
        acc = ref.solve(psi, xi, s, rate(t), slope(t), W)[0]
        c, sn = np.cos(psi), np.sin(psi)
        return np.concatenate([[c * xi[0] - sn * xi[1], sn * xi[0] + c * xi[1], xi[2]], acc, [rate(t)]])

    y = np.concatenate([POSE0, xi0, [S0]])
    for k in range(round(DURATION / DT)):
        t = k * DT
        k1 = f(t, y)
        k2 = f(t + DT / 2, y + DT / 2 * k1)
        k3 = f(t + DT / 2, y + DT / 2 * k2)
        k4 = f(t + DT, y + DT * k3)
        y = y + DT / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
    return y


@pytest.fixture(scope="module")
def reference_runs(ref):
    xi0 = U0 * np.array([1.0, 0.0, np.tan(S0) / L_])
    return xi0, {name: _reference_run(ref, xi0, rate, slope) for name, (rate, slope, _) in INPUTS.items()}


@pytest.mark.parametrize("api", ["simulate", "simulate_batch"])
@pytest.mark.parametrize("backend", ["numpy", "numba"])
@pytest.mark.parametrize("steering", sorted(INPUTS))
def test_trajectory_agrees_with_pinocchio(robot, ref, reference_runs, api, backend, steering):
    xi0, runs = reference_runs
    rate, slope, given = INPUTS[steering]
    kw = dict(
        duration=DURATION,
        dt=DT,
        pose=POSE0,
        velocity=xi0,
        wheel_torques=W,
        steering=[S0],
        steering_rates=given,
        method="rk4",
        backend=backend,
    )
    if api == "simulate":
        tr = wmrdyn.simulate(robot, **kw)
        pose, xi, s, torques = tr.pose, tr.velocity, tr.extra["steering"], tr.extra["steering_torques"]
    else:
        tr = wmrdyn.simulate_batch(robot, **kw)
        pose, xi, s, torques = tr.pose[0], tr.velocity[0], tr.extra["steering"][0], tr.extra["steering_torques"][0]
    y = runs[steering]
    assert np.max(np.abs(pose[-1] - y[:3])) < 1e-9
    assert np.max(np.abs(xi[-1] - y[3:6])) < 1e-9
    assert abs(s[-1, 0] - y[6]) < 1e-9
    for k in (0, 700, 1500):  # the recorded steering torques are Pinocchio's steering-row multipliers
        t = tr.t[k]
        lam = ref.solve(pose[k, 2], xi[k], s[k, 0], rate(t), slope(t), W)[1]
        assert np.max(np.abs(torques[k] - lam)) < 1e-9
