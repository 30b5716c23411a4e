"""A batch of skid-steer robots in wmrdyn's compiled kernels against MuJoCo's ``rollout`` of the same
platform on cylinder wheels with friction contacts: one section of ``benchmarks/run.py``'s report.

    python benchmarks/skid_steer.py [--smoke]     # the section alone, printed (and the figure written)

The platform: chassis 20 kg, yaw inertia 1 kg m^2, centroid at B, 0.1 m above the ground; wheels
R = 0.1 m at (+-0.25, +-0.3) m, 0.5 kg and 0.01 kg m^2 about the axle each, the two on a side geared
together (wmrdyn: ``SkidSteer`` with ``cg_height=0.1``; MuJoCo: a joint equality between them),
friction mu = 0.6 (wmrdyn: ``Coulomb(0.6, slip_speed=0.01)``, isotropic like MuJoCo's elliptic friction
cones, sliding friction only). Torques [left, right] = [3, 3] N m for 0.2 s, then [-2, 6] N m: forward,
then a left turn. 1000 robots each. Each runs at the step it needs: wmrdyn RK4 at 4e-4 s (under the
model's stable-step estimate, 4.3e-4 s) or the linearly implicit ROS2 at 1e-3 s (what the default
method picks at that step), MuJoCo ``implicitfast`` at its usual 1e-3 s. Since the steps differ, the
speed is compared as simulated robot-seconds per wall-clock second (robot-steps per second beside it).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
M, I, R, A, B, W_M, W_I, MU = 20.0, 1.0, 0.1, 0.25, 0.3, 0.5, 0.01, 0.6
DT_OURS, DT_ROS2, DT_MUJOCO = 4e-4, 1e-3, 1e-3
SIZES = {
    "full": dict(duration=1.0, robots=1000, mujoco_robots=1000, repeats=2),
    "smoke": dict(duration=0.02, robots=4, mujoco_robots=2, repeats=1),
}


def mjcf(dt: float = DT_MUJOCO) -> str:
    """The MJCF text of the platform: a free chassis on four hinged cylinders, the pairs on a side equal."""
    wheels = "".join(
        f"""
      <body name="{name}" pos="{x} {y} 0">
        <joint name="{name}" type="hinge" axis="0 1 0"/>
        <geom type="cylinder" size="{R} 0.03" euler="90 0 0" friction="{MU} 0 0" condim="3" mass="0"/>
        <inertial pos="0 0 0" mass="{W_M}" diaginertia="{W_I / 2} {W_I} {W_I / 2}"/>
      </body>"""
        for name, x, y in (("fl", A, B), ("fr", A, -B), ("rl", -A, B), ("rr", -A, -B))
    )
    return f"""<mujoco>
  <option timestep="{dt}" integrator="implicitfast" gravity="0 0 -9.81" cone="elliptic"/>
  <worldbody>
    <geom type="plane" size="100 100 0.1" friction="{MU} 0 0"/>
    <body name="chassis" pos="0 0 {R}">
      <freejoint/>
      <inertial pos="0 0 0" mass="{M}" diaginertia="{I} {I} {I}"/>{wheels}
    </body>
  </worldbody>
  <equality><joint joint1="fl" joint2="rl"/><joint joint1="fr" joint2="rr"/></equality>
  <actuator><motor joint="fl"/><motor joint="fr"/></actuator>
</mujoco>"""


def torques(t) -> np.ndarray:
    """[left, right] [N m] at times t [s]."""
    t = np.asarray(t, dtype=float)
    return np.where((t < 0.2)[..., None], np.array([3.0, 3.0]), np.array([-2.0, 6.0]))


def ours_robot(n: int = 1, combined: bool = True):
    """The platform in wmrdyn (``combined=False``: Kozlowski and Pazderski's per-axis friction)."""
    import wmrdyn

    chassis = wmrdyn.RigidBody(np.full(n, M), np.full(n, I), np.zeros((n, 2))) if n > 1 else wmrdyn.RigidBody(M, I)
    law = wmrdyn.Coulomb(MU, slip_speed=0.01, combined=combined)
    return wmrdyn.SkidSteer(chassis, R, A, B, wheel_mass=W_M, wheel_spin_inertia=W_I, ground=law, cg_height=R)


def ours(duration: float, n: int, save_every: int = 0, threads=None, backend="numba", method="rk4", combined=True):
    import wmrdyn

    table = wmrdyn.InputTable(
        [0.0, 0.2 - 1e-9, 0.2, max(duration, 0.2 + 1e-9)], [[3.0, 3.0], [3.0, 3.0], [-2.0, 6.0], [-2.0, 6.0]], name="wheel_torques"
    )
    dt = DT_ROS2 if method == "ros2" else DT_OURS
    return wmrdyn.simulate_batch(ours_robot(n, combined), duration=duration, dt=dt, wheel_torques=table, save_every=save_every,
                                 threads=threads, backend=backend, method=method, progress=False)  # fmt: skip


def mujoco_run(duration: float, n: int, threads: int = 1):
    """(wall seconds, states (n, steps, nstate)) of ``rollout`` over n robots."""
    import mujoco
    from mujoco import rollout

    model = mujoco.MjModel.from_xml_string(mjcf())
    data = [mujoco.MjData(model) for _ in range(threads)]
    spec = mujoco.mjtState.mjSTATE_FULLPHYSICS
    s0 = np.empty(mujoco.mj_stateSize(model, spec))
    mujoco.mj_getState(model, data[0], s0, spec)
    steps = int(round(duration / DT_MUJOCO))
    control = np.ascontiguousarray(np.broadcast_to(torques(np.arange(steps) * DT_MUJOCO), (n, steps, 2)))
    state0 = np.ascontiguousarray(np.broadcast_to(s0, (n, s0.size)))
    start = time.perf_counter()
    if threads == 1:
        states, _ = rollout.rollout(model, data[0], state0, control, nstep=steps)
    else:
        with rollout.Rollout(nthread=threads) as pool:
            states, _ = pool.rollout(model, data, state0, control, nstep=steps)
    return time.perf_counter() - start, states


def _mujoco_pose(states) -> np.ndarray:
    """(x, y, psi) of the chassis from rollout states (time, qpos at columns 1.. of the full physics state)."""
    q = states[..., 1:8]
    w, z = q[..., 3], q[..., 6]
    return np.stack([q[..., 0], q[..., 1], 2.0 * np.arctan2(z, w)], axis=-1)


def section(smoke: bool = False, threads_all: int = 1) -> list[str]:
    """The report's section (and, in a full run, docs/figures/skid_steer_paths.png)."""
    size = SIZES["smoke" if smoke else "full"]
    L = ["## Skid-steer: wmrdyn's tyres against MuJoCo's contacts", "", __doc__.split("\n\n")[2].replace("\n", " ").strip(), ""]
    try:
        import mujoco  # noqa: F401
    except ImportError:
        return L + ["Not run: MuJoCo is not installed.", ""]
    duration, N, Nm = size["duration"], size["robots"], size["mujoco_robots"]
    backend = "numpy" if smoke else "numba"
    ours(duration, 1, backend=backend)  # warm-up: the compile or the cache load
    rows = []
    for threads in sorted({1, threads_all}):
        th = threads if backend == "numba" else None
        wall = min(_timed(lambda: ours(duration, N, threads=th, backend=backend)) for _ in range(size["repeats"]))
        rows.append(
            (
                f"wmrdyn simulate_batch, {N} skid-steers, Coulomb tyres, RK4 dt = {DT_OURS:g} s, final state only",
                threads,
                N * duration / wall,
                DT_OURS,
            )
        )
        wall = min(_timed(lambda: ours(duration, N, threads=th, backend=backend, method="ros2")) for _ in range(size["repeats"]))
        rows.append(
            (
                f"wmrdyn simulate_batch, {N} skid-steers, Coulomb tyres, ROS2 dt = {DT_ROS2:g} s, final state only",
                threads,
                N * duration / wall,
                DT_ROS2,
            )
        )
        wall_m = min(mujoco_run(duration, Nm, threads)[0] for _ in range(size["repeats"]))
        rows.append(
            (
                f"mujoco.rollout, {Nm} skid-steers, cylinder wheels, implicitfast dt = {DT_MUJOCO:g} s",
                threads,
                Nm * duration / wall_m,
                DT_MUJOCO,
            )
        )
    L += [
        "| contender | threads | simulated robot-seconds per second | robot-steps per second | vs mujoco.rollout, same threads |",
        "| --- | --- | --- | --- | --- |",
    ]
    base = {t: v for name, t, v, _ in rows if name.startswith("mujoco")}
    for name, t, v, dt in rows:
        L.append(f"| {name} | {t} | {v:.3g} | {v / dt:.3g} | {v / base[t]:.3g}x |")
    # the paths of one robot over the run, side by side
    every = max(1, int(round(DT_MUJOCO / DT_OURS)))
    one = ours(duration, 1, save_every=every, backend=backend)
    axes = ours(duration, 1, save_every=every, backend=backend, combined=False)
    _, states = mujoco_run(duration, 1)
    mj = _mujoco_pose(states[0])
    end_ours, end_axes, end_mj = one.pose[0, -1], axes.pose[0, -1], mj[-1]
    implicit = ours(duration, 1, backend=backend, method="ros2").final_pose[0]

    def pose(p):
        return f"({p[0]:.3f} m, {p[1]:.3f} m, {p[2]:.3f} rad)"

    L += [
        "",
        f"ROS2 at {DT_ROS2:g} s ends {np.max(np.abs(implicit - end_ours)):.2g} (m or rad) from RK4 at {DT_OURS:g} s.",
        f"One robot after {duration:g} s, (x, y, psi): wmrdyn {pose(end_ours)}; wmrdyn with Kozlowski and Pazderski's "
        f"per-axis friction (``combined=False``) {pose(end_axes)}; MuJoCo {pose(end_mj)}.",
        "",
    ]
    if not smoke:
        _figure(one, axes, mj, duration)
        L += [
            "![The paths](figures/skid_steer_paths.png)",
            "",
            "All three drive forward alike (the same friction limit along the wheels, the same inertia), and all",
            "turn left once the torques part; how far depends on the friction model, since turning a skid-steer",
            "is lateral sliding. The right side's 60 N of traction is close to its wheels' limit of",
            "mu m g / 2 = 65 N: under isotropic friction the tread's slip along the wheel then takes most of",
            "mu F_z, little is left to resist the sideways slide, and the robot turns most. With each axis on",
            "its own the lateral friction stays mu F_z whatever the tread does, its moment mu m g a = 32 N m",
            "exceeds the torques' b (F_right - F_left) = 24 N m, and the robot barely turns. MuJoCo's",
            "elliptic cone is isotropic like wmrdyn's default, and it turns in between: its contacts are soft",
            "(a stiffness and damping of their own, so friction builds over the contact's time constant",
            "rather than at the 0.01 m/s of wmrdyn's regularization), there are two on each cylinder's rim,",
            "across the wheel's width, which add a scrubbing moment, and its loads follow the chassis as it",
            "pitches and rolls on them, where wmrdyn's come from the rigid-chassis balance.",
            "",
        ]
    return L


def _timed(fn) -> float:
    start = time.perf_counter()
    fn()
    return time.perf_counter() - start


def _figure(one, axes, mj, duration) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(5.5, 4.0))
    ax.plot(one.pose[0, :, 0], one.pose[0, :, 1], label="wmrdyn (isotropic Coulomb tyres)")
    ax.plot(axes.pose[0, :, 0], axes.pose[0, :, 1], ":", label="wmrdyn (per-axis Coulomb, Kozlowski-Pazderski)")
    ax.plot(mj[:, 0], mj[:, 1], "--", label="MuJoCo (cylinder contacts, elliptic cones)")
    ax.set_xlabel("x [m]")
    ax.set_ylabel("y [m]")
    ax.set_title(f"Skid-steer: forward 0.2 s, then a left turn ({duration:g} s)")
    ax.axis("equal")
    ax.grid(True, alpha=0.3)
    ax.legend()
    fig.tight_layout()
    path = ROOT / "docs" / "figures" / "skid_steer_paths.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110)
    plt.close(fig)


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "src"))
    print("\n".join(section(smoke="--smoke" in sys.argv)))
