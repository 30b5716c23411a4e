"""wmrdyn.control: a model's state equations for control design, their exact linearization, the
bridges to python-control and CasADi, and controllers that run inside the compiled kernels.

    >>> import wmrdyn
    >>> from wmrdyn.control import linearize, state_equations
    >>> robot = wmrdyn.DifferentialDrive(wmrdyn.RigidBody(10.0, 0.5, (0.1, 0.0)), 0.1, 0.3)
    >>> A, B = linearize(robot, velocity=(1.0, 0.0, 0.0))      # df/dx, df/du at the operating point
    >>> state_equations(robot).states, state_equations(robot).inputs[:2]
    (('x', 'y', 'psi', 'z_0', 'z_1'), ('wheel_torques[left]', 'wheel_torques[right]'))

- :func:`state_equations` (:mod:`wmrdyn.control.state_space`): x_dot = f(x, u) of any model in its own
  state and inputs, generated from the symbolic derivation (the rigid body) or from the model's
  scalar rate run on SymPy symbols (every other model), with its exact Jacobians;
- :func:`linearize`, :func:`discretize` (:mod:`wmrdyn.control.linearization`): A = df/dx, B = df/du
  at an operating point, batched, and the exact zero-order-hold pair (A_d, B_d);
- :func:`to_nlsys`, :func:`to_casadi` (:mod:`wmrdyn.control.bridges`): a python-control
  ``NonlinearIOSystem`` and a CasADi ``Function`` of the model (``pip install wmrdyn[control]``);
- :class:`ComputedTorque`, :class:`Tracking` (:mod:`wmrdyn.control.controllers`): feedback
  linearization of D xi_dot + n = tau on a model that may differ from the plant, and a differential
  drive with an offset centroid on a reference path (after Kanayama et al. 1990 and Fierro and Lewis
  1997), and :class:`VelocityPID`, a PID on the body velocity whose integral and derivative filter are
  states the engine integrates with the robot's, each given to ``simulate``/``simulate_batch`` as
  their input and run inside the kernels; a model on a tyre law is designed on its ideal-rolling
  counterpart, :func:`ideal_rolling` (a skid-steer's: its equivalent differential drive), and drives
  the plant that slips; :class:`PoseRegulation`, a differential drive to a goal pose (Aicardi et al.
  1995); :class:`TurnInPlace`, a skid-steer's or a drive's turn to a heading holding its position;
  :class:`PurePursuit` and :class:`SpeedPI`, the steering and the speed of a
  car-like robot along a reference path (Coulter 1992), which need no model of the dynamics;
- :class:`Line`, :class:`Circle`, :class:`FigureEight`, :class:`TableReference`
  (:mod:`wmrdyn.control.references`): the reference motions they follow.

Importing this subpackage imports SymPy (as :mod:`wmrdyn.symbolic` does; ``import wmrdyn`` alone does
not); python-control and CasADi are imported by the bridges alone, when called. See ``docs/control.md``
and ``docs/controllers.md``.
"""

from .bridges import parameters, to_casadi, to_nlsys
from .controllers import ComputedTorque, PoseRegulation, PurePursuit, TurnInPlace, SpeedPI, Tracking, VelocityPID, ideal_rolling
from .linearization import discretize, linearize
from .references import Circle, FigureEight, Line, TableReference
from .state_space import StateEquations, state_equations

__all__ = [
    "linearize",
    "discretize",
    "state_equations",
    "StateEquations",
    "to_nlsys",
    "to_casadi",
    "parameters",
    "ComputedTorque",
    "Tracking",
    "VelocityPID",
    "PoseRegulation",
    "TurnInPlace",
    "PurePursuit",
    "SpeedPI",
    "ideal_rolling",
    "Line",
    "Circle",
    "FigureEight",
    "TableReference",
]
