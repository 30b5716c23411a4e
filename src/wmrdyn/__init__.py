"""wmrdyn: dynamics of wheeled mobile robots.

The lecture's model, D xi_dot + n(xi) = tau with eta_dot = J(psi) xi, for a body whose centroid C
sits at P = (x_bc, y_bc) in its body frame B. See ``docs/equations.md``.
The symbolic derivations live in ``wmrdyn.symbolic`` (import it explicitly; it loads SymPy).
The control-design tools and the controllers live in ``wmrdyn.control`` (import it explicitly; it loads
SymPy): state equations, exact linearization, python-control and CasADi bridges, computed torque and
tracking.
"""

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
from .wheeled.wheels import CastorWheel, FixedWheel, SteerableWheel, SwedishWheel
from .identification import Identification, identify
from .io.sweep import sweep

__version__ = "0.1.0"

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
    "identify",
    "Identification",
    "sweep",
]
