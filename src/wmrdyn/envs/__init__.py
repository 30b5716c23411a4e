"""Gymnasium environments on the batch engine, with domain randomization (``import wmrdyn.envs``: it
loads Gymnasium, the extra ``wmrdyn[envs]``).

Importing it registers the tasks with Gymnasium:

- ``wmrdyn/GoToPose-v0``: a differential drive on DC motors reaches a goal pose (:mod:`~wmrdyn.envs.go_to_pose`);
- ``wmrdyn/PathTracking-v0``: a car-like robot on tyres follows a path at speed (:mod:`~wmrdyn.envs.path_tracking`);
- ``wmrdyn/SkidTurn-v0``: a skid-steer turns in place on low friction (:mod:`~wmrdyn.envs.skid_turn`).

``gymnasium.make(id)`` gives the single environment; ``gymnasium.make_vec(id, num_envs,
vectorization_mode="vector_entry_point")`` the native vector environment, which steps all of them in
one run of the engine's stepper, :class:`wmrdyn.engine._stepper.Stepper`, the same numbers as one ``simulate_batch`` call (:mod:`~wmrdyn.envs.core`). The baseline controllers are in
:mod:`~wmrdyn.envs.baselines`; the cross-entropy method on a linear policy, which learns GoToPose with no
deep-learning dependency, in :mod:`~wmrdyn.envs.learning`. ``render_mode="rgb_array"`` draws frames
with Matplotlib. See ``docs/envs.md``.
"""

try:
    import gymnasium
except ImportError as e:  # pragma: no cover - the extra is missing
    raise ImportError("wmrdyn.envs needs Gymnasium: python -m pip install 'wmrdyn[envs]'") from e

from .core import Batch, Task, WheeledEnv, WheeledVectorEnv
from .go_to_pose import GoToPoseEnv, GoToPoseVectorEnv
from .path_tracking import PathTrackingEnv, PathTrackingVectorEnv
from .skid_turn import SkidTurnEnv, SkidTurnVectorEnv
from .baselines import GoToPoseBaseline, PurePursuit, SkidTurnBaseline, baseline
from .randomization import Uniform
from .learning import LinearPolicy, cross_entropy, evaluate, go_to_pose_features

__all__ = [
    "ENV_IDS", "Task", "Batch", "WheeledEnv", "WheeledVectorEnv", "Uniform",
    "GoToPoseEnv", "GoToPoseVectorEnv", "PathTrackingEnv", "PathTrackingVectorEnv", "SkidTurnEnv", "SkidTurnVectorEnv",
    "GoToPoseBaseline", "PurePursuit", "SkidTurnBaseline", "baseline",
    "LinearPolicy", "cross_entropy", "evaluate", "go_to_pose_features",
]  # fmt: skip

ENV_IDS = {
    "wmrdyn/GoToPose-v0": "go_to_pose:GoToPose",
    "wmrdyn/PathTracking-v0": "path_tracking:PathTracking",
    "wmrdyn/SkidTurn-v0": "skid_turn:SkidTurn",
}
"""The registered ids and their modules' environments (``module:Prefix``, Env and VectorEnv)."""

for _id, _where in ENV_IDS.items():
    _module, _prefix = _where.split(":")
    if _id not in gymnasium.registry:
        gymnasium.register(
            _id, entry_point=f"wmrdyn.envs.{_module}:{_prefix}Env", vector_entry_point=f"wmrdyn.envs.{_module}:{_prefix}VectorEnv"
        )
