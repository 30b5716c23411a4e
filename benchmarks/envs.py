"""The Gymnasium environments' speed (issue 23): the native vector environment against Gymnasium's
``SyncVectorEnv`` over the same single environment, and its physics against the batch kernels' own figure.

    python benchmarks/envs.py                    # the full run (N = 4096, compiled; a few minutes), printed
    python benchmarks/envs.py --backend numpy    # the same on the NumPy twin
    python benchmarks/envs.py --smoke            # a tiny run on the twin: checks that the script works

For each task, in rounds that take turns (so that the contenders share the machine's load):

- the native vector environment, ``gymnasium.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``,
  reset with seed 0 and stepped under uniformly random actions in [-1, 1] (the same sequence every
  round; autoresets included where episodes end);
- ``gymnasium.vector.SyncVectorEnv`` over 16 copies of the single environment ``gymnasium.make(id)``, the
  same way: its rate per environment is what a Python loop over single environments gives;
- the batch kernels' own figure: one ``simulate_batch`` of the same N robots (the vector environment's
  model after its reset) for one action's physics steps, the final state only, as the environment runs it.

Rates are env-steps (actions) per second, and robot-steps (physics steps) per second, the env-steps times
the task's physics steps per action; each is the median over the rounds, each round's time taken after
warm-up steps (which exclude Numba's compile). No figure is asserted: ``tests/test_benchmarks.py`` runs the
smoke only.
"""

from __future__ import annotations

import argparse
import os
import platform
import statistics
import sys
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SIZES = {
    "full": dict(envs=4096, steps=12, copies=16, sync_steps=60, warm=3, rounds=3, long=10),
    "smoke": dict(envs=8, steps=2, copies=2, sync_steps=2, warm=1, rounds=1, long=2),
}
IDS = ("wmrdyn/GoToPose-v0", "wmrdyn/PathTracking-v0", "wmrdyn/SkidTurn-v0")


def _timed(step, actions) -> float:
    """Seconds to call ``step`` on each of ``actions``."""
    t0 = time.perf_counter()
    for a in actions:
        step(a)
    return time.perf_counter() - t0


def measure(env_id: str, size: dict, backend: str) -> dict:
    """One task's figures: ``vector``, ``resetting`` (an environment ending at every step) and ``sync``
    [env-steps/s per environment], ``kernel`` and ``kernel_long`` [robot-steps/s], ``rebuild`` [s] and the
    task's ``physics`` steps per action."""
    import gymnasium

    import wmrdyn
    import wmrdyn.envs  # noqa: F401  (registers the tasks)
    from wmrdyn.engine._stepper import Stepper

    n, copies, steps = size["envs"], size["copies"], size["steps"]
    rng = np.random.default_rng(0)
    venv = gymnasium.make_vec(env_id, num_envs=n, vectorization_mode="vector_entry_point", backend=backend)
    sync = gymnasium.vector.SyncVectorEnv([lambda: gymnasium.make(env_id, backend=backend) for _ in range(copies)])
    task = venv.unwrapped.task
    physics, period = task.steps_per_action, task.dt * task.steps_per_action
    venv_actions = rng.uniform(-1.0, 1.0, (size["warm"] + steps, n, 2))
    sync_actions = rng.uniform(-1.0, 1.0, (size["warm"] + size["sync_steps"], copies, 2))
    venv.reset(seed=0)
    sync.reset(seed=0)
    batch = venv.unwrapped.batch
    model, state = batch.model(), {k: v.copy() for k, v in batch.state.items()}  # the kernels' run: the first step's
    kernel_inputs = dict(pose=state["pose"], velocity=state["velocity"], **{k: state[k] for k in task.resumed},
                         **task.inputs(venv_actions[0], batch.params))  # fmt: skip

    def kernel(actions=1):
        wmrdyn.simulate_batch(model, duration=actions * period, dt=task.dt, method=task.method, save_every=0, progress=False,
                              backend=backend, **kernel_inputs)  # fmt: skip

    def rebuild(_):  # what an autoreset adds to the next step: the batch model of the new parameter rows, and its stepper
        Stepper(task.robot(batch.params), duration=period, dt=task.dt, method=task.method, backend=backend)

    ended = iter(range(10**9))

    def resetting(a):  # one environment ends at every step, as in a learning run whose episodes end apart
        venv.unwrapped._autoreset[next(ended) % n] = True  # NEXT_STEP: this step resets it
        venv.step(a)

    warm = size["warm"]
    _timed(venv.step, venv_actions[:warm])
    _timed(sync.step, sync_actions[:warm])
    kernel(), kernel(size["long"]), rebuild(None)
    rounds = {"vector": [], "resetting": [], "sync": [], "kernel": [], "kernel_long": [], "rebuild": []}
    for _ in range(size["rounds"]):
        rounds["vector"].append(n * steps / _timed(venv.step, venv_actions[warm:]))
        rounds["resetting"].append(n * steps / _timed(resetting, venv_actions[warm:]))
        rounds["sync"].append(copies * size["sync_steps"] / _timed(sync.step, sync_actions[warm:]))
        rounds["kernel"].append(n * physics * steps / _timed(lambda _: kernel(), range(steps)))
        rounds["kernel_long"].append(n * physics * size["long"] / _timed(lambda _: kernel(size["long"]), range(1)))
        rounds["rebuild"].append(_timed(rebuild, range(3)) / 3)
    venv.close()
    sync.close()
    return {"physics": physics, **{k: statistics.median(v) for k, v in rounds.items()}}


def section(smoke: bool = False, backend: str = "numba") -> list[str]:
    """The two tables (markdown lines), one row per task: the environments' rates, and their physics."""
    size = SIZES["smoke" if smoke else "full"]
    if smoke:
        backend = "numpy"
    from wmrdyn.engine.kernel import max_threads

    n, copies, long = size["envs"], size["copies"], size["long"]
    path = {"numba": "compiled", "numpy": "NumPy twin", "auto": "auto"}[backend]
    rows = [(env_id.split("/")[1].removesuffix("-v0"), measure(env_id, size, backend)) for env_id in IDS]
    L = [
        f"## Environments: the native vector environment (N = {n}) against SyncVectorEnv ({copies} single environments), {path}",
        "",
        f"{platform.processor() or platform.machine()}, {os.cpu_count()} logical CPUs, Numba's threads: {max_threads()} "
        f"(benchmarks/envs.py). Uniformly random actions, {size['steps']} steps of the vector environment and "
        f'{size["sync_steps"]} of SyncVectorEnv a round, the median of {size["rounds"]} rounds. "resetting": the vector '
        "environment with one of its environments ending at every step, as in a learning run whose episodes end apart.",
        "",
        f"| task | physics steps per action | vector env, N = {n} [env-steps/s] | resetting [env-steps/s] "
        "| SyncVectorEnv [env-steps/s] | vector / Sync | resetting / Sync |",
        "| --- | --- | --- | --- | --- | --- | --- |",
    ]
    for name, m in rows:
        L.append(f"| {name} | {m['physics']} | {m['vector']:.3g} | {m['resetting']:.3g} | {m['sync']:.3g} "
                 f"| {m['vector'] / m['sync']:.0f}x | {m['resetting'] / m['sync']:.0f}x |")  # fmt: skip
    L += [
        "",
        "Physics: env-steps times the physics steps per action. simulate_batch: the vector environment's batch model "
        "after its reset, from its state, the final state only, for one action's steps and for "
        f"{long} actions' in one call. Rebuilt: the batch model of new parameter rows and its stepper, made again, which "
        "a step after an autoreset adds.",
        "",
        "| task | vector env [robot-steps/s] | simulate_batch, one action [robot-steps/s] | vector env / simulate_batch "
        f"| simulate_batch, {long} actions [robot-steps/s] | rebuilt [ms] |",
        "| --- | --- | --- | --- | --- | --- |",
    ]
    for name, m in rows:
        physics = m["vector"] * m["physics"]
        L.append(f"| {name} | {physics:.3g} | {m['kernel']:.3g} | {physics / m['kernel']:.0%} | {m['kernel_long']:.3g} "
                 f"| {1e3 * m['rebuild']:.3g} |")  # fmt: skip
    L.append("")
    return L


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--smoke", action="store_true", help="a tiny run on the NumPy twin that checks the script")
    parser.add_argument("--backend", choices=("numba", "numpy", "auto"), default="numba", help="the engine's backend (default numba)")
    args = parser.parse_args(argv)
    print("\n".join(section(smoke=args.smoke, backend=args.backend)))
    return 0


if __name__ == "__main__":
    sys.path.insert(0, str(ROOT / "src"))  # benchmark the checkout this script lives in
    sys.exit(main())
