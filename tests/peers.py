"""The same rigid body in MuJoCo and in Pinocchio: the peers wmrdyn is checked and timed against.

MuJoCo: an MJCF model with three joints (slide x, slide y, hinge z at B), the inertial at the
centroid C, and three motors on a site at B whose gears apply (F_x, F_y, M_z) in B axes; its
generalized coordinates are eta = (x, y, psi) and its velocities eta_dot = J(psi) xi.

Pinocchio: a ``JointModelPlanar`` whose configuration is (x, y, cos psi, sin psi) and whose velocity
is xi = (u, v, r) in the joint (body) frame; its ``crba``, ``nonLinearEffects`` and ``aba`` are D,
n(xi) and D^-1 (tau - n(xi)).

Both libraries are imported only when these functions are called (they are test dependencies).
"""

from __future__ import annotations

import numpy as np

from wmrdyn import _validate as check
from wmrdyn import RigidBody

__all__ = ["mujoco_xml", "mujoco_model", "mujoco_state", "mujoco_rollout", "pinocchio_model", "pinocchio_rk4"]


def _scalars(body: RigidBody):
    if not isinstance(body, RigidBody) or body.batch_shape != ():
        raise ValueError(f"body: expected a RigidBody with scalar parameters, got {body!r}")
    return float(body.mass), float(body.inertia), float(body.x_bc), float(body.y_bc)


def mujoco_xml(body: RigidBody, dt: float, *, integrator: str = "RK4") -> str:
    """The MJCF text of ``body``: no gravity, no contacts, ``integrator`` with time step ``dt`` [s].

    Parameters
    ----------
    body : RigidBody
        Scalar parameters: m [kg], I_cz [kg m^2], centroid (x_bc, y_bc) [m] in B.
    dt : float
        MuJoCo's ``timestep`` [s].
    integrator : str
        MuJoCo's integrator: ``"RK4"``, ``"Euler"``, ``"implicit"`` or ``"implicitfast"``.
    """
    m, I, xb, yb = _scalars(body)
    dt = float(check.positive("dt", dt))
    # The x and y inertia only have to make a valid tensor: the joints let the body turn about z alone.
    return f"""<mujoco model="wmrdyn-rigid-body">
  <option timestep="{dt!r}" integrator="{integrator}" gravity="0 0 0">
    <flag contact="disable" constraint="disable"/>
  </option>
  <worldbody>
    <body name="robot">
      <joint name="x" type="slide" axis="1 0 0"/>
      <joint name="y" type="slide" axis="0 1 0"/>
      <joint name="psi" type="hinge" axis="0 0 1"/>
      <inertial pos="{xb!r} {yb!r} 0" mass="{m!r}" diaginertia="{I!r} {I!r} {I!r}"/>
      <site name="B" pos="0 0 0"/>
    </body>
  </worldbody>
  <actuator>
    <motor name="Fx" site="B" gear="1 0 0 0 0 0"/>
    <motor name="Fy" site="B" gear="0 1 0 0 0 0"/>
    <motor name="Mz" site="B" gear="0 0 0 0 0 1"/>
  </actuator>
</mujoco>
"""


def mujoco_model(body: RigidBody, dt: float, *, integrator: str = "RK4"):
    """A compiled ``mujoco.MjModel`` of :func:`mujoco_xml`."""
    import mujoco

    return mujoco.MjModel.from_xml_string(mujoco_xml(body, dt, integrator=integrator))


def mujoco_state(model, pose, velocity) -> np.ndarray:
    """MuJoCo's full physics states, shape (N, nstate), for poses eta and body velocities xi (N, 3).

    qpos = eta = (x [m], y [m], psi [rad]); qvel = eta_dot = J(psi) xi.
    """
    import mujoco

    pose = np.atleast_2d(check.vector("pose", pose, 3))
    velocity = np.atleast_2d(check.vector("velocity", velocity, 3))
    pose, velocity = np.broadcast_arrays(pose, velocity)
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    data = mujoco.MjData(model)
    out = np.empty((pose.shape[0], mujoco.mj_stateSize(model, spec)))
    for k, (eta, xi) in enumerate(zip(pose, velocity)):
        c, s = np.cos(eta[2]), np.sin(eta[2])
        data.time = 0.0
        data.qpos[:] = eta
        data.qvel[:] = [c * xi[0] - s * xi[1], s * xi[0] + c * xi[1], xi[2]]
        mujoco.mj_getState(model, data, out[k], spec)
    return out


def mujoco_rollout(body: RigidBody, *, dt: float, n_steps: int, pose, velocity, tau, threads: int = 1):
    """Final (pose, velocity), each (N, 3), after ``n_steps`` of MuJoCo's RK4 through ``mujoco.rollout``.

    Parameters
    ----------
    body : RigidBody
        Scalar parameters, shared by the N robots.
    dt : float
        Step [s].
    n_steps : int
        Steps, passed to ``rollout`` as ``nstep``.
    pose, velocity : array_like, shape (N, 3) or (3,)
        Initial eta in I and xi in B.
    tau : array_like, shape (N, 3) or (3,)
        Constant (F_x [N], F_y [N], M_z [N m]) in B: the motor controls.
    threads : int
        1 runs on the calling thread; more uses a pool of that many threads.
    """
    from mujoco import rollout

    model = mujoco_model(body, dt)
    state0 = mujoco_state(model, pose, velocity)
    control = np.broadcast_to(np.atleast_2d(check.vector("tau", tau, 3)), (state0.shape[0], 3))[:, None, :]
    state = _run_rollout(rollout, model, state0, np.ascontiguousarray(control), int(n_steps), int(threads))
    qpos, qvel = state[:, -1, 1:4], state[:, -1, 4:7]
    c, s = np.cos(qpos[:, 2]), np.sin(qpos[:, 2])
    xi = np.stack([c * qvel[:, 0] + s * qvel[:, 1], -s * qvel[:, 0] + c * qvel[:, 1], qvel[:, 2]], axis=-1)
    return qpos.copy(), xi


def _run_rollout(rollout, model, state0, control, n_steps, threads, out=None):
    import mujoco

    if threads <= 1:
        return rollout.rollout(model, mujoco.MjData(model), state0, control, nstep=n_steps, state=out)[0]
    with rollout.Rollout(nthread=threads) as pool:
        datas = [mujoco.MjData(model) for _ in range(threads)]
        return pool.rollout(model, datas, state0, control, nstep=n_steps, state=out)[0]


def pinocchio_model(body: RigidBody):
    """(model, data) of Pinocchio: one ``JointModelPlanar`` carrying ``body``, no gravity."""
    import pinocchio as pin

    m, I, xb, yb = _scalars(body)
    model = pin.Model()
    joint = model.addJoint(0, pin.JointModelPlanar(), pin.SE3.Identity(), "planar")
    model.appendBodyToJoint(joint, pin.Inertia(m, np.array([xb, yb, 0.0]), np.diag([I, I, I])), pin.SE3.Identity())
    model.gravity = pin.Motion.Zero()
    return model, model.createData()


def pinocchio_rk4(body: RigidBody, *, dt: float, n_steps: int, pose, velocity, tau) -> tuple[np.ndarray, np.ndarray]:
    """Final (eta, xi), each (3,), of a Python RK4 loop on eta_dot = J(psi) xi, xi_dot = ``pin.aba``.

    Parameters
    ----------
    body : RigidBody
        Scalar parameters.
    dt : float
        Step [s].
    n_steps : int
        Steps.
    pose, velocity, tau : array_like, shape (3,)
        Initial eta in I, xi in B, and the constant tau = (F_x [N], F_y [N], M_z [N m]) in B.
    """
    import pinocchio as pin

    model, data = pinocchio_model(body)
    tau = np.array(check.vector("tau", tau, 3), dtype=float)

    def f(y):
        c, s = np.cos(y[2]), np.sin(y[2])
        q = np.array([y[0], y[1], c, s])
        a = pin.aba(model, data, q, y[3:], tau)
        return np.array([c * y[3] - s * y[4], s * y[3] + c * y[4], y[5], a[0], a[1], a[2]])

    y = np.concatenate([check.vector("pose", pose, 3), check.vector("velocity", velocity, 3)]).astype(float)
    h = float(dt)
    for _ in range(int(n_steps)):
        k1 = f(y)
        k2 = f(y + 0.5 * h * k1)
        k3 = f(y + 0.5 * h * k2)
        k4 = f(y + h * k3)
        y = y + (h / 6.0) * (k1 + 2.0 * k2 + 2.0 * k3 + k4)
    return y[:3], y[3:]
