"""wmrdyn: dynamics of wheeled mobile robots.

The lecture's model, D xi_dot + n(xi) = tau with eta_dot = J(psi) xi, for a body whose centroid C
sits at P = (x_bc, y_bc) in its body frame B. See ``docs/equations.md``.
The symbolic derivations live in ``wmrdyn.symbolic`` (it loads SymPy). The control-design tools and
the controllers live in ``wmrdyn.control`` (it loads SymPy): state equations, exact linearization,
python-control and CasADi bridges, computed torque and tracking. Each subpackage (``control``,
``engine``, ``envs``, ``identification``, ``io``, ``model``, ``symbolic``, ``wheeled``) loads on first
access, ``wmrdyn.control.Tracking`` after a plain ``import wmrdyn``, or when imported explicitly;
``wmrdyn.envs`` needs Gymnasium (``wmrdyn[envs]``).
"""

from typing import TYPE_CHECKING

# The public names, each imported from its module when first used (PEP 562): ``import wmrdyn`` itself
# loads nothing heavy, so that the ``wmrdyn`` command has its signal handlers in place before NumPy,
# Numba and the models load (a Ctrl-C then is one line and exit 130, never a traceback).
_SOURCES = {
    "CentroidAcceleration": ".model.body",
    "RigidBody": ".model.body",
    "constant_force_motion": ".model.closed_form",
    "torque_free_motion": ".model.closed_form",
    "CarLike": ".wheeled.drives",
    "DifferentialDrive": ".wheeled.drives",
    "Mecanum": ".wheeled.drives",
    "Omni3": ".wheeled.drives",
    "SkidSteer": ".wheeled.drives",
    "InputTable": ".engine.inputs",
    "RK4": ".engine.integrators",
    "RK45": ".engine.integrators",
    "ROS2": ".engine.integrators",
    "Euler": ".engine.integrators",
    "body_to_world": ".model.kinematics",
    "body_to_world_rate": ".model.kinematics",
    "pose_rate": ".model.kinematics",
    "world_to_body_velocity": ".model.kinematics",
    "WheeledRobot": ".wheeled.robot",
    "simulate": ".engine.simulate",
    "simulate_batch": ".engine.simulate",
    "SpatialRigidBody": ".model.spatial",
    "AckermannSteering": ".wheeled.steering",
    "IndependentSteering": ".wheeled.steering",
    "BatchTrajectory": ".engine.trajectory",
    "Trajectory": ".engine.trajectory",
    "Coulomb": ".wheeled.tyres",
    "LinearTyre": ".wheeled.tyres",
    "MagicFormula": ".wheeled.tyres",
    "DCMotor": ".wheeled.motors",
    "SteeringServo": ".wheeled.servo",
    "CastorWheel": ".wheeled.wheels",
    "FixedWheel": ".wheeled.wheels",
    "SteerableWheel": ".wheeled.wheels",
    "SwedishWheel": ".wheeled.wheels",
    "Identification": ".identification",
    "identify": ".identification",
    "sweep": ".io.sweep",
    "from_urdf": ".io.urdf_robot",
    "Log": ".io.log",
    "replay": ".io.replay",
}

if TYPE_CHECKING:  # for readers and type checkers: the same names, imported eagerly
    from .model.body import CentroidAcceleration, RigidBody
    from .model.closed_form import constant_force_motion, torque_free_motion
    from .wheeled.drives import CarLike, DifferentialDrive, Mecanum, Omni3, SkidSteer
    from .engine.inputs import InputTable
    from .engine.integrators import RK4, RK45, ROS2, Euler
    from .model.kinematics import body_to_world, body_to_world_rate, pose_rate, world_to_body_velocity
    from .wheeled.robot import WheeledRobot
    from .engine.simulate import simulate, simulate_batch
    from .model.spatial import SpatialRigidBody
    from .wheeled.steering import AckermannSteering, IndependentSteering
    from .engine.trajectory import BatchTrajectory, Trajectory
    from .wheeled.tyres import Coulomb, LinearTyre, MagicFormula
    from .wheeled.motors import DCMotor
    from .wheeled.servo import SteeringServo
    from .wheeled.wheels import CastorWheel, FixedWheel, SteerableWheel, SwedishWheel
    from .identification import Identification, identify
    from .io.sweep import sweep
    from .io.urdf_robot import from_urdf
    from .io.log import Log
    from .io.replay import replay


_SUBPACKAGES = ("control", "engine", "envs", "identification", "io", "model", "symbolic", "wheeled")
"""The subpackages, each imported on first access as an attribute (``wmrdyn.control``)."""


def __getattr__(name: str):
    import importlib

    if name in _SUBPACKAGES:  # (importing it binds it here, so this runs once)
        return importlib.import_module(f"{__name__}.{name}")
    source = _SOURCES.get(name)
    if source is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(source, __name__), name)
    globals()[name] = value  # once: later lookups find it directly
    return value


def __dir__():
    return sorted(set(globals()) | set(_SOURCES) | set(_SUBPACKAGES))


__version__ = "0.11.0"

__all__ = [
    "RigidBody",
    "CentroidAcceleration",
    "SpatialRigidBody",
    "body_to_world",
    "body_to_world_rate",
    "pose_rate",
    "world_to_body_velocity",
    "torque_free_motion",
    "constant_force_motion",
    "simulate",
    "Trajectory",
    "simulate_batch",
    "BatchTrajectory",
    "InputTable",
    "Euler",
    "RK4",
    "RK45",
    "ROS2",
    "FixedWheel",
    "SteerableWheel",
    "CastorWheel",
    "SwedishWheel",
    "WheeledRobot",
    "IndependentSteering",
    "AckermannSteering",
    "DifferentialDrive",
    "Mecanum",
    "Omni3",
    "CarLike",
    "SkidSteer",
    "LinearTyre",
    "MagicFormula",
    "Coulomb",
    "DCMotor",
    "SteeringServo",
    "identify",
    "Identification",
    "sweep",
    "from_urdf",
    "Log",
    "replay",
]
